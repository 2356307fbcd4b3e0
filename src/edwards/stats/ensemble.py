r"""Distributions, fits and their uncertainties for the DEM tables.

Everything the report and the figures need from the ensemble tables
(:func:`edwards.formats.tables.read_tables`):

- :func:`density_histogram` -- probability-density histograms with per-bin standard errors
  from resampling packings;
- :func:`ps_density`, :func:`pt_density` -- the paper's fit forms, normalised;
- :func:`fit_sigma_mle`, :func:`fit_sigma_lsq`, :func:`fit_beta_mle`, :func:`fit_beta_lsq`,
  :func:`fit_beta_moments` -- estimators of :math:`\sigma` and :math:`\beta`;
- :func:`pf_features` -- :math:`P_f(0)`, the peak position and the exponential tail slope;
- :func:`populations` -- the Z populations of the interior grains;
- :func:`distributions` -- every histogram of the paper's figures;
- :func:`dem_summary` -- all of it with bootstrap 95% intervals, as a JSON-able dict.

Populations. The fits and P_s, P_t use the interior (kept) **non-rattler** grains, overall
(key ``"all"``) and by coordination number Z. P_f and P_x use the ``unique`` contact rows of
non-rattler grains (each force-bearing contact once). Forces are normalised by their mean
over the sample at hand, t by its mean within the population at hand (both recomputed in
every bootstrap replicate).

Resampling. Uncertainties come from the bootstrap over packings (seeds) when the sample
holds at least ``min_packings`` packings (default :data:`MIN_PACKINGS`), otherwise over
individual grains (and, independently, contact rows). With fewer than ~5 packings a
bootstrap over packings has too few distinct resamples (3 for 2 packings) to give an
interval; the grain bootstrap then ignores correlations between grains of one packing.
Intervals are percentile intervals (2.5 %, 97.5 %).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from ..formats.fits_json import DEM_FITS_VERSION
from . import bootstrap, fits
from ..base import paper
from ..base.numbers import finite

#: Fewest packings for which the bootstrap resamples packings rather than grains.
MIN_PACKINGS = bootstrap.MIN_PACKINGS  # the resampling rule: bootstrap.resample_packings
#: Bins of the histograms (s on [-1, 1]; t/<t> on [0, 4]; f/<f> and f_x/<f_x> on [0, 6]).
PS_BINS = np.linspace(-1.0, 1.0, 41)
PT_BINS = np.linspace(0.0, 4.0, 41)
PF_BINS = np.linspace(0.0, 6.0, 61)
PX_BINS = np.linspace(0.0, 6.0, 61)
#: Search ranges of the fits (those of :mod:`edwards.stats.fits`).
SIGMA_BOUNDS = fits.SIGMA_BOUNDS
BETA_BOUNDS = fits.BETA_BOUNDS
#: P_f(0): quadratic least-squares extrapolation of the density on bins of width P0_BIN
#: over [0, P0_RANGE) (a straight line is biased by the curvature of P_f near 0); the tail:
#: maximum-likelihood slope of f/<f> beyond TAIL_START. The one definition of both, for the
#: DEM and the theory alike, is :data:`edwards.stats.fits.P0_RANGE` (shared here).
P0_BIN, P0_RANGE, TAIL_START = fits.P0_BIN, fits.P0_RANGE, fits.TAIL_START
#: Peak of P_f: the highest bin of width PEAK_BIN on [0, PEAK_RANGE).
PEAK_BIN, PEAK_RANGE = 0.1, 3.0


# ----------------------------------------------------------------------------- histograms
def _group_codes(groups, n: int) -> tuple[np.ndarray, int]:
    if groups is None:
        return np.zeros(n, np.int64), 1
    _, codes = np.unique(np.asarray(groups), return_inverse=True)
    return codes.ravel(), int(codes.max()) + 1 if n else 0


def density_histogram(
    values,
    bins,
    groups=None,
    *,
    n_resample: int = 200,
    seed: int = 0,
    min_packings: int = MIN_PACKINGS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Probability-density histogram with resampling errors.

    Parameters
    ----------
    values : (n,) samples (non-finite values are ignored).
    bins : (B+1,) bin edges.
    groups : (n,) packing id of each sample (e.g. the seed), or None for one packing.
    n_resample : bootstrap replicates for the standard error.
    seed : seed of the ``numpy.random.Generator``.
    min_packings : resample packings if there are at least this many, else samples.

    Returns
    -------
    centers (B,), density (B,), stderr (B,). The density is normalised by *all* finite
    samples, including those outside the bins,

    .. math:: P_b = \frac{n_b}{n\,\Delta_b},

    so the histogram integrates to the fraction of samples inside the bins. ``stderr`` is the
    standard deviation of :math:`P_b` over bootstrap replicates (packings resampled with
    replacement, or samples when there are fewer than ``min_packings`` packings).
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    bins = np.asarray(bins, dtype=np.float64)
    finite = np.isfinite(values)
    codes, n_groups = _group_codes(
        None if groups is None else np.asarray(groups).ravel()[finite], int(finite.sum())
    )
    v = values[finite]
    widths = np.diff(bins)
    centers = 0.5 * (bins[1:] + bins[:-1])
    nb = widths.size
    if v.size == 0:
        return centers, np.zeros(nb), np.zeros(nb)
    b = np.searchsorted(bins, v, side="right") - 1
    b[v == bins[-1]] = nb - 1
    b = np.where((b >= 0) & (b < nb), b, nb)  # bin nb = outside the range
    counts = np.bincount(codes * (nb + 1) + b, minlength=n_groups * (nb + 1))
    counts = counts.reshape(n_groups, nb + 1)
    totals = counts.sum(axis=1)
    density = fits.normalise_counts(counts[:, :nb].sum(axis=0), v.size, bins)
    rng = np.random.default_rng(seed)
    if bootstrap.resample_packings(n_groups, min_packings):
        m = rng.multinomial(n_groups, np.full(n_groups, 1.0 / n_groups), size=n_resample)
        c = m @ counts[:, :nb]
        t = m @ totals
    else:
        pooled = counts.sum(axis=0)
        c = rng.multinomial(v.size, pooled / v.size, size=n_resample)[:, :nb]
        t = np.full(n_resample, v.size)
    reps = fits.normalise_counts(c, t, bins)
    stderr = reps.std(axis=0, ddof=1) if n_resample > 1 else np.zeros(nb)
    return centers, density, stderr


# ----------------------------------------------------------------------------- estimators
# The fit forms and every estimator live in edwards.stats.fits (shared with the theory); the names
# below are the DEM side's float-valued entry points (NaN where edwards.stats.fits does not fit).
ps_density = fits.ps_density
pt_density = fits.pt_density


def fit_sigma_mle(s) -> float:
    r"""Maximum-likelihood :math:`\sigma` of :func:`ps_density` from raw samples s (n,)
    (:func:`edwards.stats.fits.fit_sigma`, ``mle``); NaN if not fitted (at a bound, n < 2)."""
    return fits.fit_sigma(s, None, "mle").value


def fit_sigma_lsq(s, bins=PS_BINS) -> float:
    r"""Least-squares :math:`\sigma` on the density histogram of s (``edwards.stats.fits``,
    ``lsq``)."""
    return fits.fit_sigma(s, None, "lsq", bins=bins).value


def fit_beta_mle(t) -> float:
    r"""Maximum-likelihood :math:`\beta` of eq. (5) from raw loads t (n,), any units
    (:func:`edwards.stats.fits.fit_beta`, ``mle``; t <= 0 left out); NaN if not fitted."""
    return fits.fit_beta(t, None, "mle").value


def fit_beta_moments(t) -> float:
    r"""Moment estimator :math:`\beta = \bar t^2/\mathrm{Var}(t)` (eq. 5 has variance 1/beta)."""
    return fits.fit_beta(t, None, "moments").value


def fit_beta_lsq(t, bins=PT_BINS) -> float:
    r"""Least-squares :math:`\beta` on the density histogram of :math:`t/\bar t`
    (``edwards.stats.fits``, ``lsq``); NaN if not fitted."""
    return fits.fit_beta(t, None, "lsq", bins=bins).value


def pf_features(forces) -> dict[str, float]:
    r"""Features of :math:`P_f` named by the paper, from contact forces (n,), any units.

    With :math:`x = f/\langle f\rangle`:

    - ``p0``: :math:`P_f(0)`, intercept of a least-squares quadratic through the density on
      bins of width :data:`P0_BIN` over :math:`[0, ` :data:`P0_RANGE` :math:`)`;
    - ``peak``: centre of the highest bin of width :data:`PEAK_BIN` on [0, :data:`PEAK_RANGE`)
      (equal to PEAK_BIN/2 if the density is highest at the origin: no interior peak);
    - ``tail_slope``: slope of :math:`\ln P_f` beyond :data:`TAIL_START`, by maximum likelihood
      for an exponential tail, :math:`-1/(\overline{x - x_0})` over :math:`x > x_0`;
    - ``n``, ``n_tail``: sample sizes.
    """
    f = np.asarray(forces, dtype=np.float64)
    f = f[np.isfinite(f)]
    nan = float("nan")
    if f.size < 2 or f.mean() <= 0:
        return {"p0": nan, "peak": nan, "tail_slope": nan, "n": int(f.size), "n_tail": 0}
    x = f / f.mean()
    e0 = np.arange(0.0, P0_RANGE + 1e-12, P0_BIN)
    c0 = np.histogram(x, e0)[0] / (x.size * P0_BIN)
    p0 = float(np.polyfit(0.5 * (e0[1:] + e0[:-1]), c0, 2)[2])
    ep = np.arange(0.0, PEAK_RANGE + 1e-12, PEAK_BIN)
    cp = np.histogram(x, ep)[0]
    peak = float(0.5 * (ep[:-1] + ep[1:])[np.argmax(cp)])
    tail = x[x > TAIL_START] - TAIL_START
    slope = float(-1.0 / tail.mean()) if tail.size >= 2 and tail.mean() > 0 else nan
    return {"p0": p0, "peak": peak, "tail_slope": slope, "n": int(x.size), "n_tail": int(tail.size)}


# ----------------------------------------------------------------------------- populations
def populations(grains: pd.DataFrame) -> dict:
    """Z populations of the grains of a table (which holds interior grains only).

    Returns ``n_interior_grains``, ``n_rattlers``, ``rattler_fraction`` (of interior
    grains), ``n_nonrattlers``, ``mean_Z_nonrattler``, and ``Z_count`` / ``Z_fraction``
    keyed by str(Z) for every Z among interior non-rattlers (fractions of non-rattlers).
    """
    n = int(len(grains))
    ratt = grains["rattler"].to_numpy(bool)
    z = grains["z"].to_numpy(np.int64)[~ratt]
    zs, counts = np.unique(z, return_counts=True)
    nn = int(z.size)
    return {
        "n_interior_grains": n,
        "n_rattlers": int(ratt.sum()),
        "rattler_fraction": float(ratt.mean()) if n else None,
        "n_nonrattlers": nn,
        "mean_Z_nonrattler": float(z.mean()) if nn else None,
        "Z_count": {str(int(k)): int(c) for k, c in zip(zs, counts)},
        "Z_fraction": {str(int(k)): float(c / nn) for k, c in zip(zs, counts)},
    }


def _population_keys(grains: pd.DataFrame) -> list[str]:
    z = grains.loc[~grains["rattler"].to_numpy(bool), "z"].to_numpy(np.int64)
    return ["all"] + [str(k) for k in sorted(set(np.unique(z).tolist()) | set(paper.Z_POPULATIONS))]


def force_rows(grains: pd.DataFrame, contacts: pd.DataFrame) -> np.ndarray:
    """Mask of the contact rows used by P_f and P_x: unique rows of non-rattler grains."""
    key = pd.MultiIndex.from_arrays([grains["seed"].to_numpy(), grains["grain"].to_numpy()])
    ratt = pd.Series(grains["rattler"].to_numpy(bool), index=key)
    ckey = pd.MultiIndex.from_arrays([contacts["seed"].to_numpy(), contacts["grain"].to_numpy()])
    r = ratt.reindex(ckey).to_numpy()
    if pd.isna(r).any():
        raise ValueError("contacts table holds rows of grains that are not in the grains table")
    return contacts["unique"].to_numpy(bool) & ~r.astype(bool)


def distributions(
    grains: pd.DataFrame,
    contacts: pd.DataFrame,
    *,
    n_resample: int = 200,
    seed: int = 0,
    min_packings: int = MIN_PACKINGS,
) -> dict:
    """Every histogram of the paper's figures, as JSON-able lists.

    Keys: ``P_f`` (f/<f>), ``P_x`` (f_x/<f_x>), each ``{"centers", "density", "stderr",
    "n"}``; ``P_s`` and ``P_t`` (t/<t> within the population) keyed by ``"all"`` and str(Z),
    each the same mapping. Groups for the errors are the seeds.
    """

    def pack(c, d, e, n):
        return {"centers": c.tolist(), "density": d.tolist(), "stderr": e.tolist(), "n": int(n)}

    kw = dict(n_resample=n_resample, seed=seed, min_packings=min_packings)
    out = {}
    rows = force_rows(grains, contacts)
    cs = contacts.loc[rows]
    for name, col, bins in (("P_f", "force", PF_BINS), ("P_x", "f_x", PX_BINS)):
        v = cs[col].to_numpy(np.float64)
        v = v / v.mean() if v.size and v.mean() > 0 else v
        out[name] = pack(*density_histogram(v, bins, cs["seed"].to_numpy(), **kw), v.size)
    nr = grains.loc[~grains["rattler"].to_numpy(bool)]
    out["P_s"], out["P_t"] = {}, {}
    for key in _population_keys(grains):
        g = nr if key == "all" else nr.loc[nr["z"].to_numpy() == int(key)]
        seeds = g["seed"].to_numpy()
        out["P_s"][key] = pack(*density_histogram(g["s"].to_numpy(), PS_BINS, seeds, **kw), len(g))
        t = g["t"].to_numpy(np.float64)
        t = t / t.mean() if t.size and t.mean() > 0 else t
        out["P_t"][key] = pack(*density_histogram(t, PT_BINS, seeds, **kw), len(g))
    return out


# ----------------------------------------------------------------------------- bootstrap
class _Resampler:
    """Joint bootstrap of grain rows and contact rows: whole packings, or single rows."""

    def __init__(self, grain_seeds, contact_seeds, rng, min_packings):
        self.rng = rng
        seeds = np.unique(np.concatenate([grain_seeds, contact_seeds]))
        self.by_packing = bootstrap.resample_packings(seeds.size, min_packings)
        self.ng, self.nc = len(grain_seeds), len(contact_seeds)
        if self.by_packing:
            self.seeds = seeds
            self.g_idx = self._split(grain_seeds, seeds)
            self.c_idx = self._split(contact_seeds, seeds)

    @staticmethod
    def _split(values, seeds):
        code = np.searchsorted(seeds, values)
        order = np.argsort(code, kind="stable")
        bounds = np.cumsum(np.bincount(code, minlength=seeds.size))[:-1]
        return np.split(order, bounds)

    def draw(self) -> tuple[np.ndarray, np.ndarray]:
        if self.by_packing:
            pick = self.rng.integers(0, self.seeds.size, self.seeds.size)
            return (
                np.concatenate([self.g_idx[k] for k in pick]),
                np.concatenate([self.c_idx[k] for k in pick]),
            )
        gi = self.rng.integers(0, self.ng, self.ng) if self.ng else np.zeros(0, np.int64)
        ci = self.rng.integers(0, self.nc, self.nc) if self.nc else np.zeros(0, np.int64)
        return gi, ci


def bootstrap_interval(
    values,
    estimator: Callable[[np.ndarray], float],
    groups=None,
    *,
    n_bootstrap: int = 1000,
    seed: int = 0,
    min_packings: int = MIN_PACKINGS,
) -> tuple[float, list[float] | None]:
    """Estimate and bootstrap 95% percentile interval of ``estimator(values)``.

    ``values`` (n,), ``groups`` (n,) packing ids or None. Packings are resampled with
    replacement when there are at least ``min_packings`` of them, values otherwise.
    Returns ``(estimate, [lo, hi])``; the interval is None if fewer than 2 replicates are
    finite. Replicates where the estimator gives NaN are left out.
    """
    values = np.asarray(values)
    groups = np.zeros(values.shape[0], np.int64) if groups is None else np.asarray(groups)
    res = _Resampler(groups, groups[:0], np.random.default_rng(seed), min_packings)
    reps = np.array([estimator(values[res.draw()[0]]) for _ in range(n_bootstrap)], float)
    return float(estimator(values)), bootstrap.ci95(reps)


def _estimate(fit: "fits.Fit", reps, n: int, min_samples: int) -> dict:
    """One estimator's entry: ``value``, ``ci95``, ``n``, ``status`` (value null unless fitted)."""
    if n < min_samples:
        return {"value": None, "ci95": None, "n": n, "status": f"not fitted (n = {n})"}
    if not fit.fitted:
        return {"value": None, "ci95": None, "n": n, "status": fit.status}
    return {"value": float(fit.value), "ci95": bootstrap.ci95(reps), "n": n, "status": "fitted"}


