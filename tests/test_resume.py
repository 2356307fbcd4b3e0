"""Interrupted runs recover with the README's command and end equal to a clean run.

A tiny scene is interrupted in each way a run can be (SIGKILL of snakemake alone while pack
jobs run, which then finish as orphans; SIGKILL of the whole process group; one Ctrl-C;
two Ctrl-C; SIGKILL of the group during a figure job). The recovery is the command the
README's "Interrupted runs" section states, run verbatim (with the scene chosen by
``--config``); afterwards every result equals by content that of an uninterrupted run with
the same config (HDF5 datasets and attributes, JSON, the numbers each figure plots, the
report apart from timings): "same seed, same config, same machine: same numbers" for the
whole workflow. PDF/PNG bytes and wall times legitimately differ and are not compared.
"""

from __future__ import annotations

import os
import re
import signal
import time

import pytest
from PIL import Image

from conftest import run_snakemake, start_snakemake
from edwards.figures.specs import FIGURES
from h5compare import csv_same, tree_differences
from helpers import TINY_SCENE as SCENE, recovery_commands, tiny_workflow as _workflow

pytestmark = pytest.mark.slow

#: One seed and the report plus fig. 2: every stage (pack, grains, merge, dem_fits, theory,
#: a figure, the report) in eight jobs; the clean run and the SIGKILL of the group build it.
TARGETS = (f"results/{SCENE}/report/report.md", f"results/{SCENE}/figures/fig2_force_network.pdf")
#: The figure job's interruption: the packing and fig. 2, two jobs.
FIGURE = (f"results/{SCENE}/figures/fig2_force_network.pdf",)
#: The other interruptions hit the pack job: that job alone shows them (the SIGKILL of the
#: group covers the downstream jobs).
PACK = (f"results/{SCENE}/packings/seed1.h5",)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    wf = _workflow(tmp_path_factory.mktemp("clean") / "wf")
    run_snakemake(wf, *TARGETS, "--config", f"scene={SCENE}")
    return wf


def _alive(pgid) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def _start(wf, targets):
    return start_snakemake(wf, *targets, "--config", f"scene={SCENE}")


def _wait_for(proc, path, text, timeout=300):
    """Wait until ``path`` exists and holds ``text`` (a job has started)."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            pytest.fail("snakemake finished before it could be interrupted")
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    pytest.fail(f"{path} never showed {text!r}")


def _interrupt(proc, kind):
    if kind == "snakemake_sigkill":  # the orphaned pack jobs run on and finish
        os.kill(proc.pid, signal.SIGKILL)
    elif kind in ("group_sigkill", "figure_sigkill"):
        os.killpg(proc.pid, signal.SIGKILL)
    elif kind == "sigint_once":  # one Ctrl-C: the terminal signals the whole group
        os.killpg(proc.pid, signal.SIGINT)
    elif kind == "sigint_twice":
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.3)
        if _alive(proc.pid):
            os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=300)
    deadline = time.time() + 300
    while _alive(proc.pid) and time.time() < deadline:  # orphans, if any, finish
        time.sleep(0.1)


def recover(wf, cmd, targets, check=True):
    """Run one README recovery command (``python -m edwards.pipeline.recover ...``) in ``wf`` with
    the targets and the scene of the interrupted run; the completed process."""
    import subprocess
    import sys

    assert cmd[:3] == ["python", "-m", "edwards.pipeline.recover"], cmd
    proc = subprocess.run(
        [sys.executable, *cmd[1:], *targets, "--config", f"scene={SCENE}"],
        cwd=wf,
        capture_output=True,
        text=True,
        timeout=900,
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"{cmd} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
        )
    return proc


def test_the_recovery_refuses_while_orphan_jobs_are_alive(tmp_path, clean):
    """Kill snakemake alone while the pack job runs: the README's recovery refuses, naming the
    orphan, until it has ended; then it unlocks and resumes, equal to the clean run."""
    wf = _workflow(tmp_path / "wf")
    proc = _start(wf, PACK)
    _wait_for(proc, wf / "logs" / SCENE / "pack" / "seed1.log", "pack {")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    (cmd,) = recovery_commands()
    refused = recover(wf, cmd, PACK, check=False)
    orphan_alive = _alive(proc.pid)
    if orphan_alive or refused.returncode != 0:  # the orphan may just have ended
        assert refused.returncode == 2, refused.stderr
        assert "refused" in refused.stderr and "still alive" in refused.stderr
    deadline = time.time() + 300
    while _alive(proc.pid) and time.time() < deadline:  # the orphan finishes its packing
        time.sleep(0.1)
    recover(wf, cmd, PACK)
    diffs = [
        d
        for d in tree_differences(clean / "results" / SCENE, wf / "results" / SCENE)
        if not re.search(r"(^|/)\.[^/]*\.tmp", d) and not d.startswith(f"only in {clean}")
    ]
    assert diffs == [], diffs


def _no_partial_figures(wf, clean_wf):
    """Every figure file under its final name is complete (the CSV equal to the clean run's)."""
    for name in FIGURES:
        base = wf / "results" / SCENE / "figures" / name
        pdf, png, csv = (base.with_suffix(e) for e in (".pdf", ".png", ".csv"))
        if pdf.exists():
            data = pdf.read_bytes()
            assert data[:5] == b"%PDF-" and b"%%EOF" in data[-64:], pdf
        if png.exists():
            Image.open(png).verify()
        if csv.exists():
            assert csv_same(csv, clean_wf / csv.relative_to(wf)), csv


@pytest.mark.parametrize(
    "kind", ["snakemake_sigkill", "group_sigkill", "sigint_once", "sigint_twice", "figure_sigkill"]
)
def test_interrupted_run_recovers_with_the_readme_command(tmp_path, clean, kind):
    wf = _workflow(tmp_path / "wf")
    targets = {"group_sigkill": TARGETS, "figure_sigkill": FIGURE}.get(kind, PACK)
    proc = _start(wf, targets)
    if kind == "figure_sigkill":
        # fig. 2 starts right after the packing: kill while it draws and saves
        name = "fig2_force_network"
        log = wf / "logs" / SCENE / name / f"{name}.log"
        deadline = time.time() + 300
        while not log.exists() and time.time() < deadline and proc.poll() is None:
            time.sleep(0.01)
        time.sleep(0.5)
    else:
        _wait_for(proc, wf / "logs" / SCENE / "pack" / "seed1.log", "pack {")
    _interrupt(proc, kind)
    _no_partial_figures(wf, clean)
    for cmd in recovery_commands():
        recover(wf, cmd, targets)
    for t in targets:
        assert (wf / t).exists(), t
    diffs = [
        d
        for d in tree_differences(clean / "results" / SCENE, wf / "results" / SCENE)
        if not re.search(r"(^|/)\.[^/]*\.tmp", d)  # debris of a killed write
        and not (targets != TARGETS and d.startswith(f"only in {clean}"))
    ]
    assert diffs == [], diffs
