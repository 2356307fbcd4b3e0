"""The transport equation (edwards.transport): exact cases, the 4x4 oracle, fits, extremes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from edwards import transport as tr
from edwards.formats.h5io import write_dataset
from h5edit import resealed
from h5compare import h5_differences

DEG = np.pi / 180


def _synthetic(n, sep=60.0, seed=1):
    return tr.synthetic_fabric(n, sep, np.random.default_rng(seed))


@pytest.fixture(scope="module")
def iso_solve():
    """A converged isotropic full solve on a small synthetic fabric (shared by several tests)."""
    return tr.solve(_synthetic(3000), 1.0, n_loads=16, max_iterations=120, keep_states=True)


@pytest.fixture(scope="module")
def aniso_solve():
    return tr.solve(_synthetic(3000), 1.5, n_loads=16, max_iterations=120)


# ---------------------------------------------------------------------------------------------
# Geometry: rays against exact results and against the 4x4 oracle
# ---------------------------------------------------------------------------------------------


def test_square_fabric_rays_are_the_two_diametric_pairs():
    rf, rs, n = tr.stable_rays(np.array([[0, 90, 180, 270]]) * DEG)
    assert n[0] == 2
    np.testing.assert_allclose(rs[0], [1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(rf[0, 0], [1, 0, 1, 0], atol=1e-12)  # w = (1, 0)
    np.testing.assert_allclose(rf[0, 1], [0, 1, 0, 1], atol=1e-12)  # w = (0, 1)


@pytest.mark.parametrize("alpha_deg", [10.0, 30.0, 60.0])
def test_two_diametric_pairs_family(alpha_deg):
    """(0, 180, 90-a, 270-a): rays are the pairs; s_2 = (sin a - cos a)/(sin a + cos a)."""
    a = alpha_deg * DEG
    theta = np.array([[0.0, np.pi, np.pi / 2 - a, 3 * np.pi / 2 - a]])
    rf, rs, n = tr.stable_rays(theta)
    k = np.sin(a) + np.cos(a)
    np.testing.assert_allclose(rs[0], [1.0, (np.sin(a) - np.cos(a)) / k], atol=1e-12)
    np.testing.assert_allclose(rf[0, 0], [1, 1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(rf[0, 1], [0, 0, 1 / k, 1 / k], atol=1e-12)


def test_family_fixed_point_any_P_keeps_exponential():
    """For (0, 180, 90-a, 270-a) each pair carries one force, so every P is a fixed point:
    starting from exponential forces, <w_x>/<w_y> = (1 + sin a)/cos a and
    beta_moments = (1 + k)^2/(1 + k^2) with k = sin a + cos a, exactly."""
    a = 30 * DEG
    theta = np.tile([0.0, np.pi, np.pi / 2 - a, 3 * np.pi / 2 - a], (4000, 1))
    r = tr.solve(theta, 1.0, n_loads=32, initial="exponential", max_iterations=3)
    k = np.sin(a) + np.cos(a)
    assert r.history["ratio"][-1] == pytest.approx((1 + np.sin(a)) / np.cos(a), rel=0.02)
    assert r.history["beta_moments"][-1] == pytest.approx((1 + k) ** 2 / (1 + k**2), rel=0.03)
    c = 0.5 * (r.f_edges[1:] + r.f_edges[:-1])
    sel = c < 4
    np.testing.assert_allclose(r.P_f[sel], np.exp(-c[sel]), rtol=0.08, atol=0.01)


def test_square_fabric_every_P_is_a_fixed_point():
    """Square fabric: forces (w_x, w_y, w_x, w_y), so rho = P(w_x) P(w_y): with P = e^-f the
    iteration returns P, t ~ Gamma(2) (beta = 2) and s is uniform on [-1, 1]."""
    theta = np.tile(np.array([0, 90, 180, 270]) * DEG, (4000, 1))
    r = tr.solve(theta, 1.0, n_loads=32, initial="exponential", max_iterations=3)
    c = 0.5 * (r.f_edges[1:] + r.f_edges[:-1])
    sel = c < 4
    np.testing.assert_allclose(r.P_f[sel], np.exp(-c[sel]), rtol=0.08, atol=0.01)
    assert r.beta["mle"] == pytest.approx(2.0, rel=0.03)
    assert r.beta["moments"] == pytest.approx(2.0, rel=0.03)
    np.testing.assert_allclose(r.P_s, 0.5, atol=0.06)
    assert r.history["l1"][-1] < 0.02


def test_stable_cone_matches_4x4_solve_on_random_fabrics():
    rng = np.random.default_rng(7)
    theta = rng.uniform(0, 2 * np.pi, size=(3000, 4))
    rf, rs, n = tr.stable_rays(theta)
    has = n > 0
    assert 0.2 < has.mean() < 0.8  # both spanning and half-plane fabrics occur
    # every fabric without rays really has its contacts in one half plane (a gap > pi)
    srt = np.sort(theta, axis=1)
    gaps = np.diff(np.concatenate([srt, srt[:, :1] + 2 * np.pi], axis=1), axis=1)
    np.testing.assert_array_equal(~has, gaps.max(axis=1) > np.pi)
    th = np.repeat(theta[has], 20, axis=0)
    rs_r = np.repeat(rs[has], 20, axis=0)
    rf_r = np.repeat(rf[has], 20, axis=0)
    wx, wy = rng.uniform(0, 1, size=(2, th.shape[0]))
    f = tr.solve_forces_4x4(th, wx, wy)
    M = np.stack([np.cos(th), np.sin(th), np.abs(np.cos(th)), np.abs(np.sin(th))], axis=1)
    ok = np.linalg.cond(M) < 1e6
    t = wx + wy
    s = (wx - wy) / t
    f = np.where(ok[:, None], f, 1.0)
    fmin = f.min(axis=1) / np.abs(f).max(axis=1)
    clear = ok & (np.abs(fmin) > 1e-6)
    stable_4x4 = fmin >= 0
    stable_ray = (s >= rs_r[:, 1]) & (s <= rs_r[:, 0])
    assert clear.sum() > 20000
    assert 0.05 < stable_4x4[clear].mean() < 0.95
    np.testing.assert_array_equal(stable_ray[clear], stable_4x4[clear])
    # forces of the ray form equal the 4x4 forces on the stable states
    st = clear & stable_4x4
    a = t * (s - rs_r[:, 1]) / np.where(rs_r[:, 0] > rs_r[:, 1], rs_r[:, 0] - rs_r[:, 1], 1)
    f_ray = a[:, None] * rf_r[:, 0] + (t - a)[:, None] * rf_r[:, 1]
    np.testing.assert_allclose(f_ray[st], f[st], rtol=1e-6, atol=1e-8)


SINGULAR = {
    "mirror_diametric_45": [45, 135, 225, 315],
    "tan_surface": [20, 160, 230, 310],  # |tan t1 tan t3| = |tan t2 tan t4|
    "three_in_quadrant_one_opposite": [10, 20, 30, 200],
    "coincident": [10, 10, 150, 250],
    "diametric_pair_half_plane": [0, 60, 120, 180],
}


@pytest.mark.parametrize("name", sorted(SINGULAR))
def test_singular_fabrics_are_handled_by_the_ray_form(name):
    theta = np.array([SINGULAR[name]], dtype=float) * DEG
    rf, rs, n = tr.stable_rays(theta)
    assert n[0] >= 1 and np.all(np.isfinite(rf)) and np.all(np.isfinite(rs))
    assert np.all(rf >= 0)
    # every ray is an equilibrium with t = 1
    for r in rf[0]:
        assert abs(np.sum(r * np.cos(theta[0]))) < 1e-9
        assert abs(np.sum(r * np.sin(theta[0]))) < 1e-9
        assert 0.5 * np.sum(
            r * (np.abs(np.cos(theta[0])) + np.abs(np.sin(theta[0])))
        ) == pytest.approx(1.0)
    if name != "coincident":
        M = np.stack(
            [np.cos(theta), np.sin(theta), np.abs(np.cos(theta)), np.abs(np.sin(theta))], axis=1
        )
        assert np.linalg.cond(M[0]) > 1e10  # the 4x4 solve is singular here
        assert rs[0, 0] == pytest.approx(rs[0, 1], abs=1e-9)  # stable interval is a point


def test_solver_on_singular_fabrics_is_finite():
    theta = np.vstack(
        [np.tile(np.array(v, float) * DEG, (50, 1)) for v in SINGULAR.values()]
        + [_synthetic(300, sep=0.0)]
    )
    for mode in ("full", "separable"):
        for ratio in (1.0, 1.3):
            r = tr.solve(theta, ratio, mode=mode, n_loads=8, max_iterations=15)
            for arr in (r.P_ftheta, r.P_f, r.P_fx, r.P_s, r.P_t):
                assert np.all(np.isfinite(arr)) and np.all(arr >= 0)
            # a fit is a value strictly inside the bounds, or NaN ("not fitted (at bound)"):
            # here <s^2> exceeds what the P_s form can reach, so sigma (mle) is not fitted
            for v, (lo, hi) in [(v, tr.SIGMA_BOUNDS) for v in r.sigma.values()] + [
                (v, tr.BETA_BOUNDS) for v in r.beta.values()
            ]:
                assert np.isnan(v) or lo < v < hi
            assert np.isfinite(r.beta["mle"]) and np.isfinite(r.beta["moments"])


# ---------------------------------------------------------------------------------------------
# Flat measure, scaling identity, isotropy
# ---------------------------------------------------------------------------------------------


def test_flat_measure_gives_gamma2_and_mean_2_over_lambda():
    lam = 0.7
    r = tr.solve(_synthetic(4000), mode="flat", lambda_flat=lam, n_loads=32, keep_states=True)
    mean_t = np.sum(r.weights * r.t)
    assert mean_t == pytest.approx(2 / lam, rel=0.01)  # scaling identity: <lambda t> = 2
    assert r.beta["mle"] == pytest.approx(2.0, rel=0.02)
    assert r.beta["moments"] == pytest.approx(2.0, rel=0.03)
    # per fabric t ~ Gamma(2, lambda): compare the pooled weighted CDF with the exact one
    order = np.argsort(r.t.ravel())
    cdf = np.cumsum(r.weights.ravel()[order])
    exact = stats.gamma.cdf(r.t.ravel()[order], a=2, scale=1 / lam)
    assert np.max(np.abs(cdf - exact)) < 0.01


@pytest.mark.slow  # rejection sampling of the flat measure
def test_flat_measure_s_uniform_between_rays_by_rejection_with_4x4():
    """Independent check: uniform w in a box, 4x4 solve, keep stable: s uniform on [s2, s1]."""
    rng = np.random.default_rng(3)
    theta = _synthetic(5, sep=30.0, seed=5)
    rf, rs, n = tr.stable_rays(theta)
    for i in range(theta.shape[0]):
        wx, wy = rng.uniform(0, 1, size=(2, 200000))
        f = tr.solve_forces_4x4(np.tile(theta[i], (wx.size, 1)), wx, wy)
        keep = np.all(f >= 0, axis=1) & (wx + wy <= 1)  # a triangle: uniform in s
        s = ((wx - wy) / (wx + wy))[keep]
        assert keep.sum() > 500
        lo, hi = rs[i, 1], rs[i, 0]
        assert s.min() >= lo - 1e-9 and s.max() <= hi + 1e-9
        assert stats.kstest(s, stats.uniform(lo, hi - lo).cdf).pvalue > 1e-3
        # and the proportion stable equals the cone's share of the triangle
        assert keep.mean() / np.mean(wx + wy <= 1) == pytest.approx((hi - lo) / 2, abs=0.02)


def test_scaling_identity_fixes_the_force_scale(iso_solve):
    """<1/2 sum f d ln P/df> - <lambda.w> = -2: with P = e^-f at lambda = 0 the weighted mean
    contact force is 1 (start), and at the fixed point the ensemble reproduces P's scale."""
    r0 = tr.solve(_synthetic(3000), 1.0, n_loads=32, initial="exponential", max_iterations=0)
    assert r0.history["mean_force"][0] == pytest.approx(1.0, rel=0.01)
    r1 = tr.solve(_synthetic(3000), 1.0, n_loads=32, initial="gamma2", max_iterations=0)
    # gamma2: f d ln P/df = 1 - 2 f  ->  <sum_gamma (1 - 2 f)> / 2 = -2  ->  <f> = 1
    assert r1.history["mean_force"][0] == pytest.approx(1.0, rel=0.01)
    assert iso_solve.converged
    assert iso_solve.history["mean_force"][-1] == pytest.approx(1.0, rel=0.005)


