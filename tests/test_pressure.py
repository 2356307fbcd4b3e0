"""The study across pressure (edwards.studies.pressure): the jamming fit, the z-values, the
p -> 0 extrapolation, the plan (names, reuse, refusals) and the FNE memory check; slow: the
dry run of the target and a tiny end-to-end run."""

from __future__ import annotations

import copy
import json
import re

import numpy as np
import pandas as pd
import pytest
import yaml
from snakemake.utils import validate

from conftest import ROOT, run_snakemake
from edwards.pipeline.config import ConfigError, check_reuse, check_scene
from edwards.studies import pressure as P
from edwards.studies import pressure_figure as PF
from edwards.studies import tradeoff as T

SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.yaml")


def shipped_config():
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    validate(cfg, SCHEMA)
    return cfg


def all_scenes(cfg):
    """The scenes the workflow sees before the pressure plan: hand-written and tradeoff."""
    new, _ = T.plan(cfg["tradeoff"], cfg["scenes"])
    return {**cfg["scenes"], **new}


# ----------------------------------------------------------------------------- the fits
def test_power_law_recovers_exponent_and_prefactor_with_covering_intervals():
    rng = np.random.default_rng(7)
    ps = [1e-5, 1e-4, 1e-3, 1e-2]
    amp, a = 0.45, 0.5
    groups = [4 + amp * p**a * (1 + 0.04 * rng.standard_normal(6)) for p in ps]
    f = P.fit_power_law(ps, groups, n_bootstrap=400, seed=1)
    assert f["a"] == pytest.approx(a, abs=0.02) and f["A"] == pytest.approx(amp, rel=0.08)
    assert f["a_ci"][0] <= a <= f["a_ci"][1] and f["A_ci"][0] <= amp <= f["A_ci"][1]
    assert f["a_ci"][1] - f["a_ci"][0] < 0.05 and f["n_bootstrap"] == 400
    # exact data: the point fit is exact
    exact = P.fit_power_law(ps, [[4 + 0.3 * p**0.6] * 3 for p in ps], n_bootstrap=10)
    assert exact["a"] == pytest.approx(0.6, abs=1e-6) and exact["A"] == pytest.approx(0.3, 1e-5)


def test_packing_mean_z_skips_rattlers():
    seed = np.array([1, 1, 1, 2, 2])
    z = np.array([4, 6, 0, 3, 5])
    rattler = np.array([False, False, True, False, False])
    assert P.packing_mean_z(seed, z, rattler) == {1: 5.0, 2: 4.0}


def test_extrapolation_recovers_a_known_intercept():
    x = np.array([0.01, 0.03, 0.1, 0.3])
    y = 0.25 - 0.2 * x
    e = P.extrapolate(x, y, y - 0.004, y + 0.004)
    assert e["intercept"] == pytest.approx(0.25, abs=1e-12)
    assert e["slope"] == pytest.approx(-0.2, abs=1e-10)
    # the interval from the given errors (the line fits exactly: no Birge widening)
    assert 0.0 < e["ci"][1] - e["ci"][0] < 0.02 and e["ci"][0] < 0.25 < e["ci"][1]
    rng = np.random.default_rng(3)
    yn = y + 0.002 * rng.standard_normal(4)
    en = P.extrapolate(x, yn, yn - 0.004, yn + 0.004)
    assert en["ci"][0] <= 0.25 <= en["ci"][1]
    assert np.isnan(P.extrapolate([0.1], [1.0], [0.9], [1.1])["intercept"])


def _dem_fits(mean_z, sd, beta, half=0.01):
    return {
        "mean_Z_nonrattler": mean_z,
        "Z_fraction": {"3": 0.3, "4": 0.4, "5": 0.25, "6": 0.05},
        "sigma_sd": {str(z): {"value": v, "ci95": [v - half, v + half]} for z, v in sd.items()},
        "beta": {
            str(z): {"estimators": {"mle": {"value": v, "ci95": [v - 10 * half, v + 10 * half]}}}
            for z, v in beta.items()
        },
    }


def _fne(sd, beta, member_sd):
    nums = {}
    for z, v in sd.items():
        nums[f"sd_s_{z}"] = {"mean": v, "sd": member_sd, "mc_error": member_sd / 5}
    for z, v in beta.items():
        nums[f"beta_mle_{z}"] = {"mean": v, "sd": 10 * member_sd, "mc_error": member_sd}
    return {
        "numbers": nums,
        "packings": [{"network": {"k": 20, "n_nonrattlers": 950}}],
        "freedom": {"contact_sd_over_mean": 0.1},
    }


