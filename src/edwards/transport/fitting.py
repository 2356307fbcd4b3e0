"""The theory's entry points to :mod:`edwards.stats.fits` (float-valued; NaN where not fitted).

Every estimate of the theory goes through :mod:`edwards.stats.fits`, the module the DEM tables use,
with the same bounds, binning and out-of-range policy; the theory's states enter as weighted
samples.
"""

from __future__ import annotations

import numpy as np

from ..stats import fits

SIGMA_ESTIMATORS = fits.SIGMA_ESTIMATORS
BETA_ESTIMATORS = fits.BETA_ESTIMATORS
SIGMA_BOUNDS = fits.SIGMA_BOUNDS
BETA_BOUNDS = fits.BETA_BOUNDS
#: The beta estimator compared with the paper's beta = 5.
BETA_PAPER_ESTIMATOR = "lsq_log"

ps_density = fits.ps_density
#: The status of an estimate a solve was asked not to make (:func:`fit_estimates`).
NOT_REQUESTED = "not fitted (not requested)"


def fit_estimates(s, t, weights, only=None) -> tuple[dict, dict, dict]:
    """sigma from ``s`` and beta from ``t`` (weighted samples, (n,) each, common ``weights``)
    by every estimator of :mod:`edwards.stats.fits`, or only the ``(kind, estimator)`` pairs
    in ``only`` (e.g. the refinement check's quantities; the others NaN with status
    :data:`NOT_REQUESTED`): ``({estimator: sigma}, {estimator: beta}, {"<kind>_<estimator>":
    status})``."""
    out, status = {"sigma": {}, "beta": {}}, {}
    for kind, ests, fit in (
        ("sigma", SIGMA_ESTIMATORS, fits.fit_sigma),
        ("beta", BETA_ESTIMATORS, fits.fit_beta),
    ):
        x = s if kind == "sigma" else t
        for e in ests:
            if only is not None and (kind, e) not in only:
                out[kind][e], status[f"{kind}_{e}"] = float("nan"), NOT_REQUESTED
                continue
            f = fit(x, weights, e)
            out[kind][e], status[f"{kind}_{e}"] = f.value, f.status
    return out["sigma"], out["beta"], status


def jackknife_errors(s, t, weights, only, n_groups: int) -> dict[str, float]:
    r"""Monte Carlo errors of the ``(kind, estimator)`` pairs in ``only`` from the load samples,
    by the delete-a-group jackknife: {"<kind>_<estimator>": standard error}.

    ``s``, ``t``, ``weights``: (F, L) states of F fabrics x L load samples, every fabric's
    weights summing to 1/F (the solvers' per-fabric softmax). Group g holds the load columns
    :math:`l \equiv g \pmod G` (``G = n_groups``); replicate g leaves it out, renormalises
    every fabric's weights on the other columns to 1/F (what a solve with those load samples
    would weigh) and fits each pair, :math:`v_{(g)}`; then

    .. math::  \mathrm{se}^2 = \frac{G - 1}{G} \sum_g \big(v_{(g)} - \bar v\big)^2 .

    Each replicate keeps (G - 1)/G of the samples, so a fit whose behaviour depends on the
    sample size is judged at nearly its own size. What it measures is the load samples' noise
    at the fixed point's weights; the fixed point's own feedback (the force table estimated
    from the same states, which moves every weight) is not in it. Against the spread of 6
    solves on independently redrawn loads (paper scene, ``separable_by_z``) it is 1.0-3.3
    times that spread for 13 of 14 quantities that vary, and 0.20 times it for Z = 6's
    ``lsq_log`` beta, whose tail fit the feedback amplifies (docs/theory-numerics.md). NaN where
    fewer than 2 replicates fit, ``n_groups`` < 2 or
    L < ``n_groups``."""
    s, t, w = (np.asarray(a, dtype=np.float64) for a in (s, t, weights))
    G = int(n_groups)
    keys = [f"{kind}_{e}" for kind, e in only]
    if G < 2 or t.ndim != 2 or t.shape[1] < G:
        return {k: float("nan") for k in keys}
    F, L = t.shape
    vals = {k: [] for k in keys}
    for g in range(G):
        keep = np.arange(L) % G != g
        wg = w[:, keep]
        tot = wg.sum(axis=1, keepdims=True)
        wg = np.where(tot > 0, wg / np.where(tot > 0, tot, 1.0), 0.0) / F
        sig, bet, _ = fit_estimates(s[:, keep], t[:, keep], wg, only)
        for kind, e in only:
            vals[f"{kind}_{e}"].append((sig if kind == "sigma" else bet)[e])
    out = {}
    for k, v in vals.items():
        v = np.asarray(v, dtype=np.float64)
        v = v[np.isfinite(v)]
        n = v.size
        out[k] = (
            float(np.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2))) if n >= 2 else float("nan")
        )
    return out


def fit_sigma(s, weights=None, estimator: str = "mle", bins=fits.S_BINS) -> float:
    """sigma of P_s from (weighted) samples: :func:`edwards.stats.fits.fit_sigma` (``.value``)."""
    return fits.fit_sigma(s, weights, estimator, bins=bins).value


def fit_beta(t, weights=None, estimator: str = "mle", bins=fits.T_BINS, tail=fits.TAIL) -> float:
    """beta of eq. (5) from (weighted) samples: :func:`edwards.stats.fits.fit_beta` (``.value``)."""
    return fits.fit_beta(t, weights, estimator, bins=bins, tail=tail).value


def beta_mle_from_moment(mean_log_t: float) -> float:
    r"""Gamma-shape MLE with mean 1 from :math:`\langle\ln(t/\langle t\rangle)\rangle`."""
    return fits.beta_mle_from_c(-mean_log_t).value


def sigma_from_histogram(h, edges, sigma0: float = 0.25) -> float:
    """``lsq`` sigma from a P_s density histogram ``h`` (n,) on ``edges`` (n+1,)."""
    return fits.sigma_lsq_from_density(h, edges, sigma0).value


def beta_from_histogram(h, edges, estimator: str, beta0: float = 4.0, tail=fits.TAIL) -> float:
    """``lsq``, ``lsq_log`` or ``tail`` beta from a density histogram of t/<t>."""
    return fits.beta_from_density(h, edges, estimator, beta0, tail).value
