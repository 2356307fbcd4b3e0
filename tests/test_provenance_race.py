"""Provenance checked between stages: a packing of another config (what an orphan pack job of
an interrupted run writes after the config was edited) is refused by the tables stage with
the file and the key named, never mixed; the per-seed tables are rebuilt by `all`."""

from __future__ import annotations

import shutil

import pytest
import yaml

from conftest import run_snakemake
from edwards.packing_io import read_packing
from edwards.tables import read_attrs
from test_resume import SCENE, TINY, _workflow

pytestmark = pytest.mark.slow

PACKING = f"results/{SCENE}/packings/seed1.h5"
TABLES = f"results/{SCENE}/tables/seed1.h5"
FITS = f"results/{SCENE}/tables/dem_fits.json"


def _set_n_grains(wf, n):
    path = wf / "config" / "config.yaml"
    cfg = yaml.safe_load(path.read_text())
    cfg["scenes"][SCENE]["n_grains"] = n
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))


def test_a_packing_of_an_edited_config_is_refused_not_mixed(tmp_path):
    wf = _workflow(tmp_path / "wf")
    run_snakemake(wf, PACKING, "--config", f"scene={SCENE}")        # config A: 400 grains
    old = tmp_path / "orphan.h5"
    shutil.copy2(wf / PACKING, old)
    _set_n_grains(wf, TINY["n_grains"] - 50)                         # config B: 350 grains
    run_snakemake(wf, PACKING, "--config", f"scene={SCENE}")
    shutil.copy(old, wf / PACKING)   # the orphan of run A renames its packing over B's
    proc = run_snakemake(wf, FITS, "--config", f"scene={SCENE}", check=False)
    assert proc.returncode != 0
    log = (wf / "logs" / SCENE / "grains" / "seed1.log").read_text()
    assert (f"{PACKING}: made with n_grains = 400, but this run expects 350" in log), log
    assert not (wf / TABLES).exists() and not (wf / FITS).exists()
    # the remedy the message names: delete it and rerun; then everything is of config B
    (wf / PACKING).unlink()
    run_snakemake(wf, FITS, "--config", f"scene={SCENE}")
    assert read_packing(wf / PACKING).n_grains == 350
    assert read_attrs(wf / TABLES)["made_from"]["packing"]["n_grains"] == 350


def test_deleted_per_seed_tables_are_rebuilt_by_all(tmp_path):
    wf = _workflow(tmp_path / "wf")
    run_snakemake(wf, FITS, "--config", f"scene={SCENE}")
    (wf / TABLES).unlink()
    proc = run_snakemake(wf, "-n", "--config", f"scene={SCENE}")
    assert "grains" in proc.stdout + proc.stderr and TABLES in proc.stdout + proc.stderr
