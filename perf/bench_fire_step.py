"""FIRE steps per CPU second of the DEM kernel on blocked packings, one row per run.

    OPENBLAS_NUM_THREADS=1 nice -n 5 python perf/bench_fire_step.py --label LABEL \
        --packings seed1_4000.h5 seed1_17000.h5 [--stress-ratio 1.1] [--rounds 5] \
        [--out perf/bench_fire_step]

Times ``run_fire`` (the whole FIRE step: force kernel, integrator passes, barostat, Verlet
rebuilds) from each packing's blocked state at its own target pressure (isotropic loading; with
``--stress-ratio``, the biaxial loading at that ratio, the cell's aspect free), with the
convergence test disabled so that every step runs; CPU time of this process
(``time.process_time``), the best of ``--rounds`` rounds (the least disturbed by other jobs on
shared cores). The same
packing files go to every label, so that two versions of the kernel (e.g. the code of two
commits, each on ``PYTHONPATH``) run the same configurations; run the labels alternately, each
in its own process. Appends to ``<out>.csv`` and rewrites ``<out>.md``: all rows, then the best
per label and size side by side.

The call of the kernel is the one of the ``edwards`` on ``PYTHONPATH``: ``run_fire`` with a
:class:`~edwards.dem.Cell` and the loading's ``FireParams``; before the cell was a value
(commit 0fabf1e and earlier) it took the half side ``h`` and a pressure-only ``FireParams``,
and the biaxial loading had its own kernel (``edwards.dem.biaxial.run_fire_rect``).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards import dem

try:
    from edwards.base.atomic import write_text
    from edwards.formats.packing import read_packing
except ImportError:  # the flat modules of commit 0fabf1e and earlier
    from edwards.atomic import write_text
    from edwards.packing_io import read_packing

#: FIRE steps per round, by size (about a second of CPU per round at 18 ns per particle-step).
STEPS = {4000: 15000, 17000: 4000}


def _runner(packing, ratio):
    """A function of a step count that runs that many FIRE steps on a copy of ``packing`` at
    stress ratio ``ratio``."""
    x = packing.positions.copy()
    r0 = packing.radii.copy()
    v, f = np.zeros_like(x), np.zeros_like(x)
    skin = dem.SKIN * 2.0 * r0.min()
    p = float(packing.attrs["pressure_target"])
    walls = packing.walls
    if hasattr(dem, "Cell"):
        cell = dem.Cell.from_walls(walls)
        nl = dem.NeighbourList.build(x, r0, cell, skin)
        params = dem.FireParams.for_barostat(
            dem.Barostat.from_stress_ratio(p, ratio), 0.0, 0.0, 0.5, skin
        )
        fire, first = dem.run_fire, (x, v, f, r0, cell)
    elif ratio == 1.0:  # the kernel's call up to commit 0fabf1e
        nl = dem.NeighbourList(x, r0, float(walls[1]), skin)
        params = dem.FireParams(1.0, p, 0.0, 0.0, 0.5, skin)
        fire, first = dem.run_fire, (x, v, f, r0, float(walls[1]))
    else:  # the biaxial kernel up to commit 0fabf1e
        from edwards.dem import biaxial

        h = float(walls[1])
        nl = biaxial.neighbour_list_rect(x, r0, h, h, skin)
        params = biaxial.BiaxParams(
            1.0, p, biaxial.stress_targets(p, ratio)[2], 0.0, 0.0, 0.5, skin
        )

        def fire(*args):
            return biaxial.run_fire_rect(*args)[0]

        first = (x, v, f, r0, h)
    state = [fire(*first, nl, dem.FireState.start(0.5), params, 10).state]

    def run(steps):
        out = fire(*first, nl, state[0], params, steps)
        state[0] = out.state
        return out.steps

    return run


def measure(path: str, rounds: int, ratio: float) -> dict:
    """Best FIRE steps per CPU second over ``rounds`` rounds on the packing at ``path``."""
    pk = read_packing(path)
    n = pk.n_grains
    steps = STEPS.get(n, max(1000, int(6e7 / n)))
    run = _runner(pk, ratio)
    run(200)  # compiled kernels loaded, caches warm
    best = np.inf
    for _ in range(rounds):
        t = time.process_time()
        done = run(steps)
        best = min(best, (time.process_time() - t) / done)
    return dict(
        n_grains=n,
        stress_ratio=ratio,
        steps_per_round=steps,
        rounds=rounds,
        fire_steps_per_cpu_second=round(1.0 / best, 1),
        cpu_ns_per_particle_step=round(best / n * 1e9, 2),
        load=round(os.getloadavg()[0], 2),
    )


#: Everything from this line on in the markdown file is kept when the tables are rewritten.
NOTES_MARKER = "## Notes"


def write_tables(out: Path, df: pd.DataFrame) -> None:
    """All rows, then the best steps per second per (label, size), side by side; the file's
    notes section (if any) is kept."""
    path = out.with_suffix(".md")
    notes = ""
    if path.exists() and NOTES_MARKER in path.read_text():
        old = path.read_text()
        notes = "\n" + old[old.index(NOTES_MARKER) :]
    best = df.pivot_table(
        index=["stress_ratio", "n_grains"],
        columns="label",
        values="fire_steps_per_cpu_second",
        aggfunc="max",
    )
    text = (
        "# FIRE steps per CPU second (`python perf/bench_fire_step.py`)\n\n"
        "Best of the runs per label (each run: best of its rounds); CPU time of the "
        "measuring process, `OPENBLAS_NUM_THREADS=1`, `nice -n 5`, load = 1-minute load "
        "average at the end of the run.\n\n"
        + best.reset_index().to_markdown(index=False)
        + "\n\n## All runs\n\n"
        + df.to_markdown(index=False)
        + "\n"
        + notes
    )
    write_text(path, text)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", required=True, help="name of the kernel version measured")
    ap.add_argument("--packings", nargs="+", required=True, help="blocked packing files")
    ap.add_argument(
        "--stress-ratio",
        type=float,
        default=1.0,
        help="sigma_xx / sigma_yy of the loading (1: isotropic)",
    )
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default="perf/bench_fire_step")
    args = ap.parse_args(argv)
    out = Path(args.out)
    csv = out.with_suffix(".csv")
    rows = []
    for path in args.packings:
        rows.append(dict(label=args.label, **measure(path, args.rounds, args.stress_ratio)))
        print(rows[-1], flush=True)
    old = pd.read_csv(csv) if csv.exists() else None
    df = (
        pd.DataFrame(rows)
        if old is None
        else pd.concat([old, pd.DataFrame(rows)], ignore_index=True)
    )
    write_text(csv, df.to_csv(index=False))
    write_tables(out, df)


if __name__ == "__main__":
    main()
