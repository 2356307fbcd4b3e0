"""CPU of the paper scene's theory jobs, phase by phase: the base solve and every refinement
variant, on the scene's own inputs (its ``tables/ensemble.h5``, the theory settings recorded
in its theory files), as the theory rule runs them (``workflow/scripts/theory.py``).

Per mode, the job's steps are timed with ``time.process_time``: reading the tables and the
inputs, drawing the samples, the base solve, each refinement variant of
:data:`edwards.transport.refinement.REFINEMENTS` (with its iterations) and, for every solve,
its iterations. A small solve first compiles (or loads) the numba kernels, so compilation is
not counted. Writes ``STEM.csv`` and ``STEM.md`` (a label names the code measured).

    python perf/bench_theory_floor.py --scene-dir results/paper --label after
    python perf/bench_theory_floor.py --modes separable_by_z full_by_z --label before

CPU seconds on a shared machine: a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from edwards import transport
from edwards.formats.tables import read_tables
from edwards.transport import angles, mixture, modes, refinement

MODES = ("separable", "full", "separable_by_z", "full_by_z", "dem_p_by_z")


class Timer:
    """Wraps a solver function: records (CPU seconds, iterations) of every call."""

    def __init__(self, fn):
        self.fn, self.calls = fn, []

    def __call__(self, *a, **kw):
        t0 = time.process_time()
        r = self.fn(*a, **kw)
        self.calls.append((time.process_time() - t0, int(r.iterations), bool(r.converged)))
        return r


def _settings(scene_dir: Path, mode: str) -> dict:
    with h5py.File(scene_dir / "theory" / f"isotropic_{mode}.h5", "r") as f:
        return json.loads(f.attrs["parameters"])["theory"]


def _warm_up(mode, inputs, kw):
    """Compile (or load) the kernels on a small solve of the same kind (200 fabrics, 8 loads)."""
    small = dict(kw, n_loads=8, max_iterations=3, tolerance_l1=1e-2, tolerance_params=1e-1)
    if modes.by_z(mode):
        fab = {z: v[:200] for z, v in inputs.fabrics.items()}
        mixture.solve_mixture(fab, inputs.fractions, n_bootstrap=2, **small)
    else:
        transport.solve(inputs[:200], 1.0, **small)


def _solve_columns(calls) -> dict:
    """``<name>_s`` and ``<name>_it`` of every timed solve (the base, then the refinements)."""
    names = ["base"] + (list(refinement.REFINEMENTS) if len(calls) > 1 else [])
    out = {}
    for name, (cpu, its, conv) in zip(names, calls):
        out[f"{name}_s"] = cpu
        out[f"{name}_it"] = its if conv else f"{its} (not converged)"
    return out


def _time_by_z(mode, th, tables, ensemble, row, t0):
    """The steps of a theory job by Z: (result with its refinement record, timer)."""
    inp = mixture.inputs_from_tables(
        *tables, th["populations"], int(th["n_fabrics"]), int(th["seed"]), source=ensemble
    )
    _, grids = angles.force_table_grids(tables, False, lambda *m: None)
    kw = dict(
        closure=modes.get(mode).closure,
        n_loads=int(th["n_loads"]),
        seed=int(th["seed"]),
        max_iterations=int(th["max_iterations"]),
        tolerance_l1=float(th["tolerance_l1"]),
        tolerance_params=float(th["tolerance_params"]),
        dem_p=(inp.dem_forces, inp.dem_angles),
        n_available=inp.n_available,
        min_population=int(th["min_population"]),
        grids=grids,
    )
    row["inputs_s"] = time.process_time() - t0
    _warm_up(mode, inp, kw)
    t1 = time.process_time()
    samples = mixture.make_populations(
        inp.fabrics,
        inp.fractions,
        n_loads=kw["n_loads"],
        seed=kw["seed"],
        grids=grids,
        n_available=inp.n_available,
    )
    row["samples_s"] = time.process_time() - t1
    timer = Timer(mixture.solve_mixture)
    mixture.solve_mixture = timer
    try:
        res = mixture.solve_mixture(
            inp.fabrics,
            inp.fractions,
            **kw,
            samples=samples,
            excluded=inp.excluded,
            n_bootstrap=int(th["n_bootstrap_fabrics"]),
        )
        if kw["closure"] not in mixture.DIAGNOSTIC_CLOSURES:
            res = dataclasses.replace(
                res,
                refinement=refinement.check_mixture(
                    inp.fabrics, inp.fractions, base=res, samples=samples, **kw
                ),
            )
    finally:
        mixture.solve_mixture = timer.fn
    return res, timer


def _time_z4(mode, th, tables, ensemble, row, t0):
    """The steps of a Z = 4 theory job: (result with its refinement record, timer)."""
    rng = transport.stream_rng(int(th["seed"]), "fabric")
    theta_all = transport.read_fabric(ensemble)
    n = min(int(th["n_fabrics"]), theta_all.shape[0])
    theta = theta_all[np.sort(rng.choice(theta_all.shape[0], size=n, replace=False))]
    _, grids = angles.force_table_grids(tables, False, lambda *m: None)
    kw = dict(
        mode=mode,
        n_loads=int(th["n_loads"]),
        seed=int(th["seed"]),
        max_iterations=int(th["max_iterations"]),
        grids=grids,
        tolerance_l1=float(th["tolerance_l1"]),
        tolerance_params=float(th["tolerance_params"]),
    )
    row["inputs_s"] = time.process_time() - t0
    _warm_up(mode, theta, kw)
    t1 = time.process_time()
    samples = transport.make_samples(
        theta, n_loads=int(th["n_loads"]), seed=int(th["seed"]), grids=grids
    )
    row["samples_s"] = time.process_time() - t1
    timer = Timer(refinement.solve)
    res = timer(theta, 1.0, samples=samples, **kw)
    refinement.solve = timer
    try:
        res = dataclasses.replace(
            res, refinement=refinement.check(theta, 1.0, base=res, samples=samples, **kw)
        )
    finally:
        refinement.solve = timer.fn
    return res, timer


def run_mode(scene_dir: Path, mode: str, rows: list, label: str, write_dir=None):
    """Time one theory job's steps (a row of ``rows``); with ``write_dir``, write its base
    result with the refinement record there (to compare with the scene's theory files)."""
    th = _settings(scene_dir, mode)
    ensemble = str(scene_dir / "tables" / "ensemble.h5")
    row = dict(label=label, mode=mode)
    t0 = time.process_time()
    w0 = time.time()
    tables = read_tables(ensemble)
    res, timer = (_time_by_z if modes.by_z(mode) else _time_z4)(mode, th, tables, ensemble, row, t0)
    row.update(_solve_columns(timer.calls))
    row["total_cpu_s"] = row["inputs_s"] + row["samples_s"] + sum(c[0] for c in timer.calls)
    row["total_wall_s"] = time.time() - w0
    rows.append(row)
    print(json.dumps(row), flush=True)
    if write_dir:
        out = Path(write_dir) / f"isotropic_{mode}.h5"
        out.parent.mkdir(parents=True, exist_ok=True)
        transport.write_theory(res, out)


def summary(df: pd.DataFrame) -> list[str]:
    """Per mode: CPU of the job's steps by label (the first two labels side by side), and what
    the five jobs would take on two cores (longest job first, each on a free core)."""
    labels = list(dict.fromkeys(df["label"]))
    rows, out = [], []
    for mode in dict.fromkeys(df["mode"]):
        r = {"mode": mode}
        for lab in labels:
            sel = df[(df["mode"] == mode) & (df["label"] == lab)]
            if len(sel):
                x = sel.iloc[-1]
                var = sum(
                    float(x.get(f"{n}_s", 0) or 0)
                    for n in refinement.REFINEMENTS
                    if pd.notna(x.get(f"{n}_s"))
                )
                r[f"{lab} base it"] = x["base_it"]
                r[f"{lab} base CPU s"] = float(x["base_s"])
                r[f"{lab} variants CPU s"] = var
                r[f"{lab} job CPU s"] = float(x["total_cpu_s"])
        rows.append(r)
    out.append(pd.DataFrame(rows).to_markdown(index=False, floatfmt=".1f"))
    for lab in labels:
        cpu = sorted(df[df["label"] == lab]["total_cpu_s"].astype(float), reverse=True)
        cores = [0.0, 0.0]
        for c in cpu:
            cores[cores.index(min(cores))] += c + 4.0  # + the job's start-up (priority.py)
        out.append(
            f"\n`{lab}`: the {len(cpu)} theory jobs sum to {sum(cpu):.0f} CPU s; on 2 "
            f"free cores, longest first (plus 4 s start-up each), the theory phase takes "
            f"about {max(cores):.0f} s."
        )
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene-dir", default="results/paper")
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    ap.add_argument("--label", default="after")
    ap.add_argument("--stem", default=str(Path(__file__).with_name("bench_theory_floor")))
    ap.add_argument(
        "--write-dir", default=None, help="write every job's theory file here (default: none)"
    )
    ap.add_argument(
        "--report-only", action="store_true", help="rewrite STEM.md from STEM.csv without solving"
    )
    a = ap.parse_args()
    rows = []
    for mode in [] if a.report_only else a.modes:
        run_mode(Path(a.scene_dir), mode, rows, a.label, a.write_dir)
    df = pd.DataFrame(rows)
    csv = Path(a.stem + ".csv")
    if csv.exists() and a.report_only:
        df = pd.read_csv(csv)
    elif csv.exists():
        old = pd.read_csv(csv)
        old = old[~((old["label"] == a.label) & old["mode"].isin(a.modes))]
        df = pd.concat([old, df], ignore_index=True)
    df.to_csv(csv, index=False)
    md = [
        "# The theory jobs of the paper scene, phase by phase\n",
        "`python perf/bench_theory_floor.py --label LABEL [--modes ...]` per code version "
        "(the rows of every label are kept in the CSV; `--report-only` rewrites this file); "
        "CPU seconds (`time.process_time`) of one process, numba cache warm (a small solve "
        f"first); load average at the end {os.getloadavg()[0]:.2f} on {os.cpu_count()} "
        "cores, shared. `*_it`: fixed-point iterations of that solve; `samples_s`: the "
        "base's sample set (`loads_x2` draws its own inside its solve).\n",
        *summary(df),
        "\n## Every step\n",
        df.to_markdown(index=False, floatfmt=".4g"),
        "",
    ]
    Path(a.stem + ".md").write_text("\n".join(md))


if __name__ == "__main__":
    main()
