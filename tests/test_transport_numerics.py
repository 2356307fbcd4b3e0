"""The numerics of the theory's fixed point: the force table's density (the data's own, a tail
model beyond), the angle test, Anderson acceleration and the convergence measures J and the
identity gap."""

from __future__ import annotations

import numpy as np
import pytest

from edwards import transport as tr
from edwards.transport import acceleration, angles, density, mixture


def _column(rng, n=200_000, df=0.125, nf=80):
    """CIC-free test column: exponential forces binned (h), with h2 = h / n (unit weights)."""
    f = rng.exponential(1.0, n)
    h = np.bincount(np.minimum((f / df).astype(int), nf), minlength=nf + 1)[:nf] / n
    return h, h / n


def test_the_density_is_the_histograms_own_inside_the_data_and_a_tail_beyond():
    rng = np.random.default_rng(0)
    h, h2 = _column(rng)
    df = 0.125
    logp, m = density.column_log_density(h, h2, df, n_min=50.0)
    neff = h**2 / np.where(h2 > 0, h2, 1)
    j_end = density.data_end(neff, 50.0)
    assert 40 < j_end < 79
    # inside the data: the histogram itself, no model blended in, from the third bin on; the
    # first two (a falling density) are the point values of the log-singular start
    own = np.log(h[: j_end + 1] / (h.sum() * df))
    np.testing.assert_allclose(logp[2 : j_end + 1], own[2:], rtol=0, atol=1e-13)
    np.testing.assert_allclose(
        logp[:2], density.log_singular_start(own, np.ones(own.size))[:2], rtol=0, atol=1e-13
    )
    # beyond the data (weight 0): a straight line in ln P with the slope of an exponential
    c = (np.arange(h.size) + 0.5) * df
    beyond = np.flatnonzero(density.data_weight(neff, 50.0) == 0)
    assert beyond.size > 5 and beyond[0] > j_end
    np.testing.assert_allclose(np.diff(logp[beyond]) / df, m, rtol=1e-10)
    assert m == pytest.approx(-1.0, abs=0.15)
    # continuous in the sample weights: a bin crossing the data threshold moves ln P a little
    k = j_end + 1
    for eps in (1e-6, -1e-6):
        h_eps = h.copy()
        h_eps[k] *= 1 + eps
        lp_eps, _ = density.column_log_density(h_eps, h2 * (1 + eps) ** 2, df, n_min=50.0)
        assert np.max(np.abs(lp_eps - logp)) < 1e-3
    # an empty column has no data: the pooled density stands in, never -inf
    lp, sl = tr.smooth_log_density(
        np.stack([h, np.zeros_like(h)], 1), np.stack([h2, np.zeros_like(h2)], 1), df
    )
    np.testing.assert_array_equal(lp[1], lp[0])
    assert np.all(np.isfinite(lp)) and c.size == lp.shape[1]


def test_pooled_columns_share_one_density():
    rng = np.random.default_rng(1)
    cols = [_column(rng) for _ in range(3)]
    h = np.stack([c[0] for c in cols], 1)
    h2 = np.stack([c[1] for c in cols], 1)
    lp, sl = tr.smooth_log_density(h, h2, 0.125, pool=True)
    assert np.all(lp == lp[0]) and np.all(sl == sl[0])
    lp_sep, _ = tr.smooth_log_density(h, h2, 0.125, pool=False)
    assert not np.all(lp_sep == lp_sep[0])


@pytest.mark.parametrize("dependent", [True, False])
def test_the_angle_test_finds_a_built_in_angle_dependence_and_none_where_there_is_none(dependent):
    rng = np.random.default_rng(5)
    n = 60_000
    theta = rng.uniform(0, 2 * np.pi, n)
    mean = 1.0 + (0.15 * np.cos(2 * theta) if dependent else np.zeros(n))
    forces = rng.gamma(2.0, mean / 2.0)
    res = angles.angle_test(forces, theta)
    assert res["dof"] == (res["n_force_bins"] - 1) * (9 - 1)
    if dependent:
        assert res["verdict"] == angles.DEPENDENT and res["p"] < 1e-6
    else:
        assert res["verdict"] == angles.INDEPENDENT and res["p"] > angles.ALPHA
    assert angles.pool_angles(res, anisotropic=False) is (not dependent)
    assert angles.pool_angles(res, anisotropic=True) is False


def test_the_angle_test_refuses_bad_input_by_name():
    with pytest.raises(ValueError, match="equal"):
        angles.angle_test(np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match=">= 0"):
        angles.angle_test(-np.ones(3), np.ones(3))


