"""Fits of sigma (P_s) and beta (P_t) from weighted samples and histograms (theory side)."""

from __future__ import annotations

import numpy as np
from scipy import optimize, special

SIGMA_ESTIMATORS = ("mle", "lsq")
BETA_ESTIMATORS = ("moments", "mle", "lsq", "lsq_log", "tail")
SIGMA_BOUNDS = (1e-3, 1e3)
BETA_BOUNDS = (1e-2, 1e4)
#: The beta estimator compared with the paper's beta = 5.
BETA_PAPER_ESTIMATOR = "lsq_log"


def _wnorm(x, weights):
    x = np.asarray(x, dtype=np.float64).ravel()
    w = np.ones_like(x) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if w.shape != x.shape:
        raise ValueError(f"weights shape {w.shape} differs from samples shape {x.shape}")
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite and non-negative")
    keep = np.isfinite(x) & (w > 0)
    x, w = x[keep], w[keep]
    if w.sum() <= 0:
        raise ValueError("no samples with positive weight")
    return x, w / w.sum()


def ps_density(s, sigma):
    r"""Normalised :math:`P_s(s) = \cos(\pi s/2) e^{-s^2/2\sigma^2}/Z(\sigma)` on [-1, 1]."""
    z = _ps_moments(sigma)[0]
    s = np.asarray(s, dtype=np.float64)
    return np.where(np.abs(s) <= 1, np.cos(np.pi * s / 2) * np.exp(-s ** 2 / (2 * sigma ** 2)),
                    0.0) / z


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _ps_moments(sigma):
    """Z(sigma) and E_sigma[s^2] of the P_s family (Gauss-Legendre on [-1, 1])."""
    g = np.cos(np.pi * _GL_X / 2) * np.exp(-_GL_X ** 2 / (2 * sigma ** 2))
    z = np.sum(_GL_W * g)
    return z, np.sum(_GL_W * g * _GL_X ** 2) / z


def _sigma_from_s2(s2):
    lo, hi = SIGMA_BOUNDS
    f = lambda ls: _ps_moments(np.exp(ls))[1] - s2  # noqa: E731
    if f(np.log(lo)) >= 0:
        return lo
    if f(np.log(hi)) <= 0:
        return hi
    return float(np.exp(optimize.brentq(f, np.log(lo), np.log(hi), xtol=1e-12)))


def fit_sigma(s, weights=None, estimator: str = "mle", bins: int = 40) -> float:
    r"""σ of :math:`P_s(s) \propto \cos(\pi s/2)\exp(-s^2/2\sigma^2)` from weighted samples.

    ``s`` (N,) in [-1, 1] (``s = ±1`` allowed), ``weights`` (N,) >= 0 or None. ``mle``: solves
    :math:`E_\sigma[s^2] = \langle s^2\rangle_w` (the exact MLE of this exponential family);
    ``lsq``: ``scipy.optimize.curve_fit`` of the normalised density to the weighted histogram on
    ``bins`` bins. Clamped to ``SIGMA_BOUNDS`` (the upper bound means P_s is not narrower than
    :math:`\cos(\pi s/2)`).
    """
    s, w = _wnorm(s, weights)
    if np.any(np.abs(s) > 1 + 1e-9):
        raise ValueError(f"s outside [-1, 1]: max |s| = {np.abs(s).max()}")
    s = np.clip(s, -1, 1)
    s2 = float(np.sum(w * s * s))
    sig0 = _sigma_from_s2(s2)
    if estimator == "mle":
        return sig0
    if estimator != "lsq":
        raise ValueError(f"sigma estimator {estimator!r}: choose from {SIGMA_ESTIMATORS}")
    h, e = np.histogram(s, bins=bins, range=(-1, 1), weights=w, density=True)
    return sigma_from_histogram(h, e, sig0)


def sigma_from_histogram(h, edges, sigma0: float = 0.25) -> float:
    """``lsq`` σ from a P_s density histogram ``h`` (n,) on ``edges`` (n+1,) (curve_fit)."""
    c = 0.5 * (edges[1:] + edges[:-1])
    lo, hi = SIGMA_BOUNDS
    sigma0 = float(np.clip(sigma0, 2 * lo, hi / 2))
    try:
        popt, _ = optimize.curve_fit(lambda x, ls: ps_density(x, np.exp(ls)), c, h,
                                     p0=[np.log(sigma0)], bounds=(np.log(lo), np.log(hi)))
        return float(np.exp(popt[0]))
    except (RuntimeError, ValueError):
        return sigma0


def _gamma_logpdf(t, beta):
    return beta * np.log(beta) - special.gammaln(beta) + (beta - 1) * np.log(t) - beta * t


