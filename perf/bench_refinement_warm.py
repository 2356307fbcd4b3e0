"""The refinement variants from a cold start (the flat measure) against a warm start (the
base's converged log density, re-binned onto the variant's force grid).

For the Z = 4 solver (synthetic 60 deg hard-core fabric; ``full`` with Anderson acceleration,
``separable`` plainly) and the mixture (synthetic hard-core fabrics Z = 3..6 in the paper
scene's proportions; closures ``full`` and ``separable``), solve the base at the workflow's
tolerances (L1 < 1e-6, parameters < 1e-5), then every refinement variant of
:data:`edwards.transport.refinement.REFINEMENTS` cold and warm. The table lists iterations,
CPU seconds and the largest relative difference of the refinement quantities (sigma mle, sd;
beta mle and the paper's estimator; every population) between the warm and the cold solve.
Writes ``STEM.csv`` and ``STEM.md``.

    python perf/bench_refinement_warm.py
    python perf/bench_refinement_warm.py --fabrics 8000 --mixture-fabrics 3000 --loads 64

CPU seconds on a shared machine: a benchmark, never a test (that warm and cold reach the same
fixed point is tested in ``tests/test_refinement_warm.py``).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards import transport as tr
from edwards.transport import mixture, refinement

SEPARATIONS = {3: 60.0, 4: 50.0, 5: 40.0, 6: 30.0}
FRACTIONS = {3: 0.26, 4: 0.43, 5: 0.26, 6: 0.05}
TIGHT = dict(
    tolerance_l1=1e-6, tolerance_params=1e-5, max_iterations=300, grids={"pool_angles": True}
)


def _z4(theta, mode, n_loads):
    """(solve(keyword arguments, warm start) -> (result, values), base keyword arguments)."""

    def run(kw, start):
        r = tr.solve(theta, 1.0, warm_start=start, **kw)
        return r, refinement._values(r)

    return run, dict(mode=mode, n_loads=n_loads, seed=0, **TIGHT)


def _mix(fabrics, closure, n_loads):
    """As :func:`_z4`, for a mixture solve."""

    def run(kw, start):
        r = mixture.solve_mixture(fabrics, FRACTIONS, warm_start=start, **kw)
        return r, refinement._mixture_values(r)

    return run, dict(closure=closure, n_loads=n_loads, seed=0, n_bootstrap=0, **TIGHT)


def _timed(run, kw, start):
    t0 = time.process_time()
    r, v = run(kw, start)
    return r, v, time.process_time() - t0


def _rows(problem, run, kw) -> list[dict]:
    """One row per variant and start: iterations, CPU seconds, warm-cold difference."""
    base, _, cpu_base = _timed(run, kw, None)
    rows = [
        dict(
            problem=problem,
            variant="base",
            start="cold",
            converged=base.converged,
            iterations=base.iterations,
            cpu_s=cpu_base,
            max_rel_warm_vs_cold=np.nan,
        )
    ]
    for name, (_, refine) in refinement.REFINEMENTS.items():
        rkw = refine(kw)
        cold, vc, cpu_c = _timed(run, rkw, None)
        hot, vh, cpu_h = _timed(run, rkw, base.final_density)
        dev = max(abs(vh[q] / vc[q] - 1) for q in vc)
        for start, r, cpu in (("cold", cold, cpu_c), ("warm", hot, cpu_h)):
            rows.append(
                dict(
                    problem=problem,
                    variant=name,
                    start=start,
                    converged=r.converged,
                    iterations=r.iterations,
                    cpu_s=cpu,
                    max_rel_warm_vs_cold=dev if start == "warm" else np.nan,
                )
            )
        print(rows[-2], rows[-1], sep="\n", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("bench_refinement_warm")))
    ap.add_argument("--fabrics", type=int, default=4000)
    ap.add_argument("--mixture-fabrics", type=int, default=1500)
    ap.add_argument("--loads", type=int, default=32)
    a = ap.parse_args(argv)
    theta = tr.synthetic_fabric(a.fabrics, 60.0, tr.stream_rng(0, "fabric"))
    rng = np.random.default_rng(0)
    fabrics = {
        z: tr.synthetic_fabric(a.mixture_fabrics, s, rng, z=z) for z, s in SEPARATIONS.items()
    }
    problems = {f"Z = 4 {m}": _z4(theta, m, a.loads) for m in ("full", "separable")}
    problems.update({f"mixture {c}": _mix(fabrics, c, a.loads) for c in ("full", "separable")})
    small = {z: f[:50] for z, f in fabrics.items()}  # compile / load the numba cache first
    tr.solve(theta[:50], 1.0, n_loads=4, max_iterations=2)
    mixture.solve_mixture(small, FRACTIONS, n_loads=4, max_iterations=2, n_bootstrap=0)
    rows = [row for name, (run, kw) in problems.items() for row in _rows(name, run, kw)]
    df = pd.DataFrame(rows)
    df.to_csv(a.out + ".csv", index=False)
    tot = df[df.variant != "base"].groupby(["problem", "start"])[["iterations", "cpu_s"]].sum()
    with open(a.out + ".md", "w") as fh:
        fh.write(
            f"# The refinement variants, cold against warm-started\n\n`python "
            f"perf/bench_refinement_warm.py --fabrics {a.fabrics} --mixture-fabrics "
            f"{a.mixture_fabrics} --loads {a.loads}`: synthetic fabrics, isotropic, angle "
            f"columns pooled, the workflow's tolerances. A warm variant starts from the "
            f"base's converged log density (re-binned onto its force grid); "
            f"`max_rel_warm_vs_cold` is the largest relative difference of the refinement "
            f"quantities (every population) between the warm and the cold solve of the "
            f"same variant, against the check's tolerance of 1e-2. CPU seconds; machine "
            f"load at the end {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores.\n\n"
        )
        fh.write(df.to_markdown(index=False, floatfmt=".4g"))
        fh.write("\n\nThe four variants together:\n\n")
        fh.write(tot.reset_index().to_markdown(index=False, floatfmt=".4g"))
        fh.write("\n")
    print(open(a.out + ".md").read())


if __name__ == "__main__":
    main()
