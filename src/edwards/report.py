r"""The fit-parameter report: the paper's claims beside this run's numbers.

:func:`fit_parameters` assembles ``results/<scene>/report/fit_parameters.json`` from the DEM
fits (``dem_fits.json``, :func:`edwards.stats.dem_summary`), the theory files
(:func:`edwards.transport.read_theory`), the packing attributes, the scene configuration and the
Snakemake benchmark files; :func:`render_markdown` turns it into ``report.md``.

Verdicts
--------
The claims, the verdict rule (*agrees* / *close* / *disagrees*) and the summary are
:mod:`edwards.claims`. The mean Z interval is the normal approximation
:math:`\bar Z \pm 1.96\, s_Z/\sqrt{n}` over interior non-rattlers (grains treated as
independent).

Schema of ``fit_parameters.json`` (``schema_version`` 2)
--------------------------------------------------------
Every number is a JSON number or ``null`` (never NaN); intervals are ``[low, high]`` or
``null``.

``schema_version``
    2 (1: one theory per loading, verdicts per estimator, sigma in one reading).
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
    :mod:`edwards.fits` (sigma: ``mle`` = the Gaussian parameter of the paper's form, ``lsq``,
    ``sd`` = the standard deviation of s; beta: ``mle``, ``moments``, ``lsq``, ``lsq_log``,
    ``tail``); ``sigma_sd`` {key: {``value``, ``ci95``, ``n``, ``status``, ``paper``}};
    ``pf_features``: ``p0``, ``peak``, ``tail_slope`` each {``value``, ``ci95``} (f/<f>),
    ``p0_positive`` (bool), ``n_contacts``;
    ``packings``: [{``seed``, ``n_grains``, ``pressure``, ``pressure_target``,
    ``packing_fraction``, ``max_force_ratio``, ``fire_steps``, ``newton_steps``,
    ``wall_seconds``, ``n_rattlers``, ``psi6_local``, ``psi6_global``, ``z6_fraction``
    (crystallisation diagnostics, :mod:`edwards.order`), ``crystal_warnings`` (list of text,
    empty unless above :data:`edwards.order.PSI6_WARN` / :data:`edwards.order.Z6_WARN`)}] and
    ``protocol`` (text, the first packing's).
``paper_mode``, ``tolerance``
    The theory mode that stands for the paper's theory (``separable`` when solved) and the
    relative tolerance of the *close* verdict (``report.tolerance``).
``theory``
    {loading: {mode: {``ratio_target``, ``ratio_achieved``, ``mode``, ``fabric_source``,
    ``n_fabrics``, ``n_fabrics_dropped``, ``n_loads``, ``lambda_x``, ``lambda_y``,
    ``mean_ess``, ``converged`` (bool), ``iterations`` (int), ``sigma`` {estimator: value}
    for ``mle``, ``lsq``, ``sd``, ``beta`` {estimator: value} for ``moments``, ``mle``,
    ``lsq``, ``lsq_log``, ``tail``, ``beta_paper_estimator`` (the estimator compared with
    beta = 5), ``pf_features`` {``p0``, ``tail_slope``} of its P_f density}}}.
``shapes``
    {mode: {``P_f``, ``P_x``, ``P_s``, ``P_t``: {``l1``, ``ci95``, ``noise_floor``,
    ``noise_floor_n``, ``n``, ``resampled``}}} (:func:`edwards.distances.shape_distances`,
    theory of the figure loading against the DEM's interior non-rattlers).
``claims``
    [{``claim_id``, ``claim``, ``sentence`` (the paper's), ``source`` ("DEM" or "theory
    (<mode>)"), ``population``, ``reading`` ("form", "sd" or null), ``quantity``, ``headline``
    (estimator), ``paper``, ``value``, ``ci95``, ``estimates`` {estimator: value}, ``range``,
    ``n``, ``verdict`` ("agrees", "close", "disagrees", "not judged"), ``verdict_text``,
    ``counts`` (false for theory modes other than ``paper_mode``)}], the rows of the claim
    table (:func:`edwards.claims.claims`); ``claim_verdicts`` {claim_id: {reading: verdict}}
    (each claim once); ``summary`` (sentences); ``beyond_paper``
    (:func:`edwards.claims.beyond_rows`); ``sensitivity`` (the sensitivity study's
    recommendation, or null).
``timings``
    {``rules``: {rule: {``jobs``, ``total_s``, ``max_s``, ``max_rss_mb``}}, ``total_s`` (sum
    over jobs, i.e. CPU-serial time, not the elapsed time of a parallel run), ``files``
    (benchmark files read, relative paths)}.
``provenance``
    {``versions``, ``git_commit`` (at report time), ``dem_fits_git_commit``,
    ``theory_git_commits`` {"<loading>/<mode>": commit}}.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from . import atomic
from .order import ORDER_ATTRS
from . import claims as claims_mod
from .transport import BETA_PAPER_ESTIMATOR

SCHEMA_VERSION = 2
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
    predates them) and ``crystal_warnings`` (:func:`edwards.order.crystallised`).

    Files are read with :func:`edwards.packing_io.read_packing` (format version, fields,
    shapes and contact ids checked; errors name the file).
    """
    from .order import crystallised, packing_order
    from .packing_io import read_packing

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
    feats = claims_mod.density_features(result.P_f, result.f_edges)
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
    """The DEM part of the schema in the layout of :func:`edwards.claims.claims`: sigma
    entries by reading (``form`` = the maximum-likelihood Gaussian parameter, ``lsq``, ``sd``)
    and beta entries by estimator, each {value, ci95}."""
    def est(e):
        return dict(e.get("estimators") or {})
    sig = {k: {"form": est(e).get("mle"), "lsq": est(e).get("lsq"), "sd": est(e).get("sd"),
               "n": e.get("n")} for k, e in dem["sigma"].items()}
    beta = {k: {**est(e), "n": e.get("n")} for k, e in dem["beta"].items()}
    return {**dem, "sigma": sig, "beta": beta}


