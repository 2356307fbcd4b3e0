"""The theory's entry points to :mod:`edwards.stats.fits` (float-valued; NaN where not fitted).

Every estimate of the theory goes through :mod:`edwards.stats.fits`, the module the DEM tables use,
with the same bounds, binning and out-of-range policy; the theory's states enter as weighted
samples.
"""

from __future__ import annotations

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

