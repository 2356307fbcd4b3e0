"""The force density at f -> 0: the log-singular start below the second bin centre
(``density.log_singular_start``, ``kernels._interp_logp`` / ``_dlogp``) and the warm start's
re-binning of it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from edwards.transport import density, kernels, warm

DF = 0.0625


def _kernel_average(P, j, df=DF):
    """Cloud-in-cell kernel average of the density P(f) over bin j (bin 0: weight 1 on
    [0, df/2] and a falling ramp to 3/2 df; bin j >= 1: the triangle about its centre)."""
    c = (j + 0.5) * df
    if j == 0:
        lo = integrate.quad(P, 0.0, 0.5 * df, limit=200)[0]
        ramp = integrate.quad(lambda f: (1.5 - f / df) * P(f), 0.5 * df, 1.5 * df)[0]
        return (lo + ramp) / df

    def tri(f):
        return (1.0 - abs(f - c) / df) * P(f)

    return (integrate.quad(tri, c - df, c)[0] + integrate.quad(tri, c, c + df)[0]) / df


def test_the_kernels_log_constants_are_the_cic_averages_of_log():
    for j, m in enumerate(density.CIC_LOG_MEAN):
        assert _kernel_average(lambda f: np.log(DF / f), j) == pytest.approx(m, rel=1e-9)
    assert density.LN3 == pytest.approx(np.log(3.0), rel=1e-15)
    assert kernels._LN3 == pytest.approx(np.log(3.0), rel=1e-15)


def test_a_log_singular_density_is_read_back_exactly_below_the_second_centre():
    """P = a + b ln(df/f) deposited cloud-in-cell: the start recovers its point values at the
    first two centres, and the kernels read P itself (and its exact derivative) below c_1."""
    a, b = 0.7, 0.25

    def P(f):
        return a + b * np.log(DF / f)

    nf = 8
    hat = np.array([_kernel_average(P, j) for j in range(nf)])
    lp = density.log_singular_start(np.log(hat), np.ones(nf))
    c = (np.arange(nf) + 0.5) * DF
    np.testing.assert_allclose(np.exp(lp[:2]), P(c[:2]), rtol=1e-9)
    np.testing.assert_array_equal(lp[2:], np.log(hat[2:]))
    table, slope = lp[None, :], np.array([-1.0])
    for f in (1e-6, 1e-3, 0.01, 0.5 * DF, 0.08, 1.4 * DF):
        assert np.exp(kernels._interp_logp(f, 0, table, slope, DF)) == pytest.approx(P(f), rel=1e-9)
        exact = -b / (f * P(f))
        assert kernels._dlogp(f, 0, table, slope, DF) == pytest.approx(exact, rel=1e-9)
    # f d ln P/df -> 0 at f -> 0 (the score's integrand stays finite) and an exact zero force
    # is finite
    assert abs(1e-300 * kernels._dlogp(1e-300, 0, table, slope, DF)) < 1e-10
    assert np.isfinite(kernels._interp_logp(0.0, 0, table, slope, DF))


def test_the_derivative_is_the_derivative_of_the_interpolation_everywhere():
    rng = np.random.default_rng(1)
    lp = np.log(np.array([[1.3, 1.0, 0.9, 0.8, 0.7], [0.5, 0.6, 0.62, 0.6, 0.5]]))
    slope = np.array([-1.0, -0.8])
    for p in (0, 1):
        for f in np.concatenate([rng.uniform(0.002, 6 * DF, 200), [0.3 * DF, 0.7 * DF]]):
            if np.min(np.abs(f / DF - 0.5 - np.arange(6))) < 1e-3:
                continue  # kinks at the centres
            h = 1e-7 * DF
            num = (
                kernels._interp_logp(f + h, p, lp, slope, DF)
                - kernels._interp_logp(f - h, p, lp, slope, DF)
            ) / (2 * h)
            assert kernels._dlogp(f, p, lp, slope, DF) == pytest.approx(num, rel=1e-5, abs=1e-6)


def test_a_density_that_rises_from_zero_keeps_its_histogram_and_a_flat_start():
    """b <= 0 (the first centres rise): ln P unchanged, P flat below c_0 as before."""
    lp0 = np.log(np.array([0.5, 0.6, 0.62, 0.6]))
    lp = density.log_singular_start(lp0, np.ones(4))
    np.testing.assert_array_equal(lp, lp0)
    table, slope = lp[None, :], np.array([-1.0])
    for f in (0.0, 0.01, 0.5 * DF):
        assert kernels._interp_logp(f, 0, table, slope, DF) == lp0[0]
        assert kernels._dlogp(f, 0, table, slope, DF) == 0.0


def test_the_start_is_continuous_in_the_data_and_in_the_data_weight():
    """At b = 0 (equal kernel averages) the start is the identity; a small fall gives a small
    change; a thin first bin (data weight < 1) blends the change in."""
    base = np.log(np.array([0.8, 0.8, 0.7, 0.6]))
    np.testing.assert_allclose(density.log_singular_start(base, np.ones(4)), base, atol=1e-15)
    eps = base.copy()
    eps[0] += 1e-6
    assert np.max(np.abs(density.log_singular_start(eps, np.ones(4)) - eps)) < 1e-5
    fall = np.log(np.array([1.2, 0.9, 0.8, 0.7]))
    full = density.log_singular_start(fall, np.ones(4))
    half = density.log_singular_start(fall, np.array([0.5, 1.0, 1.0, 1.0]))
    np.testing.assert_allclose(half[:2], 0.5 * (fall[:2] + full[:2]), rtol=1e-12)


def test_a_regular_density_gets_a_start_that_vanishes_with_the_bin_width():
    """For a density regular at 0 (here e^-f), b shrinks in proportion to the bin width, so
    the start adds a mass b c_1 = O(df^2) below c_1 and converges to the density."""
    bs = []
    for df in (0.04, 0.02, 0.01):
        hat = np.array([_kernel_average(lambda f: np.exp(-f), j, df) for j in range(4)])
        lp = density.log_singular_start(np.log(hat), np.ones(4))
        bs.append((np.exp(lp[0]) - np.exp(lp[1])) / np.log(3.0))
        f = 0.01 * df
        P = np.exp(kernels._interp_logp(f, 0, lp[None, :], np.array([-1.0]), df))
        assert P == pytest.approx(1.0, abs=0.6 * df * np.log(150.0))
    np.testing.assert_allclose(np.array(bs[:-1]) / np.array(bs[1:]), 2.0, rtol=0.05)


def test_the_warm_start_rebins_the_function_the_kernels_read():
    lp = np.log(np.array([[1.3, 1.0, 0.9, 0.8, 0.7]]))
    slope = np.array([-1.0])
    w = warm.of(np.arange(6) * DF, lp, slope)
    edges = np.arange(21) * (DF / 4)
    new, sl = warm.on_grid(w, edges, 1)
    c = 0.5 * (edges[1:] + edges[:-1])
    want = [kernels._interp_logp(f, 0, lp, slope, DF) for f in c]
    np.testing.assert_allclose(new[0], want, rtol=0, atol=1e-14)
    assert new[0, 0] > lp[0, 0]  # the singular start, not flat below c_0
