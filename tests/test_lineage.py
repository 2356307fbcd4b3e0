"""Recorded parameters checked between stages (edwards.pipeline.lineage), in-process."""

from __future__ import annotations

import json

import pytest

from edwards.pipeline import lineage as pv
from edwards.formats.tables import write_tables
from helpers import make_packing
from edwards.tables.loads import packing_tables
from helpers import LINEAGE_DEM as DEM, LINEAGE_SCENE as SCENE

LOADINGS = {"isotropic": {"ratio": 1.0}}
#: What a theory file of scene "s" at the isotropic loading records of itself.
IDENTITY = {"scene": "s", "loading": {"name": "isotropic", "ratio": 1.0}}


def _theory_path(tmp_path, res):
    path = tmp_path / "results" / "s" / "theory" / f"isotropic_{res.mode}.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def test_packing_parameters_are_the_dem_keys_and_stress_ratio_only_when_biaxial():
    iso = pv.packing_parameters(SCENE, DEM)
    assert iso == {
        "n_grains": 600,
        "diameter_min": 1.0,
        "diameter_max": 1.5,
        "pressure": 1e-3,
        "force_tolerance": 1e-9,
        "pressure_tolerance": 1e-6,
        "dt_max": 0.5,
        "max_steps": 3_000_000,
    }
    assert pv.packing_parameters({**SCENE, "stress_ratio": 1.1}, DEM)["stress_ratio"] == 1.1


@pytest.mark.parametrize(
    "edit,match",
    [
        ({"n_grains": 400}, "made with n_grains = 400, but this run expects 600"),
        ({"pressure": 1e-4}, "made with pressure = 0.0001, but this run expects 0.001"),
        ({"dt_max": 0.4}, "made with dt_max = 0.4"),
    ],
)
def test_a_differing_recorded_key_is_named(edit, match):
    made = {**pv.packing_parameters(SCENE, DEM), **edit}
    with pytest.raises(pv.ProvenanceError, match=rf"p\.h5: {match}.*another config"):
        pv.check_parameters("p.h5", made, pv.packing_parameters(SCENE, DEM))
    pv.check_parameters(
        "p.h5", pv.packing_parameters(SCENE, DEM), pv.packing_parameters(SCENE, DEM)
    )


def test_a_key_that_was_not_recorded_is_a_mismatch():
    with pytest.raises(pv.ProvenanceError, match="stress_ratio = '<not recorded>'"):
        pv.check_parameters(
            "p.h5",
            pv.packing_parameters(SCENE, DEM),
            pv.packing_parameters({**SCENE, "stress_ratio": 1.1}, DEM),
        )


def _tables(tmp_path, made_from, seeds=(1, 2)):
    g, c = packing_tables(make_packing(), 0.5)
    path = tmp_path / "results" / "s" / "tables" / "ensemble.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_tables(
        path,
        g,
        c,
        scene="s",
        seeds=list(seeds),
        sources=[],
        boundary_width=4.0,
        made_from=made_from,
    )
    return path


def test_tables_are_checked_for_packings_width_and_seeds(tmp_path):
    exp = pv.tables_expectation(SCENE, DEM)
    good = exp["made_from"]
    assert good == {"packing": pv.packing_parameters(SCENE, DEM), "boundary_width": 4.0}
    pv.check_tables(_tables(tmp_path, good), exp)
    bad = json.loads(json.dumps(good))
    bad["packing"]["n_grains"] = 400
    with pytest.raises(pv.ProvenanceError, match=r"made with packing\.n_grains = 400"):
        pv.check_tables(_tables(tmp_path, bad), exp)
    with pytest.raises(pv.ProvenanceError, match=r"made with boundary_width = 3\.0"):
        pv.check_tables(_tables(tmp_path, {**good, "boundary_width": 3.0}), exp)
    with pytest.raises(pv.ProvenanceError, match=r"holds seeds \[1\], but this run expects"):
        pv.check_tables(_tables(tmp_path, good, seeds=[1]), exp)
    with pytest.raises(pv.ProvenanceError, match="attribute 'made_from' is missing"):
        pv.check_tables(_tables(tmp_path, None), exp)


