r"""One fitting module for the DEM tables and the theory: :math:`\sigma` of :math:`P_s` and
:math:`\beta` of :math:`P_t` (eq. 5), from samples with optional weights or from their
sufficient statistics.

Forms (normalised):

.. math::

    P_s(s) \propto \cos(\pi s/2)\, e^{-s^2/2\sigma^2} \text{ on } [-1, 1], \qquad
    P_t(t) = \frac{\beta^\beta}{\Gamma(\beta)} t^{\beta-1} e^{-\beta t}
    \quad (t \text{ in units of its mean}).

Estimators (every one returns a :class:`Fit`: ``value`` and ``status``):

- :math:`\sigma`, the two readings of the paper's "standard deviation":
  ``mle`` -- the Gaussian parameter of the form by maximum likelihood (an exponential family in
  :math:`1/\sigma^2`: solves :math:`E_\sigma[s^2] = \langle s^2\rangle`); ``lsq`` -- the same
  parameter by least squares of the bin-averaged form on the density histogram (:data:`S_BINS`);
  ``sd`` -- the standard deviation of ``s`` itself (no form; the paper's wording);
- :math:`\beta`: ``mle`` (Gamma shape with mean 1, :math:`\ln\beta - \psi(\beta) =
  \ln\langle t\rangle - \langle\ln t\rangle`), ``moments``
  (:math:`\langle t\rangle^2/\mathrm{Var}\,t`),
  ``lsq`` (least squares of the bin-averaged density on the histogram of :math:`t/\langle t\rangle`,
  :data:`T_BINS`, every bin), ``lsq_log`` (the same on :math:`\ln P_t`, populated bins with centres
  :math:`\le` ``TAIL[1]``), ``tail`` (linear least squares of
  :math:`\ln P_t = c + (\beta-1)\ln t - \beta t` on the populated bins with centres in
  :data:`TAIL`, free amplitude).

Out-of-range policy (the same for every estimator): a value at a bound of :data:`SIGMA_BOUNDS` /
:data:`BETA_BOUNDS`, or an equation without a root inside them, is
``Fit(nan, "not fitted (at bound)")`` -- never the bound itself; too few samples
(:data:`MIN_SAMPLES`) or usable bins (3) are ``"not fitted (n = ...)"`` /
``"not fitted (too few bins)"``. Weights (>= 0, e.g. the theory's importance weights) enter every
estimator as sample weights; integer weights are the same as repeated samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import special

SIGMA_ESTIMATORS = ("mle", "lsq", "sd")
BETA_ESTIMATORS = ("mle", "moments", "lsq", "lsq_log", "tail")
#: Search ranges of sigma (the form's parameter and sd) and beta.
SIGMA_BOUNDS = (0.02, 20.0)
BETA_BOUNDS = (0.05, 500.0)
#: Histograms of the least-squares fits: s on [-1, 1], t/<t> on [0, 4].
S_BINS = np.linspace(-1.0, 1.0, 41)
T_BINS = np.linspace(0.0, 4.0, 41)
#: Range of t/<t> of the ``tail`` fit; its upper end also bounds ``lsq_log``.
TAIL = (1.5, 3.5)
#: Fewest samples (or, weighted, fewest samples with positive weight) of any fit.
MIN_SAMPLES = 2

FITTED = "fitted"
AT_BOUND = "not fitted (at bound)"
FEW_BINS = "not fitted (too few bins)"

_GL_X, _GL_W = np.polynomial.legendre.leggauss(1024)
_BIN_X, _BIN_W = np.polynomial.legendre.leggauss(8)


class Fit(NamedTuple):
    """One estimate: ``value`` (NaN unless fitted) and ``status``
    ("fitted" or "not fitted (...)")."""

    value: float
    status: str

    @property
    def fitted(self) -> bool:
        return self.status == FITTED


def _not_fitted(status: str) -> Fit:
    return Fit(float("nan"), status)


def few_samples(n: int) -> Fit:
    return _not_fitted(f"not fitted (n = {int(n)})")


# ----------------------------------------------------------------------------- forms
def _ps_norm_m2(sigma) -> tuple[np.ndarray, np.ndarray]:
    """Normalisation and second moment of cos(pi s/2) exp(-s^2/2 sigma^2) on [-1, 1]."""
    sigma = np.atleast_1d(np.asarray(sigma, dtype=np.float64))
    x = _GL_X[None, :]
    w = _GL_W[None, :] * np.cos(0.5 * np.pi * x) * np.exp(-0.5 * x**2 / sigma[:, None] ** 2)
    norm = w.sum(axis=1)
    return norm, (w * x**2).sum(axis=1) / norm


def ps_density(s, sigma: float) -> np.ndarray:
    r"""The paper's fit form for :math:`P_s`, normalised on :math:`[-1, 1]` (zero outside)."""
    s = np.asarray(s, dtype=np.float64)
    norm = _ps_norm_m2(sigma)[0][0]
    inside = np.abs(s) <= 1.0
    return np.where(inside, np.cos(0.5 * np.pi * s) * np.exp(-0.5 * s**2 / sigma**2) / norm, 0.0)


