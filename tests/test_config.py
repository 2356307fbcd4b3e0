"""Config validation: schema defaults, cross-field checks, refusal before any job starts."""

from __future__ import annotations

import copy

import pytest
import yaml
from snakemake.utils import validate

from conftest import run_snakemake
from edwards.pipeline.config import (
    DT_STABILITY_LIMIT,
    PRESSURE_MAX,
    ConfigError,
    check_config,
    check_scene,
    precision_floor,
)
from edwards.studies.sensitivity import check_loading as check_sensitivity_loading
from helpers import SCHEMA, load_config


def test_shipped_config_is_valid_and_defaults_are_filled():
    cfg = load_config()
    paper = check_config(cfg)
    assert cfg["scene"] == "paper"
    assert paper["n_grains"] == 17000
    assert (paper["diameter_min"], paper["diameter_max"]) == (1.0, 1.5)
    assert len(paper["seeds"]) == 8 and paper["pressure"] == 1e-4
    assert paper["theory"]["modes"] == [
        "separable",
        "full",
        "separable_by_z",
        "full_by_z",
        "dem_p_by_z",
        "fne",
    ]
    assert paper["fne"] == {
        "n_chains": 4,
        "n_sweeps": 100,
        "thin": 5,
        "burn_in": 0.5,
        "seed": 0,
        "max_memory_gb": 4.0,
        "radial_every": 0,
        "reround_sweeps": 0,
        "move": "billiard",
        "billiard_length": 160.0,
        "billiard_cap": 2000,
        "billiard_cache": 1024,
    }
    assert paper["theory"]["populations"] == [3, 4, 5, 6]  # a default filled by the schema
    for name, scene in cfg["scenes"].items():
        check_scene(name, scene, cfg["dem"], cfg["loadings"])


@pytest.mark.parametrize(
    "key,value,match",
    [
        ("n_grains", 1, "n_grains = 1"),
        ("diameter_min", -1.0, "diameter_min = -1.0"),
        ("diameter_min", 2.0, "diameter_min = 2.0 is larger than"),
        ("seeds", [1, 2, 2], "duplicate seeds"),
        ("pressure", 0.0, "pressure = 0.0"),
        ("pressure", 0.1, f"exceeds {PRESSURE_MAX}"),
        ("force_tolerance", 1e-12, "precision floor"),
        ("pressure_tolerance", 0.0, "pressure_tolerance"),
        ("loadings", ["nonexistent"], "'nonexistent' is not defined"),
    ],
)
def test_bad_scene_values_are_named(key, value, match):
    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene[key] = value
    with pytest.raises(ConfigError, match=match):
        check_scene("smoke", scene, cfg["dem"], cfg["loadings"])


@pytest.mark.parametrize("dt", [DT_STABILITY_LIMIT, 0.6, 0.0])
def test_time_step_at_or_above_the_stability_limit_is_refused(dt):
    cfg = load_config()
    with pytest.raises(ConfigError, match="dem.dt_max"):
        check_scene("smoke", cfg["scenes"]["smoke"], {"dt_max": dt}, cfg["loadings"])


def test_unknown_scene_is_refused():
    cfg = load_config()
    cfg["scene"] = "nope"
    with pytest.raises(ConfigError, match="scene = 'nope' does not exist"):
        check_config(cfg)


def test_precision_floor_scales_like_box_over_pressure():
    a = precision_floor(17000, 1e-4, 1.0, 1.5)
    assert precision_floor(17000, 1e-5, 1.0, 1.5) == pytest.approx(10 * a)
    assert precision_floor(4 * 17000, 1e-4, 1.0, 1.5) == pytest.approx(2 * a)
    assert a < 1e-9  # the paper scene's criterion is reachable


