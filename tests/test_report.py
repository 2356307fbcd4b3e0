"""edwards.report: the fit_parameters.json schema, the verdicts and report.md."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import pytest

from edwards import report
from edwards.stats import dem_summary
from test_stats import synthetic_tables


def fake_result(loading="isotropic", ratio=1.0, beta_lsq_log=5.2, converged=True):
    return SimpleNamespace(
        loading=loading, ratio_target=ratio, ratio_achieved=ratio, mode="full",
        fabric_source="synthetic", n_fabrics=100, n_fabrics_dropped=0, n_loads=16,
        lambda_x=0.0, lambda_y=0.0, mean_ess=10.0, converged=converged, iterations=17,
        sigma={"mle": 0.26, "lsq": float("nan")},
        beta={"moments": 4.8, "mle": 4.9, "lsq": 5.1, "lsq_log": beta_lsq_log, "tail": 3.0})


@pytest.fixture(scope="module")
def dem_fits():
    g, c = synthetic_tables(n_seeds=6)
    return json.loads(json.dumps(dem_summary(g, c, n_bootstrap=30, histograms=False)))


def _walk_numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _walk_numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk_numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield obj


def test_fit_parameters_has_the_documented_schema(dem_fits, tmp_path):
    theories = {"isotropic": fake_result(), "compressed_x": fake_result("compressed_x", 1.5)}
    fp = report.fit_parameters(dem_fits, theories, scene="unit", scene_parameters={"n_grains": 9},
                               versions={"numpy": "x"}, git_commit="abc",
                               timings={"rules": {}, "total_s": 0.0, "files": []})
    path = tmp_path / "fit_parameters.json"
    report.write_json(fp, path)
    back = json.loads(path.read_text())
    assert back["schema_version"] == report.SCHEMA_VERSION and back["scene"] == "unit"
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
    for th in back["theory"].values():
        assert set(th["beta"]) == {"moments", "mle", "lsq", "lsq_log", "tail"}
        assert th["converged"] is True and th["iterations"] == 17
        assert th["sigma"]["lsq"] is None                          # NaN never reaches the JSON
    assert all(math.isfinite(v) for v in _walk_numbers(back))


def test_verdicts_say_plainly_when_the_paper_is_outside():
    assert report.verdict_interval(0.25, 0.3, [0.27, 0.33])[1] is False
    assert "DISAGREES" in report.verdict_interval(0.25, 0.3, [0.27, 0.33])[0]
    assert report.verdict_interval(0.25, 0.26, [0.24, 0.28]) == (
        "agrees (paper value inside the 95% interval)", True)
    assert report.verdict_interval(0.25, 0.3, None)[1] is None
    assert report.verdict_tolerance(5.0, 5.2)[1] is True
    txt, ok = report.verdict_tolerance(5.0, 2.7)
    assert ok is False and "DISAGREES" in txt and "no interval" in txt
    m, ci = report.mean_z_interval({"3": 100, "4": 200, "5": 100})
    assert m == pytest.approx(4.0) and ci[0] < 4.0 < ci[1]
    assert ci[1] - ci[0] == pytest.approx(2 * 1.96 * math.sqrt(200 / 399) / 20, rel=1e-9)


def test_claims_cover_the_paper_and_flag_disagreements(dem_fits):
    theories = {"isotropic": fake_result(beta_lsq_log=2.7, converged=False),
                "compressed_x": fake_result("compressed_x", 1.5, beta_lsq_log=1.0)}
    fp = report.fit_parameters(dem_fits, theories, scene="unit", scene_parameters={})
    rows = fp["claims"]
    q = [r["quantity"] for r in rows]
    for z in ("3", "4", "5"):
        assert f"sigma (Z = {z}, mle)" in q and f"beta (Z = {z}, mle)" in q
        assert f"fraction Z = {z}" in q
    assert "mean Z (non-rattlers)" in q and "P_f(0) (f/<f>)" in q
    named = [r["quantity"] for r in rows if r["source"] == "theory isotropic"]
    for est in ("moments", "mle", "lsq", "lsq_log", "tail"):
        assert any(n.startswith(f"beta ({est})") for n in named)
    # each DEM verdict is the interval test; the synthetic tables follow the paper's laws, so
    # most of the six per-Z claims agree (a 95% interval from 30 replicates may miss)
    per_z = [r for r in rows if r["source"] == "DEM" and "(Z = " in r["quantity"]]
    for r in per_z:
        assert r["agrees"] is (r["ci95"][0] <= r["paper"] <= r["ci95"][1])
        assert ("DISAGREES" in r["verdict"]) is (not r["agrees"])
    assert sum(r["agrees"] for r in per_z) >= 4
    iso = {r["quantity"]: r for r in rows if r["source"] == "theory isotropic"}
    assert iso["beta (lsq_log) [the paper's estimator]"]["agrees"] is False
    assert iso["converged"]["agrees"] is False
    # the other loading is reported but not judged against the paper
    assert all(r["agrees"] is None for r in rows
               if r["source"] == "theory compressed_x" and r["quantity"] != "converged")
    md = report.render_markdown(fp)
    assert "| claim | source |" in md and "DISAGREES" in md and "DID NOT CONVERGE" in md
    for section in ("## Sample sizes", "## Scene parameters", "## Protocol", "## Versions",
                    "## Wall time per rule"):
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
    t = report.read_benchmarks(sorted(tmp_path.rglob("*.tsv")), root=tmp_path)
    assert t["rules"]["pack"] == {"jobs": 2, "total_s": 5.0, "max_s": 3.0, "max_rss_mb": 100.5}
    assert t["rules"]["theory"]["total_s"] == 5.0
    assert t["total_s"] == 10.0 and "merge" not in t["rules"]
    assert all(not f.startswith("/") for f in t["files"])


def test_crystallised_packings_are_flagged_in_the_packing_section(dem_fits):
    from edwards import order

    packings = [{"seed": 1, "n_grains": 200, "psi6_local": 0.64, "psi6_global": 0.05,
                 "z6_fraction": 0.03, "crystal_warnings": []},
                {"seed": 2, "n_grains": 200, "psi6_local": 0.87, "psi6_global": 0.6,
                 "z6_fraction": 0.2,
                 "crystal_warnings": order.crystallised({"psi6_local": 0.87,
                                                         "z6_fraction": 0.2})}]
    fp = report.fit_parameters(dem_fits, {"isotropic": fake_result()}, scene="unit",
                               scene_parameters={}, packings=packings)
    md = report.render_markdown(fp)
    assert "WARNING: packing seed 2 looks crystallised: hexatic order psi6 = 0.87 > 0.75" in md
    assert "packing seed 1 looks" not in md
    assert "| psi6_local | z6_fraction |" in md.replace("| wall_seconds ", "")
    # the claims do not change with the diagnostics
    plain = report.fit_parameters(dem_fits, {"isotropic": fake_result()}, scene="unit",
                                  scene_parameters={})
    assert fp["claims"] == plain["claims"]
