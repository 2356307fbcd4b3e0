"""The SLURM profile plans every job of the paper scene with honest resources (dry run)."""

from __future__ import annotations

import re

import pytest

from conftest import run_snakemake

pytestmark = pytest.mark.slow


def _jobs(text):
    """(rule, resources dict) for every job block of a dry-run listing (grouped jobs too)."""
    jobs = []
    for block in re.split(r"\n(?=\s*(?:local)?rule \w+:)", text):
        m = re.match(r"(?:local)?rule (\w+):", block.strip())
        r = re.search(r"^\s*resources: (.*)$", block, re.M)
        if m and r:
            res = dict(kv.split("=", 1) for kv in r.group(1).split(", "))
            jobs.append((m.group(1), res))
    return jobs


def test_slurm_profile_dry_run_plans_every_job_with_resources(workflow_dir):
    proc = run_snakemake(
        workflow_dir,
        "-n",
        "--profile",
        "profiles/slurm",
        "--default-resources",
        "slurm_account=acct",
        "slurm_partition=part",
    )
    jobs = _jobs(proc.stdout)
    rules = [rule for rule, _ in jobs]
    assert rules.count("pack") == 8
    for rule in ("grains", "merge", "dem_fits", "theory", "report"):
        assert rule in rules
    for rule, res in jobs:
        if rule == "all":
            continue
        assert int(res["mem_mb"]) >= 100, (rule, res)
        assert int(res["runtime"]) >= 1, (rule, res)
        assert res["slurm_account"] == "acct" and res["slurm_partition"] == "part"
    # the executor plugin loaded and nothing went wrong: no error or exception anywhere
    assert "Traceback" not in proc.stderr
    assert not re.search(r"(?i)\b(error|exception)\b", proc.stdout + proc.stderr), proc.stderr[
        -2000:
    ]