def pt_density(t, beta: float) -> np.ndarray:
    r"""Eq. (5), normalised, for t in units of its mean (Gamma law of shape and rate beta)."""
    t = np.asarray(t, dtype=np.float64)
    pos = t > 0
    tt = np.where(pos, t, 1.0)
    logp = beta * np.log(beta) - special.gammaln(beta) + (beta - 1.0) * np.log(tt) - beta * tt
    return np.where(pos, np.exp(logp), 0.0)


def ps_bin_average(edges, sigma: float) -> np.ndarray:
    """The P_s form averaged over each bin of ``edges`` (n+1,) (8-point Gauss-Legendre): (n,)."""
    edges = np.asarray(edges, dtype=np.float64)
    half, mid = 0.5 * np.diff(edges), 0.5 * (edges[1:] + edges[:-1])
    x = mid[:, None] + half[:, None] * _BIN_X[None, :]
    return 0.5 * (ps_density(x, sigma) * _BIN_W[None, :]).sum(axis=1)


def pt_bin_average(edges, beta: float) -> np.ndarray:
    """Eq. (5) averaged over each bin of ``edges`` (exact: Gamma CDF differences / width)."""
    edges = np.asarray(edges, dtype=np.float64)
    cdf = special.gammainc(beta, beta * edges)
    return (cdf[1:] - cdf[:-1]) / np.diff(edges)


# ----------------------------------------------------------------------------- from statistics
# Every estimator is vectorised over replicates (arrays of statistics or (R, B) densities), so a
# bootstrap costs a few array passes; the scalar functions are the R = 1 case. Batch functions
# return (values (R,), codes (R,)) with codes indexing CODES (NaN value unless fitted).
CODES = (FITTED, AT_BOUND, FEW_BINS)


def _fit_of(values, codes) -> Fit:
    v, c = float(np.asarray(values).ravel()[0]), int(np.asarray(codes).ravel()[0])
    return Fit(v if c == 0 else float("nan"), CODES[c])


def _bound_codes(v, bounds, rtol: float = 1e-6):
    lo, hi = bounds
    v = np.asarray(v, dtype=np.float64)
    out = ~np.isfinite(v) | (v <= lo * (1 + rtol)) | (v >= hi * (1 - rtol))
    return np.where(out, np.nan, v), out.astype(np.int64)


def _ps_m2_m4(sigma):
    """E[s^2] and E[s^4] of the P_s form for an array of sigma (Gauss-Legendre on [-1, 1])."""
    sigma = np.asarray(sigma, dtype=np.float64)[:, None]
    w = _GL_W[None, :] * np.cos(0.5 * np.pi * _GL_X) * np.exp(-0.5 * _GL_X**2 / sigma**2)
    norm = w.sum(axis=1)
    return (w * _GL_X**2).sum(axis=1) / norm, (w * _GL_X**4).sum(axis=1) / norm


_M2_TABLE: list = []


def _m2_table():
    if not _M2_TABLE:
        lg = np.linspace(np.log(SIGMA_BOUNDS[0]), np.log(SIGMA_BOUNDS[1]), 2001)
        _M2_TABLE.extend([lg, _ps_m2_m4(np.exp(lg))[0]])
    return _M2_TABLE


