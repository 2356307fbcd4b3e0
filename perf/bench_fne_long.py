"""Long chains of the force network ensemble (edwards.fne) on one packing: R-hat against length.

One run of 4 chains x ``--sweeps`` sweeps (no burn-in, a snapshot every ``--thin`` sweeps);
then, for each chain length n of ``LENGTHS`` up to ``--sweeps``, the numbers a job of n sweeps
per chain would report (the first half discarded, sweeps n/2 .. n kept): per traced scalar
(per-Z beta by moments, sd(s), P_f(0), the random projection) its split-R-hat, integrated
autocorrelation time (sweeps) and effective sample size; beta of this packing per Z by the
study's headline estimator (mle) and by lsq_log, with Monte Carlo errors (the larger of
sd/sqrt(ESS) and the scatter of the chain means); the CPU time of such a job (matrix, basis,
start point, and 4 n sweeps at the measured cost per sweep). The reading extrapolates the
largest R-hat by a power law R-hat - 1 = a n^-b fitted to the measured lengths. Writes
CSV + Markdown.

    python perf/bench_fne_long.py PACKING.h5 --sweeps 1600

Timings are CPU seconds on a shared machine; they are a benchmark, never a test.
"""

from __future__ import annotations

import argparse
import pickle
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards.fne import diagnostics
from edwards.fne.chains import FNESettings, sample_packing
from edwards.fne.ensemble import member_values
from edwards.formats.packing import read_packing

LENGTHS = (100, 200, 400, 800, 1600)
ZS = ("3", "4", "5", "6")
N_PACKINGS, N_CORES = 8, 2
#: Cost of perf/bench_fne.md on the same packing, measured with the machine less loaded: CPU s
#: of matrix + basis + start point, and per sweep of one chain.
UNSHARED = {"setup": 0.04 + 3.01 + 2.16, "per_sweep": 0.0408}


def members(run, n_min: int) -> tuple[dict, np.ndarray, np.ndarray]:
    """member_values of every snapshot at sweep >= n_min // 2 (computed once for all lengths)."""
    sw, ch = run.snapshots["sweep"], run.snapshots["chain"]
    sel = sw >= n_min // 2
    keep = ~run.grains["rattler"]
    vals = member_values(
        run.grains["z"][keep],
        run.snapshots["w_x"][sel][:, keep],
        run.snapshots["w_y"][sel][:, keep],
        run.snapshots["pf_force"][sel],
    )
    return vals, sw[sel], ch[sel]


