r"""The report away from isotropy: the like-for-like comparison of DEM and theory for an
anisotropic loading (``fit_parameters.json["anisotropy"]``, section "Away from isotropy" of
``report.md``).

A scene is anisotropic when the figures' loading has a target
:math:`\langle w_x\rangle/\langle w_y\rangle \ne 1` or its packings a stress ratio
:math:`\sigma_{xx}/\sigma_{yy} \ne 1` (:func:`edwards.pipeline.scene.is_anisotropic`; from the
data and the configuration, not the scene's name). Then the paper's claims that assume
isotropy (:data:`edwards.report.claims.ISOTROPIC_CLAIMS`: the centred P_s form with sigma = 1/4 or
1/Z, the isotropic solution's beta = 5) are shown but not judged, and this module states
instead, DEM against the theory solved at the DEM's own loading:

* the mean and the standard deviation of s and beta (maximum likelihood and least squares on
  log P_t) of all interior non-rattlers and by Z, with the DEM's 95% bootstrap intervals;
  the theory (whose fabric is that of the Z = 4 grains) is compared with "all" and "Z = 4"
  by :func:`edwards.report.verdicts.value_verdict`, the theory's value in the role of the claim:
  *agrees* inside the DEM's 95% interval, *close* within half the gap between the DEM's
  values of this quantity at Z = 4 and at its nearest significant neighbouring Z
  (:func:`value_scale`), else *disagrees*. The primary estimator of beta is maximum
  likelihood (:data:`PRIMARY`); the least-squares row is shown with its own verdict and
  never counts in the summary nor widens a verdict;
* the shape distances of P_f, P_x, P_y, P_s, P_t (theory against the DEM's interior
  non-rattlers) by :func:`edwards.report.verdicts.shape_verdict`: *agrees* when the lower end of
  the L1 interval is not above the DEM's noise floor (two halves of the packings), *close*
  within half the L1 distance between the DEM's Z = 4 population and its nearest
  significant neighbouring Z population on the same bins (:func:`shape_scales`), else
  *disagrees*;
* the ratio check: the DEM's :math:`\langle w_x\rangle/\langle w_y\rangle` of the interior
  non-rattlers (all Z) against each theory mode's achieved ratio, passing when the relative
  difference is at most :data:`RATIO_TOLERANCE` (a fixed requirement on the solve, printed
  as its threshold);
* the packings' achieved :math:`\sigma_{xx}/\sigma_{yy}` against the scene's target.

Every judged row carries ``thresholds`` and ``threshold_source`` (what the verdict compared
with, and where each threshold came from); no threshold is a fixed fraction except the ratio
check's.

Units: s and the ratios are dimensionless; beta of t in units of its mean within the
population (:mod:`edwards.stats.fits`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..stats import bootstrap, fits, ensemble
from . import claims as claims_mod
from ..base import paper
from . import verdicts as V
from ..stats.distances import l1_distance, theory_component_density
from ..pipeline.scene import is_anisotropic

#: The ratio check passes when |achieved / DEM - 1| is at most this (within 1%): a fixed
#: requirement that the theory was solved at the DEM's own loading, not a scale of the data.
RATIO_TOLERANCE = 0.01
#: Where the ratio check's threshold comes from (printed beside it).
RATIO_SOURCE = "fixed: the theory's achieved ratio must be the DEM's to within 1%"
#: Populations of the moment table, and those the theory (Z = 4 fabric) is compared with.
POPULATIONS = ("all", *(str(z) for z in paper.Z_POPULATIONS))
THEORY_POPULATIONS = ("all", str(paper.Z_THEORY))
#: Quantities of the moment table: (key, label).
QUANTITIES = (("mean_s", "mean of s"), ("sd_s", "standard deviation of s"),
              ("beta_mle", "beta (mle)"), ("beta_lsq_log", "beta (lsq_log)"))
#: The primary estimator of each quantity, declared in advance: only these rows count in the
#: summary; the others are shown with their own verdict and never widen one.
PRIMARY = ("mean_s", "sd_s", "beta_mle")
#: The shape densities of the section, in the order of the table.
SHAPES = ("P_f", "P_x", "P_y", "P_s", "P_t")

__all__ = ["RATIO_TOLERANCE", "PRIMARY", "anisotropic", "dem_moments", "theory_mean_s",
           "packing_stress", "ratio_check", "shape_inputs", "shape_scales", "value_scale",
           "section"]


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

    ``grains``: the interior grains table (:func:`edwards.formats.tables.read_tables`); rattlers are
    left out. Resampling units: packings when there are at least ``min_packings``, grains
    otherwise (:func:`edwards.stats.bootstrap.resample_packings`); ``numpy.random.default_rng(seed)``.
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
    ``stress_xy`` of :mod:`edwards.formats.packing`), ``ratio`` = sigma_xx / sigma_yy and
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
    :func:`edwards.stats.distances.dem_shape_samples` and
    :func:`edwards.stats.distances.theory_shape_densities` plus ``P_y`` (f_y/<f> over the same
    contact rows; the theory's by :func:`edwards.stats.distances.theory_component_density`)."""
    from ..stats.distances import dem_shape_samples, theory_shape_densities

    samples = dem_shape_samples(grains, contacts)
    rows = ensemble.force_rows(grains, contacts)
    f = contacts["force"].to_numpy(np.float64)[rows]
    fy = contacts["f_y"].to_numpy(np.float64)[rows]
    samples["P_y"] = (fy / (f.mean() if f.size else 1.0), contacts["seed"].to_numpy()[rows])
    refs = dict(theory_shape_densities(result))
    refs["P_y"] = theory_component_density(result, "y")
    return samples, refs


