"""The refinement check's Monte Carlo errors against solves on redrawn loads.

Solves the paper scene's ``separable_by_z`` on the same fabrics with the load samples of seed
0 and of seeds 1001.. (``--replicates`` solves in all), each with the jackknife errors of the
refinement quantities (:func:`edwards.transport.fitting.jackknife_errors`), and writes per
quantity the values, their spread over the solves and the mean jackknife error (and, for
comparison, batch means of 1/8 of the loads) to ``perf/mc_error_replicates.md``.

    python perf/mc_error_replicates.py results/paper/tables/ensemble.h5 --replicates 6
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from edwards.formats.tables import read_tables
from edwards.transport import angles, fitting, mixture, refinement
from edwards.transport.solver import _grid_settings, _make_grid

OUT = Path(__file__).with_suffix(".md")


def batch_means(s, t, w, only, n):
    """Batch means of 1/n of the load columns (what the jackknife replaced)."""
    F = t.shape[0]
    vals = {f"{k}_{e}": [] for k, e in only}
    for b in range(n):
        wb = w[:, b::n] / w[:, b::n].sum(1, keepdims=True) / F
        sig, bet, _ = fitting.fit_estimates(s[:, b::n], t[:, b::n], wb, only)
        for k, e in only:
            vals[f"{k}_{e}"].append((sig if k == "sigma" else bet)[e])
    return {k: float(np.std(v, ddof=1) / np.sqrt(n)) for k, v in vals.items()}


def run(ensemble: str, n_rep: int) -> list[dict]:
    grains, contacts = read_tables(ensemble)
    inp = mixture.inputs_from_tables(grains, contacts, [3, 4, 5, 6], 20000, 0, source=ensemble)
    _, grids = angles.force_table_grids((grains, contacts), False, lambda *a: None)
    kw = dict(
        closure="separable",
        n_loads=128,
        seed=0,
        max_iterations=200,
        tolerance_l1=1e-6,
        tolerance_params=1e-5,
        dem_p=(inp.dem_forces, inp.dem_angles),
        n_available=inp.n_available,
        min_population=1000,
        grids=grids,
    )
    fab = {int(z): v for z, v in inp.fabrics.items()}
    fr = {int(z): float(v) for z, v in inp.fractions.items()}
    grid = _make_grid(_grid_settings(grids))
    key = mixture.mixture_key(fab, fr, 128, 0, 1.25, grid.nphi)
    rows, orig = [], mixture._mc_errors
    for r in range(n_rep):
        pops = mixture._draw_populations(
            fab, fr, 128, 0 if r == 0 else 1000 + r, 1.25, grid, inp.n_available
        )
        cap = {}

        def grab(p_, W, q, n, cap=cap):
            cap["bm"] = {
                f"Z{p.z}_{k}": v
                for p, w in zip(p_, W)
                for k, v in batch_means(p.s, p.t, w, tuple(q), n).items()
            }
            return orig(p_, W, q, n)

        mixture._mc_errors = grab
        t0 = time.process_time()
        res = mixture.solve_mixture(
            fab,
            fr,
            **kw,
            samples=(key, pops),
            n_bootstrap=0,
            fit_only=refinement.QUANTITIES,
            **refinement.BASE_MC,
        )
        mixture._mc_errors = orig
        rows.append(
            {
                "values": refinement._mixture_values(res),
                "jack": res.mc_error,
                "bm": cap["bm"],
                "cpu_s": time.process_time() - t0,
            }
        )
    return rows


def write(rows: list[dict], command: str) -> str:
    L = [
        "# The refinement check's Monte Carlo errors against solves on redrawn loads",
        "",
        f"`{command}`: the paper scene's `separable_by_z` on the same fabrics (20,000 per Z, "
        "Z = 6: 3,892), 128 loads per fabric, the loads of seed 0 and of seeds 1001..; per "
        "quantity the values of every solve, their standard deviation, and the mean over "
        "the solves of the jackknife error (8 groups, the check's) and of batch means (1/8 of "
        "the loads each).",
        "",
        "| quantity | values | sd over solves | jackknife | jackknife / sd | batch means |",
        "|---|---|---|---|---|---|",
    ]
    for q in rows[0]["values"]:
        x = np.array([r["values"][q] for r in rows])
        sd = float(x.std(ddof=1))
        j = float(np.mean([r["jack"][q] for r in rows]))
        b = float(np.mean([r["bm"][q] for r in rows]))
        ratio = "–" if sd <= 1e-9 * abs(float(x.mean())) else f"{j / sd:.2f}"  # round-off
        L.append(
            f"| {q} | {' '.join(f'{v:.4f}' for v in x)} | {sd:.5f} | {j:.5f} | {ratio} | {b:.5f} |"
        )
    L += [
        "",
        "## Reading",
        "",
        "The jackknife measures the load samples' noise at the fixed point's weights; the "
        "solves on redrawn loads also carry the fixed point's feedback (the force table "
        "estimated from the same states). Where the ratio is below 1 the feedback dominates: "
        "Z = 6's lsq_log beta. Everywhere else the jackknife is at least the spread "
        "(0.99 at the least; conservative: a fabric's loads are a Latin hypercube, a group "
        "a random part of its strata). Batch means agree with the jackknife, so sample "
        "size is not the cause.",
        "",
    ]
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ensemble")
    ap.add_argument("--replicates", type=int, default=6)
    ap.add_argument("--from-json", help="rows written by an earlier run (no solves)")
    a = ap.parse_args()
    if a.from_json:
        rows = json.loads(Path(a.from_json).read_text())
    else:
        rows = run(a.ensemble, a.replicates)
        OUT.with_suffix(".json").write_text(json.dumps(rows))
    OUT.write_text(
        write(rows, f"python perf/mc_error_replicates.py {a.ensemble} --replicates {len(rows)}")
    )
    print(OUT.read_text())


if __name__ == "__main__":
    main()