def test_anderson_solves_a_linear_fixed_point_in_a_few_steps():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(6, 6))
    A = 0.9 * A / np.max(np.abs(np.linalg.eigvals(A)))  # contraction, rate 0.9
    b = rng.normal(size=6)
    x_star = np.linalg.solve(np.eye(6) - A, b)
    acc, x = acceleration.Anderson(depth=6), np.zeros(6)
    for _ in range(10):
        x = acc.step(x, A @ x + b)
    assert np.max(np.abs(x - x_star)) < 1e-8
    x = np.zeros(6)
    for _ in range(10):
        x = A @ x + b
    assert np.max(np.abs(x - x_star)) > 1e-3  # the plain iteration is far from it


def test_anderson_reaches_the_plain_iterations_fixed_point_in_fewer_steps():
    theta = tr.synthetic_fabric(2000, 60.0, tr.stream_rng(0, "fabric"))
    kw = dict(
        mode="full",
        n_loads=32,
        max_iterations=200,
        tolerance_l1=1e-7,
        tolerance_params=1e-6,
        grids={"pool_angles": True},
    )
    plain = tr.solve(theta, 1.0, acceleration="plain", **kw)
    fast = tr.solve(theta, 1.0, acceleration="anderson", **kw)
    assert plain.converged and fast.converged
    assert fast.iterations < 0.7 * plain.iterations
    for e in ("mle", "sd"):
        assert fast.sigma[e] == pytest.approx(plain.sigma[e], rel=1e-5)
    assert fast.beta["mle"] == pytest.approx(plain.beta["mle"], rel=1e-5)
    with pytest.raises(ValueError, match="acceleration = 'newton'"):
        tr.solve(theta, 1.0, acceleration="newton", **kw)