def _bootstrap_tables(grains, contacts, frows, keys, n_bootstrap, rng, min_packings):
    """Replicates of every estimator per population and of the P_f features
    (edwards.stats.bootstrap:
    sufficient statistics per packing, or per grain / contact row with few packings)."""
    g_seed, c_seed = grains["seed"].to_numpy(), contacts["seed"].to_numpy()
    seeds = np.unique(np.concatenate([g_seed, c_seed]))
    by_packing = bootstrap.resample_packings(seeds.size, min_packings)
    if by_packing:
        g_code, c_code, ng, nc = (
            np.searchsorted(seeds, g_seed),
            np.searchsorted(seeds, c_seed),
            seeds.size,
            seeds.size,
        )
    else:
        g_code, c_code, ng, nc = (
            np.arange(len(grains)),
            np.arange(len(contacts)),
            len(grains),
            len(contacts),
        )
    draws = bootstrap.draw(ng, nc, n_bootstrap, rng, by_packing)
    ratt, z = grains["rattler"].to_numpy(bool), grains["z"].to_numpy(np.int64)
    s, t = grains["s"].to_numpy(np.float64), grains["t"].to_numpy(np.float64)
    reps = {}
    for key in keys:
        m = ~ratt if key == "all" else (~ratt) & (z == int(key))
        u = bootstrap.population_units(s[m], t[m], g_code[m], ng, cumulative=by_packing)
        reps[key] = bootstrap.population_replicates(u, draws.grains)
    fu = bootstrap.force_units(
        contacts["force"].to_numpy(np.float64)[frows], c_code[frows], nc, cumulative=by_packing
    )
    pf = bootstrap.force_replicates(
        fu,
        draws.contacts,
        p0_bin=P0_BIN,
        p0_range=P0_RANGE,
        peak_bin=PEAK_BIN,
        peak_range=PEAK_RANGE,
        tail_start=TAIL_START,
    )
    return reps, pf, by_packing


