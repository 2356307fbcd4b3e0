r"""The report's section "The theory by coordination number": the DEM's populations against
Edwards' measure on the packings' own mixed-Z fabric (:mod:`edwards.transport.mixture`).

Per population Z (every Z the mixture solved), for each quantity — sd(s) (the standard
deviation of s), the Gaussian parameter :math:`\sigma` of the paper's :math:`P_s` form and
:math:`\beta` of eq. (5), each by its headline estimator
(:data:`edwards.stats.headline.HEADLINE`, maximum likelihood; for beta, least squares on
:math:`\ln P_t` and moments beside it) — the DEM's value with its bootstrap 95% interval
(``dem_fits.json``), each mode's theory value with its bootstrap spread over fabrics, and the
paper's :math:`1/Z` or :math:`2Z - 4`.

Per population the theory is judged against the DEM by intervals (:func:`judge`); the
quantities of s at Z = 3 are fixed by the fabric and flagged, not counted
(:func:`fixed_by_fabric`).

Shapes: :func:`edwards.report.verdicts.theory_vs_population` (the report's one rule for a theory
density against a DEM population): the L1 distance of :math:`P_s` and of :math:`P_t` (t in
units of the population's mean) on the DEM's bins, against the DEM's upper noise
(:mod:`edwards.stats.noise`) and half the distance to the nearest significant neighbouring Z
population.

The answer (:func:`answer`) is stated for the primary mode :data:`PRIMARY_MODE` (Edwards'
measure itself; the separable closure and the diagnostic are shown beside it and never change
the sentence): per population the verdict of :func:`judge`, and the slope of :math:`\beta`
against Z — unweighted least squares, the DEM's with its bootstrap interval over packings
(:func:`beta_slope`), against which the theory's slope and the paper's 2 are judged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from . import verdicts
from .verdicts import AGREES, CLOSE, DISAGREES, NOT_JUDGED
from ..base.numbers import finite
from ..formats.fits_json import DemFits
from ..stats import bootstrap
from ..stats import fits as _fits
from ..stats import headline as _headline
from ..stats import populations

#: The mode whose numbers the answer sentence states (Edwards' measure, not an approximation).
PRIMARY_MODE = "full_by_z"
_BETA = _headline.headline("beta")
_SIGMA = _headline.headline("sigma")
#: Quantities of the table: (key, label, dem_fits group, dem estimator, theory group,
#: theory estimator, paper's value as a function of Z). The first beta row is the headline
#: estimator (:data:`edwards.stats.headline.HEADLINE`); the others are shown beside it.
QUANTITIES = (
    ("sd_s", "sd(s)", "sigma_sd", None, "sigma", "sd", lambda z: 1.0 / z),
    ("sigma", f"sigma (form, {_SIGMA})", "sigma", _SIGMA, "sigma", _SIGMA, lambda z: 1.0 / z),
    ("beta", f"beta ({_BETA}, headline)", "beta", _BETA, "beta", _BETA, lambda z: 2.0 * z - 4.0),
    (
        "beta_lsq_log",
        "beta (lsq_log)",
        "beta",
        "lsq_log",
        "beta",
        "lsq_log",
        lambda z: 2.0 * z - 4.0,
    ),
    (
        "beta_moments",
        "beta (moments)",
        "beta",
        "moments",
        "beta",
        "moments",
        lambda z: 2.0 * z - 4.0,
    ),
)
#: Quantities of s, fixed at Z = 3 by the fabric: a grain with three contacts has its forces,
#: hence its s, fixed by the contact directions up to one scale, so every measure gives the
#: DEM's P_s at Z = 3 (shown, flagged, not evidence).
S_QUANTITIES = ("sd_s", "sigma", "P_s")
FABRIC_FIXED_Z = 3


def fixed_by_fabric(quantity: str, z: int) -> bool:
    """True where the quantity is fixed by the fabric (s at Z = 3: :data:`S_QUANTITIES`)."""
    return int(z) == FABRIC_FIXED_Z and quantity in S_QUANTITIES


def _dem_value(dem_fits: DemFits, group: str, est: str | None, z: int) -> dict:
    e = dem_fits.estimate(group, z, est)
    return {**e.as_json(), "value": finite(e.value)}


def shape_rows(grains: pd.DataFrame, contacts: pd.DataFrame, mixtures: Mapping, zs) -> list[dict]:
    """Shape verdicts of P_s and P_t per population and mode
    (:func:`edwards.report.verdicts.theory_vs_population`: L1 on the DEM's bins against the
    population's noise floor and half its distance to the nearest significant neighbouring
    Z), one row per (Z, density) with the verdict of every mode."""
    samples = populations.dem_samples(grains, contacts)
    rows = []
    for z in zs:
        for name in ("P_s", "P_t"):
            if str(z) not in samples[name]:
                continue
            row = {
                "z": int(z),
                "variable": name,
                "theory": {},
                "fixed_by_fabric": fixed_by_fabric(name, z),
            }
            for mode, res in mixtures.items():
                pop = res.populations.get(z)
                if pop is None:
                    continue
                dens, edges = (pop.P_s, res.s_edges) if name == "P_s" else (pop.P_t, res.t_edges)
                v = verdicts.theory_vs_population(dens, edges, name, samples[name], str(z))
                row["theory"][mode] = v.as_dict()
                row["noise_floor"] = v.thresholds.get("noise_floor")
                row["scale"] = v.thresholds.get("scale")
                row["scale_source"] = v.threshold_source
            rows.append(row)
    return rows


def section(
    grains: pd.DataFrame, contacts: pd.DataFrame, dem_fits: DemFits, mixtures: Mapping
) -> dict:
    """The section as a JSON-able dict: ``populations`` (per Z: fraction, fabric sizes, flags),
    ``rows`` (per Z and quantity: DEM, theory per mode, paper), ``shapes``
    (:func:`shape_rows`), ``modes`` (per mode: closure, convergence, multiplier, the scaling
    identity), ``excluded`` and the ``answer`` sentence."""
    if not mixtures:
        return {}
    zs = sorted({z for r in mixtures.values() for z in r.populations})
    sig = verdicts.significant_z(dict(dem_fits.z_count))
    pops = {}
    for z in zs:
        r = next(r for r in mixtures.values() if z in r.populations)
        p = r.populations[z]
        pops[str(z)] = {
            "fraction": p.fraction,
            "n_fabrics": p.n_fabrics,
            "n_available": p.n_available,
            "small_sample": bool(p.small_sample),
            "n_fabrics_dropped": p.n_fabrics_dropped,
        }
    rows = []
    for key, label, dgroup, dest, tgroup, test, paper in QUANTITIES:
        for z in zs:
            th = {}
            for mode, res in mixtures.items():
                p = res.populations.get(z)
                if p is None:
                    continue
                th[mode] = {
                    "value": finite(getattr(p, tgroup).get(test)),
                    "spread": finite(p.spread.get(f"{tgroup}_{test}", np.nan)),
                }
            rows.append(
                {
                    "quantity": key,
                    "label": label,
                    "z": int(z),
                    "dem": _dem_value(dem_fits, dgroup, dest, z),
                    "theory": th,
                    "paper": paper(z),
                }
            )
    modes = {
        m: {
            "closure": r.closure,
            "converged": bool(r.converged),
            "iterations": int(r.iterations),
            "lambda": r.lambda_,
            "mean_z": r.mean_z,
            "identity_lhs": r.identity_lhs,
            "identity_rhs": r.identity_rhs,
            "convergence": getattr(r, "convergence", None),
            "refinement": getattr(r, "refinement", None),
        }
        for m, r in mixtures.items()
    }
    excluded = {str(z): n for r in mixtures.values() for z, n in r.excluded.items()}
    out = {
        "primary_mode": PRIMARY_MODE,
        "populations": pops,
        "rows": rows,
        "shapes": shape_rows(grains, contacts, mixtures, zs),
        "modes": modes,
        "excluded": excluded,
        "headline": dict(_headline.HEADLINE),
        "beta_slope": beta_slope(grains, [z for z in zs if str(z) in sig]),
    }
    out["answer"] = answer(out)
    return out


def _slope(zs, vals):
    """Unweighted least-squares slope of ``vals`` against Z (every population alike); None
    below 2 values."""
    ok = [(z, v) for z, v in zip(zs, vals) if v is not None]
    if len(ok) < 2:
        return None
    z, v = (np.array([o[i] for o in ok], dtype=np.float64) for i in (0, 1))
    return float(np.polyfit(z, v, 1)[0])


def judge(
    theory: float | None,
    spread: float | None,
    dem: float | None,
    ci,
    half_distance: float | None,
    *,
    fixed: bool = False,
) -> dict:
    r"""The theory's value against the DEM's, judged by intervals: ``agrees`` when the
    difference is within the combined 95% half width :math:`h = \sqrt{h_{DEM}^2 + (1.96\,
    s_{th})^2}` (:math:`h_{DEM}` the DEM interval's half on the theory's side, :math:`s_{th}`
    the theory's spread over fabrics); ``close`` when within half the distance to the
    neighbouring DEM population; else ``disagrees``. ``fixed``: the value is fixed by the
    fabric (:func:`fixed_by_fabric`): judged and shown, flagged, not counted."""
    if theory is None or dem is None:
        return {"verdict": NOT_JUDGED, "counted": False}
    d = theory - dem
    h_dem = None
    if ci and ci[0] is not None and ci[1] is not None:
        h_dem = (ci[1] - dem) if d > 0 else (dem - ci[0])
    h = None if h_dem is None else math.hypot(h_dem, 1.96 * (spread or 0.0))
    code = (
        AGREES
        if h is not None and abs(d) <= h
        else CLOSE
        if half_distance is not None and abs(d) < half_distance
        else DISAGREES
    )
    return {
        "verdict": code,
        "difference": d,
        "half_width": h,
        "half_distance": half_distance,
        "in_half_widths": None if not h else abs(d) / h,
        "fixed_by_fabric": bool(fixed),
        "counted": not fixed,
    }


def pattern(sec: Mapping, quantity: str, mode: str) -> dict:
    """Theory (``mode``) against the DEM across populations for one quantity: the values, the
    unweighted least-squares slopes against Z, and per population the verdict of
    :func:`judge` (intervals; the half-distance to the nearest neighbouring DEM population is
    the scale of ``close``; s at Z = 3 flagged as fixed by the fabric)."""
    rows = [r for r in sec["rows"] if r["quantity"] == quantity]
    zs = [r["z"] for r in rows]
    th = [r["theory"].get(mode, {}).get("value") for r in rows]
    sp = [r["theory"].get(mode, {}).get("spread") for r in rows]
    dem = [r["dem"]["value"] for r in rows]
    close = []
    for i, r in enumerate(rows):
        if th[i] is None or dem[i] is None:
            continue
        nb = [
            abs(dem[j] - dem[i])
            for j in (i - 1, i + 1)
            if 0 <= j < len(rows) and dem[j] is not None
        ]
        half = 0.5 * min(nb) if nb else None
        j = judge(
            th[i],
            sp[i],
            dem[i],
            r["dem"].get("ci95"),
            half,
            fixed=fixed_by_fabric(quantity, r["z"]),
        )
        close.append({"z": r["z"], "within": j["verdict"] == AGREES, **j})
    counted = [c for c in close if c["counted"]]
    return {
        "z": zs,
        "theory": th,
        "dem": dem,
        "paper": [r["paper"] for r in rows],
        "slope_theory": _slope(zs, th),
        "slope_dem": _slope(zs, dem),
        "slope_paper": _slope(zs, [r["paper"] for r in rows]),
        "close": close,
        "n_within": sum(c["verdict"] == AGREES for c in counted),
        "n_close": sum(c["verdict"] == CLOSE for c in counted),
        "n_judged": len(counted),
    }


def beta_slope(
    grains: pd.DataFrame, zs, *, n_bootstrap: int = verdicts.N_BOOTSTRAP, seed: int = 0
) -> dict:
    """The DEM's slope of the headline beta against Z over the populations ``zs`` with its
    bootstrap interval over packings (:func:`edwards.stats.bootstrap.slope_over_packings`:
    unweighted, the populations of one packing resampled together)."""
    nr = ~grains["rattler"].to_numpy(bool)
    z = grains["z"].to_numpy(np.int64)
    t, g = grains["t"].to_numpy(np.float64), grains["seed"].to_numpy()
    pops = {
        int(k): (t[nr & (z == int(k))], g[nr & (z == int(k))])
        for k in zs
        if np.sum(nr & (z == int(k))) >= 2
    }

    def est(x, w):
        f = _fits.fit_beta(x, w, _BETA)
        return f.value if f.fitted else float("nan")

    if len(pops) < 2:
        return {"slope": None, "ci95": None, "values": {}, "n_bootstrap": 0, "by": None}
    return bootstrap.slope_over_packings(
        pops, est, n_bootstrap=n_bootstrap, rng=np.random.default_rng(seed)
    )


def slope_verdicts(slope: Mapping, theory_slope: float | None, paper: float = 2.0) -> dict:
    """The paper's 2 per contact and the theory's slope against the DEM's interval:
    {``paper``, ``theory``: ``agrees`` (inside), ``disagrees`` or ``not judged``}."""
    ci = slope.get("ci95")

    def v(x):
        if x is None or ci is None:
            return NOT_JUDGED
        return AGREES if ci[0] <= x <= ci[1] else DISAGREES

    return {"paper": v(paper), "theory": v(theory_slope)}


def _fmt(v):
    return "n/a" if v is None else f"{v:.2f}"


def _per_z(p: Mapping) -> str:
    return "; ".join(
        f"Z={c['z']}: {c['verdict']}"
        + (
            ""
            if c.get("half_width") is None
            else f" ({c['difference']:+.3f} against ±{c['half_width']:.3f})"
        )
        + (" — fixed by the fabric, not evidence" if c.get("fixed_by_fabric") else "")
        for c in p["close"]
    )


def answer(sec: Mapping) -> str:
    """The sentence that answers whether Edwards' measure on the mixed-Z fabric predicts the
    paper's per-Z patterns (module docstring), with the scales it used."""
    mode = sec["primary_mode"] if sec["primary_mode"] in sec["modes"] else next(iter(sec["modes"]))
    b = pattern(sec, "beta", mode)
    sd = pattern(sec, "sd_s", mode)
    reproduces = b["n_judged"] > 0 and b["n_within"] == b["n_judged"]
    sd_ok = sd["n_judged"] > 0 and sd["n_within"] == sd["n_judged"]
    zs = ", ".join(map(str, b["z"]))
    others = {q: pattern(sec, q, mode) for q in ("beta_lsq_log", "beta_moments")}
    sl = sec.get("beta_slope") or {}
    ci = sl.get("ci95")
    slz = {int(z) for z in sl.get("values") or {}}
    # the theory's slope over the populations of the DEM's slope (like for like)
    th_slope = (
        _slope(
            [z for z in b["z"] if z in slz], [v for z, v in zip(b["z"], b["theory"]) if z in slz]
        )
        if slz
        else b["slope_theory"]
    )
    sv = slope_verdicts(sl, th_slope) if sl else {"paper": NOT_JUDGED, "theory": NOT_JUDGED}
    over = f" over Z = {', '.join(str(z) for z in sorted(slz))}" if slz else ""
    dem_slope = (
        f"{_fmt(sl.get('slope'))} [{_fmt(ci[0])}, {_fmt(ci[1])}] in the DEM "
        f"(unweighted least squares, 95% bootstrap interval over packings)"
        if ci
        else f"{_fmt(b['slope_dem'])} in the DEM (no interval)"
    )
    return (
        f"Edwards' measure inside the single-grain closure (grains independent, one shared "
        f"P_fθ) on the packings' own mixed-Z fabric ({mode}) gives beta "
        f"({_BETA}, the headline estimator) = {', '.join(_fmt(v) for v in b['theory'])} for "
        f"Z = {zs} (DEM {', '.join(_fmt(v) for v in b['dem'])}; the paper's 2Z - 4 = "
        f"{', '.join(f'{v:g}' for v in b['paper'])}; the flat measure alone Z - 2): it "
        f"{'reproduces' if reproduces else 'does not reproduce'} the DEM's beta by Z — "
        f"{b['n_within']} of {b['n_judged']} populations within the combined 95% half widths "
        f"({_per_z(b)}); beta rises{over} by {_fmt(th_slope)} per contact in the theory "
        f"({sv['theory']} with the DEM's interval) against {dem_slope} and 2 in the paper "
        f"({sv['paper']}); beside it, not changing it: by lsq_log "
        f"{others['beta_lsq_log']['n_within']} of {others['beta_lsq_log']['n_judged']}, by "
        f"moments {others['beta_moments']['n_within']} of {others['beta_moments']['n_judged']}"
        f". The standard deviation of s it {'reproduces' if sd_ok else 'does not reproduce'}"
        f" (theory {', '.join(_fmt(v) for v in sd['theory'])}, DEM "
        f"{', '.join(_fmt(v) for v in sd['dem'])}, paper 1/Z; {sd['n_within']} of "
        f"{sd['n_judged']} within the intervals: {_per_z(sd)}). Shapes, {mode}: "
        + "; ".join(f"{name} {_shape_counts(sec, name, mode)}" for name in ("P_s", "P_t"))
        + "."
    )


def _shape_counts(sec: Mapping, name: str, mode: str) -> str:
    rows = [r for r in sec.get("shapes", ()) if r["variable"] == name and mode in r["theory"]]
    codes = [r["theory"][mode]["verdict"] for r in rows if not r.get("fixed_by_fabric")]
    fixed = [r["z"] for r in rows if r.get("fixed_by_fabric")]
    return (
        ", ".join(f"{codes.count(c)} {c}" for c in verdicts.JUDGED if codes.count(c)) or NOT_JUDGED
    ) + (f" (Z = {', '.join(map(str, fixed))} fixed by the fabric, not counted)" if fixed else "")


def _cell(d: Mapping | None) -> str:
    if not d or d.get("value") is None:
        return "n/a"
    txt = f"{d['value']:.3f}"
    if d.get("ci95"):
        txt += f" [{d['ci95'][0]:.3f}, {d['ci95'][1]:.3f}]"
    elif d.get("spread") is not None:
        txt += f" ± {d['spread']:.3f}"
    return txt


def render(sec: Mapping) -> list[str]:
    """Markdown lines of the section (empty if the scene solves no theory by Z)."""
    if not sec:
        return []
    modes = list(sec["modes"])
    L = [
        "## The theory by coordination number",
        "",
        "Edwards' density of single-grain states solved for every coordination number of the "
        "packings in the DEM's proportions (one shared P_fθ over contact ends, one multiplier; "
        "edwards.transport.mixture). Theory values: ± is the bootstrap spread over the "
        f"population's fabrics. Primary mode of the answer: `{sec['primary_mode']}`; "
        "`dem_p_by_z` is a diagnostic (the DEM's measured P_fθ inserted once, not "
        "self-consistent).",
        "",
        f"**Answer.** {sec['answer']}",
        "",
    ]
    L += ["| Z | x_Z | fabrics (of DEM grains) | small sample |", "|---|---|---|---|"]
    for z, p in sec["populations"].items():
        L.append(
            f"| {z} | {p['fraction']:.4f} | {p['n_fabrics']} ({p['n_available']}) | "
            f"{'yes' if p['small_sample'] else 'no'} |"
        )
    if sec["excluded"]:
        L += [
            "",
            "Not solved (DEM grains): "
            + ", ".join(f"Z = {z}: {n}" for z, n in sec["excluded"].items()),
        ]
    L += [
        "",
        "| quantity | Z | DEM [95%] | " + " | ".join(f"theory {m}" for m in modes) + " | paper |",
        "|---|---|---|" + "---|" * len(modes) + "---|",
    ]
    for r in sec["rows"]:
        L.append(
            f"| {r['label']} | {r['z']} | {_cell(r['dem'])} | "
            + " | ".join(_cell(r["theory"].get(m)) for m in modes)
            + f" | {r['paper']:.3f} |"
        )
    L += [
        "",
        "Theory against DEM per population (edwards.report.byz.judge): *agrees* = the "
        "difference within the combined 95% half width √(h_DEM² + (1.96 s_th)²) (h_DEM the "
        "DEM interval's half on the theory's side, s_th the theory's spread over fabrics), "
        "*close* = within half the distance to the nearest neighbouring DEM population, "
        "*disagrees* = beyond. s at Z = 3 (sd(s), sigma, P_s) is fixed by the fabric — a "
        "three-contact grain's forces are fixed by its contact directions up to one scale — "
        "so every measure gives it: shown, flagged, not counted.",
        "",
    ]
    sl = sec.get("beta_slope") or {}
    if sl.get("ci95"):
        L += [
            f"Slope of beta ({sec.get('headline', {}).get('beta', 'mle')}) against Z, DEM: "
            f"{sl['slope']:.3f} [{sl['ci95'][0]:.3f}, {sl['ci95'][1]:.3f}] (unweighted least "
            f"squares over Z = {', '.join(str(z) for z in sl['values'])}; 95% bootstrap "
            f"interval, {sl['n_bootstrap']} replicates resampling {sl['by']}, every "
            "population refitted).",
            "",
        ]
    L += [
        "Shapes (edwards.report.verdicts.theory_vs_population): L1 between the theory's and the "
        "DEM's P_s and P_t (t/⟨t⟩_Z) on the DEM's bins, judged against the population's upper "
        "noise (the noise floor: the mean over the splits of its packings into halves, "
        "corrected to the full sample) and half the distance to the nearest significant "
        "neighbouring Z population; each cell: L1, verdict.",
        "",
        "| Z | P | noise floor | neighbour distance | " + " | ".join(modes) + " |",
        "|---|---|---|---|" + "---|" * len(modes),
    ]
    fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
    for r in sec["shapes"]:
        cells = []
        for m in modes:
            v = r["theory"].get(m)
            cells.append("n/a" if v is None else f"{fmt(v['distances'].get('l1'))} {v['verdict']}")
        L.append(
            f"| {r['z']} | {r['variable']} | {fmt(r.get('noise_floor'))} | "
            f"{fmt(r.get('scale'))} | " + " | ".join(cells) + " |"
        )
    L += [
        "",
        "| mode | closure | converged | iterations | λ⟨f⟩ | mean Z | λ⟨t⟩ | (⟨Z⟩ − 4)/2 "
        "| J | refinement (worst change against its threshold) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m, d in sec["modes"].items():
        conv, ref = d.get("convergence") or {}, d.get("refinement")
        J = conv.get("J")
        rtxt = _refinement_cell(ref)
        L.append(
            f"| {m} | {d['closure']} | {d['converged']} | {d['iterations']} | "
            f"{d['lambda']:.5f} | {d['mean_z']:.4f} | {d['identity_lhs']:.5f} | "
            f"{d['identity_rhs']:.5f} | {'n/a' if J is None or J != J else f'{J:.5f}'} | "
            f"{rtxt} |"
        )
    return L + [""]


def _refinement_cell(ref) -> str:
    """The refinement check of one mode in a table cell: passes or FAILS, the worst quantity's
    change beside its threshold (edwards.transport.refinement: the tolerance, or for redrawn
    samples the larger of it and their Monte Carlo allowance), to three decimals (a change of
    1.0019% must not print as the 1.00% it is judged against)."""
    if not ref:
        return "not run"
    verdict = "passes" if ref["passes"] else "**FAILS**"
    w = ref.get("worst")
    if w is None:
        m, tol = ref.get("max_relative_change"), ref.get("tolerance")
        against = "" if tol is None else f" against {tol:.0%}"
        return f"{verdict} ({'n/a' if m is None else f'{m:.3%}'}{against})"
    r = w["relative_change"]
    return (
        f"{verdict} (worst: {w['setting']} {w['quantity']} "
        f"{'n/a' if r is None else f'{abs(r):.3%}'} against {w['threshold']:.3%})"
    )
