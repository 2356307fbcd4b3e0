r"""The report's section "The theory by coordination number": the DEM's populations against
Edwards' measure on the packings' own mixed-Z fabric (:mod:`edwards.transport.mixture`).

Per population Z (every Z the mixture solved), for each quantity — sd(s) (the standard
deviation of s), the Gaussian parameter :math:`\sigma` of the paper's :math:`P_s` form
(maximum likelihood) and :math:`\beta` of eq. (5) (the paper's estimator
:data:`edwards.transport.BETA_PAPER_ESTIMATOR`, and maximum likelihood and moments beside
it) — the DEM's value with its bootstrap 95% interval (``dem_fits.json``), each mode's theory
value with its bootstrap spread over fabrics, and the paper's :math:`1/Z` or :math:`2Z - 4`.

Shapes: :func:`edwards.report.verdicts.theory_vs_population` (the report's one rule for a theory
density against a DEM population): the L1 distance of :math:`P_s` and of :math:`P_t` (t in
units of the population's mean) on the DEM's bins, against two scales measured on the DEM
itself, the *noise floor* (the distance between the population's two halves of packings) and
half the distance to the nearest significant neighbouring Z population.

The answer (:func:`answer`) is stated for the primary mode :data:`PRIMARY_MODE` (Edwards'
measure itself; the separable closure and the diagnostic are shown beside it and never change
the sentence): the slope of :math:`\beta` against Z of the theory, of the DEM and of the
paper (2), fitted by least squares over the solved populations, and per population whether
the theory's :math:`\beta` lies closer to the DEM's than half the distance to the neighbouring
DEM population (the scale that separates the populations).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from . import verdicts
from ..formats.fits_json import DemFits
from ..transport.fitting import BETA_PAPER_ESTIMATOR

#: The mode whose numbers the answer sentence states (Edwards' measure, not an approximation).
PRIMARY_MODE = "full_by_z"
#: Quantities of the table: (key, label, dem_fits group, dem estimator, theory group,
#: theory estimator, paper's value as a function of Z).
QUANTITIES = (
    ("sd_s", "sd(s)", "sigma_sd", None, "sigma", "sd", lambda z: 1.0 / z),
    ("sigma", "sigma (form, mle)", "sigma", "mle", "sigma", "mle", lambda z: 1.0 / z),
    ("beta", f"beta ({BETA_PAPER_ESTIMATOR})", "beta", BETA_PAPER_ESTIMATOR, "beta",
     BETA_PAPER_ESTIMATOR, lambda z: 2.0 * z - 4.0),
    ("beta_mle", "beta (mle)", "beta", "mle", "beta", "mle", lambda z: 2.0 * z - 4.0),
    ("beta_moments", "beta (moments)", "beta", "moments", "beta", "moments",
     lambda z: 2.0 * z - 4.0),
)


def _num(v):
    return None if v is None or not np.isfinite(v) else float(v)


def _dem_value(dem_fits: DemFits, group: str, est: str | None, z: int) -> dict:
    e = dem_fits.estimate(group, z, est)
    return {**e.as_json(), "value": _num(e.value)}


def shape_rows(grains: pd.DataFrame, contacts: pd.DataFrame, mixtures: Mapping, zs) -> list[dict]:
    """Shape verdicts of P_s and P_t per population and mode
    (:func:`edwards.report.verdicts.theory_vs_population`: L1 on the DEM's bins against the
    population's noise floor and half its distance to the nearest significant neighbouring
    Z), one row per (Z, density) with the verdict of every mode."""
    samples = verdicts.dem_samples(grains, contacts)
    rows = []
    for z in zs:
        for name in ("P_s", "P_t"):
            if str(z) not in samples[name]:
                continue
            row = {"z": int(z), "variable": name, "theory": {}}
            for mode, res in mixtures.items():
                pop = res.populations.get(z)
                if pop is None:
                    continue
                dens, edges = ((pop.P_s, res.s_edges) if name == "P_s"
                               else (pop.P_t, res.t_edges))
                v = verdicts.theory_vs_population(dens, edges, name, samples[name], str(z))
                row["theory"][mode] = v.as_dict()
                row["noise_floor"] = v.thresholds.get("noise_floor")
                row["scale"] = v.thresholds.get("scale")
                row["scale_source"] = v.threshold_source
            rows.append(row)
    return rows


def section(grains: pd.DataFrame, contacts: pd.DataFrame, dem_fits: DemFits,
            mixtures: Mapping) -> dict:
    """The section as a JSON-able dict: ``populations`` (per Z: fraction, fabric sizes, flags),
    ``rows`` (per Z and quantity: DEM, theory per mode, paper), ``shapes``
    (:func:`shape_rows`), ``modes`` (per mode: closure, convergence, multiplier, the scaling
    identity), ``excluded`` and the ``answer`` sentence."""
    if not mixtures:
        return {}
    zs = sorted({z for r in mixtures.values() for z in r.populations})
    pops = {}
    for z in zs:
        r = next(r for r in mixtures.values() if z in r.populations)
        p = r.populations[z]
        pops[str(z)] = {"fraction": p.fraction, "n_fabrics": p.n_fabrics,
                        "n_available": p.n_available, "small_sample": bool(p.small_sample),
                        "n_fabrics_dropped": p.n_fabrics_dropped}
    rows = []
    for key, label, dgroup, dest, tgroup, test, paper in QUANTITIES:
        for z in zs:
            th = {}
            for mode, res in mixtures.items():
                p = res.populations.get(z)
                if p is None:
                    continue
                th[mode] = {"value": _num(getattr(p, tgroup).get(test)),
                            "spread": _num(p.spread.get(f"{tgroup}_{test}", np.nan))}
            rows.append({"quantity": key, "label": label, "z": int(z),
                         "dem": _dem_value(dem_fits, dgroup, dest, z), "theory": th,
                         "paper": paper(z)})
    modes = {m: {"closure": r.closure, "converged": bool(r.converged),
                 "iterations": int(r.iterations), "lambda": r.lambda_, "mean_z": r.mean_z,
                 "identity_lhs": r.identity_lhs, "identity_rhs": r.identity_rhs,
                 "convergence": getattr(r, "convergence", None),
                 "refinement": getattr(r, "refinement", None)}
             for m, r in mixtures.items()}
    excluded = {str(z): n for r in mixtures.values() for z, n in r.excluded.items()}
    out = {"primary_mode": PRIMARY_MODE, "populations": pops, "rows": rows,
           "shapes": shape_rows(grains, contacts, mixtures, zs), "modes": modes,
           "excluded": excluded}
    out["answer"] = answer(out)
    return out


def _slope(zs, vals, errs=None):
    """Least-squares slope of ``vals`` against Z, weighted by 1/err^2 where every value has a
    positive error (the DEM's 95% intervals / 3.92), else unweighted; None below 2 values."""
    errs = errs or [None] * len(zs)
    ok = [(z, v, e) for z, v, e in zip(zs, vals, errs) if v is not None]
    if len(ok) < 2:
        return None
    z, v = (np.array([o[i] for o in ok], dtype=np.float64) for i in (0, 1))
    e = [o[2] for o in ok]
    w = None if any(x is None or not x > 0 for x in e) else 1.0 / np.asarray(e, np.float64)
    return float(np.polyfit(z, v, 1, w=w)[0])


def _ci_err(d: Mapping):
    ci = d.get("ci95")
    return None if not ci or ci[0] is None or ci[1] is None else (ci[1] - ci[0]) / 3.92


def pattern(sec: Mapping, quantity: str, mode: str) -> dict:
    """Theory (``mode``) against the DEM across populations for one quantity: the values, the
    least-squares slopes against Z, and per population whether the theory lies closer to the
    DEM than half the distance to the nearest neighbouring DEM population (that half-distance
    is the scale, printed with the verdict)."""
    rows = [r for r in sec["rows"] if r["quantity"] == quantity]
    zs = [r["z"] for r in rows]
    th = [r["theory"].get(mode, {}).get("value") for r in rows]
    dem = [r["dem"]["value"] for r in rows]
    close = []
    for i, r in enumerate(rows):
        if th[i] is None or dem[i] is None:
            continue
        nb = [abs(dem[j] - dem[i]) for j in (i - 1, i + 1)
              if 0 <= j < len(rows) and dem[j] is not None]
        if nb:
            close.append({"z": r["z"], "within": abs(th[i] - dem[i]) < 0.5 * min(nb),
                          "half_distance": 0.5 * min(nb), "difference": th[i] - dem[i]})
    return {"z": zs, "theory": th, "dem": dem, "paper": [r["paper"] for r in rows],
            "slope_theory": _slope(zs, th),
            "slope_dem": _slope(zs, dem, [_ci_err(r["dem"]) for r in rows]),
            "slope_paper": _slope(zs, [r["paper"] for r in rows]), "close": close,
            "n_within": sum(c["within"] for c in close), "n_judged": len(close)}


def answer(sec: Mapping) -> str:
    """The sentence that answers whether Edwards' measure on the mixed-Z fabric predicts the
    paper's per-Z patterns (module docstring), with the scales it used."""
    mode = sec["primary_mode"] if sec["primary_mode"] in sec["modes"] else next(iter(sec["modes"]))
    fmt = lambda v: "n/a" if v is None else f"{v:.2f}"  # noqa: E731
    b = pattern(sec, "beta", mode)
    sd = pattern(sec, "sd_s", mode)
    reproduces = b["n_judged"] > 0 and b["n_within"] == b["n_judged"]
    sd_ok = sd["n_judged"] > 0 and sd["n_within"] == sd["n_judged"]
    zs = ", ".join(map(str, b["z"]))
    halves = ", ".join(f"Z={c['z']}: {c['half_distance']:.2f}" for c in b["close"])
    others = {}
    for q in ("beta_mle", "beta_moments"):
        o = pattern(sec, q, mode)
        others[q] = f"{o['n_within']} of {o['n_judged']}"
    return (
        f"Edwards' measure inside the single-grain closure (grains independent, one shared "
        f"P_fθ) on the packings' own mixed-Z fabric ({mode}) gives beta "
        f"({BETA_PAPER_ESTIMATOR}) = {', '.join(fmt(v) for v in b['theory'])} for Z = {zs} "
        f"(DEM {', '.join(fmt(v) for v in b['dem'])}; the paper's 2Z - 4 = "
        f"{', '.join(f'{v:g}' for v in b['paper'])}; the flat measure alone Z - 2): it "
        f"{'reproduces' if reproduces else 'does not reproduce'} the DEM's beta by Z — beta "
        f"rises by {fmt(b['slope_theory'])} per contact in the theory against "
        f"{fmt(b['slope_dem'])} in the DEM (least squares weighted by its 95% intervals) and "
        f"2 in the paper, and lies within half the "
        f"distance to the neighbouring DEM population for {b['n_within']} of {b['n_judged']} "
        f"populations (half-distances "
        f"{halves}; beside it, not changing it: by mle {others['beta_mle']}, by moments "
        f"{others['beta_moments']}); "
        f"the standard deviation of s it {'reproduces' if sd_ok else 'does not reproduce'} "
        f"(theory {', '.join(fmt(v) for v in sd['theory'])}, DEM "
        f"{', '.join(fmt(v) for v in sd['dem'])}, paper 1/Z; within half the neighbour "
        f"distance for {sd['n_within']} of {sd['n_judged']}). Shapes, {mode}: "
        + "; ".join(f"{name} {_shape_counts(sec, name, mode)}" for name in ("P_s", "P_t"))
        + ".")


def _shape_counts(sec: Mapping, name: str, mode: str) -> str:
    codes = [r["theory"][mode]["verdict"] for r in sec.get("shapes", ())
             if r["variable"] == name and mode in r["theory"]]
    return ", ".join(f"{codes.count(c)} {c}" for c in ("agrees", "close", "disagrees")
                     if codes.count(c)) or "not judged"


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
    L = ["## The theory by coordination number", "",
         "Edwards' density of single-grain states solved for every coordination number of the "
         "packings in the DEM's proportions (one shared P_fθ over contact ends, one multiplier; "
         "edwards.transport.mixture). Theory values: ± is the bootstrap spread over the "
         f"population's fabrics. Primary mode of the answer: `{sec['primary_mode']}`; "
         "`dem_p_by_z` is a diagnostic (the DEM's measured P_fθ inserted once, not "
         "self-consistent).", "", f"**Answer.** {sec['answer']}", ""]
    L += ["| Z | x_Z | fabrics (of DEM grains) | small sample |", "|---|---|---|---|"]
    for z, p in sec["populations"].items():
        L.append(f"| {z} | {p['fraction']:.4f} | {p['n_fabrics']} ({p['n_available']}) | "
                 f"{'yes' if p['small_sample'] else 'no'} |")
    if sec["excluded"]:
        L += ["", "Not solved (DEM grains): " + ", ".join(f"Z = {z}: {n}" for z, n in
                                                         sec["excluded"].items())]
    L += ["", "| quantity | Z | DEM [95%] | " + " | ".join(f"theory {m}" for m in modes)
          + " | paper |", "|---|---|---|" + "---|" * len(modes) + "---|"]
    for r in sec["rows"]:
        L.append(f"| {r['label']} | {r['z']} | {_cell(r['dem'])} | "
                 + " | ".join(_cell(r["theory"].get(m)) for m in modes)
                 + f" | {r['paper']:.3f} |")
    L += ["", "Shapes (edwards.report.verdicts.theory_vs_population): L1 between the theory's and the "
          "DEM's P_s and P_t (t/⟨t⟩_Z) on the DEM's bins, judged against the population's noise "
          "floor (its two halves of packings) and half the distance to the nearest significant "
          "neighbouring Z population; each cell: L1, verdict.", "",
          "| Z | P | noise floor | neighbour distance | " + " | ".join(modes) + " |",
          "|---|---|---|---|" + "---|" * len(modes)]
    fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
    for r in sec["shapes"]:
        cells = []
        for m in modes:
            v = r["theory"].get(m)
            cells.append("n/a" if v is None else
                         f"{fmt(v['distances'].get('l1'))} {v['verdict']}")
        L.append(f"| {r['z']} | {r['variable']} | {fmt(r.get('noise_floor'))} | "
                 f"{fmt(r.get('scale'))} | " + " | ".join(cells) + " |")
    L += ["", "| mode | closure | converged | iterations | λ⟨f⟩ | mean Z | λ⟨t⟩ | (⟨Z⟩ − 4)/2 "
          "| J | refinement (largest change) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for m, d in sec["modes"].items():
        conv, ref = d.get("convergence") or {}, d.get("refinement")
        J = conv.get("J")
        rtxt = _refinement_cell(ref)
        L.append(f"| {m} | {d['closure']} | {d['converged']} | {d['iterations']} | "
                 f"{d['lambda']:.5f} | {d['mean_z']:.4f} | {d['identity_lhs']:.5f} | "
                 f"{d['identity_rhs']:.5f} | {'n/a' if J is None or J != J else f'{J:.5f}'} | "
                 f"{rtxt} |")
    return L + [""]


def _refinement_cell(ref) -> str:
    """The refinement check of one mode in a table cell: passes or FAILS, largest change."""
    if not ref:
        return "not run"
    m = ref.get("max_relative_change")
    return (f"{'passes' if ref['passes'] else '**FAILS**'} "
            f"({'n/a' if m is None else f'{m:.2%}'})")
