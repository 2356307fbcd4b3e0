"""Workflow behaviour: targets pull only what they need (dry-run plans), rule all, the whole
smoke DAG end to end, reruns after a change to plotting code, and lint of the figure rules."""

from __future__ import annotations

import os
import re

import pytest

from conftest import run_snakemake
from edwards.figures.specs import FIGURES
from helpers import build_smoke
from helpers import job_counts, n_theory

pytestmark = pytest.mark.slow


def plan(wf, *targets, scene="paper"):
    proc = run_snakemake(wf, "-n", *targets, "--config", f"scene={scene}")
    return job_counts(proc.stdout + proc.stderr)


def test_job_counts_parser():
    text = (
        "Job stats:\njob                   count\n------------------  -------\n"
        "pack                      1\nfig2_force_network        1\n"
        "total                     2\n\n"
    )
    assert job_counts(text) == {"pack": 1, "fig2_force_network": 1}


def test_each_figure_pulls_only_what_it_needs(workflow_dir):
    fig = "results/paper/figures/{}.pdf"
    assert plan(workflow_dir, fig.format("fig2_force_network")) == {
        "pack": 1,
        "fig2_force_network": 1,
    }
    for name in ("fig4_shear_ratio_by_Z", "fig5_hydrostatic_load_by_Z"):
        jobs = plan(workflow_dir, fig.format(name))
        # the theory by Z that the figure draws (its predictions, not the diagnostic)
        assert jobs["theory"] == n_theory("paper", ["isotropic"], "mixture", False) == 2
        assert jobs[name] == 1 and jobs["pack"] == 8 and jobs["dem_fits"] == 1
    for name in ("fig1_force_distribution", "fig3_shear_ratio"):  # every Z = 4 mode drawn
        jobs = plan(workflow_dir, fig.format(name))
        assert jobs["theory"] == n_theory("paper", ["isotropic"], "z4")
        assert "dem_fits" not in jobs and jobs[name] == 1
    jobs = plan(workflow_dir, "results/paper/report/fit_parameters.json")
    assert jobs["report"] == 1 and jobs["theory"] == n_theory("paper")
    assert not any(k.startswith("fig") for k in jobs)


def _dry_run_jobs(wf, target, scene):
    """Every job Snakemake plans for ``target`` from nothing (``--forceall``): a list of
    (rule, {field: text}) from the dry run's job blocks."""
    proc = run_snakemake(wf, "-n", "--forceall", target, "--config", f"scene={scene}")
    jobs = []
    for line in (proc.stdout + proc.stderr).splitlines():
        head = re.match(r"^(?:local)?rule (\w+):$", line)
        field = re.match(r"^    (\w+): (.*)$", line)
        if head:
            jobs.append((head.group(1), {}))
        elif field and jobs:
            jobs[-1][1][field.group(1)] = field.group(2)
    return jobs


@pytest.mark.parametrize("scene", ["paper", "smoke", "tradeoff_seeds2"])
def test_the_reports_job_list_is_the_dag_snakemake_builds(workflow_dir, scene):
    """The report's timing table reads the benchmark files that its rule declares as inputs,
    a list built by ``edwards.pipeline.jobs.scene_jobs`` (written by hand). Snakemake already
    refuses a listed file that no planned job writes; this checks the other way: every job of
    Snakemake's own plan of the report (pack, grains, merge, fits, theory, FNE, reuse resolved)
    is listed, so the list is exactly the DAG."""
    jobs = _dry_run_jobs(workflow_dir, f"results/{scene}/report/fit_parameters.json", scene)
    report = [f for rule, f in jobs if rule == "report"]
    assert len(report) == 1, f"{len(report)} report jobs planned for scene {scene}"
    listed = {x for x in report[0]["input"].split(", ") if x.startswith("benchmarks/")}
    planned = {f["benchmark"] for rule, f in jobs if rule != "report" and "benchmark" in f}
    assert len(planned) >= 5, f"only {len(planned)} upstream jobs planned for scene {scene}"
    assert listed == planned, (
        f"listed, not planned: {sorted(listed - planned)}; "
        f"planned, not listed: {sorted(planned - listed)}"
    )


def test_rule_all_is_the_default_target_with_every_figure_and_the_report(workflow_dir):
    jobs = plan(workflow_dir)
    assert jobs["all"] == 1 and jobs["report"] == 1
    assert all(jobs[name] == 1 for name in FIGURES)
    smoke = plan(workflow_dir, scene="smoke")
    assert smoke["theory"] == n_theory("smoke") and smoke["pack"] == 2