def test_isotropy_at_lambda_zero(iso_solve, aniso_solve):
    """At lambda = 0 P_ftheta is the same in every folded-angle column; not so when loaded."""

    def column_means(r):
        c = 0.5 * (r.f_edges[1:] + r.f_edges[:-1])
        m = r.P_ftheta.sum(axis=0)
        return (c[:, None] * r.P_ftheta).sum(axis=0) / m

    iso = column_means(iso_solve)
    assert np.max(np.abs(iso / iso.mean() - 1)) < 0.04
    assert iso_solve.lambda_x == 0.0 and iso_solve.lambda_y == 0.0
    assert iso_solve.ratio_achieved == pytest.approx(1.0, abs=0.02)
    an = column_means(aniso_solve)
    assert an[0] > 1.15 * an[-1]  # contacts along x carry more force


def test_anisotropic_loading_meets_ratio_with_opposite_multipliers(aniso_solve):
    r = aniso_solve
    assert r.converged
    assert r.ratio_achieved == pytest.approx(1.5, rel=1e-6)
    assert r.lambda_x < 0 < r.lambda_y
    assert r.lambda_y == pytest.approx(-1.5 * r.lambda_x)  # lambda_x <w_x> + lambda_y <w_y> = 0
    # the P-column along x is heavier than along y (see test_isotropy_at_lambda_zero)


