"""The force-network-ensemble file of one packing (``results/<scene>/fne/seed<seed>.h5``).

Format version 1, written by :func:`write_fne` through :mod:`edwards.formats.h5io` (whole-file
digest, Fletcher-32 datasets with ``units`` and ``description``, sealed metadata) with the
provenance attributes of :func:`edwards.base.provenance.h5_attrs` (``parameters``,
``made_from``: the packing's parameters and the boundary width). Read by :func:`read_fne`.

Root attributes: ``format_version``, ``seed``, ``source`` (the packing file), ``isostatic``,
the network's ``n_nonrattlers``, ``n_contacts``, ``n_wall_contacts``, ``n_rows``, ``rank``,
``k``, ``dem_residual``; the settings ``n_chains``, ``n_sweeps``, ``burn_in``, ``thin``,
``rng_seed``, ``radial_every`` (0: no radial move; absent in older files: 0),
``reround_sweeps`` (0: no pilot re-rounding; absent in older files: 0), ``move``
(``hit_and_run`` or ``billiard``; absent in older files: ``hit_and_run``), ``billiard_length``,
``billiard_cap``, ``billiard_cache`` (absent in older files: the defaults); ``starts``
(JSON list), ``seconds_<phase>`` (CPU seconds of ``matrix``, ``basis``, ``start``,
``sampling``, ``centre``; a phase absent in older files: 0), ``diagnostics`` (JSON: per
traced scalar mean, sd, tau_int in sweeps, split R-hat, ESS, Monte Carlo error, over the kept
sweeps).

Datasets: ``grains/{grain, z, rattler, dem_w_x, dem_w_y}`` (G,) the kept grains in the tables'
order; ``snapshots/{w_x, w_y}`` (S, G), ``snapshots/pf_force`` (S, P), ``snapshots/{chain,
sweep}`` (S,); ``contacts/{mean, sd}`` (M,) per network contact over the kept sweeps;
``traces`` (chains, sweeps, Q) with attribute ``names``; ``centre/{w_x, w_y}`` (1, G),
``centre/pf_force`` (1, P) and ``centre/decrement`` (1,): the same at the analytic centre of
the polytope (the maximiser of the sum of ln f, and the Newton decrement it was left at; the
DEM's state when k = 0; absent in older files: not read).
"""

from __future__ import annotations

import dataclasses
import json


from ..base.provenance import h5_attrs
from ..formats import h5io
from .chains import FNERun, FNESettings

FORMAT_VERSION = 1
PHASES = ("matrix", "basis", "start", "sampling", "centre")
_DATA = {
    "grains/grain": ("", "packing index of each kept grain (the tables' order)"),
    "grains/z": ("", "counted contacts of the grain (the packing's z)"),
    "grains/rattler": ("", "rattler flag"),
    "grains/dem_w_x": ("k length", "w_x of eq. (1) from the DEM's forces"),
    "grains/dem_w_y": ("k length", "w_y of eq. (1) from the DEM's forces"),
    "snapshots/w_x": ("k length", "w_x of every kept grain in each snapshot"),
    "snapshots/w_y": ("k length", "w_y of every kept grain in each snapshot"),
    "snapshots/pf_force": (
        "k length",
        "forces of the P_f rows (unique rows of kept non-rattlers) in each snapshot",
    ),
    "snapshots/chain": ("", "chain of each snapshot"),
    "snapshots/sweep": ("", "sweep of each snapshot within its chain"),
    "contacts/mean": ("k length", "mean force of each network contact over the kept sweeps"),
    "contacts/sd": (
        "k length",
        "standard deviation of each network contact's force over the kept sweeps",
    ),
    "traces": ("1", "traced scalars after every sweep (chains, sweeps, quantities)"),
}
#: Datasets of the analytic centre (absent in files written before it was stored).
_CENTRE = {
    "centre/w_x": ("k length", "w_x of every kept grain at the polytope's analytic centre"),
    "centre/w_y": ("k length", "w_y of every kept grain at the polytope's analytic centre"),
    "centre/pf_force": ("k length", "forces of the P_f rows at the polytope's analytic centre"),
    "centre/decrement": ("1", "Newton decrement at which the analytic centre was left"),
}


class FNEFormatError(ValueError):
    """A force-network-ensemble file that is missing, corrupted or of another version."""


def _array(run: FNERun, name: str):
    group, _, leaf = name.partition("/")
    if name == "traces":
        return run.traces
    if group == "contacts":
        return run.contact_mean if leaf == "mean" else run.contact_sd
    return getattr(run, group)[leaf]