def _paper(q: str, key: str) -> float:
    return paper.beta(key) if q == "beta" else paper.sigma(key)


def _population_entries(point, reps, n, key, min_samples, mean_z) -> dict:
    """The ``sigma``, ``sigma_sd`` and ``beta`` entries of one population (dem_summary)."""
    est = {
        q: {e: _estimate(point[q][e], reps[f"{q}_{e}"], n, min_samples) for e in point[q]}
        for q in ("sigma", "beta")
    }
    out = {}
    for q in ("sigma", "beta"):
        head = est[q]["mle"]
        e = {
            **head,
            "method": "mle",
            "paper": _paper(q, key),
            "lsq": {
                "value": est[q]["lsq"]["value"] if head["value"] is not None else None,
                "ci95": est[q]["lsq"]["ci95"] if head["value"] is not None else None,
            },
            "estimators": est[q],
        }
        if q == "beta":
            e["moments"] = {"value": est[q]["moments"]["value"], "ci95": est[q]["moments"]["ci95"]}
            if key == "all":
                e["paper_2Z_minus_4"] = finite(2.0 * mean_z - 4.0) if mean_z is not None else None
                e["paper_note"] = (
                    "the paper gives beta = 5 for t/<t> over all grains from the "
                    "theory (eq. 5) and beta = 2Z - 4 per Z population of the DEM; "
                    "'paper' holds 5, 'paper_2Z_minus_4' uses <Z> of non-rattlers"
                )
        out[q] = e
    out["sigma_sd"] = {**est["sigma"]["sd"], "paper": _paper("sigma", key)}
    return out