def test_z_values_and_chi_square_on_a_synthetic_fne():
    zs = (3, 4, 5, 6)
    fne = _fne({z: 1 / z for z in zs}, {z: 2 * z - 4 for z in zs}, 0.01)
    # the DEM 2 member sds above the FNE in sd(s), 1 below in beta
    dem = _dem_fits(4.05, {z: 1 / z + 0.02 for z in zs}, {z: 2 * z - 4 - 0.1 for z in zs})
    th = {"full_by_z": {z: {"sd_s": 0.5 / z, "beta": 3.0} for z in zs}}
    rec = P.rows_at_pressure("s", 1e-3, dem, fne, th)
    assert len(rec) == 8
    by = {(r["quantity"], r["z"]): r for r in rec}
    assert by[("sd_s", 4)]["zscore"] == pytest.approx(2.0)
    assert by[("beta", 5)]["zscore"] == pytest.approx(-1.0)
    assert by[("sd_s", 3)]["fixed_by_fabric"] and not by[("beta", 3)]["fixed_by_fabric"]
    assert by[("sd_s", 4)]["full_by_z"] == pytest.approx(0.125)
    assert by[("sd_s", 4)]["dem_p_by_z"] is None and by[("beta", 6)]["paper"] == 8.0
    chi = {c["quantity"]: c for c in P.chi_square(rec)}
    assert chi["sd_s"]["zs"] == [4, 5, 6] and chi["sd_s"]["chi2"] == pytest.approx(12.0)
    assert chi["beta"]["dof"] == 4 and chi["beta"]["chi2"] == pytest.approx(4.0)
    from scipy import stats

    assert chi["beta"]["p_value"] == pytest.approx(stats.chi2.sf(4.0, 4))
    # no FNE: no z
    assert all(r["zscore"] is None for r in P.rows_at_pressure("s", 1e-3, dem, None, th))


def _result():
    rows, inputs = [], {}
    for i, p in enumerate([1e-4, 1e-3, 1e-2]):
        dz = 0.4 * p**0.5
        zs = (3, 4, 5, 6)
        rows.append(
            {
                "pressure": p,
                "scene": f"s{i}",
                "n_grains": 1000,
                "seeds": [1, 2],
                "force_tolerance": 1e-9,
                "estimate": {"k": 10, "gb": 0.2},
            }
        )
        inputs[f"s{i}"] = {
            "dem_fits": _dem_fits(
                4 + dz, {z: 1 / z + 0.1 * dz for z in zs}, {z: 2 * z - 4 + 5 * dz for z in zs}
            ),
            "fne": _fne({z: 1 / z for z in zs}, {z: 2 * z - 4 for z in zs}, 0.01),
            "theory": {},
            "mean_z": {1: 4 + dz * 0.99, 2: 4 + dz * 1.01},
            "packings": [{"psi6_local": 0.64}],
            "seconds": {"pack": 3.0},
        }
    return P.study(rows, inputs, n_bootstrap=50)


def test_study_limits_find_the_paper_at_zero_and_the_figure_data():
    res = _result()
    assert res["power_law"]["a"] == pytest.approx(0.5, abs=1e-3)
    lim = {(e["quantity"], e["z"]): e for e in res["limits"]}
    assert lim[("beta", 4)]["intercept"] == pytest.approx(4.0, abs=1e-9)
    assert lim[("beta", 4)]["paper_inside"] is True
    assert lim[("sd_s", 5)]["intercept"] == pytest.approx(0.2, abs=1e-9)
    s = res["pressures"][0]
    assert s["crystallised"] is False and s["k_measured"] == 20 and s["time_pack_s"] == 3.0
    md = P.markdown(res)
    assert "a = 0.500" in md and "| 0.01 | default | beta | 6 |" in md
    data = PF.figure_data(json.loads(json.dumps(res)))
    assert set(data["source"]) == {
        "dem",
        "fne",
        "centre",
        "full_by_z",
        "dem_p_by_z",
        "paper",
        "fit",
        "freedom",
        "k_per_grain",
    }
    assert len(data[(data["panel"] == "beta") & (data["source"] == "dem")]) == 3 * 4


