"""The paper scene's FNE jobs with and without the pilot re-rounding, at the workflow's settings.

Per packing the job of rule ``fne`` (4 chains x ``n_sweeps``, the first half discarded, a
snapshot every 5 sweeps, seed = fne.seed + the packing's seed) is run with
``reround_sweeps`` = each value of ``--reround`` (0: today's sampler); per run the largest
split-R-hat, largest tau_int (sweeps) and smallest ESS over the traced scalars and the CPU
seconds by phase; then the scene's numbers from all packings' snapshots
(edwards.fne.ensemble.summarise, as rule ``fne_summary``): beta (mle) and sd(s) per Z with
their Monte Carlo errors and the members' R-hat, side by side for every setting. Writes
Markdown.

    python perf/bench_fne_rounding_jobs.py results/paper/packings/seed{1..8}.h5 --reround 0 50

Timings are CPU seconds on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from edwards.fne.chains import FNESettings, sample_packing
from edwards.fne.ensemble import summarise
from edwards.formats.packing import read_packing

OUT = Path(__file__).with_suffix(".md")
NOTE = (
    "The chains depend on the BLAS's thread count through round-off, which they amplify: "
    "rule `fne`'s jobs run with one thread, so the same seed gives them other chains than "
    "a run with more (seed1, plain: max R-hat 2.30 with the default threads, 1.94 with "
    "one, as in the workflow)."
)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packings", nargs="+")
    ap.add_argument("--reround", type=int, nargs="+", default=[0, 50])
    ap.add_argument("--sweeps", type=int, default=100)
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--append", action="store_true", help="add the tables to the Markdown")
    a = ap.parse_args(argv)
    L = (
        []
        if a.append
        else [
            "# Force network ensemble: the paper scene's jobs with the pilot re-rounding",
            "",
            f"Rule `fne`'s settings: 4 chains x {a.sweeps} sweeps, burn-in 0.5, thin 5, seed = "
            "the packing's; `reround_sweeps` = P re-rounds the frame after P pilot sweeps per "
            "chain (P = 0: today's sampler). CPU seconds on a shared 2-core machine (low "
            "priority). " + NOTE,
        ]
    )
    L += ["", "    python perf/bench_fne_rounding_jobs.py " + " ".join(argv or sys.argv[1:]), ""]
    scene = {}
    for p in a.reround:
        runs, seeds = [], []
        L += [
            f"## reround_sweeps = {p}",
            "",
            "| packing | k | max R-hat | max tau_int | min ESS | CPU s: setup, sampling |",
            "|---|---|---|---|---|---|",
        ]
        worst = []
        for path in a.packings:
            seed = int(re.search(r"(\d+)\.h5$", path).group(1))
            s = FNESettings(
                n_chains=4, n_sweeps=a.sweeps, burn_in=0.5, thin=5, seed=seed, reround_sweeps=p
            )
            run = sample_packing(read_packing(path), a.boundary_width, s, source=path)
            runs.append(run)
            seeds.append(seed)
            d = run.diagnostics
            t = run.timings
            rh = max(v["rhat"] for v in d.values())
            worst.append(rh)
            L.append(
                f"| {Path(path).stem} | {run.network['k']} | {rh:.2f} | "
                f"{max(v['tau_int'] for v in d.values()):.1f} | "
                f"{min(v['ess'] for v in d.values()):.1f} | "
                f"{t['matrix'] + t['basis'] + t['start']:.1f}, {t['sampling']:.1f} |"
            )
            print(L[-1], flush=True)
        L += [
            "",
            f"Largest R-hat: median {np.median(worst):.2f}, range {min(worst):.2f} to "
            f"{max(worst):.2f}.",
            "",
        ]
        scene[p] = summarise(runs, seeds)["numbers"]
    L += [
        "## The scene's numbers (all packings' snapshots pooled)",
        "",
        "mean ± Monte Carlo error (members' R-hat); last column: the difference of the last "
        "setting from the first in combined Monte Carlo errors.",
        "",
        "| quantity | "
        + " | ".join(f"reround_sweeps = {p}" for p in a.reround)
        + " | difference |",
        "|---|" + "---|" * (len(a.reround) + 1),
    ]
    for key in ("beta_mle", "sd_s"):
        for z in ("3", "4", "5", "6", "all"):
            q = f"{key}_{z}"
            cells = [scene[p].get(q) for p in a.reround]
            if any(c is None for c in cells):
                continue
            first, last = cells[0], cells[-1]
            e = np.hypot(first["mc_error"], last["mc_error"])
            L.append(
                f"| {q} | "
                + " | ".join(
                    f"{c['mean']:.4f} ± {c['mc_error']:.4f} ({c.get('rhat', float('nan')):.2f})"
                    for c in cells
                )
                + f" | {(last['mean'] - first['mean']) / e if e > 0 else float('nan'):+.1f} |"
            )
    L.append("")
    OUT.write_text((OUT.read_text() if a.append and OUT.exists() else "") + "\n".join(L))
    print("\n".join(L))


if __name__ == "__main__":
    main()
