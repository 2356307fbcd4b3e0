r"""The report away from isotropy: the like-for-like comparison of DEM and theory for an
anisotropic loading (``fit_parameters.json["anisotropy"]``, section "Away from isotropy" of
``report.md``).

A scene is anisotropic when the figures' loading has a target
:math:`\langle w_x\rangle/\langle w_y\rangle \ne 1` or its packings a stress ratio
:math:`\sigma_{xx}/\sigma_{yy} \ne 1` (:func:`edwards.scene.is_anisotropic`; from the
data and the configuration, not the scene's name). Then the paper's claims that assume
isotropy (:data:`edwards.claims.ISOTROPIC_CLAIMS`: the centred P_s form with sigma = 1/4 or
1/Z, the isotropic solution's beta = 5) are shown but not judged, and this module states
instead, DEM against the theory solved at the DEM's own loading:

* the mean and the standard deviation of s and beta (maximum likelihood and least squares on
  log P_t) of all interior non-rattlers and by Z, with the DEM's 95% bootstrap intervals;
  the theory (whose fabric is that of the Z = 4 grains) is compared with "all" and "Z = 4"
  by the rule of :func:`edwards.claims.judge` with the theory's value in the role of the
  claim (agrees: inside the DEM's interval);
* the shape distances of P_f, P_x, P_y, P_s, P_t with the DEM's noise floor
  (:func:`edwards.claims._shape_verdict`);
* the ratio check: the DEM's :math:`\langle w_x\rangle/\langle w_y\rangle` of the interior
  non-rattlers (all Z) against each theory mode's achieved ratio, passing when the relative
  difference is at most :data:`RATIO_TOLERANCE`;
* the packings' achieved :math:`\sigma_{xx}/\sigma_{yy}` against the scene's target.

Units: s and the ratios are dimensionless; beta of t in units of its mean within the
population (:mod:`edwards.fits`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from . import bootstrap, claims as claims_mod, paper, stats
from .distances import theory_component_density
from .scene import is_anisotropic

#: The ratio check passes when |achieved / DEM - 1| is at most this (issue: within 1%).
RATIO_TOLERANCE = 0.01
#: Populations of the moment table, and those the theory (Z = 4 fabric) is compared with.
POPULATIONS = ("all", *(str(z) for z in paper.Z_POPULATIONS))
THEORY_POPULATIONS = ("all", str(paper.Z_THEORY))
#: Quantities of the moment table: (key, label).
QUANTITIES = (("mean_s", "mean of s"), ("sd_s", "standard deviation of s"),
              ("beta_mle", "beta (mle)"), ("beta_lsq_log", "beta (lsq_log)"))

__all__ = ["RATIO_TOLERANCE", "anisotropic", "dem_moments",
           "theory_mean_s", "packing_stress", "ratio_check", "shape_inputs", "section"]


def anisotropic(ratio_targets, stress_ratio=None, packing_ratios=()) -> bool:
    """The report's decision: any of the figure loading's theory ratios (one per mode), the
    scene's ``stress_ratio`` or a packing's recorded ``stress_ratio`` differs from 1."""
    return is_anisotropic(stress_ratio, *ratio_targets, *packing_ratios)


# ----------------------------------------------------------------------------- DEM side
def _interval(reps: np.ndarray) -> list[float] | None:
    reps = reps[np.isfinite(reps)]
    return None if reps.size < 2 else [float(v) for v in np.percentile(reps, [2.5, 97.5])]


def _loads(grains) -> tuple[np.ndarray, np.ndarray]:
    """w_x, w_y of every row: the table's columns, or from t and s (w = t (1 +- s) / 2)."""
    if "w_x" in grains and "w_y" in grains:
        return grains["w_x"].to_numpy(np.float64), grains["w_y"].to_numpy(np.float64)
    t, s = grains["t"].to_numpy(np.float64), grains["s"].to_numpy(np.float64)
    return 0.5 * t * (1 + s), 0.5 * t * (1 - s)


