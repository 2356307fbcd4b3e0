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
    assert g["tail_width_x2"][1](kw)["grids"]["tail_width"] == 2 * transport.GRID_DEFAULTS[
        "tail_width"]


def test_check_reports_the_changes_of_each_refined_solve(small):
    theta, kw, base, rec = small
    assert set(rec["settings"]) == set(refinement.REFINEMENTS)
    # the variant starts from the base's log density (the check's default warm start)
    r = transport.solve(theta, 1.0, warm_start=base.final_density,
                        **refinement.REFINEMENTS["half_f_bins"][1](kw))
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
    for name, s in rec["settings"].items():
        assert back["settings"][name]["description"] == s["description"]
        for q, v in s["relative_change"].items():
            assert back["settings"][name]["relative_change"][q] == pytest.approx(v, rel=1e-12)
    assert transport.read_theory(transport.write_theory(base, tmp_path / "u.h5")).refinement \
        is None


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
        transport.solve(theta, 1.0, samples=transport.make_samples(theta, n_loads=8, seed=4),
                        **kw)
    with pytest.raises(ValueError, match="do not match"):
        transport.solve(theta[1:], 1.0, samples=samples, **kw)


def test_the_mixture_check_covers_every_population_and_shares_the_samples():
    """check_mixture: one record with the quantities of every population; the variants that
    keep the sampling reuse the base's populations (the same numbers as a fresh draw)."""
    from edwards.transport import mixture

    rng = np.random.default_rng(0)
    fabrics = {z: transport.synthetic_fabric(150, s, rng, z=z) for z, s in ((4, 50.0), (5, 40.0))}
    fr = {4: 0.6, 5: 0.4}
    kw = dict(closure="full", n_loads=8, max_iterations=20, n_bootstrap=0,
              grids={"pool_angles": True})
    rec = refinement.check_mixture(fabrics, fr, **kw)
    assert set(rec["settings"]) == set(refinement.REFINEMENTS)
    assert {q.split("_")[0] for q in rec["quantities"]} == {"Z4", "Z5"}
    # a fresh draw of the base and of the variant (warm-started from that base, as the check)
    base = mixture.solve_mixture(fabrics, fr, **kw)
    fresh = mixture.solve_mixture(fabrics, fr, warm_start=base.final_density,
                                  **refinement.REFINEMENTS["half_f_bins"][1](kw))
    got = rec["settings"]["half_f_bins"]["values"]["Z5_beta_mle"]
    assert got == pytest.approx(fresh.populations[5].beta["mle"], rel=1e-12)
    with pytest.raises(ValueError, match="do not match"):
        mixture.solve_mixture(fabrics, fr, samples=mixture.make_populations(
            fabrics, fr, n_loads=8, seed=1), **kw)