def test_a_population_fitted_at_no_pressure_gives_no_limit_and_renders():
    res = _result()
    for r in res["records"]:
        if r["z"] == 6:
            r.update(dem=None, dem_lo=None, dem_hi=None, zscore=None)
    res["limits"] = P.limits(res["records"])
    lim = {(e["quantity"], e["z"]): e for e in res["limits"]}
    assert lim[("beta", 6)]["paper"] == 8.0 and lim[("beta", 6)]["paper_inside"] is None
    assert "| beta | 6 | – |" in P.markdown(res)


# ----------------------------------------------------------------------------- typicality
def test_typicality_in_one_dimension_is_the_t_prediction_interval():
    """q = 1: F(1, n - 1) = t^2, so p is the two-sided t prediction-interval p-value of a new
    point against n members, exactly."""
    from scipy import stats

    rng = np.random.default_rng(2)
    x = rng.standard_normal((25, 1))
    d = np.array([1.7 - x.mean()])
    t = abs(d[0]) / (x.std(ddof=1) * np.sqrt(1 + 1 / 25))
    out = P.typicality(d, x)
    assert out["p_value"] == pytest.approx(2 * stats.t.sf(t, 24), rel=1e-10)
    assert out["d2"] == pytest.approx(d[0] ** 2 / x.var(ddof=1), rel=1e-12)
    # the printed threshold is where p = 0.05
    crit = P.typicality(np.array([np.sqrt(out["critical"] * x.var(ddof=1))]), x)
    assert crit["p_value"] == pytest.approx(0.05, rel=1e-8)


def test_typicality_keeps_its_level_under_correlation_and_the_independent_sum_does_not():
    """Points drawn from the members' own strongly correlated law: Hotelling's test rejects
    about 5% of them; the sum of squared z's (independence assumed) rejects far more."""
    from scipy import stats

    rng = np.random.default_rng(5)
    q, n = 4, 400
    C = 0.9 * np.ones((q, q)) + 0.1 * np.eye(q)
    L = np.linalg.cholesky(C)
    trials = 600
    hot = ind = 0
    for _ in range(trials):
        X = rng.standard_normal((n, q)) @ L.T
        y = L @ rng.standard_normal(q)
        d = y - X.mean(axis=0)
        hot += P.typicality(d, X)["p_value"] < 0.05
        z = d / X.std(axis=0, ddof=1)
        ind += stats.chi2.sf(np.sum(z**2), q) < 0.05
    # binomial(600, 0.05): sd 5.3 rejections
    assert abs(hot - 0.05 * trials) < 4 * np.sqrt(trials * 0.05 * 0.95)
    assert ind > 2 * hot
    # correlation measured; a point far off the members' main axis is not typical
    out = P.typicality(np.array([1.0, -1.0, 1.0, -1.0]), X)
    assert out["max_abs_corr"] == pytest.approx(0.9, abs=0.03) and out["p_value"] < 1e-6
    # too few effective members for q populations: no p-value, said as None
    few = P.typicality(np.zeros(q), X, n_eff=q)
    assert few["p_value"] is None and few["critical"] is None and few["d2"] == 0.0


def _fne_members(sd, beta, member_sd, n=40, seed=0, centre_shift=0.0):
    """A summary with members drawn around the given means (correlated across Z)."""
    rng = np.random.default_rng(seed)
    common = rng.standard_normal(n)
    fne = _fne(sd, beta, member_sd)
    members, centre = {}, {}
    for key, vals, scale in (("sd_s", sd, member_sd), ("beta_mle", beta, 10 * member_sd)):
        for z, v in vals.items():
            x = v + scale * (0.8 * common + 0.6 * rng.standard_normal(n))
            members[f"{key}_{z}"] = x.tolist()
            fne["numbers"][f"{key}_{z}"].update(mean=float(x.mean()), sd=float(x.std(ddof=1)))
            fne["numbers"][f"{key}_{z}"]["ess"] = float(n)
            centre[f"{key}_{z}"] = float(x.mean()) + centre_shift * scale
    fne["members"], fne["centre"] = members, centre
    return fne


