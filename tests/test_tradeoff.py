"""Tests of the speed-accuracy study (edwards.studies.tradeoff, workflow/rules/tradeoff.smk).

Unit tests of the metrics with known answers, the plan (scene generation and reuse), a dry
run of the shipped `tradeoff` target (reuse of the paper packings, validation of every
generated scene) and a tiny real run on a miniature base scene.
"""

from __future__ import annotations

import copy
import re

import numpy as np
import pandas as pd
import pytest
import yaml
from snakemake.utils import validate

from conftest import ROOT, run_snakemake
from edwards.studies import tradeoff as T
from edwards.pipeline.config import ConfigError, check_reuse, check_scene


def _workflow_jobs():
    """The workflow's job helper (rule names and benchmark paths of the jobs)."""
    from edwards.pipeline import jobs as workflow_jobs

    return workflow_jobs


SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.yaml")


def shipped_config():
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    validate(cfg, SCHEMA)
    return cfg


# ----------------------------------------------------------------------------- metrics
def test_l1_distance_identical_disjoint_and_refusals():
    edges = np.linspace(0.0, 4.0, 5)
    p = np.array([0.5, 0.5, 0.0, 0.0])  # normalised on [0, 2)
    q = np.array([0.0, 0.0, 0.5, 0.5])  # normalised on [2, 4)
    assert T.l1_distance(p, p, edges) == 0.0
    assert T.l1_distance(p, q, edges) == pytest.approx(2.0)
    assert T.l1_distance(p, 0.5 * (p + q), edges) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="do not match"):
        T.l1_distance(p, q[:3], edges)
    with pytest.raises(ValueError, match="finite"):
        T.l1_distance(p, np.array([np.nan, 0, 0, 0]), edges)


def test_density_l1_refuses_different_bins():
    a = {"P_f": (np.ones(2) / 2, np.array([0.0, 1.0, 2.0]))}
    b = {"P_f": (np.ones(2) / 3, np.array([0.0, 1.5, 3.0]))}
    with pytest.raises(ValueError, match="different bins"):
        T.density_l1(a, b)


def fits(sig4, beta4, ci=(0.2, 0.3), status4="fitted"):
    from conftest import dem_fits_of

    return dem_fits_of(
        {
            ("sigma", "3"): (0.3, ci),
            ("sigma", "4"): (sig4 if status4 == "fitted" else None, ci),
            ("sigma", "5"): (0.2, None),
            ("sigma", "all"): (0.25, ci),
            ("beta", "3"): (2.0, (1.5, 2.5)),
            ("beta", "4"): (beta4, (3.0, 5.0)),
            ("beta", "5"): (6.0, None),
            ("beta", "all"): (5.0, (4.0, 6.0)),
        }
    )


def test_fit_deltas_sign_is_setting_minus_reference_and_none_when_unfitted():
    d = T.fit_deltas(fits(0.26, 3.5), fits(0.25, 4.0))
    assert d["dsigma_4"] == pytest.approx(0.01)
    assert d["dbeta_4"] == pytest.approx(-0.5)
    assert d["dsigma_all"] == 0.0 and d["sigma_4"] == 0.26
    d = T.fit_deltas(fits(0.26, 3.5, status4="not fitted"), fits(0.25, 4.0))
    assert d["dsigma_4"] is None and d["sigma_4"] is None


def test_ci_widths():
    w = T.ci_widths(fits(0.25, 4.0, ci=(0.2, 0.35)))
    assert w["ci_sigma_4"] == pytest.approx(0.15)
    assert w["ci_beta_4"] == pytest.approx(2.0)
    assert w["ci_sigma_5"] is None