def significant_z(grains) -> list[str]:
    """The Z keys (str) of the significant populations: at least
    :data:`edwards.report.verdicts.SIGNIFICANT_FRACTION` of the interior non-rattlers."""
    nr = ~grains["rattler"].to_numpy(bool)
    z = grains["z"].to_numpy(np.int64)[nr]
    if not z.size:
        return []
    zs, n = np.unique(z, return_counts=True)
    return [str(k) for k, c in zip(zs, n) if c / z.size >= V.SIGNIFICANT_FRACTION]


def z_shape_samples(grains, contacts, names: Sequence[str] = SHAPES
                    ) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The DEM's samples of the section's shapes per coordination number, each population in
    its own units: {name: {str(Z): (values (N,), seeds (N,))}} for ``P_f`` (f/<f>_Z),
    ``P_x``, ``P_y`` (f_x/<f>_Z, f_y/<f>_Z) over the contact rows of the interior non-rattlers
    with that Z (a contact between two such grains counts once for each), ``P_s`` (s) and
    ``P_t`` (t/<t>_Z) over those grains (:func:`edwards.report.verdicts.dem_samples` plus the
    force components); only the densities in ``names``."""
    import pandas as pd

    nr = ~grains["rattler"].to_numpy(bool)
    z, seed = grains["z"].to_numpy(np.int64), grains["seed"].to_numpy()
    s, t = grains["s"].to_numpy(np.float64), grains["t"].to_numpy(np.float64)
    key = pd.MultiIndex.from_arrays([seed, grains["grain"].to_numpy()])
    ckey = pd.MultiIndex.from_arrays([contacts["seed"].to_numpy(),
                                      contacts["grain"].to_numpy()])
    cz = pd.Series(np.where(nr, z, -1), index=key).reindex(ckey).to_numpy()
    f = contacts["force"].to_numpy(np.float64)
    force = {"P_f": f, **{n: contacts[c].to_numpy(np.float64)
                          for n, c in (("P_x", "f_x"), ("P_y", "f_y")) if n in names}}
    cs = contacts["seed"].to_numpy()
    out = {name: {} for name in names}
    for k in np.unique(z[nr]):
        m, cm = nr & (z == k), cz == k
        mf = f[cm].mean() if cm.any() else 1.0
        mt = t[m].mean() if m.any() else 1.0
        for n, v in force.items():
            if n in names:
                out[n][str(k)] = (v[cm] / mf, cs[cm])
        if "P_s" in names:
            out["P_s"][str(k)] = (s[m], seed[m])
        if "P_t" in names:
            out["P_t"][str(k)] = (t[m] / mt, seed[m])
    return out


def shape_scales(grains, contacts, references: Mapping, *,
                 significant: Sequence[str] | None = None) -> dict[str, dict]:
    """The scale of each shape verdict: the L1 distance, on the reference's (the theory's)
    bins, between the DEM's Z = 4 population (the theory's Z) and its nearest significant
    neighbouring Z population (Z = 3 or 5; :func:`z_shape_samples`).

    ``references``: {name: (density (B,), edges (B+1,))} (:func:`shape_inputs`' second
    value); ``significant``: Z keys that count as neighbours (default
    :func:`significant_z`). Returns {name: {``scale`` (None without a significant Z = 4
    population or neighbour), ``neighbour`` (its Z key or None), ``source`` (text)}}."""
    sig = significant_z(grains) if significant is None else [str(k) for k in significant]
    zs = z_shape_samples(grains, contacts, [n for n in references if n in SHAPES])
    here = str(paper.Z_THEORY)
    out = {}
    for name, (_, edges) in references.items():
        edges = np.asarray(edges, dtype=np.float64)
        by_z = zs.get(name, {})
        nb = [k for k in sig if abs(int(k) - int(here)) == 1 and k in by_z]
        if here not in sig or here not in by_z or not nb:
            out[name] = {"scale": None, "neighbour": None,
                         "source": f"none (no significant Z = {here} population with a "
                                   "significant neighbour)"}
            continue
        dens = {k: fits.density(by_z[k][0], edges) for k in (here, *nb)}
        d = {k: l1_distance(dens[here], dens[k], edges) for k in nb}
        k = min(d, key=d.get)
        out[name] = {"scale": float(d[k]), "neighbour": k,
                     "source": f"L1 between the DEM's Z = {here} and Z = {k} populations "
                               "on the theory's bins"}
    return out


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
    :func:`edwards.report.parameters.theory_entry` of the same solve."""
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


