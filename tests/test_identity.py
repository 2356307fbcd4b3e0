"""Every file is the one its path stands for (edwards.pipeline.lineage.check_identity): for
each kind (packings, per-seed tables, ensemble tables, DEM fits, theory files) a file copied
over another of the same kind is refused by its consumers' checks and by open_results, the
message naming both files; a theory file's loading is checked for the config's ratio and
the ratio's source."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import edwards
from edwards.pipeline import lineage as pv

from helpers import LINEAGE_DEM as DEM, LINEAGE_SCENE as SCENE

LOADINGS = {
    "isotropic": {"ratio": 1.0},
    "compressed_x": {"ratio": 1.5},
    "measured": {"ratio": "from_tables"},
}
THEORY = {"fabric": "synthetic", "n_loads": 8}


def _scene_dir(tmp_path, scene="s"):
    return tmp_path / "results" / scene


def _packing(tmp_path, seed, scene="s"):
    from edwards.formats.packing import write_packing
    from helpers import make_packing

    p = make_packing(seed=seed)
    p.attrs["parameters"] = json.dumps(
        {"scene": scene, "seed": seed, **pv.packing_parameters(SCENE, DEM)}
    )
    path = _scene_dir(tmp_path, scene) / "packings" / f"seed{seed}.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_packing(path, p)
    return path


def _tables(tmp_path, name, seeds, scene="s"):
    from edwards.formats.tables import write_tables
    from edwards.tables.loads import packing_tables
    from helpers import make_packing

    g, c = packing_tables(make_packing(), 0.5)
    path = _scene_dir(tmp_path, scene) / "tables" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    write_tables(
        path,
        g,
        c,
        scene=scene,
        seeds=list(seeds),
        sources=[],
        boundary_width=4.0,
        made_from=pv.tables_made_from(pv.packing_parameters(SCENE, DEM), 4.0),
    )
    return path


@pytest.fixture(scope="module")
def solved():
    from edwards import transport

    return transport.solve(
        transport.synthetic_fabric(100, 60.0, np.random.default_rng(0)), n_loads=8, max_iterations=2
    )


def _theory(tmp_path, result, loading, ratio, scene="s", source=None):
    from edwards import transport

    path = _scene_dir(tmp_path, scene) / "theory" / f"{loading}_{result.mode}.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    transport.write_theory(
        result,
        path,
        extra_params={
            "scene": scene,
            "theory": THEORY,
            "loading": {"name": loading, "ratio": ratio, **(source or {})},
        },
    )
    return path


def _refused(check, copied, over):
    """``check()`` refuses ``over`` (a copy of ``copied``), naming both files."""
    with pytest.raises(pv.ProvenanceError) as err:
        check()
    msg = str(err.value)
    assert str(over) in msg, msg
    assert copied.relative_to(copied.parents[3]).as_posix() in msg, msg
    assert "copied or renamed over it" in msg
    return msg


def test_a_packing_copied_over_another_seed_is_refused(tmp_path):
    one, two = _packing(tmp_path, 1), _packing(tmp_path, 2)
    pv.check_packing(two, pv.packing_parameters(SCENE, DEM))
    shutil.copyfile(one, two)
    msg = _refused(lambda: pv.check_packing(two, pv.packing_parameters(SCENE, DEM)), one, two)
    assert "seed 1" in msg
    res = edwards.open_results(_scene_dir(tmp_path))
    assert res.packing(1).n_grains == 400
    _refused(lambda: res.packing(2), one, two)


def test_per_seed_tables_copied_over_another_seed_are_refused(tmp_path):
    one, two = _tables(tmp_path, "seed1.h5", [1]), _tables(tmp_path, "seed2.h5", [2])
    made = {"made_from": pv.tables_made_from(pv.packing_parameters(SCENE, DEM), 4.0)}
    pv.check_tables(two, made, kind="tables")
    shutil.copyfile(one, two)
    _refused(lambda: pv.check_tables(two, made, kind="tables"), one, two)


def test_ensemble_tables_of_another_scene_are_refused(tmp_path):
    mine = _tables(tmp_path, "ensemble.h5", [1, 2], scene="s")
    other = _tables(tmp_path, "ensemble.h5", [1, 2], scene="other")
    exp = pv.tables_expectation(SCENE, DEM)
    pv.check_inputs({"ensemble": mine}, exp | {"tables": exp})
    shutil.copyfile(other, mine)
    _refused(lambda: pv.check_tables(mine, exp), other, mine)
    res = edwards.open_results(_scene_dir(tmp_path, "other"))
    assert len(res.grains) > 0
    assert res.grains.attrs["units"]["x"] == "length"
    assert "Cartesian load" in res.grains.attrs["description"]["w_x"]
    assert res.contacts.attrs["units"]["angle"] == "rad"
    _refused(lambda: edwards.open_results(_scene_dir(tmp_path, "s")).grains, other, mine)


def test_dem_fits_of_another_scene_are_refused(tmp_path):
    from conftest import dem_fits_of
    from edwards.formats.fits_json import write_dem_fits

    exp = pv.tables_expectation(SCENE, DEM)
    fits = dem_fits_of(made_from=exp, scene="other")
    other = _scene_dir(tmp_path, "other") / "tables" / "dem_fits.json"
    mine = _scene_dir(tmp_path, "s") / "tables" / "dem_fits.json"
    for p in (other, mine):
        p.parent.mkdir(parents=True, exist_ok=True)
    from edwards.formats.fits_json import as_json

    write_dem_fits(other, as_json(fits.raw))
    pv.check_fits(other, fits, exp)
    shutil.copyfile(other, mine)
    _refused(lambda: pv.check_fits(mine, fits, exp), other, mine)
    assert edwards.open_results(_scene_dir(tmp_path, "other")).fits.raw["scene"] == "other"
    _refused(lambda: edwards.open_results(_scene_dir(tmp_path, "s")).fits, other, mine)


def test_the_isotropic_theory_copied_over_a_compressed_loading_is_refused(tmp_path, solved):
    """The probe of issue 35: `cp theory/isotropic_separable.h5
    theory/compressed_x_separable.h5` was accepted by the report and by open_results."""
    expect = {
        "tables": pv.tables_expectation(SCENE, DEM),
        "theory": THEORY,
        "loadings": pv.loading_expectation(LOADINGS),
    }
    iso = _theory(tmp_path, solved, "isotropic", 1.0)
    comp = _theory(tmp_path, solved, "compressed_x", 1.5)
    pv.check_inputs({"theory": [iso, comp]}, expect)
    shutil.copyfile(iso, comp)
    msg = _refused(lambda: pv.check_inputs({"theory": [iso, comp]}, expect), iso, comp)
    assert "loading 'isotropic'" in msg
    res = edwards.open_results(_scene_dir(tmp_path))
    assert res.theory("isotropic", solved.mode).mode == solved.mode
    _refused(lambda: res.theory("compressed_x", solved.mode), iso, comp)


def test_a_theory_file_whose_ratio_is_not_the_configs_is_refused(tmp_path, solved):
    """A file that names its loading rightly but was solved at another ratio, or with the
    ratio of the config where the config measures it on the tables (and the reverse)."""
    exp = pv.loading_expectation(LOADINGS)
    comp = _theory(tmp_path, solved, "compressed_x", 1.25)
    with pytest.raises(
        pv.ProvenanceError,
        match=r"compressed_x_\w+\.h5: loading "
        r"'compressed_x' solved with ratio 1\.25 "
        r"\(of the config\), but this run expects "
        r"ratio 1\.5",
    ):
        pv.check_theory_file(comp, exp)
    measured = _theory(tmp_path, solved, "measured", 1.3)
    with pytest.raises(pv.ProvenanceError, match="measures its ratio on the tables"):
        pv.check_theory_file(measured, exp)
    _theory(tmp_path, solved, "measured", 1.3, source={"ratio_source": "tables"})
    pv.check_theory_file(measured, exp)
    iso = _theory(tmp_path, solved, "isotropic", 1.0, source={"ratio_source": "tables"})
    with pytest.raises(pv.ProvenanceError, match=r"ratio 1\.0 \(measured on the tables\)"):
        pv.check_theory_file(iso, exp)
    with pytest.raises(pv.ProvenanceError, match="which this run does not list"):
        pv.check_theory_file(iso, pv.loading_expectation({"compressed_x": {"ratio": 1.5}}))


def test_a_file_that_does_not_record_which_it_is_is_refused(tmp_path):
    with pytest.raises(pv.ProvenanceError, match=r"seed2\.h5: does not record its seed"):
        pv.check_identity(tmp_path / "results/s/packings/seed2.h5", "packing", {"scene": "s"})
    pv.check_identity("results/s/packings/seed2.h5", "packing", {"scene": "s", "seed": 2})
    pv.check_identity(
        "elsewhere/s2/theory/a_full.h5",
        "theory",
        {"scene": "s", "loading": "a", "mode": "full"},
        within_scene=True,
    )
    with pytest.raises(pv.ProvenanceError, match="not the one its path stands for"):
        pv.check_identity(
            "results/s/theory/a_full.h5",
            "theory",
            {"scene": "s", "loading": "a", "mode": "separable"},
        )