def test_theory_fits_and_packings_are_checked(tmp_path):
    import numpy as np

    from edwards import transport
    from edwards.formats.packing import write_packing

    exp = pv.scene_expectation(
        {**SCENE, "theory": {"fabric": "packings", "n_loads": 8}}, DEM, LOADINGS
    )
    res = transport.solve(
        transport.synthetic_fabric(100, 60.0, np.random.default_rng(0)), n_loads=8, max_iterations=2
    )
    th = _theory_path(tmp_path, res)
    transport.write_theory(
        res, th, extra_params={"theory": exp["theory"], **IDENTITY}, made_from=exp["tables"]
    )
    pv.check_inputs({"theory": [th]}, exp)
    other = {**exp, "theory": {**exp["theory"], "n_loads": 16}}
    with pytest.raises(
        pv.ProvenanceError, match=r"isotropic_full\.h5: made with theory\.n_loads = 8"
    ):
        pv.check_inputs({"theory": [th]}, other)
    transport.write_theory(res, th, extra_params={"theory": exp["theory"], **IDENTITY})
    with pytest.raises(
        pv.ProvenanceError, match="isotropic_full.h5: attribute 'made_from' is missing"
    ):
        pv.check_inputs({"theory": th}, exp)
    from conftest import dem_fits_of

    fits = tmp_path / "results" / "s" / "tables" / "dem_fits.json"
    with pytest.raises(pv.ProvenanceError, match=r"dem_fits\.json: made with seeds = \[1\]"):
        pv.check_fits(
            fits, dem_fits_of(made_from={**exp["tables"], "seeds": [1]}, scene="s"), exp["tables"]
        )
    with pytest.raises(pv.ProvenanceError, match=r"dem_fits\.json: field 'made_from' is missing"):
        pv.check_fits(fits, dem_fits_of(scene="s"), exp["tables"])
    p = make_packing()
    p.attrs["parameters"] = json.dumps(
        {"scene": "s", "seed": 1, **pv.packing_parameters({**SCENE, "n_grains": 400}, DEM)}
    )
    pk = tmp_path / "results" / "s" / "packings" / "seed1.h5"
    pk.parent.mkdir(parents=True)
    write_packing(pk, p)
    with pytest.raises(pv.ProvenanceError, match=r"seed1\.h5: made with n_grains = 400"):
        pv.check_inputs({"packings": [pk]}, exp)


def test_the_tradeoff_study_checks_every_row_against_its_own_scene(tmp_path):
    """Each row of the tradeoff table is checked against its own scene: an ensemble of the
    600-grain base is accepted for the base row and refused, naming the file and the key,
    for a row whose scene expects 400 grains; a row without fits or ensemble (a theory
    knob) checks its theory only."""
    import numpy as np

    from edwards import transport

    small = {**SCENE, "n_grains": 400, "theory": {"fabric": "packings", "n_loads": 8}}
    base = {**SCENE, "theory": {"fabric": "packings", "n_loads": 8}}
    expect = {
        name: pv.expectation(pv.STUDY_INPUTS, sc, DEM, LOADINGS)
        for name, sc in (("base", base), ("tradeoff_n400", small))
    }
    ens = _tables(tmp_path, pv.tables_made_from(pv.packing_parameters(SCENE, DEM), 4.0))
    res = transport.solve(
        transport.synthetic_fabric(100, 60.0, np.random.default_rng(0)), n_loads=8, max_iterations=2
    )
    th = transport.write_theory(
        res,
        _theory_path(tmp_path, res),
        extra_params={"theory": base["theory"], **IDENTITY},
        made_from=expect["base"]["tables"],
    )
    rows = [
        {"scene": "base", "theory": str(th), "fits": None, "ensemble": str(ens)},
        {"scene": "base", "theory": str(th), "fits": None, "ensemble": None},
    ]
    pv.check_study(rows, expect)
    bad = [*rows, {"scene": "tradeoff_n400", "theory": None, "fits": None, "ensemble": str(ens)}]
    with pytest.raises(
        pv.ProvenanceError,
        match=r"ensemble\.h5: made with packing\.n_grains = 600, but this run "
        r"expects 400",
    ):
        pv.check_study(bad, expect)
    with pytest.raises(
        pv.ProvenanceError,
        match=r"isotropic_full\.h5: made with made_from\.packing\.n_grains = 600, "
        r"but this "
        r"run "
        r"expects 400",
    ):
        pv.check_study(
            [{"scene": "tradeoff_n400", "theory": str(th), "fits": None, "ensemble": None}], expect
        )
