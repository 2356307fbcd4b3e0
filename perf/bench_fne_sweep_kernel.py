"""Force network ensemble: the coordinate sweep kernel, two passes per step against one.

The two-pass kernel (the sampler's before the fusion: per step one reduction pass over f
for the chord, then one update pass) against edwards.fne.sampler.sweep_kernel (step j's
update fused with step j + 1's reduction). Same packing setup as perf/bench_fne_rounding.py,
the same uniforms and start (a near-boundary chain start) for both; CPU seconds
(time.process_time) per sweep without tracing, the best of --repeat runs of --sweeps sweeps,
on a shared 2-core machine, low priority, one BLAS thread; and whether the two give bitwise
the same forces and coordinates.

    python perf/bench_fne_sweep_kernel.py results/paper/packings/seed1.h5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_fne_rounding import setup  # noqa: E402

from edwards.fne import sampler  # noqa: E402

OUT = Path(__file__).with_suffix(".md")


@numba.njit(cache=True, nogil=True)
def two_pass_kernel(f, y, Dt, u):  # pragma: no cover - compiled
    """The unfused sweeps (no radial move): reduction pass, then update pass, per step."""
    k, M = Dt.shape
    for s in range(u.shape[0]):
        for j in range(k):
            d = Dt[j]
            wmax, wmin = sampler._chord_reciprocals(f, d)
            lo = -1.0 / wmax if wmax > 0.0 else -1e300
            hi = -1.0 / wmin if wmin < 0.0 else 1e300
            t = lo + u[s, j] * (hi - lo)
            for m in range(M):
                f[m] += t * d[m]
            y[j] += t


def timed(fn, f0, y0, u, repeat):
    """(f, y, best CPU s per sweep) of ``repeat`` runs from (f0, y0)."""
    best = np.inf
    for _ in range(repeat):
        f, y = f0.copy(), y0.copy()
        c0 = time.process_time()
        fn(f, y, u)
        best = min(best, (time.process_time() - c0) / u.shape[0])
    return f, y, best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing")
    ap.add_argument("--sweeps", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--boundary-width", type=float, default=4.0)
    a = ap.parse_args(argv)
    net, _, _, R, _, ys, _ = setup(a.packing, a.boundary_width)
    u = np.random.default_rng(0).random((a.sweeps, R.k))
    y0 = np.asarray(ys[2], np.float64)
    f0 = R.point(y0)
    zero = np.zeros((a.sweeps, 1))
    kernels = {
        "two passes": lambda f, y, uu: two_pass_kernel(f, y, R.Dt, uu),
        "fused (sweep_kernel)": lambda f, y, uu: sampler.sweep_kernel(
            f, y, R.Dt, uu, R.centre, zero[: uu.shape[0]], 0
        ),
    }
    res = {}
    for name, fn in kernels.items():
        fn(f0.copy(), y0.copy(), u[:1])  # compiled (or loaded)
        res[name] = timed(fn, f0, y0, u, a.repeat)
    (f1, y1, c1), (f2, y2, c2) = res.values()
    same = bool(np.array_equal(f1, f2) and np.array_equal(y1, y2))
    L = [
        "# Force network ensemble: the coordinate sweep kernel, two passes against one",
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
        "    python perf/bench_fne_sweep_kernel.py " + " ".join(argv or sys.argv[1:]),
        "",
        f"{Path(a.packing).stem}: k = {net.k}, M = {net.n_contacts}; {a.sweeps} sweeps, best "
        f"of {a.repeat}.",
        "",
        "| kernel | CPU ms per sweep |",
        "|---|---|",
    ]
    L += [f"| {n} | {1e3 * r[2]:.1f} |" for n, r in res.items()]
    L += [
        "",
        f"Speed-up {c1 / c2:.2f}x; bitwise the same forces and coordinates: "
        f"{'yes' if same else 'no'}.",
    ]
    OUT.write_text("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