def _names(run: FNERun) -> dict:
    """The datasets ``run`` writes: every one of :data:`_DATA`, the centre's when it has one."""
    return {**_DATA, **(_CENTRE if run.centre else {})}


def write_fne(
    run: FNERun,
    path,
    *,
    seed: int,
    source: str,
    params: dict | None = None,
    made_from: dict | None = None,
) -> None:
    """Write ``run`` atomically to ``path`` (an interrupted write leaves no file)."""
    with h5io.create_file(path) as f:
        for name, (units, doc) in _names(run).items():
            ds = h5io.write_dataset(
                f.require_group(name.rpartition("/")[0] or "/"),
                name.rpartition("/")[2],
                _array(run, name),
                units=units,
                description=doc,
            )
            if name == "traces":
                ds.attrs["names"] = json.dumps(run.trace_names)
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["seed"] = int(seed)
        f.attrs["source"] = str(source)
        f.attrs["isostatic"] = bool(run.network["k"] == 0)
        for k, v in run.network.items():
            f.attrs[k] = v
        s = run.settings
        for k in ("n_chains", "n_sweeps", "burn_in", "thin"):
            f.attrs[k] = getattr(s, k)
        f.attrs["rng_seed"] = int(s.seed)
        f.attrs["radial_every"] = int(s.radial_every)
        f.attrs["reround_sweeps"] = int(s.reround_sweeps)
        f.attrs["move"] = str(s.move)
        f.attrs["billiard_length"] = float(s.billiard_length)
        f.attrs["billiard_cap"] = int(s.billiard_cap)
        f.attrs["billiard_cache"] = int(s.billiard_cache)
        f.attrs["starts"] = json.dumps(run.starts)
        for ph in PHASES:
            f.attrs[f"seconds_{ph}"] = float(run.timings.get(ph, 0.0))
        f.attrs["diagnostics"] = json.dumps(run.diagnostics, sort_keys=True)
        h5_attrs(f, params, made_from)


def summary_provenance(paths, code: str = "") -> dict:
    """The lineage ``fne/summary.json`` records: package versions, git commit, the digest of
    the rule's code (``code``) and the whole-file SHA-256 of every per-packing file read
    (``inputs``: path -> digest), each checked against its header first."""
    from ..base.provenance import git_commit, versions

    return {
        "versions": versions(),
        "git_commit": git_commit(),
        "code": str(code),
        "inputs": {str(p): h5io.file_digest(p, FNEFormatError) for p in paths},
    }


def read_fne(path) -> FNERun:
    """Read a file of :func:`write_fne` with every check of :mod:`edwards.formats.h5io`."""
    with (
        h5io.open_file(path, FNEFormatError, "force network ensemble") as f,
        h5io.reading(path, FNEFormatError),
    ):
        h5io.format_version(f, path, FNEFormatError, FORMAT_VERSION)
        h5io.check_seal(f, path, FNEFormatError)
        a = dict(f.attrs)
        names_here = {**_DATA, **{n: v for n, v in _CENTRE.items() if n in f}}
        d = {n: h5io.read_dataset(f, n, path=path, error=FNEFormatError) for n in names_here}
        names = json.loads(f["traces"].attrs["names"])
    net = {
        k: a[k].item() if hasattr(a[k], "item") else a[k]
        for k in (
            "n_nonrattlers",
            "n_contacts",
            "n_wall_contacts",
            "n_rows",
            "rank",
            "k",
            "dem_residual",
        )
    }
    settings = (
        FNESettings(
            int(a["n_chains"]),
            int(a["n_sweeps"]),
            float(a["burn_in"]),
            int(a["thin"]),
            int(a["rng_seed"]),
            int(a.get("radial_every", 0)),
            int(a.get("reround_sweeps", 0)),
            str(a.get("move", "hit_and_run")),
            float(a.get("billiard_length", 160.0)),
            int(a.get("billiard_cap", 2000)),
            int(a.get("billiard_cache", 1024)),
        )
        if int(a["n_chains"]) >= 2
        else dataclasses.replace(FNESettings(), seed=int(a["rng_seed"]))
    )
    run = FNERun(
        net,
        settings,
        {ph: float(a.get(f"seconds_{ph}", 0.0)) for ph in PHASES},
        names,
        d["traces"],
        json.loads(a["diagnostics"]),
        {k.split("/")[1]: d[k] for k in d if k.startswith("grains/")},
        {k.split("/")[1]: d[k] for k in d if k.startswith("snapshots/")},
        d["contacts/mean"],
        d["contacts/sd"],
        json.loads(a["starts"]),
        {k.split("/")[1]: d[k] for k in d if k.startswith("centre/")},
    )
    run.attrs = a
    return run
