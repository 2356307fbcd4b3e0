"""Radial moves in the force network ensemble's sampler (edwards.fne): do they make it mix?

For each value of ``--radial-every`` (coordinate steps between radial moves about the analytic
centre; 0 = the plain coordinate hit-and-run), one run of 4 chains x ``--sweeps`` sweeps of
the same packing (no burn-in, a snapshot every ``--thin`` sweeps, the same seed: the same
starts); then, as in perf/bench_fne_long.py, for each chain length n up to ``--sweeps`` the
numbers a job of n sweeps per chain would report (sweeps n/2..n kept): the largest split-R-hat
and tau_int (sweeps) over the traced scalars, the CPU time of such a job (setup + 4 n sweeps
at the run's measured cost per sweep) and beta (mle) of this packing per Z with its Monte Carlo
error. Equal CPU is read off the CPU column: a radial move costs about one coordinate step.
Writes CSV + Markdown.

    python perf/bench_fne_radial.py PACKING.h5 --sweeps 400 --radial-every 0 37 370

Timings are CPU seconds on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).parent))
from bench_fne_long import members, rows_for  # noqa: E402

from edwards.fne.chains import FNESettings, sample_packing  # noqa: E402
from edwards.formats.packing import read_packing  # noqa: E402

LENGTHS = (100, 200, 400, 800)
ZS = ("3", "4", "5", "6")


def run_variant(packing, name, every, a) -> tuple[pd.DataFrame, dict]:
    """Long-format rows (bench_fne_long.rows_for plus ``radial_every``) and the timings."""
    settings = FNESettings(
        n_chains=4, n_sweeps=a.sweeps, burn_in=0.0, thin=a.thin, seed=1, radial_every=every
    )
    run = sample_packing(
        packing,
        a.boundary_width,
        settings,
        source=name,
        log=lambda m: print(f"[radial_every={every}] {m}", flush=True),
    )
    lengths = [n for n in LENGTHS if n <= a.sweeps]
    vals, sw, ch = members(run, min(lengths))
    setup = sum(run.timings[k] for k in ("matrix", "basis", "start"))
    per_sweep = run.timings["sampling"] / (settings.n_chains * settings.n_sweeps)
    rows = []
    for n in lengths:
        rows += rows_for(run, n, vals, sw, ch, setup + settings.n_chains * n * per_sweep)
    df = pd.DataFrame(rows)
    df["radial_every"] = every
    return df, {
        "setup": setup,
        "per_sweep": per_sweep,
        "k": run.network["k"],
        "M": run.network["n_contacts"],
    }


def markdown(df, cost, a) -> str:
    ev = sorted(df.radial_every.unique())
    ns = sorted(df.sweeps_per_chain.unique())
    c0 = cost[ev[0]]
    L = [
        "# Force network ensemble: radial moves about the analytic centre",
        "",
        f"The paper scene's seed 1 packing (k = {c0['k']}, M = {c0['M']} network contacts). "
        f"Per variant one run of 4 chains (starts: the DEM's forces, the analytic centre, two "
        f"near-boundary points; seed 1) x {a.sweeps} sweeps; a job of n sweeps per chain is "
        f"read off its first n sweeps, sweeps n/2..n kept. radial_every = 0 is the plain "
        f"coordinate hit-and-run; radial_every = j adds a radial move after every j-th of "
        f"the k coordinate steps of a sweep (k // j per sweep).",
        "",
        "    python perf/bench_fne_radial.py results/paper/packings/seed1.h5 --sweeps "
        f"{a.sweeps} --radial-every {' '.join(map(str, a.radial_every))}",
        "",
        "CPU seconds on a shared machine (low priority); setup = matrix + basis + start point.",
        "",
        "## Largest split-R-hat / largest tau_int (sweeps) over the traced scalars; "
        "CPU s per packing",
        "",
        "| radial_every | radial moves per sweep | setup CPU s | ms per sweep | "
        + " | ".join(f"n = {n}" for n in ns)
        + " |",
        "|---|---|---|---|" + "---|" * len(ns),
    ]
    tr = df[df.kind == "traced"]
    for e in ev:
        cells = []
        for n in ns:
            r = tr[(tr.radial_every == e) & (tr.sweeps_per_chain == n)]
            cells.append(f"{r.rhat.max():.2f} / {r.tau_int.max():.0f} / {r.cpu_s.iloc[0]:.0f} s")
        per = c0["k"] // e if e else 0
        L.append(
            f"| {e} | {per} | {cost[e]['setup']:.1f} | {1e3 * cost[e]['per_sweep']:.1f} | "
            + " | ".join(cells)
            + " |"
        )
    L += [
        "",
        "## Split-R-hat of each traced scalar at the longest n",
        "",
        "| scalar | " + " | ".join(f"radial_every = {e}" for e in ev) + " |",
        "|---|" + "---|" * len(ev),
    ]
    last = tr[tr.sweeps_per_chain == ns[-1]]
    for q in last.quantity.unique():
        L.append(
            f"| {q} | "
            + " | ".join(
                f"{last[(last.radial_every == e) & (last.quantity == q)].rhat.iloc[0]:.2f}"
                for e in ev
            )
            + " |"
        )
    L += [
        "",
        "## beta (mle) of this packing per Z (± Monte Carlo error; R-hat of the members)",
        "",
        "| radial_every | Z | " + " | ".join(f"n = {n}" for n in ns) + " |",
        "|---|---|" + "---|" * len(ns),
    ]
    es = df[df.kind == "estimate"]
    for e in ev:
        for z in ZS:
            cells = []
            for n in ns:
                r = es[
                    (es.radial_every == e)
                    & (es.quantity == f"beta_mle_{z}")
                    & (es.sweeps_per_chain == n)
                ]
                cells.append(
                    "n/a"
                    if r.empty
                    else f"{r['mean'].iloc[0]:.3f} ± "
                    f"{r.mc_error.iloc[0]:.3f} ({r.rhat.iloc[0]:.2f})"
                )
            L.append(f"| {e} | {z} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing")
    ap.add_argument("--sweeps", type=int, default=400)
    ap.add_argument("--thin", type=int, default=10)
    ap.add_argument("--radial-every", type=int, nargs="+", default=[0, 37, 370])
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--out", default=str(Path(__file__).with_suffix("")))
    ap.add_argument("--note", default="", help="a paragraph appended to the Markdown")
    a = ap.parse_args(argv)
    packing = read_packing(a.packing)
    frames, cost = [], {}
    for e in a.radial_every:
        df, cost[e] = run_variant(packing, Path(a.packing).name, e, a)
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    df.to_csv(a.out + ".csv", index=False, float_format="%.6g")
    md = markdown(df, cost, a)
    Path(a.out + ".md").write_text(md + (f"\n{a.note}\n" if a.note else ""))
    print(md)


if __name__ == "__main__":
    main()
