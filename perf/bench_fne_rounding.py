"""Re-rounding the force network ensemble's frame by a pilot's covariance: does it mix faster?

For one packing, one setup (network, null space, analytic centre, the four starts of
edwards.fne.chains: the DEM's forces, the centre, two near-boundary points), then per variant
4 chains x ``--sweeps`` sweeps from the same starts (seed 1):

- ``plain``: coordinate hit-and-run in the Dikin frame throughout (today's sampler);
- ``reround P``: a pilot of P sweeps per chain, the frame re-rounded by the pooled, shrunk
  covariance of all chains' pilot coordinates (FNESettings.reround_sweeps = P), each chain
  continuing from its own state;
- ``random P``: the same pilot and frame, then random-direction hit-and-run in it (direction
  D' g, g standard normal; O(M k) per step against O(M) for a coordinate step), in blocks of
  steps of about the CPU of one coordinate sweep (measured), traced after every block.

As in perf/bench_fne_long.py a job of n sweeps (blocks) per chain is read off its first n,
sweeps n/2..n kept: the largest split-R-hat, tau_int and smallest ESS over the traced
scalars, the CPU time of such a job (setup + pilot + 4 n sweeps at the run's measured cost),
and, for the coordinate variants, beta (mle) and sd(s) of the packing per Z from the
snapshots with their Monte Carlo errors; for the plain run, its slowest directions
(:func:`slow_directions`). Writes CSV + Markdown (one section per packing; run
it once per packing with ``--append`` for the second).

    python perf/bench_fne_rounding.py results/paper/packings/seed1.h5 --sweeps 300
    python perf/bench_fne_rounding.py results/paper/packings/seed2.h5 --sweeps 300 --append

Timings are CPU seconds on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).parent))
from bench_fne_long import members  # noqa: E402

from edwards.fne import basis, chains, diagnostics, sampler  # noqa: E402
from edwards.fne.loads import LoadOperator  # noqa: E402
from edwards.fne.network import build_network  # noqa: E402
from edwards.formats.packing import read_packing  # noqa: E402

LENGTHS = (100, 200, 300, 400, 800)
ZS = ("3", "4", "5", "6")
OUT = Path(__file__).with_suffix("")


@numba.njit(cache=True, nogil=True)
def direction_kernel(f, dirs, u):  # pragma: no cover - compiled
    """In place: hit-and-run steps along the rows of dirs (n, M), uniforms u (n,); returns
    the steps t (n,)."""
    n, M = dirs.shape
    ts = np.empty(n)
    for j in range(n):
        d = dirs[j]
        wmax, wmin = sampler._chord_reciprocals(f, d)
        lo = -1.0 / wmax if wmax > 0.0 else -1e300
        hi = -1.0 / wmin if wmin < 0.0 else 1e300
        t = lo + u[j] * (hi - lo)
        for m in range(M):
            f[m] += t * d[m]
        ts[j] = t
    return ts


def setup(path, width):
    packing = read_packing(path)
    rng = np.random.default_rng(1)
    c0 = time.process_time()
    net = build_network(packing, source=str(path))
    op = LoadOperator.of(packing, width, source=str(path))
    tracer = chains.Tracer(op, net.contact, rng)
    B = basis.null_space(net, rng)
    rounding = sampler.Rounding.of(net.dem_force, B, source=str(path))
    base = chains.FNESettings(n_chains=4, n_sweeps=100, seed=1)
    names, ys = chains._starts(rounding, net, base, rng)
    return net, op, tracer, rounding, names, ys, time.process_time() - c0


def coordinate_run(net, op, tracer, rounding, names, ys, sweeps, pilot, thin):
    """A run of the package's sampler (chains.run_chains) with reround_sweeps = pilot."""
    burn = max(pilot, 1)
    s = chains.FNESettings(
        n_chains=4,
        n_sweeps=sweeps,
        burn_in=(burn + 0.5) / sweeps,
        thin=thin,
        seed=1,
        reround_sweeps=pilot,
    )
    rng = np.random.default_rng(100 + pilot)
    acc = [np.zeros(net.n_contacts), np.zeros(net.n_contacts), 0]
    c0 = time.process_time()
    traces, snaps, _ = chains.run_chains(rounding, ys, s, tracer, rng, acc, names=names)
    cpu = time.process_time() - c0
    run = chains._result(net, op, s, tracer, {}, traces, snaps, acc, names)
    run.network_snaps = snaps  # the snapshots' network forces, for slow_directions
    return run, cpu / (4 * sweeps)


