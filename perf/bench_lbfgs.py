"""Benchmark of the slow phase's minimiser: FIRE against L-BFGS (edwards.dem.lbfgs), side by side.

    OPENBLAS_NUM_THREADS=1 nice -n 5 python perf/bench_lbfgs.py [--sizes 4000 17000]
        [--seeds 1 2 3 4 5 6 7 8] [--pressure 1e-4] [--out perf/bench_lbfgs]
    python perf/bench_lbfgs.py --profile [--sizes 17000] [--out perf/bench_lbfgs_profile]
    python perf/bench_lbfgs.py --history [--sizes 4000] [--seeds 1 2 3 4]
        [--out perf/bench_lbfgs_history]

Every (size, seed) is packed by both minimisers in one process, one after the other (the order
alternating with the seed, so that a change of the machine's load falls on both alike), with
the certificate; the CPU seconds are ``time.process_time`` of each ``pack`` call (the machine
is shared: wall time says little). A warm-up packing of 100 grains by each minimiser runs
first, so that no timing includes compilation. Per packing: FIRE steps, L-BFGS evaluations,
force evaluations (their sum), Newton rounds, CPU seconds, blocked (max|F|/<f> and the stress
error within the criterion) and certified (lowest eigenvalue > 0), and the physics of the
interior (centres farther than 4 mean diameters from every wall): packing fraction of the
whole cell, <Z> of the non-rattlers, rattler fraction, the fractions of Z = 3, 4, 5, 6 among
non-rattlers and P_f(0) (edwards.stats.ensemble.pf_features) of the contact forces between interior
non-rattlers. The summary gives each mean with its 95% t-interval over seeds, and the ratio of
the minimisers' total CPU.

``--profile``: CPU milliseconds of one evaluation's parts on a packing's slow-phase start
state (FIRE at the target to max|F|/<f> <= 1e-2): the force kernel, L-BFGS's two history
passes for several history lengths and precisions, and a whole FIRE step.

``--history``: the slow phase alone, from each seed's slow-phase start state, to max|F|/<f>
<= 1e-4 and |P/p - 1| <= 1e-3 (L-BFGS's hand-over), by FIRE and by L-BFGS with history
lengths m = 3, 5, 10 in float32 and float64: force evaluations and CPU seconds, to choose m
and the precision by measurement.

Writes ``<out>.csv`` and ``<out>.md``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pandas as pd
from scipy import stats

from edwards import dem
from edwards.base.atomic import write_text
from edwards.tables.loads import boundary_length, interior_mask
from edwards.stats.ensemble import pf_features

MINIMISERS = ("fire", "lbfgs")
BOUNDARY_WIDTH = 4.0


def physics(packing) -> dict:
    """The interior physics of one packing (module docstring)."""
    a = packing.attrs
    inner = interior_mask(
        packing.positions, packing.walls, boundary_length(packing.radii, BOUNDARY_WIDTH)
    )
    ratt = packing.rattler
    keep = inner & ~ratt
    z = packing.z[keep]
    out = dict(
        phi=a["packing_fraction"],
        mean_z=float(z.mean()),
        rattler_fraction=float(ratt[inner].mean()),
        n_rattlers=int(ratt.sum()),
    )
    for k in (3, 4, 5, 6):
        out[f"z{k}"] = float(np.mean(z == k))
    pair = packing.contact_j >= 0
    ci, cj = packing.contact_i[pair], packing.contact_j[pair]
    both = keep[ci] & keep[cj] & (packing.contact_overlap[pair] > a["contact_threshold"])
    out["pf0"] = pf_features(packing.contact_force[pair][both])["p0"]
    return out


def one(n, seed, pressure, minimiser) -> dict:
    t = time.process_time()
    res = dem.pack(n, 1.0, 1.5, pressure, seed, minimiser=minimiser)
    cpu = time.process_time() - t
    a = res.packing.attrs
    row = dict(
        n_grains=n,
        seed=seed,
        minimiser=minimiser,
        cpu_seconds=round(cpu, 2),
        fire_steps=int(a["fire_steps"]),
        lbfgs_evaluations=int(a["lbfgs_evaluations"]),
        force_evaluations=int(a["fire_steps"]) + int(a["lbfgs_evaluations"]),
        newton_rounds=int(a["newton_steps"]),
        blocked=bool(
            a["max_force_ratio"] <= a["force_tolerance"]
            and abs(a["pressure"] / pressure - 1) <= a["pressure_tolerance"]
        ),
        certified=bool(res.eigenvalues.size > 0 and res.eigenvalues[0] > 0),
        max_force_ratio=float(a["max_force_ratio"]),
        lowest_eigenvalue=float(a["lowest_eigenvalue"]),
        certificate_seconds=round(float(a["certificate_seconds"]), 2),
    )
    row.update(physics(res.packing))
    return row


def ci95(v) -> tuple[float, float]:
    """Mean and half-width of the 95% t-interval of the values ``v`` over seeds."""
    v = np.asarray(v, float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))


SUMMARY = [
    ("cpu_seconds", "CPU s", "{:.1f}"),
    ("force_evaluations", "force evaluations", "{:.0f}"),
    ("fire_steps", "FIRE steps", "{:.0f}"),
    ("lbfgs_evaluations", "L-BFGS evaluations", "{:.0f}"),
    ("newton_rounds", "Newton rounds", "{:.2f}"),
    ("phi", "φ", "{:.5f}"),
    ("mean_z", "⟨Z⟩ non-rattlers", "{:.4f}"),
    ("rattler_fraction", "rattler fraction", "{:.4f}"),
    ("z3", "Z = 3", "{:.4f}"),
    ("z4", "Z = 4", "{:.4f}"),
    ("z5", "Z = 5", "{:.4f}"),
    ("z6", "Z = 6", "{:.4f}"),
    ("pf0", "P_f(0)", "{:.3f}"),
]


def summary_md(df: pd.DataFrame) -> str:
    lines = []
    for n, g in df.groupby("n_grains"):
        by = {m: g[g.minimiser == m].sort_values("seed") for m in MINIMISERS}
        seeds = len(by["fire"])
        tot = {m: by[m].cpu_seconds.sum() for m in MINIMISERS}
        ok = {m: f"{int((by[m].blocked & by[m].certified).sum())}/{len(by[m])}" for m in MINIMISERS}
        lines += [
            f"### N = {n:,}, {seeds} seeds",
            "",
            f"Total CPU of the packs: FIRE {tot['fire']:.1f} s, L-BFGS {tot['lbfgs']:.1f} s "
            f"(FIRE / L-BFGS = {tot['fire'] / tot['lbfgs']:.2f}); blocked and certified: "
            f"FIRE {ok['fire']}, L-BFGS {ok['lbfgs']}.",
            "",
            "| quantity (mean ± 95% half-width over seeds) | FIRE | L-BFGS | overlap |",
            "|---|---|---|---|",
        ]
        for col, name, fmt in SUMMARY:
            (mf, hf), (ml, hl) = ci95(by["fire"][col]), ci95(by["lbfgs"][col])
            overlap = "yes" if abs(mf - ml) <= hf + hl else "no"
            lines.append(
                f"| {name} | {fmt.format(mf)} ± {fmt.format(hf)} | "
                f"{fmt.format(ml)} ± {fmt.format(hl)} | {overlap} |"
            )
        lines.append("")
    return "\n".join(lines)


def slow_phase_start(n, seed, pressure):
    """The protocol's state where the slow phase starts: FIRE down the ladder and at the
    target to max|F|/<f> <= RUNG_FORCE_TOL. Returns the run (protocol._Run)."""
    from edwards.dem import protocol as pr
    from edwards.dem.deposit import deposit, draw_radii

    rng = np.random.default_rng(seed)
    r0 = draw_radii(n, 1.0, 1.5, rng)
    x, cell, order = deposit(r0, pr.PHI_START, rng)
    loading = dem.DemSpec(n, 1.0, 1.5, pressure).loading()
    run = pr._Run(
        x, r0[order], cell, loading, seed, 0.5, pr.SKIN, 3_000_000, lambda line: None, 1e9
    )
    for p in [p for p in pr.LADDER if p > 3 * pressure] + [pressure]:
        pr._relax(run, loading.at(p), pr.RUNG_FORCE_TOL, pr.RUNG_PRESSURE_TOL)
    return run


def _min_cpu(fn, reps, rounds=5):
    best = np.inf
    for _ in range(rounds):
        t = time.process_time()
        for _ in range(reps):
            fn()
        best = min(best, (time.process_time() - t) / reps)
    return best


def profile(n, seed, pressure) -> pd.DataFrame:
    """CPU ms of an evaluation's parts at the slow phase's start (module docstring)."""
    from edwards.dem import lbfgs
    from edwards.dem.fire import FireParams, run_fire

    run = slow_phase_start(n, seed, pressure)
    x, r0, cell = run.x.copy(), run.r0, run.cell()
    s = run.scale
    nl = dem.NeighbourList.build(x, s * r0, cell, run.skin)
    f = np.zeros_like(x)
    nd = 2 * n + 1
    rows = []
    t_force = _min_cpu(lambda: lbfgs._energy_forces(x, r0, s, cell.hx, 1.0, nl, f), 100)
    rows.append(dict(part="force kernel (pairs + walls, with U)", ms=t_force * 1e3))
    params = FireParams.for_loading(run.loading, 0.0, 0.0, 0.5, run.skin)
    v = np.zeros_like(x)
    state = [run.state]
    xf = x.copy()

    def fire100():
        state[0] = run_fire(xf, v, f, r0, run.cell0, nl, state[0], params, 100).state

    rows.append(
        dict(part="FIRE step (forces + integrator passes)", ms=_min_cpu(fire100, 3) / 100 * 1e3)
    )
    rng = np.random.default_rng(0)
    g, gold, dvec = rng.standard_normal(nd), rng.standard_normal(nd), np.zeros(nd)
    q = np.zeros(1)
    for m in (3, 5, 10):
        for dtype in (np.float32, np.float64):
            hist = rng.standard_normal((2 * m, nd)).astype(dtype)
            dots = np.zeros(2 * m)
            cs, cy = rng.standard_normal(m) * 1e-3, rng.standard_normal(m) * 1e-3
            xx = x.copy()
            ta = _min_cpu(lambda: lbfgs._pass_a(f, g, gold, hist, 1.0, 0.0, dots), 100)
            tb = _min_cpu(
                lambda: lbfgs._pass_b(
                    xx, q, g, gold, dvec, hist, 0, 1, cs, cy, 1e-9, True, nl.x_ref
                ),
                100,
            )
            name = f"m = {m}, {np.dtype(dtype).name}"
            rows.append(dict(part=f"L-BFGS pass A (gradient, 2m dots), {name}", ms=ta * 1e3))
            rows.append(dict(part=f"L-BFGS pass B (direction, step), {name}", ms=tb * 1e3))
            rows.append(dict(part=f"L-BFGS evaluation total, {name}", ms=(t_force + ta + tb) * 1e3))
    out = pd.DataFrame(rows)
    out["ms"] = out["ms"].round(3)
    out["per_force_kernel"] = (out["ms"] / (t_force * 1e3)).round(2)
    return out


HISTORY_CONFIGS = [(m, f32) for m in (3, 5, 10) for f32 in (True, False)]


def history_rows(n, seed, pressure) -> list[dict]:
    """The slow phase alone by FIRE and by each L-BFGS configuration (module docstring)."""
    from edwards.dem import lbfgs
    from edwards.dem.fire import run_fire

    run = slow_phase_start(n, seed, pressure)
    x0, state0, s = run.x.copy(), run.state, run.scale
    state0 = state0._replace(s_ref=s)
    ftol, ptol = 1e-4, 1e-3
    rows = []
    x = x0.copy()
    nl = dem.NeighbourList.build(x, s * run.r0, run.cell(), run.skin)
    params = run.fire_params(run.loading, ftol, ptol)
    v, f = np.zeros_like(x), np.zeros_like(x)
    t = time.process_time()
    out = run_fire(x, v, f, run.r0, run.cell0, nl, state0._replace(q_dot=0.0), params, 3_000_000)
    rows.append(
        dict(
            n_grains=n,
            seed=seed,
            minimiser="fire",
            history=0,
            precision="",
            evaluations=out.steps,
            cpu_seconds=round(time.process_time() - t, 2),
            converged=out.status == 1,
            force_ratio=out.force_ratio,
        )
    )
    for m, f32 in HISTORY_CONFIGS:
        x = x0.copy()
        nl = dem.NeighbourList.build(x, s * run.r0, run.cell(), run.skin)
        prm = lbfgs.LbfgsParams(
            1.0,
            pressure,
            ftol,
            ptol,
            run.skin,
            history=m,
            max_step=lbfgs.LBFGS_MAX_STEP * run.skin,
            float32=f32,
        )
        t = time.process_time()
        out = lbfgs.run_lbfgs(x, run.r0, run.cell().hx, nl, state0, prm, 3_000_000)
        rows.append(
            dict(
                n_grains=n,
                seed=seed,
                minimiser="lbfgs",
                history=m,
                precision="float32" if f32 else "float64",
                evaluations=out.evaluations,
                cpu_seconds=round(time.process_time() - t, 2),
                converged=out.status == 1,
                force_ratio=out.force_ratio,
                backtracks=out.backtracks,
                resets=out.resets,
            )
        )
    return rows


def history_md(df: pd.DataFrame, args, load) -> str:
    lines = [
        "# The slow phase alone: FIRE and L-BFGS by history length and precision",
        "",
        f"`OPENBLAS_NUM_THREADS=1 nice -n 5 python perf/bench_lbfgs.py --history --sizes "
        f"{' '.join(map(str, args.sizes))} --seeds {' '.join(map(str, args.seeds))}` "
        f"(load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end). "
        "From each seed's slow-phase start (FIRE at the target to max|F|/<f> <= 1e-2) to "
        "max|F|/<f> <= 1e-4, |P/p - 1| <= 1e-3; CPU seconds of the minimiser alone. "
        "Mean ± 95% half-width over seeds.",
        "",
    ]
    for n, g in df.groupby("n_grains"):
        lines += [
            f"## N = {n:,}, {g.seed.nunique()} seeds",
            "",
            "| minimiser | m | history | evaluations | CPU s | total CPU s | all converged |",
            "|---|---|---|---|---|---|---|",
        ]
        for (mn, m, prec), h in g.groupby(["minimiser", "history", "precision"], sort=False):
            (me, he), (mc, hc) = ci95(h.evaluations), ci95(h.cpu_seconds)
            lines.append(
                f"| {mn} | {m if m else ''} | {prec} | {me:.0f} ± {he:.0f} | "
                f"{mc:.2f} ± {hc:.2f} | {h.cpu_seconds.sum():.1f} | "
                f"{'yes' if h.converged.all() else 'no'} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4000, 17000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7, 8])
    ap.add_argument("--pressure", type=float, default=1e-4)
    ap.add_argument("--out", default="perf/bench_lbfgs")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--history", action="store_true")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    if args.history:
        rows = []
        for n in args.sizes:
            for seed in args.seeds:
                rows += history_rows(n, seed, args.pressure)
                print(pd.DataFrame(rows).tail(7).to_string(), flush=True)
                pd.DataFrame(rows).to_csv(args.out + ".csv", index=False)
        write_text(args.out + ".md", history_md(pd.DataFrame(rows), args, load) + "\n")
        return
    if args.profile:
        tabs = []
        for n in args.sizes:
            t = profile(n, args.seeds[0], args.pressure)
            t.insert(0, "n_grains", n)
            tabs.append(t)
            print(t.to_string(), flush=True)
        df = pd.concat(tabs)
        df.to_csv(args.out + ".csv", index=False)
        write_text(
            args.out + ".md",
            "# Cost of one evaluation: FIRE and L-BFGS\n\n"
            f"`python perf/bench_lbfgs.py --profile --sizes {' '.join(map(str, args.sizes))}"
            f"` (CPU ms, smallest of 5 rounds; load average {load:.1f} at the start; "
            "history vectors random, the state that of the slow phase's start).\n\n"
            + df.to_markdown(index=False)
            + "\n",
        )
        return
    for m in MINIMISERS:
        dem.pack(100, 1.0, 1.5, 1e-3, 1, minimiser=m, certify=True)
    rows = []
    for n in args.sizes:
        for seed in args.seeds:
            order = MINIMISERS if seed % 2 else MINIMISERS[::-1]
            for m in order:
                rows.append(one(n, seed, args.pressure, m))
                print(rows[-1], flush=True)
                pd.DataFrame(rows).to_csv(args.out + ".csv", index=False)
    df = pd.DataFrame(rows)
    cols = [
        "n_grains",
        "seed",
        "minimiser",
        "cpu_seconds",
        "force_evaluations",
        "fire_steps",
        "lbfgs_evaluations",
        "newton_rounds",
        "blocked",
        "certified",
        "phi",
        "mean_z",
        "n_rattlers",
        "z3",
        "z4",
        "z5",
        "pf0",
    ]
    text = (
        "# Slow phase: FIRE against L-BFGS\n\n"
        f"`OPENBLAS_NUM_THREADS=1 nice -n 5 python perf/bench_lbfgs.py --sizes "
        f"{' '.join(map(str, args.sizes))} --seeds {' '.join(map(str, args.seeds))}` "
        f"(p = {args.pressure:g}; load average {load:.1f} at the start, "
        f"{os.getloadavg()[0]:.1f} at the end; CPU seconds of each pack call, certificate "
        "included). Both minimisers start the slow phase from the same FIRE ladder; the "
        "packings are different nearby blocked states, so the physics is compared as "
        "ensembles.\n\n## Summary\n\n"
        + summary_md(df)
        + "\n## Every packing\n\n"
        + df[cols].to_markdown(index=False, floatfmt=".5g")
        + "\n"
    )
    write_text(args.out + ".md", text)


if __name__ == "__main__":
    main()
