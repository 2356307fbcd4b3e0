"""Screen FIRE settings by FIRE steps to blocked (a count that does not depend on the load).

    python perf/fire_screen.py [--n 4000] [--seeds 1 2 3 4 5 6] [--dt 0.57]
                               [--tuning '{"q_factor": 3.0}'] [--ladder 1e-2 1e-3]
                               [--rung-force-tol 1e-2]

Packs each seed (certificate off) with the given largest time step, pressure ladder and
FIRE 2.0 parameters / barostat inertia (``FireParams`` fields n_delay, f_inc, f_dec, alpha0,
f_alpha, q_factor, set through ``edwards.dem.protocol.FIRE_TUNING``), and prints one JSON line
per seed: FIRE steps, Newton rounds, FIRE restarts, packing fraction, CPU seconds, steps per
stage and the steps at the target pressure until max|F|/<f> first fell below 1e-1 ... 1e-4
(FIRE runs in sub-chunks of 500 steps for this; the trajectory is the same as in one call).
"""

from __future__ import annotations

import argparse
import json
import time

from edwards import dem
from edwards.dem import protocol

THRESHOLDS = (1e-1, 1e-2, 1e-3, 1e-4)


def traced_run_fire(trace):
    """``run_fire`` in sub-chunks of 500 steps, appending (p_target, total steps, ratio)."""
    run_fire = protocol.run_fire

    def run(x, v, f, r0, cell0, nl, state, params, max_steps):
        done = 0
        while True:
            out = run_fire(x, v, f, r0, cell0, nl, state, params, min(500, max_steps - done))
            done += out.steps
            state = out.state
            trace.append((params.p_target, int(state.steps), out.force_ratio))
            if out.status != 0 or done >= max_steps:
                return out._replace(steps=done)

    return run


def summary(trace, pressure):
    """Steps per stage and steps at the target until max|F|/<f> first fell below each
    threshold."""
    ends, starts, before = {}, {}, 0
    for p, steps, _ in trace:
        if p not in starts:
            starts[p] = before
        ends[p] = before = steps
    stage_steps, last = [], 0
    for p in ends:
        stage_steps.append(ends[p] - last)
        last = ends[p]
    reach = {}
    for p, steps, ratio in trace:
        for thr in THRESHOLDS:
            if p == pressure and thr not in reach and ratio <= thr:
                reach[f"{thr:g}"] = steps - starts[p]
    return stage_steps, reach


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--pressure", type=float, default=1e-4)
    ap.add_argument("--dt", type=float, default=dem.protocol.DT_MAX)
    ap.add_argument("--tuning", default="{}", help="JSON of FireParams fields")
    ap.add_argument("--ladder", type=float, nargs="*", default=list(dem.LADDER))
    ap.add_argument(
        "--rung-force-tol",
        type=float,
        default=protocol.RUNG_FORCE_TOL,
        help="max|F|/<f> that ends each ladder rung above the target",
    )
    a = ap.parse_args()
    protocol.FIRE_TUNING.update(json.loads(a.tuning))
    protocol.RUNG_FORCE_TOL = a.rung_force_tol
    trace = []
    protocol.run_fire = traced_run_fire(trace)
    total = 0
    for seed in a.seeds:
        trace.clear()
        t = time.process_time()
        res = dem.pack(
            a.n, 1.0, 1.5, a.pressure, seed, dt_max=a.dt, ladder=tuple(a.ladder), certify=False
        )
        at = res.packing.attrs
        stages, reach = summary(trace, a.pressure)
        total += at["fire_steps"]
        print(
            json.dumps(
                dict(
                    seed=seed,
                    fire_steps=at["fire_steps"],
                    newton_rounds=at["newton_steps"],
                    restarts=res.fire_restarts,
                    phi=round(at["packing_fraction"], 5),
                    cpu_seconds=round(time.process_time() - t, 1),
                    stage_steps=stages,
                    target_steps_to=reach,
                )
            ),
            flush=True,
        )
    print(
        f"total FIRE steps {total} (n = {a.n}, dt_max = {a.dt}, tuning {a.tuning}, "
        f"ladder {a.ladder}, rung force tolerance {a.rung_force_tol:g})"
    )


if __name__ == "__main__":
    main()
