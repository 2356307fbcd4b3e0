"""Provenance checked between stages: a packing of another config (what an orphan pack job of
an interrupted run writes after the config was edited) is refused by the tables stage with
the file and the key named, never mixed; the kill-edit-recover race as one sequence with
real orphan pack jobs; the per-seed tables are rebuilt by `all`."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import copy_workflow, run_snakemake, start_snakemake
from edwards.formats.packing import read_packing
from edwards.formats.fits_json import read_dem_fits
from edwards.formats.tables import read_attrs
from helpers import TINY_SCENE as SCENE, TINY, tiny_workflow as _workflow, recovery_commands

pytestmark = pytest.mark.slow

PACKING = f"results/{SCENE}/packings/seed1.h5"
TABLES = f"results/{SCENE}/tables/seed1.h5"
FITS = f"results/{SCENE}/tables/dem_fits.json"


def _set_n_grains(wf, n, scene=SCENE):
    path = wf / "config" / "config.yaml"
    cfg = yaml.safe_load(path.read_text())
    cfg["scenes"][scene]["n_grains"] = n
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))


def test_a_packing_of_an_edited_config_is_refused_not_mixed(tmp_path):
    wf = _workflow(tmp_path / "wf")
    run_snakemake(wf, PACKING, "--config", f"scene={SCENE}")  # config A: 400 grains
    old = tmp_path / "orphan.h5"
    shutil.copy2(wf / PACKING, old)
    _set_n_grains(wf, TINY["n_grains"] - 50)  # config B: 350 grains
    run_snakemake(wf, PACKING, "--config", f"scene={SCENE}")
    shutil.copy(old, wf / PACKING)  # the orphan of run A renames its packing over B's
    proc = run_snakemake(wf, FITS, "--config", f"scene={SCENE}", check=False)
    assert proc.returncode != 0
    log = (wf / "logs" / SCENE / "grains" / "seed1.log").read_text()
    assert f"{PACKING}: made with n_grains = 400, but this run expects 350" in log, log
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


RACE = "race"
#: Two seeds, so that ``--cores 2`` runs two pack jobs at once: both become orphans.
RACE_SCENE = {**TINY, "n_grains": 600, "seeds": [1, 2]}
RACE_FITS = f"results/{RACE}/tables/dem_fits.json"


def _group(pgid: int) -> list[int]:
    """The live (not zombie) processes of process group ``pgid``, from /proc."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                out.append(int(entry.name))
    return sorted(out)


def _recover(wf):
    (cmd,) = recovery_commands()
    return subprocess.run(
        [sys.executable, *cmd[1:], RACE_FITS, "--config", f"scene={RACE}"],
        cwd=wf,
        capture_output=True,
        text=True,
        timeout=900,
    )


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc (Linux)")
def test_kill_edit_recover_refuses_while_orphans_live_then_rebuilds_never_mixes(tmp_path):
    """The race of the issue as one sequence: a run of two pack jobs; snakemake alone killed
    (its pack jobs go on as orphans); the scene edited (600 -> 400 grains); the README's
    recovery run at once. It must refuse (exit 2) and list every orphan. The orphans are
    held stopped (SIGSTOP of the run's process group before the kill) until the refusal has
    been seen, so that they are alive whatever the machine's speed; then they resume and
    finish, writing packings of the old config. The recovery then runs, and afterwards every
    packing, per-seed table, the ensemble and dem_fits.json are of the edited config, and a
    plain run has nothing to do: never a mix."""
    wf = copy_workflow(tmp_path / "wf")
    cfg_path = wf / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scenes"][RACE] = RACE_SCENE
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    run = start_snakemake(wf, RACE_FITS, "--config", f"scene={RACE}")
    logs = [wf / "logs" / RACE / "pack" / f"seed{s}.log" for s in RACE_SCENE["seeds"]]
    deadline = time.time() + 600
    while not all(p.exists() and "pack {" in p.read_text(errors="replace") for p in logs):
        if run.poll() is not None or time.time() > deadline:
            os.killpg(run.pid, signal.SIGKILL)
            pytest.fail("the pack jobs did not start while the run was alive")
        time.sleep(0.02)
    os.killpg(run.pid, signal.SIGSTOP)  # hold the run and its jobs
    os.kill(run.pid, signal.SIGKILL)  # snakemake alone dies: its jobs are orphans
    run.wait(timeout=60)
    try:
        orphans = _group(run.pid)
        assert orphans, "no orphan job survived snakemake"
        _set_n_grains(wf, 400, RACE)
        refused = _recover(wf)
        assert refused.returncode == 2, refused.stderr
        assert "refused" in refused.stderr and "still alive" in refused.stderr
        listed = {
            int(line.split()[0])
            for line in refused.stderr.splitlines()
            if line.startswith("  ") and line.split()[0].isdigit()
        }
        assert set(orphans) <= listed, (orphans, refused.stderr)
    finally:
        os.killpg(run.pid, signal.SIGCONT)  # the orphans finish their packings
    deadline = time.time() + 600
    while _group(run.pid) and time.time() < deadline:
        time.sleep(0.1)
    assert not _group(run.pid), "the orphan pack jobs did not end"
    packings = [wf / f"results/{RACE}/packings/seed{s}.h5" for s in RACE_SCENE["seeds"]]
    assert [read_packing(p).n_grains for p in packings] == [600, 600]  # the old config's
    done = _recover(wf)
    tables = [wf / f"results/{RACE}/tables/seed{s}.h5" for s in RACE_SCENE["seeds"]]
    if done.returncode != 0:  # allowed: a refusal naming a stale packing and the key
        logs = "".join(p.read_text() for p in (wf / "logs" / RACE / "grains").glob("*.log"))
        assert "made with n_grains = 600, but this run expects 400" in logs, done.stderr
        assert not (wf / RACE_FITS).exists()
        return
    assert [read_packing(p).n_grains for p in packings] == [400, 400]
    for t in (*tables, wf / f"results/{RACE}/tables/ensemble.h5"):
        assert read_attrs(t)["made_from"]["packing"]["n_grains"] == 400, t
    assert read_dem_fits(wf / RACE_FITS).made_from["made_from"]["packing"]["n_grains"] == 400
    plain = run_snakemake(wf, RACE_FITS, "--config", f"scene={RACE}")
    assert "Nothing to be done" in plain.stdout + plain.stderr