def sigma_mle_batch(s2):
    r"""``mle`` sigma for an array of :math:`\langle s^2\rangle`: root of
    :math:`E_\sigma[s^2] = \langle s^2\rangle` (table start, Newton in :math:`\ln\sigma`)."""
    s2 = np.atleast_1d(np.asarray(s2, dtype=np.float64))
    lg, m2 = _m2_table()
    inside = np.isfinite(s2) & (s2 > m2[0]) & (s2 < m2[-1])
    x = np.interp(np.where(inside, s2, m2[0]), m2, lg)
    for _ in range(4):  # d E[s^2] / d ln sigma = Var(s^2) / sigma^2
        a, b = _ps_m2_m4(np.exp(x))
        x = np.clip(x - (a - s2) * np.exp(2 * x) / np.maximum(b - a * a, 1e-300), lg[0], lg[-1])
    v, codes = _bound_codes(np.where(inside, np.exp(x), np.nan), SIGMA_BOUNDS)
    return v, codes


def sigma_mle_from_s2(s2: float) -> Fit:
    """``mle`` sigma from <s^2> (none for <s^2> >= 1 - 8/pi^2, or beyond the bounds)."""
    return _fit_of(*sigma_mle_batch(s2))


def sd_batch(m1, m2):
    """``sd``: the standard deviation sqrt(<s^2> - <s>^2) of s (bounds as sigma)."""
    var = np.asarray(m2, dtype=np.float64) - np.asarray(m1, dtype=np.float64) ** 2
    return _bound_codes(np.sqrt(np.where(var > 0, var, np.nan)), SIGMA_BOUNDS)


def sd_from_moments(m1: float, m2: float) -> Fit:
    return _fit_of(*sd_batch(np.atleast_1d(m1), np.atleast_1d(m2)))


def beta_mle_batch(c):
    r"""``mle`` beta for an array of :math:`c = \ln\langle t\rangle - \langle\ln t\rangle`:
    root of :math:`\ln\beta - \psi(\beta) = c` (Minka's start, Newton in :math:`\ln\beta`)."""
    c = np.atleast_1d(np.asarray(c, dtype=np.float64))
    lo, hi = BETA_BOUNDS
    f_lo, f_hi = np.log(lo) - special.digamma(lo), np.log(hi) - special.digamma(hi)
    inside = np.isfinite(c) & (c < f_lo) & (c > f_hi)
    cc = np.where(inside, c, 1.0)
    b = (3 - cc + np.sqrt((cc - 3) ** 2 + 24 * cc)) / (12 * cc)
    x = np.log(np.clip(b, lo, hi))
    for _ in range(8):  # d(ln b - psi(b)) / d ln b = 1 - b psi'(b)
        b = np.exp(x)
        g = np.log(b) - special.digamma(b) - cc
        x = np.clip(x - g / (1 - b * special.polygamma(1, b)), np.log(lo), np.log(hi))
    return _bound_codes(np.where(inside, np.exp(x), np.nan), BETA_BOUNDS)


def beta_mle_from_c(c: float) -> Fit:
    return _fit_of(*beta_mle_batch(c))


def beta_moments_batch(m1, m2):
    """``moments`` beta = <t>^2 / Var t from the first two moments of t (any units)."""
    m1 = np.asarray(m1, dtype=np.float64)
    var = np.asarray(m2, dtype=np.float64) - m1 * m1
    return _bound_codes(
        np.where(var > 0, m1 * m1 / np.where(var > 0, var, 1.0), np.nan), BETA_BOUNDS
    )


def beta_moments_from(m1: float, m2: float) -> Fit:
    return _fit_of(*beta_moments_batch(np.atleast_1d(m1), np.atleast_1d(m2)))


def _ps_bin_average_many(edges, sigma) -> np.ndarray:
    """P_s form averaged over the bins of ``edges`` for an array of sigma: (K, n). When the
    bins tile [-1, 1] the normalisation is the sum of the bin integrals themselves."""
    edges = np.asarray(edges, dtype=np.float64)
    half, mid = 0.5 * np.diff(edges), 0.5 * (edges[1:] + edges[:-1])
    x = (mid[:, None] + half[:, None] * _BIN_X[None, :]).ravel()
    sig = np.asarray(sigma, dtype=np.float64)[:, None]
    g = np.where(np.abs(x) <= 1, np.cos(0.5 * np.pi * x), 0.0) * np.exp(-0.5 * x**2 / sig**2)
    g = (g * np.tile(_BIN_W, mid.size)).reshape(sig.shape[0], mid.size, _BIN_W.size).sum(axis=2)
    g = g * half[None, :]  # bin integrals, unnormalised
    tiles = edges[0] == -1.0 and edges[-1] == 1.0
    norm = g.sum(axis=1) if tiles else _ps_norm_m2(sigma)[0]
    return g / (norm[:, None] * np.diff(edges)[None, :])