def test_correlated_tests_judge_the_dem_and_the_centre_by_the_members():
    zs = (3, 4, 5, 6)
    fne = _fne_members({z: 1 / z for z in zs}, {z: 2 * z - 4 for z in zs}, 0.01, centre_shift=6)
    dem = _dem_fits(4.05, {z: 1 / z for z in zs}, {z: 2 * z - 4 for z in zs})
    rec = P.rows_at_pressure("s", 1e-3, dem, fne, {}, variant="default")
    by = {(r["quantity"], r["z"]): r for r in rec}
    assert by[("beta", 4)]["zscore_centre"] > 4  # 6 scales off the mean, in member sds ~ 1
    tests = {t["quantity"]: t for t in P.correlated_tests(rec, {"s": fne})}
    assert tests["sd_s"]["zs"] == [4, 5, 6] and tests["beta"]["zs"] == [3, 4, 5, 6]
    for t in tests.values():
        assert t["dem"]["p_value"] > 0.05 and t["dem"]["d2"] < t["dem"]["critical"]
        assert t["centre"]["p_value"] < 1e-3 and t["centre"]["d2"] > t["centre"]["critical"]
        assert t["dem"]["n"] == 40 and t["dem"]["max_abs_corr"] > 0.4
    # a summary without members (an older one) gives no correlated test
    assert P.correlated_tests(rec, {"s": _fne({4: 0.25}, {4: 4.0}, 0.01)}) == []
    md = P.markdown(
        {
            "power_law": {"a": 0.5, "a_ci": [0.4, 0.6], "a_se": 0.01, "A": 1.0, "A_ci": [1, 1]},
            "pressures": [],
            "records": rec,
            "chi2": P.chi_square(rec),
            "typicality": list(tests.values()),
            "variants": [],
            "limits": [],
        }
    )
    assert "5% critical D²" in md and "| 0.001 | default | beta | [3, 4, 5, 6] |" in md


def test_variant_comparison_differences_and_their_z():
    zs = (4,)
    base = P.rows_at_pressure(
        "a", 1e-3, _dem_fits(4.1, {4: 0.25}, {4: 4.0}), _fne({4: 0.25}, {4: 4.0}, 0.01), {}
    )
    other = P.rows_at_pressure(
        "b",
        1e-3,
        _dem_fits(4.1, {4: 0.27}, {4: 4.0}),
        _fne({4: 0.25}, {4: 4.0}, 0.01),
        {},
        zs=zs,
        variant="quench",
    )
    cmp = {r["quantity"]: r for r in P.variant_comparison(base + other)}
    # sd(s): 0.02 apart, each interval half width 0.01 -> se = 0.01 sqrt(2) / 1.96
    assert cmp["sd_s"]["difference"] == pytest.approx(0.02)
    assert cmp["sd_s"]["z_difference"] == pytest.approx(
        0.02 / (0.01 * np.sqrt(2) / 1.959963984540054)
    )
    assert cmp["beta"]["difference"] == pytest.approx(0.0) and cmp["beta"]["variant"] == "quench"
    assert cmp["sd_s"]["zscore_other"] == pytest.approx(2.0)
    # the limits and the power law use the study's own scenes only
    assert {(e["quantity"], e["z"]) for e in P.limits(base + other)} == {
        ("sd_s", z) for z in P.Z_POPULATIONS
    } | {("beta", z) for z in P.Z_POPULATIONS}
    assert all(e["n"] <= 1 for e in P.limits(base + other))


