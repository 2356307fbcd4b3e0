"""The registry of theory modes (edwards.transport.modes): contents, refusals, the headline
rule, and that the solver, the config check, the figures, the report and the sensitivity
grid all decide through it."""

from __future__ import annotations

import copy
import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

import edwards.transport as tr
from edwards.report import claims, sections, markdown
from edwards.figures import plots
from edwards.pipeline.config import ConfigError, check_config
from edwards.studies.sensitivity import grid
from edwards.transport import modes
from edwards.transport.modes import Mode
from helpers import load_config


def test_registry_holds_the_modes_in_order_with_one_paper_mode():
    assert tuple(modes.MODES) == (
        "full",
        "separable",
        "separable_geometric",
        "flat",
        "separable_by_z",
        "full_by_z",
        "dem_p_by_z",
        "fne",
    )
    assert modes.names(populations="network") == ("fne",)  # edwards.fne, no solve
    assert "fne" not in modes.transport_names() and len(modes.transport_names()) == 7
    assert [m for m, v in modes.MODES.items() if v.paper] == ["separable"]
    assert modes.names(diagnostic=True) == ("flat", "dem_p_by_z")
    assert modes.names(populations="z4", diagnostic=False) == (
        "full",
        "separable",
        "separable_geometric",
    )
    assert modes.names(populations="mixture") == ("separable_by_z", "full_by_z", "dem_p_by_z")
    assert modes.names(listable=False) == ("flat",)
    for name, m in modes.MODES.items():
        assert m.name == name and m.closure in modes.CLOSURES
    # the package's tuples are the registry's names (nothing else keeps a list)
    assert tr.MODES == modes.names(populations="z4", diagnostic=False)
    assert tr.DIAGNOSTIC_MODES == modes.names(populations="z4", diagnostic=True)
    # the one by-Z predicate
    assert tuple(m for m in modes.MODES if modes.by_z(m)) == modes.names(populations="mixture")
    with pytest.raises(ValueError, match="'both'"):
        modes.by_z("both")


def test_unknown_mode_is_refused_with_the_choices_named():
    with pytest.raises(ValueError) as exc:
        modes.get("both")
    for name in modes.MODES:
        assert repr(name) in str(exc.value)
    assert "'both'" in str(exc.value)
    with pytest.raises(ValueError, match="populations"):
        modes.names(populations="z5")
    # the solver refuses it the same way, before any work
    theta = tr.synthetic_fabric(50, 60.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="'separable_geometric'"):
        tr.solve(theta, mode="both", n_loads=4)


