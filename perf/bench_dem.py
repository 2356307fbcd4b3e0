"""Benchmark of the DEM engine: seconds to a blocked state, FIRE steps, ns per particle-step.

    python perf/bench_dem.py [--sizes 1000 4000 17000] [--seeds 1 2] [--pressure 1e-4]
                             [--out perf/results/dem]
    python perf/bench_dem.py --certificate PACKING.h5 [--repeats 3] [--out OUT]

Writes ``<out>.csv`` and ``<out>.md``. Numba kernels are cached on disk, and a warm-up packing
of 100 grains runs first so that no timing includes compilation. ns per particle-step is the
whole time of `pack` (FIRE, list rebuilds, Newton polish; the Hessian certificate excluded)
divided by N x FIRE steps, in wall time and in CPU time of this process (the two differ when
other jobs share the cores); the pure FIRE step cost is measured separately on the finished
packing, and the certificate's seconds on it too.
"""

from __future__ import annotations

import argparse
import importlib
import time
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.sparse.linalg as spla

from edwards import dem
from edwards.base.atomic import write_text
from edwards.formats.packing import read_packing


def fire_step_ns(packing, steps=5000):
    """CPU ns per particle-step of the FIRE kernel (public ``run_fire``) on a blocked packing,
    with the convergence test disabled so that every step runs."""
    x = packing.positions.copy()
    r0 = packing.radii.copy()
    cell = dem.Cell.from_walls(packing.walls)
    v, f = np.zeros_like(x), np.zeros_like(x)
    skin = dem.SKIN * r0.min() * 2
    nl = dem.NeighbourList.build(x, r0, cell, skin)
    params = _isotropic_params(packing.attrs["pressure_target"], skin)
    state = dem.run_fire(x, v, f, r0, cell, nl, dem.FireState.start(0.5), params, 10).state
    t = time.process_time()
    out = dem.run_fire(x, v, f, r0, cell, nl, state, params, steps)
    return (time.process_time() - t) / max(out.steps, 1) / x.shape[0] * 1e9


def _isotropic_params(pressure, skin):
    """FIRE settings at the isotropic loading with the convergence test disabled."""
    return dem.FireParams.for_barostat(dem.Barostat.isotropic(pressure), 0.0, 0.0, 0.5, skin)


def certificate_seconds(packing):
    """CPU seconds of the stability certificate of a finished packing."""
    c = dem.contact_list(packing.positions, packing.radii, dem.Cell.from_walls(packing.walls))
    t = time.process_time()
    dem.stability_eigenvalues(packing.n_grains, c, packing.rattler)
    return time.process_time() - t


def _min_cpu(fn, reps, rounds=7):
    """Smallest CPU seconds per call of ``fn`` over ``rounds`` rounds of ``reps`` calls (the
    least disturbed by other jobs on shared cores)."""
    best = np.inf
    for _ in range(rounds):
        t = time.process_time()
        for _ in range(reps):
            fn()
        best = min(best, (time.process_time() - t) / reps)
    return best


def profile(n, seed, pressure):
    """Where the time of one FIRE step goes at N = n, and how often the list is rebuilt.

    Runs ``pack`` (certificate excluded) for the step and rebuild counts, then measures on the
    finished packing, as the smallest of several rounds: the force kernel alone
    (``forces_on_list``: zeroing, pair loop, walls, max|F|), a whole FIRE step without
    convergence test (``run_fire``; the integrator passes and pressure control are the
    difference) and one Verlet-list build (``NeighbourList``), all in CPU ns per particle.
    """
    c = time.process_time()
    res = dem.pack(n, 1.0, 1.5, pressure, seed, certify=False)
    cpu = time.process_time() - c
    pk = res.packing
    x, r0, cell = pk.positions.copy(), pk.radii.copy(), dem.Cell.from_walls(pk.walls)
    skin = dem.SKIN * 1.0
    nl = dem.NeighbourList.build(x, r0, cell, skin)
    f, v = np.zeros_like(x), np.zeros_like(x)
    params = _isotropic_params(pressure, skin)
    state = [dem.run_fire(x, v, f, r0, cell, nl, dem.FireState.start(0.5), params, 10).state]

    def step100():
        state[0] = dem.run_fire(x, v, f, r0, cell, nl, state[0], params, 100).state

    t_force = _min_cpu(lambda: dem.forces_on_list(x, r0, 1.0, cell, nl, f), 200)
    t_step = _min_cpu(step100, 5) / 100
    t_build = _min_cpu(lambda: dem.NeighbourList.build(x, r0, cell, skin), 10)
    steps, rebuilds = pk.attrs["fire_steps"], res.fire_rebuilds
    per = 1e9 / n
    rows = [
        dict(part="force kernel", ns_per_particle_step=t_force * per),
        dict(
            part="integrator passes + pressure control",
            ns_per_particle_step=(t_step - t_force) * per,
        ),
        dict(
            part="Verlet-list rebuilds (amortised)",
            ns_per_particle_step=rebuilds * t_build / steps * per,
        ),
    ]
    total = sum(r["ns_per_particle_step"] for r in rows)
    for r in rows:
        r["share"] = f"{r['ns_per_particle_step'] / total:.0%}"
        r["ns_per_particle_step"] = round(r["ns_per_particle_step"], 1)
    rows.append(dict(part="FIRE step total", ns_per_particle_step=round(total, 1), share="100%"))
    info = dict(
        n_grains=n,
        seed=seed,
        fire_steps=steps,
        rebuilds=rebuilds,
        steps_per_rebuild=round(steps / max(rebuilds, 1)),
        pairs_in_list=int(nl.m[0]),
        ms_per_rebuild=round(t_build * 1e3, 2),
        pack_cpu_seconds=round(cpu, 1),
        pack_cpu_ns_per_particle_step=round(cpu / steps * per, 1),
    )
    return pd.DataFrame(rows), info