def test_plan_of_variants_names_their_scenes_and_checks_them():
    cfg = shipped_config()
    scenes = all_scenes(cfg)
    block = {**cfg["pressure"], "variants": [{"name": "quench", "pressure": 1e-3, "ladder": []}]}
    new, rows = P.plan(block, scenes)
    assert rows[-1] == {
        "pressure": 1e-3,
        "scene": "pressure_p1e-03_quench",
        "index": 0,
        "variant": "quench",
    }
    assert [r["variant"] for r in rows[:-1]] == ["default"] * 4
    sc = new["pressure_p1e-03_quench"]
    assert sc["ladder"] == [] and sc["n_grains"] == 4000
    assert "packings_from" not in sc and "tables_from" not in sc
    one = {"scene": "pressure_p1e-03_quench", "scenes": {"pressure_p1e-03_quench": sc}}
    validate(one, SCHEMA)
    with pytest.raises(P.PressureError, match=r"variants\[0\] \(quench\): pressure = 0.002"):
        P.plan({**block, "variants": [{"name": "quench", "pressure": 2e-3}]}, scenes)
    with pytest.raises(P.PressureError, match="the same scene as the study's"):
        P.plan({**block, "variants": [{"name": "same", "pressure": 1e-3}]}, scenes)
    with pytest.raises(P.PressureError, match="name = 'de fault'"):
        P.plan({**block, "variants": [{"name": "de fault", "pressure": 1e-3}]}, scenes)
    # an existing scene as a variant: the paper scene, 17,000 grains at 1e-4
    new2, rows2 = P.plan(
        {**block, "variants": [{"name": "n17000", "pressure": 1e-4, "scene": "paper"}]}, scenes
    )
    assert rows2[-1]["scene"] == "paper" and rows2[-1]["variant"] == "n17000"
    assert "paper" not in new2 and set(new2) == set(new) - {"pressure_p1e-03_quench"}
    for bad, msg in (
        ({"scene": "paper", "pressure": 1e-3}, "is at p = 0.0001, not 0.001"),
        ({"scene": "nope", "pressure": 1e-4}, "no such scene"),
        (
            {"scene": "paper", "pressure": 1e-4, "n_grains": 5},
            r"takes no overrides \(got \['n_grains'\]\)",
        ),
    ):
        with pytest.raises(P.PressureError, match=msg):
            P.plan({**block, "variants": [{"name": "v", **bad}]}, scenes)
    # a generated size variant at 1e-3 reuses nothing of a 4,000-grain scene
    new3, _ = P.plan(
        {
            **block,
            "variants": [{"name": "n8000", "pressure": 1e-3, "n_grains": 8000, "n_seeds": 2}],
        },
        scenes,
    )
    assert new3["pressure_p1e-03_n8000"]["n_grains"] == 8000
    assert new3["pressure_p1e-03_n8000"]["seeds"] == [1, 2]


def test_crystal_flags():
    f = P.crystal_flags({"Z_fraction": {"6": 0.2}}, [{"psi6_local": 0.9}])
    assert f["crystallised"] and "Z = 6 fraction 0.200" in f["crystal_warnings"]
    assert "psi6 0.90" in f["crystal_warnings"]
    assert not P.crystal_flags({"Z_fraction": {"6": 0.03}}, [])["crystallised"]


# ----------------------------------------------------------------------------- the plan
def test_plan_of_the_shipped_config_names_and_reuses():
    cfg = shipped_config()
    scenes = all_scenes(cfg)
    new, rows = P.plan(cfg["pressure"], scenes)
    assert [(r["scene"], r["variant"]) for r in rows] == [
        ("pressure_p1e-05", "default"),
        ("pressure_p1e-04", "default"),
        ("pressure_p1e-03", "default"),
        ("pressure_p1e-02", "default"),
        ("pressure_p1e-03_quench", "quench"),
        ("paper", "n17000"),
        ("pressure_p1e-03_n17000", "n17000"),
    ]
    assert [r["pressure"] for r in rows] == [1e-5, 1e-4, 1e-3, 1e-2, 1e-3, 1e-4, 1e-3]
    assert new["pressure_p1e-03_quench"]["ladder"] == []
    big = new["pressure_p1e-03_n17000"]
    assert big["n_grains"] == 17000 and big["seeds"] == [1, 2]
    # fne merged key by key: the base's chains, the common cache overridden by the entry's
    assert big["fne"]["billiard_cache"] == 8000 and big["fne"]["n_sweeps"] == 300
    assert big["fne"]["n_chains"] == 4 and big["fne"]["thin"] == 5
    assert new["pressure_p1e-02"]["fne"]["billiard_cache"] == 20000
    assert P.fne_estimate(big)["gb"] < P.fne_estimate(big)["max_gb"]
    for name, sc in new.items():
        if name == "pressure_p1e-03_n17000":
            continue
        assert sc["n_grains"] == 4000 and sc["seeds"] == [1, 2, 3, 4]
        assert sc["theory"]["modes"] == ["full_by_z", "dem_p_by_z", "fne"]
        assert sc["theory"]["n_fabrics"] == cfg["scenes"]["paper"]["theory"]["n_fabrics"]
        assert sc["fit"]["n_bootstrap"] == 200 and sc["loadings"] == ["isotropic"]
    assert new["pressure_p1e-05"]["force_tolerance"] == 1e-8
    # equal DEM settings share the tradeoff study's packings (and its tables, same seeds)
    assert new["pressure_p1e-03"]["tables_from"] == "tradeoff_n4000_seeds4_p1e-03"
    assert new["pressure_p1e-05"]["packings_from"] == "tradeoff_n4000_seeds4_p1e-05_ftol1e-08"
    assert new["pressure_p1e-04"]["packings_from"] == "tradeoff_n4000"
    assert "tables_from" not in new["pressure_p1e-04"]
    assert "packings_from" not in new["pressure_p1e-02"]
    every = {**scenes, **new}
    for name, sc in new.items():
        one = {"scene": name, "scenes": {name: copy.deepcopy(sc)}}
        validate(one, SCHEMA)
        check_scene(name, one["scenes"][name], cfg["dem"], cfg["loadings"])
        check_reuse(name, every)