# ---------------------------------------------------------------------------------------------
# Convergence and reproducibility
# ---------------------------------------------------------------------------------------------


def test_convergence_from_different_starts_reaches_same_answer(iso_solve):
    theta = _synthetic(3000)
    res = [iso_solve] + [
        tr.solve(theta, 1.0, n_loads=16, initial=i, max_iterations=120)
        for i in ("exponential", "gamma2")
    ]
    for r in res:
        assert r.converged
        l1 = r.history["l1"][1:]
        assert l1[-1] < 1e-4 and l1[-1] < 0.01 * l1[0]
    for r in res[1:]:
        assert r.sigma["mle"] == pytest.approx(res[0].sigma["mle"], rel=2e-3)
        assert r.beta["mle"] == pytest.approx(res[0].beta["mle"], rel=5e-3)
        np.testing.assert_allclose(r.P_f, res[0].P_f, atol=3e-3)


def test_isotropic_fixed_point_values_for_60_degree_fabric(iso_solve):
    """Design note: sigma ~ 0.25 and beta ~ 3.8-5.0 (by estimator) for a 60 deg fabric."""
    r = iso_solve
    assert 0.22 < r.sigma["mle"] < 0.29
    assert 3.0 < r.beta["mle"] < r.beta["lsq_log"] < 5.5
    assert r.P_f[0] > 0.1  # P_f(0) > 0 (fragility)
    c = 0.5 * (r.f_edges[1:] + r.f_edges[:-1])
    assert np.sum(r.P_f * c) * (c[1] - c[0]) == pytest.approx(1.0, rel=0.01)  # mean force 1


