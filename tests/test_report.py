"""edwards.report.sections: the fit_parameters.json schema, the verdicts and report.md."""

from __future__ import annotations

import json
import math

import pytest


from conftest import json_numbers
from edwards.report import claims, sections
from helpers import fake_result


def test_fit_parameters_has_the_documented_schema(dem_fits, tmp_path):
    theories = {
        "isotropic": {"full": fake_result()},
        "compressed_x": {"full": fake_result("compressed_x", 1.5)},
    }
    fp = sections.fit_parameters(
        dem_fits,
        theories,
        scene="unit",
        scene_parameters={"n_grains": 9},
        versions={"numpy": "x"},
        git_commit="abc",
        timings={"rules": {}, "total_s": 0.0, "files": []},
    )
    path = tmp_path / "fit_parameters.json"
    sections.write_json(fp, path)
    back = json.loads(path.read_text())
    assert back["schema_version"] == sections.SCHEMA_VERSION and back["scene"] == "unit"
    assert back["figure_loading"] == "isotropic"
    dem = back["dem"]
    for k in ("n_packings", "n_interior_grains", "Z_fraction", "mean_Z_nonrattler"):
        assert k in dem
    assert dem["n_packings"] == 6
    for q in ("sigma", "beta"):
        for key in ("all", "3", "4", "5"):
            e = dem[q][key]
            assert {"value", "ci95", "n"} <= set(e)
            assert math.isfinite(e["value"]) and e["ci95"][0] <= e["value"] <= e["ci95"][1]
            assert e["n"] > 0
    assert set(back["theory"]) == {"isotropic", "compressed_x"}
    for th in (b["full"] for b in back["theory"].values()):
        assert set(th["beta"]) == {"moments", "mle", "lsq", "lsq_log", "tail"}
        assert th["converged"] is True and th["iterations"] == 17
        assert th["sigma"]["lsq"] is None  # NaN never reaches the JSON
    assert all(math.isfinite(v) for v in json_numbers(back))


def test_mean_z_interval():
    m, ci = sections.mean_z_interval({"3": 100, "4": 200, "5": 100})
    assert m == pytest.approx(4.0) and ci[0] < 4.0 < ci[1]
    assert ci[1] - ci[0] == pytest.approx(2 * 1.96 * math.sqrt(200 / 399) / 20, rel=1e-9)


def test_claims_cover_the_paper_once_each_and_name_every_theory_mode(dem_fits):
    theories = {
        "isotropic": {
            "separable": fake_result(beta_lsq_log=2.7, mode="separable"),
            "full": fake_result(beta_lsq_log=3.5, converged=False),
        },
        "compressed_x": {"full": fake_result("compressed_x", 1.5, beta_lsq_log=1.0)},
    }
    fp = sections.fit_parameters(dem_fits, theories, scene="unit", scene_parameters={})
    assert fp["paper_mode"] == "separable"
    rows = fp["claims"]
    assert {r["claim_id"] for r in rows} == set(claims.CLAIMS) - {"forms"}
    # per-Z rows in both readings of sigma, beta by MLE with the estimators' range
    for z in ("3", "4", "5"):
        pop = [r for r in rows if r["population"] == f"Z = {z}" and r["source"] == "DEM"]
        assert {r["reading"] for r in pop if r["claim_id"] == "sigma_by_z"} == {"form", "sd"}
        b = next(r for r in pop if r["claim_id"] == "beta_by_z")
        assert b["range"][0] <= b["value"] <= b["range"][1]
        # a fit claim needs the samples (edwards.report.verdicts): without them it is not judged
        assert b["verdict"] == "not judged"
    # every theory number names its mode; only the paper's mode counts
    th = [r for r in rows if r["source"].startswith("theory")]
    assert all(r["source"] in ("theory (separable)", "theory (full)") for r in th)
    assert all(r["counts"] == (r["source"] == "theory (separable)") for r in th)
    bt = next(r for r in th if r["claim_id"] == "beta_theory" and r["counts"])
    # the headline is maximum likelihood (4.9), the DEM's and the theory's alike; lsq_log's
    # 2.7 is shown beside it and never changes a verdict
    assert bt["value"] == 4.9 and bt["headline"] == "mle" and bt["estimates"]["lsq_log"] == 2.7
    assert "spread" not in bt["verdict_text"]
    assert set(fp["claim_verdicts"]) == {r["claim_id"] for r in rows}
    md = sections.render_markdown(fp)
    assert fp["summary"] in md and "## Beyond the paper" in md
    assert "NOT CONVERGED" in md  # the full mode's solve did not converge
    assert "beta = 5 (eq. 5, the theory's value) for the DEM" not in md
    for section in (
        "## Sample sizes",
        "## Scene parameters",
        "## Protocol",
        "## Versions",
        "## Wall time per rule",
    ):
        assert section in md


