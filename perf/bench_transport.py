"""Speed and accuracy of the transport solver (edwards.transport) against sample size.

For each (n_fabrics, n_loads) the isotropic full fixed point is solved on a synthetic 60 deg
hard-core fabric (or a packings fabric with --ensemble); the table lists sigma and beta for every
estimator, iterations, time per iteration, and the largest relative deviation of sigma_mle and
the beta estimators from the reference (most loads per fabric, then most fabrics).
Writes CSV + Markdown.

    python perf/bench_transport.py                        # full table (about 15 min, 1 core)
    python perf/bench_transport.py --quick                # a few sizes
    python perf/bench_transport.py --ensemble results/paper/tables/ensemble.h5

Timings are wall-clock on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards import transport as tr

FABRICS = (2500, 5000, 10000, 20000, 40000, 80000)
LOADS = (16, 64, 128, 256)
MAX_STATES = 5.2e6  # memory: about 100 bytes per state


def run(theta_all, n_fabrics, n_loads, seed, mode="full", min_sep=None):
    rng = tr.stream_rng(seed, "fabric")  # as the workflow script does
    if theta_all is None:
        theta = tr.synthetic_fabric(n_fabrics, min_sep, rng)
    else:
        idx = rng.choice(theta_all.shape[0], size=n_fabrics, replace=n_fabrics > len(theta_all))
        theta = theta_all[np.sort(idx)]
    t0 = time.perf_counter()
    r = tr.solve(theta, 1.0, mode=mode, n_loads=n_loads, seed=seed, max_iterations=200)
    wall = time.perf_counter() - t0
    row = dict(
        mode=mode,
        n_fabrics=n_fabrics,
        n_loads=n_loads,
        states=n_fabrics * n_loads,
        converged=r.converged,
        iterations=r.iterations,
        seconds=wall,
        sec_per_iteration=wall / (r.iterations + 1),
        mean_ess=r.mean_ess,
        mean_force=r.history["mean_force"][-1],
    )
    row.update({f"sigma_{k}": v for k, v in r.sigma.items()})
    row.update({f"beta_{k}": v for k, v in r.beta.items()})
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out",
        default=str(Path(__file__).with_name("bench_transport")),
        help="output stem (writes STEM.csv and STEM.md)",
    )
    ap.add_argument("--ensemble", default=None, help="ensemble.h5 to take the fabric from")
    ap.add_argument("--min-separation", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--separations",
        default="",
        help="comma list of synthetic min separations (deg) to sweep at 20000 x 128",
    )
    ap.add_argument(
        "--only-separations",
        action="store_true",
        help="skip the size table; run only the --separations sweep",
    )
    a = ap.parse_args(argv)
    theta_all = tr.read_fabric(a.ensemble) if a.ensemble else None
    source = (
        f"packings {a.ensemble} ({len(theta_all)} Z=4 fabrics)"
        if a.ensemble
        else f"synthetic, min separation {a.min_separation:g} deg"
    )
    fabrics, loads = ((2500, 20000), (16, 64)) if a.quick else (FABRICS, LOADS)
    tr.solve(
        tr.synthetic_fabric(50, 60, np.random.default_rng(0)), n_loads=4, max_iterations=2
    )  # compile / load the numba cache outside the timings
    if a.only_separations:
        fabrics = ()
    rows = []
    for nf in fabrics:
        for nl in loads:
            if nf * nl > MAX_STATES:
                continue
            rows.append(run(theta_all, nf, nl, a.seed, min_sep=a.min_separation))
            print(
                {k: (round(v, 4) if isinstance(v, float) else v) for k, v in rows[-1].items()},
                flush=True,
            )
    # separable approximation (eq. 4) and seed spread at the recommended size
    extra = (
        []
        if a.only_separations
        else [run(theta_all, 20000, 64, a.seed, mode="separable", min_sep=a.min_separation)]
    )
    for s in (1, 2) if not a.only_separations else ():
        extra.append(run(theta_all, 20000, 64, a.seed + s, min_sep=a.min_separation))
        extra[-1]["mode"] = f"full, seed {a.seed + s}"
    for sep in [float(x) for x in a.separations.split(",") if x.strip()]:
        extra.append(run(None, 20000, 128, a.seed, min_sep=sep))
        extra[-1]["mode"] = f"full, synthetic {sep:g} deg"
        print(extra[-1], flush=True)
    if not rows:
        df = pd.DataFrame(extra)
        df.to_csv(a.out + ".csv", index=False)
        with open(a.out + ".md", "w") as fh:
            fh.write(df.to_markdown(index=False, floatfmt=".4g") + "\n")
        print(open(a.out + ".md").read())
        return
    df = pd.DataFrame(rows)
    # reference: the most loads per fabric (self-normalised importance weights are biased by
    # O(1/n_loads); more fabrics only reduce noise), then the most fabrics
    ref = df.sort_values(["n_loads", "n_fabrics"]).iloc[-1]
    cols = ["sigma_mle"] + [f"beta_{e}" for e in tr.BETA_ESTIMATORS]
    df["max_rel_dev"] = (df[cols] / ref[cols] - 1).abs().max(axis=1)
    df["max_rel_dev_sigma_beta_mle"] = (
        (df[["sigma_mle", "beta_mle"]] / ref[["sigma_mle", "beta_mle"]] - 1).abs().max(axis=1)
    )
    df = pd.concat([df, pd.DataFrame(extra)], ignore_index=True)
    df.insert(0, "fabric", source)
    df.to_csv(a.out + ".csv", index=False)
    show = (
        [
            "mode",
            "n_fabrics",
            "n_loads",
            "converged",
            "iterations",
            "sec_per_iteration",
            "mean_ess",
            "mean_force",
            "sigma_mle",
            "sigma_lsq",
        ]
        + [f"beta_{e}" for e in tr.BETA_ESTIMATORS]
        + ["max_rel_dev_sigma_beta_mle", "max_rel_dev"]
    )
    with open(a.out + ".md", "w") as fh:
        fh.write(
            f"# Transport solver: sigma, beta and speed vs sample size\n\nFabric: {source}; "
            f"isotropic loading; reference = {int(ref.n_fabrics)} fabrics x "
            f"{int(ref.n_loads)} loads; 1 thread; machine load at start "
            f"{os.getloadavg()[0]:.2f}.\n\n"
        )
        fh.write(df[show].to_markdown(index=False, floatfmt=".4g"))
        fh.write("\n")
    print(open(a.out + ".md").read())


if __name__ == "__main__":
    main()