def random_run(rounding, ys, tracer, blocks, pilot, per_sweep):
    """Pilot of ``pilot`` coordinate sweeps (as reround), then random-direction hit-and-run
    in the re-rounded frame: traces (4, pilot + blocks, Q), steps per block, CPU per block."""
    rng = np.random.default_rng(100 + pilot)  # the pilot's random numbers as reround's
    pil = chains.FNESettings(
        n_chains=4,
        n_sweeps=pilot + 8,
        burn_in=(pilot + 0.5) / (pilot + 8),
        seed=1,
        reround_sweeps=pilot,
    )
    states, tr_pilot, coords = [], [], []
    for y in ys:
        tr, _, st, yc = chains._chain(
            rounding, np.asarray(y, float), range(pilot), pil, tracer, rng, [0, 0, 0]
        )
        states.append(st)
        tr_pilot.append(tr)
        coords.append(yc)
    new, Lc = rounding.rerounded(sampler.pilot_covariance(np.concatenate(coords)))
    # block size: CPU of one coordinate sweep
    f = states[0][0].copy()
    direction_kernel(f.copy(), np.zeros((1, f.size)), np.zeros(1))  # compiled (or loaded)
    c0 = time.process_time()
    g = rng.standard_normal((32, new.k))
    direction_kernel(f, np.ascontiguousarray(g @ new.Dt), rng.random(32))
    per_step = (time.process_time() - c0) / 32
    b = max(1, int(round(per_sweep / per_step)))
    traces = []
    c0 = time.process_time()
    for c, (f, y) in enumerate(states):
        f, y = f.copy(), sla.solve_triangular(Lc, y, lower=True)
        tr = []
        for _ in range(blocks):
            g = rng.standard_normal((b, new.k))
            t = direction_kernel(f, np.ascontiguousarray(g @ new.Dt), rng.random(b))
            y = y + g.T @ t
            f = new.point(y)
            tr.append(tracer(f))
        traces.append(np.concatenate([tr_pilot[c], np.array(tr)]))
    per_block = (time.process_time() - c0) / (4 * blocks)
    return np.array(traces), b, per_step, per_block


