"""Rule `theory` on the smoke scene, from a fixture ensemble.h5 (synthetic Z = 4 fabric)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import run_snakemake
from edwards import transport as tr
from edwards.formats.tables import write_tables
from helpers import smoke_made_from, write_fixture_ensemble

pytestmark = pytest.mark.slow


MODES = ("separable", "full")  # the smoke scene's theory.modes (schema default)


def test_rule_theory_smoke(workflow_dir):
    fab = write_fixture_ensemble(workflow_dir / "results/smoke/tables/ensemble.h5")
    # the reader keeps only the Z = 4 non-rattlers, sorted by (seed, grain): seed 1 (even) first
    np.testing.assert_allclose(
        tr.read_fabric(workflow_dir / "results/smoke/tables/ensemble.h5"),
        np.concatenate([fab[0::2], fab[1::2]]),
        atol=1e-12,
    )
    targets = [
        f"results/smoke/theory/{lo}_{m}.h5" for lo in ("isotropic", "compressed_x") for m in MODES
    ]
    # targets first: --config and --allowed-rules take several values
    run_snakemake(workflow_dir, *targets, "--allowed-rules", "theory", "--config", "scene=smoke")
    for (name, ratio), mode in (
        (x, m) for x in (("isotropic", 1.0), ("compressed_x", 1.5)) for m in MODES
    ):
        stem = f"{name}_{mode}"
        path = workflow_dir / f"results/smoke/theory/{stem}.h5"
        r = tr.read_theory(path)
        assert r.loading == name and r.ratio_target == ratio and r.mode == mode
        log = (workflow_dir / f"logs/smoke/theory/{stem}.log").read_text()
        assert f"converged={r.converged}" in log
        assert r.converged or "NOT CONVERGED" in log
        if name == "isotropic":
            assert r.converged and r.iterations < 60
        assert r.n_fabrics == 2000 and r.n_loads == 16
        assert "packings" in r.fabric_source and "2000 of 2500" in r.fabric_source
        assert r.ratio_achieved == pytest.approx(ratio, rel=1e-6 if ratio != 1 else 0.03)
        for P, e in (
            (r.P_f, r.f_edges),
            (r.P_fx, r.fx_edges),
            (r.P_s, r.s_edges),
            (r.P_t, r.t_edges),
        ):
            assert np.all(np.isfinite(P)) and np.all(P >= 0)
            mass = np.sum(P * np.diff(e))
            assert 0.99 < mass <= 1 + 1e-9
        assert np.sum(r.P_ftheta) * np.diff(r.f_edges)[0] * 4 * np.diff(r.phi_edges)[
            0
        ] == pytest.approx(np.sum(r.P_f * np.diff(r.f_edges)))
        assert set(r.beta) == set(tr.BETA_ESTIMATORS)
        assert set(r.sigma) == set(tr.SIGMA_ESTIMATORS) == {"mle", "lsq", "sd"}
        with h5py.File(path, "r") as h5:
            assert h5.attrs["format_version"] == tr.FORMAT_VERSION
            assert "git_commit" in h5.attrs and "versions" in h5.attrs
            for k in r.fit_status:
                assert h5["fits"].attrs[f"{k}_status"] == r.fit_status[k]
        assert r.params["theory"]["n_fabrics"] == 2000 and r.params["scene"] == "smoke"
        assert (workflow_dir / f"benchmarks/smoke/theory/{stem}.tsv").exists()
    iso = tr.read_theory(workflow_dir / "results/smoke/theory/isotropic_full.h5")
    assert 0.2 < iso.sigma["mle"] < 0.32 and iso.lambda_x == 0.0
    # no temporary files left beside the outputs
    assert sorted(p.name for p in (workflow_dir / "results/smoke/theory").iterdir()) == sorted(
        t.split("/")[-1] for t in targets
    )


def _validate(scene_theory):
    from snakemake.utils import validate

    cfg = {"scene": "x", "scenes": {"x": {"n_grains": 600, "seeds": [1], "theory": scene_theory}}}
    validate(cfg, schema=str(Path(__file__).parents[1] / "workflow/schemas/config.schema.yaml"))
    return cfg["scenes"]["x"]["theory"]


def test_schema_refuses_degenerate_theory_settings_before_any_job():
    from snakemake.exceptions import WorkflowError

    assert _validate({})["modes"] == ["separable", "full"]
    for bad in (
        {"n_fabrics": 1, "n_loads": 1},
        {"n_loads": 1},
        {"n_fabrics": 19},
        {"modes": []},
        {"modes": ["separable", "separable"]},
        {"mode": "full"},
    ):
        # (an unknown mode name is refused by edwards.pipeline.config against the registry:
        # tests/test_modes.py)
        with pytest.raises((WorkflowError, ValueError)):
            _validate(bad)
    assert _validate({"n_fabrics": tr.MIN_FABRICS, "n_loads": tr.MIN_LOADS})["n_loads"] == 4


def test_degenerate_solve_is_refused_not_reported_converged():
    """Today's main: n_fabrics 1, n_loads 1 reported converged=True with sigma = 1000 and
    beta = 10000 (the clamps). Now: refused with the offending value."""
    theta = tr.synthetic_fabric(1, 60.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="n_loads = 1"):
        tr.solve(theta, 1.0, n_loads=1)
    with pytest.raises(ValueError, match="1 fabric"):
        tr.solve(theta, 1.0, n_loads=tr.MIN_LOADS)


def test_rule_theory_takes_the_ratio_from_the_tables(workflow_dir):
    """A loading ``ratio: from_tables`` solves at the DEM's <w_x>/<w_y> (ratio of means over
    the interior non-rattlers, all Z; the rattlers' w_x = 5 must not count) and records it."""
    write_fixture_ensemble(workflow_dir / "results/smoke/tables/ensemble.h5", w_x=(1.2, 1.5, 5.0))
    (workflow_dir / "extra.yaml").write_text("scenes:\n  smoke:\n    loadings: [dem]\n")
    run_snakemake(
        workflow_dir,
        "results/smoke/theory/dem_separable.h5",
        "--allowed-rules",
        "theory",
        "--configfile",
        "config/config.yaml",
        "extra.yaml",
        "--config",
        "scene=smoke",
    )
    r = tr.read_theory(workflow_dir / "results/smoke/theory/dem_separable.h5")
    want = (2500 * 1.2 + 300 * 1.5) / 2800
    assert r.ratio_target == pytest.approx(want, rel=1e-12)
    assert r.ratio_achieved == pytest.approx(want, rel=1e-6) and r.converged
    assert r.loading_source == {
        "ratio_source": "tables",
        "ratio_dem": pytest.approx(want),
        "ratio_dem_z4": pytest.approx(1.2),
        "n_dem_grains": 2800,
        "n_dem_grains_z4": 2500,
    }
    assert r.params["loading"]["ratio_source"] == "tables"
    log = (workflow_dir / "logs/smoke/theory/dem_separable.log").read_text()
    assert "ratio from tables" in log


