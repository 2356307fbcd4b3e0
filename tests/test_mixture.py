"""The theory by coordination number (edwards.transport.mixture): exact cases first (the flat
measure, the Z = 4 solver), the scaling identity, convergence, small populations, the file."""

import h5py
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from edwards import transport
from h5compare import h5_differences
from h5edit import resealed
from edwards.transport import io as theory_io
from edwards.transport import mixture, modes

SEP = {3: 60.0, 4: 50.0, 5: 40.0, 6: 30.0}


def _fabrics(zs, n, seed=5):
    rng = np.random.default_rng(seed)
    return {z: transport.synthetic_fabric(n, SEP[z], rng, z=z) for z in zs}


@pytest.mark.parametrize("closure", ["full", "separable"])
def test_a_z4_mixture_reproduces_the_z4_solver_to_round_off(closure):
    th = transport.synthetic_fabric(1500, 55.0, np.random.default_rng(2))
    ref = transport.solve(th, 1.0, mode=closure, n_loads=24, seed=4)
    mix = mixture.solve_mixture(
        {4: th}, {4: 1.0}, closure=closure, n_loads=24, seed=4, n_bootstrap=0
    )
    pop = mix.populations[4]
    assert mix.iterations == ref.iterations and mix.converged == ref.converged
    assert mix.lambda_ == 0.0 and mix.mean_z == 4.0
    for a, b in (
        (ref.P_f, mix.P_f),
        (ref.P_fx, mix.P_fx),
        (ref.P_ftheta, mix.P_ftheta),
        (ref.P_s, pop.P_s),
        (ref.P_t, pop.P_t),
    ):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)
    for e in transport.SIGMA_ESTIMATORS:
        assert pop.sigma[e] == pytest.approx(ref.sigma[e], rel=1e-10)
    for e in transport.BETA_ESTIMATORS:
        assert pop.beta[e] == pytest.approx(ref.beta[e], rel=1e-9)


def test_the_flat_measure_gives_gamma_z_minus_2_in_every_population():
    fab = _fabrics((3, 4, 5, 6), 1500)
    res = mixture.solve_mixture(
        fab,
        {3: 0.2, 4: 0.5, 5: 0.2, 6: 0.1},
        closure="flat",
        n_loads=32,
        seed=1,
        lambda_flat=0.7,
        n_bootstrap=30,
    )
    for z, pop in res.populations.items():
        # beta = Z - 2 exactly: the estimators agree within the fabric-bootstrap spread
        for e in ("moments", "mle"):
            assert abs(pop.beta[e] - (z - 2)) < 4 * pop.spread[f"beta_{e}"] + 5e-3, (z, e)
        # and the whole weighted law of t is Gamma(Z - 2, rate lambda_flat)
        centres = 0.5 * (res.t_edges[1:] + res.t_edges[:-1])
        model = stats.gamma.pdf(centres, a=z - 2, scale=1.0 / (z - 2))
        assert np.sum(np.abs(pop.P_t - model) * np.diff(res.t_edges)) < 0.03, z


@pytest.mark.slow  # converged mixture solves
def test_the_scaling_identity_holds_at_the_fixed_point():
    """lambda <t> = (<Z> - 4)/2: exact for one population, and for mixtures below and above
    <Z> = 4 within the discretisation of P (1% of <Z>/2)."""
    fab = _fabrics((3, 4, 5, 6), 1500)
    one = mixture.solve_mixture({5: fab[5]}, {5: 1.0}, n_loads=32, seed=3, n_bootstrap=0)
    assert one.converged
    assert one.identity_lhs == pytest.approx(0.5, abs=5e-3)
    for fr in ({3: 0.3, 4: 0.5, 5: 0.2}, {3: 0.2, 4: 0.45, 5: 0.3, 6: 0.05}):
        res = mixture.solve_mixture({z: fab[z] for z in fr}, fr, n_loads=32, seed=3, n_bootstrap=0)
        assert res.converged
        assert res.identity_rhs == pytest.approx((sum(z * x for z, x in fr.items()) - 4) / 2)
        assert abs(res.identity_lhs - res.identity_rhs) < 0.01 * res.mean_z
        assert np.sign(res.lambda_) == np.sign(res.mean_z - 4)
        assert res.history["mean_force"][-1] == pytest.approx(1.0, abs=1e-9)


def test_z3_shear_is_fixed_by_the_fabric_alone():
    fab = _fabrics((3, 4), 800)
    a = mixture.solve_mixture(
        fab, {3: 0.4, 4: 0.6}, closure="full", n_loads=16, seed=2, n_bootstrap=0
    )
    b = mixture.solve_mixture(
        fab, {3: 0.4, 4: 0.6}, closure="flat", n_loads=16, seed=2, n_bootstrap=0
    )
    np.testing.assert_allclose(a.populations[3].P_s, b.populations[3].P_s, atol=1e-12)
    assert a.populations[3].sigma["sd"] == pytest.approx(b.populations[3].sigma["sd"])
    assert a.populations[4].sigma["sd"] != pytest.approx(b.populations[4].sigma["sd"])


