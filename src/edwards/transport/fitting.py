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
    for kind, ests, fit in (("sigma", SIGMA_ESTIMATORS, fits.fit_sigma),
                            ("beta", BETA_ESTIMATORS, fits.fit_beta)):
        x = s if kind == "sigma" else t
        for e in ests:
            if only is not None and (kind, e) not in only:
                out[kind][e], status[f"{kind}_{e}"] = float("nan"), NOT_REQUESTED
                continue
            f = fit(x, weights, e)
            out[kind][e], status[f"{kind}_{e}"] = f.value, f.status
    return out["sigma"], out["beta"], status


def batch_errors(s, t, weights, only, n_batches: int) -> dict[str, float]:
    r"""Monte Carlo errors of the ``(kind, estimator)`` pairs in ``only`` from the load samples,
    by batch means: {"<kind>_<estimator>": standard error}.

    ``s``, ``t``, ``weights``: (F, L) states of F fabrics x L load samples, every fabric's
    weights summing to 1/F (the solvers' per-fabric softmax). Batch b keeps the load columns
    :math:`l \equiv b \pmod B` (``B = n_batches``), renormalises every fabric's weights on them
    to 1/F (what a solve with L/B load samples would weigh) and fits each pair; the standard
    error of the full-sample estimate is

    .. math::  \mathrm{se} = \mathrm{sd}_b(v_b) / \sqrt{B}.

    A batch is a random subset of every fabric's Latin-hypercube strata (the column order is a
    random permutation per fabric), so it is less stratified than the full sample and the
    error is an overestimate of the full sample's; the fixed point's own feedback (the force
    table estimated from the same states) is not in it. NaN where fewer than 2 batches fit
    or ``n_batches`` < 2, or L < 2 ``n_batches``."""
    s, t, w = (np.asarray(a, dtype=np.float64) for a in (s, t, weights))
    B = int(n_batches)
    keys = [f"{kind}_{e}" for kind, e in only]
    if B < 2 or t.ndim != 2 or t.shape[1] < 2 * B:
        return {k: float("nan") for k in keys}
    F = t.shape[0]
    vals = {k: [] for k in keys}
    for b in range(B):
        wb = w[:, b::B]
        tot = wb.sum(axis=1, keepdims=True)
        wb = np.where(tot > 0, wb / np.where(tot > 0, tot, 1.0), 0.0) / F
        sig, bet, _ = fit_estimates(s[:, b::B], t[:, b::B], wb, only)
        for kind, e in only:
            vals[f"{kind}_{e}"].append((sig if kind == "sigma" else bet)[e])
    out = {}
    for k, v in vals.items():
        v = np.asarray(v, dtype=np.float64)
        v = v[np.isfinite(v)]
        out[k] = float(np.std(v, ddof=1) / np.sqrt(B)) if v.size >= 2 else float("nan")
    return out


def fit_sigma(s, weights=None, estimator: str = "mle", bins=fits.S_BINS) -> float:
    """sigma of P_s from (weighted) samples: :func:`edwards.stats.fits.fit_sigma` (``.value``)."""
    return fits.fit_sigma(s, weights, estimator, bins=bins).value


def fit_beta(t, weights=None, estimator: str = "mle", bins=fits.T_BINS,
             tail=fits.TAIL) -> float:
    """beta of eq. (5) from (weighted) samples: :func:`edwards.stats.fits.fit_beta` (``.value``)."""
    return fits.fit_beta(t, weights, estimator, bins=bins, tail=tail).value


def beta_mle_from_moment(mean_log_t: float) -> float:
    r"""Gamma-shape MLE with mean 1 from :math:`\langle\ln(t/\langle t\rangle)\rangle`."""
    return fits.beta_mle_from_c(-mean_log_t).value


def sigma_from_histogram(h, edges, sigma0: float = 0.25) -> float:
    """``lsq`` sigma from a P_s density histogram ``h`` (n,) on ``edges`` (n+1,)."""
    return fits.sigma_lsq_from_density(h, edges, sigma0).value


def beta_from_histogram(h, edges, estimator: str, beta0: float = 4.0,
                        tail=fits.TAIL) -> float:
    """``lsq``, ``lsq_log`` or ``tail`` beta from a density histogram of t/<t>."""
    return fits.beta_from_density(h, edges, estimator, beta0, tail).value

