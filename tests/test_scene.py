"""The Scene value (edwards.pipeline.scene): one anisotropy predicate and tolerance, the
stress-ratio default, the figure loading, the headline mode and the DEM spec, decided once from the
validated config."""

from __future__ import annotations

import copy
import dataclasses
import inspect

import pytest
import yaml

from edwards import dem
from edwards.pipeline import scene as S
from edwards.pipeline.config import DEM_KEYS, DEM_PARAMETERS, STRESS_RATIO_DEFAULT
from helpers import SCHEMA, load_config


def test_anisotropy_predicate_at_the_tolerance_edge():
    tol = S.ISOTROPIC_RTOL
    assert not S.is_anisotropic() and not S.is_anisotropic(None, None)
    assert not S.is_anisotropic(1.0, 1)
    assert not S.is_anisotropic(1.0 + 0.5 * tol) and not S.is_anisotropic(1.0 - 0.5 * tol)
    assert S.is_anisotropic(1.0 + 2 * tol) and S.is_anisotropic(1.0 - 2 * tol)
    assert S.is_anisotropic(None, 1.0, 1.1)  # any of the ratios
    assert S.is_anisotropic(float("inf"))
    # every composition uses it: the figures' (theories + scene) and the report's
    from types import SimpleNamespace

    from edwards.figures.specs import _anisotropic

    edge = SimpleNamespace(ratio_target=1.0 + 0.5 * tol)
    assert not _anisotropic({"theories": {"separable": edge}}, {"stress_ratio": 1.0})
    assert _anisotropic({"theories": {"separable": edge}}, {"stress_ratio": 1 + 2 * tol})
    assert not S.anisotropic_loading([1.0 + 0.5 * tol], None, [None])
    assert S.anisotropic_loading([1.0], 1.0, [1.0 + 2 * tol])
    # and every stage before them, from one home (edwards.base.isotropy): the DEM's cell, the
    # transport equation's stopping rule, the configuration's refusal of the theory by Z
    from edwards.base import isotropy
    from edwards.dem.cell import Barostat
    from edwards.pipeline.config import ConfigError, _check_mixture_modes
    from edwards.transport import solver

    assert S.is_anisotropic is isotropy.is_anisotropic
    assert S.ISOTROPIC_RTOL is isotropy.ISOTROPIC_RTOL
    assert not Barostat.from_stress_ratio(1e-3, 1.0 + 0.5 * tol).aspect_free
    assert Barostat.from_stress_ratio(1e-3, 1.0 + 2 * tol).aspect_free
    assert solver._l1_stop(None, 1.0 + 0.5 * tol, 1e-4) == 1e-4  # isotropic: no floor
    th = {"modes": ["separable_by_z"], "fabric": "packings"}
    _check_mixture_modes(str, {"stress_ratio": 1.0 + 0.5 * tol}, th)
    with pytest.raises(ConfigError, match="isotropic loadings only"):
        _check_mixture_modes(str, {"stress_ratio": 1.0 + 2 * tol}, th)
    # the L-BFGS slow phase: isotropic only, in the config and in the DEM's own check
    from edwards.pipeline.config import check_scene
    from edwards.dem.spec import DemSpec

    cfg = load_config()
    smoke = copy.deepcopy(cfg["scenes"]["smoke"])
    check_scene(
        "smoke", {**smoke, "minimiser": "lbfgs", "stress_ratio": 1.0 + 0.5 * tol}, cfg["dem"]
    )
    with pytest.raises(ConfigError, match="lbfgs"):
        check_scene(
            "smoke", {**smoke, "minimiser": "lbfgs", "stress_ratio": 1.0 + 2 * tol}, cfg["dem"]
        )
    spec = S.Scene.from_config(load_config(), "smoke").dem
    DemSpec(**{**spec, "minimiser": "lbfgs", "stress_ratio": 1.0 + 0.5 * tol}).check()
    with pytest.raises(ValueError, match="lbfgs"):
        DemSpec(**{**spec, "minimiser": "lbfgs", "stress_ratio": 1.0 + 2 * tol}).check()


def test_stress_ratio_default_is_isotropic_and_the_schemas():
    assert STRESS_RATIO_DEFAULT == 1.0 and S.STRESS_RATIO_DEFAULT == STRESS_RATIO_DEFAULT
    with open(SCHEMA) as fh:
        schema = yaml.safe_load(fh)
    assert schema["$defs"]["scene"]["properties"]["stress_ratio"]["default"] == STRESS_RATIO_DEFAULT
    assert (
        S.stress_ratio({}) == STRESS_RATIO_DEFAULT and S.stress_ratio({"stress_ratio": 1.1}) == 1.1
    )
    # the DEM's own default is the same constant
    assert inspect.signature(dem.pack).parameters["stress_ratio"].default is STRESS_RATIO_DEFAULT


