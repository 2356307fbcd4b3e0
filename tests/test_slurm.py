"""The cluster path on a real SLURM: the smoke scene through ``profiles/slurm`` (opt-in).

Skipped unless ``sbatch`` is on PATH *and* ``EDWARDS_SLURM_TEST=1``, so that nobody submits
jobs from a login node by accident. Made for the one-node cluster of ``tools/local_slurm.sh``
(account ``edwards``, partition ``local``; other names through ``EDWARDS_SLURM_ACCOUNT`` and
``EDWARDS_SLURM_PARTITION``), with or without job accounting:

    bash tools/local_slurm.sh up && EDWARDS_SLURM_TEST=1 python -m pytest tests/test_slurm.py

One local run and one cluster run of the smoke scene, side by side; while the cluster run
goes, squeue is polled every second (every job's state, submit, start and end time) and the
first running ``pack`` job is cancelled once. Checked: every job but ``all`` went through
sbatch and ended COMPLETED (squeue, and sacct where accounting is on), the cancelled job was
reported and resubmitted, and every output equals the local run's by content. Snakemake
ignores SIGTERM while it waits on jobs, so the cluster run is wrapped in ``timeout -k``. The
module prints where the cluster run's time went (see :func:`overhead`).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

import pytest

from conftest import copy_workflow
from h5compare import h5_differences, json_same

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        shutil.which("sbatch") is None or os.environ.get("EDWARDS_SLURM_TEST") != "1",
        reason="opt-in: needs sbatch on PATH and EDWARDS_SLURM_TEST=1",
    ),
]

ACCOUNT = os.environ.get("EDWARDS_SLURM_ACCOUNT", "edwards")
PARTITION = os.environ.get("EDWARDS_SLURM_PARTITION", "local")
#: Seconds before ``timeout`` ends the cluster run (SIGKILL 30 s after SIGTERM): a guard
#: against the plugin's hangs, not a speed limit (330-470 s measured on a 2-core machine under
#: a load average of 6-11).
LIMIT = int(os.environ.get("EDWARDS_SLURM_TIMEOUT", "1200"))
SQUEUE_FORMAT = "%i|%T|%k|%V|%S|%e"
SUBMITTED = re.compile(
    r"has been submitted with SLURM jobid (\d+) \(log: \S*/(rule|group)_([\w.]+)/"
)


def _squeue() -> dict[str, dict]:
    """Every job squeue still knows (MinJobAge after its end): id -> state, comment, times."""
    out = subprocess.run(
        ["squeue", "--states=all", "--noheader", "-o", SQUEUE_FORMAT],
        capture_output=True,
        text=True,
        timeout=30,
    )
    jobs = {}
    for line in out.stdout.splitlines():
        parts = line.strip().split("|")
        if len(parts) == 6:
            jobid, state, comment, submit, start, end = parts
            jobs[jobid] = dict(state=state, comment=comment, submit=submit, start=start, end=end)
    return jobs


class Monitor(threading.Thread):
    """Polls squeue every second; cancels the first ``pack`` job seen RUNNING, once."""

    def __init__(self, before: set[str]):
        super().__init__(daemon=True)
        self.before, self.jobs, self.cancelled = before, {}, None
        self.done = threading.Event()

    def run(self):
        while not self.done.is_set():
            self.poll()
            time.sleep(1.0)
        self.poll()

    def poll(self):
        for jobid, info in _squeue().items():
            if jobid in self.before:
                continue
            self.jobs[jobid] = info
            if (
                self.cancelled is None
                and info["state"] == "RUNNING"
                and info["comment"].startswith("rule_pack")
            ):
                subprocess.run(["scancel", jobid], check=True, timeout=30)
                self.cancelled = jobid


def _sacct_states(jobids) -> dict[str, str] | None:
    """Final states from sacct, or None on a cluster without job accounting."""
    proc = subprocess.run(
        [
            "sacct",
            "-X",
            "--parsable2",
            "--noheader",
            "--format=JobIdRaw,State",
            "-j",
            ",".join(jobids),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    if proc.returncode != 0:
        return None
    return dict(line.split("|", 1) for line in proc.stdout.splitlines() if "|" in line)


def _seconds(stamp: str) -> float:
    return datetime.fromisoformat(stamp).timestamp()


def overhead(jobs: dict[str, dict], log: str, benchmarks: Path) -> dict[str, float]:
    """Where a cluster run's time went, summed over its sbatch jobs (seconds).

    ``queued``: submit to start; ``in_job``: start to end; ``rule``: the rules' own wall time
    (their benchmark files); ``startup`` = in_job - rule (Snakemake starting inside each job);
    ``noticed``: a job's end to the Snakemake log line reporting it finished (status polling).
    """
    queued = sum(_seconds(j["start"]) - _seconds(j["submit"]) for j in jobs.values())
    in_job = sum(_seconds(j["end"]) - _seconds(j["start"]) for j in jobs.values())
    rule = 0.0
    for tsv in benchmarks.rglob("*.tsv"):
        rule += float(tsv.read_text().splitlines()[1].split("\t")[0])
    slurm_of = _slurm_jobs_of_rule_jobs(log)
    finished: dict[str, float] = {}
    for stamp, job in re.findall(r"^\[(.+?)\]\nFinished jobid: (\S+) ", log, re.M):
        if slurm_of.get(job) in jobs:
            t = datetime.strptime(stamp, "%a %b %d %H:%M:%S %Y").timestamp()
            finished[slurm_of[job]] = min(t, finished.get(slurm_of[job], t))
    noticed = sum(t - _seconds(jobs[j]["end"]) for j, t in finished.items())
    return dict(
        jobs=len(jobs),
        queued=queued,
        in_job=in_job,
        rule=round(rule, 1),
        startup=round(in_job - rule, 1),
        noticed=noticed,
    )


def _slurm_jobs_of_rule_jobs(log: str) -> dict[str, str]:
    """Snakemake job id -> SLURM job id, for single and group submissions.

    A single job is submitted as ``Job <jobid> has been submitted``; a group job under its
    uuid, after a ``Group job`` block listing its members (indented by 8).
    """
    groups, slurm_of = [], {}
    for line in log.splitlines():
        if " Group job " in line:
            groups.append([])
        elif (m := re.match(r" {8}jobid: (\d+)$", line)) and groups:
            groups[-1].append(m.group(1))
        elif m := re.search(r"^Job (\S+) has been submitted with SLURM jobid (\d+)", line):
            members = [m.group(1)] if m.group(1).isdigit() else groups.pop(0)
            slurm_of.update((job, m.group(2)) for job in members)
    return slurm_of


def _require_cluster():
    ping = subprocess.run(["scontrol", "ping"], capture_output=True, text=True, timeout=30)
    if ping.returncode != 0 or "UP" not in ping.stdout:
        pytest.fail(
            f"no SLURM controller answers ({ping.stdout.strip()} {ping.stderr.strip()}); "
            "start one with `bash tools/local_slurm.sh up`"
        )


def _cluster_run(workdir: Path) -> tuple[subprocess.CompletedProcess, Monitor, float]:
    cmd = [
        "nice",
        "-n",
        "5",
        "timeout",
        "-k",
        "30",
        str(LIMIT),
        sys.executable,
        "-m",
        "snakemake",
        "--profile",
        "profiles/slurm",
        "--config",
        "scene=smoke",
        "--default-resources",
        f"slurm_account={ACCOUNT}",
        f"slurm_partition={PARTITION}",
    ]
    monitor = Monitor(before=set(_squeue()))
    monitor.start()
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=LIMIT + 60)
    finally:
        monitor.done.set()
        monitor.join(timeout=60)
        # A run ended by `timeout` leaves its jobs behind: cancel them.
        left = [j for j, info in monitor.jobs.items() if info["state"] in ("PENDING", "RUNNING")]
        if left:
            subprocess.run(["scancel", *left], timeout=30)
    return proc, monitor, time.monotonic() - start


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A local and a cluster run of the smoke scene (with one cancelled pack job)."""
    _require_cluster()
    base = tmp_path_factory.mktemp("slurm")
    local, cluster = copy_workflow(base / "local"), copy_workflow(base / "cluster")
    # The local run goes while the cluster run mostly waits (job start-up, status polls).
    local_run = subprocess.Popen(
        [
            "nice",
            "-n",
            "5",
            sys.executable,
            "-m",
            "snakemake",
            "--cores",
            "2",
            "--config",
            "scene=smoke",
        ],
        cwd=local,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        proc, monitor, cluster_seconds = _cluster_run(cluster)
        local_log, _ = local_run.communicate(timeout=LIMIT)
    finally:
        if local_run.poll() is None:
            local_run.kill()
    elapsed = re.search(r"Elapsed time: (\d+):(\d+):([\d.]+)", local_log or "")
    local_seconds = (
        int(elapsed[1]) * 3600 + int(elapsed[2]) * 60 + float(elapsed[3])
        if elapsed
        else float("nan")
    )
    assert local_run.returncode == 0, f"local run failed:\n{local_log[-8000:]}"
    log = proc.stdout + proc.stderr
    (cluster / "cluster_run.log").write_text(log)
    assert proc.returncode == 0, (
        f"cluster run failed (rc {proc.returncode}; 124, 137 or -9: ended by timeout after "
        f"{LIMIT} s):\n"
        f"{log[-8000:]}"
    )
    submitted = {m.group(1): m.group(3) for m in SUBMITTED.finditer(log)}
    jobs = {j: monitor.jobs[j] for j in submitted if j in monitor.jobs}
    times = overhead(
        {j: v for j, v in jobs.items() if j != monitor.cancelled},
        log,
        cluster / "benchmarks" / "smoke",
    )
    summary = dict(
        local_seconds=round(local_seconds, 1), cluster_seconds=round(cluster_seconds, 1), **times
    )
    print("\nsmoke scene, local vs one-node SLURM:", json.dumps(summary))
    return dict(local=local, cluster=cluster, log=log, submitted=submitted, monitor=monitor)


def test_every_job_but_all_went_through_sbatch_and_completed(runs):
    log, submitted, monitor = runs["log"], runs["submitted"], runs["monitor"]
    local_rules = set(re.findall(r"^localrule (\w+):", log, re.M))
    assert local_rules == {"all"}, local_rules
    stats = re.search(r"Job stats:\n.*?\n-+\s+-+\n(.*?)\ntotal", log, re.S).group(1)
    planned = {rule: int(n) for rule, n in (line.split() for line in stats.splitlines())}
    finished = re.findall(r"Finished jobid: \S+ \(Rule: (\w+)\)", log)
    assert {rule: finished.count(rule) for rule in planned} == planned
    # Each rule job ran inside a submission (its own, or its group's) seen by squeue.
    assert set(submitted) <= set(monitor.jobs), set(submitted) - set(monitor.jobs)
    states = {j: monitor.jobs[j]["state"] for j in submitted}
    accounted = _sacct_states(list(submitted))
    if accounted is not None:
        assert {j: accounted[j].split()[0] for j in submitted} == states
    expected = {j: "CANCELLED" if j == monitor.cancelled else "COMPLETED" for j in submitted}
    assert states == expected
    # One sbatch per ungrouped rule job and per group job, and one more: the resubmitted pack.
    groups = _groups(runs["cluster"])
    n_group_jobs = len(re.findall(r"^\[.*\] Group job (\w+) ", log, re.M))
    ungrouped = sum(n for rule, n in planned.items() if rule != "all" and rule not in groups)
    assert len(submitted) == ungrouped + n_group_jobs + 1
    for name in submitted.values():
        assert name in planned or any(name.startswith(f"{g}_") for g in groups.values()), name


def _groups(workdir: Path) -> dict[str, str]:
    """The profile's job groups, ``groups:`` entries ``rule=group``: rule -> group."""
    text = (workdir / "profiles" / "slurm" / "config.yaml").read_text()
    block = re.search(r"^groups:\n((?:[ \t]+- .*\n)+)", text, re.M)
    entries = block.group(1).split() if block else []
    return dict(e.split("=", 1) for e in entries if "=" in e)


def test_cancelled_job_is_reported_and_resubmitted(runs):
    log, submitted, monitor = runs["log"], runs["submitted"], runs["monitor"]
    assert monitor.cancelled is not None, "no pack job was seen running"
    jobid = monitor.cancelled
    assert f"SLURM-job '{jobid}' failed, SLURM status is: 'CANCELLED'" in log
    seed = re.search(r"wildcards_(\S+)", monitor.jobs[jobid]["comment"]).group(1)
    again = [
        j
        for j, info in monitor.jobs.items()
        if j in submitted and j != jobid and info["comment"] == monitor.jobs[jobid]["comment"]
    ]
    assert len(again) == 1 and int(again[0]) > int(jobid), (seed, again)
    assert monitor.jobs[again[0]]["state"] == "COMPLETED"


def test_outputs_equal_a_local_run_by_content(runs):
    local = runs["local"] / "results" / "smoke"
    cluster = runs["cluster"] / "results" / "smoke"
    names = sorted(p.relative_to(local) for p in local.rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(cluster) for p in cluster.rglob("*") if p.is_file())
    assert any(n.suffix == ".h5" for n in names) and any(n.suffix == ".json" for n in names)
    for name in names:
        a, b = local / name, cluster / name
        if name.suffix == ".h5":
            assert h5_differences(a, b) == [], name
        elif name.suffix == ".json":
            assert json_same(json.loads(a.read_text()), json.loads(b.read_text())), name
        else:
            assert b.stat().st_size > 0, name
