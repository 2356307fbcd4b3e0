"""Whole-workflow timings of one scene from its Snakemake benchmark files.

    python perf/bench_workflow.py --scene paper --label after --elapsed 171 \
        --out perf/bench_workflow.md

Reads ``benchmarks/<scene>/<rule>/<job>.tsv`` (wall seconds ``s`` and ``cpu_time`` of every job),
and writes (appends a section to) a markdown table: per rule the number of jobs, summed and
largest wall time, summed CPU time; the critical path (the longest chain through the stages
pack -> grains -> merge -> {dem_fits, theory} -> figures/report, taking each stage's slowest
job); and the measured elapsed time of the run (``--elapsed``, seconds, e.g. from ``time``).
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import pandas as pd

STAGES = (
    ("pack",),
    ("grains",),
    ("merge",),
    ("dem_fits", "theory"),
    (
        "fig1_force_distribution",
        "fig2_force_network",
        "fig3_shear_ratio",
        "fig4_shear_ratio_by_Z",
        "fig5_hydrostatic_load_by_Z",
        "report",
    ),
)


def read(scene: str, root: Path = Path(".")) -> pd.DataFrame:
    rows = []
    for p in sorted((root / "benchmarks" / scene).glob("*/*.tsv")):
        df = pd.read_csv(p, sep="\t")
        rows.append(
            {
                "rule": p.parent.name,
                "job": p.stem,
                "s": float(df["s"].iloc[-1]),
                "cpu": float(df["cpu_time"].iloc[-1]),
            }
        )
    if not rows:
        raise SystemExit(f"no benchmark files under {root / 'benchmarks' / scene}")
    return pd.DataFrame(rows)


def critical_path(df: pd.DataFrame, cores: int = 2) -> float:
    """Lower bound of the elapsed time on ``cores`` cores: the sum over the stages of
    max(slowest job, stage's summed wall time / cores) (the jobs of a stage can run in
    parallel; the figures and the report wait for both dem_fits and theory)."""
    total = 0.0
    for stage in STAGES:
        s = df.loc[df["rule"].isin(stage), "s"]
        total += max(float(s.max()), float(s.sum()) / cores) if len(s) else 0.0
    return total


def markdown(df: pd.DataFrame, scene: str, label: str, elapsed: float | None) -> str:
    g = df.groupby("rule").agg(
        jobs=("s", "size"), wall_sum=("s", "sum"), wall_max=("s", "max"), cpu_sum=("cpu", "sum")
    )
    order = [r for stage in STAGES for r in stage if r in g.index]
    order += [r for r in g.index if r not in order]
    lines = [
        f"## {scene}: {label}",
        "",
        f"{platform.machine()}, 2 cores; elapsed "
        + (f"**{elapsed:.0f} s** (measured)" if elapsed else "not measured")
        + f"; critical "
        f"path on 2 cores {critical_path(df):.0f} s; sum of job wall times "
        f"{df['s'].sum():.0f} s, of CPU times {df['cpu'].sum():.0f} s.",
        "",
        "| rule | jobs | wall sum (s) | wall max (s) | CPU sum (s) |",
        "|---|---|---|---|---|",
    ]
    for r in order:
        x = g.loc[r]
        lines.append(
            f"| {r} | {int(x.jobs)} | {x.wall_sum:.1f} | {x.wall_max:.1f} | {x.cpu_sum:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="paper")
    ap.add_argument("--label", default="this run")
    ap.add_argument("--elapsed", type=float, default=None, help="measured elapsed seconds")
    ap.add_argument("--root", type=Path, default=Path("."))
    ap.add_argument("--out", type=Path, default=None, help="append the section to this file")
    a = ap.parse_args()
    text = markdown(read(a.scene, a.root), a.scene, a.label, a.elapsed)
    if a.out:
        with open(a.out, "a") as fh:
            fh.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