def _claims_theory(entries: Mapping[str, Mapping]) -> dict:
    """Theory entries {mode: entry} in the layout of :func:`edwards.claims.claims`."""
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
                   tolerance: float = claims_mod.TOLERANCE, sensitivity: str | None = None,
                   timings: Mapping | None = None, versions: Mapping | None = None,
                   git_commit: str | None = None,
                   theory_commits: Mapping[str, str] | None = None) -> dict:
    """Assemble the ``fit_parameters.json`` mapping (schema in the module docstring).

    ``dem_fits``: the parsed ``dem_fits.json``; ``theories``: {loading: {mode:
    TransportResult}}; ``shapes``: {mode: :func:`edwards.distances.shape_distances`} of the
    figure loading; ``paper_mode``: the mode that stands for the paper's theory (the scene's
    separable mode, else its first); ``tolerance``: of the ``close`` verdict;
    ``sensitivity``: the recommendation sentence of the sensitivity study, if it ran;
    ``packings``: :func:`read_packing_attrs`; ``timings``: :func:`read_benchmarks`.
    """
    th = {name: {mode: theory_entry(r) for mode, r in by_mode.items()}
          for name, by_mode in theories.items()}
    loads = list(theories)
    if figure_loading is None:
        figure_loading = "isotropic" if "isotropic" in loads else (loads[0] if loads else None)
    modes = list(th.get(figure_loading, {}))
    if paper_mode is None:
        paper_mode = "separable" if "separable" in modes else (modes[0] if modes else None)
    dem = _dem_section(dem_fits, packings)
    cdem, cth = _claims_dem(dem), _claims_theory(th.get(figure_loading, {}))
    rows = claims_mod.claims(cdem, cth, shapes=shapes or {}, paper_mode=paper_mode,
                             tolerance=tolerance)
    out = {
        "schema_version": SCHEMA_VERSION,
        "scene": scene,
        "scene_parameters": dict(scene_parameters),
        "loadings": dict(loadings or {}),
        "figure_loading": figure_loading,
        "paper_mode": paper_mode,
        "tolerance": float(tolerance),
        "dem": dem,
        "theory": th,
        "shapes": dict(shapes or {}),
        "claims": rows,
        "claim_verdicts": claims_mod.claim_verdicts(rows),
        "summary": claims_mod.summary(rows, paper_mode),
        "beyond_paper": claims_mod.beyond_rows(cdem, cth, tolerance),
        "sensitivity": sensitivity,
        "timings": dict(timings or {"rules": {}, "total_s": 0.0, "files": []}),
        "provenance": {
            "versions": dict(versions or {}), "git_commit": git_commit,
            "dem_fits_git_commit": dem_fits.get("provenance", {}).get("git_commit"),
            "theory_git_commits": dict(theory_commits or {}),
        },
    }
    return _clean(out)