@pytest.mark.slow  # four mixture solves of growing size
def test_population_results_converge_in_fabrics_and_loads():
    """A quarter of the fabrics and a third of the loads move each population's sigma and
    beta by less than four fabric-bootstrap spreads plus the sample-size bias measured in
    perf/bench_mixture.md (1,000 against 16,000 fabrics x 256 loads: beta by up to 4%, beta by
    moments up to 5%, the shared P being estimated from fewer weighted contacts; a wrong
    measure exponent moves beta by a whole unit). With the force table as the data's own
    density (0.4.0: no exponential blend, a tail model only beyond the data) the coarse solve
    lies systematically lower, measured on this very case: beta by mle 3.7-4.5%, by moments
    5.0-6.2% (Z = 3 the largest); the allowance is 5% and 7%."""
    fr = {3: 0.25, 4: 0.45, 5: 0.3}
    big = _fabrics(fr, 4000, seed=8)
    coarse = mixture.solve_mixture(
        {z: f[:1000] for z, f in big.items()}, fr, n_loads=32, seed=1, n_bootstrap=50
    )
    fine = mixture.solve_mixture(big, fr, n_loads=96, seed=1, n_bootstrap=50)
    for z in fr:
        c, f = coarse.populations[z], fine.populations[z]
        for q, e, bias in (
            ("sigma", "mle", 0.01),
            ("beta", "mle", 0.05),
            ("beta", "moments", 0.07),
        ):
            d = abs(getattr(c, q)[e] - getattr(f, q)[e])
            assert d < 4 * c.spread[f"{q}_{e}"] + bias * abs(getattr(f, q)[e]), (z, q, e, d)


def _tables(counts, seed=0):
    """Grain and contact tables with ``counts[z]`` interior non-rattlers of each Z."""
    rng = np.random.default_rng(seed)
    grains, contacts, gid = [], [], 0
    for z, n in counts.items():
        th = (
            transport.synthetic_fabric(n, 360.0 / z / 3, rng, z=z)
            if z >= 3
            else rng.uniform(0, 2 * np.pi, (n, z))
        )
        for row in th:
            grains.append({"seed": 1, "grain": gid, "z": z, "rattler": z < 3})
            for a in row:
                contacts.append({"seed": 1, "grain": gid, "angle": a, "force": rng.exponential()})
            gid += 1
    return pd.DataFrame(grains), pd.DataFrame(contacts)


def test_inputs_take_the_dem_fractions_and_leave_out_small_populations():
    g, c = _tables({3: 300, 4: 500, 5: 180, 6: 12, 7: 3})
    inp = mixture.inputs_from_tables(g, c, [3, 4, 5, 6], n_fabrics=200, seed=0)
    assert sorted(inp.fabrics) == [3, 4, 5]
    assert inp.excluded == {6: 12, 7: 3}  # 6: below MIN_FABRICS; 7: not listed
    assert inp.fractions == pytest.approx({3: 300 / 980, 4: 500 / 980, 5: 180 / 980})
    assert {z: f.shape for z, f in inp.fabrics.items()} == {3: (200, 3), 4: (200, 4), 5: (180, 5)}
    assert inp.dem_forces.size == 300 * 3 + 500 * 4 + 180 * 5
    again = mixture.inputs_from_tables(g, c, [3, 4, 5, 6], n_fabrics=200, seed=0)
    assert all(np.array_equal(inp.fabrics[z], again.fabrics[z]) for z in inp.fabrics)
    with pytest.raises(ValueError, match="no population"):
        mixture.inputs_from_tables(g, c, [8], n_fabrics=200, seed=0)


def test_small_populations_are_flagged_and_too_small_ones_refused():
    fab = _fabrics((4, 6), 400)
    res = mixture.solve_mixture(
        {4: fab[4], 6: fab[6][:60]},
        {4: 0.9, 6: 0.1},
        n_loads=16,
        seed=0,
        min_population=100,
        n_bootstrap=20,
    )
    assert res.populations[6].small_sample and not res.populations[4].small_sample
    assert res.populations[6].spread["beta_mle"] > res.populations[4].spread["beta_mle"]
    with pytest.raises(ValueError, match="population Z = 6: 10 fabric"):
        mixture.solve_mixture({4: fab[4], 6: fab[6][:10]}, {4: 0.9, 6: 0.1}, n_loads=16)


