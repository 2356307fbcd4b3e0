"""The README's recovery (edwards.pipeline.recover) refuses while a process of
the workflow is alive."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from edwards.pipeline import recover

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc (Linux)")


def _sleeper(cwd, *marker):
    # a stand-in for an orphan job: a process in the folder whose command line names snakemake
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)", *marker], cwd=cwd)


def test_a_live_snakemake_process_of_the_folder_is_found_and_refused(tmp_path, monkeypatch, capsys):
    job = _sleeper(tmp_path, "--snakefile", ".snakemake/scripts/tmpx.pack.py")
    other = _sleeper(tmp_path)  # not snakemake: not a job
    elsewhere = _sleeper(tmp_path.parent, "snakemake")  # another folder's run
    try:
        pids = [pid for pid, _ in recover.live_processes(tmp_path)]
        assert pids == [job.pid]
        monkeypatch.chdir(tmp_path)
        monkeypatch.setattr(recover.subprocess, "run", lambda *a, **k: pytest.fail("ran"))
        assert recover.main(["--cores", "1"]) == 2
        err = capsys.readouterr().err
        assert "refused" in err and str(job.pid) in err and "kill PID" in err
    finally:
        for p in (job, other, elsewhere):
            p.kill()
            p.wait()
    assert recover.live_processes(tmp_path) == []


def test_with_nothing_alive_it_unlocks_then_reruns_incomplete(tmp_path, monkeypatch):
    calls = []
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(
        recover.subprocess,
        "run",
        lambda cmd: calls.append(cmd[3:]) or subprocess.CompletedProcess(cmd, 0),
    )
    assert recover.main(["--cores", "2", "--config", "scene=smoke"]) == 0
    assert calls == [
        ["--unlock", "--cores", "2", "--config", "scene=smoke"],
        ["--rerun-incomplete", "--cores", "2", "--config", "scene=smoke"],
    ]


def test_help_says_what_the_recovery_does(capsys):
    from edwards.pipeline import recover

    assert recover.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m edwards.pipeline.recover")
    assert "--unlock" in out and "--rerun-incomplete" in out and "refuses" in out