def _pt_bin_average_many(edges, beta) -> np.ndarray:
    b = np.asarray(beta, dtype=np.float64)[:, None]
    cdf = special.gammainc(b, b * np.asarray(edges, dtype=np.float64)[None, :])
    return np.diff(cdf, axis=1) / np.diff(edges)[None, :]


_GRID = 401
_GRID_MODELS: dict = {}


def _grid_model(model, bounds, log, compute):
    """The model on the parameter grid, computed once per (model, edges, bounds, log)."""
    key = (model.key, tuple(bounds), log)
    if key not in _GRID_MODELS:
        _GRID_MODELS[key] = compute()
    return _GRID_MODELS[key]


class _Model:
    """A bin-averaged one-parameter form on fixed ``edges``: call with p (K,) -> (K, n)."""

    def __init__(self, fn, edges):
        self.fn, self.edges = fn, np.asarray(edges, dtype=np.float64)
        self.key = (fn.__name__, self.edges.tobytes())

    def __call__(self, p):
        return self.fn(self.edges, p)


def _lsq_batch(model, data, mask, bounds, log: bool = False):
    r"""Least squares of a one-parameter ``model(p (K,)) -> (K, B)`` to ``data`` (R, B) over the
    bins in ``mask`` (R, B), for every row at once: the global minimum over a log grid of
    :data:`_GRID` points in ``bounds``, refined by two parabolic steps. ``log``: fit log model
    to ``data`` (already log). A minimum at a grid end is "at bound"."""
    lg = np.linspace(np.log(bounds[0]), np.log(bounds[1]), _GRID)

    def predict(p):
        m = model(p)
        return np.log(np.maximum(m, 1e-300)) if log else m

    mk = mask.astype(np.float64)
    d = np.where(mask, data, 0.0)
    M = _grid_model(model, bounds, log, lambda: predict(np.exp(lg)))
    sse = (mk * d * d).sum(axis=1)[:, None] - 2 * d @ M.T + mk @ (M * M).T
    j = np.argmin(sse, axis=1)
    at_end = (j == 0) | (j == _GRID - 1)
    jj = np.clip(j, 1, _GRID - 2)
    x, h = lg[jj], lg[1] - lg[0]
    f = np.take_along_axis(sse, np.stack([jj - 1, jj, jj + 1], axis=1), axis=1)
    for step in range(3):
        if step:
            f = np.stack(
                [((predict(np.exp(x + k * h)) - d) ** 2 * mk).sum(axis=1) for k in (-1, 0, 1)],
                axis=1,
            )
        den = f[:, 0] - 2 * f[:, 1] + f[:, 2]
        x = x + np.where(den > 0, 0.5 * h * (f[:, 0] - f[:, 2]) / np.where(den > 0, den, 1), 0)
        h = h / 10
    v, codes = _bound_codes(np.exp(x), bounds)
    codes = np.where(at_end, 1, codes)
    return np.where(codes == 0, v, np.nan), codes


def _few(values, codes, enough):
    codes = np.where(enough, codes, 2)
    return np.where(codes == 0, values, np.nan), codes


def sigma_lsq_batch(densities, edges=S_BINS):
    """``lsq`` sigma from P_s density histograms (R, n) on ``edges`` (n+1,): every bin."""
    D = np.atleast_2d(np.asarray(densities, dtype=np.float64))
    ok = np.isfinite(D)
    v, c = _lsq_batch(_Model(_ps_bin_average_many, edges), D, ok, SIGMA_BOUNDS)
    return _few(v, c, ok.sum(axis=1) >= 3)


def sigma_lsq_from_density(density, edges=S_BINS, sigma0: float | None = None) -> Fit:
    """``lsq`` sigma from one P_s density histogram (n,) on ``edges``."""
    return _fit_of(*sigma_lsq_batch(density, edges))