def test_a_pressure_equal_to_the_base_is_the_base():
    cfg = shipped_config()
    block = {"base": "smoke", "loading": "isotropic", "common": {}, "pressures": [1e-3, 1e-2]}
    new, rows = P.plan(block, cfg["scenes"])
    assert rows[0]["scene"] == "smoke" and list(new) == ["pressure_p1e-02"]
    assert new["pressure_p1e-02"]["loadings"] == ["isotropic"]


def test_plan_refusals_name_the_bad_value():
    cfg = shipped_config()
    base = {"base": "paper", "loading": "isotropic", "common": {}}
    with pytest.raises(P.PressureError, match=r"pressures\[1\]: pressure = -0.001"):
        P.plan({**base, "pressures": [1e-3, -1e-3]}, cfg["scenes"])
    with pytest.raises(P.PressureError, match="listed twice"):
        P.plan({**base, "pressures": [1e-3, {"pressure": 1e-3}]}, cfg["scenes"])
    with pytest.raises(ConfigError, match=r"p = 0.01.*unknown scene key 'n_grain'"):
        P.plan({**base, "pressures": [1e-3, {"pressure": 1e-2, "n_grain": 5}]}, cfg["scenes"])
    with pytest.raises(P.PressureError, match="need at least 2 pressures"):
        P.plan({**base, "pressures": [1e-3]}, cfg["scenes"])
    with pytest.raises(P.PressureError, match="no such scene"):
        P.plan({**base, "base": "nope", "pressures": [1e-3, 1e-2]}, cfg["scenes"])
    # a bad override reaches the scene checks, which name the generated scene and the value
    new, _ = P.plan(
        {**base, "pressures": [1e-3, {"pressure": 1e-2, "force_tolerance": -1.0}]}, cfg["scenes"]
    )
    with pytest.raises(ConfigError, match=r"scenes.pressure_p1e-02.force_tolerance.*-1"):
        check_scene("pressure_p1e-02", new["pressure_p1e-02"], cfg["dem"], cfg["loadings"])


def test_an_fne_that_would_not_fit_is_refused_naming_scene_and_estimate():
    cfg = shipped_config()
    block = {
        "base": "paper",
        "loading": "isotropic",
        "common": {"theory": {"modes": ["full_by_z", "fne"]}},
        "pressures": [1e-4, 1e-2],
    }
    new, _ = P.plan(block, cfg["scenes"])
    sc = new["pressure_p1e-02"]  # 17,000 grains at 1e-2: k ~ 4,300, ~3.4 GB
    est = P.fne_estimate(sc)
    assert 3000 < est["k"] < 6000 and 2.5 < est["gb"] < 4.0
    sc["fne"] = {**sc.get("fne", {}), "max_memory_gb": 2.0}
    with pytest.raises(
        ConfigError,
        match=r"scenes.pressure_p1e-02.fne.max_memory_gb = 2: "
        r".*17000 grains at p = 0.01.*needs about 3\.\d+ GB",
    ):
        check_scene("pressure_p1e-02", sc, cfg["dem"], cfg["loadings"])
    # without the mode fne nothing is estimated
    sc["theory"]["modes"] = ["full_by_z"]
    check_scene("pressure_p1e-02", sc, cfg["dem"], cfg["loadings"])