def _significant_dem(dem: Mapping) -> list[str]:
    frac = dem.get("Z_fraction") or {}
    return sorted((z for z in frac if float(frac[z]) >= V.SIGNIFICANT_FRACTION), key=int)


def value_scale(dem: Mapping, moments: Mapping, key: str,
                significant: Sequence[str] | None = None) -> tuple[float | None, str]:
    """The scale of a moment verdict: the smallest gap between the DEM's value of quantity
    ``key`` (:data:`QUANTITIES`) at Z = 4 (the theory's Z; also for "all") and at a
    significant neighbouring Z (``significant``; default: the Z of ``dem["Z_fraction"]`` at
    least :data:`edwards.report.verdicts.SIGNIFICANT_FRACTION`). Returns ``(gap or None, source)``."""
    sig = _significant_dem(dem) if significant is None else [str(k) for k in significant]
    here = str(paper.Z_THEORY)
    v4 = claims_mod._finite(_dem_value(dem, moments, key, here)["value"])
    gaps = {}
    for k in sig:
        if abs(int(k) - int(here)) != 1 or v4 is None or here not in sig:
            continue
        v = claims_mod._finite(_dem_value(dem, moments, key, k)["value"])
        if v is not None:
            gaps[k] = abs(v4 - v)
    if not gaps:
        return None, "none"
    k = min(gaps, key=gaps.get)
    label = dict(QUANTITIES)[key]
    return gaps[k], f"gap between the DEM's {label} at Z = {here} and Z = {k}"


