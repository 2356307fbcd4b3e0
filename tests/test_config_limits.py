"""Every setting refused before the first job: NaN and infinities anywhere, names that would
leave results/, the theory, fit, figures and report keys against the limits of the code that
reads them, seeds, the float64 floor of pressure_tolerance, memory, huge configs. In-process
(edwards.pipeline.config), one test per case; each message names the key."""

from __future__ import annotations

import math
import re

import pytest
import yaml
from snakemake.utils import validate
from snakemake_interface_common.exceptions import WorkflowError

from conftest import ROOT
from edwards import transport
from edwards.pipeline.config import (
    CONFIG_VALUES_MAX,
    RESERVED_NAMES,
    SEED_MAX,
    ConfigError,
    check_config,
    check_size,
    pack_memory_mb,
    precision_floor,
)

from helpers import SCHEMA, load_config  # noqa: E402  (the shipped config, validated)


def smoke_config(**scene_overrides):
    """The shipped config with scene = smoke (only the smoke scene kept: quick), overrides
    given as dotted keys of the smoke scene."""
    cfg = load_config()
    cfg["scenes"] = {"smoke": cfg["scenes"]["smoke"]}
    cfg["scene"] = "smoke"
    cfg["tradeoff"]["knobs"] = {}
    for dotted, v in scene_overrides.items():
        d = cfg["scenes"]["smoke"]
        *head, last = dotted.split(".")
        for part in head:
            d = d.setdefault(part, {})
        d[last] = v
    return cfg


def scene_number_keys():
    """Dotted keys of every number (not integer) of a scene in the schema."""
    with open(SCHEMA) as fh:
        schema = yaml.safe_load(fh)
    out = []

    def walk(props, prefix):
        for k, v in props.items():
            if v.get("type") == "number":
                out.append(prefix + k)
            elif v.get("type") == "object" and "properties" in v:
                walk(v["properties"], prefix + k + ".")

    walk(schema["$defs"]["scene"]["properties"], "")
    return out


def test_the_schema_has_the_numbers_the_nan_tests_cover():
    keys = scene_number_keys()
    assert {
        "pressure",
        "force_tolerance",
        "pressure_tolerance",
        "stress_ratio",
        "theory.tolerance_l1",
        "figures.window_diameters",
        "theory.min_separation_deg",
    } <= set(keys)
    assert "report.tolerance" not in keys  # no verdict uses a fixed tolerance


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("key", scene_number_keys())
def test_nan_and_infinities_are_refused_for_every_number_of_a_scene(key, value):
    cfg = smoke_config(**{key: value})
    try:
        validate(cfg, SCHEMA)  # NaN passes every bound of the schema; some infinities do not
    except WorkflowError as exc:
        assert not math.isnan(value) and "inf" in str(exc)
        return
    with pytest.raises(ConfigError, match=rf"scenes\.smoke\.{key} = (nan|inf|-inf)"):
        check_config(cfg, ratios=False)


@pytest.mark.parametrize(
    "path,where",
    [
        (("dem", "dt_max"), "dem.dt_max"),
        (("loadings", "compressed_x", "ratio"), "loadings.compressed_x.ratio"),
        (("sensitivity", "separations_deg", 0), r"sensitivity.separations_deg\[0\]"),
    ],
)
def test_nan_is_refused_outside_the_scenes(path, where):
    cfg = smoke_config()
    d = cfg
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = math.nan
    with pytest.raises(ConfigError, match=rf"{where} = nan"):
        check_config(cfg, ratios=False)


@pytest.mark.parametrize(
    "name,why",
    [
        *((n, "not starting with '\\.'") for n in (".", "..", ".hidden", "...")),  # leave, hide
        *((n, "is reserved") for n in (*RESERVED_NAMES, "TradeOff")),
    ],
)
def test_scene_names_that_leave_hide_in_or_are_reserved_in_results_are_refused(name, why):
    cfg = smoke_config()
    cfg["scenes"][name] = cfg["scenes"].pop("smoke")
    cfg["scene"] = name
    with pytest.raises(ConfigError, match=rf"scene name '{re.escape(name)}'.*{why}"):
        check_config(cfg, ratios=False)


@pytest.mark.parametrize("name", ["..", ".x"])
def test_loading_names_starting_with_a_dot_are_refused(name):
    cfg = smoke_config(loadings=[name])
    cfg["loadings"][name] = {"ratio": 1.0}
    with pytest.raises(ConfigError, match=f"loading name '{re.escape(name)}'"):
        check_config(cfg, ratios=False)


