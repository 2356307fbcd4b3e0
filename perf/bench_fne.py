"""Speed against accuracy of the force network ensemble (edwards.fne) on one packing.

One run of 4 chains x ``--sweeps`` sweeps (no burn-in, a snapshot every ``--thin`` sweeps) of
a packing; then, for each chain length n of ``LENGTHS``, the estimate that a job of n sweeps
per chain would report (the first half discarded, the snapshots of sweeps n/2 .. n): beta
(lsq_log) per Z and P_f(0) of that packing with its Monte Carlo error, the members' spread,
the largest split-R-hat of the traced scalars, and the CPU time (matrix, basis, start point,
and 4 n sweeps at the measured cost per sweep). Beside it the DEM's 95% half-interval of the
same quantity from the scene's dem_fits.json (8 packings; one packing's would be about
sqrt(8) wider). Writes CSV + Markdown.

    python perf/bench_fne.py results/paper/packings/seed1.h5 results/paper/tables/dem_fits.json \
        --summary results/paper/fne/summary.json      # and the scene's jobs, by phase

    python perf/bench_fne.py --jobs-only results/paper/fne/summary.json   # that table only

Timings are CPU seconds on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from edwards.fne import diagnostics
from edwards.fne.chains import FNESettings, sample_packing
from edwards.fne.ensemble import member_values
from edwards.formats.fits_json import read_dem_fits
from edwards.formats.packing import read_packing

LENGTHS = (25, 50, 100, 200, 400)
ZS = ("3", "4", "5", "6")


def prefix(run, n: int) -> dict:
    """The numbers a job of n sweeps per chain would report (module docstring)."""
    sw, ch = run.snapshots["sweep"], run.snapshots["chain"]
    sel = (sw >= n // 2) & (sw < n)
    keep = ~run.grains["rattler"]
    vals = member_values(
        run.grains["z"][keep],
        run.snapshots["w_x"][sel][:, keep],
        run.snapshots["w_y"][sel][:, keep],
        run.snapshots["pf_force"][sel],
    )
    chains = np.unique(ch[sel])
    out = {}
    for name, x in vals.items():
        if np.all(np.isfinite(x)):
            out[name] = diagnostics.summary(np.stack([x[ch[sel] == c] for c in chains]))
    tr = run.traces[:, n // 2 : n, :]
    out["max_rhat_traced"] = max(diagnostics.split_rhat(tr[:, :, q]) for q in range(tr.shape[2]))
    return out


def table(run, dem, n_chains: int) -> pd.DataFrame:
    per_sweep = run.timings["sampling"] / (n_chains * run.settings.n_sweeps)
    setup = sum(run.timings[k] for k in ("matrix", "basis", "start"))
    rows = []
    for n in LENGTHS:
        if n > run.settings.n_sweeps:
            continue
        p = prefix(run, n)
        row = {
            "sweeps_per_chain": n,
            "cpu_s": setup + n_chains * n * per_sweep,
            "max_rhat_traced": p["max_rhat_traced"],
        }
        for z in ZS:
            d = p.get(f"beta_lsq_log_{z}")
            e = dem.estimate("beta", z, "lsq_log")
            half = None if e.ci95 is None else (e.ci95[1] - e.ci95[0]) / 2
            row.update(
                {
                    f"beta_{z}": d and d["mean"],
                    f"mc_beta_{z}": d and d["mc_error"],
                    f"sd_beta_{z}": d and d["sd"],
                    f"dem_half_ci_beta_{z}": half,
                }
            )
        d = p.get("pf_p0")
        row.update({"p0": d and d["mean"], "mc_p0": d and d["mc_error"]})
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(df, run, src) -> str:
    t = run.timings
    n = run.network
    per_sweep = t["sampling"] / (run.settings.n_chains * run.settings.n_sweeps)
    L = [
        "# Force network ensemble: sweeps against Monte Carlo error",
        "",
        f"Packing `{src}`: {n['n_nonrattlers']} non-rattlers, {n['n_contacts']} network "
        f"contacts ({n['n_wall_contacts']} with walls), rank {n['rank']}, null-space "
        f"dimension k = {n['k']}, DEM residual {n['dem_residual']:.2g} x <f>.",
        "",
        f"CPU seconds (one core, shared machine): matrix {t['matrix']:.2f}, basis (one "
        f"sparse LU of the completed equilibrium matrix, k solves, QR) {t['basis']:.2f}, "
        f"start point (analytic centre, Dikin rounding) {t['start']:.2f}, sampling "
        f"{1e3 * per_sweep:.1f} ms per sweep of k steps (traced scalars included).",
        "",
        "Per chain length n (4 chains from the DEM's forces, the analytic centre and two "
        "near-boundary points; sweeps n/2..n kept; a snapshot every "
        f"{run.settings.thin} sweeps): beta (lsq_log) of this packing per Z ± its Monte "
        "Carlo error (the larger of sd/sqrt(ESS) and the scatter of the chain means) and "
        "the DEM's 95% half-interval over the scene's 8 packings; P_f(0); the largest "
        "split-R-hat of the traced scalars; CPU seconds of a job.",
        "",
        "| n | CPU s | " + " | ".join(f"beta Z={z} (DEM ±)" for z in ZS) + " | P_f(0) | max R̂ |",
        "|---|---|" + "---|" * len(ZS) + "---|---|",
    ]
    f = lambda v, d=3: "n/a" if v is None or not np.isfinite(v) else f"{v:.{d}f}"  # noqa: E731
    for _, r in df.iterrows():
        cells = [
            f"{f(r[f'beta_{z}'], 2)} ± {f(r[f'mc_beta_{z}'])} ({f(r[f'dem_half_ci_beta_{z}'], 2)})"
            for z in ZS
        ]
        L.append(
            f"| {int(r['sweeps_per_chain'])} | {r['cpu_s']:.1f} | "
            + " | ".join(cells)
            + f" | {f(r['p0'])} ± {f(r['mc_p0'])} | {f(r['max_rhat_traced'])} |"
        )
    return "\n".join(L + [""] + reading(df)) + "\n"


def reading(df) -> list[str]:
    """The table's reading: the shortest chains whose Monte Carlo errors are all below a
    fifth of the DEM's 95% half-intervals (one packing; the scene's 8 pooled have about
    1/sqrt(8) of it), and the R-hat of the traced scalars there."""
    ratio = np.nanmax(
        np.stack([df[f"mc_beta_{z}"] / df[f"dem_half_ci_beta_{z}"] for z in ZS]), axis=0
    )
    ok = df[ratio < 0.2]
    if ok.empty:
        return [
            "No chain length brings every Monte Carlo error of beta below a fifth of the "
            "DEM's half-interval."
        ]
    r = ok.iloc[0]
    moves = {z: float(df[f"beta_{z}"].max() - df[f"beta_{z}"].min()) for z in ZS}
    zmax = max(moves, key=moves.get)
    return [
        f"Reading: from n = {int(r['sweeps_per_chain'])} sweeps per chain "
        f"({r['cpu_s']:.1f} CPU s for this packing) every Monte Carlo error of beta is below "
        f"a fifth of the DEM's 95% half-interval (largest ratio "
        f"{ratio[ok.index[0]]:.2f}); the scene's estimate pools 8 packings, a further "
        f"factor ~1/sqrt(8). The traced scalars' split-R-hat there is "
        f"{r['max_rhat_traced']:.2f}: the chains from different starts have not met in "
        f"the slowest directions (integrated autocorrelation of order 10^2 sweeps), so the "
        f"Monte Carlo error takes the scatter of the chain means; the estimates of beta "
        f"move between lengths by up to {moves[zmax]:.2f} (Z = {zmax}; DEM half-interval "
        f"{df[f'dem_half_ci_beta_{zmax}'].iloc[0]:.2f}), more than the smallest quoted "
        f"errors."
    ]


def jobs_table(summary_path) -> list[str]:
    """The scene's fne jobs (``fne/summary.json``): per packing k and CPU s by phase."""
    import json

    d = json.loads(Path(summary_path).read_text())
    st = d["settings"]
    L = [
        "",
        f"## The scene's jobs ({st['n_chains']} chains x {st['n_sweeps']} sweeps, "
        f"`{summary_path}`)",
        "",
        "| seed | k | matrix | basis | start | sampling | total |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in d["packings"]:
        s = p["seconds"]
        L.append(
            f"| {p['seed']} | {p['network']['k']} | {s['matrix']:.2f} | {s['basis']:.2f} | "
            f"{s['start']:.2f} | {s['sampling']:.2f} | {sum(s.values()):.1f} |"
        )
    return L


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing", nargs="?")
    ap.add_argument("dem_fits", nargs="?")
    ap.add_argument("--summary", help="the scene's fne/summary.json: append its jobs' cost")
    ap.add_argument(
        "--jobs-only",
        metavar="SUMMARY",
        help="append the jobs table of SUMMARY to the existing Markdown only",
    )
    ap.add_argument("--sweeps", type=int, default=400)
    ap.add_argument("--thin", type=int, default=5)
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--out", default=str(Path(__file__).with_suffix("")))
    a = ap.parse_args(argv)
    if a.jobs_only:
        md = Path(a.out + ".md")
        text = md.read_text().split("\n## The scene's jobs")[0].rstrip("\n")
        md.write_text(text + "\n" + "\n".join(jobs_table(a.jobs_only)) + "\n")
        return
    settings = FNESettings(n_chains=4, n_sweeps=a.sweeps, burn_in=0.0, thin=a.thin, seed=1)
    run = sample_packing(
        read_packing(a.packing), a.boundary_width, settings, source=Path(a.packing).name, log=print
    )
    df = table(run, read_dem_fits(a.dem_fits), settings.n_chains)
    df.to_csv(a.out + ".csv", index=False, float_format="%.6g")
    extra = "\n".join(jobs_table(a.summary)) + "\n" if a.summary else ""
    Path(a.out + ".md").write_text(markdown(df, run, Path(a.packing).name) + extra)
    print(Path(a.out + ".md").read_text())


if __name__ == "__main__":
    main()