@pytest.mark.slow  # runs Snakemake
def test_snakemake_refuses_bad_config_before_any_job(workflow_dir):
    """The one end-to-end refusal: Snakemake stops at parse time with the checks' message
    and starts no job (every other refusal is tested in process)."""
    cfg_path = workflow_dir / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scenes"]["smoke"]["diameter_min"] = 3.0
    cfg_path.write_text(yaml.safe_dump(cfg))
    proc = run_snakemake(workflow_dir, "--config", "scene=smoke", check=False)
    assert proc.returncode != 0
    assert "scenes.smoke.diameter_min = 3.0 is larger than" in proc.stdout + proc.stderr
    assert not (workflow_dir / "results" / "smoke").exists()


def test_the_schema_rejects_wrong_types_with_the_value():
    cfg = load_config()
    cfg["scenes"]["smoke"]["n_grains"] = "many"
    with pytest.raises(Exception, match="many"):
        validate(cfg, SCHEMA)


def test_a_sensitivity_loading_from_the_tables_is_refused():
    cfg = load_config()
    with pytest.raises(ValueError, match="sensitivity.loading = 'dem' has ratio 'from_tables'"):
        check_sensitivity_loading({**cfg["sensitivity"], "loading": "dem"}, cfg["loadings"])
    with pytest.raises(ValueError, match="sensitivity.loading = 'nope' is not defined"):
        check_sensitivity_loading({**cfg["sensitivity"], "loading": "nope"}, cfg["loadings"])
    check_sensitivity_loading(cfg["sensitivity"], cfg["loadings"])


def test_an_unknown_scene_is_refused():
    cfg = load_config()
    cfg["scene"] = "nope"
    with pytest.raises(ConfigError, match="scene = 'nope' does not exist"):
        check_config(cfg)


# --------------------------------------------------------------------------- refused before packing
@pytest.mark.parametrize("seed", [2**63, 2**64, -1])
def test_seeds_beyond_int64_are_refused_by_the_checks_and_the_schema(seed):
    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene["seeds"] = [1, seed]
    with pytest.raises(ConfigError, match=rf"scenes\.smoke\.seeds: seed {seed} is not an integer"):
        check_scene("smoke", scene, cfg["dem"], cfg["loadings"])
    with pytest.raises(Exception, match=str(seed)):
        validate({"scene": "smoke", "scenes": {"smoke": scene}}, SCHEMA)
    scene["seeds"] = [1, 2**63 - 1]
    check_scene("smoke", scene, cfg["dem"], cfg["loadings"])


@pytest.mark.parametrize("n,width", [(2, 4.0), (2, 0.0), (30, 4.0), (100, 8.0)])
def test_a_boundary_layer_that_leaves_too_few_grains_is_refused(n, width):
    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene.update(n_grains=n, boundary_width=width)
    with pytest.raises(
        ConfigError,
        match=rf"n_grains = {n} with scenes\.smoke\.boundary_width "
        rf"= {width}: .* fewer than fit\.min_samples = 20",
    ):
        check_scene("smoke", scene, cfg["dem"], cfg["loadings"])


def test_interior_estimate_matches_the_smoke_packings():
    from edwards.pipeline.config import interior_estimate

    # the smoke scene keeps 277 interior grains per packing on average (554 over 2 seeds)
    assert interior_estimate(600, 1.0, 1.5, 4.0) == pytest.approx(277, rel=0.1)
    assert interior_estimate(600, 1.0, 1.5, 0.0) == pytest.approx(600)
    assert interior_estimate(2, 1.0, 1.5, 4.0) == 0.0


@pytest.mark.parametrize(
    "where,name", [("scene", "bad/name"), ("scene", "a b"), ("loading", "x:y")]
)
def test_names_that_no_wildcard_matches_are_refused_with_the_name(where, name):
    cfg = load_config()
    if where == "scene":
        cfg["scenes"][name] = copy.deepcopy(cfg["scenes"]["smoke"])
    else:
        cfg["loadings"][name] = {"ratio": 1.2}
    with pytest.raises(ConfigError, match=rf"{where} name '{name}' does not match"):
        check_config(cfg)