def test_cell_anderson_solves_a_linear_fixed_point_and_leaves_massless_cells_out():
    """CellAnderson: the first call is the map value itself; on a linear contraction of the
    cells with weight it converges like Anderson, a cell without weight stays at 0."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 5))
    A = 0.9 * A / np.max(np.abs(np.linalg.eigvals(A)))
    b = rng.normal(size=5)
    x_star = np.linalg.solve(np.eye(5) - A, b)
    mass = np.array([1.0, 2.0, 0.5, 1.0, 3.0, 0.0])
    acc = acceleration.CellAnderson(depth=5)
    g0 = np.append(b, 7.0)
    np.testing.assert_array_equal(acc.step(g0, mass), g0)
    x = g0
    for _ in range(12):
        x = acc.step(np.append(A @ x[:5] + b, 7.0), mass)
    assert np.max(np.abs(x[:5] - x_star)) < 1e-8
    assert x[5] == 0.0


def test_cell_values_reproduce_the_conditional_logmean():
    """_conditional_logmean (= _from_cells of _cell_logmean) against a brute-force reference:
    per (t, s) cell the log of the W-weighted mean of exp(A), cells without weight included
    (their states keep their own A)."""
    from edwards.transport import kernels

    rng = np.random.default_rng(4)
    A = rng.normal(size=(50, 8))
    W = rng.random((50, 8))
    W[:, :2] = 0.0
    cell = rng.integers(0, 30, size=(50, 8))
    cell[:, :2] = 30  # cell 30: no weight at all
    vals, mass = kernels._cell_logmean(A, W, cell, 31)
    assert mass[30] == 0.0 and vals[30] == 0.0
    ref = A.copy()
    for c in range(30):
        m = cell == c
        if W[m].sum() > 0:
            ref[m] = np.log(np.sum(W[m] * np.exp(A[m])) / W[m].sum())
    np.testing.assert_allclose(
        kernels._conditional_logmean(A, W, cell, 31), ref, rtol=0, atol=1e-13
    )
    np.testing.assert_array_equal(
        kernels._from_cells(A, vals, mass, cell), kernels._conditional_logmean(A, W, cell, 31)
    )


@pytest.mark.parametrize("kind", ["z4", "mixture"])
def test_anderson_reaches_the_separable_closures_plain_fixed_point_in_fewer_steps(kind):
    """The separable closure (eq. 4), accelerated on its cell values: the same fixed point as
    the plain iteration (sigma, beta and P_f to the tolerance's effect) in fewer steps."""
    tight = dict(
        max_iterations=200, tolerance_l1=1e-7, tolerance_params=1e-6, grids={"pool_angles": True}
    )
    if kind == "z4":
        theta = tr.synthetic_fabric(2000, 60.0, tr.stream_rng(0, "fabric"))
        plain, fast = (
            tr.solve(theta, 1.0, mode="separable", n_loads=32, acceleration=a, **tight)
            for a in ("plain", "anderson")
        )
        pairs = [(fast, plain)]
    else:
        rng = np.random.default_rng(0)
        sep = {3: 60.0, 4: 50.0, 5: 40.0, 6: 30.0}
        fabrics = {z: tr.synthetic_fabric(800, sep[z], rng, z=z) for z in sep}
        fr = {3: 0.26, 4: 0.43, 5: 0.26, 6: 0.05}
        plain, fast = (
            mixture.solve_mixture(
                fabrics, fr, closure="separable", n_loads=32, n_bootstrap=0, acceleration=a, **tight
            )
            for a in ("plain", "anderson")
        )
        pairs = [(fast.populations[z], plain.populations[z]) for z in sep]
    assert plain.converged and fast.converged
    assert fast.iterations < 0.7 * plain.iterations
    for f, p in pairs:
        for e in ("mle", "sd"):
            assert f.sigma[e] == pytest.approx(p.sigma[e], rel=1e-5)
        assert f.beta["mle"] == pytest.approx(p.beta["mle"], rel=1e-5)
    np.testing.assert_allclose(fast.P_f, plain.P_f, rtol=0, atol=1e-5 * plain.P_f.max())


def test_the_z4_convergence_measures():
    """Isotropic: lambda = 0, so the identity gap is 0 and the per-fabric scaling identity
    makes J = -1 up to the Monte Carlo error of the load samples; the flat measure has no P."""
    theta = tr.synthetic_fabric(2000, 60.0, tr.stream_rng(0, "fabric"))
    r = tr.solve(
        theta,
        1.0,
        mode="full",
        n_loads=32,
        tolerance_l1=1e-6,
        tolerance_params=1e-5,
        grids={"pool_angles": True},
    )
    c = r.convergence
    assert c["identity_gap"] == 0.0
    assert c["J"] == pytest.approx(-1.0, abs=1e-3)
    assert c["scaling_residual"] == pytest.approx(2 * c["J"] + 2, abs=1e-12)
    flat = tr.solve(theta, 1.0, mode="flat", n_loads=32)
    assert np.isnan(flat.convergence["J"])


def test_the_mixture_identity_gap_is_the_score_defect_and_shrinks_with_the_bins():
    """lambda <t> - (Zbar - 4)/2 = (Zbar/2)(J + 1) - scaling residual (an exact relation of
    the recorded numbers), the scaling residual is Monte Carlo-small, and the gap shrinks when
    the force table is refined (80 -> 160 bins)."""
    rng = np.random.default_rng(0)
    sep = {4: 50.0, 5: 40.0, 6: 30.0}
    fabrics = {z: tr.synthetic_fabric(1500, sep[z], rng, z=z) for z in sep}
    fr = {4: 0.43, 5: 0.26, 6: 0.05}
    gaps = []
    for nf in (80, 160):
        r = mixture.solve_mixture(
            fabrics,
            fr,
            closure="full",
            n_loads=32,
            tolerance_l1=1e-7,
            tolerance_params=1e-6,
            n_bootstrap=0,
            grids={"n_f": nf, "pool_angles": True},
        )
        c = r.convergence
        assert r.converged
        assert c["identity_gap"] == pytest.approx(r.identity_lhs - r.identity_rhs, abs=1e-12)
        assert c["identity_gap"] == pytest.approx(
            r.mean_z / 2 * (c["J"] + 1) - c["scaling_residual"], abs=1e-10
        )
        assert abs(c["scaling_residual"]) < 2e-3
        gaps.append(abs(c["identity_gap"]))
    assert gaps[1] < gaps[0]


def test_the_angle_test_counts_each_contact_once():
    """A contact between two non-rattlers is two rows of the contacts table (one per end, the
    second flagged not unique): the test takes it once, and rattlers' contacts not at all."""
    import pandas as pd

    grains = pd.DataFrame({"seed": [1, 1, 1], "grain": [0, 1, 2], "rattler": [False, False, True]})
    contacts = pd.DataFrame(
        {
            "seed": [1, 1, 1],
            "grain": [0, 1, 2],
            "other": [1, 0, 0],
            "force": [2.0, 2.0, 5.0],
            "angle": [0.3, 0.3 + np.pi, 1.0],
            "unique": [True, False, True],
        }
    )
    f, a = angles.contacts_once(grains, contacts)
    assert f.tolist() == [2.0] and a.tolist() == [0.3]
