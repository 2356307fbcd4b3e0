r"""Speed against accuracy: generated scenes, shared-job attribution and accuracy metrics.

The study (target ``tradeoff``, outputs under ``results/tradeoff/``) varies one *knob* at a
time from a base scene (``tradeoff.base``, the paper scene by default). Each knob has a list
of *settings*; a setting is a mapping of overrides of the base scene:

- any scene key (``n_grains``, ``pressure``, ``force_tolerance``, ``ladder``, ...), ``theory``
  and ``fit`` merged key by key into the base's sub-mappings;
- ``n_seeds: k`` -- the first ``k`` seeds of the base scene (seed subsets, so that the base's
  packings are reused);
- ``note`` -- free text for the table (e.g. why a tolerance was loosened).

A knob may carry ``common`` overrides applied to each of its settings (e.g. fewer seeds for an
expensive knob) and ``reference`` (index of the setting the others are compared with; default
the last, the most expensive). :func:`plan` turns the ``tradeoff:`` block into scenes named
after their overrides (``tradeoff_n1000``, ``tradeoff_seeds2``, ``tradeoff_ftol1e-06``,
``tradeoff_p1e-05_ftol1e-08``, ``tradeoff_theory_f5000_l32``); a setting equal to the base
*is* the base scene (no new jobs). Generated scenes get ``loadings = [tradeoff.loading]`` and
``fit.n_bootstrap = tradeoff.n_bootstrap``.

Reuse (Snakemake shares jobs only when paths coincide;
:func:`edwards.pipeline.config.assign_reuse`): a generated scene whose DEM keys (:data:`DEM_KEYS`)
equal those of the base (or of another generated scene that makes its own packings) and whose seeds
are a subset of that scene's gets ``packings_from: <that scene>`` (its ``grains`` jobs read those
packings; no ``pack`` job); if in addition its seeds and ``boundary_width`` are equal it gets
``tables_from`` (its ``theory`` job reads that ensemble; no ``grains``/``merge`` jobs).

Wall time (:func:`attribute_time`; the jobs of a setting and their benchmark files are
workflow knowledge, listed by the workflow's job helper): the ``s`` column of the benchmark
file of every job a setting needs, *reused jobs counted at their full cost* (``time_total``:
what a user who ran only this setting would wait, one core) and separately the jobs run for
this setting alone (``time_own``: the marginal cost inside the study). DEM settings need
pack, grains, merge, dem_fits and theory; theory settings need pack, grains, merge and
theory (they do not refit the DEM tables).

Accuracy (against the knob's reference setting; sign convention ``delta = value(setting) -
value(reference)``): :func:`fit_deltas` (maximum-likelihood sigma and beta of each Z
population from ``dem_fits.json``), :func:`theory_deltas` (theory sigma ``mle`` and beta
``lsq_log``, the estimator compared with the paper), :func:`l1_distance` of the P_f, P_s,
P_t densities (DEM: :func:`dem_densities` on the fixed bins of :mod:`edwards.stats.ensemble`;
theory: the densities of the theory file) and :func:`ci_widths` (95% bootstrap intervals, hi - lo).
All functions here are pure (no file access) except :func:`read_benchmark_seconds`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence

from ..base import paper
from ..formats.fits_json import DemFits, Estimate
from ..pipeline.config import DEM_KEYS, ConfigError, assign_reuse, dem_key_value
from ..stats.distances import dem_densities, density_l1, l1_distance, theory_densities  # noqa: F401

#: Z populations compared (keys of dem_fits.json's ``sigma``/``beta``): the paper's, and all.
Z_KEYS = (*(str(z) for z in paper.Z_POPULATIONS), "all")
#: Short names of override keys in generated scene names, in this order.
NAME_TOKENS = (
    ("n_grains", "n"),
    ("n_seeds", "seeds"),
    ("diameter_min", "dmin"),
    ("diameter_max", "dmax"),
    ("pressure", "p"),
    ("force_tolerance", "ftol"),
    ("pressure_tolerance", "ptol"),
    ("boundary_width", "bw"),
    ("ladder", "ladder"),
)
THEORY_TOKENS = (
    ("mode", "m"),
    ("fabric", "fab"),
    ("n_fabrics", "f"),
    ("n_loads", "l"),
    ("seed", "s"),
    ("max_iterations", "it"),
    ("tolerance_l1", "l1tol"),
    ("tolerance_params", "ptol"),
    ("min_separation_deg", "sep"),
)
PREFIX = "tradeoff_"


class TradeoffError(ConfigError):
    """A ``tradeoff:`` block that cannot be planned; the message names the knob and setting."""


# ----------------------------------------------------------------------------- planning
def _fmt(v) -> str:
    """Compact, wildcard-safe text of a value: 1000, 1e-06, 1.5; a list (a pressure ladder)
    its items joined by '-' (``1e-02-1e-03``), ``none`` if empty."""
    if isinstance(v, (list, tuple)):
        return "-".join(_fmt(x) for x in v) if v else "none"
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v == int(v) and abs(v) < 1e6:
            return str(int(v))
        s = f"{v:.0e}"
        return (s if float(s) == v else f"{v:.3g}").replace("+", "")
    return str(v)


def scene_name(overrides: Mapping) -> str:
    """Name of the scene of ``overrides`` (relative to the base), e.g. ``tradeoff_p1e-05``."""
    parts = [f"{tok}{_fmt(overrides[k])}" for k, tok in NAME_TOKENS if k in overrides]
    th = overrides.get("theory") or {}
    if th:
        parts.append(
            "theory_" + "_".join(f"{tok}{_fmt(th[k])}" for k, tok in THEORY_TOKENS if k in th)
        )
    fit = overrides.get("fit") or {}
    if fit:
        parts.append("fit_" + "_".join(f"{k[:4]}{_fmt(v)}" for k, v in sorted(fit.items())))
    known = {k for k, _ in NAME_TOKENS} | {"theory", "fit", "note"}
    for k in sorted(set(overrides) - known):
        parts.append(f"{k}{_fmt(overrides[k])}")
    return PREFIX + "_".join(parts) if parts else PREFIX + "base"


def relative_overrides(base: Mapping, scene: Mapping) -> dict:
    """The keys (and theory keys) in which ``scene`` differs from ``base``; seeds as n_seeds;
    DEM keys compared as packings are (:func:`edwards.pipeline.config.dem_key_value`: a
    ladder as a list of floats)."""
    out = {}
    for k in DEM_KEYS:
        v = dem_key_value(scene, k)
        if v != dem_key_value(base, k):
            out[k] = list(v) if k == "ladder" and isinstance(v, tuple) else v
    if scene["boundary_width"] != base["boundary_width"]:
        out["boundary_width"] = scene["boundary_width"]
    if list(scene["seeds"]) != list(base["seeds"]):
        out["n_seeds"] = len(scene["seeds"])
    th = {k: v for k, v in scene.get("theory", {}).items() if base.get("theory", {}).get(k) != v}
    if th:
        out["theory"] = th
    return out


#: Scene blocks an override merges key by key into the base's (any other key replaces).
MERGED_BLOCKS = ("theory", "fit", "fne")


def apply_overrides(base: Mapping, overrides: Mapping, *, where: str = "") -> dict:
    """A deep copy of ``base`` with ``overrides`` applied (``n_seeds``; the blocks of
    :data:`MERGED_BLOCKS` merged; ``note`` ignored). Raises :class:`TradeoffError` naming
    ``where`` and the key."""
    sc = copy.deepcopy(dict(base))
    for k, v in overrides.items():
        if k == "note":
            continue
        if k == "n_seeds":
            seeds = list(base["seeds"])
            if not (isinstance(v, int) and 1 <= v <= len(seeds)):
                raise TradeoffError(
                    f"{where}: n_seeds = {v!r}: need an integer in "
                    f"[1, {len(seeds)}] (the base scene has seeds {seeds})"
                )
            sc["seeds"] = seeds[:v]
        elif k in MERGED_BLOCKS:
            if not isinstance(v, Mapping):
                raise TradeoffError(f"{where}: {k} = {v!r}: must be a mapping")
            sc[k] = {**dict(sc.get(k, {})), **dict(v)}
        elif k in ("packings_from", "tables_from", "loadings"):
            raise TradeoffError(f"{where}: {k} cannot be overridden (set by the plan)")
        elif k not in base and k not in DEM_KEYS:
            raise TradeoffError(f"{where}: unknown scene key {k!r} (keys: {sorted(base)})")
        else:
            sc[k] = v
    return sc


def plan(tradeoff: Mapping, scenes: Mapping) -> tuple[dict, list[dict]]:
    """Generated scenes and the rows of the study.

    Parameters
    ----------
    tradeoff : the validated ``tradeoff:`` block (``base``, ``n_bootstrap``, ``loading``,
        ``knobs`` {name: {``settings``: [overrides], ``common``: overrides, ``reference``}}).
    scenes : the validated ``scenes:`` mapping (holds the base).

    Returns
    -------
    ``(new_scenes, rows)``: ``new_scenes`` {name: scene mapping} to add to ``scenes``
    (not including the base); ``rows``, one per (knob, setting), each a dict with ``knob``,
    ``index``, ``label`` (the setting's own overrides, e.g. ``n_grains=1000``), ``short``
    (their values only, for the figure), ``scene``,
    ``reference`` (bool), ``reference_scene``, ``kind`` ("theory" if only theory keys
    change, else "dem"), ``note``.
    """
    base_name = tradeoff["base"]
    if base_name not in scenes:
        raise TradeoffError(
            f"tradeoff.base = {base_name!r}: no such scene (defined: {sorted(scenes)})"
        )
    base = scenes[base_name]
    loading = tradeoff["loading"]
    n_boot = tradeoff.get("n_bootstrap")
    knobs = tradeoff.get("knobs") or {}
    if not knobs:
        raise TradeoffError("tradeoff.knobs is empty: nothing to measure")
    new, rows = {}, []
    for knob, spec in knobs.items():
        settings = list(spec.get("settings") or [])
        if len(settings) < 2:
            raise TradeoffError(f"tradeoff.knobs.{knob}: need at least 2 settings")
        ref = int(spec.get("reference", len(settings) - 1))
        if not -len(settings) <= ref < len(settings):
            raise TradeoffError(f"tradeoff.knobs.{knob}.reference = {ref}: out of range")
        ref %= len(settings)
        common = dict(spec.get("common") or {})
        knob_rows = []
        for i, own in enumerate(settings):
            where = f"tradeoff.knobs.{knob}.settings[{i}]"
            merged = {**common, **dict(own)}
            if "theory" in common and "theory" in own:
                merged["theory"] = {**common["theory"], **own["theory"]}
            sc = apply_overrides(base, merged, where=where)
            rel = relative_overrides(base, sc)
            kind = "theory" if set(rel) <= {"theory"} else "dem"
            if not rel:
                name = base_name
            else:
                name = scene_name(rel)
                sc["loadings"] = [loading]
                if n_boot is not None:
                    sc["fit"] = {**dict(sc.get("fit", {})), "n_bootstrap": int(n_boot)}
                sc.pop("packings_from", None)
                sc.pop("tables_from", None)
                if name in new and new[name] != sc:
                    raise TradeoffError(
                        f"{where}: scene {name} generated twice with different contents"
                    )
                new[name] = sc
            label, short, note = _setting_labels(own, common)
            knob_rows.append(
                dict(
                    knob=knob,
                    index=i,
                    label=label or "base",
                    short=short or "base",
                    scene=name,
                    reference=i == ref,
                    kind=kind,
                    note=note,
                )
            )
        knob_kind = "theory" if all(r["kind"] == "theory" for r in knob_rows) else "dem"
        for r in knob_rows:
            r["reference_scene"] = knob_rows[ref]["scene"]
            r["kind"] = knob_kind
        rows += knob_rows
    assign_reuse(base_name, base, new)
    if loading not in base.get("loadings", []) and any(r["scene"] == base_name for r in rows):
        raise TradeoffError(
            f"tradeoff.loading = {loading!r} is not a loading of the base "
            f"scene {base_name!r} ({base.get('loadings')})"
        )
    return new, rows


def _setting_labels(own: Mapping, common: Mapping) -> tuple[str, str, str]:
    """(label, short, note) of one setting's own overrides ``own`` (module docstring of
    :func:`plan`'s rows), its knob's ``common`` overrides named in the note."""
    label = ", ".join(f"{k}={_label_value(v)}" for k, v in own.items() if k != "note")
    short = "/".join(
        _label_value(v)
        if not isinstance(v, Mapping)
        else "/".join(_label_value(x) for x in v.values())
        for k, v in own.items()
        if k != "note"
    )
    note = str(own.get("note", ""))
    if common:
        note = "; ".join(x for x in (f"whole knob at {_label_value(common)}", note) if x)
    return label, short, note


def _label_value(v):
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k}={_label_value(x)}" for k, x in v.items()) + "}"
    return f"{v:g}" if isinstance(v, float) else str(v)


# ----------------------------------------------------------------------------- time
def read_benchmark_seconds(path, column: str = "s") -> float:
    """Seconds of a Snakemake benchmark file, summed over repeats: ``s`` (wall, the default)
    or ``cpu_time`` (user + system CPU seconds: on a shared machine the wall time includes
    waiting for a core, the CPU time does not)."""
    import pandas as pd

    return float(pd.read_csv(path, sep="\t")[column].sum())


def attribute_time(
    jobs: Sequence[tuple[str, str, str]], seconds: Mapping, owner: str
) -> dict[str, float]:
    """Wall time of a setting from the seconds of its jobs.

    ``seconds`` maps each job tuple to its measured wall seconds. Returns ``total`` (every
    job at its full cost, reused ones included: the single-core time of running this setting
    on its own), ``own`` (jobs of scene ``owner`` only: what the study paid extra for it),
    ``reused`` = total - own, and per rule totals ``by_rule``.
    """
    missing = [j for j in jobs if j not in seconds]
    if missing:
        raise KeyError(f"no benchmark for job(s) {missing[:3]}")
    total = float(sum(seconds[j] for j in jobs))
    own = float(sum(seconds[j] for j in jobs if j[0] == owner))
    by_rule: dict[str, float] = {}
    for j in jobs:
        by_rule[j[1]] = by_rule.get(j[1], 0.0) + float(seconds[j])
    return {"total": total, "own": own, "reused": total - own, "by_rule": by_rule}


# ----------------------------------------------------------------------------- accuracy
def _value(e: Estimate):
    return None if e.value is None or not math.isfinite(e.value) else e.value


def fit_deltas(fits: DemFits, ref: DemFits, keys: Sequence[str] = Z_KEYS) -> dict:
    """``dsigma_<Z>``, ``dbeta_<Z>`` = value(fits) - value(ref) of the maximum-likelihood fits
    of two ``dem_fits.json``; None where either is not fitted. Also ``sigma_<Z>`` and
    ``beta_<Z>`` (the setting's values)."""
    out = {}
    for q in ("sigma", "beta"):
        for k in keys:
            v = _value(fits.estimate(q, k))
            r = _value(ref.estimate(q, k))
            out[f"{q}_{k}"] = v
            out[f"d{q}_{k}"] = None if v is None or r is None else v - r
    return out


def ci_widths(fits: DemFits, keys: Sequence[str] = Z_KEYS) -> dict:
    """``ci_sigma_<Z>``, ``ci_beta_<Z>``: width hi - lo of the 95% intervals (None if absent)."""
    out = {}
    for q in ("sigma", "beta"):
        for k in keys:
            ci = fits.estimate(q, k).ci95
            out[f"ci_{q}_{k}"] = None if not ci else float(ci[1] - ci[0])
    return out


def theory_values(result) -> dict:
    """Theory sigma (``mle``) and beta (``lsq_log``, compared with the paper's 5)."""
    from ..transport import BETA_PAPER_ESTIMATOR

    return {
        "sigma_theory": float(result.sigma["mle"]),
        "beta_theory": float(result.beta[BETA_PAPER_ESTIMATOR]),
        "theory_converged": bool(result.converged),
        "theory_iterations": int(result.iterations),
    }


def theory_deltas(result, ref) -> dict:
    """``dsigma_theory``, ``dbeta_theory`` = setting - reference (see :func:`theory_values`)."""
    a, b = theory_values(result), theory_values(ref)
    return {
        **a,
        "dsigma_theory": a["sigma_theory"] - b["sigma_theory"],
        "dbeta_theory": a["beta_theory"] - b["beta_theory"],
    }


# ----------------------------------------------------------------------------- recommendation
def cheapest_within(
    rows: Sequence[Mapping], quantity: str, tolerance: float, ci: str | None = None
) -> Mapping | None:
    """The row of least ``time_total_s`` whose error on ``quantity`` is within ``tolerance``.

    The error is ``max(|d<quantity>|, half width of the 95% interval ci_<quantity>)`` (the
    interval is left out if ``ci`` is None or the row has none): a setting counts only if both
    its bias against the reference and its statistical uncertainty are within the tolerance.
    Rows without the quantity are skipped; None if no row qualifies.
    """
    best = None
    for r in rows:
        d = r.get(f"d{quantity}")
        if d is None or (isinstance(d, float) and not math.isfinite(d)):
            continue
        err = abs(d)
        if ci is not None:
            w = r.get(ci)
            if w is None or (isinstance(w, float) and not math.isfinite(w)):
                continue
            err = max(err, 0.5 * w)
        if err <= tolerance and (best is None or r["time_total_s"] < best["time_total_s"]):
            best = r
    return best


# ----------------------------------------------------------------------------- the table
def study_table(
    rows: Sequence[Mapping],
    theory: Mapping,
    fits: Mapping,
    densities: Mapping,
    seconds: Mapping,
    cpu_seconds: Mapping | None = None,
) -> list[dict]:
    """One record per study row (pure: everything is passed in already loaded).

    ``rows``: :func:`plan` rows extended with the paths ``theory``, ``fits``, ``ensemble``
    (None for theory knobs) and ``jobs``; ``theory`` {path: TheoryResult}; ``fits``
    {path: :class:`edwards.formats.fits_json.DemFits`}; ``densities`` {path: :func:`dem_densities`
    of that ensemble}; ``seconds`` {job tuple: wall seconds}; ``cpu_seconds`` (optional)
    {job tuple: CPU seconds}, giving ``cpu_total_s`` and ``cpu_own_s``. The reference of a row is
    the row of the same knob with ``reference`` True. DEM knobs get fit deltas, CI widths and
    DEM-density L1 distances; theory knobs get theory-density L1 distances; every row gets the
    theory deltas and times.
    """
    by_scene = {(r["knob"], r["scene"]): r for r in rows}
    out = []
    for r in rows:
        ref = by_scene[(r["knob"], r["reference_scene"])]
        t = attribute_time([tuple(j) for j in r["jobs"]], seconds, r["scene"])
        rec = {
            k: r.get(k)
            for k in (
                "knob",
                "index",
                "label",
                "short",
                "scene",
                "reference",
                "kind",
                "n_grains",
                "n_seeds",
                "pressure",
                "force_tolerance",
                "n_fabrics",
                "n_loads",
                "tolerance_l1",
                "n_bootstrap",
                "packings_from",
                "tables_from",
                "note",
            )
        }
        rec["reference_scene"] = r["reference_scene"]
        rec.update(
            time_total_s=t["total"],
            time_own_s=t["own"],
            time_reused_s=t["reused"],
            time_total_min=t["total"] / 60.0,
            **{f"time_{k}_s": v for k, v in sorted(t["by_rule"].items())},
        )
        if cpu_seconds is not None:
            c = attribute_time([tuple(j) for j in r["jobs"]], cpu_seconds, r["scene"])
            rec.update(cpu_total_s=c["total"], cpu_own_s=c["own"], cpu_total_min=c["total"] / 60)
        rec.update(theory_deltas(theory[r["theory"]], theory[ref["theory"]]))
        if r["kind"] == "dem":
            f, fr = fits[r["fits"]], fits[ref["fits"]]
            rec.update(fit_deltas(f, fr))
            rec.update(ci_widths(f))
            rec.update(
                mean_Z=f.mean_z, resampled=f.resampled, n_interior_grains=f.n_interior_grains
            )
            l1 = density_l1(densities[r["ensemble"]], densities[ref["ensemble"]])
            rec["l1_source"] = "dem"
        else:
            l1 = density_l1(
                theory_densities(theory[r["theory"]]), theory_densities(theory[ref["theory"]])
            )
            rec["l1_source"] = "theory"
        rec.update({f"l1_{k}": v for k, v in l1.items()})
        out.append(rec)
    return out


MD_COLUMNS = (
    ("knob", "knob"),
    ("label", "setting"),
    ("scene", "scene"),
    ("time_total_min", "time (min)"),
    ("time_own_s", "own (s)"),
    ("cpu_total_min", "CPU (min)"),
    ("dsigma_4", "Δσ₄"),
    ("dbeta_4", "Δβ₄"),
    ("dsigma_all", "Δσ"),
    ("dbeta_all", "Δβ"),
    ("dsigma_theory", "Δσ theory"),
    ("dbeta_theory", "Δβ theory"),
    ("l1_P_f", "L1 P_f"),
    ("l1_P_s", "L1 P_s"),
    ("l1_P_t", "L1 P_t"),
    ("ci_sigma_4", "CI σ₄"),
    ("ci_beta_4", "CI β₄"),
    ("note", "note"),
)


def _cell(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else ""
    if isinstance(v, float):
        return f"{v:+.3g}" if abs(v) < 1e3 else f"{v:.0f}"
    return str(v)


def markdown_table(records: Sequence[Mapping], base: str) -> str:
    """The study as a Markdown table (reference rows marked ``ref``, base scene in bold)."""
    head = [h for _, h in MD_COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in records:
        cells = []
        for k, _ in MD_COLUMNS:
            v = r.get(k)
            if k in ("time_total_min", "time_own_s", "cpu_total_min") and isinstance(v, float):
                c = f"{v:.0f}" if k == "time_own_s" else f"{v:.1f}"
            else:
                c = _cell(v) if k.startswith("d") or not isinstance(v, float) else f"{v:.3g}"
            if k == "label" and r.get("reference"):
                c += " (ref)"
            if k == "scene" and r.get("scene") == base:
                c = f"**{c}**"
            cells.append(c)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: Default accuracy targets of the recommendation: (quantity, tolerance, CI column or None,
#: kind of knob that can reach it, text).
TARGETS = (
    ("sigma_4", 0.01, "ci_sigma_4", "dem", "σ₄ (DEM, Z = 4)"),
    ("beta_4", 0.5, "ci_beta_4", "dem", "β₄ (DEM, Z = 4)"),
    ("sigma_all", 0.01, "ci_sigma_all", "dem", "σ (DEM, all grains)"),
    ("sigma_theory", 0.005, None, "theory", "σ of the theory"),
    ("beta_theory", 0.1, None, "theory", "β of the theory (lsq_log)"),
)


def _describe(r) -> str:
    return (
        f"{r['n_grains']:,} grains × {r['n_seeds']} seed(s) at p = {r['pressure']:g}, "
        f"force tolerance {r['force_tolerance']:g}, theory {r['n_fabrics']} fabrics × "
        f"{r['n_loads']} loads (tolerance_l1 {r['tolerance_l1']:g})"
    )


def recommendation_text(records: Sequence[Mapping], targets=TARGETS) -> str:
    """Short Markdown text: for each target, the cheapest measured setting that reaches it.

    A DEM setting reaches ``±tol`` on a quantity if its bias against its knob's reference
    *and* the half width of its 95% interval are both within ``tol``; a theory setting if
    its bias is. Costs are single-core wall times with reused jobs counted in full
    (``time_total``) and the extra cost beyond shared jobs (``time_own``).
    """
    lines = ["# Speed against accuracy: recommendation", ""]
    for q, tol, ci, kind, text in targets:
        cand = [r for r in records if r.get("kind") == kind]
        best = cheapest_within(cand, q, tol, ci)
        if best is None:
            lines.append(
                f"- **{text} to ±{tol:g}**: no measured setting reaches it (bias "
                f"against the reference{' and 95% half width' if ci else ''})."
            )
            continue
        extra = "" if kind == "dem" else f"; the theory solve itself ≈ {best['time_own_s']:.0f} s"
        cpu = (
            f", {best['cpu_total_s'] / 60:.1f} CPU-min"
            if best.get("cpu_total_s") is not None
            else ""
        )
        lines.append(
            f"- **{text} to ±{tol:g}** costs {_describe(best)} ≈ "
            f"{best['time_total_s'] / 60:.1f} min on one core{cpu} (knob "
            f"`{best['knob']}`, setting {best['label']}, scene `{best['scene']}`{extra})."
        )
    lines += [
        "",
        "Bias is measured against the most expensive setting of the same knob, so "
        "it does not include what that setting itself misses (e.g. finite size at "
        "17,000 grains). With fewer than 5 packings the intervals come from a bootstrap "
        "over grains, which ignores correlations within a packing and is too narrow.",
        "",
    ]
    return "\n".join(lines)
