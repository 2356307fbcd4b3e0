"""edwards.transport.refinement: the refinement check of the theory's numerical choices and its
record in the theory file."""

from __future__ import annotations

import numpy as np
import pytest

from edwards import transport
from edwards.transport import refinement


@pytest.fixture(scope="module")
def small():
    theta = transport.synthetic_fabric(300, 60.0, transport.stream_rng(0, "fabric"))
    kw = dict(mode="separable", n_loads=8, seed=0, max_iterations=30)
    base = transport.solve(theta, 1.0, **kw)
    return theta, kw, base, refinement.check(theta, 1.0, base=base, **kw)


def test_each_refinement_changes_one_choice():
    kw = {"n_loads": 16, "grids": {"n_f": 40}}
    g = refinement.REFINEMENTS
    assert g["half_f_bins"][1](kw)["grids"]["n_f"] == 80
    assert g["loads_x2"][1](kw)["n_loads"] == 32 and g["loads_x2"][1](kw)["grids"] == {"n_f": 40}
    b = g["tail_n_min_x4"][1](kw)["grids"]
    assert b["tail_n_min"] == 4 * transport.GRID_DEFAULTS["tail_n_min"] and b["n_f"] == 40
    assert (
        g["tail_width_x2"][1](kw)["grids"]["tail_width"]
        == 2 * transport.GRID_DEFAULTS["tail_width"]
    )


def test_check_reports_the_changes_of_each_refined_solve(small):
    theta, kw, base, rec = small
    assert set(rec["settings"]) == set(refinement.REFINEMENTS)
    # the variant starts from the base's log density (the check's default warm start)
    # at the variants' stopping rule (each tolerance at least VARIANT_TOLERANCES)
    vkw = refinement.REFINEMENTS["half_f_bins"][1](kw)
    assert rec["variant_tolerances"] == refinement.VARIANT_TOLERANCES
    r = transport.solve(
        theta, 1.0, warm_start=base.final_density, **{**vkw, **refinement.VARIANT_TOLERANCES}
    )
    s = rec["settings"]["half_f_bins"]
    assert s["values"]["beta_mle"] == pytest.approx(r.beta["mle"], rel=1e-12)
    assert s["relative_change"]["beta_mle"] == pytest.approx(r.beta["mle"] / base.beta["mle"] - 1)
    worst = max(abs(v) for t in rec["settings"].values() for v in t["relative_change"].values())
    assert rec["max_relative_change"] == pytest.approx(worst)
    assert rec["passes"] == (worst < refinement.TOLERANCE)


def test_a_blend_that_changes_nothing_passes_and_a_not_fitted_value_fails():
    base = {"sigma_mle": 0.25, "beta_mle": 4.0}
    ok = refinement.record(base, {"x": {"values": {"sigma_mle": 0.2501, "beta_mle": 4.002}}})
    assert ok["passes"] and ok["max_relative_change"] == pytest.approx(5e-4)
    bad = refinement.record(base, {"x": {"values": {"sigma_mle": 0.25, "beta_mle": np.nan}}})
    assert not bad["passes"] and bad["settings"]["x"]["relative_change"]["beta_mle"] is None


def test_the_record_round_trips_through_the_theory_file(small, tmp_path):
    import dataclasses

    _, _, base, rec = small
    path = transport.write_theory(dataclasses.replace(base, refinement=rec), tmp_path / "t.h5")
    back = transport.read_theory(path).refinement
    assert back["passes"] == rec["passes"] and back["tolerance"] == rec["tolerance"]
    assert back["variant_tolerances"] == rec["variant_tolerances"]
    for name, s in rec["settings"].items():
        assert back["settings"][name]["description"] == s["description"]
        for q, v in s["relative_change"].items():
            assert back["settings"][name]["relative_change"][q] == pytest.approx(v, rel=1e-12)
    assert transport.read_theory(transport.write_theory(base, tmp_path / "u.h5")).refinement is None