def test_the_whole_smoke_dag_end_to_end(smoke_workflow):
    wf = smoke_workflow
    proc = build_smoke(wf)
    jobs = job_counts(proc.stdout + proc.stderr)
    if jobs:  # this call built it (else an earlier test did)
        want = {
            "pack": 2,
            "grains": 2,
            "merge": 1,
            "dem_fits": 1,
            "theory": n_theory("smoke"),
            **{n: 1 for n in FIGURES},
            "report": 1,
            "all": 1,
        }
        assert {k: jobs.get(k) for k in want} == want
    for name in FIGURES:
        for ext in ("pdf", "png", "csv"):
            assert (wf / f"results/smoke/figures/{name}.{ext}").stat().st_size > 0
        assert (wf / f"benchmarks/smoke/{name}/{name}.tsv").exists()
        assert (wf / f"logs/smoke/{name}/{name}.log").exists()
    assert (wf / "results/smoke/report/report.md").exists()
    assert plan(wf, scene="smoke") == {}  # nothing left to do


def test_a_change_to_plotting_code_reruns_only_plotting(smoke_workflow):
    wf = smoke_workflow
    build_smoke(wf)
    script = wf / "workflow/scripts/figure.py"
    original, st = script.read_text(), script.stat()
    try:
        script.write_text(original + "\n# an edit to the plotting code\n")
        assert plan(wf, scene="smoke") == {**{n: 1 for n in FIGURES}, "all": 1}
    finally:
        script.write_text(original)
        os.utime(script, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert plan(wf, scene="smoke") == {}
    # the report's script likewise reruns the report only; a touch without an edit nothing
    # (code is tracked by the digest of its contents, README "Rerunning after a change")
    script = wf / "workflow/scripts/report.py"
    original, st = script.read_text(), script.stat()
    try:
        os.utime(script)
        assert plan(wf, scene="smoke") == {}
        script.write_text(original + "\n# an edit to the report code\n")
        # (and the FNE figure, which draws the report's numbers)
        assert plan(wf, scene="smoke") == {"report": 1, "fne_figure": 1, "all": 1}
    finally:
        script.write_text(original)
        os.utime(script, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert plan(wf, scene="smoke") == {}


def test_lint_is_clean(workflow_dir):
    proc = run_snakemake(workflow_dir, "--lint", check=False)
    text = proc.stdout + proc.stderr
    # no snakefile-level lint (absolute paths, mixed rules and functions, ...) and no
    # rule-level lint (log, params, ...) on any rule, generated figure rules included, but
    # the one asking for a conda environment per rule: the rules run in the environment
    # Snakemake runs in, which imports the package while it reads them (README, "Set-up")
    assert "Lints for snakefile" not in text, text[-3000:]
    lints = re.findall(r"^    \* (.*?):$", text, flags=re.M)
    assert lints and set(lints) == {"Specify a conda environment or container for each rule."}, (
        text[-3000:]
    )


def _planned_outputs(wf, *targets, scene):
    proc = run_snakemake(wf, "-n", *targets, "--config", f"scene={scene}")
    lines = re.findall(r"^\s*output: (.*)$", proc.stdout, flags=re.M)
    return [p.strip() for line in lines for p in line.split(",")]


def test_a_reusing_scene_plans_no_pack_job_of_its_own(workflow_dir):
    import yaml

    cfg_path = workflow_dir / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scenes"]["again"] = {
        **cfg["scenes"]["smoke"],
        "packings_from": "smoke",
        "fit": {"n_bootstrap": 50},
    }
    cfg["scenes"]["same"] = {
        **cfg["scenes"]["smoke"],
        "tables_from": "smoke",
        "packings_from": "smoke",
    }
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    for scene in ("again", "same"):
        produced = _planned_outputs(workflow_dir, scene=scene)
        packs = [p for p in produced if "/packings/" in p]
        assert sorted(packs) == [
            "results/smoke/packings/seed1.h5",
            "results/smoke/packings/seed2.h5",
        ], packs
        assert not [p for p in produced if p.startswith(f"results/{scene}/packings/")]
        # the report reads the owner's pack benchmarks: no benchmark of its own is planned
        assert not [p for p in produced if p.startswith(f"benchmarks/{scene}/pack/")]
    same = _planned_outputs(workflow_dir, scene="same")
    assert not [
        p
        for p in same
        if p.startswith("results/same/tables/seed") or p == "results/same/tables/ensemble.h5"
    ]


def test_the_tradeoff_seeds_report_plans_no_duplicate_packings(workflow_dir):
    produced = _planned_outputs(
        workflow_dir, "results/tradeoff_seeds2/report/report.md", scene="paper"
    )
    packs = [p for p in produced if "/packings/" in p]
    assert packs and all(p.startswith("results/paper/packings/") for p in packs), packs
