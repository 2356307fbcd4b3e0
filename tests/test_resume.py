"""Interrupted work is harmless, and reruns are bit-identical (issue: cluster and resume).

A run of a small scene is killed with SIGKILL in the middle of a `pack` job; after
``snakemake --unlock`` the same command finishes the workflow, and every packing, table, fit,
theory file and figure's data equals (by content) the one of an uninterrupted run with the
same config: the test of "same seed, same config, same machine: same numbers" for the whole
workflow. PDF/PNG bytes and the report's wall times legitimately differ and are not compared.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from conftest import copy_workflow, run_snakemake
from h5compare import h5_differences, json_same

pytestmark = pytest.mark.slow

SCENE = "smoke"


def _configure(wf):
    """Bigger smoke packings so that a pack job lasts long enough to be killed."""
    path = wf / "config" / "config.yaml"
    cfg = yaml.safe_load(path.read_text())
    cfg["scenes"][SCENE].update(n_grains=5000, pressure=1e-4)
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))


def _targets(wf):
    """Everything of the scene: packings, tables, fits, theory, figures (with their data), report."""
    return []


def _outputs(wf):
    return sorted(p.relative_to(wf) for p in (wf / "results").rglob("*") if p.is_file())


def test_kill_during_pack_then_rerun_matches_uninterrupted(tmp_path):
    killed = copy_workflow(tmp_path / "killed")
    clean = copy_workflow(tmp_path / "clean")
    for wf in (killed, clean):
        _configure(wf)
    args = [sys.executable, "-m", "snakemake", "--cores", "2", *_targets(killed),
            "--config", f"scene={SCENE}"]
    proc = subprocess.Popen(args, cwd=killed, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    log = killed / "logs" / SCENE / "pack" / "seed1.log"
    deadline = time.time() + 300
    while time.time() < deadline:
        if log.exists() and "pack {" in log.read_text():
            time.sleep(1.0)
            break  # the pack job is running (a 5000-grain packing takes several seconds)
        if proc.poll() is not None:
            pytest.fail("snakemake finished before it could be killed")
        time.sleep(0.05)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("no pack job started")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    packing = killed / "results" / SCENE / "packings" / "seed1.h5"
    assert not packing.exists(), "a killed pack job left an output that looks complete"
    # the rerun: unlock (the killed run held the lock), then the same command
    run_snakemake(killed, "--unlock", "--config", f"scene={SCENE}")
    run_snakemake(killed, *_targets(killed), "--config", f"scene={SCENE}")
    run_snakemake(clean, *_targets(clean), "--config", f"scene={SCENE}")
    files = _outputs(clean)
    assert files == _outputs(killed)
    assert any(p.suffix == ".h5" for p in files)
    for rel in files:
        if rel.suffix == ".h5":
            assert h5_differences(clean / rel, killed / rel) == [], rel
        elif rel.suffix == ".json":
            a = json.loads((clean / rel).read_text())
            b = json.loads((killed / rel).read_text())
            assert json_same(a, b), rel
        elif rel.suffix == ".csv":  # the numbers each figure plots
            assert (clean / rel).read_text() == (killed / rel).read_text(), rel
    # no temporary files anywhere
    assert not [p for p in (killed / "results").rglob(".*") if p.is_file()]