def test_register_refuses_duplicates_a_second_paper_mode_and_bad_fields():
    with pytest.raises(ValueError, match="already registered"):
        modes.register(Mode("full", "x", "-", "full"))
    with pytest.raises(ValueError, match="paper's mode is already 'separable'"):
        modes.register(Mode("other_paper", "x", "-", "separable", paper=True))
    assert "other_paper" not in modes.MODES
    # a theory stem <loading>_<mode> splits one way: no name ends with "_<another mode>"
    for clash in ("iso_full", "by_z"):  # ends with _full; separable_by_z ends with _by_z
        with pytest.raises(ValueError, match="_<another mode>"):
            modes.register(Mode(clash, "x", "-", "full"))
        assert clash not in modes.MODES
    with pytest.raises(ValueError, match="closure"):
        Mode("x", "x", "-", "arithmetic")
    with pytest.raises(ValueError, match="populations"):
        Mode("x", "x", "-", "full", populations="z3")
    with pytest.raises(ValueError, match="diagnostic"):
        Mode("x", "x", "-", "separable", paper=True, diagnostic=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        modes.MODES["full"].label = "changed"


def test_a_registered_mode_is_a_choice_everywhere_until_removed():
    new = modes.register(Mode("toy_mixture", "theory (toy)", "-", "full", populations="mixture"))
    try:
        assert modes.get("toy_mixture") is new
        assert modes.names(populations="mixture")[-1] == "toy_mixture"
        assert "toy_mixture" in modes.names(diagnostic=False)
        assert "toy_mixture" not in modes.names(populations="z4")
        assert modes.headline(["toy_mixture", "full"]) == "toy_mixture"
        assert modes.headline(["toy_mixture", "separable"]) == "separable"
        cfg = load_config()
        cfg["scenes"]["smoke"]["theory"]["modes"] = ["toy_mixture"]
        check_config(cfg, ratios=False)  # accepted by the config check
        # the sensitivity grid varies Z = 4 fabrics: a mixture mode is not one of its closures
        _, closures = grid(dict(_sensitivity_defaults(), closures=None))
        assert closures == ["full", "separable", "separable_geometric"]
    finally:
        del modes.MODES["toy_mixture"]
    assert "toy_mixture" not in modes.names()


def test_headline_rule_is_the_papers_mode_if_listed_else_the_first():
    assert modes.headline(["full", "separable"]) == "separable"
    assert modes.headline(["separable_geometric", "full"]) == "separable_geometric"
    assert modes.headline(("full",)) == "full"
    assert modes.headline(["unregistered", "full"]) == "unregistered"
    assert modes.headline([]) is None
    assert claims.PAPER_MODE == "separable"


def test_config_refuses_an_unknown_or_unlistable_mode_naming_the_key():
    for bad in ("both", "flat"):
        cfg = load_config()
        cfg["scenes"]["smoke"]["theory"]["modes"] = ["separable", bad]
        with pytest.raises(ConfigError) as exc:
            check_config(copy.deepcopy(cfg), ratios=False)
        msg = str(exc.value)
        assert "scenes.smoke.theory.modes" in msg and repr(bad) in msg
        assert "'full'" in msg and "'separable_geometric'" in msg


def test_figures_take_style_label_and_order_from_the_registry():
    th = {m: SimpleNamespace(name=m) for m in ("full", "separable_geometric", "separable")}
    # the headline (paper's) mode first, then registry order
    assert [c for c, _ in plots._theory_curves(th)] == [
        "theory separable",
        "theory full",
        "theory separable_geometric",
    ]
    assert [c for c, _ in plots._theory_curves({"full": 1, "flat": 2})] == [
        "theory full",
        "theory flat",
    ]
    import pandas as pd
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    df = pd.concat(
        [
            pd.DataFrame(
                {
                    "panel": "P_f",
                    "curve": f"theory {m}",
                    "x": [1.0, 2.0],
                    "y": [1.0, 0.5],
                    "yerr": np.nan,
                    "offset": 0.0,
                }
            )
            for m in modes.MODES
        ]
    )
    plots._theory_lines(ax, df, "P_f", "k")
    got = {ln.get_label(): ln.get_linestyle() for ln in ax.get_lines()}
    assert set(got) == {m.label for m in modes.MODES.values()}
    assert got[modes.get("separable").label] == "--" and got[modes.get("full").label] == ":"


def test_report_names_modes_by_their_label_and_picks_the_headline():
    assert markdown.mode_name("separable") == modes.get("separable").label
    assert markdown.mode_name("unregistered") == "unregistered"
    assert sections.mode_name is markdown.mode_name


def _sensitivity_defaults():
    from snakemake.utils import validate

    from helpers import SCHEMA

    cfg = {"scene": "x", "scenes": {"x": {"n_grains": 600, "seeds": [1]}}}
    validate(cfg, SCHEMA)
    return cfg["sensitivity"]


def test_sensitivity_closures_come_from_the_registry():
    fabrics, closures = grid(dict(_sensitivity_defaults(), closures=None))
    assert closures == list(modes.names(diagnostic=False, populations="z4"))
    with pytest.raises(ValueError, match="'flat'"):
        grid(dict(_sensitivity_defaults(), closures=["flat"]))


def test_a_mode_on_an_existing_closure_is_solved_as_that_closure(monkeypatch, tmp_path):
    """Adding a theory mode on an existing closure touches the registry, the config and a
    test only: a mode registered (in a temporary registry) under a new name on the separable
    closure is accepted by the config, classified by the one by-Z predicate, gets its stems,
    paths and jobs, and gives the separable solution to the bit (keeping its own name)."""
    import numpy as np

    from edwards import transport as tr
    from edwards.base import paths
    from edwards.formats import h5io
    from edwards.pipeline import jobs
    from edwards.pipeline.scene import Scene
    from edwards.transport import io as theory_io
    from edwards.transport import modes as M

    monkeypatch.setattr(M, "MODES", dict(M.MODES))  # a temporary registry
    M.register(M.Mode("separable_alias", "an alias (test)", "--", "separable"))
    M.register(
        M.Mode(
            "separable_alias_mix", "an alias by Z (test)", "-.", "separable", populations="mixture"
        )
    )
    # the one by-Z predicate, and the file kind read from the mode a file records
    assert not M.by_z("separable_alias") and M.by_z("separable_alias_mix")
    for mode, by_z in (("separable_alias", False), ("separable_alias_mix", True)):
        with h5io.create_file(tmp_path / f"isotropic_{mode}.h5") as h5:
            h5.attrs["mode"] = mode
        assert theory_io.records_by_z(mode) is by_z
        with pytest.raises(tr.TheoryFormatError) as err:  # the reader takes the mode's layout
            tr.read_theory(tmp_path / f"isotropic_{mode}.h5")
        assert ("not 'mixture'" in str(err.value)) is by_z, err.value
    # the config accepts it (one line of theory.modes) and the scene's decisions follow
    cfg = load_config()
    cfg["scenes"]["smoke"]["theory"]["modes"] = ["separable_alias", "full"]
    check_config(copy.deepcopy(cfg), ratios=False)
    sc = Scene.from_config(cfg, "smoke")
    assert sc.headline_mode == "separable_alias"  # not the paper's: the first listed
    # its stem, file and job, parsed back the one way
    stem = paths.theory_stem("isotropic", "separable_alias")
    assert stem == "isotropic_separable_alias"
    assert paths.split_theory_stem(stem, M.names()) == ("isotropic", "separable_alias")
    assert paths.split_theory_stem("iso_separable_alias_mix", M.names()) == (
        "iso",
        "separable_alias_mix",
    )
    assert (
        paths.path("theory", scene="smoke", loading="isotropic", mode="separable_alias")
        == "results/smoke/theory/isotropic_separable_alias.h5"
    )
    got = jobs.scene_jobs("smoke", cfg["scenes"], ["isotropic"])
    assert [j for j in got if j[1] == "theory"] == [
        ("smoke", "theory", "isotropic_separable_alias"),
        ("smoke", "theory", "isotropic_full"),
    ]
    theta = tr.synthetic_fabric(400, 60.0, tr.stream_rng(0, "fabric"))
    kw = dict(n_loads=16, max_iterations=60, grids={"pool_angles": True})
    ref = tr.solve(theta, 1.0, mode="separable", **kw)
    alias = tr.solve(theta, 1.0, mode="separable_alias", **kw)
    full = tr.solve(theta, 1.0, mode="full", **kw)
    assert alias.mode == "separable_alias" and alias.iterations == ref.iterations
    np.testing.assert_array_equal(alias.P_f, ref.P_f)
    np.testing.assert_array_equal(alias.P_t, ref.P_t)
    assert alias.beta == ref.beta
    assert not np.array_equal(alias.P_t, full.P_t)  # not solved as `full`
