"""The theory's refinement check on the sensitivity fabrics (edwards.transport.refinement).

For each fabric x closure: one solve at the base settings (the solver's defaults, or --grids)
and one per refinement (force-table bins halved, tail blend moved two ways, twice the loads),
at the sensitivity study's sample sizes (the paper scene's theory: 20,000 fabrics x 128 loads).
Writes a CSV (one row per fabric, closure, setting) and a Markdown table (fabric x closure:
sigma, beta at the base and refined settings, and the largest relative change).

    PYTHONPATH=src nice -n 5 python perf/bench_refinement.py \
        --fabrics hardcore_65 hardcore_70 dem:results/smoke/tables/ensemble.h5 \
        --modes full separable --out perf/bench_refinement

Fabrics: ``hardcore_<deg>`` (edwards.transport.synthetic_fabric), ``rsa_<deg>``
(edwards.studies.sensitivity.rsa_fabric), ``dem:<ensemble.h5>`` (the Z = 4 fabrics of DEM tables, a
seeded subsample of n_fabrics as in the rule `theory`).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pandas as pd

from edwards.studies import sensitivity
from edwards import transport
from edwards.transport import refinement


def fabric(name: str, n: int, seed: int) -> np.ndarray:
    rng = transport.stream_rng(seed, "fabric")
    if name.startswith("hardcore_"):
        return transport.synthetic_fabric(n, float(name.split("_", 1)[1]), rng)
    if name.startswith("rsa_"):
        return sensitivity.rsa_fabric(n, float(name.split("_", 1)[1]), rng)
    if name.startswith("dem:"):
        th = transport.read_fabric(name[4:])
        k = min(n, th.shape[0])
        return th[np.sort(rng.choice(th.shape[0], size=k, replace=False))]
    raise SystemExit(f"fabric {name!r}: hardcore_<deg>, rsa_<deg> or dem:<ensemble.h5>")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fabrics", nargs="+", required=True)
    ap.add_argument("--modes", nargs="+", default=["full", "separable", "separable_geometric"])
    ap.add_argument("--n-fabrics", type=int, default=20000)
    ap.add_argument("--n-loads", type=int, default=128)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grids", default="{}", help="JSON overrides of GRID_DEFAULTS (the base)")
    ap.add_argument(
        "--refinements",
        nargs="*",
        default=list(refinement.REFINEMENTS),
        help="refinements to run (none: only the base solve)",
    )
    ap.add_argument("--out", required=True, help="output stem (.csv, .md)")
    a = ap.parse_args()
    grids = json.loads(a.grids)
    rows, recs = [], []
    for fab in a.fabrics:
        theta = fabric(fab, a.n_fabrics, a.seed)
        label = "dem" if fab.startswith("dem:") else fab
        for mode in a.modes:
            kw = dict(mode=mode, n_loads=a.n_loads, seed=a.seed, grids=grids)
            t0 = time.time()
            base = transport.solve(theta, 1.0, **kw)
            rec = refinement.check(theta, 1.0, base=base, refinements=a.refinements, **kw)
            sec = time.time() - t0
            recs.append((label, mode, rec, sec))
            rows.append(
                {
                    "fabric": label,
                    "mode": mode,
                    "setting": "base",
                    "converged": base.converged,
                    **rec["base"],
                    "seconds": sec,
                }
            )
            for name, s in rec["settings"].items():
                rows.append(
                    {
                        "fabric": label,
                        "mode": mode,
                        "setting": name,
                        "converged": s["converged"],
                        **s["values"],
                        **{f"rel_{q}": v for q, v in s["relative_change"].items()},
                    }
                )
            m = rec["max_relative_change"]
            print(
                f"{label} {mode}: base {rec['base']}; max change "
                f"{'–' if m is None else f'{m:.3%}'} "
                f"({'passes' if rec['passes'] else 'FAILS'}) {sec:.0f} s",
                flush=True,
            )
            pd.DataFrame(rows).to_csv(a.out + ".csv", index=False)
    q = refinement.QUANTITIES
    cols = [f"{k}_{e}" for k, e in q]
    lines = [
        f"Refinement check (edwards.transport.refinement): base grids "
        f"{json.dumps({**transport.GRID_DEFAULTS, **grids})}, {a.n_fabrics} fabrics x "
        f"{a.n_loads} loads, seed {a.seed}. Each cell: value at the base settings, then the "
        "relative change under each refinement ("
        + ", ".join(f"{n}: {refinement.REFINEMENTS[n][0]}" for n in a.refinements)
        + ").",
        "",
        "| fabric | mode | " + " | ".join(cols) + " | max change | check |",
        "|" + "---|" * (len(cols) + 4),
    ]
    for label, mode, rec, _ in recs:
        cells = []
        for c in cols:
            ch = ", ".join(
                "–" if s["relative_change"][c] is None else f"{s['relative_change'][c]:+.2%}"
                for s in rec["settings"].values()
            )
            b = rec["base"][c]
            cells.append(("–" if b is None else f"{b:.4f}") + f" ({ch})")
        m = rec["max_relative_change"]
        lines.append(
            f"| {label} | {mode} | "
            + " | ".join(cells)
            + f" | {'–' if m is None else f'{m:.2%}'} | "
            + ("passes" if rec["passes"] else "**fails**")
            + " |"
        )
    with open(a.out + ".md", "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
