"""Rerun only what a setting touches: on a built smoke scene, a change to one key of each group
(by a `--configfile` overlay) plans exactly the jobs that read it, the example overlay of the
README plans what it says, and a results tree copied into another checkout plans nothing."""

from __future__ import annotations

import os
import shutil

import pytest
import yaml

from conftest import ROOT, copy_workflow, run_snakemake
from helpers import build_smoke
from helpers import job_counts, n_theory
from helpers import BANDS, FITS_FIGS, GROUPS, TABLES, _report

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def built(smoke_workflow):
    build_smoke(smoke_workflow)
    return smoke_workflow


def overlay_plan(wf, overlay: dict | str) -> dict[str, int]:
    """Jobs of a dry run of rule all on the smoke scene with ``overlay`` (a mapping written to
    a file, or the path of one) given by `--configfile`."""
    if isinstance(overlay, dict):
        path = wf / "overlay_test.yaml"
        path.write_text(yaml.safe_dump(overlay))
        overlay = path.name
    proc = run_snakemake(wf, "-n", "--configfile", str(overlay), "--config", "scene=smoke")
    return job_counts(proc.stdout + proc.stderr)


@pytest.mark.parametrize("group", GROUPS)
def test_a_change_to_one_key_plans_exactly_the_jobs_that_read_it(built, group):
    overlay, want = GROUPS[group]
    assert overlay_plan(built, overlay) == {**_report(want), "all": 1}


def test_the_example_overlay_plans_the_fits_and_what_reads_them(built):
    """config/overlay.example.yaml (README, "Rerunning after a change") sets the smoke scene's
    fit.n_bootstrap and report.n_bootstrap: the fits, figs. 4-5 and the report, nothing else."""
    example = yaml.safe_load((ROOT / "config" / "overlay.example.yaml").read_text())
    assert example["scene"] == "smoke" and set(example["scenes"]["smoke"]) == {"fit", "report"}
    assert overlay_plan(built, "config/overlay.example.yaml") == {
        "dem_fits": 1,
        **FITS_FIGS,
        "report": 1,
        "fne_figure": 1,
        "all": 1,
    }


def test_a_results_tree_copied_into_another_checkout_plans_nothing(built, tmp_path):
    """Every source and script file of the new checkout is newer than the copied outputs (as
    in a fresh clone); results/, logs/, benchmarks/ and .snakemake/metadata copied with their
    times (shutil.copytree keeps them, as `cp -a` and `rsync -a` do)."""
    other = copy_workflow(tmp_path / "other")
    for d in ("results", "logs", "benchmarks", ".snakemake/metadata"):
        shutil.copytree(built / d, other / d)
    now = max(p.stat().st_mtime for p in (other / "results").rglob("*") if p.is_file()) + 60
    for p in [*other.rglob("*.smk"), *other.rglob("*.py"), other / "Snakefile"]:
        os.utime(p, (now, now))
    proc = run_snakemake(other, "-n", "--config", "scene=smoke")
    assert job_counts(proc.stdout + proc.stderr) == {}, proc.stdout[-3000:]
    # and an edit to a script is still seen, by content: its rule's jobs and what reads them
    script = other / "workflow/scripts/grains.py"
    script.write_text(script.read_text() + "\n# an edit\n")
    proc = run_snakemake(other, "-n", "--config", "scene=smoke")
    assert job_counts(proc.stdout + proc.stderr) == {  # fig. 2 draws the packing only
        **TABLES,
        "theory": n_theory("smoke"),
        **BANDS,
        "report": 1,
        "fne_figure": 1,
        "all": 1,
    }