def test_names_with_inner_dots_still_work():
    cfg = smoke_config()
    cfg["scenes"]["smoke.v2"] = cfg["scenes"].pop("smoke")
    cfg["scene"] = "smoke.v2"
    assert check_config(cfg, ratios=False)["n_grains"] == 600


def test_min_separation_of_90_degrees_is_refused_by_the_solver_limit():
    lo, hi = transport.fabric.MIN_SEPARATION_RANGE
    with pytest.raises(ValueError):  # the solver's own refusal ...
        transport.synthetic_fabric(1, hi, transport.stream_rng(0, "fabric"))
    with pytest.raises(ConfigError, match=r"theory\.min_separation_deg = 90"):
        check_config(smoke_config(**{"theory.min_separation_deg": hi}), ratios=False)
    check_config(smoke_config(**{"theory.min_separation_deg": 89.0}), ratios=False)


@pytest.mark.parametrize("key", ["theory.seed", "fit.seed", "report.seed"])
def test_seeds_beyond_int64_are_refused(key):
    check_config(smoke_config(**{key: SEED_MAX}), ratios=False)
    with pytest.raises(ConfigError, match=rf"{re.escape(key)} = {2**64}"):
        check_config(smoke_config(**{key: 2**64}), ratios=False)


@pytest.mark.parametrize(
    "key,least",
    [("theory.n_fabrics", transport.MIN_FABRICS), ("theory.n_loads", transport.MIN_LOADS)],
)
def test_theory_sizes_below_the_solver_minimum_are_refused(key, least):
    with pytest.raises(ConfigError, match=rf"{re.escape(key)} = {least - 1}.*at least {least}"):
        check_config(smoke_config(**{key: least - 1}), ratios=False)


def test_pressure_tolerance_below_the_float64_floor_is_refused():
    floor = precision_floor(600, 1e-3, 1.0, 1.5)
    check_config(smoke_config(pressure_tolerance=2 * floor), ratios=False)
    with pytest.raises(ConfigError, match=r"pressure_tolerance = 1e-300 is below the float64"):
        check_config(smoke_config(pressure_tolerance=1e-300), ratios=False)


def test_n_grains_beyond_the_machine_memory_is_refused():
    need = pack_memory_mb(10**9)
    assert need > 10**7  # ~20 TB: no machine of this study has it
    with pytest.raises(ConfigError, match=r"n_grains = 1000000000: one pack job needs"):
        check_config(smoke_config(n_grains=10**9), ratios=False)
    with pytest.raises(ConfigError, match=r"n_grains = 600: one pack job needs about 312 MB"):
        check_config(smoke_config(), ratios=False, memory_mb=100)


def test_pack_rule_requests_the_memory_the_check_uses():
    text = (ROOT / "workflow" / "rules" / "common.smk").read_text()
    assert '_pack_memory_mb(scene["n_grains"])' in text
    assert pack_memory_mb(17000) == 300 + 17000 // 50


def test_a_float_n_grains_is_refused_as_not_an_integer():
    cfg = smoke_config(n_grains=400.0)
    validate(cfg, SCHEMA)  # the schema's `integer` accepts 400.0
    with pytest.raises(ConfigError, match=r"n_grains = 400.0: must be an integer"):
        check_config(cfg, ratios=False)


def test_huge_diameters_are_refused_without_overflow():
    cfg = smoke_config(diameter_min=1e300, diameter_max=1e300)
    with pytest.raises(ConfigError, match=r"diameter_min = 1e\+300: diameters must lie in"):
        check_config(cfg, ratios=False)


@pytest.mark.parametrize(
    "key,value", [("figures.window_diameters", 0.0), ("theory.tolerance_l1", 0.0)]
)
def test_figures_and_theory_values_out_of_range_are_refused(key, value):
    with pytest.raises(ConfigError, match=rf"{re.escape(key)} = {value}"):
        check_config(smoke_config(**{key: value}), ratios=False)


def test_an_alias_bomb_is_refused_quickly_before_validation():
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    bomb = yaml.safe_load("\n".join(lines))  # 10**9 values once expanded
    cfg = smoke_config()
    cfg["unknown"] = bomb
    with pytest.raises(ConfigError, match=f"more than {CONFIG_VALUES_MAX} values"):
        check_size(cfg)  # stops after CONFIG_VALUES_MAX values, not 10**9
    check_size(load_config())  # the shipped config is far below the limit