def test_read_benchmarks_sums_jobs_by_rule(tmp_path):
    head = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    for rule, job, s in (("pack", "seed1", 2.0), ("pack", "seed2", 3.0), ("theory", "iso", 5.0)):
        p = tmp_path / "benchmarks" / "x" / rule / f"{job}.tsv"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(head + f"{s}\t0:00:0{int(s)}\t100.5\t1\t1\t1\t0\t0\t50\t{s}\n")
    bad = tmp_path / "benchmarks" / "x" / "merge" / "e.tsv"
    bad.parent.mkdir()
    bad.write_text("")
    t = sections.read_benchmarks(sorted(tmp_path.rglob("*.tsv")), root=tmp_path)
    assert t["rules"]["pack"] == {"jobs": 2, "total_s": 5.0, "max_s": 3.0, "max_rss_mb": 100.5}
    assert t["rules"]["theory"]["total_s"] == 5.0
    assert t["total_s"] == 10.0 and "merge" not in t["rules"]
    assert all(not f.startswith("/") for f in t["files"])


def test_crystallised_packings_are_flagged_in_the_packing_section(dem_fits):
    from edwards.tables import order

    packings = [
        {
            "seed": 1,
            "n_grains": 200,
            "psi6_local": 0.64,
            "psi6_global": 0.05,
            "z6_fraction": 0.03,
            "crystal_warnings": [],
        },
        {
            "seed": 2,
            "n_grains": 200,
            "psi6_local": 0.87,
            "psi6_global": 0.6,
            "z6_fraction": 0.2,
            "crystal_warnings": order.crystallised({"psi6_local": 0.87, "z6_fraction": 0.2}),
        },
    ]
    fp = sections.fit_parameters(
        dem_fits,
        {"isotropic": {"full": fake_result()}},
        scene="unit",
        scene_parameters={},
        packings=packings,
    )
    md = sections.render_markdown(fp)
    assert "WARNING: packing seed 2 looks crystallised: hexatic order psi6 = 0.87 > 0.75" in md
    assert "packing seed 1 looks" not in md
    assert "| psi6_local | z6_fraction |" in md.replace("| wall_seconds ", "")
    # the claims do not change with the diagnostics
    plain = sections.fit_parameters(
        dem_fits, {"isotropic": {"full": fake_result()}}, scene="unit", scene_parameters={}
    )
    assert fp["claims"] == plain["claims"]


def test_a_failed_refinement_check_is_flagged_and_tabled(dem_fits):
    from edwards.transport import refinement

    rec = refinement.record(
        {"sigma_mle": 0.25, "beta_mle": 3.0},
        {
            "half_f_bins": {"values": {"sigma_mle": 0.2501, "beta_mle": 3.3}},
            "loads_x2": {"values": {"sigma_mle": 0.25, "beta_mle": 3.001}},
        },
    )
    ok = refinement.record(
        {"sigma_mle": 0.25, "beta_mle": 3.0},
        {"half_f_bins": {"values": {"sigma_mle": 0.25, "beta_mle": 3.01}}},
    )
    bad, good = fake_result(mode="separable"), fake_result(mode="full")
    bad.refinement, good.refinement = rec, ok
    fp = sections.fit_parameters(
        dem_fits, {"isotropic": {"separable": bad, "full": good}}, scene="unit", scene_parameters={}
    )
    assert fp["theory"]["isotropic"]["separable"]["refinement"]["passes"] is False
    md = sections.render_markdown(fp)
    assert "**Refinement check failed**" in md and "isotropic (separable: +10.00%)" in md
    assert "isotropic (full" not in md.split("**Refinement check failed**")[1].split("\n")[0]
    assert "| isotropic | separable | beta_mle | 3 | half_f_bins +10.00%, loads_x2 +0.03% |" in md


def test_a_scene_of_few_small_packings_opens_its_summary_with_a_banner():
    """The smoke scene's report (and so its summary.html page) says its verdicts are not
    evidence; a scene of the paper's sizes has no banner."""
    from edwards.report import markdown

    small = {
        "n_interior_grains": 540,
        "n_packings": 2,
        "packings": [{"n_grains": 600}, {"n_grains": 600}],
    }
    from types import SimpleNamespace

    (banner, blank) = markdown.small_sample_banner(SimpleNamespace(**small))
    assert "Few small packings: verdicts are not evidence" in banner
    assert "2 packing(s) of 600 grains, 540 interior grains" in banner and blank == ""
    assert (
        markdown.small_sample_banner(SimpleNamespace(**{**small, "n_interior_grains": 110_000}))
        == []
    )


def test_a_refinement_change_prints_with_the_digits_it_is_judged_by():
    """A by-Z refinement cell shows the largest change to three decimals beside the tolerance:
    1.0019% fails the 1% check and must not print as 1.00%."""
    from edwards.report.byz import _refinement_cell

    assert (
        _refinement_cell({"passes": False, "max_relative_change": 0.010019, "tolerance": 0.01})
        == "**FAILS** (1.002% against 1%)"
    )
    assert (
        _refinement_cell({"passes": True, "max_relative_change": 0.00889, "tolerance": 0.01})
        == "passes (0.889% against 1%)"
    )
    assert _refinement_cell(None) == "not run"
    worst = {
        "passes": True,
        "max_relative_change": 0.010019,
        "tolerance": 0.01,
        "worst": {
            "setting": "loads_x2",
            "quantity": "Z6_beta_lsq_log",
            "relative_change": -0.010019,
            "threshold": 0.0135,
        },
    }
    assert (
        _refinement_cell(worst) == "passes (worst: loads_x2 Z6_beta_lsq_log 1.002% against 1.350%)"
    )