def test_shared_jobs_are_counted_in_full_in_total_and_not_in_own():
    scenes = {
        "paper": {"seeds": [1, 2, 3]},
        "tradeoff_seeds2": {"seeds": [1, 2], "packings_from": "paper"},
        "tradeoff_theory_f5": {
            "seeds": [1, 2, 3],
            "packings_from": "paper",
            "tables_from": "paper",
        },
    }
    J = _workflow_jobs()
    jobs = J.scene_jobs(
        "tradeoff_seeds2", scenes, ["isotropic"], fits="tables", modes=["separable"]
    )
    assert ("tradeoff_seeds2", "theory", "isotropic_separable") in jobs
    assert ("paper", "pack", "seed1") in jobs and ("paper", "pack", "seed3") not in jobs
    assert ("tradeoff_seeds2", "grains", "seed2") in jobs
    sec = {j: 10.0 if j[1] == "pack" else 1.0 for j in jobs}
    t = T.attribute_time(jobs, sec, "tradeoff_seeds2")
    # 2 packings (shared, 10 s each) + 2 grains + merge + dem_fits + theory (own, 1 s each)
    assert t["total"] == pytest.approx(25.0)
    assert t["own"] == pytest.approx(5.0)
    assert t["reused"] == pytest.approx(20.0)
    assert t["by_rule"]["pack"] == pytest.approx(20.0)
    assert J.benchmark_path(jobs[0]) == "benchmarks/paper/pack/seed1.tsv"
    jobs = J.scene_jobs(
        "tradeoff_theory_f5", scenes, ["isotropic"], fits=None, modes=["separable", "full"]
    )
    assert [j[2] for j in jobs if j[1] == "theory"] == ["isotropic_separable", "isotropic_full"]
    assert {j[0] for j in jobs if j[1] != "theory"} == {"paper"}
    assert not any(j[1] == "dem_fits" for j in jobs)
    with pytest.raises(KeyError, match="no benchmark"):
        T.attribute_time(jobs, {}, "tradeoff_theory_f5")


def test_cheapest_within_requires_bias_and_half_width():
    rows = [
        dict(dsigma_4=0.001, ci_sigma_4=0.05, time_total_s=10.0),  # too wide
        dict(dsigma_4=0.004, ci_sigma_4=0.01, time_total_s=50.0),  # ok
        dict(dsigma_4=0.0, ci_sigma_4=0.008, time_total_s=100.0),  # ok, dearer
        dict(dsigma_4=None, ci_sigma_4=None, time_total_s=1.0),
    ]
    assert T.cheapest_within(rows, "sigma_4", 0.01, "ci_sigma_4")["time_total_s"] == 50.0
    assert T.cheapest_within(rows, "sigma_4", 0.01, None)["time_total_s"] == 10.0
    assert T.cheapest_within(rows, "sigma_4", 1e-4, "ci_sigma_4") is None


# ----------------------------------------------------------------------------- plan
def test_plan_of_the_shipped_config_reuses_paper_packings_and_names_scenes():
    cfg = shipped_config()
    new, rows = T.plan(cfg["tradeoff"], cfg["scenes"])
    by = {(r["knob"], r["label"]): r for r in rows}
    assert by[("n_grains", "n_grains=17000")]["scene"] == "paper"
    assert by[("seeds", "n_seeds=8")]["scene"] == "paper"
    assert by[("force_tolerance", "force_tolerance=1e-06")]["scene"] == "tradeoff_ftol1e-06"
    for name, sc in new.items():
        if name.startswith("tradeoff_seeds") and "_p" not in name:
            assert sc["packings_from"] == "paper" and "tables_from" not in sc
            assert sc["seeds"] == cfg["scenes"]["paper"]["seeds"][: len(sc["seeds"])]
        if name.startswith("tradeoff_theory"):
            assert sc["tables_from"] == "paper" and sc["packings_from"] == "paper"
        if (
            name in ("tradeoff_n1000", "tradeoff_n4000")
            or name.startswith("tradeoff_ftol")
            or "_p1e" in name
        ):
            assert "packings_from" not in sc, name
        if name == "tradeoff_n4000_seeds4":  # p = 1e-4 of the pressure knob
            assert sc["packings_from"] == "tradeoff_n4000"
        assert sc["loadings"] == ["isotropic"]
        assert sc["fit"]["n_bootstrap"] == cfg["tradeoff"]["n_bootstrap"] >= 200
        assert re.fullmatch(r"[A-Za-z0-9_.-]+", name)
    # every knob has exactly one reference; the p = 1e-5 setting carries its loosened tolerance
    assert cfg["tradeoff"]["knobs"], "the shipped config lists no trade-off knob"
    for knob in cfg["tradeoff"]["knobs"]:
        assert sum(r["reference"] for r in rows if r["knob"] == knob) == 1
    p5 = [r for r in rows if r["knob"] == "pressure" and r["reference"]][0]
    assert "float64 floor" in p5["note"]
    assert new[p5["scene"]]["force_tolerance"] >= 1e-8