def test_the_removed_report_tolerance_is_refused_by_the_schema():
    """Every verdict's threshold comes from the data (edwards.report.verdicts): a fixed tolerance in
    the config is an unknown key, refused before any work."""
    cfg = smoke_config()
    cfg["scenes"]["smoke"].setdefault("report", {})["tolerance"] = 0.1
    with pytest.raises(WorkflowError, match="tolerance"):
        validate(cfg, SCHEMA)


# ------------------------------------------------- the DEM's limits: one check, two callers
_FLOOR = precision_floor(600, 1e-3, 1.0, 1.5)  # the smoke scene's float64 floor
#: DEM values (scene keys, or ``dem.<key>`` of the shared block) and whether the DEM can run
#: them; the first key is the one a refusal names (others: a setting the config needs besides).
DEM_CASES = [
    ({"n_grains": 1}, False),
    ({"n_grains": 0}, False),
    ({"n_grains": 2, "boundary_width": 0.0, "fit.min_samples": 1}, True),
    ({"diameter_min": 0.0}, False),
    ({"diameter_min": -1.0}, False),
    ({"diameter_min": 2.0}, False),
    ({"diameter_min": 1e-200}, False),
    ({"diameter_max": 1e300}, False),
    ({"diameter_min": 1.5}, True),
    ({"pressure": 0.0}, False),
    ({"pressure": -1e-4}, False),
    ({"pressure": 0.1}, False),
    ({"pressure": 0.05}, True),
    ({"stress_ratio": 0.75}, False),
    ({"stress_ratio": 1.3}, False),
    ({"stress_ratio": 0.8, "theory.modes": ["separable"]}, True),
    ({"stress_ratio": 1.25, "theory.modes": ["separable"]}, True),
    ({"minimiser": "newton"}, False),
    ({"minimiser": "lbfgs", "stress_ratio": 1.1}, False),
    ({"minimiser": "lbfgs"}, True),
    ({"force_tolerance": 0.0}, False),
    ({"force_tolerance": 1.0}, False),
    ({"force_tolerance": 0.5 * _FLOOR}, False),
    ({"force_tolerance": 2 * _FLOOR}, True),
    ({"pressure_tolerance": 0.0}, False),
    ({"pressure_tolerance": 2.0}, False),
    ({"pressure_tolerance": 1e-300}, False),
    ({"pressure_tolerance": 2 * _FLOOR}, True),
    ({"dem.dt_max": 0.0}, False),
    ({"dem.dt_max": 0.6}, False),
    ({"dem.dt_max": 2.0 / math.sqrt(12.0)}, False),
    ({"dem.dt_max": 0.57}, True),
    ({"dem.max_steps": 0}, False),
    ({"dem.max_steps": 1}, True),
]


@pytest.mark.parametrize("values,runs", DEM_CASES)
def test_config_and_dem_refuse_the_same_dem_values(values, runs):
    # the config's validation and DemSpec.check (what pack() runs first) accept and refuse
    # the same values, with the same message but for the key: the config's names its path
    from edwards.dem.spec import DemSpec
    from edwards.pipeline.config import DEM_PARAMETERS, check_scene
    from edwards.pipeline.scene import dem_spec

    cfg = smoke_config(
        **{"pressure": 1e-3, **{k: v for k, v in values.items() if not k.startswith("dem.")}}
    )
    cfg["dem"].update({k[4:]: v for k, v in values.items() if k.startswith("dem.")})
    scene = cfg["scenes"]["smoke"]
    spec = DemSpec.from_mapping(dem_spec(scene, cfg["dem"]))
    if runs:
        check_scene("smoke", scene, cfg["dem"], memory_mb=math.inf)
        assert spec.check() is spec
        return
    with pytest.raises(ConfigError) as by_config:
        check_scene("smoke", scene, cfg["dem"], memory_mb=math.inf)
    with pytest.raises(ValueError) as by_dem:
        spec.check()
    first, value = next(iter(values.items()))
    key = first.removeprefix("dem.")
    path = first if first.startswith("dem.") else f"scenes.smoke.{first}"
    assert str(by_config.value).startswith(f"{path} = {value!r}")
    assert str(by_dem.value).startswith(f"{key} = {value!r}")
    unprefixed = str(by_config.value)
    for k, where in DEM_PARAMETERS.items():
        unprefixed = unprefixed.replace(
            f"{'dem' if where == 'dem' else 'scenes.smoke'}.{k} ", f"{k} "
        )
    assert unprefixed == str(by_dem.value)