def test_same_seed_same_numbers_other_seed_differs():
    theta = _synthetic(500)
    a = tr.solve(theta, 1.2, n_loads=8, seed=3, max_iterations=5)
    b = tr.solve(theta, 1.2, n_loads=8, seed=3, max_iterations=5)
    c = tr.solve(theta, 1.2, n_loads=8, seed=4, max_iterations=5)
    np.testing.assert_array_equal(a.P_ftheta, b.P_ftheta)
    assert a.sigma == b.sigma and a.beta == b.beta and a.lambda_x == b.lambda_x
    assert not np.array_equal(a.P_ftheta, c.P_ftheta)
    np.testing.assert_array_equal(_synthetic(100, seed=9), _synthetic(100, seed=9))


def test_not_converged_is_reported():
    r = tr.solve(_synthetic(500), 1.0, n_loads=8, max_iterations=2)
    assert not r.converged and r.iterations == 2 and len(r.history["l1"]) == 3


# ---------------------------------------------------------------------------------------------
# Extremes and bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("lam", [1e-8, 1e6])
def test_extreme_flat_multipliers_are_finite(lam):
    r = tr.solve(_synthetic(200), mode="flat", lambda_flat=lam, n_loads=8, keep_states=True)
    assert np.all(np.isfinite(r.weights)) and np.sum(r.weights) == pytest.approx(1.0)
    for arr in (r.P_ftheta, r.P_f, r.P_s, r.P_t):
        assert np.all(np.isfinite(arr))