def certificate_methods(path, repeats=3):
    """CPU seconds and eigenvalues of the certificate of one packing file, by the general
    method (shift -1e-3 mean|H_ii|, the certificate before the fast path) and the fast path
    (inertia-checked shift just below zero), alternating."""
    cert = importlib.import_module("edwards.dem.certificate")  # its constants
    pk = read_packing(path)
    c = dem.contact_list(pk.positions, pk.radii, dem.Cell.from_walls(pk.walls))
    H = dem.hessian_from_contacts(pk.n_grains, c, ~pk.rattler).tocsc()
    v0 = np.random.default_rng(0).standard_normal(H.shape[0])

    def general():
        shift = cert.FAR_SHIFT * abs(H.diagonal()).mean()
        return np.sort(
            spla.eigsh(H, k=6, sigma=shift, which="LM", v0=v0, return_eigenvectors=False)
        )

    rows = []
    for rep in range(repeats):
        for name, fn in (
            ("general (before)", general),
            ("inertia + near shift (after)", lambda: dem.lowest_eigenvalues(H)),
        ):
            t = time.process_time()
            w = time.perf_counter()
            ev = fn()
            cpu = round(time.process_time() - t, 2)
            rows.append(
                dict(
                    method=name,
                    repeat=rep,
                    cpu_seconds=cpu,
                    wall_seconds=round(time.perf_counter() - w, 2),
                    lowest=f"{ev[0]:.15e}",
                    sixth=f"{ev[5]:.15e}",
                )
            )
            print(rows[-1], flush=True)
    return pd.DataFrame(rows), H.shape[0]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 4000, 17000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--pressure", type=float, default=1e-4)
    ap.add_argument("--out", default="perf/results/dem")
    ap.add_argument("--certificate", help="time the certificate methods on this packing file")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--profile", action="store_true", help="time breakdown of one packing per size and seed"
    )
    args = ap.parse_args(argv)
    if args.profile:
        dem.pack(100, 1.0, 1.5, 1e-3, 0)
        text = []
        for n in args.sizes:
            for seed in args.seeds:
                df, info = profile(n, seed, args.pressure)
                text += [
                    ", ".join(f"{k} = {v}" for k, v in info.items()),
                    "",
                    df.to_markdown(index=False),
                    "",
                ]
                print("\n".join(text[-4:]), flush=True)
        write_text(Path(args.out).with_suffix(".md"), "\n".join(text))
        return
    if args.certificate:
        df, dim = certificate_methods(args.certificate, args.repeats)
        write_text(
            Path(args.out).with_suffix(".md"),
            df.to_markdown(index=False, disable_numparse=True) + "\n",
        )
        return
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
            rows.append(
                dict(
                    n_grains=n,
                    seed=seed,
                    pressure=args.pressure,
                    seconds=round(seconds, 2),
                    cpu_seconds=round(cpu, 2),
                    fire_steps=a["fire_steps"],
                    newton_rounds=a["newton_steps"],
                    ns_per_particle_step=round(seconds / a["fire_steps"] / n * 1e9, 1),
                    cpu_ns_per_particle_step=round(cpu / a["fire_steps"] / n * 1e9, 1),
                    fire_kernel_ns=round(fire_step_ns(res.packing), 1),
                    certificate_cpu_seconds=round(certificate_seconds(res.packing), 2),
                    packing_fraction=round(a["packing_fraction"], 4),
                    max_force_ratio=f"{a['max_force_ratio']:.2e}",
                )
            )
            print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out.with_suffix(".csv"), df.to_csv(index=False))
    write_text(out.with_suffix(".md"), df.to_markdown(index=False) + "\n")
    print(df.to_string(index=False))


if __name__ == "__main__":
    main()
