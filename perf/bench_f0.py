"""The theory by Z at f -> 0 on the paper scene: beta per Z, P_f near 0, J and the identity
gap of ``full_by_z`` as the force bins are refined (80, 160, 320, 640), with the DEM's own
P_f near 0 beside it. Writes a Markdown table (``--out``).

    python perf/bench_f0.py --tables results/paper/tables/ensemble.h5 --out perf/bench_f0.md

Each solve starts warm from the previous one's P (the same fixed point in fewer iterations);
settings as the paper scene's theory (20,000 fabrics per Z, 128 loads, tolerances 1e-6/1e-5,
angle columns pooled by the angle test).
"""

from __future__ import annotations

import argparse
import subprocess
import time

import numpy as np

from edwards.formats.tables import read_tables
from edwards.transport import angles, mixture


def dem_near_zero(inp, grains, contacts) -> list[str]:
    f = inp.dem_forces / inp.dem_forces.mean()
    ratt = grains["rattler"].to_numpy(bool)
    keep = grains.loc[~ratt & (grains["z"].to_numpy() == 3), ["seed", "grain"]]
    e3 = contacts[["seed", "grain", "force"]].merge(keep, on=["seed", "grain"])["force"]
    e3 = e3.to_numpy() / inp.dem_forces.mean()
    rows = ["| f window | DEM P_f, every end | DEM P_f, Z = 3 ends |", "|---|---|---|"]
    for w in (0.02, 0.05, 0.1):
        rows.append(f"| [0, {w}) | {np.mean(f < w) / w:.4f} | {np.mean(e3 < w) / w:.4f} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tables", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--n-f", default="80,160,320,640")
    ap.add_argument("--closure", default="full")
    a = ap.parse_args()
    grains, contacts = read_tables(a.tables)
    inp = mixture.inputs_from_tables(grains, contacts, [3, 4, 5, 6], 20000, 0, source="paper")
    _, grids = angles.force_table_grids((grains, contacts), False, lambda *x: None)
    samples = mixture.make_populations(
        inp.fabrics, inp.fractions, n_loads=128, seed=0, grids=grids, n_available=inp.n_available
    )
    p3 = next(p for p in samples[1] if p.z == 3)
    rmin = np.min(p3.phi[:, 0, :], axis=1)
    rows = [
        "| n_f | iterations | CPU s | J | identity gap | mixture P_f, bin 0 | Z = 3 P_f, "
        "bin 0 | " + " | ".join(f"beta_{z} (mle)" for z in sorted(inp.fabrics)) + " |",
        "|" + "---|" * (7 + len(inp.fabrics)),
    ]
    warm = None
    for nf in (int(x) for x in a.n_f.split(",")):
        t0 = time.process_time()
        r = mixture.solve_mixture(
            inp.fabrics,
            inp.fractions,
            closure=a.closure,
            n_loads=128,
            seed=0,
            max_iterations=200,
            tolerance_l1=1e-6,
            tolerance_params=1e-5,
            n_available=inp.n_available,
            n_bootstrap=0,
            grids={**grids, "n_f": nf},
            samples=samples,
            warm_start=warm,
        )
        cpu = time.process_time() - t0
        warm = r.final_density
        c = r.convergence
        rows.append(
            f"| {nf} | {r.iterations} | {cpu:.0f} | {c['J']:.6f} | "
            f"{c['identity_gap']:+.2e} | {r.P_f[0]:.4f} | {r.populations[3].P_f[0]:.4f} | "
            + " | ".join(f"{p.beta['mle']:.5f}" for _, p in sorted(r.populations.items()))
            + " |"
        )
        print(rows[-1], flush=True)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    text = [
        f"# The theory by Z at f -> 0 (paper scene, `{a.closure}` closure)",
        "",
        f"Command: `python perf/bench_f0.py --tables results/paper/tables/ensemble.h5 "
        f"--out {a.out}` (commit {commit}; CPU time per solve, warm starts).",
        "",
        *rows,
        "",
        "Z = 3 fabrics' smallest ray component at t = 1 (the force of the contact "
        "nearest to carrying none): quantiles 1%, 5%, 10%: "
        + ", ".join(f"{q:.4f}" for q in np.quantile(rmin, [0.01, 0.05, 0.1]))
        + f"; fraction below 0.05: {np.mean(rmin < 0.05):.4f}. A finite density of this "
        "component at 0 gives the Z = 3 contact ends of the theory a log-singular P_f.",
        "",
        "The DEM's own P_f near 0 (contact ends, f in units of their mean):",
        "",
        *dem_near_zero(inp, grains, contacts),
        "",
    ]
    with open(a.out, "w") as fh:
        fh.write("\n".join(text))


if __name__ == "__main__":
    main()
