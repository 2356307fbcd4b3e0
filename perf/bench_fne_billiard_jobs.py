"""Force network ensemble: the paper scene's jobs with move = billiard against the stored ones.

Per packing the fne rule's function (edwards.fne.chains.sample_packing) with the recommended
billiard settings (4 chains x 100 trajectories, burn-in 0.5, thin 5, billiard_length 160,
billiard_cap 2000, billiard_cache 1024, seed 0 + the packing's seed), against the stored
hit-and-run file of the same packing (results/<scene>/fne/seed<k>.h5, read only): the largest
split-R-hat, tau_int (sweeps or trajectories) and smallest ESS over the traced scalars, CPU
seconds (time.process_time; one BLAS thread, low priority, a shared 2-core machine; stored:
the sum of the file's recorded CPU seconds), and per
Z beta (mle) and sd(s) over the snapshots (mean ± Monte Carlo error, R-hat of the
snapshots' chains).

    python perf/bench_fne_billiard_jobs.py results/paper --seeds 1 2
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_fne_long import ZS, members  # noqa: E402

from edwards.fne import diagnostics  # noqa: E402
from edwards.fne.chains import FNESettings, sample_packing  # noqa: E402
from edwards.fne.io import read_fne  # noqa: E402
from edwards.formats.packing import read_packing  # noqa: E402

OUT = Path(__file__).with_suffix(".md")


def row(run, cpu):
    """Diagnostics and per-Z estimates of one run (a dict of formatted cells)."""
    d = run.diagnostics.values()
    out = {
        "rhat": f"{max(v['rhat'] for v in d):.2f}",
        "tau": f"{max(v['tau_int'] for v in d):.1f}",
        "ess": f"{min(v['ess'] for v in d):.0f}",
        "cpu": f"{cpu:.1f}",
    }
    vals, _, ch = members(run, 0)
    for z in ZS:
        for key in ("beta_mle", "sd_s"):
            x = vals.get(f"{key}_{z}")
            if x is not None and np.all(np.isfinite(x)):
                s = diagnostics.summary(np.stack([x[ch == c] for c in np.unique(ch)]))
                out[f"{key}_{z}"] = f"{s['mean']:.4f} ± {s['mc_error']:.4f} ({s['rhat']:.2f})"
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene_dir")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 9)))
    ap.add_argument("--boundary-width", type=float, default=4.0)
    a = ap.parse_args(argv)
    base = Path(a.scene_dir)
    L = [
        "# Force network ensemble: the paper jobs with the billiard walk",
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
        "    python perf/bench_fne_billiard_jobs.py " + " ".join(argv or sys.argv[1:]),
        "",
        "| packing | sampler | largest split-R-hat | largest tau_int | smallest ESS | CPU s |",
        "|---|---|---|---|---|---|",
    ]
    est = []
    for seed in a.seeds:
        src = base / "packings" / f"seed{seed}.h5"
        s = FNESettings(
            n_chains=4,
            n_sweeps=100,
            thin=5,
            seed=seed,
            move="billiard",
            billiard_length=160.0,
            billiard_cap=2000,
            billiard_cache=1024,
        )
        c0 = time.process_time()
        new = sample_packing(read_packing(src), a.boundary_width, s, source=str(src))
        cpu = time.process_time() - c0
        old = read_fne(base / "fne" / f"seed{seed}.h5")
        r_old, r_new = row(old, sum(old.timings.values())), row(new, cpu)
        for name, r in (("hit_and_run (stored)", r_old), ("billiard", r_new)):
            L.append(
                f"| seed{seed} | {name} | {r['rhat']} | {r['tau']} | {r['ess']} | {r['cpu']} |"
            )
        est.append((seed, r_old, r_new))
        print(L[-2], L[-1], sep="\n", flush=True)
    L += [
        "",
        "beta (mle) and sd(s) per Z (± Monte Carlo error; R-hat of the snapshots), "
        "stored hit-and-run / billiard:",
        "",
        "| packing | quantity | hit_and_run (stored) | billiard |",
        "|---|---|---|---|",
    ]
    for seed, r_old, r_new in est:
        L += [
            f"| seed{seed} | {q} | {r_old.get(q, '—')} | {r_new[q]} |"
            for q in r_new
            if q.startswith(("beta", "sd_s"))
        ]
    OUT.write_text("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
