"""The refinement variants start from the base's converged log density (edwards.transport.warm):
the same fixed point as a cold start, in fewer iterations, for the Z = 4 solver and the theory
by coordination number; the base solve itself is untouched."""

from __future__ import annotations

import numpy as np
import pytest

from edwards import transport
from edwards.transport import mixture, refinement, warm

#: the scene's tolerances; angle columns pooled, as the paper scene's force table (a small
#: fabric's table per angle column is mostly tail model)
TIGHT = dict(
    tolerance_l1=1e-6, tolerance_params=1e-5, max_iterations=200, grids={"pool_angles": True}
)
#: warm and cold stop within a few parameter tolerances of the same fixed point
SAME = 2e-4


def _interp(f, logp, slope, edges):
    """The kernels' reading of a tabulated log density (kernels._interp_logp), column 0."""
    from edwards.transport import kernels

    df = float(edges[1] - edges[0])
    return np.array([kernels._interp_logp(x, 0, logp, slope, df) for x in np.ravel(f)])


def test_rebinning_keeps_the_function_the_kernels_read():
    rng = np.random.default_rng(3)
    edges = np.linspace(0, 10, 41)
    logp, slope = np.cumsum(-rng.uniform(0, 0.5, (1, 40)), axis=1), np.array([-0.7])
    fine = np.linspace(0, 10, 81)
    lp2, sl2 = warm.on_grid(warm.of(edges, logp, slope), fine, 1)
    assert lp2.shape == (1, 80) and sl2[0] == slope[0]
    # the finer table holds the coarse reading at its own centres, and its tail is the same
    # line; between its centres it is linear, so it rounds the coarse kinks off
    c = 0.5 * (fine[1:] + fine[:-1])
    np.testing.assert_allclose(lp2[0], _interp(c, logp, slope, edges), rtol=0, atol=1e-12)
    f = np.linspace(10, 14, 101)
    np.testing.assert_allclose(
        _interp(f, lp2, sl2, fine), _interp(f, logp, slope, edges), rtol=0, atol=1e-12
    )
    same, _ = warm.on_grid(warm.of(edges, logp, slope), edges, 1)
    np.testing.assert_array_equal(same, logp)


def test_a_warm_start_of_another_shape_is_refused_by_name():
    with pytest.raises(ValueError, match="do not agree"):
        warm.of(np.linspace(0, 10, 41), np.zeros((1, 39)), np.zeros(1))
    with pytest.raises(ValueError, match="angle columns"):
        warm.on_grid(
            warm.of(np.linspace(0, 10, 41), np.zeros((2, 40)), np.zeros(2)),
            np.linspace(0, 10, 41),
            1,
        )


def _values(res):
    return refinement._values(res)


@pytest.fixture(scope="module", params=["full", "separable"])
def z4(request):
    theta = transport.synthetic_fabric(400, 60.0, transport.stream_rng(1, "fabric"))
    kw = dict(mode=request.param, n_loads=16, seed=2, **TIGHT)
    base = transport.solve(theta, 1.0, **kw)
    return theta, kw, base


@pytest.mark.parametrize("name", list(refinement.REFINEMENTS))
def test_a_warm_variant_reaches_the_cold_fixed_point_in_fewer_iterations(z4, name):
    theta, kw, base = z4
    assert base.converged
    rkw = refinement.REFINEMENTS[name][1](kw)
    cold = transport.solve(theta, 1.0, **rkw)
    hot = transport.solve(theta, 1.0, warm_start=base.final_density, **rkw)
    assert cold.converged and hot.converged
    assert hot.iterations < cold.iterations, (name, hot.iterations, cold.iterations)
    for q, v in _values(cold).items():
        assert _values(hot)[q] == pytest.approx(v, rel=SAME), (name, q)


def test_the_check_warm_starts_its_variants_and_says_so(z4):
    theta, kw, base = z4
    rec = refinement.check(theta, 1.0, base=base, refinements=["half_f_bins"], **kw)
    assert rec["warm_start"] is True
    hot = transport.solve(
        theta,
        1.0,
        warm_start=base.final_density,
        **refinement._variant_stop(refinement.REFINEMENTS["half_f_bins"][1](kw)),
    )
    assert rec["settings"]["half_f_bins"]["values"] == pytest.approx(_values(hot), rel=1e-12)
    cold = refinement.check(
        theta, 1.0, base=base, refinements=["half_f_bins"], warm_start=False, **kw
    )
    assert cold["warm_start"] is False
    assert refinement.from_attrs(refinement.flat_attrs(rec))["warm_start"] is True


def test_the_base_solve_is_unchanged_by_a_warm_start_elsewhere(z4):
    theta, kw, base = z4
    again = transport.solve(theta, 1.0, **kw)
    np.testing.assert_array_equal(again.P_ftheta, base.P_ftheta)
    assert again.iterations == base.iterations and _values(again) == _values(base)


