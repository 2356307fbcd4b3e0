"""Where the force network ensemble's chains sit radially, and what a radial move changes.

On one packing (the same network, basis, centre and starts as edwards.fne.chains.sample_packing
with seed 1), each of the 4 chains (the DEM's forces, the analytic centre, two near-boundary
points) is run ``--sweeps`` sweeps with radial_every = 0 (plain coordinate hit-and-run) and
with ``--radial-every``; after chosen sweeps the radius |y| of the state in the rounded frame
(y = 0 at the centre; the Dikin ellipsoid is |y| <= 1) is recorded. Then, at every chain's
final state, ``--draws`` radial moves (edwards.fne.sampler.radial_kernel) are applied to
copies of it: the quantiles of the new radius over the old, r'/r, which for the uniform
measure are those of R(u)/r times Beta(k, 1) (mean 1 - 1/(k + 1) of R(u)). Writes Markdown.

    python perf/bench_fne_radius.py PACKING.h5 --sweeps 100 --radial-every 37

Timings are CPU seconds on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from edwards.fne import basis, sampler
from edwards.fne.chains import FNESettings, Tracer, _starts
from edwards.fne.loads import LoadOperator
from edwards.fne.network import build_network
from edwards.formats.packing import read_packing

AT = (1, 5, 10, 25, 50, 100, 200, 400)


def frame(packing, width: float, settings: FNESettings):
    """(rounding, start names, start ys) exactly as sample_packing draws them."""
    rng = np.random.default_rng(int(settings.seed))
    net = build_network(packing)
    op = LoadOperator.of(packing, width)
    Tracer(op, net.contact, rng)  # consumes the tracer's random functional
    rounding = sampler.Rounding.of(net.dem_force, basis.null_space(net, rng))
    names, ys = _starts(rounding, net, settings, rng)
    return rounding, names, ys


def radii(rounding, y, n: int, every: int, rng) -> tuple[dict, np.ndarray]:
    """{sweep: |y|} after the sweeps of AT up to n, and the final y."""
    out, done = {0: float(np.linalg.norm(y))}, 0
    for s in (a for a in AT if a <= n):
        _, y = sampler.run_sweeps(rounding, y, s - done, rng, radial_every=every)
        out[s], done = float(np.linalg.norm(y)), s
    return out, y


def radial_ratios(rounding, y, draws: int, rng) -> np.ndarray:
    """r'/r of ``draws`` independent radial moves from the state y."""
    r0 = np.linalg.norm(y)
    out = np.empty(draws)
    for i in range(draws):
        f, yy = rounding.point(y), y.copy()
        sampler.radial_kernel(f, yy, rounding.centre, rng.random())
        out[i] = np.linalg.norm(yy) / r0
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing")
    ap.add_argument("--sweeps", type=int, default=100)
    ap.add_argument("--radial-every", type=int, default=37)
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--out", default=str(Path(__file__).with_suffix(".md")))
    a = ap.parse_args(argv)
    settings = FNESettings(n_chains=4, n_sweeps=max(a.sweeps, 4), burn_in=0.0, thin=1, seed=1)
    t0 = time.process_time()
    rounding, names, ys = frame(read_packing(a.packing), a.boundary_width, settings)
    t_setup = time.process_time() - t0
    at = [s for s in (0,) + AT if s <= a.sweeps]
    L = [
        "# Force network ensemble: the chains' radius in the rounded frame",
        "",
        f"The paper scene's seed 1 packing, k = {rounding.k}; the starts of "
        f"edwards.fne.chains.sample_packing with seed 1. |y| of each chain's state after n "
        f"sweeps (the Dikin ellipsoid of the analytic centre is |y| <= 1), plain and with a "
        f"radial move every {a.radial_every} coordinate steps.",
        "",
        f"    python perf/bench_fne_radius.py results/paper/packings/seed1.h5 --sweeps "
        f"{a.sweeps} --radial-every {a.radial_every} --draws {a.draws}",
        "",
        "| chain (start) | radial_every | " + " | ".join(f"n = {s}" for s in at) + " |",
        "|---|---|" + "---|" * len(at),
    ]
    finals, t0 = [], time.process_time()
    for every in (0, a.radial_every):
        rng = np.random.default_rng(100 + every)
        for c, (name, y) in enumerate(zip(names, ys)):
            r, yf = radii(rounding, y, a.sweeps, every, rng)
            finals.append((c, name, every, yf))
            L.append(f"| {c} ({name}) | {every} | " + " | ".join(f"{r[s]:.1f}" for s in at) + " |")
    t_chain = time.process_time() - t0
    L += [
        "",
        f"## r'/r of {a.draws} radial moves from each chain's final state",
        "",
        "| chain (start) | radial_every of the run | 5% | 50% | 95% | mean |r'/r - 1| |",
        "|---|---|---|---|---|---|",
    ]
    rng = np.random.default_rng(7)
    for c, name, every, yf in finals:
        q = radial_ratios(rounding, yf, a.draws, rng)
        L.append(
            f"| {c} ({name}) | {every} | {np.quantile(q, 0.05):.4f} | "
            f"{np.median(q):.4f} | {np.quantile(q, 0.95):.4f} | "
            f"{np.mean(np.abs(q - 1)):.4f} |"
        )
    L += ["", f"CPU s: setup {t_setup:.1f}, chains {t_chain:.1f} (shared machine)."]
    Path(a.out).write_text("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