def test_schema_descriptions_are_whole_strings():
    schema = yaml.safe_load(open(SCHEMA))

    def walk(obj, path):
        if isinstance(obj, dict):
            for k, v in obj.items():
                # a null other than a default: text split by an unquoted comma in flow style
                assert v is not None or k == "default", f"{path}.{k} is null"
                if k == "description":
                    assert isinstance(v, str) and v.strip(), f"{path}.description"
                walk(v, f"{path}.{k}")
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(v, f"{path}[{i}]")

    walk(schema, "schema")
    bw = schema["$defs"]["scene"]["properties"]["boundary_width"]["description"]
    assert bw.startswith("Discarded layer along each wall, in mean diameters")


@pytest.mark.parametrize("fabric", ["packings", "synthetic"])
def test_an_unattainable_loading_ratio_is_refused_before_packing(fabric):
    cfg = load_config()
    cfg["scenes"]["smoke"]["theory"]["fabric"] = fabric
    if fabric == "synthetic":  # the theory by Z needs the packings (a test below)
        cfg["scenes"]["smoke"]["theory"]["modes"] = ["separable", "full"]
    check_config(cfg)  # compressed_x: ratio 1.5 is fine
    for ratio in (5.0, 0.2):
        cfg["loadings"]["compressed_x"]["ratio"] = ratio
        with pytest.raises(
            ConfigError,
            match=rf"loadings\.compressed_x\.ratio = {ratio} "
            rf"\(scene 'smoke'\): not attainable by a {fabric}",
        ):
            check_config(cfg)


def test_contact_separation_of_the_paper_diameters():
    from edwards.pipeline.config import contact_separation_deg

    assert contact_separation_deg(1.0, 1.0) == pytest.approx(60.0)
    assert contact_separation_deg(1.0, 1.5) == pytest.approx(47.156, abs=1e-3)


def test_theory_by_z_needs_the_packings_fabric_and_an_isotropic_scene():
    from edwards.pipeline.config import ConfigError, check_config

    cfg = load_config()
    cfg["scenes"]["smoke"]["theory"]["fabric"] = "synthetic"
    with pytest.raises(
        ConfigError,
        match=r"scenes.smoke.theory.modes.*full_by_z.*"
        r"theory.fabric = 'synthetic'",
    ):
        check_config(cfg, ratios=False)
    cfg = load_config()
    cfg["scenes"]["biaxial_smoke"]["theory"]["modes"] = ["separable", "full_by_z"]
    with pytest.raises(ConfigError, match=r"full_by_z.*isotropic loadings only.*stress_ratio"):
        check_config(cfg, ratios=False)


def test_an_empty_loadings_list_names_its_key_path():
    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene["loadings"] = []
    with pytest.raises(ConfigError, match=r"scenes\.smoke\.loadings: lists no loading"):
        check_scene("smoke", scene, cfg["dem"], cfg["loadings"])
    with pytest.raises(Exception, match=r"should be non-empty|is too short"):
        validate({"scene": "smoke", "scenes": {"smoke": scene}}, SCHEMA)


@pytest.mark.parametrize("key,value", [("loadings", ["isotropic", "isotropic"]), ("seeds", [1, 1])])
def test_the_schema_refuses_duplicate_list_items(key, value):
    scene = copy.deepcopy(load_config()["scenes"]["smoke"])
    scene[key] = value
    with pytest.raises(Exception, match="non-unique elements") as err:
        validate({"scene": "smoke", "scenes": {"smoke": scene}}, SCHEMA)
    assert key in str(err.value)


@pytest.mark.parametrize("kind", ["scene", "loading"])
def test_a_name_too_long_for_a_file_name_is_refused_with_its_reason(kind):
    from edwards.pipeline.config import MAX_NAME_LENGTH, check_name

    check_name(kind, "a" * MAX_NAME_LENGTH)
    with pytest.raises(
        ConfigError,
        match=r"is 300 characters long, more than 100: it is part "
        r"of its output files' names",
    ):
        check_name(kind, "a" * 300)
