"""Force network ensemble, speed against accuracy of the billiard walk: trajectories per chain
against the Monte Carlo error of beta (mle) per Z and of P_f(0), and the cost per packing split
into matrix, basis, start point and sampling.

Per packing and length n (trajectories per chain; 4 chains, burn-in 0.5, thin 5, the default
billiard settings) the fne rule's function (edwards.fne.chains.sample_packing) runs from the
packing file; CPU seconds from its own timings (time.process_time; one BLAS thread, low
priority, a shared 2-core machine). The Monte Carlo error of a number is that of its members'
mean (edwards.fne.diagnostics.summary over the chains' snapshots: the larger of sd/sqrt(ESS)
and the scatter of the chain means), against the DEM's 95% half-width of the same number
(dem_fits.json of the scene).

    python perf/bench_fne_billiard_trade.py results/paper --seeds 1 2 --lengths 25 50 100
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_fne_long import ZS, members  # noqa: E402

from edwards.fne import diagnostics  # noqa: E402
from edwards.fne.chains import FNESettings, sample_packing  # noqa: E402
from edwards.formats.packing import read_packing  # noqa: E402

OUT = Path(__file__).with_suffix(".md")


def half_widths(fits: dict) -> dict:
    """The DEM's 95% half-widths of beta (mle) per Z and of P_f(0)."""
    out = {}
    for z in ZS:
        ci = ((fits["beta"].get(z) or {}).get("estimators", {}).get("mle") or {}).get("ci95")
        out[f"beta_mle_{z}"] = None if not ci else (ci[1] - ci[0]) / 2
    ci = (fits["pf_features"].get("p0") or {}).get("ci95")
    out["p0"] = None if not ci else (ci[1] - ci[0]) / 2
    return out


def measure(run) -> dict:
    """Largest split R-hat over the traced scalars and the members' Monte Carlo errors."""
    out = {"rhat": max(v["rhat"] for v in run.diagnostics.values())}
    vals, _, ch = members(run, 0)
    for key in [f"beta_mle_{z}" for z in ZS] + ["p0"]:
        x = vals.get("pf_p0" if key == "p0" else key)
        if x is not None and np.all(np.isfinite(x)):
            s = diagnostics.summary(np.stack([x[ch == c] for c in np.unique(ch)]))
            out[key] = (s["mean"], s["mc_error"])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene_dir")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--lengths", type=int, nargs="+", default=[25, 50, 100])
    ap.add_argument("--boundary-width", type=float, default=4.0)
    a = ap.parse_args(argv)
    base = Path(a.scene_dir)
    hw = half_widths(json.loads((base / "tables" / "dem_fits.json").read_text()))
    keys = [f"beta_mle_{z}" for z in ZS] + ["p0"]
    L = [
        "# Force network ensemble: trajectories against Monte Carlo error (billiard walk)",
        "",
        __doc__.split("\n\n")[1].replace("\n", " "),
        "",
        "    python perf/bench_fne_billiard_trade.py " + " ".join(argv or sys.argv[1:]),
        "",
        "Each error cell: Monte Carlo error / the DEM's 95% half-width of the same number "
        "(the DEM's: " + ", ".join(f"{k} {hw[k]:.4f}" for k in keys if hw[k]) + ").",
        "",
        "| packing | trajectories per chain | matrix s | basis s | start s | sampling s | "
        "largest split-R-hat | " + " | ".join(keys) + " |",
        "|---|---|---|---|---|---|---|" + "---|" * len(keys),
    ]
    for seed in a.seeds:
        src = base / "packings" / f"seed{seed}.h5"
        pk = read_packing(src)
        for n in a.lengths:
            s = FNESettings(n_chains=4, n_sweeps=n, thin=5, seed=seed)
            run = sample_packing(pk, a.boundary_width, s, source=str(src))
            m, t = measure(run), run.timings
            cells = [f"{m[k][1] / hw[k]:.2f}" if k in m and hw[k] else "-" for k in keys]
            L.append(
                f"| seed{seed} | {n} | {t['matrix']:.1f} | {t['basis']:.1f} | "
                f"{t['start']:.1f} | {t['sampling']:.1f} | {m['rhat']:.2f} | "
                + " | ".join(cells)
                + " |"
            )
            print(L[-1], flush=True)
    OUT.write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
