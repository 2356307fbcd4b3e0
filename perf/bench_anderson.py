"""Anderson acceleration against the plain fixed-point iteration of the transport equation.

For the Z = 4 full fixed point (synthetic 60 deg hard-core fabric) and the mixture's full
closure (synthetic hard-core fabrics Z = 3..6 in the paper scene's proportions), solve to the
workflow's tolerances (L1 < 1e-6, parameters < 1e-5) and to a tight reference (1e-8 / 1e-7),
plainly and with :class:`edwards.transport.acceleration.Anderson`; the table lists iterations,
CPU seconds and how far sigma and beta (mle) sit from the tight Anderson solve. Writes
``STEM.csv`` and ``STEM.md``.

    python perf/bench_anderson.py                     # a few minutes on one core
    python perf/bench_anderson.py --fabrics 20000 --loads 128

CPU seconds on a shared machine: a benchmark, never a test (the equality of the two fixed
points is tested in ``tests/test_transport_numerics.py``).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards import transport as tr
from edwards.transport import mixture

SEPARATIONS = {3: 60.0, 4: 50.0, 5: 40.0, 6: 30.0}
FRACTIONS = {3: 0.26, 4: 0.43, 5: 0.26, 6: 0.05}
TOLERANCES = {"workflow": (1e-6, 1e-5), "tight": (1e-8, 1e-7)}


def _z4(theta, n_loads, acc, tol):
    r = tr.solve(
        theta,
        1.0,
        mode="full",
        n_loads=n_loads,
        max_iterations=400,
        tolerance_l1=tol[0],
        tolerance_params=tol[1],
        acceleration=acc,
        grids={"pool_angles": True},
    )
    return r.converged, r.iterations, {4: (r.sigma["mle"], r.beta["mle"])}


def _mix(fabrics, n_loads, acc, tol):
    r = mixture.solve_mixture(
        fabrics,
        FRACTIONS,
        closure="full",
        n_loads=n_loads,
        max_iterations=400,
        tolerance_l1=tol[0],
        tolerance_params=tol[1],
        n_bootstrap=0,
        acceleration=acc,
        grids={"pool_angles": True},
    )
    return (
        r.converged,
        r.iterations,
        {z: (p.sigma["mle"], p.beta["mle"]) for z, p in r.populations.items()},
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("bench_anderson")))
    ap.add_argument("--fabrics", type=int, default=4000)
    ap.add_argument("--mixture-fabrics", type=int, default=2000)
    ap.add_argument("--loads", type=int, default=32)
    a = ap.parse_args(argv)
    theta = tr.synthetic_fabric(a.fabrics, 60.0, tr.stream_rng(0, "fabric"))
    rng = np.random.default_rng(0)
    fabrics = {
        z: tr.synthetic_fabric(a.mixture_fabrics, s, rng, z=z) for z, s in SEPARATIONS.items()
    }
    problems = {"Z = 4 full": (_z4, theta), "mixture full": (_mix, fabrics)}
    for fn, arg in problems.values():  # compile / load the numba cache first
        fn(arg if fn is _z4 else {z: f[:50] for z, f in arg.items()}, 4, "plain", (1e-2, 1e-1))
    rows = []
    for name, (fn, arg) in problems.items():
        ref = fn(arg, a.loads, "anderson", TOLERANCES["tight"])[2]
        for tname, tol in TOLERANCES.items():
            for acc in ("plain", "anderson"):
                t0 = time.process_time()
                conv, it, vals = fn(arg, a.loads, acc, tol)
                cpu = time.process_time() - t0
                dev = max(
                    max(abs(v[0] / ref[z][0] - 1), abs(v[1] / ref[z][1] - 1))
                    for z, v in vals.items()
                )
                rows.append(
                    dict(
                        problem=name,
                        tolerance=tname,
                        l1=tol[0],
                        params=tol[1],
                        method=acc,
                        converged=conv,
                        iterations=it,
                        cpu_s=cpu,
                        cpu_per_iteration_s=cpu / max(it, 1),
                        max_rel_dev_from_tight=dev,
                    )
                )
                print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    df.to_csv(a.out + ".csv", index=False)
    with open(a.out + ".md", "w") as fh:
        fh.write(
            f"# Anderson acceleration against the plain iteration\n\n`python "
            f"perf/bench_anderson.py --fabrics {a.fabrics} --mixture-fabrics "
            f"{a.mixture_fabrics} --loads {a.loads}`: synthetic fabrics, isotropic, angle "
            f"columns pooled; `max_rel_dev_from_tight` is the largest relative distance "
            f"of sigma_mle and beta_mle (every population) from the Anderson solve at "
            f"L1 < 1e-8. CPU seconds; machine load at the end {os.getloadavg()[0]:.2f} on "
            f"{os.cpu_count()} cores.\n\n"
        )
        fh.write(df.to_markdown(index=False, floatfmt=".4g"))
        fh.write("\n")
    print(open(a.out + ".md").read())


if __name__ == "__main__":
    main()