def test_shared_samples_give_the_numbers_of_a_fresh_draw_and_refuse_other_settings():
    """A solve on the sample set of make_samples is the solve that draws its own (every
    density and fit equal), and samples drawn with other settings are refused by name."""
    theta = transport.synthetic_fabric(200, 60.0, transport.stream_rng(1, "fabric"))
    kw = dict(mode="full", n_loads=8, seed=3, max_iterations=5)
    samples = transport.make_samples(theta, n_loads=8, seed=3)
    a = transport.solve(theta, 1.0, **kw)
    b = transport.solve(theta, 1.0, samples=samples, **kw)
    for name in ("P_ftheta", "P_f", "P_s", "P_t"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.sigma == b.sigma and a.beta == b.beta
    with pytest.raises(ValueError, match="do not match"):
        transport.solve(theta, 1.0, samples=transport.make_samples(theta, n_loads=8, seed=4), **kw)
    with pytest.raises(ValueError, match="do not match"):
        transport.solve(theta[1:], 1.0, samples=samples, **kw)


def test_the_mixture_check_covers_every_population_and_shares_the_samples():
    """check_mixture: one record with the quantities of every population; the variants that
    keep the sampling reuse the base's populations (the same numbers as a fresh draw)."""
    from edwards.transport import mixture

    rng = np.random.default_rng(0)
    fabrics = {z: transport.synthetic_fabric(150, s, rng, z=z) for z, s in ((4, 50.0), (5, 40.0))}
    fr = {4: 0.6, 5: 0.4}
    kw = dict(
        closure="full", n_loads=8, max_iterations=20, n_bootstrap=0, grids={"pool_angles": True}
    )
    rec = refinement.check_mixture(fabrics, fr, **kw)
    assert set(rec["settings"]) == set(refinement.REFINEMENTS)
    assert {q.split("_")[0] for q in rec["quantities"]} == {"Z4", "Z5"}
    # a fresh draw of the base and of the variant (warm-started from that base, as the check)
    base = mixture.solve_mixture(fabrics, fr, **kw)
    fresh = mixture.solve_mixture(
        fabrics,
        fr,
        warm_start=base.final_density,
        **{**refinement.REFINEMENTS["half_f_bins"][1](kw), **refinement.VARIANT_TOLERANCES},
    )
    got = rec["settings"]["half_f_bins"]["values"]["Z5_beta_mle"]
    assert got == pytest.approx(fresh.populations[5].beta["mle"], rel=1e-12)
    with pytest.raises(ValueError, match="do not match"):
        mixture.solve_mixture(
            fabrics, fr, samples=mixture.make_populations(fabrics, fr, n_loads=8, seed=1), **kw
        )


def test_the_jackknife_recovers_the_monte_carlo_error_of_independent_replicates():
    """fitting.jackknife_errors on one sample set estimates the spread of the estimate over
    independent sample sets (iid loads, equal weights)."""
    from edwards.transport import fitting

    only = (("sigma", "sd"), ("beta", "mle"), ("beta", "moments"))
    F, L, B = 100, 64, 8
    rng = np.random.default_rng(5)

    def draw():
        s = np.clip(rng.normal(0.0, 0.25, (F, L)), -1, 1)
        t = rng.gamma(4.0, 0.25, (F, L))
        return s, t, np.full((F, L), 1.0 / (F * L))

    reps = {f"{k}_{e}": [] for k, e in only}
    ses = {k: [] for k in reps}
    for _ in range(60):
        s, t, w = draw()
        sig, bet, _ = fitting.fit_estimates(s, t, w, only)
        for k, e in only:
            reps[f"{k}_{e}"].append((sig if k == "sigma" else bet)[e])
        for k, v in fitting.jackknife_errors(s, t, w, only, B).items():
            ses[k].append(v)
    for k in reps:
        ratio = np.mean(ses[k]) / np.std(reps[k], ddof=1)
        assert 0.7 < ratio < 1.4, (k, ratio)
    # fewer load columns than groups, or one group: no error, not a number
    s, t, w = draw()
    assert all(
        np.isnan(v)
        for v in fitting.jackknife_errors(s[:, :6], t[:, :6], w[:, :6], only, 8).values()
    )
    assert all(np.isnan(v) for v in fitting.jackknife_errors(s, t, w, only, 1).values())


def test_a_redrawing_refinement_is_judged_by_its_monte_carlo_errors_and_a_kept_one_by_1pct():
    """The same 1.5% change fails under a refinement that keeps the samples, passes under
    loads_x2 when the combined Monte Carlo errors put its threshold at 3 x hypot(0.5, 0.5)% =
    2.12%, and fails under loads_x2 when the errors are small; the thresholds are recorded and
    round-trip through the file's attributes."""
    base = {"beta_mle": 4.0}
    ch = {"values": {"beta_mle": 4.06}}
    se = {"beta_mle": 0.02}  # 0.5% of 4.0
    kept = refinement.record(base, {"half_f_bins": ch}, base_mc=se)
    assert not kept["passes"] and kept["settings"]["half_f_bins"]["threshold"]["beta_mle"] == 0.01
    redrawn = refinement.record(base, {"loads_x2": {**ch, "mc_error": se}}, base_mc=se)
    thr = redrawn["settings"]["loads_x2"]["threshold"]["beta_mle"]
    assert thr == pytest.approx(refinement.MC_Z * np.hypot(0.005, 0.005))
    assert redrawn["passes"] and redrawn["worst"]["quantity"] == "beta_mle"
    small_se = {"beta_mle": 0.001}
    sharp = refinement.record(base, {"loads_x2": {**ch, "mc_error": small_se}}, base_mc=small_se)
    assert not sharp["passes"] and sharp["settings"]["loads_x2"]["threshold"]["beta_mle"] == 0.01
    # no Monte Carlo errors (a base read from a file): the tolerance
    assert not refinement.record(base, {"loads_x2": {**ch, "mc_error": se}})["passes"]
    back = refinement.from_attrs(refinement.flat_attrs(redrawn))
    assert back["passes"] and back["worst"] == redrawn["worst"]
    assert back["mc_error"] == redrawn["mc_error"]
    # a group written before thresholds were recorded reads with the tolerance as threshold
    old = {
        k: v
        for k, v in refinement.flat_attrs(redrawn).items()
        if "threshold" not in k and "mc_" not in k
    }
    assert not refinement.from_attrs(old)["passes"]


def test_a_solve_asked_for_monte_carlo_errors_has_the_same_numbers(small):
    theta, kw, base, _ = small
    r = transport.solve(theta, 1.0, **kw, **refinement.BASE_MC)
    assert r.sigma == base.sigma and r.beta == base.beta
    assert np.array_equal(r.P_t, base.P_t) and base.mc_error is None
    assert set(r.mc_error) == {f"{k}_{e}" for k, e in refinement.QUANTITIES}
    r16 = transport.solve(theta, 1.0, **{**kw, "n_loads": 16}, **refinement.BASE_MC)
    assert all(np.isfinite(v) and v > 0 for v in r16.mc_error.values())
