r"""Bootstrap of the DEM fits from sufficient statistics (per packing or per grain).

Every estimator of :mod:`edwards.stats.fits` depends on a population's samples only through a few
sums (counts, :math:`\sum s`, :math:`\sum s^2`, :math:`\sum t`, :math:`\sum t^2`,
:math:`\sum\ln t`) and histograms. They are computed once per resampling unit (a packing, or a
grain when the tables hold fewer than ``min_packings`` packings); a bootstrap replicate is a
vector of unit multiplicities ``W`` (R, U), so its statistics are ``W @ unit_stats`` and every
estimator runs vectorised over the replicates (:func:`population_replicates`).

Histograms in units of each replicate's own mean (``t/<t>``, ``f/<f>``): with packing units,
from per-packing cumulative fine histograms of the raw values (:data:`N_FINE` bins on
``[0, FINE_RANGE x`` the sample's mean ``]``) interpolated at the scaled edges and rounded to
whole counts; with grain units, counted exactly. The ``s`` histogram is exact (fixed bins).
Maximum-likelihood and moment estimates are therefore those of the refit-from-samples path
(:func:`raw_population_replicates`) to rounding; the histogram-based ones differ only where a
sample lies inside the fine bin of a scaled edge.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import sparse

from . import fits

#: Fewest packings for which a bootstrap resamples whole packings (the independent units);
#: with fewer it resamples single rows (grains, contact rows or values) and says so.
MIN_PACKINGS = 5


def resample_packings(n_packings: int, min_packings: int = MIN_PACKINGS) -> bool:
    """The resampling rule of every bootstrap of the DEM (fits, histograms' error bars,
    moments, shape distances): whole packings when there are at least ``min_packings``,
    single rows otherwise."""
    return int(n_packings) >= int(min_packings)


def ci95(replicates) -> list[float] | None:
    """The 95% percentile interval ``[2.5th, 97.5th percentile]`` of bootstrap
    ``replicates`` (any shape, flattened; non-finite ones left out), or None with fewer than
    two finite ones: the one interval rule of every bootstrap of the report."""
    r = np.asarray(replicates, dtype=np.float64).ravel()
    r = r[np.isfinite(r)]
    return None if r.size < 2 else [float(v) for v in np.percentile(r, [2.5, 97.5])]


#: Fine bins of the per-packing cumulative t and f histograms, on [0, FINE_RANGE x the mean].
N_FINE = 50_000
FINE_RANGE = 5.0


class Scaled(NamedTuple):
    """Raw values of one sample kind (t of a population, or contact forces), ready to be
    histogrammed in units of each replicate's mean: per-packing cumulative fine counts and
    sums (``cum_n``, ``cum_x``: (U, N_FINE + 1), packing units), or the samples themselves
    (``x``, ``codes``: grain units, counted exactly)."""

    cum_n: np.ndarray | None
    cum_x: np.ndarray | None
    width: float
    x: np.ndarray
    codes: np.ndarray


class Units(NamedTuple):
    """Sufficient statistics of one population per resampling unit (U units)."""

    sums: np.ndarray  # (U, 7): n, n(t > 0), sum s, sum s^2, sum t, sum t^2, sum ln t
    hs: sparse.csr_matrix  # (U, len(S_BINS) - 1) counts of s in fits.S_BINS
    t: Scaled


class ForceUnits(NamedTuple):
    """Sufficient statistics of the contact forces per resampling unit."""

    sums: np.ndarray  # (U, 2): n, sum f
    f: Scaled


def _scaled(x, codes, n_units: int, cumulative: bool) -> Scaled:
    x = np.asarray(x, dtype=np.float64)
    mean = x.mean() if x.size and x.mean() > 0 else 1.0
    width = FINE_RANGE * mean / N_FINE
    if not cumulative:
        return Scaled(None, None, width, x, np.asarray(codes))
    b = np.minimum((x / width).astype(np.int64), N_FINE - 1)
    shape = (n_units, N_FINE)
    hn = sparse.csr_matrix((np.ones(x.size), (codes, b)), shape=shape).toarray()
    hx = sparse.csr_matrix((x, (codes, b)), shape=shape).toarray()
    pad = np.zeros((n_units, 1))
    return Scaled(
        np.concatenate([pad, np.cumsum(hn, axis=1)], axis=1),
        np.concatenate([pad, np.cumsum(hx, axis=1)], axis=1),
        width,
        x,
        codes,
    )


def population_units(s, t, codes, n_units: int, cumulative: bool = True) -> Units:
    """:class:`Units` of one population: samples ``s``, ``t`` (n,) and the unit of each (n,);
    ``cumulative``: packing units (fine cumulative histograms) rather than grain units."""
    s, t = np.asarray(s, dtype=np.float64), np.asarray(t, dtype=np.float64)
    pos = t > 0
    lt = np.where(pos, np.log(np.where(pos, t, 1.0)), 0.0)
    cols = (np.ones_like(t), pos.astype(np.float64), s, s * s, t, t * t, lt)
    sums = np.stack([np.bincount(codes, weights=c, minlength=n_units) for c in cols], axis=1)
    nb = fits.S_BINS.size - 1
    sb = np.clip(np.searchsorted(fits.S_BINS, s, side="right") - 1, 0, nb - 1)
    hs = sparse.csr_matrix((np.ones(s.size), (codes, sb)), shape=(n_units, nb))
    return Units(sums, hs, _scaled(t, codes, n_units, cumulative))


def force_units(f, codes, n_units: int, cumulative: bool = True) -> ForceUnits:
    """:class:`ForceUnits` of the contact forces ``f`` (n,) with the unit of each (n,)."""
    f = np.asarray(f, dtype=np.float64)
    sums = np.stack(
        [np.bincount(codes, minlength=n_units), np.bincount(codes, weights=f, minlength=n_units)],
        axis=1,
    ).astype(float)
    return ForceUnits(sums, _scaled(f, codes, n_units, cumulative))


def _below(sc: Scaled, W, x):
    """Replicate counts and sums of the values below ``x`` (R, K): ``(n, sum)``, each (R, K).
    Packing units: the fine cumulative of every packing interpolated at ``x`` (counts rounded
    to whole numbers), weighted by the multiplicities; grain units: exact."""
    if sc.cum_n is None:
        Wc = W[:, sc.codes]  # (R, n)
        n, sm = np.empty(x.shape), np.empty(x.shape)
        for k in range(x.shape[1]):
            ind = sc.x[None, :] < x[:, k : k + 1]  # (R, n)
            n[:, k], sm[:, k] = (Wc * ind).sum(axis=1), (Wc * ind * sc.x).sum(axis=1)
        return n, sm
    u = np.clip(np.nan_to_num(x / sc.width, nan=0.0, posinf=N_FINE), 0, N_FINE)
    i = np.minimum(u.astype(np.int64), N_FINE - 1)
    fr = (u - i)[None]

    def at(C):
        return np.einsum("ru,urk->rk", W, C[:, i] + fr * (C[:, i + 1] - C[:, i]))

    return np.rint(at(sc.cum_n)), at(sc.cum_x)


def _rescaled_density(sc: Scaled, W, mean, n, edges):
    """Density histogram of value/mean on ``edges`` for every replicate: (R, len(edges)-1)."""
    cq = _below(sc, W, mean[:, None] * edges[None, :])[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        return fits.normalise_counts(np.diff(cq, axis=1), n, edges)


def population_replicates(u: Units, W) -> dict[str, np.ndarray]:
    """Every estimator of :mod:`edwards.stats.fits` for every replicate: ``{"sigma_<est>",
    "beta_<est>": (R,)}`` (NaN where not fitted). ``W`` (R, U) unit multiplicities."""
    W = np.asarray(W, dtype=np.float64)
    S = W @ u.sums
    n, npos = S[:, 0], S[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        m_s, m_s2, m_t, m_t2 = S[:, 2] / n, S[:, 3] / n, S[:, 4] / n, S[:, 5] / n
        c = np.log(S[:, 4] / npos) - S[:, 6] / npos
        ds = fits.normalise_counts(np.asarray(u.hs.T @ W.T).T, n, fits.S_BINS)
        dt = _rescaled_density(u.t, W, m_t, n, fits.T_BINS)
    few = n < fits.MIN_SAMPLES
    out = {
        "sigma_mle": fits.sigma_mle_batch(m_s2)[0],
        "sigma_sd": fits.sd_batch(m_s, m_s2)[0],
        "sigma_lsq": fits.sigma_lsq_batch(ds)[0],
        "beta_mle": np.where(npos >= fits.MIN_SAMPLES, fits.beta_mle_batch(c)[0], np.nan),
        "beta_moments": fits.beta_moments_batch(m_t, m_t2)[0],
    }
    for est in ("lsq", "lsq_log", "tail"):
        out[f"beta_{est}"] = fits.beta_density_batch(dt, fits.T_BINS, est)[0]
    return {k: np.where(few, np.nan, v) for k, v in out.items()}


def force_replicates(
    u: ForceUnits, W, *, p0_bin, p0_range, peak_bin, peak_range, tail_start
) -> dict[str, np.ndarray]:
    """P_f features (``p0``, ``peak``, ``tail_slope``; definitions of
    :func:`edwards.stats.ensemble.pf_features`) for every replicate, (R,) each."""
    W = np.asarray(W, dtype=np.float64)
    S = W @ u.sums
    n = S[:, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        m = S[:, 1] / n
        e0 = np.arange(0.0, p0_range + 1e-12, p0_bin)
        d0 = _rescaled_density(u.f, W, m, n, e0)
        X = np.vander(0.5 * (e0[1:] + e0[:-1]), 3)  # quadratic, intercept last
        p0 = (np.linalg.pinv(X) @ d0.T)[2]
        ep = np.arange(0.0, peak_range + 1e-12, peak_bin)
        cp = np.diff(_below(u.f, W, m[:, None] * ep[None, :])[0], axis=1)
        peak = 0.5 * (ep[:-1] + ep[1:])[np.argmax(cp, axis=1)]
        x0 = (tail_start * m)[:, None]
        below_n, below_f = (v[:, 0] for v in _below(u.f, W, x0))
        n_tail = n - below_n
        excess = (S[:, 1] - below_f) / m - tail_start * n_tail
        slope = np.where((n_tail >= 2) & (excess > 0), -n_tail / excess, np.nan)
    ok = n >= 2
    return {
        "p0": np.where(ok, p0, np.nan),
        "peak": np.where(ok, peak, np.nan),
        "tail_slope": np.where(ok, slope, np.nan),
    }


class Draws(NamedTuple):
    """Multiplicities of one bootstrap: grains (R, n_units_g) and contacts (R, n_units_c)."""

    grains: np.ndarray
    contacts: np.ndarray
    by_packing: bool


def draw(grain_units, contact_units, n_bootstrap: int, rng, by_packing: bool) -> Draws:
    """Bootstrap multiplicities: whole packings (one draw shared by grains and contacts) or,
    independently, single grains and single contact rows. ``*_units``: number of units."""
    if by_packing:
        w = rng.multinomial(
            grain_units, np.full(grain_units, 1.0 / grain_units), size=n_bootstrap
        ).astype(np.float64)
        return Draws(w, w, True)

    def single(n):
        if n == 0:
            return np.zeros((n_bootstrap, 0))
        return rng.multinomial(n, np.full(n, 1.0 / n), size=n_bootstrap).astype(np.float64)

    return Draws(single(grain_units), single(contact_units), False)


def raw_population_replicates(s, t, codes, W) -> dict[str, np.ndarray]:
    """Reference path of :func:`population_replicates`: every replicate refitted from its
    samples (each sample repeated by its unit's multiplicity). Slow; used by the tests."""
    s, t = np.asarray(s, dtype=np.float64), np.asarray(t, dtype=np.float64)
    names = [f"sigma_{e}" for e in fits.SIGMA_ESTIMATORS] + [
        f"beta_{e}" for e in fits.BETA_ESTIMATORS
    ]
    out = {k: np.full(len(W), np.nan) for k in names}
    for r, w in enumerate(np.asarray(W)):
        k = w[codes].astype(np.int64)
        res = fits.fit_all(np.repeat(s, k), np.repeat(t, k))
        for q in ("sigma", "beta"):
            for e, f in res[q].items():
                out[f"{q}_{e}"][r] = f.value
    return out


def slope_over_packings(
    populations, estimate, *, n_bootstrap: int = 200, rng=None, min_packings: int = MIN_PACKINGS
) -> dict:
    r"""The slope of an estimate against Z with a bootstrap interval over packings.

    ``populations``: {Z (int): (values (n_Z,), packing ids (n_Z,))}; ``estimate(x, w) ->
    float`` (NaN if not fitted) from samples and weights. The slope is the unweighted least
    squares slope :math:`b = \sum_Z (Z - \bar Z)(\theta_Z - \bar\theta) / \sum_Z (Z - \bar
    Z)^2` over the populations with a finite estimate, so every population counts alike and
    no single one carries it. A replicate draws the packings once (a multinomial over the
    union of the packings, at least ``min_packings`` of them, else over the values of each
    population independently: :func:`resample_packings`), weights every population's
    values by their packing's multiplicity and refits every population: the populations of
    one packing move together, as they do in the data. ``rng``:
    :class:`numpy.random.Generator` (default ``default_rng(0)``).

    Returns {``slope``, ``ci95`` (:func:`ci95`), ``values`` {Z: estimate}, ``n_bootstrap``,
    ``by`` ("packings" or "values")}; ValueError with fewer than two populations."""
    if len(populations) < 2:
        raise ValueError(f"{len(populations)} population(s): a slope needs two")
    rng = np.random.default_rng(0) if rng is None else rng
    zs = sorted(int(z) for z in populations)
    data = {
        z: (np.asarray(populations[z][0], np.float64), np.asarray(populations[z][1])) for z in zs
    }
    seeds = np.unique(np.concatenate([g for _, g in data.values()]))
    by_packing = resample_packings(seeds.size, min_packings)

    def slope(vals):
        z = np.array([k for k in zs if math.isfinite(vals[k])], np.float64)
        v = np.array([vals[k] for k in zs if math.isfinite(vals[k])])
        return (
            float(np.sum((z - z.mean()) * (v - v.mean())) / np.sum((z - z.mean()) ** 2))
            if z.size >= 2
            else float("nan")
        )

    point = {z: float(estimate(x, np.ones(x.size))) for z, (x, _) in data.items()}
    reps = np.empty(int(n_bootstrap))
    for r in range(int(n_bootstrap)):
        if by_packing:
            m = rng.multinomial(seeds.size, np.full(seeds.size, 1.0 / seeds.size))
            w = {z: m[np.searchsorted(seeds, g)].astype(np.float64) for z, (_, g) in data.items()}
        else:
            w = {
                z: rng.multinomial(x.size, np.full(x.size, 1.0 / x.size)).astype(np.float64)
                for z, (x, _) in data.items()
            }
        vals = {}
        for z, (x, _) in data.items():
            keep = w[z] > 0
            vals[z] = float(estimate(x[keep], w[z][keep])) if keep.sum() >= 2 else float("nan")
        reps[r] = slope(vals)
    return {
        "slope": slope(point),
        "ci95": ci95(reps),
        "values": point,
        "n_bootstrap": int(n_bootstrap),
        "by": "packings" if by_packing else "values",
    }