# ----------------------------------------------------------------------------- workflow
@pytest.mark.slow  # runs Snakemake
def test_dry_run_plans_every_pressure_and_shares_packings(workflow_dir):
    proc = run_snakemake(workflow_dir, "-n", "pressure", timeout=300)
    out = proc.stdout
    produced = [
        p.strip()
        for line in re.findall(r"^\s*output: (.*)$", out, flags=re.M)
        for p in line.split(",")
    ]
    cfg = shipped_config()
    new, _ = P.plan(cfg["pressure"], all_scenes(cfg))
    for name, sc in new.items():
        for s in sc["seeds"]:
            assert f"results/{name}/fne/seed{s}.h5" in produced
        for m in ("full_by_z", "dem_p_by_z"):
            assert f"results/{name}/theory/isotropic_{m}.h5" in produced
        if "packings_from" in sc:
            assert not [p for p in produced if p.startswith(f"results/{name}/packings/")]
    packs = {p for p in produced if "/packings/" in p}
    # 16 of the study's own, 4 of the quench variant, 8 of the paper scene (the n17000
    # variant at 1e-4), 2 of the n17000 variant at 1e-3
    assert len(packs) == 30 and "results/pressure_p1e-02/packings/seed4.h5" in packs
    assert "results/pressure_p1e-03_quench/packings/seed4.h5" in packs
    assert "results/paper/fne/seed8.h5" in produced
    assert "results/pressure/pressure.csv" in produced
    assert "results/pressure/fig_pressure.png" in produced
    assert "pressure_table" not in run_snakemake(workflow_dir, "-n", timeout=300).stdout


MINI = dict(
    n_grains=300,
    diameter_min=1.0,
    diameter_max=1.5,
    seeds=[1, 2],
    pressure=1e-3,
    force_tolerance=1e-9,
    pressure_tolerance=1e-6,
    boundary_width=2.0,
    loadings=["isotropic"],
    theory=dict(
        modes=["full_by_z", "dem_p_by_z", "fne"], n_fabrics=100, n_loads=8, max_iterations=20
    ),
    fne=dict(n_chains=2, n_sweeps=20, thin=2),
    fit=dict(n_bootstrap=20),
)


@pytest.mark.slow  # runs Snakemake: the whole study at a tiny size
def test_tiny_real_run_builds_the_table_and_the_figure(workflow_dir):
    cfg_path = workflow_dir / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scenes"]["mini"] = MINI
    cfg["pressure"] = {
        "base": "mini",
        "common": {},
        "pressures": [1e-3, 1e-2],
        "variants": [{"name": "quench", "pressure": 1e-3, "ladder": []}],
        "n_bootstrap": 50,
    }
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    run_snakemake(workflow_dir, "pressure", timeout=900)
    res = workflow_dir / "results" / "pressure"
    for name in (
        "pressure.csv",
        "pressure.md",
        "pressure.json",
        "fig_pressure.pdf",
        "fig_pressure.png",
        "fig_pressure.csv",
    ):
        assert (res / name).stat().st_size > 0, name
    df = pd.read_csv(res / "pressure.csv")
    assert sorted(set(df["pressure"])) == [1e-3, 1e-2]
    assert set(df["scene"]) == {"mini", "pressure_p1e-02", "pressure_p1e-03_quench"}
    z4 = df[(df["z"] == 4)]
    cols = ["dem", "fne_mean", "fne_sd", "zscore", "centre", "zscore_centre", "full_by_z"]
    assert np.isfinite(z4[cols + ["dem_p_by_z"]]).all().all()
    out = json.loads((res / "pressure.json").read_text())
    # the quench was packed without the ladder, and is compared with the study's 1e-3 scene
    quench = out["variants"]
    assert quench and {r["variant"] for r in quench} == {"quench"}
    assert {r["default_scene"] for r in quench} == {"mini"}
    tests = {(t["scene"], t["quantity"]): t for t in out["typicality"]}
    assert ("pressure_p1e-02", "beta") in tests
    assert all(t["dem"]["d2"] is not None for t in tests.values())
    assert len(out["power_law"]["mean"]) == 2  # the variant is not in the fit
    dz = [s["dZ"] for s in out["pressures"] if s["variant"] == "default"]
    assert dz[1] > dz[0] > 0  # more contacts at the higher pressure
    assert np.isfinite(out["power_law"]["a"]) and out["power_law"]["a"] > 0
    k = [s["k_measured"] for s in out["pressures"] if s["variant"] == "default"]
    assert k[1] > k[0] > 0
    plotted = pd.read_csv(res / "fig_pressure.csv")
    assert {"dem", "fne", "full_by_z", "dem_p_by_z", "paper", "fit"} <= set(plotted["source"])
    assert "a = " in (res / "pressure.md").read_text()
