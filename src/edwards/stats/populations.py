r"""The DEM's populations as samples, and the moments of s and of the loads with bootstrap
intervals: the statistics the report's verdicts and its section away from isotropy start from.

A population is "all" (every interior non-rattler) or str(Z) (the interior non-rattlers with
Z contacts). :func:`dem_samples` gives each population's values of s, t, f (and the force
components) with the packing (seed) of each value; :func:`dem_moments` the mean of s per
population and :math:`\langle w_x\rangle/\langle w_y\rangle` with 95% bootstrap intervals
(:mod:`edwards.stats.bootstrap`). Tables: :func:`edwards.formats.tables.read_tables`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..base import paper
from . import bootstrap
from .distances import per_force_name

#: Populations of the moment table: all interior non-rattlers and the paper's Z = 3, 4, 5.
POPULATIONS = ("all", *(str(z) for z in paper.Z_POPULATIONS))


class Sample(NamedTuple):
    """Samples of one population: ``values`` (n,), ``groups`` (n,) packing ids (None: one
    packing), ``weights`` (n,) >= 0 (None: all 1)."""

    values: np.ndarray
    groups: np.ndarray | None = None
    weights: np.ndarray | None = None


def dem_samples(grains, contacts, components: Sequence[str] = ()) -> dict[str, dict[str, Sample]]:
    """The DEM's populations as :class:`Sample` s with the packing (seed) of each value:
    ``{"P_s": {key: s}, "P_t": {key: t}, "P_f": {key: f}}`` for key "all" and str(Z) of every Z
    among interior non-rattlers, and ``"P_fx"``, ``"P_fy"`` for the force ``components`` given
    ("x", "y"). P_s, P_t: the grains (t in any units: the families normalise it); P_f and the
    components: "all" = the unique contact rows of non-rattlers (each contact once), str(Z) =
    the contact rows of the grains with that Z; forces and components in units of each
    population's mean force. (:func:`edwards.stats.distances.dem_shape_samples` is the "all"
    population alone, in the theory's units, for the shape distances.)"""
    import pandas as pd

    from .ensemble import force_rows

    nr = ~grains["rattler"].to_numpy(bool)
    z, seed = grains["z"].to_numpy(np.int64), grains["seed"].to_numpy()
    s, t = grains["s"].to_numpy(np.float64), grains["t"].to_numpy(np.float64)
    keys = ["all"] + [str(k) for k in np.unique(z[nr])]
    out = {"P_s": {}, "P_t": {}, "P_f": {}, **{per_force_name(c): {} for c in components}}
    key = pd.MultiIndex.from_arrays([seed, grains["grain"].to_numpy()])
    ckey = pd.MultiIndex.from_arrays([contacts["seed"].to_numpy(), contacts["grain"].to_numpy()])
    cz = pd.Series(np.where(nr, z, -1), index=key).reindex(ckey).to_numpy()
    f, cs = contacts["force"].to_numpy(np.float64), contacts["seed"].to_numpy()
    comp = {c: contacts[f"f_{c}"].to_numpy(np.float64) for c in components}
    uniq = force_rows(grains, contacts)
    for k in keys:
        m = nr if k == "all" else nr & (z == int(k))
        out["P_s"][k] = Sample(s[m], seed[m])
        out["P_t"][k] = Sample(t[m], seed[m])
        cm = uniq if k == "all" else cz == int(k)
        fv = f[cm]
        unit = fv.mean() if fv.size and fv.mean() > 0 else 1.0
        out["P_f"][k] = Sample(fv / unit, cs[cm])
        for c, v in comp.items():
            out[per_force_name(c)][k] = Sample(v[cm] / unit, cs[cm])
    return out


def loads(grains) -> tuple[np.ndarray, np.ndarray]:
    """w_x, w_y (n,) of every row of the grains table: its columns, or from t and s
    (w = t (1 +- s) / 2, eq. (1) of the paper's variables)."""
    if "w_x" in grains and "w_y" in grains:
        return grains["w_x"].to_numpy(np.float64), grains["w_y"].to_numpy(np.float64)
    t, s = grains["t"].to_numpy(np.float64), grains["s"].to_numpy(np.float64)
    return 0.5 * t * (1 + s), 0.5 * t * (1 - s)


def dem_moments(
    grains, *, n_bootstrap: int = 200, seed: int = 0, min_packings: int = bootstrap.MIN_PACKINGS
) -> dict:
    r"""The DEM's mean of s per population and its
    :math:`\langle w_x\rangle/\langle w_y\rangle`, with bootstrap 95% intervals.

    ``grains``: the interior grains table (:func:`edwards.formats.tables.read_tables`); rattlers are
    left out. Resampling units: packings when there are at least ``min_packings``, grains
    otherwise (:func:`edwards.stats.bootstrap.resample_packings`);
    ``numpy.random.default_rng(seed)``.
    Returns ``{"mean_s": {population: {value, ci95, n}}, "ratio": {value, ci95, n}}`` with
    populations :data:`POPULATIONS` (value None without grains); the ratio is
    :math:`\sum w_x / \sum w_y` over all interior non-rattlers (dimensionless).
    """
    nr = ~grains["rattler"].to_numpy(bool)
    s = grains["s"].to_numpy(np.float64)[nr]
    z = grains["z"].to_numpy(np.int64)[nr]
    wx, wy = (w[nr] for w in loads(grains))
    seeds = grains["seed"].to_numpy()[nr]
    useeds = np.unique(seeds)
    by_packing = bootstrap.resample_packings(useeds.size, min_packings)
    codes = np.searchsorted(useeds, seeds) if by_packing else np.arange(s.size)
    n_units = useeds.size if by_packing else s.size
    W = bootstrap.draw(n_units, 0, int(n_bootstrap), np.random.default_rng(seed), by_packing).grains

    def unit_sums(values, mask):
        return np.bincount(codes[mask], weights=values[mask], minlength=n_units)

    out = {"mean_s": {}}
    for key in POPULATIONS:
        m = np.ones(s.size, bool) if key == "all" else z == int(key)
        n = int(m.sum())
        if n == 0:
            out["mean_s"][key] = {"value": None, "ci95": None, "n": 0}
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            reps = (W @ unit_sums(s, m)) / (W @ unit_sums(np.ones(s.size), m))
        out["mean_s"][key] = {"value": float(s[m].mean()), "ci95": bootstrap.ci95(reps), "n": n}
    every = np.ones(s.size, bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        reps = (W @ unit_sums(wx, every)) / (W @ unit_sums(wy, every))
    out["ratio"] = {
        "value": float(wx.sum() / wy.sum()) if s.size else None,
        "ci95": bootstrap.ci95(reps),
        "n": int(s.size),
    }
    return out
