"""edwards.stats.fits: the one fitting module of the DEM and the theory
(recovery, weights, bounds)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, stats

from edwards.stats import fits
from helpers import sample_s, sample_t


def _sd_of_form(sigma):
    """Standard deviation of s under the normalised P_s form (quadrature)."""
    return np.sqrt(integrate.quad(lambda s: s * s * fits.ps_density(s, sigma), -1, 1)[0])


@pytest.mark.parametrize("sigma", [0.2, 0.25, 0.5])
def test_sigma_estimators_recover_the_form_unweighted(sigma):
    s = sample_s(sigma, 200_000, np.random.default_rng(3))
    for est in ("mle", "lsq"):
        f = fits.fit_sigma(s, None, est)
        assert f.fitted and f.value == pytest.approx(sigma, rel=0.02), est
    sd = fits.fit_sigma(s, None, "sd")
    assert sd.value == pytest.approx(_sd_of_form(sigma), rel=0.01)
    assert sd.value == pytest.approx(np.std(s), rel=1e-12)


@pytest.mark.parametrize("sigma", [0.25, 0.4])
def test_sigma_estimators_recover_the_form_weighted(sigma):
    rng = np.random.default_rng(4)
    s = rng.uniform(-1, 1, 400_000)
    w = fits.ps_density(s, sigma)  # importance weights: uniform proposal -> the form
    for est in ("mle", "lsq"):
        assert fits.fit_sigma(s, w, est).value == pytest.approx(sigma, rel=0.02), est
    assert fits.fit_sigma(s, w, "sd").value == pytest.approx(_sd_of_form(sigma), rel=0.01)


@pytest.mark.parametrize("beta", [2.0, 4.0, 6.0])
def test_beta_estimators_recover_gamma_shape_unweighted(beta):
    t = sample_t(beta, 400_000, np.random.default_rng(5))
    for est in fits.BETA_ESTIMATORS:
        f = fits.fit_beta(t, None, est)
        assert f.fitted and f.value == pytest.approx(beta, rel=0.08 if est == "tail" else 0.03), est


@pytest.mark.parametrize("beta", [2.0, 5.0])
def test_beta_estimators_recover_gamma_shape_weighted(beta):
    rng = np.random.default_rng(11)
    x = rng.gamma(3.0, 1.3 / 3.0, size=400_000)
    w = np.exp(
        stats.gamma.logpdf(x, beta, scale=1 / beta) - stats.gamma.logpdf(x, 3.0, scale=1.3 / 3.0)
    )
    for est in fits.BETA_ESTIMATORS:
        tol = 0.08 if est == "tail" else 0.03
        assert fits.fit_beta(2.7 * x, w, est).value == pytest.approx(beta, rel=tol), est


def test_integer_weights_equal_repeated_samples():
    rng = np.random.default_rng(6)
    s = sample_s(0.3, 3000, rng)
    t = sample_t(4.0, 3000, rng)
    k = rng.integers(0, 4, 3000)  # 0 drops the sample
    rep_s, rep_t = np.repeat(s, k), np.repeat(t, k)
    a, b = fits.fit_all(s, t, weights=k.astype(float)), fits.fit_all(rep_s, rep_t)
    for q in ("sigma", "beta"):
        for est in a[q]:
            assert a[q][est].status == b[q][est].status == fits.FITTED, (q, est)
            assert a[q][est].value == pytest.approx(b[q][est].value, rel=1e-9), (q, est)


def test_at_bound_is_not_fitted_never_the_bound():
    # s uniform on +-1: <s^2> = 1/3 > 1 - 8/pi^2, no finite sigma of the form
    f = fits.fit_sigma(np.linspace(-1, 1, 1001), None, "mle")
    assert np.isnan(f.value) and f.status == fits.AT_BOUND
    # all t equal: no spread, beta -> infinity
    for est in ("mle", "moments"):
        f = fits.fit_beta(np.full(100, 2.0), None, est)
        assert np.isnan(f.value) and f.status == fits.AT_BOUND, est
    # a far too narrow P_s (sigma below the lower bound)
    f = fits.fit_sigma(sample_s(0.005, 5000, np.random.default_rng(1)), None, "mle")
    assert np.isnan(f.value) and f.status == fits.AT_BOUND
    f = fits.fit_beta(np.array([1.0]), None, "mle")
    assert np.isnan(f.value) and f.status == "not fitted (n = 1)"
    with pytest.raises(ValueError, match="weights"):
        fits.fit_sigma(np.zeros(3), -np.ones(3))
    with pytest.raises(ValueError, match="estimator 'median'"):
        fits.fit_beta(np.ones(3), None, "median")


def test_bin_averages_integrate_to_the_form():
    e = np.linspace(0, 4, 41)
    np.testing.assert_allclose(
        fits.pt_bin_average(e, 3.0) * np.diff(e),
        [integrate.quad(fits.pt_density, a, b, args=(3.0,))[0] for a, b in zip(e[:-1], e[1:])],
        rtol=1e-8,
        atol=1e-14,
    )
    e = fits.S_BINS
    np.testing.assert_allclose(
        fits.ps_bin_average(e, 0.25) * np.diff(e),
        [integrate.quad(fits.ps_density, a, b, args=(0.25,))[0] for a, b in zip(e[:-1], e[1:])],
        rtol=1e-8,
        atol=1e-14,
    )