def moment_rows(dem: Mapping, moments: Mapping, theory: Mapping[str, Mapping]) -> list[dict]:
    """Rows {``key``, ``quantity``, ``population``, ``primary`` (the declared estimator,
    :data:`PRIMARY`), ``dem`` {value, ci95, n}, ``theory`` {mode: value}, ``verdicts`` {mode:
    code}, ``verdict_texts`` {mode: text}, ``thresholds`` {``ci95``, ``half_scale``,
    ``scale``}, ``threshold_source`` and ``scale_source`` (the gap's, :func:`value_scale`)};
    the theory is judged
    (:func:`edwards.report.verdicts.value_verdict`, its value in the role of the claim, the scale
    :func:`value_scale`) on the populations of :data:`THEORY_POPULATIONS` only (the other
    rows: DEM only, no thresholds)."""
    rows = []
    sig = _significant_dem(dem)
    for key, label in QUANTITIES:
        scale, scale_src = value_scale(dem, moments, key, sig)
        for pop in POPULATIONS:
            d = _dem_value(dem, moments, key, pop)
            judged_here = pop in THEORY_POPULATIONS
            th = {m: t.get(key) for m, t in theory.items()} if judged_here else {}
            judged = {m: V.value_verdict(v, d["value"], d["ci95"], scale=scale,
                                         scale_source=scale_src, claimed="theory's value")
                      if claims_mod._finite(v) is not None else V.not_judged("no estimate")
                      for m, v in th.items()}
            ci = d["ci95"]
            has_ci = ci is not None and all(claims_mod._finite(c) is not None for c in ci)
            thresholds = {"ci95": list(ci) if has_ci else None,
                          "half_scale": None if scale is None else scale / 2, "scale": scale}
            source = (("the DEM's 95% bootstrap interval" if has_ci else "no interval")
                      + f"; scale: {scale_src}")
            rows.append({"key": key, "quantity": label,
                         "population": "all" if pop == "all" else f"Z = {pop}",
                         "primary": key in PRIMARY, "dem": d, "theory": th,
                         "verdicts": {m: v.code for m, v in judged.items()},
                         "verdict_texts": {m: v.text for m, v in judged.items()},
                         "thresholds": thresholds if judged_here else {},
                         "threshold_source": source if judged_here else "",
                         "scale_source": scale_src if judged_here else ""})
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
            stress_ratio, paper_mode: str | None,
            shape_scales: Mapping[str, Mapping] | None = None) -> dict:
    """``fit_parameters.json["anisotropy"]`` (README, "Figures and report"): ``loading``,
    ``paper_mode``, ``not_applicable`` (claim ids shown but not judged), ``theory`` {mode:
    :func:`theory_record`}, ``moments`` (:func:`moment_rows`), ``shapes`` [{``name``,
    ``mode``, ``l1``, ``ci95``, ``noise_floor``, ``scale``, ``neighbour``, ``verdict``,
    ``verdict_text``, ``thresholds`` {``noise_floor``, ``half_scale``, ``scale``},
    ``threshold_source``}], ``ratio`` {``dem`` {value, ci95, n}, ``tolerance``,
    ``thresholds`` {``relative_difference``}, ``threshold_source``, ``theory`` {mode:
    {``achieved``, ``target``, ``relative_difference``, ``passes``}}}, ``stress``
    {``target``, ``recorded``, ``packings``, ``mean_ratio``, ``max_relative_deviation``},
    ``summary``.

    ``theories``: {mode: TransportResult} and ``entries``: {mode: theory entry} of the
    figures' loading; ``moments``: :func:`dem_moments`; ``shapes``: {mode: shape distances};
    ``shape_scales``: {mode: :func:`shape_scales`} (without it a shape verdict has no scale:
    *agrees* within the noise floor, else *disagrees*); ``stress``: :func:`packing_stress`;
    ``stress_ratio``: the scene's target.
    """
    th = {m: theory_record(theories[m], entries[m]) for m in entries}
    shape_rows = []
    for mode, by_name in shapes.items():
        for name in sorted(by_name, key=lambda k: SHAPES.index(k) if k in SHAPES else 99):
            d = by_name[name]
            sc = ((shape_scales or {}).get(mode) or {}).get(name) or {}
            v = V.shape_verdict(
                claims_mod._finite(d.get("l1")), d.get("ci95"),
                claims_mod._finite(d.get("noise_floor")), claims_mod._finite(sc.get("scale")),
                sc.get("source", ""),
                floor_source="L1 between two halves of the DEM's packings (alternate seeds) "
                             "on the theory's bins").as_dict()
            shape_rows.append({"name": name, "mode": mode, "l1": d.get("l1"),
                               "ci95": d.get("ci95"), "noise_floor": d.get("noise_floor"),
                               "scale": sc.get("scale"), "neighbour": sc.get("neighbour"),
                               "verdict": v["verdict"], "verdict_text": v["verdict_text"],
                               "thresholds": v["thresholds"],
                               "threshold_source": v["threshold_source"]})
    dem_ratio = moments["ratio"]
    ratio = {"dem": dict(dem_ratio), "tolerance": RATIO_TOLERANCE,
             "thresholds": {"relative_difference": RATIO_TOLERANCE},
             "threshold_source": RATIO_SOURCE,
             "theory": {m: {"achieved": t["ratio_achieved"], "target": t["ratio_target"],
                            **ratio_check(dem_ratio["value"], t["ratio_achieved"])}
                        for m, t in th.items()}}
    out = {"loading": loading, "paper_mode": paper_mode,
           "not_applicable": list(claims_mod.ISOTROPIC_CLAIMS), "theory": th,
           "moments": moment_rows(dem, moments, th), "shapes": shape_rows,
           "ratio": ratio, "stress": _stress(stress, stress_ratio)}
    out["summary"] = summary(out)
    return out


def summary(sec: Mapping) -> str:
    """One or two sentences: the paper mode's like-for-like verdicts (the primary estimators'
    rows and the shapes) and the ratio check."""
    mode = sec["paper_mode"]
    codes = [r["verdicts"][mode] for r in sec["moments"]
             if mode in r["verdicts"] and r.get("primary", True)]
    codes += [r["verdict"] for r in sec["shapes"] if r["mode"] == mode]
    n = {c: codes.count(c) for c in ("agrees", "close", "disagrees", "not judged")}

    def verb(k, one, many):
        return f"{n[k]} {one if n[k] == 1 else many}"

    unjudged = f" ({n['not judged']} not judged)" if n["not judged"] else ""
    s = (f"Away from isotropy (loading `{sec['loading']}`, theory mode {mode}): of "
         f"{len(codes)} like-for-like comparisons of the theory with the DEM (moments of s, "
         f"beta by maximum likelihood, shapes; thresholds from the data), "
         f"{verb('agrees', 'agrees', 'agree')}, "
         f"{verb('close', 'is close', 'are close')} and "
         f"{verb('disagrees', 'disagrees', 'disagree')}{unjudged}.")
    r = sec["ratio"]
    rc = r["theory"].get(mode) or {}
    if rc.get("passes") is not None:
        s += (f" The theory's achieved <w_x>/<w_y> = {rc['achieved']:.4g} is "
              f"{rc['relative_difference']:+.2%} from the DEM's {r['dem']['value']:.4g}: "
              f"{'passes' if rc['passes'] else 'FAILS'} the {r['tolerance']:.0%} check.")
    return s
