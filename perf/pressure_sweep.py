"""How <Z>, phi, the rattler fraction, the cost and the fits behave as the target pressure falls.

    python perf/pressure_sweep.py [--n 1000] [--seeds 1 2] [--pressures 1e-2 ... 1e-7]
        [--out perf/pressure_sweep]

For each pressure: one blocked packing per seed (edwards.dem.pack with force_tolerance
max(1e-9, 3 x precision floor), the floor being edwards.pipeline.config.precision_floor), then the
tables (boundary layer of 4 mean diameters) and the DEM fits without bootstrap
(edwards.stats.ensemble.dem_summary, n_bootstrap 10). Writes <out>.csv and <out>.md.
The linear-spring model stands for rigid grains when the mean overlap (~ p <d>) is small
against the grain size *and* the contact network no longer changes with p: columns
``mean_overlap_rel`` (mean overlap / <d>), ``mean_Z_nonrattler`` (all non-rattlers, wall
contacts counted: below 4 in small cells because a wall contact is counted once) and
``mean_Z_interior`` (non-rattlers outside the boundary layer; isostaticity of frictionless
discs is <Z> -> 4 as p -> 0) show where that holds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from edwards import dem
from edwards.pipeline.config import precision_floor
from edwards.tables.loads import packing_tables
from edwards.stats.ensemble import dem_summary


def one(n, p, seed, dmin=1.0, dmax=1.5):
    floor = precision_floor(n, p, dmin, dmax)
    ftol = max(1e-9, 3 * floor)
    t0 = time.perf_counter()
    res = dem.pack(n, dmin, dmax, p, seed, force_tolerance=ftol, certify=True)
    wall = time.perf_counter() - t0
    pk = res.packing
    a = pk.attrs
    nr = ~pk.rattler
    g, c = packing_tables(pk, 4.0)
    return (
        dict(
            pressure=p,
            seed=seed,
            n_grains=n,
            force_tolerance=ftol,
            wall_s=wall,
            fire_steps=a["fire_steps"],
            newton_steps=a["newton_steps"],
            phi=a["packing_fraction"],
            max_force_ratio=a["max_force_ratio"],
            mean_Z_nonrattler=float(pk.z[nr].mean()) if nr.any() else np.nan,
            rattler_fraction=float(pk.rattler.mean()),
            mean_overlap_rel=float(pk.contact_overlap.mean() / (2 * pk.radii.mean())),
            lowest_eigenvalue=a["lowest_eigenvalue"],
        ),
        g,
        c,
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument(
        "--pressures", type=float, nargs="+", default=[1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
    )
    ap.add_argument("--out", default="perf/pressure_sweep")
    args = ap.parse_args()
    rows = []
    for p in args.pressures:
        gs, cs, rs = [], [], []
        for seed in args.seeds:
            r, g, c = one(args.n, p, seed)
            rs.append(r)
            gs.append(pd.DataFrame(g))
            cs.append(pd.DataFrame(c))
            print(r, flush=True)
        summ = dem_summary(
            pd.concat(gs, ignore_index=True),
            pd.concat(cs, ignore_index=True),
            n_bootstrap=10,
            histograms=False,
        )
        row = pd.DataFrame(rs).mean(numeric_only=True).to_dict()
        row.update(
            pressure=p,
            n_seeds=len(args.seeds),
            seeds=" ".join(map(str, args.seeds)),
            Z_excess=row["mean_Z_nonrattler"] - 4.0,
            mean_Z_interior=summ["mean_Z_nonrattler"],
            sigma_all=summ["sigma"]["all"]["value"],
            sigma_4=summ["sigma"]["4"]["value"],
            beta_all=summ["beta"]["all"]["value"],
            beta_4=summ["beta"]["4"]["value"],
            pf_p0=summ["pf_features"]["p0"]["value"],
        )
        row.pop("seed", None)
        rows.append(row)
        df = pd.DataFrame(rows)
        df.to_csv(args.out + ".csv", index=False)
        with open(args.out + ".md", "w") as fh:
            fh.write(f"Pressure sweep, N = {args.n}, seeds {args.seeds} (means over seeds)\n\n")
            fh.write(df.to_markdown(index=False, floatfmt=".4g") + "\n")
    print(pd.DataFrame(rows).to_string())


if __name__ == "__main__":
    main()