@pytest.mark.parametrize("ratio", [0.5, 2.2])
def test_loadings_far_from_isotropic(ratio):
    r = tr.solve(_synthetic(1000), ratio, n_loads=16, max_iterations=60)
    assert r.ratio_achieved == pytest.approx(ratio, rel=1e-6)
    assert np.sign(r.lambda_x) == np.sign(ratio - 1) * -1
    for arr in (r.P_ftheta, r.P_f, r.P_fx, r.P_s, r.P_t, *r.history.values()):
        assert np.all(np.isfinite(np.asarray(arr)[1:] if arr.ndim == 1 else arr))


def test_unattainable_ratio_is_a_clear_error():
    with pytest.raises(ValueError, match="ratio = 1000000.0"):
        tr.solve(_synthetic(100), 1e6, n_loads=4)


def test_tiny_samples_and_empty_bins_stay_finite():
    r = tr.solve(_synthetic(tr.MIN_FABRICS), 1.0, n_loads=tr.MIN_LOADS, max_iterations=10)
    assert (r.P_f == 0).any()  # empty bins exist ...
    for arr in (r.P_ftheta, r.P_f, r.P_s, r.P_t):
        assert np.all(np.isfinite(arr))  # ... and nothing is NaN or Inf
    logp, slope = tr.smooth_log_density(np.zeros((10, 3)), np.zeros((10, 3)), 0.5)
    assert np.all(np.isfinite(logp)) and np.all(slope < 0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(theta=np.zeros((3, 3))), "shape"),
        (dict(theta=np.array([[0, 1, 2, np.nan]])), "non-finite"),
        (dict(mode="both"), "mode = 'both'"),
        (dict(ratio=-1.0), "ratio = -1.0"),
        (dict(n_loads=0), "n_loads = 0"),
        (dict(n_loads=1), "n_loads = 1: need >= 4"),
        (dict(theta=_synthetic(19)), "19 fabric"),
        (dict(tolerance_l1=0.0), "tolerance_l1 = 0.0"),
        (dict(initial="uniform"), "initial = 'uniform'"),
    ],
)
def test_bad_input_names_the_value(kwargs, match):
    args = dict(theta=_synthetic(50), ratio=1.0)
    args.update(kwargs)
    theta, ratio = args.pop("theta"), args.pop("ratio")
    with pytest.raises(ValueError, match=match):
        tr.solve(theta, ratio, **args)


def test_half_plane_fabrics_are_dropped_and_counted():
    theta = np.vstack([_synthetic(50), np.array([[0, 20, 40, 60]]) * DEG])
    r = tr.solve(theta, 1.0, n_loads=4, max_iterations=1)
    assert r.n_fabrics == 50 and r.n_fabrics_dropped == 1
    with pytest.raises(ValueError, match="no fabric has a stable state"):
        tr.solve(np.array([[0, 20, 40, 60]]) * DEG, 1.0)


# ---------------------------------------------------------------------------------------------
# Fits recover known parameters from weighted samples
# ---------------------------------------------------------------------------------------------


def test_the_beta_of_the_theory_is_the_fits_estimator():
    """tr.fit_beta is edwards.stats.fits.fit_beta's value (its recovery of known shapes from
    weighted samples is tested in test_fits.py)."""
    from edwards.stats import fits

    rng = np.random.default_rng(11)
    x = rng.gamma(3.0, 1 / 3.0, size=20000)
    w = rng.uniform(0.5, 1.5, size=x.size)
    for est in tr.BETA_ESTIMATORS:
        assert tr.fit_beta(x, w, est) == fits.fit_beta(x, w, est).value, est


@pytest.mark.parametrize("sigma", [0.25, 0.4])
def test_sigma_estimators_recover_sigma_from_weighted_samples(sigma):
    rng = np.random.default_rng(12)
    s = np.concatenate([rng.uniform(-1, 1, 300000), [-1.0, 1.0]])  # s = +-1 included
    w = tr.ps_density(s, sigma)
    for est in ("mle", "lsq"):  # the form's parameter ("sd" is tested in test_fits.py)
        assert tr.fit_sigma(s, w, est) == pytest.approx(sigma, rel=0.02), est
    with pytest.raises(ValueError, match="weights"):
        tr.fit_sigma(s, -w)


# ---------------------------------------------------------------------------------------------
# Fabric tables and files
# ---------------------------------------------------------------------------------------------


