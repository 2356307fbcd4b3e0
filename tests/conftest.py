"""Shared fixtures: a copy of the workflow in a temporary folder, and a Snakemake runner."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WORKFLOW_PARTS = ("Snakefile", "workflow", "config", "profiles", "environment.yml")


def copy_workflow(dest: Path) -> Path:
    """Copy the Snakefile, workflow/, config/, profiles/ and environment.yml into ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for part in WORKFLOW_PARTS:
        src = ROOT / part
        if src.is_dir():
            shutil.copytree(src, dest / part, ignore=shutil.ignore_patterns("__pycache__"))
        elif src.exists():
            shutil.copy2(src, dest / part)
    return dest


def run_snakemake(workdir: Path, *args: str, check: bool = True,
                  timeout: float = 900) -> subprocess.CompletedProcess:
    """Run ``snakemake`` in ``workdir`` with this interpreter; return the completed process."""
    cmd = [sys.executable, "-m", "snakemake", "--cores", "2", *args]
    env = dict(os.environ)
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout,
                          env=env)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed ({proc.returncode}):\n"
            f"--- stdout ---\n{proc.stdout[-5000:]}\n--- stderr ---\n{proc.stderr[-8000:]}")
    return proc


@pytest.fixture
def workflow_dir(tmp_path):
    """A fresh copy of the workflow in a temporary folder (results/ empty)."""
    return copy_workflow(tmp_path / "wf")


@pytest.fixture(scope="session")
def smoke_workflow(tmp_path_factory):
    """A session-wide copy of the workflow in which the smoke scene's jobs may be built once.

    Tests that only read smoke outputs share it; build targets with :func:`run_snakemake`.
    """
    return copy_workflow(tmp_path_factory.mktemp("smoke") / "wf")