def rows_for(run, n: int, vals, sw, ch, cpu_s: float) -> list[dict]:
    """Long-format rows of a job of n sweeps per chain (module docstring)."""
    out = []
    tr = run.traces[:, n // 2 : n, :]
    for q, name in enumerate(run.trace_names):
        x = tr[:, :, q]
        if not np.all(np.isfinite(x)):
            continue
        d = diagnostics.summary(x)
        out.append({"sweeps_per_chain": n, "cpu_s": cpu_s, "kind": "traced", "quantity": name, **d})
    sel = (sw >= n // 2) & (sw < n)
    chains = np.unique(ch[sel])
    for z in ZS:
        for est in ("mle", "lsq_log"):
            x = vals.get(f"beta_{est}_{z}")
            if x is None or not np.all(np.isfinite(x[sel])):
                continue
            d = diagnostics.summary(np.stack([x[sel][ch[sel] == c] for c in chains]))
            d["tau_int"] *= run.settings.thin  # snapshots -> sweeps
            out.append(
                {
                    "sweeps_per_chain": n,
                    "cpu_s": cpu_s,
                    "kind": "estimate",
                    "quantity": f"beta_{est}_{z}",
                    **d,
                }
            )
    return out


def extrapolate(df, last: int | None = None) -> dict:
    """Power law fit of max R-hat - 1 against n (log-log least squares over every length, or
    over the ``last`` longest)."""
    m = df[df.kind == "traced"].groupby("sweeps_per_chain")["rhat"].max()
    mm = m if last is None else m.iloc[-last:]
    n, r = mm.index.to_numpy(float), mm.to_numpy() - 1.0
    b, loga = np.polyfit(np.log(n), np.log(r), 1)
    need = {
        thr: (float(np.exp((np.log(thr - 1.0) - loga) / b)) if b < 0 else float("inf"))
        for thr in (1.1, 1.05)
    }
    return {
        "slope": float(b),
        "a": float(np.exp(loga)),
        "need": need,
        "max_rhat": m,
        "lengths": [int(v) for v in n],
    }


def fmt(v, d=3):
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{d}f}"


def markdown(df, run, cost, fit, thin, t_fit) -> str:
    t, net = run.timings, run.network
    ns = sorted(df.sweeps_per_chain.unique())
    L = [
        "# Force network ensemble: long chains, R-hat against length",
        "",
        f"The paper scene's seed 1 packing: {net['n_nonrattlers']} non-rattlers, "
        f"{net['n_contacts']} network contacts, null-space dimension k = {net['k']}. One run "
        f"of 4 chains (starts: the DEM's forces, the analytic centre, two near-boundary "
        f"points) x {run.settings.n_sweeps} sweeps, a snapshot every {thin} sweeps; a job of "
        f"n sweeps per chain is read off its first n sweeps, sweeps n/2..n kept.",
        "",
        f"CPU seconds (shared, heavily loaded machine, low priority): matrix "
        f"{t['matrix']:.2f}, basis {t['basis']:.2f}, start point {t['start']:.2f}, sampling "
        f"{t['sampling']:.1f} "
        f"({1e3 * cost['per_sweep']:.1f} ms per sweep of k steps, traced scalars included); "
        f"fitting the snapshots with the study's estimators {t_fit:.1f} (this script, all "
        f"lengths at once). The CPU s column is setup + 4 n sweeps.",
        "",
        "## Split-R-hat / tau_int (sweeps) / ESS of each traced scalar",
        "",
        "| scalar | " + " | ".join(f"n = {n}" for n in ns) + " |",
        "|---|" + "---|" * len(ns),
    ]
    tr = df[df.kind == "traced"]
    for q in tr.quantity.unique():
        cells = []
        for n in ns:
            r = tr[(tr.quantity == q) & (tr.sweeps_per_chain == n)]
            cells.append(
                "n/a"
                if r.empty
                else f"{r.rhat.iloc[0]:.2f} / {r.tau_int.iloc[0]:.0f} / {r.ess.iloc[0]:.0f}"
            )
        L.append(f"| {q} | " + " | ".join(cells) + " |")
    cpu = df.groupby("sweeps_per_chain")["cpu_s"].first()
    L.append("| **max R-hat** | " + " | ".join(f"**{fit['max_rhat'][n]:.2f}**" for n in ns) + " |")
    L.append("| CPU s per packing | " + " | ".join(f"{cpu[n]:.0f}" for n in ns) + " |")
    L += [
        "",
        "## beta of this packing per Z (± Monte Carlo error; R-hat of the members)",
        "",
        "| estimator | Z | " + " | ".join(f"n = {n}" for n in ns) + " |",
        "|---|---|" + "---|" * len(ns),
    ]
    es = df[df.kind == "estimate"]
    for est in ("mle", "lsq_log"):
        for z in ZS:
            cells = []
            for n in ns:
                r = es[(es.quantity == f"beta_{est}_{z}") & (es.sweeps_per_chain == n)]
                cells.append(
                    "n/a"
                    if r.empty
                    else f"{r['mean'].iloc[0]:.3f} ± "
                    f"{r.mc_error.iloc[0]:.3f} ({r.rhat.iloc[0]:.2f})"
                )
            L.append(f"| {est} | {z} | " + " | ".join(cells) + " |")
    return "\n".join(L + ["", "## Reading", ""] + reading(df, fit, cost)) + "\n"


def reading(df, fit, cost) -> list[str]:
    c = lambda n, k=cost: k["setup"] + 4 * n * k["per_sweep"]  # noqa: E731
    scene = lambda n, k=cost: N_PACKINGS * c(n, k) / N_CORES / 3600  # noqa: E731

    def need(f):
        parts = []
        for thr in (1.1, 1.05):
            n = f["need"][thr]
            parts.append(
                f"R-hat < {thr} at n ≈ {n:.3g} sweeps per chain ({c(n) / 3600:.3g} CPU h "
                f"per packing, {scene(n):.3g} h wall for the scene's {N_PACKINGS} "
                f"packings on {N_CORES} cores; at perf/bench_fne.md's cost "
                f"{c(n, UNSHARED) / 3600:.3g} CPU h and {scene(n, UNSHARED):.3g} h)"
                if np.isfinite(n) and n < 1e7
                else f"R-hat < {thr}: n ≈ {n:.2g} (beyond any budget)"
                if np.isfinite(n)
                else f"R-hat < {thr}: not reached (R-hat does not fall with n)"
            )
        return (
            f"a = {f['a']:.3g}, b = {f['slope']:.2f} over n = "
            f"{', '.join(map(str, f['lengths']))}: " + "; ".join(parts)
        )

    ns = sorted(df.sweeps_per_chain.unique())
    es = df[df.kind == "estimate"]
    drift = []
    for q in es.quantity.unique():
        s = es[es.quantity == q].set_index("sweeps_per_chain")
        a, b = s.loc[ns[-2]], s.loc[ns[-1]]
        dz = abs(b["mean"] - a["mean"]) / np.hypot(a.mc_error, b.mc_error)
        drift.append((dz, q, b["mean"] - a["mean"]))
    drift.sort(reverse=True)
    worst = drift[0]
    n_out = sum(d > 2 for d, _, _ in drift)
    out = [
        f"Fit: the largest split-R-hat over the traced scalars, R-hat - 1 = a n^b, by "
        f"log-log least squares (b = -0.5 would be chains that have met and only average "
        f"down). All lengths: {need(fit)}."
    ]
    if fit.get("late"):
        out.append(f"The {len(fit['late']['lengths'])} longest only: {need(fit['late'])}.")
    out.append(
        f"Today's 100 sweeps cost {c(100):.0f} CPU s per packing at this run's cost per "
        f"sweep ({c(100, UNSHARED):.0f} at perf/bench_fne.md's). Between n = {ns[-2]} "
        f"and n = {ns[-1]} (disjoint kept windows, sweeps "
        f"{ns[-2] // 2}..{ns[-2]} and {ns[-1] // 2}..{ns[-1]}) the beta estimates (mle "
        f"and lsq_log, Z = 3..6) move by at most {worst[0]:.1f} combined Monte Carlo "
        f"errors ({worst[1]}, {worst[2]:+.3f}); {n_out} of {len(drift)} move by more "
        f"than 2. One packing, one seed: the extrapolations are indicative only."
    )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packing")
    ap.add_argument("--sweeps", type=int, default=1600)
    ap.add_argument("--thin", type=int, default=10)
    ap.add_argument("--boundary-width", type=float, default=4.0)
    ap.add_argument("--out", default=str(Path(__file__).with_suffix("")))
    ap.add_argument("--note", default="", help="a sentence appended to the reading")
    ap.add_argument("--cache", help="pickle of the run: read it if present, else write it")
    a = ap.parse_args(argv)
    settings = FNESettings(n_chains=4, n_sweeps=a.sweeps, burn_in=0.0, thin=a.thin, seed=1)
    if a.cache and Path(a.cache).exists():
        run = pickle.loads(Path(a.cache).read_bytes())
    else:
        run = sample_packing(
            read_packing(a.packing),
            a.boundary_width,
            settings,
            source=Path(a.packing).name,
            log=lambda m: print(m, flush=True),
        )
        if a.cache:
            Path(a.cache).write_bytes(pickle.dumps(run))
    lengths = [n for n in LENGTHS if n <= a.sweeps]
    t0 = time.process_time()
    vals, sw, ch = members(run, min(lengths))
    t_fit = time.process_time() - t0
    cost = {
        "setup": sum(run.timings[k] for k in ("matrix", "basis", "start")),
        "per_sweep": run.timings["sampling"] / (settings.n_chains * settings.n_sweeps),
    }
    rows = []
    for n in lengths:
        rows += rows_for(
            run, n, vals, sw, ch, cost["setup"] + settings.n_chains * n * cost["per_sweep"]
        )
    df = pd.DataFrame(rows)
    df.to_csv(a.out + ".csv", index=False, float_format="%.6g")
    fit = extrapolate(df)
    if len(lengths) >= 4:
        fit["late"] = extrapolate(df, last=3)
    md = markdown(df, run, cost, fit, a.thin, t_fit)
    Path(a.out + ".md").write_text(md + (f"\n{a.note}\n" if a.note else ""))
    print(Path(a.out + ".md").read_text())


if __name__ == "__main__":
    main()
