"""Force network ensemble: the billiard walk (reflective HMC) against coordinate hit-and-run.

One packing's setup (perf/bench_fne_rounding.py's: the network, its null space, the Dikin
frame and the 4 chains' starts: the DEM's forces, the analytic centre, two near-boundary
points). Per variant the 4 chains run from the same starts for the same CPU budget per chain,
each traced (chains.Tracer) after every step: a coordinate sweep for `plain` (today's
sampler, sampler.run_sweeps), one trajectory for `billiard L` (sampler.run_billiard: velocity
N(0, I/k) redrawn per trajectory, duration uniform on [0, L], cap on reflections;
`billiard L cache C`: with a column cache of C facets shared by the 4 chains,
sampler.billiard_cache). On the
second half of every chain: the largest split-R-hat and tau_int (in steps) and the smallest
ESS over the traced scalars, and the traced means of beta (moments) and sd(s) per Z with
their Monte Carlo errors. CPU seconds (time.process_time) on a shared 2-core machine, low
priority, one BLAS thread.

    python perf/bench_fne_billiard.py results/paper/packings/seed1.h5 --budget 25
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_fne_rounding import setup  # noqa: E402

from edwards.fne import diagnostics, sampler  # noqa: E402

OUT = Path(__file__).with_suffix(".md")
CAP = 2000


def run_variant(rounding, ys, tracer, variant, budget, seed):
    """Traces (4, n, Q) of the 4 chains (cut to the shortest), CPU s, steps and reflections."""
    rng = np.random.default_rng(seed)
    words = variant.split()
    length = None if variant == "plain" else float(words[1])
    cache = sampler.billiard_cache(rounding, int(words[3])) if len(words) > 3 else None
    traces, cpu, refl, capped, steps = [], 0.0, 0, 0, 0
    for y in ys:
        y = np.asarray(y, np.float64)
        f, tr = rounding.point(y), []
        c0 = time.process_time()
        while time.process_time() - c0 < budget:
            if length is None:
                f, y = sampler.run_sweeps(rounding, y, 1, rng, f=f)
            else:
                f, y, a, b = sampler.run_billiard(
                    rounding, y, 1, rng, length=length, cap=CAP, f=f, cache=cache
                )
                refl, capped = refl + a, capped + b
            steps += 1
            tr.append(tracer(f))
        cpu += time.process_time() - c0
        traces.append(np.array(tr))
    n = min(len(t) for t in traces)
    return np.array([t[:n] for t in traces]), cpu, steps, refl, capped


def summarise(traces, names):
    """name -> diagnostics.summary of the second half of every chain."""
    h = traces.shape[1] // 2
    return {
        q: diagnostics.summary(traces[:, h:, i])
        for i, q in enumerate(names)
        if np.all(np.isfinite(traces[:, h:, i]))
    }


def bench(a):
    net, op, tracer, rounding, names, ys, t_setup = setup(a.packing, a.boundary_width)
    sampler.run_billiard(rounding, ys[1], 1, np.random.default_rng(0), length=0.01, cap=1)
    out = {
        "seed": Path(a.packing).stem,
        "k": net.k,
        "M": net.n_contacts,
        "setup": t_setup,
        "variants": {},
    }
    for i, v in enumerate(a.variants):
        tr, cpu, steps, refl, capped = run_variant(rounding, ys, tracer, v, a.budget, 10 + i)
        out["variants"][v] = {
            "summary": summarise(tr, tracer.names),
            "cpu": cpu,
            "steps": steps,
            "n": tr.shape[1],
            "refl": refl,
            "capped": capped,
        }
        print(v, f"{tr.shape[1]} steps per chain, {cpu:.1f} s", flush=True)
    return out


def markdown(out, a) -> str:
    V = out["variants"]
    head = [
        "# Force network ensemble: billiard walk against coordinate hit-and-run",
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
    ]
    L = (OUT.read_text().splitlines() + [""] if a.append and OUT.exists() else head) + [
        "    python perf/bench_fne_billiard.py " + " ".join(sys.argv[1:]),
        "",
        f"## {out['seed']} (k = {out['k']}, M = {out['M']})",
        "",
        f"Budget {a.budget:g} CPU s per chain (setup {out['setup']:.1f} CPU s not included).",
        "",
        "| variant | steps per chain | CPU ms per step | reflections per trajectory | "
        "capped | largest split-R-hat | largest tau_int (steps) | smallest ESS | "
        "ESS per CPU s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for v, r in V.items():
        s = r["summary"].values()
        per = r["refl"] / max(r["steps"] - r["capped"], 1)
        L.append(
            f"| {v} | {r['n']} | {1e3 * r['cpu'] / r['steps']:.1f} | "
            f"{'—' if v == 'plain' else f'{per:.1f}'} | "
            f"{'—' if v == 'plain' else r['capped']} | "
            f"{max(d['rhat'] for d in s):.2f} | {max(d['tau_int'] for d in s):.1f} | "
            f"{min(d['ess'] for d in s):.0f} | "
            f"{min(d['ess'] for d in s) / r['cpu']:.2f} |"
        )
    names = list(next(iter(V.values()))["summary"])
    L += [
        "",
        "Split-R-hat of each traced scalar:",
        "",
        "| scalar | " + " | ".join(V) + " |",
        "|---|" + "---|" * len(V),
    ]
    L += [
        f"| {q} | "
        + " | ".join(
            f"{r['summary'][q]['rhat']:.2f}" if q in r["summary"] else "—" for r in V.values()
        )
        + " |"
        for q in names
    ]
    L += [
        "",
        "Traced means (± Monte Carlo error, diagnostics.summary: the larger of sd/sqrt(ESS)"
        " and the chains' means' scatter):",
        "",
        "| scalar | " + " | ".join(V) + " |",
        "|---|" + "---|" * len(V),
    ]
    L += [
        f"| {q} | "
        + " | ".join(
            f"{r['summary'][q]['mean']:.4f} ± {r['summary'][q]['mc_error']:.4f}"
            if q in r["summary"]
            else "—"
            for r in V.values()
        )
        + " |"
        for q in names
        if q.startswith(("sd_s", "beta"))
    ]
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing")
    ap.add_argument("--budget", type=float, default=25.0, help="CPU s per chain and variant")
    ap.add_argument(
        "--variants", nargs="+", default=["plain", "billiard 5", "billiard 20", "billiard 80"]
    )
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--append", action="store_true", help="add a section to the table")
    a = ap.parse_args(argv)
    text = markdown(bench(a), a)
    OUT.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