def _pf_entry(pf: dict, reps: dict) -> dict:
    """The ``pf_features`` entry of dem_summary: point values, intervals, definitions."""
    ci_p0 = bootstrap.ci95(reps["p0"])
    return {
        "p0": {"value": finite(pf["p0"]), "ci95": ci_p0},
        "p0_positive": bool(ci_p0 is not None and ci_p0[0] > 0),
        "peak": {"value": finite(pf["peak"]), "ci95": bootstrap.ci95(reps["peak"])},
        "tail_slope": {
            "value": finite(pf["tail_slope"]),
            "ci95": bootstrap.ci95(reps["tail_slope"]),
        },
        "n_contacts": int(pf["n"]),
        "n_tail": int(pf["n_tail"]),
        "p0_fit_range": [0.0, P0_RANGE],
        "p0_bin": P0_BIN,
        "peak_bin": PEAK_BIN,
        "tail_start": TAIL_START,
        "units": "f / <f> over unique contact rows of non-rattler interior grains",
    }


def dem_summary(
    grains: pd.DataFrame,
    contacts: pd.DataFrame,
    *,
    n_bootstrap: int = 1000,
    seed: int = 0,
    min_samples: int = 20,
    min_packings: int = MIN_PACKINGS,
    histograms: bool = True,
) -> dict:
    r"""Everything the report needs from the DEM tables, as a plain JSON-able dict.

    Parameters
    ----------
    grains, contacts : tables from :func:`edwards.formats.tables.read_tables` (interior grains
        only).
    n_bootstrap : bootstrap replicates for the 95% intervals and histogram errors.
    seed : seed of the ``numpy.random.Generator`` (same seed, same numbers).
    min_samples : a population with fewer grains is "not fitted (n = ...)".
    min_packings : resample packings if the tables hold at least this many, else grains.
    histograms : include :func:`distributions` under ``"histograms"``.

    Returns
    -------
    dict (``format_version`` :data:`DEM_FITS_VERSION`; README, "Fits") with

    - ``n_packings``, ``seeds``, ``resampled`` ("packings" or "grains"), ``n_bootstrap``;
    - ``n_interior_grains``, ``n_rattlers``, ``rattler_fraction``, ``n_nonrattlers``,
      ``mean_Z_nonrattler``, ``Z_count`` and ``Z_fraction`` {str(Z): ...};
    - ``sigma`` (the Gaussian parameter of the paper's P_s form, sigma_form) and ``beta``:
      {key: entry} for key "all" and str(Z) of every Z among non-rattlers (always "3", "4",
      "5"). Entry: ``value`` (maximum likelihood), ``ci95``, ``n``, ``status``, ``method``
      "mle", ``paper``, ``lsq`` {``value``, ``ci95``}, and ``estimators`` {name: {``value``,
      ``ci95``, ``n``, ``status``}} for every estimator of :mod:`edwards.stats.fits` (sigma:
      ``mle``, ``lsq``, ``sd``; beta: ``mle``, ``moments``, ``lsq``, ``lsq_log``, ``tail``). beta
      entries also carry ``moments`` {``value``, ``ci95``} and, for "all",
      ``paper_2Z_minus_4`` with a ``paper_note``;
    - ``sigma_sd``: {key: {``value``, ``ci95``, ``n``, ``status``, ``paper``}}, the standard
      deviation of s (the paper's other reading of sigma);
    - ``pf_features``: {``p0``, ``peak``, ``tail_slope``} each {``value``, ``ci95``}, plus
      ``n_contacts``, ``n_tail``, the definitions and ``p0_positive``;
    - ``histograms``: :func:`distributions` (if requested); ``settings``: bins and bounds.

    Point estimates are fitted on the samples; intervals come from bootstrap replicates
    computed from per-packing (or per-grain) sufficient statistics (:mod:`edwards.stats.bootstrap`).
    Every number is a Python float/int; a value that cannot be estimated is null (never NaN).
    """
    if len(grains) == 0:
        raise ValueError("dem_summary: the grains table is empty")
    rng = np.random.default_rng(seed)
    pops = populations(grains)
    keys = _population_keys(grains)
    ratt, z = grains["rattler"].to_numpy(bool), grains["z"].to_numpy(np.int64)
    frows = force_rows(grains, contacts)
    reps, pf_reps, by_packing = _bootstrap_tables(
        grains, contacts, frows, keys, n_bootstrap, rng, min_packings
    )
    entries = {}
    for key in keys:
        m = ~ratt if key == "all" else (~ratt) & (z == int(key))
        point = fits.fit_all(
            grains["s"].to_numpy(np.float64)[m], grains["t"].to_numpy(np.float64)[m]
        )
        entries[key] = _population_entries(
            point, reps[key], int(m.sum()), key, min_samples, pops["mean_Z_nonrattler"]
        )
    pf = pf_features(contacts["force"].to_numpy(np.float64)[frows])
    g_seed = grains["seed"].to_numpy()
    out = {
        "format_version": DEM_FITS_VERSION,
        "n_packings": int(np.unique(g_seed).size),
        "seeds": [int(s) for s in np.unique(g_seed)],
        "resampled": "packings" if by_packing else "grains",
        "n_bootstrap": int(n_bootstrap),
        "bootstrap_seed": int(seed),
        "min_samples": int(min_samples),
        **pops,
        **{q: {k: entries[k][q] for k in keys} for q in ("sigma", "sigma_sd", "beta")},
        "pf_features": _pf_entry(pf, pf_reps),
        "settings": {
            "ps_bins": PS_BINS.tolist(),
            "pt_bins": PT_BINS.tolist(),
            "pf_bins": PF_BINS.tolist(),
            "px_bins": PX_BINS.tolist(),
            "fit_s_bins": fits.S_BINS.tolist(),
            "fit_t_bins": fits.T_BINS.tolist(),
            "tail_range": list(fits.TAIL),
            "sigma_bounds": list(SIGMA_BOUNDS),
            "beta_bounds": list(BETA_BOUNDS),
            "min_packings": int(min_packings),
        },
    }
    if histograms:
        out["histograms"] = distributions(
            grains, contacts, n_resample=max(n_bootstrap, 2), seed=seed, min_packings=min_packings
        )
    return out