def test_rule_theory_refuses_a_tables_ratio_outside_the_attainable_range(workflow_dir):
    write_fixture_ensemble(workflow_dir / "results/smoke/tables/ensemble.h5", w_x=(40.0, 40.0, 1.0))
    (workflow_dir / "extra.yaml").write_text("scenes:\n  smoke:\n    loadings: [dem]\n")
    proc = run_snakemake(
        workflow_dir,
        "results/smoke/theory/dem_full.h5",
        "--allowed-rules",
        "theory",
        "--configfile",
        "config/config.yaml",
        "extra.yaml",
        "--config",
        "scene=smoke",
        check=False,
    )
    assert proc.returncode != 0
    log = (workflow_dir / "logs/smoke/theory/dem_full.log").read_text()
    assert "ratio from the tables" in log and "not attainable" in log and "40" in log
    assert not (workflow_dir / "results/smoke/theory/dem_full.h5").exists()


def test_rule_theory_refuses_tables_of_another_config(workflow_dir):
    """An ensemble whose recorded packings differ from the scene's (here n_grains) is refused
    before solving, with the file and the key named."""
    path = workflow_dir / "results/smoke/tables/ensemble.h5"
    write_fixture_ensemble(path)
    from edwards.formats.tables import read_tables

    grains, contacts = read_tables(path)
    made_from = smoke_made_from()
    made_from["packing"]["n_grains"] = 400
    write_tables(
        path,
        grains,
        contacts,
        scene="smoke",
        seeds=[1, 2],
        sources=[],
        boundary_width=4.0,
        made_from=made_from,
    )
    proc = run_snakemake(
        workflow_dir,
        "results/smoke/theory/isotropic_full.h5",
        "--allowed-rules",
        "theory",
        "--config",
        "scene=smoke",
        check=False,
    )
    assert proc.returncode != 0
    log = (workflow_dir / "logs/smoke/theory/isotropic_full.log").read_text()
    assert (
        "results/smoke/tables/ensemble.h5: made with packing.n_grains = 400, but this "
        "run expects 600"
        in log
        and "another config" in log
    ), log
    assert not (workflow_dir / "results/smoke/theory/isotropic_full.h5").exists()