def test_figure_loading_prefers_isotropic():
    assert S.figure_loading(["compressed_x", "isotropic"]) == "isotropic"
    assert S.figure_loading(("compressed_x", "dem")) == "compressed_x"
    with pytest.raises(ValueError, match="no loading"):
        S.figure_loading([])


def test_scenes_of_the_shipped_config():
    cfg = load_config()
    paper, smoke, biax = (S.Scene.from_config(cfg, n) for n in ("paper", "smoke", "biaxial"))
    assert paper.seeds == tuple(range(1, 9)) and paper.loadings == ("isotropic",)
    assert paper.modes == ("separable", "full", "separable_by_z", "full_by_z", "dem_p_by_z", "fne")
    assert paper.headline_mode == "separable"
    assert not paper.anisotropic and paper.stress_ratio == 1.0
    assert smoke.figure_loading == "isotropic" and not smoke.anisotropic  # compressed_x too
    assert biax.anisotropic and biax.stress_ratio == 1.1 and biax.figure_loading == "dem"
    # every DEM parameter but the ladder, left out at its default (the pack params unchanged)
    keys = [k for k in DEM_KEYS if k != "ladder"]
    assert paper.dem == {**{k: cfg["scenes"]["paper"][k] for k in keys}, **cfg["dem"]}
    assert list(paper.dem) == [k for k in DEM_PARAMETERS if k != "ladder"]
    with pytest.raises(ValueError, match="'nope' does not exist"):
        S.Scene.from_config(cfg, "nope")


def test_configuration_anisotropy_before_any_data():
    """The figure loading's configured ratio (not the scene's other loadings) or the DEM's
    stress ratio; ``from_tables`` may be anisotropic (known only from the tables)."""
    base = load_config()

    def scene(loadings, **keys):
        cfg = copy.deepcopy(base)
        cfg["scenes"]["smoke"].update(loadings=loadings, **keys)
        return S.Scene.from_config(cfg, "smoke")

    assert not scene(["compressed_x", "isotropic"]).anisotropic
    assert scene(["compressed_x"]).anisotropic
    assert scene(["dem"]).anisotropic
    assert scene(["isotropic"], stress_ratio=1.1).anisotropic
    assert not scene(["isotropic"], stress_ratio=1.0 + 0.5 * S.ISOTROPIC_RTOL).anisotropic
    assert (
        scene(
            ["isotropic"],
            theory={**base["scenes"]["smoke"]["theory"], "modes": ["full", "separable"]},
        ).headline_mode
        == "separable"
    )
    assert (
        scene(
            ["isotropic"], theory={**base["scenes"]["smoke"]["theory"], "modes": ["full"]}
        ).headline_mode
        == "full"
    )
    with pytest.raises(ValueError, match="scenes.smoke.loadings: loading 'x'"):
        scene(["x"])
    with pytest.raises(ValueError, match="scenes.smoke.theory.modes: mode = 'both'"):
        scene(["isotropic"], theory={**base["scenes"]["smoke"]["theory"], "modes": ["both"]})


def test_dem_keys_are_the_schemas_and_the_dem_pack_keywords():
    with open(SCHEMA) as fh:
        schema = yaml.safe_load(fh)
    scene_keys = set(schema["$defs"]["scene"]["properties"])
    dem_keys = set(schema["properties"]["dem"]["properties"])
    assert {k for k, w in DEM_PARAMETERS.items() if w == "scene"} <= scene_keys
    assert {k for k, w in DEM_PARAMETERS.items() if w == "dem"} == dem_keys
    assert set(DEM_PARAMETERS.values()) == {"scene", "dem"}
    assert DEM_KEYS == tuple(k for k, w in DEM_PARAMETERS.items() if w == "scene")
    # every physical keyword of the DEM is a config key (seed and run switches aside)
    switches = {"seed", "newton", "polish_tolerance", "progress", "progress_seconds", "certify"}
    assert set(inspect.signature(dem.pack).parameters) - switches == set(DEM_PARAMETERS)
    # the DEM's spec value has exactly these fields, in the order a packing records them
    assert [f.name for f in dataclasses.fields(dem.DemSpec)] == list(DEM_PARAMETERS)
    spec = dem.DemSpec.from_mapping(S.Scene.from_config(load_config(), "biaxial").dem)
    assert spec.stress_ratio == 1.1 and spec.barostat().aspect_free
    with pytest.raises(ValueError, match=r"\['n_seeds'\] are not DEM parameters"):
        dem.DemSpec.from_mapping({**spec.as_dict(), "n_seeds": 3})


def test_dem_spec_names_a_missing_key():
    cfg = load_config()
    sc = dict(cfg["scenes"]["smoke"])
    assert S.dem_spec(sc, cfg["dem"])["stress_ratio"] == 1.0
    del sc["pressure"]
    with pytest.raises(KeyError, match="'pressure'"):
        S.dem_spec(sc, cfg["dem"])
    with pytest.raises(KeyError, match="'max_steps'"):
        S.dem_spec(cfg["scenes"]["smoke"], {"dt_max": 0.5})