def beta_density_batch(densities, edges, estimator: str, tail=TAIL):
    """``lsq``, ``lsq_log`` or ``tail`` beta from density histograms of t/<t> (R, n)."""
    D = np.atleast_2d(np.asarray(densities, dtype=np.float64))
    edges = np.asarray(edges, dtype=np.float64)
    c = 0.5 * (edges[1:] + edges[:-1])
    pos = np.isfinite(D) & (D > 0) & (c > 0)[None, :]
    model = _Model(_pt_bin_average_many, edges)
    if estimator == "lsq":
        v, k = _lsq_batch(model, D, np.isfinite(D), BETA_BOUNDS)
        return _few(v, k, pos.sum(axis=1) >= 3)
    if estimator == "lsq_log":
        sel = pos & (c <= tail[1])[None, :]
        v, k = _lsq_batch(model, np.log(np.where(sel, D, 1.0)), sel, BETA_BOUNDS, log=True)
        return _few(v, k, sel.sum(axis=1) >= 3)
    if estimator == "tail":  # ln P + ln t = c0 + beta (ln t - t), per row over its bins
        sel = (pos & ((c >= tail[0]) & (c <= tail[1]))[None, :]).astype(np.float64)
        x = np.log(np.where(c > 0, c, 1.0)) - c
        y = np.log(np.where(pos, D, 1.0)) + np.log(np.where(c > 0, c, 1.0))[None, :]
        n, sx, sy = sel.sum(1), sel @ x, (sel * y).sum(1)
        sxx, sxy = sel @ (x * x), (sel * y * x[None, :]).sum(1)
        den = n * sxx - sx * sx
        b = np.where(den > 0, (n * sxy - sx * sy) / np.where(den > 0, den, 1.0), np.nan)
        return _few(*_bound_codes(b, BETA_BOUNDS), n >= 3)
    raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")


def beta_from_density(density, edges, estimator: str, beta0: float | None = None, tail=TAIL) -> Fit:
    """``lsq``, ``lsq_log`` or ``tail`` beta from one density histogram of t/<t> on ``edges``."""
    return _fit_of(*beta_density_batch(density, edges, estimator, tail))


