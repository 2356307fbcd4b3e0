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
  \ln\langle t\rangle - \langle\ln t\rangle`), ``moments`` (:math:`\langle t\rangle^2/\mathrm{Var}\,t`),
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
from scipy import optimize, special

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
    """One estimate: ``value`` (NaN unless fitted) and ``status`` ("fitted" or "not fitted (...)")."""

    value: float
    status: str

    @property
    def fitted(self) -> bool:
        return self.status == FITTED


def _not_fitted(status: str) -> Fit:
    return Fit(float("nan"), status)


def _bounded(v: float, bounds, rtol: float = 1e-6) -> Fit:
    """``v`` as a fit, or "not fitted (at bound)" at or beyond a bound (or non-finite)."""
    lo, hi = bounds
    if not np.isfinite(v) or v <= lo * (1 + rtol) or v >= hi * (1 - rtol):
        return _not_fitted(AT_BOUND)
    return Fit(float(v), FITTED)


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
def sigma_mle_from_s2(s2: float) -> Fit:
    r"""``mle`` sigma from :math:`\langle s^2\rangle`: root of :math:`E_\sigma[s^2] = s^2` in
    :data:`SIGMA_BOUNDS` (none for :math:`\langle s^2\rangle \ge 1 - 8/\pi^2`: at bound)."""
    if not np.isfinite(s2) or s2 <= 0:
        return _not_fitted(AT_BOUND)
    lo, hi = np.log(SIGMA_BOUNDS[0]), np.log(SIGMA_BOUNDS[1])

    def score(log_sigma):
        return _ps_norm_m2(np.exp(log_sigma))[1][0] - s2

    if score(lo) >= 0 or score(hi) <= 0:
        return _not_fitted(AT_BOUND)
    return _bounded(float(np.exp(optimize.brentq(score, lo, hi, xtol=1e-12, rtol=1e-12))),
                    SIGMA_BOUNDS)


def sd_from_moments(m1: float, m2: float) -> Fit:
    """``sd``: the standard deviation sqrt(<s^2> - <s>^2) of s (bounds as sigma)."""
    var = m2 - m1 * m1
    return _bounded(float(np.sqrt(var)) if var > 0 else float("nan"), SIGMA_BOUNDS)


def beta_mle_from_c(c: float) -> Fit:
    r"""``mle`` beta from :math:`c = \ln\langle t\rangle - \langle\ln t\rangle` (> 0):
    root of :math:`\ln\beta - \psi(\beta) = c` in :data:`BETA_BOUNDS`."""
    lo, hi = BETA_BOUNDS
    if not np.isfinite(c) or c <= 0:
        return _not_fitted(AT_BOUND)

    def f(b):
        return np.log(b) - special.digamma(b) - c

    if f(lo) <= 0 or f(hi) >= 0:
        return _not_fitted(AT_BOUND)
    return _bounded(float(optimize.brentq(f, lo, hi, xtol=1e-12, rtol=1e-12)), BETA_BOUNDS)


def beta_moments_from(m1: float, m2: float) -> Fit:
    """``moments`` beta = <t>^2 / Var t from the first two moments of t (any units)."""
    var = m2 - m1 * m1
    return _bounded(m1 * m1 / var if var > 0 else float("nan"), BETA_BOUNDS)


def _curve_fit_log(model, y, p0: float, bounds) -> Fit:
    """Least squares of ``model(log p)`` to ``y`` over log p in log ``bounds``."""
    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    x0 = float(np.clip(np.log(p0), lo + 0.1, hi - 0.1)) if np.isfinite(p0) and p0 > 0 \
        else 0.5 * (lo + hi)
    try:
        popt, _ = optimize.curve_fit(lambda _x, lp: model(lp), np.zeros(y.size), y, p0=[x0],
                                     bounds=(lo, hi))
    except (RuntimeError, ValueError):
        return _not_fitted("not fitted (least squares failed)")
    return _bounded(float(np.exp(popt[0])), bounds)


def sigma_lsq_from_density(density, edges=S_BINS, sigma0: float = 0.25) -> Fit:
    """``lsq`` sigma from a P_s density histogram (n,) on ``edges`` (n+1,): every bin."""
    d = np.asarray(density, dtype=np.float64)
    ok = np.isfinite(d)
    if ok.sum() < 3:
        return _not_fitted(FEW_BINS)
    return _curve_fit_log(lambda lp: ps_bin_average(edges, np.exp(lp))[ok], d[ok], sigma0,
                          SIGMA_BOUNDS)


def beta_from_density(density, edges, estimator: str, beta0: float = 4.0, tail=TAIL) -> Fit:
    """``lsq``, ``lsq_log`` or ``tail`` beta from a density histogram of t/<t> on ``edges``."""
    d = np.asarray(density, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    c = 0.5 * (edges[1:] + edges[:-1])
    pos = np.isfinite(d) & (d > 0) & (c > 0)
    if estimator == "lsq":
        ok = np.isfinite(d)
        if pos.sum() < 3:
            return _not_fitted(FEW_BINS)
        return _curve_fit_log(lambda lp: pt_bin_average(edges, np.exp(lp))[ok], d[ok], beta0,
                              BETA_BOUNDS)
    if estimator == "lsq_log":
        sel = pos & (c <= tail[1])
        if sel.sum() < 3:
            return _not_fitted(FEW_BINS)
        return _curve_fit_log(
            lambda lp: np.log(np.maximum(pt_bin_average(edges, np.exp(lp))[sel], 1e-300)),
            np.log(d[sel]), beta0, BETA_BOUNDS)
    if estimator == "tail":
        sel = pos & (c >= tail[0]) & (c <= tail[1])
        if sel.sum() < 3:
            return _not_fitted(FEW_BINS)
        x, y = c[sel], np.log(d[sel])
        A = np.stack([np.ones_like(x), np.log(x) - x], axis=1)
        coef, *_ = np.linalg.lstsq(A, y + np.log(x), rcond=None)
        return _bounded(float(coef[1]), BETA_BOUNDS)
    raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")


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


def density(x, edges, weights=None) -> np.ndarray:
    """Density histogram: bin mass / (total weight x width); mass outside ``edges`` omitted."""
    x, w = _clean(x, weights)
    h = np.histogram(x, bins=edges, weights=w)[0]
    tot = x.size if w is None else w.sum()
    return h / (tot * np.diff(edges)) if tot > 0 else np.zeros(len(edges) - 1)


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
    mle = sigma_mle_from_s2(s2)
    if estimator == "mle":
        return mle
    return sigma_lsq_from_density(density(s, bins, w), bins,
                                  mle.value if mle.fitted else 0.25)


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
    pos = t > 0
    tp, wp = t[pos], (None if w is None else w[pos])
    mle = (beta_mle_from_c(np.log(_mean(tp, wp)) - _mean(np.log(tp), wp))
           if tp.size >= MIN_SAMPLES else few_samples(tp.size))
    if estimator == "mle":
        return mle
    m = _mean(t, w)
    if not m > 0:
        return _not_fitted(AT_BOUND)
    return beta_from_density(density(t / m, bins, w), bins, estimator,
                             mle.value if mle.fitted else 4.0, tail)


def fit_all(s, t, weights=None) -> dict[str, dict[str, Fit]]:
    """Every estimator: ``{"sigma": {est: Fit}, "beta": {est: Fit}}`` from samples of one
    population (``s``, ``t`` (n,), optional common ``weights`` (n,))."""
    return {"sigma": {e: fit_sigma(s, weights, e) for e in SIGMA_ESTIMATORS},
            "beta": {e: fit_beta(t, weights, e) for e in BETA_ESTIMATORS}}