def dem_moments(grains, *, n_bootstrap: int = 200, seed: int = 0,
                min_packings: int = bootstrap.MIN_PACKINGS) -> dict:
    r"""The DEM's mean of s per population and its
    :math:`\langle w_x\rangle/\langle w_y\rangle`, with bootstrap 95% intervals.

    ``grains``: the interior grains table (:func:`edwards.tables.read_tables`); rattlers are
    left out. Resampling units: packings when there are at least ``min_packings``, grains
    otherwise (:func:`edwards.bootstrap.resample_packings`); ``numpy.random.default_rng(seed)``.
    Returns ``{"mean_s": {population: {value, ci95, n}}, "ratio": {value, ci95, n}}`` with
    populations "all" and str(Z) for Z in 3, 4, 5 (value None without grains); the ratio is
    :math:`\sum w_x / \sum w_y` over all interior non-rattlers.
    """
    nr = ~grains["rattler"].to_numpy(bool)
    s = grains["s"].to_numpy(np.float64)[nr]
    z = grains["z"].to_numpy(np.int64)[nr]
    wx, wy = (w[nr] for w in _loads(grains))
    seeds = grains["seed"].to_numpy()[nr]
    useeds = np.unique(seeds)
    by_packing = bootstrap.resample_packings(useeds.size, min_packings)
    codes = np.searchsorted(useeds, seeds) if by_packing else np.arange(s.size)
    n_units = useeds.size if by_packing else s.size
    W = bootstrap.draw(n_units, 0, int(n_bootstrap), np.random.default_rng(seed),
                       by_packing).grains

    def unit_sums(values, mask):
        return np.bincount(codes[mask], weights=values[mask], minlength=n_units)

    out = {"mean_s": {}}
    for key in POPULATIONS:
        m = np.ones(s.size, bool) if key == "all" else z == int(key)
        n = int(m.sum())
        if n == 0:
            out["mean_s"][key] = {"value": None, "ci95": None, "n": 0}
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            reps = (W @ unit_sums(s, m)) / (W @ unit_sums(np.ones(s.size), m))
        out["mean_s"][key] = {"value": float(s[m].mean()), "ci95": _interval(reps), "n": n}
    every = np.ones(s.size, bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        reps = (W @ unit_sums(wx, every)) / (W @ unit_sums(wy, every))
    out["ratio"] = {"value": float(wx.sum() / wy.sum()) if s.size else None,
                    "ci95": _interval(reps), "n": int(s.size)}
    return out


def packing_stress(paths: Sequence) -> list[dict]:
    r"""Per packing: ``seed``, ``sigma_xx``, ``sigma_yy``, ``sigma_xy`` (the virial stress
    tensor, walls included, units of k: attributes ``stress_xx``, ``stress_yy``,
    ``stress_xy`` of :mod:`edwards.packing_io`), ``ratio`` = sigma_xx / sigma_yy and
    ``stress_ratio`` (attribute ``stress_ratio_target``); None where a file (of an older
    version) does not record them."""
    import h5py

    out = []
    for p in paths:
        with h5py.File(p, "r") as h5:
            a = dict(h5.attrs)
        xx, yy, xy = (float(a[k]) if k in a else None
                      for k in ("stress_xx", "stress_yy", "stress_xy"))
        out.append({"seed": int(a["seed"]) if "seed" in a else None, "sigma_xx": xx,
                    "sigma_yy": yy, "sigma_xy": xy,
                    "ratio": xx / yy if xx is not None and yy else None,
                    "stress_ratio": float(a["stress_ratio_target"])
                    if "stress_ratio_target" in a else None})
    return out


# ----------------------------------------------------------------------------- theory side
def theory_mean_s(result) -> float:
    r"""Mean of s of a theory solution from its density ``P_s`` on ``s_edges`` (bin
    centres; normalised over the grid)."""
    p, e = np.asarray(result.P_s, float), np.asarray(result.s_edges, float)
    m = p * np.diff(e)
    return float(np.sum(0.5 * (e[1:] + e[:-1]) * m) / np.sum(m))


def shape_inputs(grains, contacts, result) -> tuple[dict, dict]:
    """DEM samples and theory densities of the shape distances away from isotropy:
    :func:`edwards.distances.dem_shape_samples` and
    :func:`edwards.distances.theory_shape_densities` plus ``P_y`` (f_y/<f> over the same
    contact rows; the theory's by :func:`edwards.distances.theory_component_density`)."""
    from .distances import dem_shape_samples, theory_shape_densities

    samples = dem_shape_samples(grains, contacts)
    rows = stats.force_rows(grains, contacts)
    f = contacts["force"].to_numpy(np.float64)[rows]
    fy = contacts["f_y"].to_numpy(np.float64)[rows]
    samples["P_y"] = (fy / (f.mean() if f.size else 1.0), contacts["seed"].to_numpy()[rows])
    refs = dict(theory_shape_densities(result))
    refs["P_y"] = theory_component_density(result, "y")
    return samples, refs


def ratio_check(dem_ratio: float | None, achieved: float | None,
                tolerance: float = RATIO_TOLERANCE) -> dict:
    """``relative_difference`` = achieved / DEM - 1 and ``passes`` (|.| <= ``tolerance``);
    both None without the two numbers."""
    if dem_ratio is None or achieved is None or not np.isfinite([dem_ratio, achieved]).all():
        return {"relative_difference": None, "passes": None}
    rel = float(achieved) / float(dem_ratio) - 1.0
    return {"relative_difference": rel, "passes": bool(abs(rel) <= tolerance)}


# ----------------------------------------------------------------------------- the section
def theory_record(result, entry: Mapping) -> dict:
    """What the section needs of one theory solve: its ratios (target, achieved, and in
    ``recorded`` where the target came from: the file's ``loading_source``, e.g.
    ``ratio_source`` "config" or "tables" with the DEM's ``ratio_dem``), the mean and
    standard deviation of s, beta by the two estimators of the moment table. ``entry``:
    :func:`edwards.report.theory_entry` of the same solve."""
    src = getattr(result, "loading_source", None) or {}
    extra = {k: (v if isinstance(v, str) else float(v)) for k, v in src.items()
             if isinstance(v, (str, int, float, np.floating, np.integer))}
    return {"ratio_target": entry["ratio_target"], "ratio_achieved": entry["ratio_achieved"],
            "converged": entry["converged"], "recorded": extra,
            "mean_s": theory_mean_s(result), "sd_s": entry["sigma"].get("sd"),
            "beta_mle": entry["beta"].get("mle"), "beta_lsq_log": entry["beta"].get("lsq_log")}


def _dem_value(dem: Mapping, moments: Mapping, key: str, pop: str) -> dict:
    if key == "mean_s":
        return dict(moments["mean_s"].get(pop) or {"value": None, "ci95": None, "n": 0})
    if key == "sd_s":
        e = dem.get("sigma_sd", {}).get(pop) or {}
    else:
        e = ((dem["beta"].get(pop) or {}).get("estimators") or {}).get(key.split("_", 1)[1]) or {}
    return {"value": e.get("value"), "ci95": e.get("ci95"), "n": e.get("n")}


def moment_rows(dem: Mapping, moments: Mapping, theory: Mapping[str, Mapping],
                tolerance: float) -> list[dict]:
    """Rows {``key``, ``quantity``, ``population``, ``dem`` {value, ci95, n}, ``theory``
    {mode: value}, ``verdicts`` {mode: code}, ``verdict_texts`` {mode: text}}; the theory is
    judged (:func:`edwards.claims.judge`, its value in the role of the claim) on the
    populations of :data:`THEORY_POPULATIONS` only."""
    rows = []
    for key, label in QUANTITIES:
        for pop in POPULATIONS:
            d = _dem_value(dem, moments, key, pop)
            th = {m: t.get(key) for m, t in theory.items()} if pop in THEORY_POPULATIONS else {}
            judged = {m: (claims_mod.judge(v, d["value"], d["ci95"], None, tolerance)
                          if v is not None else ("not judged", "not judged (no estimate)"))
                      for m, v in th.items()}
            rows.append({"key": key, "quantity": label,
                         "population": "all" if pop == "all" else f"Z = {pop}", "dem": d,
                         "theory": th, "verdicts": {m: v[0] for m, v in judged.items()},
                         "verdict_texts": {m: v[1] for m, v in judged.items()}})
    return rows


def _stress(stress: Sequence[Mapping], target) -> dict:
    recorded = [p for p in stress if p.get("ratio") is not None]
    t = target if target is not None else next(
        (p["stress_ratio"] for p in stress if p.get("stress_ratio") is not None), None)
    dev = [abs(p["ratio"] / t - 1.0) for p in recorded] if t else []
    return {"target": t, "recorded": bool(recorded) and len(recorded) == len(stress),
            "packings": [dict(p) for p in stress],
            "mean_ratio": float(np.mean([p["ratio"] for p in recorded])) if recorded else None,
            "max_relative_deviation": max(dev) if dev else None}


def section(dem: Mapping, theories: Mapping, entries: Mapping[str, Mapping], *,
            moments: Mapping, shapes: Mapping, stress: Sequence[Mapping], loading: str,
            stress_ratio, paper_mode: str | None, tolerance: float) -> dict:
    """``fit_parameters.json["anisotropy"]`` (README, "Figures and report"): ``loading``,
    ``paper_mode``, ``not_applicable`` (claim ids shown but not judged), ``theory`` {mode:
    :func:`theory_record`}, ``moments`` (:func:`moment_rows`), ``shapes`` [{``name``,
    ``mode``, ``l1``, ``ci95``, ``noise_floor``, ``verdict``, ``verdict_text``}], ``ratio``
    {``dem`` {value, ci95, n}, ``tolerance``, ``theory`` {mode: {``achieved``, ``target``,
    ``relative_difference``, ``passes``}}}, ``stress`` {``target``, ``recorded``,
    ``packings``, ``mean_ratio``, ``max_relative_deviation``}, ``summary``.

    ``theories``: {mode: TransportResult} and ``entries``: {mode: theory entry} of the
    figures' loading; ``moments``: :func:`dem_moments`; ``shapes``: {mode: shape distances};
    ``stress``: :func:`packing_stress`; ``stress_ratio``: the scene's target.
    """
    th = {m: theory_record(theories[m], entries[m]) for m in entries}
    shape_rows = []
    order = ("P_f", "P_x", "P_y", "P_s", "P_t")
    for mode, by_name in shapes.items():
        for name in sorted(by_name, key=lambda k: order.index(k) if k in order else 99):
            d = by_name[name]
            code, text = claims_mod._shape_verdict(d, tolerance)
            shape_rows.append({"name": name, "mode": mode, "l1": d.get("l1"),
                               "ci95": d.get("ci95"), "noise_floor": d.get("noise_floor"),
                               "verdict": code, "verdict_text": text})
    dem_ratio = moments["ratio"]
    ratio = {"dem": dict(dem_ratio), "tolerance": RATIO_TOLERANCE,
             "theory": {m: {"achieved": t["ratio_achieved"], "target": t["ratio_target"],
                            **ratio_check(dem_ratio["value"], t["ratio_achieved"])}
                        for m, t in th.items()}}
    out = {"loading": loading, "paper_mode": paper_mode,
           "not_applicable": list(claims_mod.ISOTROPIC_CLAIMS), "theory": th,
           "moments": moment_rows(dem, moments, th, tolerance), "shapes": shape_rows,
           "ratio": ratio, "stress": _stress(stress, stress_ratio)}
    out["summary"] = summary(out)
    return out


def summary(sec: Mapping) -> str:
    """One or two sentences: the paper mode's like-for-like verdicts and the ratio check."""
    mode = sec["paper_mode"]
    codes = [r["verdicts"][mode] for r in sec["moments"] if mode in r["verdicts"]]
    codes += [r["verdict"] for r in sec["shapes"] if r["mode"] == mode]
    n = {c: codes.count(c) for c in ("agrees", "close", "disagrees", "not judged")}

    def verb(k, one, many):
        return f"{n[k]} {one if n[k] == 1 else many}"

    unjudged = f" ({n['not judged']} not judged)" if n["not judged"] else ""
    s = (f"Away from isotropy (loading `{sec['loading']}`, theory mode {mode}): of "
         f"{len(codes)} like-for-like comparisons of the theory with the DEM (moments of s, "
         f"beta, shapes), {verb('agrees', 'agrees', 'agree')}, "
         f"{verb('close', 'is close', 'are close')} and "
         f"{verb('disagrees', 'disagrees', 'disagree')}{unjudged}.")
    r = sec["ratio"]
    rc = r["theory"].get(mode) or {}
    if rc.get("passes") is not None:
        s += (f" The theory's achieved <w_x>/<w_y> = {rc['achieved']:.4g} is "
              f"{rc['relative_difference']:+.2%} from the DEM's {r['dem']['value']:.4g}: "
              f"{'passes' if rc['passes'] else 'FAILS'} the {r['tolerance']:.0%} check.")
    return s
