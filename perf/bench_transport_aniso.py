"""One anisotropic transport solve on a scene's DEM fabric, with its per-iteration history.

    python perf/bench_transport_aniso.py results/paper/tables/ensemble.h5 1.5 full \
        [--n-fabrics 20000] [--n-loads 128] [--max-iterations 200] [--relaxation 1.0]

Prints one line per iteration (the solver's history) and a summary line ``RESULT``:
converged, iterations, wall seconds, achieved ratio, sigma and beta (mle, lsq_log), lambda_x,
the mean force (scaling identity). The fabric is the seeded subsample the theory rule uses
(``stream_rng(0, "fabric")``). Results: perf/bench_transport_aniso.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from edwards import transport


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ensemble")
    ap.add_argument("ratio", type=float)
    ap.add_argument("mode", choices=transport.MODES)
    ap.add_argument("--n-fabrics", type=int, default=20000)
    ap.add_argument("--n-loads", type=int, default=128)
    ap.add_argument("--max-iterations", type=int, default=200)
    ap.add_argument("--relaxation", type=float, default=transport.RELAXATION)
    a = ap.parse_args(argv)
    theta = transport.read_fabric(a.ensemble)
    n = min(a.n_fabrics, theta.shape[0])
    idx = np.sort(transport.stream_rng(0, "fabric").choice(theta.shape[0], size=n, replace=False))
    t0 = time.time()
    r = transport.solve(
        theta[idx],
        a.ratio,
        mode=a.mode,
        n_loads=a.n_loads,
        seed=0,
        max_iterations=a.max_iterations,
        relaxation=a.relaxation,
    )
    wall = time.time() - t0
    h = r.history
    for i in range(len(h["l1"])):
        print(i, " ".join(f"{k}={h[k][i]:.5g}" for k in h))
    print(
        f"RESULT ratio={a.ratio} mode={a.mode} converged={r.converged} "
        f"iterations={r.iterations} wall_s={wall:.1f} achieved={r.ratio_achieved:.10g} "
        f"sigma_mle={r.sigma['mle']:.4f} beta_mle={r.beta['mle']:.4f} "
        f"beta_lsq_log={r.beta['lsq_log']:.3f} lambda_x={r.lambda_x:.4f} "
        f"mean_force={h['mean_force'][-1]:.4f}"
    )


if __name__ == "__main__":
    main()