def fit_beta(t, weights=None, estimator: str = "mle", bins: int = 50, t_max: float = 5.0,
             tail=(1.5, 3.5)) -> float:
    r"""β of :math:`P_t(t) \propto t^{\beta-1}e^{-\beta t}` from weighted samples of ``t``.

    ``t`` (N,) > 0 is first normalised by its weighted mean. Estimators (``BETA_ESTIMATORS``):
    ``moments`` :math:`1/\mathrm{Var}\,t`; ``mle`` the Gamma shape with mean 1,
    :math:`\ln\beta - \psi(\beta) = -\langle\ln t\rangle`; ``lsq``, ``lsq_log``, ``tail`` see
    :func:`beta_from_histogram` (histogram of ``bins`` bins on [0, ``t_max``]).
    """
    t, w = _wnorm(t, weights)
    if np.any(t < 0):
        raise ValueError(f"t must be >= 0, min t = {t.min()}")
    tn = t / np.sum(w * t)
    if estimator == "moments":
        var = float(np.sum(w * (tn - 1) ** 2))
        return float(np.clip(1 / var, *BETA_BOUNDS)) if var > 0 else BETA_BOUNDS[1]
    if estimator == "mle":
        pos = tn > 0
        return beta_mle_from_moment(float(np.sum(w[pos] * np.log(tn[pos])) / np.sum(w[pos])))
    if estimator not in BETA_ESTIMATORS:
        raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")
    h, e = np.histogram(tn, bins=bins, range=(0, t_max), weights=w)
    h = h / np.diff(e)  # density per unit t (mass beyond t_max omitted)
    return beta_from_histogram(h, e, estimator, tail=tail)


def beta_mle_from_moment(mean_log_t: float) -> float:
    r"""Gamma-shape MLE with mean 1: root of :math:`\ln\beta - \psi(\beta) = -\langle\ln t\rangle`."""
    target = -mean_log_t
    lo, hi = BETA_BOUNDS
    if not np.isfinite(target) or target <= 0:
        return hi
    f = lambda lb: np.log(np.exp(lb)) - special.digamma(np.exp(lb)) - target  # noqa: E731
    if f(np.log(hi)) > 0:
        return hi
    if f(np.log(lo)) < 0:
        return lo
    return float(np.exp(optimize.brentq(f, np.log(lo), np.log(hi), xtol=1e-12)))


def beta_from_histogram(h, edges, estimator: str, beta0: float = 4.0, tail=(1.5, 3.5)) -> float:
    r"""β from a density histogram of normalised ``t`` (``h`` (n,), ``edges`` (n+1,)).

    ``lsq``: curve_fit of :math:`\beta^\beta t^{\beta-1}e^{-\beta t}/\Gamma(\beta)`, averaged
    over each bin (Gamma CDF differences, so wide bins near t = 0 are not biased), to ``h``;
    ``lsq_log``: the same on :math:`\ln h` over the populated bins with centres
    :math:`t \le` ``tail[1]`` (a fixed range, so the estimate does not drift as larger samples
    populate thinner tail bins); ``tail``: least squares of
    :math:`c + (\beta-1)\ln t - \beta t` to :math:`\ln h` for bin centres in ``tail`` (free
    amplitude). Fewer than 3 usable bins returns ``nan``.
    """
    h = np.asarray(h, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    c = 0.5 * (edges[1:] + edges[:-1])
    pos = (h > 0) & (c > 0)

    def binned(idx, lb):  # the model averaged over each bin (exact for any bin width)
        b = np.exp(lb)
        cdf = special.gammainc(b, b * edges)
        return np.maximum((cdf[1:] - cdf[:-1]) / np.diff(edges), 1e-300)[idx]
    lo, hi = np.log(BETA_BOUNDS[0]), np.log(BETA_BOUNDS[1])
    p0 = np.log(np.clip(beta0, 1.1 * BETA_BOUNDS[0], 0.9 * BETA_BOUNDS[1]))
    try:
        if estimator == "lsq":
            if pos.sum() < 3:
                return float("nan")
            idx = np.flatnonzero(c > 0)
            popt, _ = optimize.curve_fit(lambda x, lb: binned(idx, lb), c[idx], h[idx],
                                         p0=[p0], bounds=(lo, hi))
            return float(np.exp(popt[0]))
        if estimator == "lsq_log":
            sel = pos & (c <= tail[1])
            if sel.sum() < 3:
                return float("nan")
            idx = np.flatnonzero(sel)
            popt, _ = optimize.curve_fit(lambda x, lb: np.log(binned(idx, lb)), c[idx],
                                         np.log(h[idx]), p0=[p0], bounds=(lo, hi))
            return float(np.exp(popt[0]))
        if estimator == "tail":
            sel = pos & (c >= tail[0]) & (c <= tail[1])
            if sel.sum() < 3:
                return float("nan")
            x, y = c[sel], np.log(h[sel])
            # linear in (c, beta): y = c + (beta - 1) log x - beta x
            A = np.stack([np.ones_like(x), np.log(x) - x], axis=1)
            coef, *_ = np.linalg.lstsq(A, y + np.log(x), rcond=None)
            return float(np.clip(coef[1], *BETA_BOUNDS))
    except (RuntimeError, ValueError):
        return float("nan")
    raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")