def test_every_generated_scene_passes_config_validation():
    cfg = shipped_config()
    new, _ = T.plan(cfg["tradeoff"], cfg["scenes"])
    scenes = {**cfg["scenes"], **new}
    for name, sc in new.items():
        one = {"scene": name, "scenes": {name: copy.deepcopy(sc)}}
        validate(one, SCHEMA)
        check_scene(name, one["scenes"][name], cfg["dem"], cfg["loadings"])
        check_reuse(name, scenes)


def test_plan_refusals_name_the_setting():
    cfg = shipped_config()
    tr = {
        "base": "paper",
        "loading": "isotropic",
        "knobs": {"seeds": {"settings": [{"n_seeds": 1}, {"n_seeds": 99}]}},
    }
    with pytest.raises(T.TradeoffError, match=r"seeds.settings\[1\].*n_seeds = 99"):
        T.plan(tr, cfg["scenes"])
    tr = {
        "base": "paper",
        "loading": "isotropic",
        "knobs": {"x": {"settings": [{"n_grain": 5}, {}]}},
    }
    with pytest.raises(T.TradeoffError, match="unknown scene key 'n_grain'"):
        T.plan(tr, cfg["scenes"])
    with pytest.raises(T.TradeoffError, match="no such scene"):
        T.plan({"base": "nope", "loading": "isotropic", "knobs": tr["knobs"]}, cfg["scenes"])
    with pytest.raises(T.TradeoffError, match="empty"):
        T.plan({"base": "paper", "loading": "isotropic", "knobs": {}}, cfg["scenes"])


def test_check_reuse_refuses_other_physics_or_foreign_seeds():
    cfg = shipped_config()
    paper = cfg["scenes"]["paper"]
    bad = {**copy.deepcopy(paper), "pressure": 1e-3, "packings_from": "paper"}
    with pytest.raises(ConfigError, match="pressure differs"):
        check_reuse("x", {"paper": paper, "x": bad})
    bad = {**copy.deepcopy(paper), "seeds": [1, 99], "packings_from": "paper"}
    with pytest.raises(ConfigError, match=r"seeds \[99\]"):
        check_reuse("x", {"paper": paper, "x": bad})
    bad = {**copy.deepcopy(paper), "seeds": [1], "tables_from": "paper"}
    with pytest.raises(ConfigError, match="must equal"):
        check_reuse("x", {"paper": paper, "x": bad})


