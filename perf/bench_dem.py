"""Benchmark of the DEM engine: seconds to a blocked state, FIRE steps, ns per particle-step.

    python perf/bench_dem.py [--sizes 1000 4000 17000] [--seeds 1 2] [--pressure 1e-4]
                             [--out perf/results/dem]

Writes ``<out>.csv`` and ``<out>.md``. Numba kernels are cached on disk, and a warm-up packing
of 100 grains runs first so that no timing includes compilation. ns per particle-step is the
whole time of `pack` (FIRE, list rebuilds, Newton polish; the Hessian certificate excluded)
divided by N x FIRE steps, in wall time and in CPU time of this process (the two differ when
other jobs share the cores); the pure FIRE step cost is measured separately on the finished
packing, and the certificate's seconds on it too.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards import dem
from edwards.atomic import write_text


def fire_step_ns(packing, steps=5000):
    """CPU ns per particle-step of the FIRE kernel (public ``run_fire``) on a blocked packing,
    with the convergence test disabled so that every step runs."""
    x = packing.positions.copy()
    r0 = packing.radii.copy()
    h = float(packing.walls[1])
    v, f = np.zeros_like(x), np.zeros_like(x)
    skin = dem.SKIN * r0.min() * 2
    nl = dem.NeighbourList(x, r0, h, skin)
    params = dem.FireParams(1.0, packing.attrs["pressure_target"], 0.0, 0.0, 0.5, skin)
    state = dem.run_fire(x, v, f, r0, h, nl, dem.FireState.start(0.5), params, 10).state
    t = time.process_time()
    out = dem.run_fire(x, v, f, r0, h, nl, state, params, steps)
    return (time.process_time() - t) / max(out.steps, 1) / x.shape[0] * 1e9


def certificate_seconds(packing):
    """CPU seconds of the stability certificate of a finished packing."""
    c = dem.contact_list(packing.positions, packing.radii, float(packing.walls[1]))
    t = time.process_time()
    dem.certificate(packing.n_grains, c, packing.rattler)
    return time.process_time() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 4000, 17000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--pressure", type=float, default=1e-4)
    ap.add_argument("--out", default="perf/results/dem")
    args = ap.parse_args(argv)
    dem.pack(100, 1.0, 1.5, 1e-3, 0)  # warm-up: load the cached kernels
    rows = []
    for n in args.sizes:
        for seed in args.seeds:
            t = time.perf_counter()
            c = time.process_time()
            res = dem.pack(n, 1.0, 1.5, args.pressure, seed, certify=False)
            seconds = time.perf_counter() - t
            cpu = time.process_time() - c
            a = res.packing.attrs
            rows.append(dict(n_grains=n, seed=seed, pressure=args.pressure,
                             seconds=round(seconds, 2), cpu_seconds=round(cpu, 2),
                             fire_steps=a["fire_steps"],
                             newton_rounds=a["newton_steps"],
                             ns_per_particle_step=round(seconds / a["fire_steps"] / n * 1e9, 1),
                             cpu_ns_per_particle_step=round(cpu / a["fire_steps"] / n * 1e9, 1),
                             fire_kernel_ns=round(fire_step_ns(res.packing), 1),
                             certificate_cpu_seconds=round(certificate_seconds(res.packing), 2),
                             packing_fraction=round(a["packing_fraction"], 4),
                             max_force_ratio=f"{a['max_force_ratio']:.2e}"))
            print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out.with_suffix(".csv"), df.to_csv(index=False))
    write_text(out.with_suffix(".md"), df.to_markdown(index=False) + "\n")
    print(df.to_string(index=False))


if __name__ == "__main__":
    main()
