r"""The fit-parameter report: the paper's claims beside this run's numbers.

:func:`fit_parameters` assembles ``results/<scene>/report/fit_parameters.json`` from the DEM
fits (``dem_fits.json``, :func:`edwards.stats.ensemble.dem_summary`), the theory files
(:func:`edwards.transport.read_theory`), the packing attributes, the scene configuration and the
Snakemake benchmark files; :func:`render_markdown` turns it into ``report.md``.

Verdicts
--------
The claims, the verdict rule (*agrees* / *close* / *disagrees*) and the summary are
:mod:`edwards.report.claims`. The mean Z interval is the normal approximation
:math:`\bar Z \pm 1.96\, s_Z/\sqrt{n}` over interior non-rattlers (grains treated as
independent).

Schema of ``fit_parameters.json`` (``schema_version`` 4)
--------------------------------------------------------
Every number is a JSON number or ``null`` (never NaN); intervals are ``[low, high]`` or
``null``.

``schema_version``
    4 (3: verdicts by the estimators' spread and a fixed 10% tolerance, no ``verdicts``, no
    ``thresholds``/``threshold_source``/``distances`` per claim row, P_f(0) of the theory below
    0.5 and its tail slope by least squares on [1.5, 4], no ``refinement`` per theory; 2: no
    ``anisotropic``/``anisotropy``, no verdict ``not applicable``; 1: one theory per loading,
    verdicts per estimator, sigma in one reading).
``scene``
    The scene name; ``scene_parameters``: the scene's mapping from ``config/config.yaml``;
    ``loadings``: {name: loading mapping} of the scene; ``figure_loading``: the loading the
    figures compare with ("isotropic", else the first listed).
``dem``
    ``n_packings``, ``seeds``, ``n_interior_grains``, ``n_rattlers``, ``rattler_fraction``,
    ``n_nonrattlers``, ``n_contacts`` (unique force-bearing contacts in P_f), ``Z_count`` and
    ``Z_fraction`` {str(Z): ...} (interior non-rattlers), ``mean_Z_nonrattler``,
    ``mean_Z_ci95``, ``resampled`` ("packings" or "grains"), ``n_bootstrap``;
    ``sigma`` and ``beta``: {key: entry} for key "all", "3", "4", "5" (and any other Z that
    occurs); entry = ``value`` (maximum likelihood, null if not fitted), ``ci95``, ``n``
    (grains), ``paper`` (sigma: 1/4 for "all", 1/Z; beta: 5 for "all", 2Z - 4), ``status``,
    ``method`` ("mle"), ``lsq`` {``value``, ``ci95``}, for beta ``moments``, and
    ``estimators`` {name: {``value``, ``ci95``, ``n``, ``status``}} for every estimator of
    :mod:`edwards.stats.fits` (sigma: ``mle`` = the Gaussian parameter of the paper's form, ``lsq``,
    ``sd`` = the standard deviation of s; beta: ``mle``, ``moments``, ``lsq``, ``lsq_log``,
    ``tail``); ``sigma_sd`` {key: {``value``, ``ci95``, ``n``, ``status``, ``paper``}};
    ``pf_features``: ``p0``, ``peak``, ``tail_slope`` each {``value``, ``ci95``} (f/<f>),
    ``p0_positive`` (bool), ``n_contacts``;
    ``packings``: [{``seed``, ``n_grains``, ``pressure``, ``pressure_target``,
    ``packing_fraction``, ``max_force_ratio``, ``fire_steps``, ``newton_steps``,
    ``wall_seconds``, ``n_rattlers``, ``psi6_local``, ``psi6_global``, ``z6_fraction``
    (crystallisation diagnostics, :mod:`edwards.tables.order`), ``crystal_warnings`` (list of text,
    empty unless above :data:`edwards.tables.order.PSI6_WARN` / :data:`edwards.tables.order.Z6_WARN`)}] and
    ``protocol`` (text, the first packing's).
``paper_mode``
    The theory mode that stands for the paper's theory (``separable`` when solved).
``theory``
    {loading: {mode: {``ratio_target``, ``ratio_achieved``, ``mode``, ``fabric_source``,
    ``n_fabrics``, ``n_fabrics_dropped``, ``n_loads``, ``lambda_x``, ``lambda_y``,
    ``mean_ess``, ``converged`` (bool), ``iterations`` (int), ``sigma`` {estimator: value}
    for ``mle``, ``lsq``, ``sd``, ``beta`` {estimator: value} for ``moments``, ``mle``,
    ``lsq``, ``lsq_log``, ``tail``, ``beta_paper_estimator`` (the estimator compared with
    beta = 5), ``pf_features`` {``p0``, ``tail_slope``} of its P_f density (the one
    definition, :func:`edwards.stats.fits.density_features`), ``refinement`` (the refinement check
    recorded in the theory file, :mod:`edwards.transport.refinement`: ``tolerance``,
    ``quantities``, ``base``, ``settings`` {name: {``description``, ``values``,
    ``relative_change``, ``max_relative_change``, ``converged``}}, ``max_relative_change``,
    ``passes``; null when the file has none)}}}.
``verdicts``
    The inputs of the fit and tail verdicts, :func:`edwards.report.verdicts.report_verdicts`
    (``significant`` Z keys, ``primary_distance``, ``sigma_form`` and ``beta_form`` {key:
    verdict}, ``noise_floor`` {``P_s``, ``P_t``: {key: L1}}, ``shape_scale`` {name: {``scale``,
    ``source``}}, ``dem_tail`` {``curvature``, ``ci95``, ``slope_start``, ``slope_end``,
    ``n_tail``, ``range``, ``verdict``}, ``theory`` {mode: {``sigma_form``, ``beta_form``,
    ``features`` {``p0``, ``tail_slope``, ``tail_curvature``: {``dem``, ``dem_ci95``,
    ``theory``, ``verdict``}}}}); a verdict is {``verdict``, ``verdict_text``, ``distances``,
    ``thresholds``, ``threshold_source``, ``parameters``}. Null when the report was built
    without the tables.
``shapes``
    {mode: {``P_f``, ``P_x``, ``P_s``, ``P_t``: {``l1``, ``ci95``, ``noise_floor``,
    ``noise_floor_n``, ``n``, ``resampled``}}} (:func:`edwards.stats.distances.shape_distances`,
    theory of the figure loading against the DEM's interior non-rattlers).
``claims``
    [{``claim_id``, ``claim``, ``sentence`` (the paper's), ``source`` ("DEM" or "theory
    (<mode>)"), ``population``, ``reading`` ("form", "sd" or null), ``quantity``, ``headline``
    (estimator), ``paper``, ``value``, ``ci95``, ``estimates`` {estimator: value}, ``range``,
    ``n``, ``verdict`` ("agrees", "close", "disagrees", "not judged"), ``verdict_text``,
    ``distances``, ``thresholds`` {name: value} and ``threshold_source`` (what the verdict
    compared, with what, and where each threshold came from; :mod:`edwards.report.verdicts`),
    ``counts`` (false for theory modes other than ``paper_mode``)}], the rows of the claim
    table (:func:`edwards.report.claims.claims`; verdict ``not applicable``, not counted, for the
    claims that assume isotropy on an anisotropic loading); ``claim_verdicts`` {claim_id:
    {reading: verdict}}
    (each claim once); ``summary`` (sentences); ``beyond_paper``
    (:func:`edwards.report.claims.beyond_rows`); ``sensitivity`` (the sensitivity study's
    recommendation, or null).
``anisotropic``, ``anisotropy``
    Whether the figures' loading or the packings' stress state is anisotropic
    (:func:`edwards.pipeline.scene.is_anisotropic`), and then the like-for-like comparison
    :func:`edwards.report.aniso.section` (else ``null``): ``loading``, ``paper_mode``,
    ``not_applicable``, ``theory``, ``moments``, ``shapes``, ``ratio``, ``stress``,
    ``summary``.
``theory_by_z``
    The theory by coordination number (:func:`edwards.report.byz.section`; ``null`` when the
    scene solves no ``*_by_z`` mode): ``primary_mode``, ``populations`` {Z: ``fraction``,
    ``n_fabrics``, ``n_available``, ``small_sample``, ``n_fabrics_dropped``}, ``rows``
    [{``quantity``, ``label``, ``z``, ``dem`` {``value``, ``ci95``, ``n``}, ``theory`` {mode:
    {``value``, ``spread``}}, ``paper``}], ``shapes`` [{``z``, ``variable``,
    ``noise_floor``, ``neighbour``, ``theory`` {mode: L1}}], ``modes`` {mode: ``closure``,
    ``converged``, ``iterations``, ``lambda``, ``mean_z``, ``identity_lhs``,
    ``identity_rhs``}, ``excluded`` {Z: DEM count}, ``answer`` (sentence).
``timings``
    {``rules``: {rule: {``jobs``, ``total_s``, ``max_s``, ``max_rss_mb``}}, ``total_s`` (sum
    over jobs, i.e. CPU-serial time, not the elapsed time of a parallel run), ``files``
    (benchmark files read, relative paths)}.
``provenance``
    {``versions``, ``git_commit`` (at report time), ``dem_fits_git_commit``,
    ``theory_git_commits`` {"<loading>/<mode>": commit}}.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..base import atomic
from ..tables.order import ORDER_ATTRS
from . import claims as claims_mod
from ..stats import fits
from . import aniso as report_aniso
from ..pipeline import scene as scene_mod
from ..transport import BETA_PAPER_ESTIMATOR
from ..transport import modes as modes_mod
from ..formats.fits_json import SCHEMA_VERSION  # noqa: F401  (the format's version, re-exported)

#: Packing attributes listed in the report.
PACKING_ATTRS = ("seed", "n_grains", "pressure", "pressure_target", "packing_fraction",
                 "max_force_ratio", "fire_steps", "newton_steps", "wall_seconds", "n_rattlers")


def _num(v):
    """A JSON-safe number: float/int, or None for None/NaN/inf."""
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    v = float(v)
    return v if math.isfinite(v) else None


def _clean(obj):
    """Recursively replace NaN/inf by None and numpy scalars by Python ones."""
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (float, int, np.floating, np.integer, np.bool_)) and not isinstance(obj, bool):
        return _num(obj)
    return obj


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
        d = {k: _num(a.get(k)) for k in PACKING_ATTRS}
        d["protocol"] = a.get("protocol")
        order = ({k: float(a[k]) for k in ORDER_ATTRS} if all(k in a for k in ORDER_ATTRS)
                 else packing_order(packing))
        d.update({k: _num(order[k]) for k in ORDER_ATTRS})
        d["crystal_warnings"] = crystallised(order)
        out.append(d)
    return out


def theory_entry(result) -> dict:
    """The ``theory[loading][mode]`` entry of the schema from a TransportResult."""
    feats = fits.density_features(result.P_f, result.f_edges)
    return {
        "ratio_target": _num(result.ratio_target), "ratio_achieved": _num(result.ratio_achieved),
        "mode": result.mode, "fabric_source": result.fabric_source,
        "n_fabrics": int(result.n_fabrics), "n_fabrics_dropped": int(result.n_fabrics_dropped),
        "n_loads": int(result.n_loads), "lambda_x": _num(result.lambda_x),
        "lambda_y": _num(result.lambda_y), "mean_ess": _num(result.mean_ess),
        "converged": bool(result.converged), "iterations": int(result.iterations),
        "sigma": {k: _num(v) for k, v in result.sigma.items()},
        "beta": {k: _num(v) for k, v in result.beta.items()},
        "beta_paper_estimator": BETA_PAPER_ESTIMATOR,
        "pf_features": {k: _num(v["value"]) for k, v in feats.items()},
        "refinement": getattr(result, "refinement", None),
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


def _claims_dem(dem: Mapping) -> dict:
    """The DEM part of the schema in the layout of :func:`edwards.report.claims.claims`: sigma
    entries by reading (``form`` = the maximum-likelihood Gaussian parameter, ``lsq``, ``sd``)
    and beta entries by estimator, each {value, ci95}."""
    def est(e):
        return dict(e.get("estimators") or {})
    sig = {k: {"form": est(e).get("mle"), "lsq": est(e).get("lsq"), "sd": est(e).get("sd"),
               "n": e.get("n")} for k, e in dem["sigma"].items()}
    beta = {k: {**est(e), "n": e.get("n")} for k, e in dem["beta"].items()}
    return {**dem, "sigma": sig, "beta": beta}


def _claims_theory(entries: Mapping[str, Mapping]) -> dict:
    """Theory entries {mode: entry} in the layout of :func:`edwards.report.claims.claims`."""
    out = {}
    for mode, t in entries.items():
        sig = {("form" if k == "mle" else k): {"value": v} for k, v in t["sigma"].items()}
        out[mode] = {"sigma": sig, "beta": {k: {"value": v} for k, v in t["beta"].items()},
                     "beta_paper_estimator": t["beta_paper_estimator"],
                     "pf_features": {k: {"value": v} for k, v in t["pf_features"].items()}}
    return out


# ----------------------------------------------------------------------------- assembly
def _dem_entry(e: Mapping) -> dict:
    keys = ("value", "ci95", "n", "paper", "status", "method", "lsq", "moments", "estimators")
    return {k: e.get(k) for k in keys if k in e}


def _dem_section(dem_fits: Mapping, packings: Sequence[Mapping]) -> dict:
    _, mean_z_ci = mean_z_interval(dem_fits["Z_count"])
    pf = dem_fits["pf_features"]
    return {
        "n_packings": int(dem_fits["n_packings"]), "seeds": list(dem_fits["seeds"]),
        "n_interior_grains": int(dem_fits["n_interior_grains"]),
        "n_rattlers": int(dem_fits["n_rattlers"]),
        "rattler_fraction": dem_fits.get("rattler_fraction"),
        "n_nonrattlers": int(dem_fits["n_nonrattlers"]),
        "n_contacts": int(pf["n_contacts"]),
        "Z_count": dict(dem_fits["Z_count"]), "Z_fraction": dict(dem_fits["Z_fraction"]),
        "mean_Z_nonrattler": dem_fits["mean_Z_nonrattler"], "mean_Z_ci95": mean_z_ci,
        "resampled": dem_fits.get("resampled"), "n_bootstrap": dem_fits.get("n_bootstrap"),
        "sigma": {k: _dem_entry(e) for k, e in dem_fits["sigma"].items()},
        "sigma_sd": {k: dict(e) for k, e in dem_fits.get("sigma_sd", {}).items()},
        "beta": {k: _dem_entry(e) for k, e in dem_fits["beta"].items()},
        "pf_features": {"p0": pf["p0"], "peak": pf["peak"], "tail_slope": pf["tail_slope"],
                        "p0_positive": bool(pf["p0_positive"]), "n_contacts": pf["n_contacts"]},
        "boundary_width": dem_fits.get("boundary_width"),
        "packings": [dict(p) for p in packings],
        "protocol": packings[0].get("protocol") if packings else None,
    }


def fit_parameters(dem_fits: Mapping, theories: Mapping[str, Mapping], *, scene: str,
                   scene_parameters: Mapping, loadings: Mapping | None = None,
                   figure_loading: str | None = None, packings: Sequence[Mapping] = (),
                   shapes: Mapping | None = None, paper_mode: str | None = None,
                   sensitivity: str | None = None,
                   timings: Mapping | None = None, versions: Mapping | None = None,
                   git_commit: str | None = None,
                   theory_commits: Mapping[str, str] | None = None,
                   anisotropy_inputs: Mapping | None = None,
                   verdicts: Mapping | None = None) -> dict:
    """Assemble the ``fit_parameters.json`` mapping (schema in the module docstring).

    ``dem_fits``: the parsed ``dem_fits.json``; ``theories``: {loading: {mode:
    TransportResult}}; ``shapes``: {mode: :func:`edwards.stats.distances.shape_distances`} of the
    figure loading; ``paper_mode``: the mode that stands for the paper's theory (None: the
    headline of the figure loading's modes, :func:`edwards.transport.modes.headline`);
    ``sensitivity``: the recommendation sentence of the sensitivity study, if it ran;
    ``packings``: :func:`read_packing_attrs`; ``timings``: :func:`read_benchmarks`;
    ``anisotropy_inputs``: {``moments``: :func:`edwards.report.aniso.dem_moments`,
    ``stress``: :func:`edwards.report.aniso.packing_stress`, optionally ``shape_scales``
    {mode: :func:`edwards.report.aniso.shape_scales`}} (needed when the scene is
    anisotropic, which is decided here from the figure loading's ratio and the scene's or the
    packings' stress ratio); ``verdicts``: :func:`edwards.report.verdicts.report_verdicts` of the
    DEM tables and the figure loading's theories (without it the fit, tail-form and
    like-for-like rows are *not judged*).
    """
    th = {name: {mode: theory_entry(r) for mode, r in by_mode.items()}
          for name, by_mode in theories.items()}
    loads = list(theories)
    if figure_loading is None and loads:
        figure_loading = scene_mod.figure_loading(loads)
    if paper_mode is None:
        paper_mode = modes_mod.headline(list(th.get(figure_loading, {})))
    dem = _dem_section(dem_fits, packings)
    stress = list((anisotropy_inputs or {}).get("stress") or [])
    stress_ratio = scene_mod.stress_ratio(scene_parameters)
    aniso = report_aniso.anisotropic(
        [t["ratio_target"] for t in th.get(figure_loading, {}).values()], stress_ratio,
        [p.get("stress_ratio") for p in stress])
    cdem, cth = _claims_dem(dem), _claims_theory(th.get(figure_loading, {}))
    rows = claims_mod.claims(cdem, cth, shapes=shapes or {}, paper_mode=paper_mode,
                             verdicts=verdicts, anisotropic=aniso)
    anisotropy = None
    if aniso:
        if not anisotropy_inputs or "moments" not in anisotropy_inputs:
            raise ValueError(f"scene {scene}: the loading is anisotropic but no anisotropy "
                             "inputs (DEM moments of s, packing stresses) were given")
        anisotropy = report_aniso.section(
            dem, theories.get(figure_loading, {}), th.get(figure_loading, {}),
            moments=anisotropy_inputs["moments"], shapes=shapes or {}, stress=stress,
            loading=figure_loading, stress_ratio=stress_ratio, paper_mode=paper_mode,
            shape_scales=anisotropy_inputs.get("shape_scales"))
    out = {
        "schema_version": SCHEMA_VERSION,
        "scene": scene,
        "scene_parameters": dict(scene_parameters),
        "loadings": dict(loadings or {}),
        "figure_loading": figure_loading,
        "paper_mode": paper_mode,
        "dem": dem,
        "theory": th,
        "shapes": dict(shapes or {}),
        "verdicts": None if verdicts is None else dict(verdicts),
        "claims": rows,
        "claim_verdicts": claims_mod.claim_verdicts(rows),
        "summary": claims_mod.summary(rows, paper_mode),
        "beyond_paper": claims_mod.beyond_rows(cdem, cth),
        "sensitivity": sensitivity,
        "anisotropic": bool(aniso),
        "anisotropy": anisotropy,
        "timings": dict(timings or {"rules": {}, "total_s": 0.0, "files": []}),
        "provenance": {
            "versions": dict(versions or {}), "git_commit": git_commit,
            "dem_fits_git_commit": dem_fits.get("provenance", {}).get("git_commit"),
            "theory_git_commits": dict(theory_commits or {}),
        },
    }
    return _clean(out)


from .markdown import mode_name, render_markdown  # noqa: E402,F401  (the report's text)


def write_json(obj: Mapping, path: str | Path) -> None:
    """Write ``obj`` as JSON (no NaN allowed) with its digest, creating the folder
    (:func:`edwards.formats.fits_json.write_result_json`)."""
    from ..formats.fits_json import write_result_json

    write_result_json(path, obj)