# ----------------------------------------------------------------------------- from samples
def _clean(x, weights):
    """Finite samples with positive weight, and their weights (None: all 1)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    if weights is None:
        return x[np.isfinite(x)], None
    w = np.asarray(weights, dtype=np.float64).ravel()
    if w.shape != x.shape:
        raise ValueError(f"weights shape {w.shape} differs from samples shape {x.shape}")
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite and non-negative")
    keep = np.isfinite(x) & (w > 0)
    return x[keep], w[keep]


def _mean(x, w):
    return float(np.mean(x)) if w is None else float(np.sum(w * x) / np.sum(w))


def normalise_counts(counts, total, edges) -> np.ndarray:
    """The density normaliser of every histogram in the package (DEM and theory, point
    estimates and bootstrap replicates): bin counts or masses ``counts`` (..., B) out of a
    total ``total`` (scalar, or (...,) one per row) on ``edges`` (B+1,) -> density per unit
    of the variable, ``counts / (total x width)``. Samples outside the edges count in the
    total (a density that misses part of the sample is not renormalised). No special case
    for a zero total: the caller decides (zeros, or NaN under ``np.errstate``)."""
    return counts / (np.asarray(total, dtype=np.float64)[..., None] * np.diff(edges))


def density(x, edges, weights=None) -> np.ndarray:
    """Density histogram: bin mass / (total weight x width) (:func:`normalise_counts`); mass
    outside ``edges`` counts in the total but in no bin."""
    x, w = _clean(x, weights)
    h = np.histogram(x, bins=edges, weights=w)[0]
    tot = x.size if w is None else w.sum()
    return normalise_counts(h, tot, edges) if tot > 0 else np.zeros(len(edges) - 1)


def fit_sigma(s, weights=None, estimator: str = "mle", bins=S_BINS) -> Fit:
    """sigma of P_s by ``estimator`` in :data:`SIGMA_ESTIMATORS` from samples ``s`` (n,)."""
    if estimator not in SIGMA_ESTIMATORS:
        raise ValueError(f"sigma estimator {estimator!r}: choose from {SIGMA_ESTIMATORS}")
    s, w = _clean(s, weights)
    if s.size < MIN_SAMPLES:
        return few_samples(s.size)
    if np.any(np.abs(s) > 1 + 1e-9):
        raise ValueError(f"s outside [-1, 1]: max |s| = {np.abs(s).max()}")
    s2 = _mean(s * s, w)
    if estimator == "sd":
        return sd_from_moments(_mean(s, w), s2)
    if estimator == "mle":
        return sigma_mle_from_s2(s2)
    return sigma_lsq_from_density(density(s, bins, w), bins)


def fit_beta(t, weights=None, estimator: str = "mle", bins=T_BINS, tail=TAIL) -> Fit:
    """beta of eq. (5) by ``estimator`` in :data:`BETA_ESTIMATORS` from loads ``t`` (n,) in
    any units (normalised by their weighted mean; ``mle`` leaves out t <= 0)."""
    if estimator not in BETA_ESTIMATORS:
        raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")
    t, w = _clean(t, weights)
    if t.size < MIN_SAMPLES:
        return few_samples(t.size)
    if np.any(t < 0):
        raise ValueError(f"t must be >= 0, min t = {t.min()}")
    if estimator == "moments":
        return beta_moments_from(_mean(t, w), _mean(t * t, w))
    if estimator == "mle":
        pos = t > 0
        tp, wp = t[pos], (None if w is None else w[pos])
        if tp.size < MIN_SAMPLES:
            return few_samples(tp.size)
        return beta_mle_from_c(np.log(_mean(tp, wp)) - _mean(np.log(tp), wp))
    m = _mean(t, w)
    if not m > 0:
        return _not_fitted(AT_BOUND)
    return beta_from_density(density(t / m, bins, w), bins, estimator, tail=tail)


def fit_all(s, t, weights=None) -> dict[str, dict[str, Fit]]:
    """Every estimator: ``{"sigma": {est: Fit}, "beta": {est: Fit}}`` from samples of one
    population (``s``, ``t`` (n,), optional common ``weights`` (n,))."""
    return {
        "sigma": {e: fit_sigma(s, weights, e) for e in SIGMA_ESTIMATORS},
        "beta": {e: fit_beta(t, weights, e) for e in BETA_ESTIMATORS},
    }


#: The one definition of P_f(0) and of the tail slope (f in units of its mean), for the DEM's
#: samples (:func:`edwards.stats.ensemble.pf_features`,
#: :func:`edwards.stats.bootstrap.force_replicates`) and
#: for any density on bins, the theory's included (:func:`density_features`):
#: ``p0`` -- the intercept at 0 of a least-squares quadratic through the density on the bins
#: below P0_RANGE (samples: bins of width P0_BIN; a density: its own bins, at least three);
#: ``tail_slope`` -- the maximum-likelihood slope of an exponential tail beyond TAIL_START,
#: :math:`-1/\overline{x - x_0}` over :math:`x > x_0` (a density: bin centres weighted by mass).
#: Like for like, theory against DEM, means the DEM's samples binned on the theory's edges
#: (:func:`edwards.report.verdicts.feature_comparison`).
P0_BIN, P0_RANGE = 0.05, 0.4
TAIL_START = 1.5


def density_features(density, edges) -> dict:
    r"""P_f(0) and the exponential tail slope of a density on bins, by the one definition of
    :data:`P0_RANGE` and :data:`TAIL_START` (the DEM's samples use the same definition,
    :func:`edwards.stats.ensemble.pf_features`).

    ``density`` (B,), ``edges`` (B+1,) in units of the mean force. ``p0``: intercept at 0 of a
    least-squares quadratic through the bins whose upper edge is at most :data:`P0_RANGE` (at
    least the first three bins); ``tail_slope``: :math:`-1/\overline{x - x_0}` with the mean
    taken over the bin centres beyond :math:`x_0 =` :data:`TAIL_START` weighted by the bins'
    masses (None if that mass is zero). Returns {``p0``: {value, ci95}, ``tail_slope``:
    {value, ci95}} (intervals None: a density carries no resampling)."""
    p = np.asarray(density, dtype=np.float64)
    e = np.asarray(edges, dtype=np.float64)
    c = 0.5 * (e[1:] + e[:-1])
    k = max(3, int(np.sum(e[1:] <= P0_RANGE + 1e-12)))
    p0 = float(np.polyfit(c[:k], p[:k], 2)[2]) if p.size >= 3 else None
    tail = c > TAIL_START
    mass = p[tail] * np.diff(e)[tail]
    mean = float(np.sum(mass * (c[tail] - TAIL_START)) / mass.sum()) if mass.sum() > 0 else 0.0
    slope = -1.0 / mean if mean > 0 else None
    return {"p0": {"value": p0, "ci95": None}, "tail_slope": {"value": slope, "ci95": None}}