def slow_directions(rounding, snaps, sweeps, top=(0, 1, 2, 5, 10, 50)):
    """The plain run's kept snapshots (sweep >= sweeps / 2) in the Dikin frame's coordinates:
    per principal direction i of their pooled covariance, its sd, the share of its variance
    between the chains' means, its split-R-hat, and the median over the chains' last snapshots
    of the chord of a hit-and-run step along it (both ends' distance, in the same units)."""
    sel = [(c, s, f) for c, s, f in snaps if s >= sweeps // 2]
    chains_ = sorted({c for c, _, _ in sel})
    Y = np.array([[rounding.coordinates(f) for c2, _, f in sel if c2 == c] for c in chains_])
    lam, U = np.linalg.eigh(np.cov(Y.reshape(-1, Y.shape[-1]), rowvar=False))
    lam, U = lam[::-1], U[:, ::-1]
    out = []
    for i in top:
        x = Y @ U[:, i]
        chords = []
        for c in range(Y.shape[0]):
            f = rounding.point(Y[c, -1])
            d = np.ascontiguousarray(rounding.Dt.T @ U[:, i])
            wmax, wmin = sampler._chord_reciprocals(f, d)
            chords.append(-1.0 / wmin + 1.0 / wmax)
        out.append(
            {
                "pc": i,
                "sd": float(np.sqrt(lam[i])),
                "between": float(np.var(x.mean(axis=1)) / lam[i]),
                "rhat": diagnostics.split_rhat(x),
                "chord": float(np.median(chords)),
            }
        )
    return out


def traced_rows(traces, names, n, offset, cpu_s, variant):
    out = []
    tr = traces[:, offset + n // 2 : offset + n, :]
    for q, name in enumerate(names):
        x = tr[:, :, q]
        if np.all(np.isfinite(x)):
            out.append(
                {
                    "variant": variant,
                    "sweeps_per_chain": n,
                    "cpu_s": cpu_s,
                    "kind": "traced",
                    "quantity": name,
                    **diagnostics.summary(x),
                }
            )
    return out


def estimate_rows(run, n, vals, sw, ch, cpu_s, variant):
    out = []
    sel = (sw >= n // 2) & (sw < n)
    cs = np.unique(ch[sel])
    for z in ZS:
        for key in ("beta_mle", "sd_s"):
            x = vals.get(f"{key}_{z}")
            if x is None or not np.all(np.isfinite(x[sel])):
                continue
            d = diagnostics.summary(np.stack([x[sel][ch[sel] == c] for c in cs]))
            d["tau_int"] *= run.settings.thin
            out.append(
                {
                    "variant": variant,
                    "sweeps_per_chain": n,
                    "cpu_s": cpu_s,
                    "kind": "estimate",
                    "quantity": f"{key}_{z}",
                    **d,
                }
            )
    return out


def bench(a):
    net, op, tracer, rounding, names, ys, t_setup = setup(a.packing, a.boundary_width)
    print(f"setup {t_setup:.1f} CPU s, k = {net.k}, M = {net.n_contacts}", flush=True)
    rows, info = (
        [],
        {"seed": Path(a.packing).stem, "k": net.k, "M": net.n_contacts, "setup": t_setup},
    )
    lengths = [n for n in a.lengths if n <= a.sweeps]
    per_sweep0 = None
    for pilot in a.pilots:
        variant = "plain" if pilot == 0 else f"reround {pilot}"
        run, per_sweep = coordinate_run(
            net, op, tracer, rounding, names, ys, a.sweeps, pilot, a.thin
        )
        per_sweep0 = per_sweep0 or per_sweep
        print(f"{variant}: {1e3 * per_sweep:.1f} ms per sweep", flush=True)
        info[variant] = per_sweep
        ns = [n for n in lengths if n // 2 >= pilot]
        if pilot == 0:
            info["slow"] = slow_directions(rounding, run.network_snaps, a.sweeps)
        vals, sw, ch = members(run, min(ns))
        for n in ns:
            cpu = t_setup + 4 * n * per_sweep
            rows += traced_rows(run.traces, run.trace_names, n, 0, cpu, variant)
            rows += estimate_rows(run, n, vals, sw, ch, cpu, variant)
    for pilot in a.random:
        variant = f"random {pilot}"
        tr, b, per_step, per_block = random_run(
            rounding, ys, tracer, a.sweeps - pilot, pilot, per_sweep0
        )
        print(f"{variant}: {b} steps per block, {1e3 * per_step:.2f} ms per step", flush=True)
        info[variant] = (b, per_step, per_block)
        for n in [n for n in lengths if n // 2 >= pilot]:
            cpu = t_setup + 4 * pilot * per_sweep0 + 4 * (n - pilot) * per_block
            rows += traced_rows(tr, tracer.names, n, 0, cpu, variant)
    df = pd.DataFrame(rows)
    df.insert(0, "packing", info["seed"])
    return df, info


def markdown(df, info, a) -> str:
    slow = info.get("slow", [])
    L = [
        f"## {info['seed']} (k = {info['k']}, M = {info['M']})",
        "",
        f"Setup (matrix, basis, centre, starts) {info['setup']:.1f} CPU s. Cost per coordinate "
        f"sweep (k steps, tracing included): "
        + ", ".join(
            f"{v} {1e3 * c:.1f} ms" for v, c in info.items() if v.startswith(("plain", "reround"))
        )
        + ". "
        + " ".join(
            f"{v}: blocks of {c[0]} random-direction steps ({1e3 * c[1]:.2f} ms per "
            f"step; {1e3 * c[2]:.1f} ms per block, tracing included)."
            for v, c in info.items()
            if v.startswith("random")
        ),
        "",
        "Largest split-R-hat / largest tau_int (sweeps or blocks) / smallest ESS over the "
        "traced scalars; CPU s per packing of a job of n sweeps per chain (setup + 4 n "
        "sweeps, or + 4 P pilot sweeps + 4 (n - P) blocks):",
        "",
        "| variant | "
        + " | ".join(f"n = {n}" for n in sorted(df.sweeps_per_chain.unique()))
        + " |",
        "|---|" + "---|" * df.sweeps_per_chain.nunique(),
    ]
    tr = df[df.kind == "traced"]
    ns = sorted(df.sweeps_per_chain.unique())
    for v in tr.variant.unique():
        cells = []
        for n in ns:
            r = tr[(tr.variant == v) & (tr.sweeps_per_chain == n)]
            cells.append(
                "—"
                if r.empty
                else f"{r.rhat.max():.2f} / {r.tau_int.max():.0f} / "
                f"{r.ess.min():.0f} ({r.cpu_s.iloc[0]:.0f} s)"
            )
        L.append(f"| {v} | " + " | ".join(cells) + " |")
    nmax = max(ns)
    L += [
        "",
        f"Split-R-hat of each traced scalar at n = {nmax}:",
        "",
        "| scalar | " + " | ".join(tr.variant.unique()) + " |",
        "|---|" + "---|" * tr.variant.nunique(),
    ]
    for q in tr.quantity.unique():
        cells = []
        for v in tr.variant.unique():
            r = tr[(tr.variant == v) & (tr.sweeps_per_chain == nmax) & (tr.quantity == q)]
            cells.append("—" if r.empty else f"{r.rhat.iloc[0]:.2f}")
        L.append(f"| {q} | " + " | ".join(cells) + " |")
    if slow:
        L += [
            "",
            f"Slow directions of the plain run (its snapshots of sweeps {a.sweeps // 2}.."
            f"{a.sweeps}, Dikin-frame coordinates): per principal direction of their pooled "
            "covariance its sd, the share of its variance between the 4 chains' means, its "
            "split-R-hat, and the median chord of a hit-and-run step along it from the "
            "chains' last snapshots:",
            "",
            "| principal direction | sd | between-chain share | split-R-hat | chord |",
            "|---|---|---|---|---|",
        ]
        L += [
            f"| {d['pc'] + 1} | {d['sd']:.2f} | {d['between']:.2f} | {d['rhat']:.2f} | "
            f"{d['chord']:.2f} |"
            for d in slow
        ]
    es = df[df.kind == "estimate"]
    L += [
        "",
        f"beta (mle) and sd(s) of this packing per Z at n = {nmax} (± Monte Carlo "
        "error; R-hat of the snapshots):",
        "",
        "| quantity | " + " | ".join(es.variant.unique()) + " |",
        "|---|" + "---|" * es.variant.nunique(),
    ]
    for q in es.quantity.unique():
        cells = []
        for v in es.variant.unique():
            r = es[(es.variant == v) & (es.sweeps_per_chain == nmax) & (es.quantity == q)]
            cells.append(
                "—"
                if r.empty
                else f"{r['mean'].iloc[0]:.4f} ± {r.mc_error.iloc[0]:.4f} ({r.rhat.iloc[0]:.2f})"
            )
        L.append(f"| {q} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n"


HEADER = """# Force network ensemble: re-rounding the frame by a pilot's covariance

Per packing one setup and, per variant, 4 chains from the same starts (the DEM's forces, the
analytic centre, two near-boundary points; seed 1); a job of n sweeps per chain is read off
the first n sweeps, sweeps n/2..n kept (perf/bench_fne_long.py's rule; the pilot lies inside
the discarded half). `plain`: coordinate hit-and-run in the Dikin frame (today's sampler).
`reround P`: P pilot sweeps per chain, then the frame re-rounded by the pooled covariance of
all chains' pilot coordinates, shrunk toward its diagonal (weight 0.1), each chain continuing
from its own state (`fne.reround_sweeps = P`). `random P`: the same pilot and frame, then
random-direction hit-and-run in it, in blocks of steps costing about one coordinate sweep
(read n as blocks). CPU seconds on a shared 2-core machine (low priority).

"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing")
    ap.add_argument("--sweeps", type=int, default=300)
    ap.add_argument("--pilots", type=int, nargs="+", default=[0, 50, 100])
    ap.add_argument("--random", type=int, nargs="*", default=[50])
    ap.add_argument("--thin", type=int, default=5)
    ap.add_argument("--lengths", type=int, nargs="+", default=list(LENGTHS))
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--append", action="store_true")
    a = ap.parse_args(argv)
    df, info = bench(a)
    csv, md = OUT.with_suffix(".csv"), OUT.with_suffix(".md")
    cmd = "    python perf/bench_fne_rounding.py " + " ".join(argv or sys.argv[1:]) + "\n\n"
    if a.append and csv.exists():
        df = pd.concat([pd.read_csv(csv), df])
        text = md.read_text() + "\n" + cmd + markdown(df[df.packing == info["seed"]], info, a)
    else:
        text = HEADER + cmd + markdown(df, info, a)
    df.to_csv(csv, index=False)
    md.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