# ----------------------------------------------------------------------------- markdown
def _fmt(v, digits: int = 4) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}g}"


def _fmt_ci(ci) -> str:
    return "–" if not ci else f"[{_fmt(ci[0])}, {_fmt(ci[1])}]"


def _table(header: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |")
    return out


def _packing_lines(packings: Sequence[Mapping]) -> list[str]:
    """The packing table (with the crystallisation diagnostics) and its warnings."""
    from .order import PSI6_WARN, Z6_WARN

    keys = ("seed", "n_grains", "pressure", "packing_fraction", "max_force_ratio",
            "fire_steps", "newton_steps", "wall_seconds", "psi6_local", "z6_fraction")
    L = _table(keys, [[_fmt(p.get(k)) for k in keys] for p in packings])
    L += ["", f"Crystallisation: psi6_local is the mean hexatic bond order |psi_6| of the "
          f"non-rattlers (about 0.64 for the paper's disordered packings, 1 on a triangular "
          f"lattice), z6_fraction the fraction of non-rattlers with Z = 6; a packing above "
          f"{PSI6_WARN} or {Z6_WARN} is flagged (edwards.order)."]
    warned = [(p.get("seed"), w) for p in packings for w in p.get("crystal_warnings") or []]
    L += [f"- **WARNING: packing seed {seed} looks crystallised: {w}.** Its statistics are "
          f"those of a lattice, not of a disordered packing." for seed, w in warned]
    L.append("")
    return L


def _claim_table(rows: Sequence[Mapping]) -> list[str]:
    out = _table(["claim", "source", "population", "quantity", "paper", "this run",
                  "95% interval", "estimators' range", "n", "verdict"],
                 [[r["claim"], r["source"], r["population"] or "–", r["quantity"],
                   _fmt(r["paper"]), _fmt(r["value"]), _fmt_ci(r["ci95"]),
                   _fmt_ci(r["range"]), _fmt(r["n"]),
                   (f"**{r['verdict']}**" if r["counts"] else r["verdict"])
                   + ": " + r["verdict_text"].split(" (", 1)[-1].rstrip(")")]
                  for r in rows])
    return out


def _dem_table(dem: Mapping) -> list[str]:
    rows = []
    for k in dem["sigma"]:
        s, b = dem["sigma"][k], dem["beta"].get(k, {})
        se, be = s.get("estimators") or {}, b.get("estimators") or {}

        def v(e, name):
            x = e.get(name) or {}
            return f"{_fmt(x.get('value'))} {_fmt_ci(x.get('ci95'))}" if x.get("value") is not None else "–"
        rows.append([k, _fmt(s.get("n")), v(se, "mle"), v(se, "sd"), _fmt((se.get("lsq") or {}).get("value")),
                     _fmt(s.get("paper")), v(be, "mle"),
                     ", ".join(f"{e} {_fmt((be.get(e) or {}).get('value'))}"
                               for e in ("moments", "lsq", "lsq_log", "tail")),
                     _fmt(b.get("paper")), s.get("status")])
    return _table(["Z", "n", "sigma_form (mle) [95%]", "sigma_sd [95%]", "sigma lsq",
                   "paper 1/Z", "beta mle [95%]", "beta, other estimators", "paper 2Z-4",
                   "status"], rows)


def _theory_table(th: Mapping) -> list[str]:
    rows = []
    for name, by_mode in th.items():
        for mode, t in by_mode.items():
            rows.append([name, mode, _fmt(t["ratio_target"]), _fmt(t["ratio_achieved"]),
                         _fmt(t["n_fabrics"]), _fmt(t["n_loads"]),
                         "yes" if t["converged"] else "**NO**", _fmt(t["iterations"]),
                         ", ".join(f"{k} {_fmt(v)}" for k, v in t["sigma"].items()),
                         ", ".join(f"{k}{'*' if k == t['beta_paper_estimator'] else ''} "
                                   f"{_fmt(v)}" for k, v in t["beta"].items()),
                         _fmt(t["pf_features"].get("p0")),
                         _fmt(t["pf_features"].get("tail_slope"))])
    return _table(["loading", "mode", "ratio target", "achieved", "fabrics", "loads per fabric",
                   "converged", "iterations", "sigma (estimator value)",
                   "beta (estimator value; * = compared with 5)", "P_f(0)", "tail slope"], rows)


def _beyond_table(rows: Sequence[Mapping]) -> list[str]:
    modes = sorted({m for r in rows for m in r["theory"]})
    body = []
    for r in rows:
        d = r["dem"] or {}
        body.append([r["quantity"], r["estimator"],
                     f"{_fmt(d.get('value'))} {_fmt_ci(d.get('ci95'))}",
                     *[f"{_fmt(r['theory'].get(m))} ({r['verdicts'].get(m, '–')})"
                       for m in modes],
                     r["verdicts"].get("paper 5", "–")])
    return _table(["quantity", "estimator", "DEM [95%]", *[f"theory {m}" for m in modes],
                   "against 5"], body)


MODE_NAMES = {"separable": "the paper's approximation, eq. (4), arithmetic closure",
              "separable_geometric": "eq. (4), geometric (mean-field) closure",
              "full": "full fixed point of eqs. (2)-(3)", "flat": "flat measure"}


def render_markdown(fp: Mapping) -> str:
    """``report.md`` from the :func:`fit_parameters` mapping."""
    dem, th = fp["dem"], fp["theory"]
    L = [f"# Fit parameters: scene `{fp['scene']}`", "",
         "Metzger & Donahue, *Elegance of disordered granular packings: a validation of "
         "Edwards' hypothesis*, PRL 94, 148001 (2005): the paper's claims beside this run's "
         "values. Intervals are bootstrap 95% percentile intervals (resampling "
         f"{dem['resampled']}, {dem['n_bootstrap']} replicates) unless stated. \"the theory\" "
         f"of the paper is the separable solution of eq. (4): here mode `{fp['paper_mode']}` "
         f"({MODE_NAMES.get(fp['paper_mode'], fp['paper_mode'])}); every theory number names "
         "its mode.", ""]
    L += ["## Summary", "", fp["summary"], ""]
    bad = [f"{n} ({m})" for n, b in th.items() for m, t in b.items() if not t["converged"]]
    if bad:
        L += [f"**Warning: the theory solve NOT CONVERGED for {', '.join(bad)}**; its numbers "
              "are shown but are not a solution of the transport equation.", ""]
    if fp.get("sensitivity"):
        L += [f"Fabric and closure sensitivity (`results/{fp['scene']}/sensitivity/"
              f"sensitivity.md`): {fp['sensitivity']}", ""]
    if dem["resampled"] == "grains":
        L += [f"Note: with {dem['n_packings']} packings the bootstrap resamples grains, "
              "not packings; intervals ignore correlations within a packing and are too narrow.",
              ""]
    L += ["## The paper's claims and this run", "",
          f"Verdicts: **agrees** = the paper's value inside the 95% interval; **close** = "
          f"outside it but inside the range of the estimators or within "
          f"{fp['tolerance']:.0%} (`report.tolerance`); **disagrees** = neither. Shapes: L1 "
          "distance between the theory's and the DEM's densities, *agrees* when not above the "
          "distance between two halves of the DEM packings (noise floor), *close* when at most "
          f"{fp['tolerance']:.0%} of the probability is moved. Rows in bold count for the "
          "summary; rows of other theory modes are shown but do not count.", ""]
    L += _claim_table(fp["claims"])
    L += ["", "The sentences of the paper tested:", ""]
    seen = []
    for r in fp["claims"]:
        if r["claim_id"] not in seen:
            seen.append(r["claim_id"])
            L.append(f"- *{r['claim']}*: \"{r['sentence']}\"")
    L += ["", "## DEM fits by population", "",
          "sigma_form: the Gaussian parameter of P_s(s) = cos(pi s/2) exp(-s^2/2 sigma^2) "
          "(maximum likelihood); sigma_sd: the standard deviation of s (the paper calls sigma "
          "\"the standard deviation\"); beta of P_t(t) = t^(beta-1) exp(-beta t) (t in units of "
          "its mean within the population) by every estimator of `edwards.fits`: maximum "
          "likelihood, moments 1/Var, least squares on P_t and on log P_t, and the tail "
          "t in [1.5, 3.5].", ""]
    L += _dem_table(dem)
    pf = dem["pf_features"]
    L += ["", "P_f features (f/<f>, unique contacts of interior non-rattlers): "
          f"P_f(0) = {_fmt(pf['p0']['value'])} {_fmt_ci(pf['p0']['ci95'])}, peak at "
          f"{_fmt(pf['peak']['value'])} {_fmt_ci(pf['peak']['ci95'])}, tail slope "
          f"{_fmt(pf['tail_slope']['value'])} {_fmt_ci(pf['tail_slope']['ci95'])}.", ""]
    L += ["## Theory (transport equation, eqs. 2-4)", "",
          "Modes: " + "; ".join(f"`{m}`: {MODE_NAMES.get(m, m)}"
                                for m in sorted({m for b in th.values() for m in b})) + ". "
          "P_f(0) and the tail slope of the theory: quadratic extrapolation of its density "
          "below f/<f> = 0.5 and the least-squares slope of log P_f on [1.5, 4].", ""]
    L += _theory_table(th)
    L += ["", "Fabric: " + "; ".join(f"{n} ({m}): {t['fabric_source']}"
                                     for n, b in th.items() for m, t in b.items()), ""]
    L += ["## Beyond the paper", "",
          "Comparisons the paper does not make. The theory assumes Z = 4 and its fabric is "
          "that of the DEM's Z = 4 grains, so the like-for-like test of the theory is the DEM's "
          "Z = 4 population with the same estimator; the verdicts judge the theory's value "
          "against the DEM's interval. The paper's beta = 5 is the theory's value: the DEM's "
          "P_t of all grains is compared with it here only.", ""]
    L += _beyond_table(fp["beyond_paper"])
    L.append("")
    L += ["## Sample sizes", ""]
    L += _table(["quantity", "value"], [
        ["packings (seeds)", f"{dem['n_packings']} ({', '.join(map(str, dem['seeds']))})"],
        ["interior grains", dem["n_interior_grains"]],
        ["rattlers among them", f"{dem['n_rattlers']} ({_fmt(dem['rattler_fraction'], 3)})"],
        ["interior non-rattlers", dem["n_nonrattlers"]],
        ["unique contacts in P_f", dem["n_contacts"]],
        ["Z populations (count, fraction)",
         "; ".join(f"Z = {z}: {dem['Z_count'][z]} ({dem['Z_fraction'][z]:.3f})"
                   for z in sorted(dem["Z_count"], key=int))],
        ["mean Z (non-rattlers)", f"{_fmt(dem['mean_Z_nonrattler'])} {_fmt_ci(dem['mean_Z_ci95'])}"],
    ])
    L += ["", "## Scene parameters", "", "```json",
          json.dumps(fp["scene_parameters"], indent=1, sort_keys=True),
          "```", "", "Loadings: " + json.dumps(fp["loadings"], sort_keys=True), ""]
    L += ["## Protocol", "",
          f"- DEM: {dem['protocol'] or 'unknown'}.",
          f"- Boundary layer: grains with centres within {_fmt(dem['boundary_width'])} mean "
          "diameters of a wall are discarded (as in the paper).",
          "- Populations: interior non-rattlers; P_f and P_x from each force-bearing contact once.",
          f"- Figures compare the DEM with the theory for the `{fp['figure_loading']}` loading.", ""]
    if dem["packings"]:
        L += _packing_lines(dem["packings"])
    L += ["## Wall time per rule (benchmark files)", ""]
    tm = fp["timings"]
    L += _table(["rule", "jobs", "total s", "max s", "max RSS MB"],
                [[r, v["jobs"], f"{v['total_s']:.1f}", f"{v['max_s']:.1f}",
                  _fmt(v["max_rss_mb"])] for r, v in sorted(tm["rules"].items())])
    L += ["", f"Sum over jobs: {tm['total_s']:.1f} s (serial CPU-time equivalent; a parallel "
          "run's elapsed time is shorter). The jobs are exactly the report's upstream jobs "
          "(pack, grains, merge, dem_fits, theory), each read from the benchmark folder of "
          "the scene that ran it.", ""]
    pv = fp["provenance"]
    L += ["## Versions", "", f"- git commit (report): `{pv['git_commit']}`",
          f"- git commit (DEM fits): `{pv['dem_fits_git_commit']}`", ""]
    L += _table(["package", "version"], sorted(pv["versions"].items()))
    L.append("")
    return "\n".join(L)


def write_json(obj: Mapping, path: str | Path) -> None:
    """Write ``obj`` as JSON (no NaN allowed), creating the folder."""
    atomic.write_json(path, obj)