def _tables(theta_by_grain, z_by_grain, rattler_by_grain, seed=1):
    g = pd.DataFrame(
        {
            "seed": seed,
            "grain": np.arange(len(z_by_grain)),
            "z": z_by_grain,
            "rattler": rattler_by_grain,
        }
    )
    rows = [(seed, i, a) for i, angs in enumerate(theta_by_grain) for a in angs]
    c = pd.DataFrame(rows, columns=["seed", "grain", "angle"])
    return g, c


def test_fabric_from_tables_selects_z4_non_rattlers_in_order():
    angs = [
        [0.1, 2.0, -2.0],
        [3.0, -1.0, 1.0, 0.2],
        [0.5, 1.5, 2.5, -2.0, -0.5],
        [0.3, 1.8, -2.8, -1.2],
        [0.3, 1.8, -2.8, -1.2],
    ]
    g, c = _tables(angs, [3, 4, 5, 4, 4], [False, False, False, False, True])
    c = c.sample(frac=1.0, random_state=0)  # order of rows must not matter
    fab = tr.fabric_from_tables(g, c)
    assert fab.shape == (2, 4)
    np.testing.assert_allclose(fab[0], np.sort(np.mod([3.0, -1.0, 1.0, 0.2], 2 * np.pi)))
    np.testing.assert_allclose(fab[1], np.sort(np.mod([0.3, 1.8, -2.8, -1.2], 2 * np.pi)))
    g.loc[1, "z"] = 4
    c2 = c[~((c.grain == 1) & (c.angle == 0.2))]
    with pytest.raises(ValueError, match="grain=1"):
        tr.fabric_from_tables(g, c2)


def test_write_read_roundtrip(tmp_path, iso_solve):
    out = tmp_path / "theory" / "isotropic.h5"
    tr.write_theory(iso_solve, out, extra_params={"scene": "test"})
    assert [p.name for p in out.parent.iterdir()] == ["isotropic.h5"]  # no temporary left
    back = tr.read_theory(out)
    np.testing.assert_array_equal(back.P_ftheta, iso_solve.P_ftheta)
    assert back.sigma == iso_solve.sigma and back.beta == iso_solve.beta
    assert back.converged is True and back.params["scene"] == "test"
    np.testing.assert_array_equal(back.history["l1"], iso_solve.history["l1"])
    # the one result type: the Z = 4 theory is one population (Z = 4, fraction 1)
    assert isinstance(back, tr.TheoryResult) and back.closure == iso_solve.mode
    assert list(back.populations) == [4]
    pop = back.populations[4]
    assert pop.fraction == 1.0 and pop.n_fabrics == iso_solve.n_fabrics == back.n_fabrics
    assert pop.mean_ess == iso_solve.mean_ess == back.mean_ess
    assert back.n_fabrics_dropped == iso_solve.n_fabrics_dropped
    assert pop.sigma == iso_solve.sigma and pop.beta == iso_solve.beta
    np.testing.assert_array_equal(pop.P_s, iso_solve.P_s)
    np.testing.assert_array_equal(pop.history["sigma"], iso_solve.history["sigma"])
    assert back.lambda_x == iso_solve.lambda_x and back.ratio_target == iso_solve.ratio_target
    assert back.lambda_ is None and back.excluded is None  # the fields of a theory by Z
    # the converter gives what the reader gives; written again from what was read: equal
    assert tr.as_theory(iso_solve).populations[4].n_fabrics == pop.n_fabrics
    again = tr.write_theory(back, tmp_path / "again" / "isotropic.h5")
    assert h5_differences(out, again) == [] and h5_differences(again, out) == []


# ---------------------------------------------------------------------------------------------
# Modes, degenerate settings, checked files
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def geo_solve():
    return tr.solve(
        _synthetic(3000), 1.0, mode="separable_geometric", n_loads=16, max_iterations=120
    )


def test_modes_are_listed_and_the_geometric_closure_converges_isotropically(geo_solve):
    assert tr.MODES == ("full", "separable", "separable_geometric")
    r = geo_solve
    assert r.converged and r.iterations < 60 and r.mode == "separable_geometric"
    assert r.history["l1"][-1] < 1e-4
    # at lambda = 0 the ensemble is isotropic: <w_x>/<w_y> = 1, <s> = 0, and the mean force
    # is the same in every folded-angle column of P_ftheta (as for the full fixed point)
    assert r.ratio_achieved == pytest.approx(1.0, abs=0.02) and r.lambda_x == 0.0
    c = 0.5 * (r.s_edges[1:] + r.s_edges[:-1])
    assert abs(np.sum(c * r.P_s) * np.diff(r.s_edges)[0]) < 0.01
    f = 0.5 * (r.f_edges[1:] + r.f_edges[:-1])
    col = (f[:, None] * r.P_ftheta).sum(axis=0) / r.P_ftheta.sum(axis=0)
    assert np.max(np.abs(col / col.mean() - 1)) < 0.04
    assert r.history["mean_force"][-1] == pytest.approx(1.0, abs=0.02)