def test_one_anisotropy_decision_for_the_scene_the_figures_and_the_report():
    """Scene.anisotropic, the figures and the report decide with one function,
    S.anisotropic_loading; a ratio known only from the tables counts as anisotropic."""
    from edwards.figures import specs
    from edwards.report import build, sections
    from edwards.transport.anisotropy import FROM_TABLES

    assert not S.anisotropic_loading() and not S.anisotropic_loading([1.0, 1], 1.0, [None, 1.0])
    assert S.anisotropic_loading([FROM_TABLES]) and S.anisotropic_loading([1.0], None, [0.8])
    assert S.anisotropic_loading([], 1.2) and S.anisotropic_loading([1.3], 1.0)
    assert specs.anisotropic_loading is S.anisotropic_loading
    assert build.anisotropic_loading is S.anisotropic_loading
    assert not hasattr(sections, "anisotropic")  # no copy of the rule
    cfg = load_config()
    cfg["loadings"]["measured"] = {"ratio": FROM_TABLES}
    for loadings, aniso in (
        (["isotropic"], False),
        (["measured"], True),
        (["measured", "isotropic"], False),
    ):  # the figure loading decides
        cfg["scenes"]["smoke"]["loadings"] = loadings
        assert S.Scene.from_config(cfg, "smoke").anisotropic is aniso, loadings


def test_ladder_is_a_dem_key_left_out_of_the_spec_at_its_default():
    """The pressure ladder (scene key ``ladder``): absent from ``Scene.dem`` and the packing
    record at the default (the ``pack`` params and the recorded parameters of every scene made
    before the key), carried as a list of floats otherwise; a bad ladder refused by the schema
    and by the DEM's check, naming it."""
    from snakemake.utils import validate
    from snakemake_interface_common.exceptions import WorkflowError

    from edwards.pipeline import lineage
    from edwards.pipeline.config import ConfigError, check_config, check_scene

    cfg = load_config()
    with open(SCHEMA) as fh:
        schema = yaml.safe_load(fh)
    assert schema["$defs"]["scene"]["properties"]["ladder"]["default"] == list(dem.LADDER)
    for name, sc in cfg["scenes"].items():
        assert sc["ladder"] == list(dem.LADDER)  # the schema's default
        spec = S.Scene.from_config(cfg, name).dem
        assert "ladder" not in spec, name
        assert "ladder" not in lineage.packing_parameters(sc, cfg["dem"]), name
        assert dem.DemSpec.from_mapping(spec).ladder == dem.LADDER
    # the default written out (as a tuple, or with other spellings) is the default
    assert "ladder" not in S.dem_spec(
        {**cfg["scenes"]["smoke"], "ladder": (1e-2, 0.001)}, cfg["dem"]
    )
    assert "ladder" not in lineage.packing_record(dem.DemSpec(100, 1.0, 1.5, 1e-4).as_dict())
    for ladder, held in (([0.01], [0.01]), ([], []), ([3e-2, 1], [0.03, 1.0])):
        cfg = load_config()
        cfg["scenes"]["smoke"]["ladder"] = ladder
        spec = S.Scene.from_config(cfg, "smoke").dem
        assert spec["ladder"] == held and list(spec)[-1] == "ladder"
        assert lineage.packing_record(spec)["ladder"] == held
        assert lineage.packing_parameters(cfg["scenes"]["smoke"], cfg["dem"])["ladder"] == held
        assert lineage.packing_record(dem.DemSpec.from_mapping(spec).as_dict())["ladder"] == held
        assert dem.DemSpec.from_mapping(spec).ladder == tuple(held)
    cfg = load_config()
    cfg["scenes"]["smoke"]["ladder"] = [0.01]
    check_config(cfg)
    smoke = copy.deepcopy(cfg["scenes"]["smoke"])
    for bad, match in (
        ([-1], r"scenes\.smoke\.ladder = \[-1\.0\]: rung -1\.0"),
        (["a"], r"scenes\.smoke\.ladder = \['a'\]: rung 'a'"),
        ([0.2], r"scenes\.smoke\.ladder = \[0\.2\]: rung 0\.2 exceeds"),
        (0.01, r"scenes\.smoke\.ladder = 0\.01: must be a list"),
    ):
        with pytest.raises(ConfigError, match=match):
            check_scene("smoke", {**smoke, "ladder": bad}, cfg["dem"])
    for bad in ([-1], ["a"], [0], 0.01):
        one = {"scene": "smoke", "scenes": {"smoke": {**copy.deepcopy(smoke), "ladder": bad}}}
        with pytest.raises(WorkflowError, match=r"\['ladder'\]"):
            validate(one, SCHEMA)
