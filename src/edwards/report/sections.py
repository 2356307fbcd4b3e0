r"""The fit-parameter report: the paper's claims beside this run's numbers.

:func:`build_report` assembles the report's model (:class:`edwards.report.model.Report`,
whose :func:`edwards.report.model.to_json` is ``results/<scene>/report/fit_parameters.json``)
from the DEM fits (``dem_fits.json``, :func:`edwards.stats.ensemble.dem_summary`), the theory
files (:func:`edwards.transport.read_theory`), the packing attributes, the scene configuration
and the Snakemake benchmark files; :func:`edwards.report.markdown.render` turns it into
``report.md``; :func:`edwards.report.build.build` runs the whole step from the rule's inputs.

Verdicts
--------
The claims, the verdict rule (*agrees* / *close* / *disagrees*) and the summary are
:mod:`edwards.report.claims`. The mean Z interval is the normal approximation
:math:`\bar Z \pm 1.96\, s_Z/\sqrt{n}` over interior non-rattlers (grains treated as
independent).

Loading
-------
One code path serves every loading; the loading is its parameter. It is anisotropic when the
figures' loading has a target :math:`\langle w_x\rangle/\langle w_y\rangle \ne 1` or the
packings a stress ratio :math:`\sigma_{xx}/\sigma_{yy} \ne 1`
(:func:`edwards.pipeline.scene.anisotropic_loading`, the one decision, from the data and the
configuration, never the scene's name). It decides three things:

* the force components of the shape distances (:func:`table_inputs`,
  :func:`edwards.stats.distances.force_components`: P_fx, or P_fx and P_fy, f_c/<f>);
* the paper's claims that assume isotropy (:data:`edwards.report.claims.ISOTROPIC_CLAIMS`) are
  shown but not judged;
* the section "Away from isotropy" (:func:`anisotropy_section`): DEM against the theory
  solved at the DEM's own loading, like for like -- the mean and standard deviation of s
  and beta (maximum likelihood; least squares on log P_t shown, not counted: :data:`PRIMARY`)
  of all interior non-rattlers and by Z with the DEM's 95% bootstrap intervals, the theory
  (whose fabric is that of the Z = 4 grains) judged on "all" and "Z = 4" by
  :func:`edwards.report.verdicts.value_verdict` with the scale :func:`value_scale` (half the
  gap to the nearest significant neighbouring Z); the shape distances of P_f, P_fx, P_fy, P_s,
  P_t by :func:`edwards.report.verdicts.shape_verdict` (upper noise:
  :mod:`edwards.stats.noise`; scale: :func:`edwards.report.verdicts.shape_scales`); the ratio check
  (the DEM's
  :math:`\langle w_x\rangle/\langle w_y\rangle` against each mode's achieved ratio,
  within :data:`RATIO_TOLERANCE`, a fixed requirement on the solve); the packings' achieved
  :math:`\sigma_{xx}/\sigma_{yy}` against the target. Every judged row carries
  ``thresholds`` and ``threshold_source``. Units: s and the ratios are dimensionless; beta
  of t in units of its mean within the population.

Schema
------
The schema of ``fit_parameters.json`` is documented once, in :mod:`edwards.report.model` (the
dataclasses, their fields and their meaning; ``fit_parameters.schema.json`` names exactly
those fields).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..base import paper
from ..base.numbers import finite
from ..tables.order import ORDER_ATTRS
from . import claims as claims_mod
from . import model as M
from . import verdicts as V
from ..stats import fits
from ..stats import headline as headline_mod
from ..stats import scaling
from ..stats.distances import SHAPE_NAMES
from ..stats.populations import POPULATIONS, dem_moments  # noqa: F401  (re-exported)
from ..pipeline import scene as scene_mod
from ..transport import BETA_PAPER_ESTIMATOR
from ..transport import modes as modes_mod
from ..formats.fits_json import SCHEMA_VERSION, DemFits, as_json  # noqa: F401  (SCHEMA_VERSION re-exported)

#: Packing attributes listed in the report.
PACKING_ATTRS = (
    "seed",
    "n_grains",
    "pressure",
    "pressure_target",
    "packing_fraction",
    "max_force_ratio",
    "fire_steps",
    "newton_steps",
    "wall_seconds",
    "n_rattlers",
)


def _scalar(v):
    """A numpy scalar as the Python value it holds (NaN kept: :func:`edwards.report.model.to_json`
    writes a non-finite number as null)."""
    return v.item() if isinstance(v, np.generic) else v


# ----------------------------------------------------------------------------- inputs
def read_benchmarks(paths: Sequence[str | Path], root: str | Path | None = None) -> dict:
    """Summarise Snakemake benchmark TSVs by rule.

    The rule is the folder after the scene in ``benchmarks/<scene>/<rule>/<job>.tsv`` (the
    parent folder's name). Returns the ``timings`` mapping of the schema.
    """
    rules: dict[str, dict] = {}
    files = []
    for p in sorted({Path(p) for p in paths}):
        try:
            df = pd.read_csv(p, sep="\t")
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError):
            continue
        if "s" not in df.columns or len(df) == 0:
            continue
        rule = p.parent.name
        s = float(df["s"].iloc[-1])
        rss = float(df["max_rss"].iloc[-1]) if "max_rss" in df.columns else float("nan")
        r = rules.setdefault(rule, {"jobs": 0, "total_s": 0.0, "max_s": 0.0, "max_rss_mb": None})
        r["jobs"] += 1
        r["total_s"] += s
        r["max_s"] = max(r["max_s"], s)
        if math.isfinite(rss):
            r["max_rss_mb"] = max(r["max_rss_mb"] or 0.0, rss)
        try:
            files.append(p.relative_to(root).as_posix() if root else p.as_posix())
        except ValueError:
            files.append(p.name)
    total = sum(r["total_s"] for r in rules.values())
    return {"rules": rules, "total_s": total, "files": files}


def read_packing_attrs(paths: Sequence[str | Path]) -> list[dict]:
    """The attributes of each packing file named in :data:`PACKING_ATTRS`, ``protocol``, the
    crystallisation diagnostics :data:`ORDER_ATTRS` (computed from the contacts when the file
    predates them) and ``crystal_warnings`` (:func:`edwards.tables.order.crystallised`).

    Files are read with :func:`edwards.formats.packing.read_packing` (format version, fields,
    shapes and contact ids checked; errors name the file).
    """
    from ..tables.order import crystallised, packing_order
    from ..formats.packing import read_packing

    out = []
    for p in paths:
        packing = read_packing(p)
        a = packing.attrs
        d = {k: _scalar(a.get(k)) for k in PACKING_ATTRS}
        d["protocol"] = a.get("protocol")
        order = (
            {k: float(a[k]) for k in ORDER_ATTRS}
            if all(k in a for k in ORDER_ATTRS)
            else packing_order(packing)
        )
        d.update({k: _scalar(order[k]) for k in ORDER_ATTRS})
        d["crystal_warnings"] = crystallised(order)
        out.append(d)
    return out


def theory_entry(result) -> dict:
    """The ``theory[loading][mode]`` entry of the schema from a TheoryResult."""
    feats = fits.density_features(result.P_f, result.f_edges)
    return {
        "ratio_target": _scalar(result.ratio_target),
        "ratio_achieved": _scalar(result.ratio_achieved),
        "mode": result.mode,
        "fabric_source": result.fabric_source,
        "n_fabrics": int(result.n_fabrics),
        "n_fabrics_dropped": int(result.n_fabrics_dropped),
        "n_loads": int(result.n_loads),
        "lambda_x": _scalar(result.lambda_x),
        "lambda_y": _scalar(result.lambda_y),
        "mean_ess": _scalar(result.mean_ess),
        "converged": bool(result.converged),
        "iterations": int(result.iterations),
        "sigma": {k: _scalar(v) for k, v in result.sigma.items()},
        "beta": {k: _scalar(v) for k, v in result.beta.items()},
        "beta_paper_estimator": BETA_PAPER_ESTIMATOR,
        "pf_features": {k: _scalar(v["value"]) for k, v in feats.items()},
        "refinement": getattr(result, "refinement", None),
        # the convergence measures J, identity gap (edwards.transport.solver.convergence) and
        # the angle test that chose the force table's columns (edwards.transport.angles)
        "convergence": getattr(result, "convergence", None),
        "angle_test": getattr(result, "angle_test", None),
    }


def mean_z_interval(z_count: Mapping[str, int]) -> tuple[float | None, list[float] | None]:
    r"""Mean Z and its normal-approximation 95% interval from counts {str(Z): n}."""
    z = np.array([int(k) for k in z_count], float)
    n = np.array([int(v) for v in z_count.values()], float)
    tot = n.sum()
    if tot < 2:
        return (float(z @ n / tot) if tot else None), None
    m = float(z @ n / tot)
    sd = math.sqrt(float(((z - m) ** 2) @ n) / (tot - 1))
    h = 1.96 * sd / math.sqrt(tot)
    return m, [m - h, m + h]


# ----------------------------------------------------------------------------- the loading
def table_inputs(
    grains,
    contacts,
    theories: Mapping,
    stress: Sequence[Mapping],
    *,
    anisotropic: bool,
    n_bootstrap: int,
    seed: int,
) -> dict:
    """What :func:`fit_parameters` reads from the DEM tables, for either loading: ``shapes``
    {mode: :func:`edwards.stats.distances.shape_distances`} of the theory of the figure loading
    (``theories``: {mode: TheoryResult}) against the DEM in the loading's force components
    (:func:`edwards.stats.distances.force_components`), ``verdicts``
    (:func:`edwards.report.verdicts.report_verdicts`: the theory's fit claims only for an isotropic
    loading, where they apply; the shape scales on the theory's bins, one grid shared by the
    loading's modes, else ValueError) and ``anisotropy_inputs`` (None when isotropic; else
    ``moments`` :func:`edwards.stats.populations.dem_moments` and ``stress``,
    :func:`packing_stress`, given). Every
    bootstrap draws from ``numpy.random.default_rng(seed)`` with ``n_bootstrap``
    replicates."""
    from ..stats.distances import (
        dem_shape_samples,
        force_components,
        shape_distances,
        theory_shape_densities,
    )

    comps = force_components(anisotropic)
    samples = dem_shape_samples(grains, contacts, comps)
    refs = {m: theory_shape_densities(r, comps) for m, r in theories.items()}
    grid = next(iter(refs.values()), {})
    for m, ref in refs.items():
        other = [n for n in grid if not np.array_equal(ref[n][1], grid[n][1])]
        if other:
            raise ValueError(
                f"theory mode {m!r}: {other} on other bins than mode "
                f"{next(iter(refs))!r}; the shape scales are measured on one grid"
            )
    shapes = {
        m: shape_distances(samples, ref, n_bootstrap=n_bootstrap, seed=seed)
        for m, ref in refs.items()
    }
    verdicts = V.report_verdicts(
        grains,
        contacts,
        {} if anisotropic else theories,
        references=grid,
        n_bootstrap=n_bootstrap,
        seed=seed,
    )
    inputs = None
    if anisotropic:
        inputs = {
            "stress": list(stress),
            "moments": dem_moments(grains, n_bootstrap=n_bootstrap, seed=seed),
        }
    return {"shapes": shapes, "verdicts": verdicts, "anisotropy_inputs": inputs}


# ----------------------------------------------------------------------------- away from isotropy
#: The ratio check passes when |achieved / DEM - 1| is at most this (within 1%): a fixed
#: requirement that the theory was solved at the DEM's own loading, not a scale of the data.
RATIO_TOLERANCE = 0.01
#: Where the ratio check's threshold comes from (printed beside it).
RATIO_SOURCE = "fixed: the theory's achieved ratio must be the DEM's to within 1%"
#: Populations the theory (Z = 4 fabric) is compared with (the moment table's:
#: :data:`edwards.stats.populations.POPULATIONS`).
THEORY_POPULATIONS = ("all", str(paper.Z_THEORY))
#: Quantities of the moment table: (key, label).
QUANTITIES = (
    ("mean_s", "mean of s"),
    ("sd_s", "standard deviation of s"),
    ("beta_mle", "beta (mle)"),
    ("beta_lsq_log", "beta (lsq_log)"),
)
#: The primary estimator of each quantity, declared in advance: only these rows count in the
#: summary; the others are shown with their own verdict and never widen one.
PRIMARY = ("mean_s", "sd_s", "beta_mle")
#: The shape densities of the section, in the order of the table.
SHAPES = SHAPE_NAMES


def packing_stress(paths: Sequence) -> list[dict]:
    r"""Per packing: ``seed``, ``sigma_xx``, ``sigma_yy``, ``sigma_xy`` (the virial stress
    tensor, walls included, units of k: attributes ``stress_xx``, ``stress_yy``,
    ``stress_xy`` of :mod:`edwards.formats.packing`), ``ratio`` = sigma_xx / sigma_yy and
    ``stress_ratio`` (attribute ``stress_ratio_target``); None where a file (of an older
    version) does not record them. Each file is opened by the checked reader
    (:func:`edwards.formats.h5io.open_file`: its whole-file digest first)."""
    from ..formats import h5io
    from ..formats.packing import PackingFormatError

    out = []
    for p in paths:
        with (
            h5io.reading(p, PackingFormatError),
            h5io.open_file(p, PackingFormatError, "packing") as h5,
        ):
            a = dict(h5.attrs)
        xx, yy, xy = (
            float(a[k]) if k in a else None for k in ("stress_xx", "stress_yy", "stress_xy")
        )
        out.append(
            {
                "seed": int(a["seed"]) if "seed" in a else None,
                "sigma_xx": xx,
                "sigma_yy": yy,
                "sigma_xy": xy,
                "ratio": xx / yy if xx is not None and yy else None,
                "stress_ratio": float(a["stress_ratio_target"])
                if "stress_ratio_target" in a
                else None,
            }
        )
    return out


# ----------------------------------------------------------------------------- theory side
def theory_mean_s(result) -> float:
    r"""Mean of s of a theory solution from its density ``P_s`` on ``s_edges`` (bin
    centres; normalised over the grid)."""
    p, e = np.asarray(result.P_s, float), np.asarray(result.s_edges, float)
    m = p * np.diff(e)
    return float(np.sum(0.5 * (e[1:] + e[:-1]) * m) / np.sum(m))


def ratio_check(
    dem_ratio: float | None, achieved: float | None, tolerance: float = RATIO_TOLERANCE
) -> dict:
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
    :func:`theory_entry` of the same solve."""
    src = getattr(result, "loading_source", None) or {}
    extra = {
        k: (v if isinstance(v, str) else float(v))
        for k, v in src.items()
        if isinstance(v, (str, int, float, np.floating, np.integer))
    }
    return {
        "ratio_target": entry["ratio_target"],
        "ratio_achieved": entry["ratio_achieved"],
        "converged": entry["converged"],
        "recorded": extra,
        "mean_s": theory_mean_s(result),
        "sd_s": entry["sigma"].get("sd"),
        "beta_mle": entry["beta"].get("mle"),
        "beta_lsq_log": entry["beta"].get("lsq_log"),
    }


def _dem_value(dem: DemFits, moments: Mapping, key: str, pop: str) -> dict:
    if key == "mean_s":
        return dict(moments["mean_s"].get(pop) or {"value": None, "ci95": None, "n": 0})
    if key == "sd_s":
        return dem.estimate("sigma_sd", pop).as_json()
    return dem.estimate("beta", pop, key.split("_", 1)[1]).as_json()


def value_scale(
    dem: DemFits, moments: Mapping, key: str, significant: Sequence[str] | None = None
) -> tuple[float | None, str]:
    """The scale of a moment verdict away from isotropy: the smallest gap between the DEM's
    value of quantity ``key`` (:data:`QUANTITIES`) at Z = 4 (the theory's Z; also for "all")
    and at a significant neighbouring Z (:func:`edwards.report.verdicts.neighbour_gap`;
    ``significant`` default: :func:`edwards.report.verdicts.significant_z` of the DEM's Z
    counts; ``dem``: ``dem_fits.json``, :class:`edwards.formats.fits_json.DemFits`).
    Returns ``(gap or None, source)``."""
    sig = V.significant_z(dem.z_count) if significant is None else [str(k) for k in significant]
    values = {k: _dem_value(dem, moments, key, k)["value"] for k in POPULATIONS if k != "all"}
    return V.neighbour_gap(values, str(paper.Z_THEORY), sig, dict(QUANTITIES)[key])


def moment_rows(dem: DemFits, moments: Mapping, theory: Mapping[str, Mapping]) -> list[dict]:
    """Rows {``key``, ``quantity``, ``population``, ``primary`` (the declared estimator,
    :data:`PRIMARY`), ``dem`` {value, ci95, n}, ``theory`` {mode: value}, ``verdicts`` {mode:
    code}, ``verdict_texts`` {mode: text}, ``thresholds`` {``ci95``, ``half_scale``,
    ``scale``}, ``threshold_source`` and ``scale_source`` (the gap's, :func:`value_scale`)};
    the theory is judged
    (:func:`edwards.report.verdicts.value_verdict`, its value in the role of the claim, the scale
    :func:`value_scale`) on the populations of :data:`THEORY_POPULATIONS` only (the other
    rows: DEM only, no thresholds)."""
    rows = []
    sig = V.significant_z(dem.z_count)
    for key, label in QUANTITIES:
        scale, scale_src = value_scale(dem, moments, key, sig)
        for pop in POPULATIONS:
            d = _dem_value(dem, moments, key, pop)
            judged_here = pop in THEORY_POPULATIONS
            th = {m: t.get(key) for m, t in theory.items()} if judged_here else {}
            judged = {
                m: V.value_verdict(
                    v,
                    d["value"],
                    d["ci95"],
                    scale=scale,
                    scale_source=scale_src,
                    claimed="theory's value",
                )
                if finite(v) is not None
                else V.not_judged("no estimate")
                for m, v in th.items()
            }
            ci = d["ci95"]
            has_ci = ci is not None and all(finite(c) is not None for c in ci)
            thresholds = {
                "ci95": list(ci) if has_ci else None,
                "half_scale": None if scale is None else scale / 2,
                "scale": scale,
            }
            source = (
                "the DEM's 95% bootstrap interval" if has_ci else "no interval"
            ) + f"; scale: {scale_src}"
            rows.append(
                {
                    "key": key,
                    "quantity": label,
                    "population": "all" if pop == "all" else f"Z = {pop}",
                    "primary": key in PRIMARY,
                    "dem": d,
                    "theory": th,
                    "verdicts": {m: v.code for m, v in judged.items()},
                    "verdict_texts": {m: v.text for m, v in judged.items()},
                    "thresholds": thresholds if judged_here else {},
                    "threshold_source": source if judged_here else "",
                    "scale_source": scale_src if judged_here else "",
                }
            )
    return rows


def _stress(stress: Sequence[Mapping], target) -> dict:
    recorded = [p for p in stress if p.get("ratio") is not None]
    t = (
        target
        if target is not None
        else next((p["stress_ratio"] for p in stress if p.get("stress_ratio") is not None), None)
    )
    dev = [abs(p["ratio"] / t - 1.0) for p in recorded] if t else []
    return {
        "target": t,
        "recorded": bool(recorded) and len(recorded) == len(stress),
        "packings": [dict(p) for p in stress],
        "mean_ratio": float(np.mean([p["ratio"] for p in recorded])) if recorded else None,
        "max_relative_deviation": max(dev) if dev else None,
    }


def anisotropy_section(
    dem: DemFits,
    theories: Mapping,
    entries: Mapping[str, Mapping],
    *,
    moments: Mapping,
    shapes: Mapping,
    stress: Sequence[Mapping],
    loading: str,
    stress_ratio,
    paper_mode: str | None,
    shape_scale: Mapping[str, Mapping] | None = None,
) -> dict:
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

    ``dem``: ``dem_fits.json`` (:class:`edwards.formats.fits_json.DemFits`); ``theories``:
    {mode: TheoryResult} and ``entries``: {mode: theory entry} of the figures' loading;
    ``moments``: :func:`edwards.stats.populations.dem_moments`; ``shapes``: {mode: shape distances};
    ``shape_scale``: {name: :func:`edwards.report.verdicts.shape_scales` entry} (``verdicts``'
    ``shape_scale``, the scale of the claim table's shape rows too; without it a shape
    verdict has no scale: *agrees* within the noise floor, else *disagrees*); ``stress``:
    :func:`packing_stress`; ``stress_ratio``: the scene's target.
    """
    th = {m: theory_record(theories[m], entries[m]) for m in entries}
    shape_rows = []
    for mode, by_name in shapes.items():
        for name in sorted(by_name, key=lambda k: SHAPES.index(k) if k in SHAPES else 99):
            d = by_name[name]
            sc = (shape_scale or {}).get(name) or {}
            v = V.shape_verdict(
                finite(d.get("l1")),
                d.get("ci95"),
                finite(d.get("noise_floor")),
                finite(sc.get("scale")),
                sc.get("source", ""),
                upper=finite(d.get("noise_upper")),
                floor_source=V.SHAPE_FLOOR_SOURCE,
            ).as_dict()
            shape_rows.append(
                {
                    "name": name,
                    "mode": mode,
                    "l1": d.get("l1"),
                    "ci95": d.get("ci95"),
                    "noise_floor": d.get("noise_floor"),
                    "scale": sc.get("scale"),
                    "neighbour": sc.get("neighbour"),
                    "verdict": v["verdict"],
                    "verdict_text": v["verdict_text"],
                    "thresholds": v["thresholds"],
                    "threshold_source": v["threshold_source"],
                }
            )
    dem_ratio = moments["ratio"]
    ratio = {
        "dem": dict(dem_ratio),
        "tolerance": RATIO_TOLERANCE,
        "thresholds": {"relative_difference": RATIO_TOLERANCE},
        "threshold_source": RATIO_SOURCE,
        "theory": {
            m: {
                "achieved": t["ratio_achieved"],
                "target": t["ratio_target"],
                **ratio_check(dem_ratio["value"], t["ratio_achieved"]),
            }
            for m, t in th.items()
        },
    }
    out = {
        "loading": loading,
        "paper_mode": paper_mode,
        "not_applicable": list(claims_mod.ISOTROPIC_CLAIMS),
        "theory": th,
        "moments": moment_rows(dem, moments, th),
        "shapes": shape_rows,
        "ratio": ratio,
        "stress": _stress(stress, stress_ratio),
    }
    out["summary"] = anisotropy_summary(out)
    return out


def anisotropy_summary(sec: Mapping) -> str:
    """One or two sentences: the paper mode's like-for-like verdicts (the primary estimators'
    rows and the shapes) and the ratio check."""
    mode = sec["paper_mode"]
    codes = [
        r["verdicts"][mode]
        for r in sec["moments"]
        if mode in r["verdicts"] and r.get("primary", True)
    ]
    codes += [r["verdict"] for r in sec["shapes"] if r["mode"] == mode]
    n = {c: codes.count(c) for c in (*V.JUDGED, V.NOT_JUDGED)}

    def verb(k, one, many):
        return f"{n[k]} {one if n[k] == 1 else many}"

    unjudged = f" ({n['not judged']} not judged)" if n["not judged"] else ""
    s = (
        f"Away from isotropy (loading `{sec['loading']}`, theory mode {mode}): of "
        f"{len(codes)} like-for-like comparisons of the theory with the DEM (moments of s, "
        f"beta by maximum likelihood, shapes; thresholds from the data), "
        f"{verb('agrees', 'agrees', 'agree')}, "
        f"{verb('close', 'is close', 'are close')} and "
        f"{verb('disagrees', 'disagrees', 'disagree')}{unjudged}."
    )
    r = sec["ratio"]
    rc = r["theory"].get(mode) or {}
    if rc.get("passes") is not None:
        s += (
            f" The theory's achieved <w_x>/<w_y> = {rc['achieved']:.4g} is "
            f"{rc['relative_difference']:+.2%} from the DEM's {r['dem']['value']:.4g}: "
            f"{'passes' if rc['passes'] else 'FAILS'} the {r['tolerance']:.0%} check."
        )
    return s


# ----------------------------------------------------------------------------- assembly
def _dem_entry(e: Mapping) -> dict:
    keys = ("value", "ci95", "n", "paper", "status", "method", "lsq", "moments", "estimators")
    return {k: e.get(k) for k in keys if k in e}


def _dem_section(fits: DemFits, packings: Sequence[Mapping]) -> dict:
    _, mean_z_ci = mean_z_interval(fits.z_count)
    pf = as_json(fits.pf_features)

    def entries(quantity, pick):
        return {k: pick(as_json(fits.entry(quantity, k))) for k in fits.populations(quantity)}

    return {
        "n_packings": fits.n_packings,
        "seeds": list(fits.seeds),
        "n_interior_grains": fits.n_interior_grains,
        "n_rattlers": fits.n_rattlers,
        "rattler_fraction": fits.rattler_fraction,
        "n_nonrattlers": fits.n_nonrattlers,
        "n_contacts": int(pf["n_contacts"]),
        "Z_count": dict(fits.z_count),
        "Z_fraction": dict(fits.z_fraction),
        "mean_Z_nonrattler": fits.mean_z,
        "mean_Z_ci95": mean_z_ci,
        "resampled": fits.resampled,
        "n_bootstrap": fits.n_bootstrap,
        "sigma": entries("sigma", _dem_entry),
        "sigma_sd": entries("sigma_sd", dict),
        "beta": entries("beta", _dem_entry),
        "pf_features": {
            "p0": pf["p0"],
            "peak": pf["peak"],
            "tail_slope": pf["tail_slope"],
            "p0_positive": bool(pf["p0_positive"]),
            "n_contacts": pf["n_contacts"],
        },
        "boundary_width": fits.boundary_width,
        "packings": [dict(p) for p in packings],
        "protocol": packings[0].get("protocol") if packings else None,
    }


def build_report(
    dem_fits: DemFits,
    theories: Mapping[str, Mapping],
    *,
    scene: str,
    scene_parameters: Mapping,
    loadings: Mapping | None = None,
    figure_loading: str | None = None,
    packings: Sequence[Mapping] = (),
    shapes: Mapping | None = None,
    paper_mode: str | None = None,
    sensitivity: str | None = None,
    timings: Mapping | None = None,
    versions: Mapping | None = None,
    git_commit: str | None = None,
    theory_commits: Mapping[str, str] | None = None,
    anisotropy_inputs: Mapping | None = None,
    verdicts: Mapping | None = None,
    theory_by_z: Mapping | None = None,
    fne: Mapping | None = None,
    z_reference: Mapping | None = None,
) -> M.Report:
    """The report as a :class:`edwards.report.model.Report` (its JSON:
    :func:`edwards.report.model.to_json`, schema in :mod:`edwards.report.model`).

    ``dem_fits``: ``dem_fits.json`` as read (:func:`edwards.formats.fits_json.read_dem_fits`,
    or ``DemFits.from_json`` of :func:`edwards.stats.ensemble.dem_summary`); ``theories``: {loading:
    {mode:
    TheoryResult}}; ``shapes``: {mode: :func:`edwards.stats.distances.shape_distances`} of the
    figure loading; ``paper_mode``: the mode that stands for the paper's theory (None: the
    headline of the figure loading's modes, :func:`edwards.transport.modes.headline`);
    ``sensitivity``: the recommendation sentence of the sensitivity study, if it ran;
    ``packings``: :func:`read_packing_attrs`; ``timings``: :func:`read_benchmarks`;
    ``anisotropy_inputs``: {``moments``: :func:`edwards.stats.populations.dem_moments`, ``stress``:
    :func:`packing_stress`} (:func:`table_inputs`; needed when the scene is
    anisotropic, which is decided here from the figure loading's ratio and the scene's or the
    packings' stress ratio); ``verdicts``: :func:`edwards.report.verdicts.report_verdicts` of the
    DEM tables and the figure loading's theories (without it the fit, tail-form and
    like-for-like rows are *not judged*); ``theory_by_z``: :func:`edwards.report.byz.section`
    and ``fne``: :func:`edwards.report.fne.section` (empty or None: no such section);
    ``z_reference``: the finite-pressure reference of <Z> at the scene's pressure
    (:func:`z_reference`; None: the pressure study has not run).
    """
    th = {
        name: {mode: theory_entry(r) for mode, r in by_mode.items()}
        for name, by_mode in theories.items()
    }
    th_model = {n: {m: M.TheoryEntry.from_mapping(e) for m, e in b.items()} for n, b in th.items()}
    if figure_loading is None and theories:
        figure_loading = scene_mod.figure_loading(list(theories))
    fig = th.get(figure_loading, {})
    if paper_mode is None:
        paper_mode = modes_mod.headline(list(fig))
    dem = _dem_section(dem_fits, packings)
    dem_model = M.DemSection.from_mapping(dem)
    fig_model = th_model.get(figure_loading, {})
    stress = list((anisotropy_inputs or {}).get("stress") or [])
    stress_ratio = scene_mod.stress_ratio(scene_parameters)
    aniso = scene_mod.anisotropic_loading(
        [t["ratio_target"] for t in fig.values()],
        stress_ratio,
        [p.get("stress_ratio") for p in stress],
    )
    rows = claims_mod.claims(
        dem_model,
        fig_model,
        shapes=shapes or {},
        paper_mode=paper_mode,
        verdicts=verdicts,
        anisotropic=aniso,
        z_reference=z_reference,
    )
    anisotropy = None
    if aniso:
        if not anisotropy_inputs or "moments" not in anisotropy_inputs:
            raise ValueError(
                f"scene {scene}: the loading is anisotropic but no anisotropy "
                "inputs (DEM moments of s, packing stresses) were given"
            )
        anisotropy = M.AnisotropySection.from_mapping(
            anisotropy_section(
                dem_fits,
                theories.get(figure_loading, {}),
                fig,
                moments=anisotropy_inputs["moments"],
                shapes=shapes or {},
                stress=stress,
                loading=figure_loading,
                stress_ratio=stress_ratio,
                paper_mode=paper_mode,
                shape_scale=(verdicts or {}).get("shape_scale"),
            )
        )
    return M.Report(
        schema_version=SCHEMA_VERSION,
        scene=scene,
        scene_parameters=dict(scene_parameters),
        loadings=dict(loadings or {}),
        figure_loading=figure_loading,
        paper_mode=paper_mode,
        dem=dem_model,
        theory=th_model,
        shapes=dict(shapes or {}),
        verdicts=None
        if verdicts is None
        else {**verdicts, "headline": headline_section(dem_fits, fig, paper_mode, verdicts)},
        claims=tuple(rows),
        claim_verdicts=claims_mod.claim_verdicts(rows),
        summary=claims_mod.summary(rows, paper_mode),
        beyond_paper=claims_mod.beyond_rows(dem_model, fig_model),
        sensitivity=sensitivity,
        anisotropic=bool(aniso),
        anisotropy=anisotropy,
        timings=dict(timings or {"rules": {}, "total_s": 0.0, "files": []}),
        provenance={
            "versions": dict(versions or {}),
            "git_commit": git_commit,
            "dem_fits_git_commit": dem_fits.git_commit,
            "theory_git_commits": dict(theory_commits or {}),
        },
        theory_by_z=M.ByZSection.from_mapping(theory_by_z) if theory_by_z else None,
        fne=M.FneSection.from_mapping(fne) if fne else None,
    )


def fit_parameters(dem_fits: DemFits, theories: Mapping[str, Mapping], **kw) -> dict:
    """The ``fit_parameters.json`` mapping: :func:`edwards.report.model.to_json` of
    :func:`build_report` (same arguments)."""
    return M.to_json(build_report(dem_fits, theories, **kw))


def headline_section(
    dem_fits: DemFits, entries: Mapping[str, Mapping], paper_mode: str | None, verdicts: Mapping
) -> dict:
    """The declared headline estimator of sigma and beta beside the measured robustness of
    every estimator (:func:`edwards.stats.headline.robustness` on the DEM's significant Z
    populations; the refinement change of the paper mode's theory where its refinement check
    records the estimator) and the one :func:`edwards.stats.headline.most_robust` picks:
    {quantity: {``declared``, ``most_robust``, ``robustness``}}."""
    zs = [z for z in verdicts.get("significant") or [] if z != "all"]
    every = sorted(
        (
            z
            for z in dem_fits.populations("beta")
            if z != "all" and dem_fits.estimate("beta", z).value is not None
        ),
        key=int,
    )
    ref = (entries.get(paper_mode) or {}).get("refinement") or {}
    out = {}
    for q, ests in (("sigma", ("mle", "lsq")), ("beta", fits.BETA_ESTIMATORS)):
        est = {}
        for e in ests:
            by_z = {}
            for z in every:
                x = dem_fits.estimate(q, z, e)
                by_z[z] = (x.value, None if x.ci95 is None else list(x.ci95))
            est[e] = by_z
        change = {}
        for e in ests:
            vals = [
                s["relative_change"].get(f"{q}_{e}") for s in (ref.get("settings") or {}).values()
            ]
            vals = [abs(v) for v in vals if v is not None]
            change[e] = max(vals) if vals else None
        rob = headline_mod.robustness(est, every, change, spread_zs=zs)
        out[q] = {
            "declared": headline_mod.headline(q),
            "most_robust": headline_mod.most_robust(rob, ref.get("tolerance", 0.01)),
            "robustness": rob,
        }
    return out


from .markdown import mode_name, render_markdown  # noqa: E402,F401  (the report's text)


def write_json(report, path: str | Path) -> None:
    """Write ``report`` (a :class:`edwards.report.model.Report` or its JSON mapping) as
    ``fit_parameters.json``, checked against its schema, with its digest
    (:func:`edwards.formats.fits_json.write_fit_parameters`)."""
    from ..formats.fits_json import write_fit_parameters

    write_fit_parameters(path, M.to_json(report))


def read_pressure_study(path, scene: str) -> dict | None:
    """The pressure study's ``pressure.json`` at ``path`` when it exists and its base scene is
    ``scene`` (its power law is then that scene's finite-pressure reference of <Z>), else None
    (the study has not run, or it was made from another scene)."""
    path = Path(path)
    if not path.is_file():
        return None
    study = json.loads(path.read_text())
    return study if study.get("base") == scene else None


def z_reference(pressure_study: Mapping | None, scene_parameters: Mapping) -> dict | None:
    """The pressure study's reference of <Z> at the scene's pressure
    (:func:`edwards.stats.scaling.reference` of its ``power_law``; the pressures the fit
    used listed, not the study's variants), or None when the study has not run
    (``pressure_study`` None: no ``results/pressure/pressure.json``) or its fit has no
    replicates."""
    if not pressure_study:
        return None
    ref = scaling.reference(pressure_study.get("power_law") or {}, scene_parameters.get("pressure"))
    if ref is not None:
        fitted = (pressure_study.get("power_law") or {}).get("pressures")
        if fitted is None:  # a study written before the fit recorded its pressures
            fitted = [r["pressure"] for r in pressure_study.get("pressures") or []]
        ref["pressures"] = ", ".join(f"{p:g}" for p in fitted)
    return ref