def test_the_two_separable_readings_and_the_full_fixed_point_differ_as_measured(
    iso_solve, geo_solve
):
    """Same fabric (3000 x 16): both readings of eq. (4) give a smaller beta than the full
    fixed point (planning measurement at 20,000 x 64: 3.0 / 2.9 against 3.6), sigma within
    a few per cent of each other."""
    ari = tr.solve(_synthetic(3000), 1.0, mode="separable", n_loads=16, max_iterations=120)
    assert ari.converged
    for r in (ari, geo_solve):
        assert r.beta["mle"] < iso_solve.beta["mle"] - 0.2
        assert r.sigma["mle"] == pytest.approx(iso_solve.sigma["mle"], rel=0.05)
        assert r.sigma["sd"] < r.sigma["mle"]


def test_converged_needs_iterations_that_reduced_the_change(iso_solve):
    assert iso_solve.converged
    assert np.sum(np.diff(iso_solve.history["l1"][1:]) < 0) >= tr.MIN_REDUCING_ITERATIONS
    # one fabric repeated: all states of a fabric are the same up to scale, the change is
    # (numerically) zero from the first iteration and never shrinks: not converged
    theta = np.tile(np.array([0, 90, 180, 270]) * DEG, (100, 1))
    r = tr.solve(theta, 1.0, n_loads=8, initial="exponential", max_iterations=8)
    if np.sum(np.diff(r.history["l1"][1:]) < 0) < tr.MIN_REDUCING_ITERATIONS:
        assert not r.converged and r.iterations == 8


def test_fits_carry_statuses_and_never_a_clamp_value(iso_solve, tmp_path):
    assert set(iso_solve.sigma) == {"mle", "lsq", "sd"}
    assert set(iso_solve.fit_status) == {f"sigma_{e}" for e in tr.SIGMA_ESTIMATORS} | {
        f"beta_{e}" for e in tr.BETA_ESTIMATORS
    }
    assert all(v == "fitted" for v in iso_solve.fit_status.values())
    back = tr.read_theory(tr.write_theory(iso_solve, tmp_path / "t.h5"))
    assert back.fit_status == iso_solve.fit_status


@pytest.mark.parametrize(
    "damage,match",
    [
        ("drop_dataset", "'densities/P_s' is missing"),
        ("bad_shape", "'densities/P_t' has shape"),
        ("drop_fit", "fits@sigma_sd"),
        ("drop_attr", "attribute 'iterations' is missing"),
        ("version", f"format_version 2 is not the supported {tr.FORMAT_VERSION}"),
    ],
)
def test_read_theory_checks_every_field_and_names_the_file(tmp_path, iso_solve, damage, match):

    path = tr.write_theory(iso_solve, tmp_path / "isotropic_full.h5")
    with resealed(path) as h5:
        if damage == "drop_dataset":
            del h5["densities/P_s"]
        elif damage == "bad_shape":
            del h5["densities/P_t"]
            write_dataset(h5["densities"], "P_t", np.ones(7), units="1", description="P_t")
        elif damage == "drop_fit":
            del h5["fits"].attrs["sigma_sd"]
        elif damage == "drop_attr":
            del h5.attrs["iterations"]
        else:
            h5.attrs["format_version"] = 2
    with pytest.raises(tr.TheoryFormatError, match=match) as exc:
        tr.read_theory(path)
    assert "isotropic_full.h5" in str(exc.value)


def test_read_fabric_goes_through_the_checked_tables_reader(tmp_path):

    from edwards.formats.tables import TablesFormatError
    from helpers import write_fixture_ensemble

    path = tmp_path / "ensemble.h5"
    fab = write_fixture_ensemble(path, n_z4=60)
    assert tr.read_fabric(path).shape == fab.shape
    with resealed(path) as h5:
        h5.attrs["format_version"] = 99
    with pytest.raises(TablesFormatError, match="ensemble.h5: format_version 99"):
        tr.read_fabric(path)