def test_bad_arguments_are_refused_with_the_value_named():
    fab = _fabrics((4,), 100)
    with pytest.raises(ValueError, match="closure = 'x'"):
        mixture.solve_mixture(fab, {4: 1.0}, closure="x")
    with pytest.raises(ValueError, match="fractions for"):
        mixture.solve_mixture(fab, {5: 1.0})
    with pytest.raises(ValueError, match="fraction of Z = 4 is nan"):
        mixture.solve_mixture(fab, {4: float("nan")})
    with pytest.raises(ValueError, match="dem_p"):
        mixture.solve_mixture(fab, {4: 1.0}, closure="dem_p")


def test_dem_p_inserts_a_measured_p_once_at_mean_force_one():
    fab = _fabrics((3, 4, 5), 600)
    fr = {3: 0.3, 4: 0.5, 5: 0.2}
    rng = np.random.default_rng(3)
    f = rng.gamma(2.0, 0.5, 20000)
    a = rng.uniform(0, 2 * np.pi, 20000)
    res = mixture.solve_mixture(
        fab, fr, closure="dem_p", dem_p=(f, a), n_loads=16, seed=0, n_bootstrap=0
    )
    assert res.iterations == 1 and res.converged
    assert res.history["mean_force"][-1] == pytest.approx(1.0, abs=1e-9)
    # a P far from the fixed point: the identity does not hold after one insertion
    full = mixture.solve_mixture(fab, fr, n_loads=16, seed=0, n_bootstrap=0)
    assert abs(full.identity_lhs - full.identity_rhs) < abs(res.identity_lhs - res.identity_rhs)


def test_the_file_round_trips_and_a_damaged_one_is_refused_by_name(tmp_path):
    fab = _fabrics((3, 4, 5), 300)
    res = mixture.solve_mixture(
        fab,
        {3: 0.3, 4: 0.5, 5: 0.2},
        n_loads=8,
        seed=0,
        n_bootstrap=10,
        mode="full_by_z",
        loading="isotropic",
        excluded={6: 4},
    )
    path = transport.write_theory(res, tmp_path / "isotropic_full_by_z.h5")
    # the file's layout is the registry's predicate of the mode it records
    assert theory_io.records_by_z("full_by_z") and not theory_io.records_by_z("full")
    back = transport.read_theory(path)
    assert isinstance(back, transport.TheoryResult) and back.closure == "full"
    assert back.mode == "full_by_z" and back.excluded == {6: 4}
    assert back.lambda_ == res.lambda_ and back.identity_rhs == res.identity_rhs
    assert back.lambda_x is None and back.ratio_target is None  # the Z = 4 theory's fields
    assert back.sigma == res.all["sigma"] and back.beta == res.all["beta"]
    np.testing.assert_array_equal(back.P_s, res.all["P_s"])
    np.testing.assert_array_equal(back.P_ftheta, res.P_ftheta)
    assert sorted(back.populations) == [3, 4, 5]
    assert back.n_fabrics == sum(p.n_fabrics for p in res.populations.values())
    for z, p in res.populations.items():
        q = back.populations[z]
        np.testing.assert_array_equal(q.P_t, p.P_t)
        assert q.sigma == p.sigma and q.beta == p.beta and q.spread == p.spread
        assert q.small_sample == p.small_sample and q.fraction == p.fraction
        assert q.n_available == p.n_available and q.mean_t == p.mean_t
        assert list(q.history) == list(p.history)
    # written again from what was read: equal by content
    again = transport.write_theory(back, tmp_path / "again" / "isotropic_full_by_z.h5")
    assert h5_differences(path, again) == [] and h5_differences(again, path) == []
    z4 = _z4_file(tmp_path)  # a Z = 4 file that claims a mode by Z is refused
    with resealed(z4) as h5:
        h5.attrs["mode"] = "full_by_z"
    with pytest.raises(transport.TheoryFormatError, match="z4.h5.*kind 'z4', not 'mixture'"):
        transport.read_theory(z4)
    with h5py.File(path, "r") as h5:  # every dataset checksummed and described
        names = []
        h5.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        for n in names:
            assert h5[n].fletcher32 and h5[n].attrs["units"] is not None, n
            assert h5[n].attrs["description"], n
        assert h5["populations/Z4/P_t"].attrs["bin_edges"] == '["grids/t_edges"]'
    with h5py.File(path, "a") as h5:
        del h5["populations/Z4/P_s"]
    with pytest.raises(transport.TheoryFormatError, match=r"isotropic_full_by_z.h5.*digest"):
        transport.read_theory(path)


def _z4_file(tmp_path):
    th = transport.synthetic_fabric(100, 55.0, np.random.default_rng(0))
    r = transport.solve(th, 1.0, n_loads=8, max_iterations=2)
    return transport.write_theory(r, tmp_path / "z4.h5")


def test_no_mode_name_ends_with_another_one():
    """Theory files are ``<loading>_<mode>.h5``: a mode ending in ``_<other mode>`` would make
    the file name ambiguous to the workflow's wildcards."""
    names = modes.names()
    for a in names:
        for b in names:
            assert a == b or not a.endswith("_" + b), (a, b)
