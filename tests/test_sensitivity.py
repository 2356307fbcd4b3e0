"""Fabric and closure sensitivity (edwards.studies.sensitivity, rules sensitivity_*): the grid from
the config, the fabric generators and selections, the per-solve numbers, the verdict sentences, and
one small grid point end to end through Snakemake on smoke sizes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from snakemake.utils import validate

from conftest import ROOT, run_snakemake
from edwards.studies import sensitivity as S
from edwards import transport as tr
from edwards.transport import angles as _angles  # noqa: F401  (tr.angles)

SCHEMA = str(ROOT / "workflow/schemas/config.schema.yaml")


def _defaults() -> dict:
    cfg = {"scene": "x", "scenes": {"x": {"n_grains": 10, "seeds": [1]}}}
    validate(cfg, schema=SCHEMA)
    return cfg["sensitivity"]


# ----------------------------------------------------------------------------- grid
def test_grid_from_schema_defaults():
    fabrics, closures = S.grid(_defaults(), tr.MODES)
    assert [f["name"] for f in fabrics] == [
        "dem",
        "dem_mono_5",
        "dem_mono_10",
        "hardcore_50",
        "hardcore_55",
        "hardcore_60",
        "hardcore_65",
        "hardcore_70",
        "rsa_60",
    ]
    assert closures == [m for m in tr.MODES if m != "flat"]
    assert {"full", "separable"} <= set(closures)
    mono = fabrics[1]
    assert mono["source"] == "packings" and mono["tolerance"] == pytest.approx(0.05)
    assert fabrics[5] == {"name": "hardcore_60", "source": "synthetic", "min_separation_deg": 60.0}
    files = S.solve_files("paper", fabrics, closures)
    assert len(files) == len(fabrics) * len(closures)
    assert files[0] == f"results/paper/sensitivity/solves/dem/{closures[0]}.h5"
    # the config's block is the schema's defaults written out
    cfg = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    validate(cfg, schema=SCHEMA)
    assert S.grid(cfg["sensitivity"], tr.MODES) == (fabrics, closures)


def test_grid_follows_the_config_and_refuses_bad_values():
    cfg = {
        **_defaults(),
        "closures": ["full"],
        "dem": False,
        "monodisperse_tolerances": [],
        "separations_deg": [62.5],
        "rsa_separations_deg": [],
    }
    fabrics, closures = S.grid(cfg, tr.MODES)
    assert [f["name"] for f in fabrics] == ["hardcore_62.5"] and closures == ["full"]
    for bad, word in (
        (["flat"], "'flat'"),
        (["full", "nope"], "'nope'"),
        ([], "distinct"),
        (["full", "full"], "distinct"),
    ):
        with pytest.raises(ValueError, match=word):
            S.grid({**cfg, "closures": bad}, tr.MODES)
    with pytest.raises(ValueError, match="95"):
        S.grid({**cfg, "separations_deg": [95]}, tr.MODES)
    with pytest.raises(ValueError, match="repeat"):
        S.grid({**cfg, "separations_deg": [60, 60.0]}, tr.MODES)


# ----------------------------------------------------------------------------- fabrics
@pytest.mark.parametrize("gen", [tr.synthetic_fabric, S.rsa_fabric], ids=["hardcore", "rsa"])
@pytest.mark.parametrize("d", [50.0, 60.0, 70.0])
def test_fabric_generators_hard_core_and_isotropic(gen, d):
    theta = gen(20000, d, np.random.default_rng(3))
    assert theta.shape == (20000, 4) and np.all(np.diff(theta, axis=1) >= 0)
    assert np.all((theta >= 0) & (theta < 2 * np.pi))
    gaps = np.diff(np.concatenate([theta, theta[:, :1] + 2 * np.pi], axis=1), axis=1)
    # every drawn quadruple respects its minimum separation and has a stable state
    assert S.min_separation_deg(theta).min() >= d - 1e-9
    assert np.rad2deg(gaps.max(axis=1)).max() < 180.0
    assert gaps.sum(axis=1) == pytest.approx(2 * np.pi)
    # isotropic: mean of cos 2θ and sin 2θ vanish within 4 standard errors (one row = one
    # grain, so the standard error is that of the per-grain mean)
    for f in (np.cos, np.sin):
        per_grain = f(2 * theta).mean(axis=1)
        se = per_grain.std(ddof=1) / np.sqrt(per_grain.size)
        assert abs(per_grain.mean()) < 4 * se


def test_rsa_differs_from_the_equilibrium_hard_core():
    # same bound, other gap statistics: RSA leaves fewer gaps just above the bound
    rng = np.random.default_rng(0)
    eq = S.min_separation_deg(tr.synthetic_fabric(20000, 60.0, rng))
    rsa = S.min_separation_deg(S.rsa_fabric(20000, 60.0, rng))
    assert abs(np.mean(eq) - np.mean(rsa)) > 0.2


def test_min_separation_exact():
    th = np.deg2rad([[0.0, 60.0, 180.0, 270.0], [350.0, 10.0, 120.0, 240.0]])
    np.testing.assert_allclose(S.min_separation_deg(th), [60.0, 20.0])


def _tables():
    """Grains 0..4 Z = 4 (seed 1) with chosen neighbour diameters, neighbours 10..19."""
    d_own = {0: 1.0, 1: 1.2, 2: 1.0, 3: 1.0, 4: 1.0}
    neigh = {
        0: [1.0, 1.04, 0.96, 1.049],
        1: [1.2, 1.2, 1.2, 1.5],
        2: [1.0, 1.0, 1.0, 1.0],
        3: [1.0, 1.0, 1.0, 1.0],
        4: [1.0, 1.0, 1.09, 1.0],
    }
    rows, crow, nid = [], [], 10
    for g, d in d_own.items():
        rows.append({"seed": 1, "grain": g, "diameter": d, "z": 4, "rattler": g == 3})
        for k, dn in enumerate(neigh[g]):
            other = -1 if (g == 2 and k == 0) else nid
            if other >= 0:
                rows.append({"seed": 1, "grain": nid, "diameter": dn, "z": 3, "rattler": False})
                nid += 1
            crow.append({"seed": 1, "grain": g, "other": other, "angle": k * np.pi / 2 + 0.1})
    return pd.DataFrame(rows), pd.DataFrame(crow)


def test_monodisperse_grains_exact():
    grains, contacts = _tables()
    sel, counts = S.monodisperse_grains(grains, contacts, 0.05)
    # 0: all within 5%; 1: one neighbour 25% larger; 2: a wall; 3: rattler; 4: 9% off
    assert sel["grain"].tolist() == [0]
    assert counts == {"n_candidates": 4, "n_unknown_neighbour": 1, "n_selected": 1}
    sel10, _ = S.monodisperse_grains(grains, contacts, 0.10)
    assert sel10["grain"].tolist() == [0, 4]
    theta, info = S.select_fabric(
        {"name": "dem_mono_10", "source": "packings", "tolerance": 0.10},
        20000,
        np.random.default_rng(0),
        (grains, contacts),
        min_fabrics=1000,
    )
    assert theta.shape == (2, 4) and info["n_available"] == 2 and info["small_sample"]
    np.testing.assert_allclose(S.min_separation_deg(theta), [90.0, 90.0])


def test_dem_fabric_is_the_theory_rules_subsample():
    rng = np.random.default_rng(1)
    fab = tr.synthetic_fabric(300, 55.0, rng)
    grains = pd.DataFrame(
        {"seed": 1, "grain": np.arange(300), "diameter": 1.0, "z": 4, "rattler": False}
    )
    contacts = pd.DataFrame(
        {"seed": 1, "grain": np.repeat(np.arange(300), 4), "other": 0, "angle": fab.ravel()}
    )
    theta, info = S.select_fabric(
        {"name": "dem", "source": "packings", "tolerance": None},
        100,
        tr.stream_rng(0, "fabric"),
        (grains, contacts),
    )
    idx = np.sort(tr.stream_rng(0, "fabric").choice(300, size=100, replace=False))
    np.testing.assert_allclose(theta, fab[idx])
    assert info["n_used"] == 100 and not info["small_sample"]


# ----------------------------------------------------------------------------- observables
def test_rebin_density_exact_on_sub_edges_and_mass():
    e = np.linspace(0, 5, 51)
    p = np.exp(-0.5 * (e[1:] + e[:-1]))
    sub = e[::2][:21]
    q = S.rebin_density(p, e, sub)
    np.testing.assert_allclose(q, 0.5 * (p[0:40:2] + p[1:40:2]))
    other = np.linspace(0, 6, 61)  # finer-than / shifted edges: mass conserved, 0 beyond
    r = S.rebin_density(p, e, other)
    assert np.sum(r * 0.1) == pytest.approx(np.sum(p * 0.1)) and np.all(r[50:] == 0)


def test_pf_features_density_of_an_exponential():
    e = np.linspace(0, 10, 81)
    c = 0.5 * (e[1:] + e[:-1])
    feats = S.pf_features_density(np.exp(-c), e)
    assert feats["p0"] == pytest.approx(1.0, rel=2e-3)
    # bin centres beyond 1.5 of an e^{-x} density: slope -1 up to the binning (Δ = 0.125)
    assert feats["tail_slope"] == pytest.approx(-1.0, rel=5e-3)


def test_rms_s_and_dem_reference():
    s = np.linspace(-1, 1, 200001)
    for sig in (0.2, 0.25, 0.4):
        g = np.cos(np.pi * s / 2) * np.exp(-(s**2) / (2 * sig**2))
        m2 = np.trapezoid(s**2 * g, s) / np.trapezoid(g, s)
        assert S.rms_s_from_sigma(sig) == pytest.approx(np.sqrt(m2), rel=1e-8)
    # large σ: the cos(πs/2) limit, <s²> = 1 - 8/π²
    assert S.rms_s_from_sigma(1e3) == pytest.approx(np.sqrt(1 - 8 / np.pi**2), rel=1e-5)
    from conftest import dem_fits_of

    # the Z = 4 population's sigma, its standard deviation of s and beta by the estimator
    full = dem_fits_of(
        {
            ("sigma", 4): (0.25, None),
            ("sigma_sd", 4): (0.23, None),
            ("beta", 4, "mle"): (4.0, None),
            ("beta", 4, "lsq_log"): (4.2, None),
        }
    )
    ref = S.dem_reference(full, "lsq_log")
    assert (ref["sigma"], ref["sd"], ref["beta"], ref["beta_estimator"]) == (
        0.25,
        0.23,
        4.2,
        "lsq_log",
    )
    assert S.dem_reference(full)["beta"] == 4.0  # by default: mle
    # where the standard deviation of s or the estimator is not fitted: rms of s from σ, mle
    part = dem_fits_of(
        {
            ("sigma", 4): (0.25, None),
            ("sigma_sd", 4): (None, None),
            ("beta", 4): (4.0, None),
            ("beta", 4, "lsq_log"): (None, None),
        }
    )
    ref = S.dem_reference(part, "lsq_log")
    assert ref["sd"] == pytest.approx(S.rms_s_from_sigma(0.25)) and ref["beta"] == 4.0
    assert ref["beta_estimator"] == "mle" and ref["sd_source"] == "rms of s from sigma"
    with pytest.raises(ValueError, match="Z = 4 is not fitted"):
        S.dem_reference(dem_fits_of({("sigma", 4): (None, None)}))
    with pytest.raises(ValueError, match="no estimator 'median' of 'beta'"):
        S.dem_reference(full, "median")


def test_state_sd_weights_each_fabric_equally():
    s = np.array([[-1.0, 1.0], [0.0, 0.0]])
    w = np.array([[0.5, 0.5], [0.9, 0.1]])
    assert S.state_sd(w, s) == pytest.approx(np.sqrt(0.5))


def _row(fabric, closure, sig, sd, beta, lo=None, hi=None):
    return {
        "fabric": fabric,
        "closure": closure,
        "kind": "synthetic",
        "sigma_mle": sig,
        "sigma_sd": sd,
        "beta_paper": beta,
        "beta_min": lo or beta,
        "beta_max": hi or beta,
    }


def test_recommendation_sentences():
    rows = [
        _row("dem", "full", 0.29, 0.26, 3.2, 3.0, 3.5),
        _row("hardcore_60", "full", 0.26, 0.236, 3.9, 3.6, 4.6),
        _row("hardcore_65", "full", 0.232, 0.21, 4.9, 4.4, 5.8),
    ]
    first, second, dem = S.recommendation(rows, "lsq_log")
    assert "closest" in first and "(hardcore_65, full)" in first and "-7%" in first
    assert "within ±10% of both: (hardcore_65, full)." in first
    assert "no (fabric, closure) reaches both" in second  # sd 0.21 is 16% low
    # hardcore_60: σ within 10%, β 3.9 off, but its estimators reach 4.6 >= 4.5
    assert "(hardcore_60, full: β 3.60–4.60)" in first
    assert dem.startswith("With the DEM's own fabric the closest closure is (dem, full)")
    # a fit at a bound (NaN) is never the closest
    rows += [
        _row("hardcore_70", "full", float("nan"), 0.2, 5.0),
        _row("hardcore_69", "full", 0.25, 0.2, float("nan")),
    ]
    assert "(hardcore_65, full)" in S.recommendation(rows, "lsq_log")[0]


def test_summary_row_of_a_small_solve(tmp_path):
    theta = tr.synthetic_fabric(400, 60.0, np.random.default_rng(2))
    res = tr.solve(theta, 1.0, mode="full", n_loads=16, keep_states=True, max_iterations=60)
    info = {
        "fabric": "hardcore_60",
        "kind": "synthetic",
        "min_separation_deg": 60.0,
        "median_min_separation_deg": float(np.median(S.min_separation_deg(theta))),
        "n_available": 400,
    }
    dem = {
        k: (np.full(len(e) - 1, 1.0 / (e[-1] - e[0])), e)
        for k, e in (
            ("P_f", np.linspace(0, 6, 61)),
            ("P_s", np.linspace(-1, 1, 41)),
            ("P_t", np.linspace(0, 4, 41)),
        )
    }
    row = S.summary_row(res, info, dem, S.state_sd(res.weights, res.s))
    assert row["x_deg"] == 60.0 and row["median_min_separation_deg"] > 60.0
    assert row["beta_min"] <= row["beta_paper"] <= row["beta_max"]
    assert row["beta_paper"] == res.beta[tr.BETA_PAPER_ESTIMATOR]
    assert 0 < row["sigma_sd"] < S.rms_s_from_sigma(row["sigma_mle"]) + 0.01
    assert all(0 < row[f"l1_{k}"] < 2 for k in ("P_f", "P_s", "P_t"))
    assert row["pf_p0"] > 0 and row["pf_tail_slope"] < 0 and row["converged"]
    ref = {"sigma": 0.28, "sd": 0.25, "beta": 3.9, "sd_source": "x", "beta_estimator": "mle"}
    md = S.markdown([row], ref, scene="x", beta_estimator="lsq_log", min_fabrics=1000)
    assert md.count("\n| hardcore_60 | full |") == 1 and "**Recommendation.**" in md
    (tmp_path / "s.md").write_text(md)
    assert S.read_recommendation(tmp_path / "s.md") == S.recommendation([row], "lsq_log")[0]
    assert S.read_recommendation(tmp_path / "missing.md") is None
    frame = S.figure_frame(pd.DataFrame([row]))
    assert set(frame["panel"]) == {"sigma", "sd", "beta"} and len(frame) == 5


# ----------------------------------------------------------------------------- workflow
@pytest.mark.slow
def test_rule_sensitivity_smoke(workflow_dir):
    import h5py
    from helpers import smoke_made_from, write_fixture_ensemble

    from edwards.formats.tables import write_tables

    raw = workflow_dir / "raw.h5"
    write_fixture_ensemble(raw, n_z4=600)
    with h5py.File(raw, "r") as h5:
        grains, contacts = ({k: h5[g][k][()] for k in h5[g]} for g in ("grains", "contacts"))
    write_tables(
        workflow_dir / "results/smoke/tables/ensemble.h5",
        grains,
        contacts,
        scene="smoke",
        seeds=[1, 2],
        sources=[],
        boundary_width=4.0,
        made_from=smoke_made_from(),
    )
    # a dem_fits.json as the rule writes it (the sensitivity reads it through the checked
    # reader: format version, digest, fields)
    from edwards.formats.fits_json import write_dem_fits
    from edwards.stats.ensemble import dem_summary
    from edwards.formats.tables import read_tables

    g, c = read_tables(workflow_dir / "results/smoke/tables/ensemble.h5")
    fits = dem_summary(g, c, n_bootstrap=10, seed=0, histograms=False)
    # the fixture's loads are synthetic (constant): give its Z = 4 entries the values the
    # figure marks (written, with its digest, by the rule's own writer)
    fits["sigma"]["4"]["value"], fits["beta"]["4"]["value"] = 0.28, 3.9
    fits["made_from"] = {"made_from": smoke_made_from(), "seeds": [1, 2]}  # as dem_fits records it
    fits["scene"] = "smoke"  # which scene's fits it is (edwards.pipeline.lineage.IDENTITY)
    write_dem_fits(workflow_dir / "results/smoke/tables/dem_fits.json", fits)
    cfg_path = workflow_dir / "config/config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["sensitivity"] = {
        "closures": ["full"],
        "monodisperse_tolerances": [],
        "separations_deg": [60],
        "rsa_separations_deg": [],
        "n_bootstrap": 2,
        "min_fabrics": 1000,
    }
    cfg_path.write_text(yaml.safe_dump(cfg))
    run_snakemake(
        workflow_dir,
        "sensitivity",
        "results/smoke/theory/isotropic_full.h5",
        "--allowed-rules",
        "sensitivity_solve",
        "sensitivity_table",
        "sensitivity_figure",
        "sensitivity",
        "theory",
        "--config",
        "scene=smoke",
    )
    out = workflow_dir / "results/smoke/sensitivity"
    df = pd.read_csv(out / "sensitivity.csv")
    assert df[["fabric", "closure"]].values.tolist() == [["dem", "full"], ["hardcore_60", "full"]]
    dem = df.iloc[0]
    # 600 fixture grains < 2000 smoke fabrics: all used, flagged, bootstrapped
    assert dem["n_fabrics"] == 600 and dem["small_sample"] and dem["boot_sd_sigma_mle"] > 0
    # the hard-core row reproduces a direct solve with the smoke theory settings
    # (the scene's settings as the workflow validates them: the schema's defaults filled in)
    validated = yaml.safe_load(cfg_path.read_text())
    validate(validated, str(workflow_dir / "workflow/schemas/config.schema.yaml"))
    th = validated["scenes"]["smoke"]["theory"]
    direct = tr.solve(
        tr.synthetic_fabric(th["n_fabrics"], 60.0, tr.stream_rng(0, "fabric")),
        1.0,
        mode="full",
        n_loads=th["n_loads"],
        max_iterations=th["max_iterations"],
        tolerance_l1=th["tolerance_l1"],
        tolerance_params=th["tolerance_params"],
        grids=tr.angles.force_table_grids(None, False)[1],
    )
    assert df.iloc[1]["sigma_mle"] == pytest.approx(direct.sigma["mle"], rel=1e-9)
    assert df.iloc[1]["beta_lsq_log"] == pytest.approx(direct.beta["lsq_log"], rel=1e-9)
    # the DEM fabric's full solve is the scene's own theory, number for number
    own = tr.read_theory(workflow_dir / "results/smoke/theory/isotropic_full.h5")
    mine = tr.read_theory(out / "solves/dem/full.h5")
    assert mine.sigma == own.sigma and mine.beta == own.beta
    np.testing.assert_array_equal(mine.P_f, own.P_f)
    md = (out / "sensitivity.md").read_text()
    assert "**Recommendation.**" in md and "small sample: 600 < 1000" in md
    for ext in ("pdf", "png", "csv"):
        assert (out / f"fig6_sensitivity.{ext}").stat().st_size > 0
    fig = pd.read_csv(out / "fig6_sensitivity.csv")
    assert set(fig["curve"]) >= {"full: hard-core", "full: dem"}
    # fits from another config (other seeds recorded) are refused, naming the file
    fits["made_from"] = {"made_from": smoke_made_from(), "seeds": [1, 3]}
    write_dem_fits(workflow_dir / "results/smoke/tables/dem_fits.json", fits)
    proc = run_snakemake(
        workflow_dir,
        "sensitivity",
        "--allowed-rules",
        "sensitivity_table",
        "sensitivity_figure",
        "sensitivity",
        "--config",
        "scene=smoke",
        check=False,
    )
    assert proc.returncode != 0
    log = (workflow_dir / "logs/smoke/sensitivity_table/sensitivity_table.log").read_text()
    assert "dem_fits.json" in log and "seeds" in log
    assert Path(workflow_dir / "logs/smoke/sensitivity_solve/dem/full.log").exists()


def test_grain_anisotropy_exact_and_ordering_sentence():
    th = np.deg2rad([[0.0, 90.0, 180.0, 270.0], [0.0, 180.0, 0.0, 180.0], [0, 60, 180, 240]])
    np.testing.assert_allclose(S.grain_anisotropy(th), [0.0, 1.0, 0.5], atol=1e-12)
    rows = [
        {
            **_row(f"f{i}", "full", 0.2 + 0.02 * i, 0.2, 5.0 - 0.3 * i),
            "fabric_a2": 0.1 * i,
            "median_min_separation_deg": [60.0, 50.0, 70.0, 65.0][i],
        }
        for i in range(4)
    ]
    (sentence,) = S.ordering(rows)
    assert "4 fabrics of closure `full`" in sentence
    assert "a₂ is +1.00 for σ and -1.00 for β" in sentence
    assert S.ordering(rows[:3]) == []
