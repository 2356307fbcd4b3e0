r"""Mixture theory files: ``results/<scene>/theory/<loading>_<mode>.h5`` of a mode whose
populations are ``mixture`` (:mod:`edwards.transport.mixture`), written atomically and read
back checked (kind, format version, attributes, datasets, shapes); every error names the file.

Layout (``kind = "mixture"``, format version :data:`FORMAT_VERSION`)
-----------------------------------------------------------------
Every dataset is written by :func:`edwards.formats.h5io.write_dataset` (chunked, Fletcher-32,
``units`` and ``description``; densities also ``bin_edges``, the paths of their coordinates),
the metadata sealed (``digest_sha256``), and read back by the checked reader of
:mod:`edwards.formats.h5io`. ``made_from`` (JSON, what the input tables were made from,
:func:`edwards.pipeline.lineage.tables_expectation`) is checked by the theory's consumers.

Root attributes: ``kind``, ``format_version``, ``loading``, ``mode``, ``closure``,
``converged``, ``iterations``, ``lambda`` (units 1/<f>), ``mean_z`` (:math:`\bar Z`),
``mean_t`` (<t> of the mixture's grains, units <f>), ``identity_lhs`` (:math:`\lambda\langle
t\rangle`), ``identity_rhs`` (:math:`(\bar Z - 4)/2`), ``n_loads``, ``seed``,
``fabric_source``, ``made_from``, provenance (``package_version``, ``versions``,
``git_commit``, ``parameters`` JSON), ``digest_sha256``.

``grids/``        bin edges as in the Z = 4 theory files (``f_edges``, ``phi_edges``,
                  ``fx_edges``, ``s_edges``, ``t_edges``).
``densities/``    the mixture's contact ends: ``P_ftheta`` (n_f, n_phi), ``P_f`` (n_f,),
                  ``P_fx`` (n_x,); every grain of every population: ``P_s`` (n_s,), ``P_t``
                  (n_t,) (t in units of the mixture's mean t).
``fits/``         attributes ``sigma_<est>``, ``beta_<est>`` and ``<name>_status`` of every
                  grain together (population "all").
``populations/Z<k>/`` one group per coordination number solved; attributes ``z``,
                  ``fraction`` (x_Z), ``n_fabrics``, ``n_fabrics_dropped``, ``n_available``
                  (DEM grains of that Z), ``small_sample`` (bool), ``mean_ess``, ``mean_t``,
                  the fits and statuses as in ``fits/``, and ``spread_<sigma|beta>_<est>``
                  (bootstrap standard deviation over fabrics); datasets ``P_f`` (n_f,; its
                  contact ends, f in units of the mixture's <f>), ``P_s`` (n_s,), ``P_t``
                  (n_t,; t in units of the population's mean) and ``history/<name>`` for name
                  in ``sigma``, ``beta_mle``, ``beta_moments``, ``mean_ess``.
``excluded/``     attributes ``Z<k>``: DEM grain counts of coordination numbers not solved.
``history/``      per iteration (0 = the flat-measure start): ``l1``, ``lambda``,
                  ``mean_force`` (1 by construction), ``identity`` (:math:`\lambda\langle
                  t\rangle - (\bar Z - 4)/2`, 0 at a true fixed point).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .fitting import BETA_ESTIMATORS, SIGMA_ESTIMATORS
from .io import TheoryFormatError, read_attr_groups, write_attr_groups
from .mixture import (HISTORY_NAMES, POP_HISTORY_NAMES, MixtureResult, PopulationResult)

KIND = "mixture"
#: 2: every dataset checksummed with units and description, the metadata sealed, made_from.
#: 3: ``densities/P_fx`` (f_x/<f>), formerly ``P_x``: one name per normalisation.
FORMAT_VERSION = 3
#: units and description of every dataset (name in a population group, or group/name)
_DOCS = {
    "grids/f_edges": ("1", "bin edges of f/<f> (the mixture's mean contact force)"),
    "grids/phi_edges": ("rad", "bin edges of the folded contact angle in [0, pi/2]"),
    "grids/fx_edges": ("1", "bin edges of f_x/<f>"),
    "grids/s_edges": ("1", "bin edges of s = (w_x - w_y)/t"),
    "grids/t_edges": ("1", "bin edges of t in units of its mean (the mixture's for densities/P_t, "
                           "the population's for populations/Z<k>/P_t)"),
    "densities/P_ftheta": ("1/rad", "joint density of (f/<f>, theta) of the mixture's contact ends "
                                    "per unit f/<f> per radian of theta"),
    "densities/P_f": ("1", "density of f/<f> over the mixture's contact ends"),
    "densities/P_fx": ("1", "density of f_x/<f> over the mixture's contact ends"),
    "densities/P_s": ("1", "density of s over every grain of every population"),
    "densities/P_t": ("1", "density of t/<t> over every grain of every population"),
    "P_f": ("1", "density of f/<f> over this population's contact ends"),
    "P_s": ("1", "density of s over this population's grains"),
    "P_t": ("1", "density of t/<t>_Z over this population's grains"),
    "history/l1": ("1", "L1 change of the contact-end masses of P_ftheta per iteration"),
    "history/lambda": ("1/<f>", "the multiplier per iteration"),
    "history/mean_force": ("<f>", "mean contact force of the weighted ensemble in the units of "
                                  "the P that weighted it (1 by construction)"),
    "history/identity": ("1", "lambda <t> - (<Z> - 4)/2 per iteration (0 at a true fixed point)"),
    "history/sigma": ("1", "sigma (mle) of the population per iteration"),
    "history/beta_mle": ("1", "beta (mle) of the population per iteration"),
    "history/beta_moments": ("1", "beta (moments) of the population per iteration"),
    "history/mean_ess": ("1", "mean per-fabric effective sample size per iteration"),
}
_EDGES = {"P_ftheta": ["grids/f_edges", "grids/phi_edges"], "P_f": ["grids/f_edges"],
          "P_fx": ["grids/fx_edges"], "P_s": ["grids/s_edges"], "P_t": ["grids/t_edges"]}
_GRIDS = ("f_edges", "phi_edges", "fx_edges", "s_edges", "t_edges")
_ROOT = (("loading", str), ("mode", str), ("closure", str), ("converged", bool),
         ("iterations", int), ("lambda", float), ("mean_z", float), ("mean_t", float),
         ("identity_lhs", float), ("identity_rhs", float), ("n_loads", int), ("seed", int),
         ("fabric_source", str))
_POP = (("z", int), ("fraction", float), ("n_fabrics", int), ("n_fabrics_dropped", int),
        ("n_available", int), ("small_sample", bool), ("mean_ess", float), ("mean_t", float))


def _fit_names():
    return [f"sigma_{e}" for e in SIGMA_ESTIMATORS] + [f"beta_{e}" for e in BETA_ESTIMATORS]


def _write_fits(attrs, sigma, beta, status):
    for q, d in (("sigma", sigma), ("beta", beta)):
        for k, v in d.items():
            attrs[f"{q}_{k}"] = v
            attrs[f"{q}_{k}_status"] = status.get(f"{q}_{k}", "fitted")


def is_mixture_file(path) -> bool:
    """Whether ``path`` is the file of a theory by coordination number: the mode the file
    records (its ``mode`` attribute) is one by the registry's predicate
    (:func:`edwards.transport.modes.by_z`). False if unreadable, corrupted or of an unknown
    mode: its reader then says why."""
    from ..formats import h5io
    from . import modes

    try:
        with h5io.open_file(path, TheoryFormatError, "theory") as h5:
            mode = h5.attrs.get("mode", "")
    except (OSError, TheoryFormatError):
        return False
    mode = mode.decode() if isinstance(mode, bytes) else str(mode)
    return mode in modes.MODES and modes.by_z(mode)


def _write(group, name, data, doc_key):
    from ..formats import h5io

    units, doc = _DOCS[doc_key]
    extra = ({"bin_edges": json.dumps(_EDGES[name])} if name in _EDGES else {})
    h5io.write_dataset(group, name, np.asarray(data, dtype=np.float64), units=units,
                       description=doc, **extra)


def write_mixture(res: MixtureResult, path, extra_params: dict | None = None,
                  made_from: dict | None = None) -> Path:
    """Write ``res`` to ``path`` atomically (layout in the module docstring); ``made_from``:
    what the input tables were made from (:func:`edwards.pipeline.lineage.tables_expectation`)."""
    from ..formats import h5io
    from ..base.provenance import h5_attrs

    path = Path(path)
    with h5io.create_file(path) as h5:
        h5.attrs["kind"] = KIND
        h5.attrs["format_version"] = FORMAT_VERSION
        for k, _ in _ROOT:
            h5.attrs[k] = getattr(res, "lambda_" if k == "lambda" else k)
        g = h5.create_group("grids")
        for n in _GRIDS:
            _write(g, n, getattr(res, n), f"grids/{n}")
        d = h5.create_group("densities")
        for n in ("P_ftheta", "P_f", "P_fx"):
            _write(d, n, getattr(res, n), f"densities/{n}")
        _write(d, "P_s", res.all["P_s"], "densities/P_s")
        _write(d, "P_t", res.all["P_t"], "densities/P_t")
        _write_fits(h5.create_group("fits").attrs, res.all["sigma"], res.all["beta"],
                    res.all["fit_status"])
        pg = h5.create_group("populations")
        for z, p in sorted(res.populations.items()):
            gz = pg.create_group(f"Z{z}")
            for k, _ in _POP:
                gz.attrs[k] = getattr(p, k)
            _write_fits(gz.attrs, p.sigma, p.beta, p.fit_status)
            for k, v in p.spread.items():
                gz.attrs[f"spread_{k}"] = v
            for n in ("P_f", "P_s", "P_t"):
                _write(gz, n, getattr(p, n), n)
            hz = gz.create_group("history")
            for k, v in p.history.items():
                _write(hz, k, v, f"history/{k}")
        ex = h5.create_group("excluded")
        for z, n in sorted(res.excluded.items()):
            ex.attrs[f"Z{z}"] = int(n)
        hg = h5.create_group("history")
        for k, v in res.history.items():
            _write(hg, k, v, f"history/{k}")
        write_attr_groups(h5, res)
        params = dict(res.params)
        if extra_params:
            params.update(extra_params)
        h5_attrs(h5, params, made_from)
    return path


def _get(path, attrs, name, typ, where=""):
    if name not in attrs:
        raise TheoryFormatError(f"{path}: attribute {where}{name!r} is missing; rerun the "
                                f"theory rule")
    v = attrs[name]
    v = v.item() if hasattr(v, "item") else v
    v = v.decode() if isinstance(v, bytes) else v
    return typ(v)


def _dataset(path, h5, name, shape=None, finite=True):
    from ..formats import h5io

    a = np.asarray(h5io.read_dataset(h5, name, path=path, error=TheoryFormatError, kind="f",
                                     ndim=None if shape is None else len(shape), shape=shape),
                   dtype=np.float64)
    if finite and not np.all(np.isfinite(a)):
        raise TheoryFormatError(f"{path}: '{name}' holds non-finite values")
    return a


def _read_fits(path, attrs, where):
    missing = [n for n in _fit_names() if n not in attrs or f"{n}_status" not in attrs]
    if missing:
        raise TheoryFormatError(f"{path}: fit(s) {where}{missing} missing")
    return ({e: float(attrs[f"sigma_{e}"]) for e in SIGMA_ESTIMATORS},
            {e: float(attrs[f"beta_{e}"]) for e in BETA_ESTIMATORS},
            {n: str(attrs[f"{n}_status"]) for n in _fit_names()})


def read_mixture(path) -> MixtureResult:
    """Read a mixture theory file (:func:`write_mixture`) into a :class:`MixtureResult`
    through the checked reader of :mod:`edwards.formats.h5io` (format version, seal, checksums,
    dtypes,
    shapes, no links); raises :class:`edwards.transport.TheoryFormatError` naming the file."""
    from ..formats import h5io

    with h5io.reading(path, TheoryFormatError), \
            h5io.open_file(path, TheoryFormatError, "theory") as h5:
        kind = _get(path, h5.attrs, "kind", str) if "kind" in h5.attrs else "z4"
        if kind != KIND:
            raise TheoryFormatError(f"{path}: a theory file of kind {kind!r}, not {KIND!r}; "
                                    f"read it with edwards.transport.read_theory")
        h5io.format_version(h5, path, TheoryFormatError, FORMAT_VERSION, "rerun the theory rule")
        h5io.check_seal(h5, path, TheoryFormatError)
        kw = {("lambda_" if k == "lambda" else k): _get(path, h5.attrs, k, t) for k, t in _ROOT}
        for n in _GRIDS:
            kw[n] = _dataset(path, h5, f"grids/{n}", (None,))
            if kw[n].size < 2 or np.any(np.diff(kw[n]) <= 0):
                raise TheoryFormatError(f"{path}: 'grids/{n}' is not increasing 1-D bin edges")
        nf, nphi, nx = kw["f_edges"].size - 1, kw["phi_edges"].size - 1, kw["fx_edges"].size - 1
        ns, nt = kw["s_edges"].size - 1, kw["t_edges"].size - 1
        kw["P_ftheta"] = _dataset(path, h5, "densities/P_ftheta", (nf, nphi))
        kw["P_f"] = _dataset(path, h5, "densities/P_f", (nf,))
        kw["P_fx"] = _dataset(path, h5, "densities/P_fx", (nx,))
        if "fits" not in h5:
            raise TheoryFormatError(f"{path}: group 'fits' is missing")
        sig, bet, st = _read_fits(path, h5["fits"].attrs, "fits@")
        kw["all"] = {"P_s": _dataset(path, h5, "densities/P_s", (ns,)),
                     "P_t": _dataset(path, h5, "densities/P_t", (nt,)),
                     "sigma": sig, "beta": bet, "fit_status": st}
        if "populations" not in h5 or not len(h5["populations"]):
            raise TheoryFormatError(f"{path}: no 'populations' group or no population in it")
        pops = {}
        for name, gz in h5["populations"].items():
            where = f"populations/{name}@"
            pk = {k: _get(path, gz.attrs, k, t, where) for k, t in _POP}
            pk["sigma"], pk["beta"], pk["fit_status"] = _read_fits(path, gz.attrs, where)
            pk["spread"] = {k[len("spread_"):]: float(v) for k, v in gz.attrs.items()
                            if k.startswith("spread_")}
            base = f"populations/{name}"
            pk["P_f"] = _dataset(path, h5, f"{base}/P_f", (nf,))
            pk["P_s"] = _dataset(path, h5, f"{base}/P_s", (ns,))
            pk["P_t"] = _dataset(path, h5, f"{base}/P_t", (nt,))
            pk["history"] = {k: _dataset(path, h5, f"{base}/history/{k}", (None,), False)
                             for k in POP_HISTORY_NAMES}
            if name != f"Z{pk['z']}":
                raise TheoryFormatError(f"{path}: group {name!r} holds z = {pk['z']}")
            pops[pk["z"]] = PopulationResult(**pk)
        kw["populations"] = dict(sorted(pops.items()))
        kw["excluded"] = ({int(k[1:]): int(v) for k, v in h5["excluded"].attrs.items()}
                          if "excluded" in h5 else {})
        # history: NaN where a quantity is undefined (the start's L1 change, an unfitted beta)
        kw["history"] = {k: _dataset(path, h5, f"history/{k}", (None,), False)
                         for k in HISTORY_NAMES}
        kw["params"] = json.loads(h5.attrs.get("parameters", "{}"))
        kw.update(read_attr_groups(h5))
    return MixtureResult(**kw)