def test_a_ladder_knob_makes_its_own_packings_and_passes_validation():
    """``ladder`` is one more DEM key of a generated scene: ``{ladder: []}`` (a quench) and
    ``{ladder: [0.01]}`` get scenes of their own (named after it, valid wildcards) that never
    reuse the base's packings; the default ladder written out is the base; two scenes of one
    ladder (a list and a tuple) share packings; reuse across ladders is refused."""
    from edwards.pipeline.config import assign_reuse
    from edwards.pipeline.scene import Scene

    cfg = shipped_config()
    tr = {
        "base": "paper",
        "loading": "isotropic",
        "knobs": {
            "ladder": {
                "settings": [
                    {"ladder": []},
                    {"ladder": [], "n_seeds": 2},
                    {"ladder": [0.01]},
                    {"ladder": [0.01, 0.001]},
                ]
            }
        },
    }
    new, rows = T.plan(tr, cfg["scenes"])
    assert [r["scene"] for r in rows] == [
        "tradeoff_laddernone",
        "tradeoff_seeds2_laddernone",
        "tradeoff_ladder1e-02",
        "paper",
    ]
    assert "packings_from" not in new["tradeoff_laddernone"]
    assert new["tradeoff_seeds2_laddernone"]["packings_from"] == "tradeoff_laddernone"
    assert "packings_from" not in new["tradeoff_ladder1e-02"]
    scenes = {**cfg["scenes"], **new}
    for name, sc in new.items():
        assert re.fullmatch(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*", name)
        one = {"scene": name, "scenes": {name: copy.deepcopy(sc)}}
        validate(one, SCHEMA)
        assert one["scenes"][name]["ladder"] == sc["ladder"]  # not overwritten by the default
        check_scene(name, one["scenes"][name], cfg["dem"], cfg["loadings"])
        check_reuse(name, scenes)
    full = {**cfg, "scenes": scenes}
    assert Scene.from_config(full, "tradeoff_laddernone").dem["ladder"] == []
    assert Scene.from_config(full, "tradeoff_ladder1e-02").dem["ladder"] == [0.01]
    paper = cfg["scenes"]["paper"]
    bad = {**copy.deepcopy(paper), "ladder": [], "packings_from": "paper"}
    with pytest.raises(ConfigError, match=r"ladder differs \(\(\) vs \(0\.01, 0\.001\)\)"):
        check_reuse("x", {"paper": paper, "x": bad})
    # normalised values: a tuple and a list of the same pressures are one ladder
    same = {**copy.deepcopy(paper), "ladder": (0.01, 0.001), "packings_from": "paper"}
    check_reuse("x", {"paper": paper, "x": same})
    a = {**copy.deepcopy(paper), "ladder": [0.02]}
    b = {**copy.deepcopy(paper), "ladder": (0.02,), "seeds": paper["seeds"][:2]}
    gen = {"a": a, "b": b}
    assign_reuse("paper", paper, gen)
    assert "packings_from" not in a and b["packings_from"] == "a"


def test_a_pressure_study_with_a_ladder_override_passes_validation():
    """``pressure.common: {ladder: []}`` reaches every generated scene of the study across
    pressure, through the schema and the config's checks, and none reuses a default-ladder
    scene's packings."""
    from edwards.studies import pressure as P

    cfg = shipped_config()
    block = {
        **cfg["pressure"],
        "variants": [],  # the shipped quench variant would equal every scene here
        "common": {**(cfg["pressure"].get("common") or {}), "ladder": []},
    }
    new, rows = P.plan(block, cfg["scenes"])
    assert new and all(r["scene"] in new for r in rows)
    scenes = {**cfg["scenes"], **new}
    for name, sc in new.items():
        assert sc["ladder"] == [] and "packings_from" not in sc, name
        one = {"scene": name, "scenes": {name: copy.deepcopy(sc)}}
        validate(one, SCHEMA)
        check_scene(name, one["scenes"][name], cfg["dem"], cfg["loadings"])
        check_reuse(name, scenes)


# ----------------------------------------------------------------------------- workflow
@pytest.mark.slow  # runs Snakemake
def test_dry_run_reuses_paper_packings_for_seed_and_theory_knobs(workflow_dir):
    proc = run_snakemake(workflow_dir, "-n", "tradeoff", timeout=300)
    out = proc.stdout
    outputs = re.findall(r"^\s*output: (.*)$", out, flags=re.M)
    produced = [p.strip() for line in outputs for p in line.split(",")]
    packs = [p for p in produced if "/packings/" in p]
    assert packs, "no pack job planned"
    # seeds and theory knobs: no packing of their own; theory knobs: no tables either
    assert not [
        p
        for p in packs
        if re.match(r"results/tradeoff_(seeds\d+|theory)[/_]", p) and "_p1e" not in p
    ]
    assert not [p for p in produced if p.startswith("results/tradeoff_theory") and "/tables/" in p]
    cfg = shipped_config()
    new, _ = T.plan(cfg["tradeoff"], cfg["scenes"])
    n_packs = sum(
        len(sc["seeds"])
        for n, sc in {**new, "paper": cfg["scenes"]["paper"]}.items()
        if "packings_from" not in sc
    )
    assert len(set(packs)) == n_packs
    # the tradeoff is not part of `all`
    proc = run_snakemake(workflow_dir, "-n", timeout=300)
    assert "tradeoff_table" not in proc.stdout


MINI_SCENE = dict(
    n_grains=200,
    diameter_min=1.0,
    diameter_max=1.5,
    seeds=[1, 2],
    pressure=1e-3,
    force_tolerance=1e-9,
    pressure_tolerance=1e-6,
    boundary_width=2.0,
    loadings=["isotropic"],
    theory=dict(n_fabrics=200, n_loads=8, max_iterations=10),
    fit=dict(n_bootstrap=20),
)
MINI_TRADEOFF = dict(
    base="mini",
    n_bootstrap=20,
    loading="isotropic",
    knobs=dict(
        n_grains=dict(settings=[dict(n_grains=100), dict(n_grains=200)]),
        seeds=dict(settings=[dict(n_seeds=1), dict(n_seeds=2)]),
        pressure=dict(common=dict(n_seeds=1), settings=[dict(pressure=1e-2), dict(pressure=1e-3)]),
        theory_samples=dict(
            settings=[
                dict(theory=dict(n_fabrics=60, n_loads=4)),
                dict(theory=dict(n_fabrics=200, n_loads=8)),
            ]
        ),
    ),
)


@pytest.mark.slow  # runs Snakemake: the whole study on a tiny scene
def test_tiny_real_run_of_the_tradeoff_machinery(workflow_dir):
    cfg_path = workflow_dir / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scenes"]["mini"] = MINI_SCENE
    cfg["tradeoff"] = MINI_TRADEOFF
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    run_snakemake(workflow_dir, "tradeoff", timeout=600)
    res = workflow_dir / "results" / "tradeoff"
    for name in (
        "tradeoff.csv",
        "tradeoff.md",
        "recommendation.md",
        "tradeoff_error_vs_time.pdf",
        "tradeoff_error_vs_time.png",
        "tradeoff_error_vs_time.csv",
    ):
        assert (res / name).stat().st_size > 0, name
    # the figure's CSV is what it plots: every setting once per panel, errors >= the floor
    plotted = pd.read_csv(res / "tradeoff_error_vs_time.csv")
    assert len(plotted) == 3 * 8 and (plotted["y"] >= plotted["offset"]).all()
    df = pd.read_csv(res / "tradeoff.csv")
    assert len(df) == 8
    assert (df["time_total_s"] > 0).all() and (df["time_total_s"] >= df["time_own_s"]).all()
    ref = df[df["reference"]]
    assert np.allclose(ref[["dsigma_theory", "dbeta_theory", "l1_P_f", "l1_P_s", "l1_P_t"]], 0)
    dem = df[df["kind"] == "dem"]
    assert np.isfinite(dem[["dsigma_all", "dbeta_all", "l1_P_f", "ci_sigma_all"]]).all().all()
    assert (df.loc[~df["reference"], "l1_P_f"] > 0).all()
    # the seeds-1 scene reused mini's packing: no packing file or pack benchmark of its own
    assert not (workflow_dir / "results" / "tradeoff_seeds1" / "packings").exists()
    s1 = df[df["scene"] == "tradeoff_seeds1"].iloc[0]
    assert s1["time_reused_s"] > 0 and s1["packings_from"] == "mini"
    assert "σ₄" in (res / "recommendation.md").read_text()