@pytest.mark.parametrize("closure", ["full", "separable"])
def test_a_warm_mixture_variant_reaches_the_cold_fixed_point_in_fewer_iterations(closure):
    rng = np.random.default_rng(5)
    fab = {
        z: transport.synthetic_fabric(400, s, rng, z=z)
        for z, s in ((3, 60.0), (4, 50.0), (5, 40.0))
    }
    fr = {3: 0.3, 4: 0.5, 5: 0.2}
    kw = dict(closure=closure, n_loads=16, seed=3, n_bootstrap=0, **TIGHT)
    base = mixture.solve_mixture(fab, fr, **kw)
    assert base.converged
    for name in ("half_f_bins", "loads_x2"):
        rkw = refinement.REFINEMENTS[name][1](kw)
        cold = mixture.solve_mixture(fab, fr, **rkw)
        hot = mixture.solve_mixture(fab, fr, warm_start=base.final_density, **rkw)
        assert cold.converged and hot.converged
        assert hot.iterations < cold.iterations, (name, hot.iterations, cold.iterations)
        vc, vh = refinement._mixture_values(cold), refinement._mixture_values(hot)
        for q, v in vc.items():
            assert vh[q] == pytest.approx(v, rel=SAME), (closure, name, q)


def test_a_separable_warm_start_is_the_bases_own_last_state():
    """The separable closure's warm start carries its cell values (the state its map
    remembers): from the base's final density at the base's own settings the start weights
    are the base's last ones (same sigma and beta), for the Z = 4 solver and the mixture."""
    theta = transport.synthetic_fabric(400, 60.0, transport.stream_rng(1, "fabric"))
    kw = dict(mode="separable", n_loads=16, seed=2, **TIGHT)
    base = transport.solve(theta, 1.0, **kw)
    cells = base.final_density.cells
    assert cells is not None and cells.shape == (np.prod(transport.solver.SEPARABLE_CELLS),)
    again = transport.solve(theta, 1.0, warm_start=base.final_density, **kw)
    for k in ("sigma", "beta_mle", "beta_moments"):
        assert again.history[k][0] == pytest.approx(base.history[k][-1], rel=1e-12, abs=0), k
    assert again.iterations <= base.iterations // 2
    rng = np.random.default_rng(5)
    fab = {
        z: transport.synthetic_fabric(400, s, rng, z=z)
        for z, s in ((3, 60.0), (4, 50.0), (5, 40.0))
    }
    fr = {3: 0.3, 4: 0.5, 5: 0.2}
    mkw = dict(closure="separable", n_loads=16, seed=3, n_bootstrap=0, **TIGHT)
    mbase = mixture.solve_mixture(fab, fr, **mkw)
    assert mbase.final_density.cells.shape == (3 * np.prod(transport.solver.SEPARABLE_CELLS),)
    magain = mixture.solve_mixture(fab, fr, warm_start=mbase.final_density, **mkw)
    for z in fab:
        h0, h1 = magain.populations[z].history, mbase.populations[z].history
        for k in ("sigma", "beta_mle", "beta_moments"):
            assert h0[k][0] == pytest.approx(h1[k][-1], rel=1e-10, abs=0), (z, k)
    # the full closure has no cell values: its warm start is the log density alone
    full = transport.solve(theta, 1.0, **dict(kw, mode="full"))
    assert full.final_density.cells is None


def test_a_variant_fits_only_the_quantities_it_is_compared_on(z4):
    """fit_only: the requested estimates are the full solve's, bit for bit; the others NaN and
    marked not requested (the mixture's ``all`` fits too)."""
    theta, kw, base = z4
    only = transport.solve(theta, 1.0, fit_only=refinement.QUANTITIES, **kw)
    assert refinement._values(only) == refinement._values(base)
    assert (
        np.isnan(only.beta["tail"]) and only.fit_status["beta_tail"] == "not fitted (not requested)"
    )
    assert base.fit_status["beta_tail"] != "not fitted (not requested)"
    rng = np.random.default_rng(5)
    fab = {z: transport.synthetic_fabric(300, s, rng, z=z) for z, s in ((3, 60.0), (4, 50.0))}
    mkw = dict(closure="full", n_loads=16, seed=3, n_bootstrap=0, **TIGHT)
    full = mixture.solve_mixture(fab, {3: 0.4, 4: 0.6}, **mkw)
    part = mixture.solve_mixture(fab, {3: 0.4, 4: 0.6}, fit_only=refinement.QUANTITIES, **mkw)
    assert refinement._mixture_values(part) == refinement._mixture_values(full)
    assert np.isnan(part.populations[3].sigma["lsq"]) and np.isnan(part.all["beta"]["mle"])


@pytest.mark.parametrize("name", list(refinement.REFINEMENTS))
def test_the_variants_stopping_rule_costs_far_less_than_the_checks_tolerance(z4, name):
    """A variant stopped at VARIANT_TOLERANCES gives the values of the same variant stopped at
    the base's tolerances to well within a tenth of the check's 1% tolerance, in no more
    iterations."""
    theta, kw, base = z4
    rkw = refinement.REFINEMENTS[name][1](kw)
    tight = transport.solve(theta, 1.0, warm_start=base.final_density, **rkw)
    loose = transport.solve(
        theta, 1.0, warm_start=base.final_density, **refinement._variant_stop(rkw)
    )
    assert loose.converged and loose.iterations <= tight.iterations
    for q, v in _values(tight).items():
        assert _values(loose)[q] == pytest.approx(v, rel=refinement.TOLERANCE / 10), (name, q)
