"""Fabrics of the sensitivity grid: the grid from the config, generators and selections
(angle quadruples in radians, shape (F, 4)); see :mod:`edwards.studies.sensitivity`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from ...base import paths
from ...transport import modes as _modes

#: Seed stream of the fabric bootstrap (0 and 1 are the solver's fabric and load streams).
BOOTSTRAP_STREAM = 2


# ----------------------------------------------------------------------------- grid
def closures_of(modes: Sequence[str] | None = None) -> list[str]:
    """The modes that are closures of the sensitivity study: registered
    (:mod:`edwards.transport.modes`), not diagnostic, of the Z = 4 fabric (``populations``
    ``"z4"``: the grid varies Z = 4 fabrics), among ``modes`` (None: every registered mode),
    in registry order."""
    pool = _modes.names() if modes is None else modes
    return [
        m
        for m in pool
        if m in _modes.MODES
        and not _modes.MODES[m].diagnostic
        and _modes.MODES[m].populations == "z4"
    ]


def check_loading(cfg: Mapping, loadings: Mapping) -> None:
    """Refuse (``ValueError`` naming the key) a ``sensitivity.loading`` that is not among
    ``loadings`` or whose ratio is not a number (``from_tables``: the study also solves
    synthetic fabrics, which have no DEM tables)."""
    name = cfg["loading"]
    if name not in loadings:
        raise ValueError(
            f"sensitivity.loading = {name!r} is not defined in `loadings:` "
            f"(defined: {sorted(loadings)})"
        )
    ratio = loadings[name]["ratio"]
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)):
        raise ValueError(
            f"sensitivity.loading = {name!r} has ratio {ratio!r}: the "
            f"sensitivity study solves synthetic fabrics too, which have no DEM "
            f"tables; give it a loading with a numeric ratio"
        )


def grid(cfg: Mapping, modes: Sequence[str] | None = None) -> tuple[list[dict], list[str]]:
    """Fabrics and closures of the ``sensitivity:`` block (schema defaults filled in).

    Returns ``(fabrics, closures)``: fabrics as dicts ``{name, source, ...}`` with ``source``
    in (``packings``, ``synthetic``, ``rsa``), in the order dem, dem_mono_*, hardcore_*,
    rsa_*; closures validated against :func:`closures_of` ``modes`` (None: the registry's);
    ``closures: null`` means every one of them. Raises ``ValueError`` naming a bad value.
    """
    allowed = closures_of(modes)
    closures = cfg.get("closures")
    if closures is None:
        closures = allowed
    closures = list(closures)
    for c in closures:
        if c not in allowed:
            raise ValueError(
                f"sensitivity.closures: {c!r} is not a closure of the solver "
                f"(choose from {allowed})"
            )
    if not closures or len(set(closures)) != len(closures):
        raise ValueError(f"sensitivity.closures = {closures}: need distinct closures")
    fabrics = []
    if cfg.get("dem", True):
        fabrics.append({"name": "dem", "source": "packings", "tolerance": None})
    for tol in cfg.get("monodisperse_tolerances", []):
        if not 0 < tol < 1:
            raise ValueError(f"sensitivity.monodisperse_tolerances: {tol} must be in (0, 1)")
        fabrics.append(
            {"name": f"dem_mono_{100 * tol:g}", "source": "packings", "tolerance": float(tol)}
        )
    for key, src, label in (
        ("separations_deg", "synthetic", "hardcore"),
        ("rsa_separations_deg", "rsa", "rsa"),
    ):
        for d in cfg.get(key, []):
            if not 0 <= d < 90:
                raise ValueError(f"sensitivity.{key}: {d} deg must be in [0, 90)")
            fabrics.append(
                {"name": f"{label}_{float(d):g}", "source": src, "min_separation_deg": float(d)}
            )
    names = [f["name"] for f in fabrics]
    if not fabrics or len(set(names)) != len(names):
        raise ValueError(f"sensitivity: fabrics {names} are empty or repeat a name")
    return fabrics, closures


def solve_files(scene: str, fabrics, closures: Sequence[str]) -> list[str]:
    """The solve files of the grid: ``results/<scene>/sensitivity/solves/<fabric>/<closure>.h5``
    (``fabrics``: names, or specs with ``name``), fabric-major."""
    names = [f if isinstance(f, str) else f["name"] for f in fabrics]
    return [
        paths.path("sensitivity_solve", scene=scene, fabric=f, closure=c)
        for f in names
        for c in closures
    ]


# ----------------------------------------------------------------------------- fabrics
def min_separation_deg(theta) -> np.ndarray:
    """Smallest circular gap between the contacts of each quadruple: (F, 4) rad -> (F,) deg."""
    th = np.sort(np.mod(np.asarray(theta, dtype=np.float64), 2 * np.pi), axis=1)
    gaps = np.diff(np.concatenate([th, th[:, :1] + 2 * np.pi], axis=1), axis=1)
    return np.rad2deg(gaps.min(axis=1))


def grain_anisotropy(theta) -> np.ndarray:
    r"""Quadrupolar anisotropy of each grain's contacts, :math:`a_2 = |\langle e^{2i\theta_\gamma}
    \rangle_\gamma|`: (F, 4) rad -> (F,) in [0, 1] (0 for contacts at 90 deg steps, 1 for
    contacts along one line). The loads see the contacts only through :math:`|\cos\theta|`,
    :math:`|\sin\theta|`; reported beside the smallest gap as a second scalar of the fabric."""
    return np.abs(np.mean(np.exp(2j * np.asarray(theta, dtype=np.float64)), axis=1))


def rsa_fabric(n: int, min_separation_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Random sequential addition of four contacts on the circle: (n, 4) sorted radians.

    Each contact is uniform on the part of the circle farther than ``min_separation_deg``
    from every contact already placed (the first uniform). Sequences that jam before the
    fourth contact, and quadruples with a gap >= pi (no stable state), are redrawn.
    """
    d = np.deg2rad(float(min_separation_deg))
    if int(n) < 1 or not 0 <= min_separation_deg < 90:
        raise ValueError(f"rsa_fabric: n = {n}, min_separation_deg = {min_separation_deg}")
    out = np.empty((0, 4))
    while out.shape[0] < n:
        m = 2 * (n - out.shape[0]) + 16
        ang = rng.uniform(0.0, 2 * np.pi, size=(m, 1))
        ok = np.ones(m, bool)
        for _ in range(3):
            a = np.sort(ang, axis=1)
            gaps = np.diff(np.concatenate([a, a[:, :1] + 2 * np.pi], axis=1), axis=1)
            free = np.maximum(gaps - 2 * d, 0.0)
            cum = np.cumsum(free, axis=1)
            x = rng.uniform(size=m) * cum[:, -1]
            j = np.minimum((cum <= x[:, None]).sum(axis=1), a.shape[1] - 1)
            before = np.where(
                j > 0, np.take_along_axis(cum, (j - 1)[:, None].clip(0), 1)[:, 0], 0.0
            )
            new = np.take_along_axis(a, j[:, None], 1)[:, 0] + d + (x - before)
            ok &= cum[:, -1] > 0
            ang = np.concatenate([a, np.mod(new, 2 * np.pi)[:, None]], axis=1)
        a = np.sort(ang, axis=1)
        gaps = np.diff(np.concatenate([a, a[:, :1] + 2 * np.pi], axis=1), axis=1)
        ok &= gaps.max(axis=1) < np.pi - 1e-9
        out = np.vstack([out, a[ok]])
    return out[:n].copy()


def monodisperse_grains(
    grains: pd.DataFrame, contacts: pd.DataFrame, tolerance: float, z: int = 4
) -> tuple[pd.DataFrame, dict]:
    """Non-rattler grains with ``z`` contacts whose neighbours' diameters all lie within
    ``±tolerance`` (relative) of their own: ``(grains rows, counts)``.

    Tables in the ``ensemble.h5`` format (``grains``: seed, grain, diameter, z, rattler;
    ``contacts``: seed, grain, other). A grain with a contact outside the grains table (a wall,
    or a grain of the discarded boundary layer) has an unknown neighbour and is left out.
    ``counts``: ``n_candidates`` (z-grains), ``n_unknown_neighbour``, ``n_selected``.
    """
    cand = grains.loc[(grains["z"].to_numpy() == z) & ~grains["rattler"].to_numpy(bool)]
    diam = pd.Series(
        grains["diameter"].to_numpy(np.float64),
        index=pd.MultiIndex.from_arrays([grains["seed"], grains["grain"]]),
    )
    c = contacts[["seed", "grain", "other"]].merge(
        cand[["seed", "grain", "diameter"]], on=["seed", "grain"], how="inner"
    )
    other = c["other"].to_numpy()
    dn = diam.reindex(pd.MultiIndex.from_arrays([c["seed"], np.where(other < 0, -1, other)]))
    dn = np.where(other < 0, np.nan, dn.to_numpy())
    rel = np.abs(dn / c["diameter"].to_numpy(np.float64) - 1.0)
    c = c.assign(unknown=np.isnan(dn), close=rel <= tolerance)
    per = c.groupby(["seed", "grain"], sort=True).agg(
        unknown=("unknown", "any"), close=("close", "all")
    )
    keep = per.index[per["close"].to_numpy() & ~per["unknown"].to_numpy()]
    sel = cand.set_index(["seed", "grain"]).loc[keep].reset_index()
    return sel, {
        "n_candidates": int(len(cand)),
        "n_unknown_neighbour": int(per["unknown"].sum()),
        "n_selected": int(len(sel)),
    }


def bootstrap_rng(seed: int) -> np.random.Generator:
    """Generator of the fabric bootstrap, independent of the solver's two streams."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(BOOTSTRAP_STREAM,)))


def select_fabric(
    spec: Mapping, n_fabrics: int, rng: np.random.Generator, tables=None, min_fabrics: int = 0
) -> tuple[np.ndarray, dict]:
    """The fabric of one grid point: ``(theta (F, 4) rad, info)``.

    ``packings`` fabrics need ``tables = (grains, contacts)``; more than ``n_fabrics``
    quadruples are subsampled without replacement exactly as the rule ``theory`` does (so
    ``dem`` reproduces the scene's theory), fewer are all used. ``info``: ``source`` text,
    ``n_available``, ``n_used``, ``median_min_separation_deg``, ``small_sample`` (a
    packings fabric with fewer than ``min_fabrics`` quadruples) and, for a restricted fabric,
    the counts of :func:`monodisperse_grains`.
    """
    from ... import transport

    info: dict = {"fabric": spec["name"], "kind": spec["source"]}
    if spec["source"] == "packings":
        grains, contacts = tables
        if spec.get("tolerance") is not None:
            grains, counts = monodisperse_grains(grains, contacts, spec["tolerance"])
            info.update(counts, tolerance=spec["tolerance"])
        theta_all = transport.fabric_from_tables(grains, contacts)
        if theta_all.shape[0] == 0:
            raise ValueError(f"fabric {spec['name']}: no Z = 4 non-rattler grain qualifies")
        n = min(int(n_fabrics), theta_all.shape[0])
        idx = np.sort(rng.choice(theta_all.shape[0], size=n, replace=False))
        theta = theta_all[idx]
        info["n_available"] = int(theta_all.shape[0])
        info["source"] = f"packings, {n} of {theta_all.shape[0]} Z = 4 non-rattler fabrics" + (
            f" with neighbours within ±{100 * spec['tolerance']:g}% in diameter"
            if spec.get("tolerance") is not None
            else ""
        )
    else:
        gen = transport.synthetic_fabric if spec["source"] == "synthetic" else rsa_fabric
        theta = gen(int(n_fabrics), spec["min_separation_deg"], rng)
        info["n_available"] = int(n_fabrics)
        info["min_separation_deg"] = spec["min_separation_deg"]
        kind = (
            "synthetic hard-core" if spec["source"] == "synthetic" else "random sequential addition"
        )
        info["source"] = f"{kind}, min separation {spec['min_separation_deg']:g} deg"
    info["n_used"] = int(theta.shape[0])
    info["small_sample"] = spec["source"] == "packings" and info["n_available"] < min_fabrics
    info["median_min_separation_deg"] = float(np.median(min_separation_deg(theta)))
    info["mean_anisotropy"] = float(np.mean(grain_anisotropy(theta)))
    return theta, info
