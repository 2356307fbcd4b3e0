r"""The fit-parameter report: the paper's claims beside this run's numbers.

:func:`fit_parameters` assembles ``results/<scene>/report/fit_parameters.json`` from the DEM
fits (``dem_fits.json``, :func:`edwards.stats.dem_summary`), the theory files
(:func:`edwards.transport.read_theory`), the packing attributes, the scene configuration and the
Snakemake benchmark files; :func:`render_markdown` turns it into ``report.md``.

Verdicts
--------
A claim **agrees** when the paper's value lies inside this run's 95% interval and
**disagrees** when it lies outside (the report then says so in capitals). Theory numbers come
from one deterministic solve and carry no interval: they are compared with a relative tolerance
of :data:`THEORY_TOLERANCE` and the report says that no interval exists. The mean Z interval is
the normal approximation :math:`\bar Z \pm 1.96\, s_Z/\sqrt{n}` over interior non-rattlers
(grains treated as independent). "Significant population" for Z = 3, 4, 5 means a fraction of
at least :data:`SIGNIFICANT_FRACTION` of the interior non-rattlers.

Schema of ``fit_parameters.json`` (``schema_version`` 1)
--------------------------------------------------------
Every number is a JSON number or ``null`` (never NaN); intervals are ``[low, high]`` or
``null``.

``schema_version``
    1.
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
    ``method`` ("mle"), ``lsq`` {``value``, ``ci95``} and, for beta, ``moments``
    {``value``, ``ci95``};
    ``pf_features``: ``p0``, ``peak``, ``tail_slope`` each {``value``, ``ci95``} (f/<f>),
    ``p0_positive`` (bool), ``n_contacts``;
    ``packings``: [{``seed``, ``n_grains``, ``pressure``, ``pressure_target``,
    ``packing_fraction``, ``max_force_ratio``, ``fire_steps``, ``newton_steps``,
    ``wall_seconds``, ``n_rattlers``}] and ``protocol`` (text, the first packing's).
``theory``
    {loading: {``ratio_target``, ``ratio_achieved``, ``mode``, ``fabric_source``,
    ``n_fabrics``, ``n_fabrics_dropped``, ``n_loads``, ``lambda_x``, ``lambda_y``,
    ``mean_ess``, ``converged`` (bool), ``iterations`` (int), ``sigma`` {estimator: value}
    for ``mle``, ``lsq``, ``beta`` {estimator: value} for ``moments``, ``mle``, ``lsq``,
    ``lsq_log``, ``tail``, ``beta_paper_estimator`` (the estimator compared with beta = 5)}}.
``claims``
    [{``claim`` (text), ``source`` ("DEM" or "theory <loading>"), ``quantity``, ``paper``
    (number), ``value``, ``ci95``, ``n``, ``verdict`` (text), ``agrees`` (bool or null when it
    cannot be judged)}], the rows of the report's table.
``timings``
    {``rules``: {rule: {``jobs``, ``total_s``, ``max_s``, ``max_rss_mb``}}, ``total_s`` (sum
    over jobs, i.e. CPU-serial time, not the elapsed time of a parallel run), ``files``
    (benchmark files read, relative paths)}.
``provenance``
    {``versions``, ``git_commit`` (at report time), ``dem_fits_git_commit``,
    ``theory_git_commits`` {loading: commit}}.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from . import atomic
from .transport import BETA_PAPER_ESTIMATOR

SCHEMA_VERSION = 1
#: Relative tolerance for theory numbers (one solve, no interval).
THEORY_TOLERANCE = 0.10
#: A Z population is "significant" above this fraction of the interior non-rattlers.
SIGNIFICANT_FRACTION = 0.05
Z_KEYS = ("3", "4", "5")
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
    """The attributes of each packing file named in :data:`PACKING_ATTRS`, plus ``protocol``."""
    import h5py

    out = []
    for p in paths:
        with h5py.File(p, "r") as h5:
            a = {k: h5.attrs[k] for k in (*PACKING_ATTRS, "protocol") if k in h5.attrs}
        d = {k: _num(a.get(k)) if k != "protocol" else a.get(k) for k in (*PACKING_ATTRS, "protocol")}
        if isinstance(d["protocol"], bytes):
            d["protocol"] = d["protocol"].decode()
        out.append(d)
    return out


def theory_entry(result) -> dict:
    """The ``theory[loading]`` entry of the schema from a TransportResult."""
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
    }


# ----------------------------------------------------------------------------- verdicts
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


def verdict_interval(paper: float, value, ci) -> tuple[str, bool | None]:
    """Verdict text and agreement for a value with a 95% interval."""
    if value is None:
        return "not estimated", None
    if ci is None:
        return "no interval", None
    lo, hi = ci
    if lo <= paper <= hi:
        return "agrees (paper value inside the 95% interval)", True
    side = "below" if paper < lo else "above"
    return (f"DISAGREES: the paper's {paper:.4g} lies {side} the 95% interval "
            f"[{lo:.4g}, {hi:.4g}]"), False


def verdict_tolerance(paper: float, value) -> tuple[str, bool | None]:
    """Verdict for a number without an interval (theory): relative difference vs the tolerance."""
    if value is None:
        return "not estimated", None
    rel = (value - paper) / paper
    if abs(rel) <= THEORY_TOLERANCE:
        return (f"agrees within {THEORY_TOLERANCE:.0%} ({rel:+.1%}; no interval: one "
                f"deterministic solve)"), True
    return (f"DISAGREES by {rel:+.1%} (more than {THEORY_TOLERANCE:.0%}; no interval: one "
            f"deterministic solve)"), False


def _claim(claim, source, quantity, paper, value, ci, n, verdict):
    text, ok = verdict
    return {"claim": claim, "source": source, "quantity": quantity, "paper": _num(paper),
            "value": _num(value), "ci95": None if ci is None else [_num(c) for c in ci],
            "n": None if n is None else int(n), "verdict": text, "agrees": ok}


def claims(dem: Mapping, theory: Mapping[str, Mapping], figure_loading: str) -> list[dict]:
    """The rows of the claims table (schema ``claims``)."""
    rows = []
    for z in Z_KEYS:
        e = dem["sigma"].get(z, {})
        rows.append(_claim(f"sigma = 1/Z fits P_s of the Z = {z} grains (fig. 4)", "DEM",
                           f"sigma (Z = {z}, mle)", 1.0 / int(z), e.get("value"), e.get("ci95"),
                           e.get("n"), verdict_interval(1.0 / int(z), e.get("value"),
                                                        e.get("ci95"))))
    for z in Z_KEYS:
        e = dem["beta"].get(z, {})
        b = 2.0 * int(z) - 4.0
        rows.append(_claim(f"beta = 2Z - 4 fits P_t of the Z = {z} grains (fig. 5)", "DEM",
                           f"beta (Z = {z}, mle)", b, e.get("value"), e.get("ci95"), e.get("n"),
                           verdict_interval(b, e.get("value"), e.get("ci95"))))
    e = dem["sigma"].get("all", {})
    rows.append(_claim("sigma = 1/4 fits the DEM P_s of all grains (fig. 3)", "DEM",
                       "sigma (all, mle)", 0.25, e.get("value"), e.get("ci95"), e.get("n"),
                       verdict_interval(0.25, e.get("value"), e.get("ci95"))))
    e = dem["beta"].get("all", {})
    rows.append(_claim("beta = 5 (eq. 5, the theory's value) for the DEM P_t of all grains",
                       "DEM", "beta (all, mle)", 5.0, e.get("value"), e.get("ci95"), e.get("n"),
                       verdict_interval(5.0, e.get("value"), e.get("ci95"))))
    for loading, th in theory.items():
        src = f"theory {loading}"
        judged = loading == figure_loading
        for est, v in th["sigma"].items():
            rows.append(_claim("sigma = 1/4 for the theory's P_s (fig. 3)", src,
                               f"sigma ({est})", 0.25, v, None, None,
                               verdict_tolerance(0.25, v) if judged
                               else ("not a claim of the paper (loading not isotropic)", None)))
        for est, v in th["beta"].items():
            mark = " [the paper's estimator]" if est == th["beta_paper_estimator"] else ""
            rows.append(_claim("beta = 5 for the theory's P_t (eq. 5)", src,
                               f"beta ({est}){mark}", 5.0, v, None, None,
                               verdict_tolerance(5.0, v) if judged
                               else ("not a claim of the paper (loading not isotropic)", None)))
        rows.append(_claim("the transport equation converges", src, "converged",
                           None, None, None, th["iterations"],
                           (f"converged in {th['iterations']} iterations", True)
                           if th["converged"] else
                           (f"DID NOT CONVERGE within {th['iterations']} iterations", False)))
    p0 = dem["pf_features"]["p0"]
    pos = dem["pf_features"]["p0_positive"]
    rows.append(_claim("P_f(0) > 0 (fragility, fig. 1)", "DEM", "P_f(0) (f/<f>)", 0.0,
                       p0.get("value"), p0.get("ci95"), dem["pf_features"].get("n_contacts"),
                       ("agrees (95% interval above 0)", True) if pos else
                       ("DISAGREES: the 95% interval of P_f(0) is not above 0"
                        if p0.get("ci95") else "no interval", False if p0.get("ci95") else None)))
    for z in Z_KEYS:
        frac = dem["Z_fraction"].get(z, 0.0)
        cnt = dem["Z_count"].get(z, 0)
        ok = frac >= SIGNIFICANT_FRACTION
        rows.append(_claim(f"a significant population of Z = {z} grains", "DEM",
                           f"fraction Z = {z}", SIGNIFICANT_FRACTION, frac, None, cnt,
                           (f"agrees ({cnt} grains, {frac:.1%} >= {SIGNIFICANT_FRACTION:.0%})", True)
                           if ok else
                           (f"DISAGREES: only {cnt} grains ({frac:.1%} < "
                            f"{SIGNIFICANT_FRACTION:.0%})", False)))
    rows.append(_claim("mean Z of non-rattlers = 4 (the theory assumes Z = 4)", "DEM",
                       "mean Z (non-rattlers)", 4.0, dem["mean_Z_nonrattler"], dem["mean_Z_ci95"],
                       dem["n_nonrattlers"],
                       verdict_interval(4.0, dem["mean_Z_nonrattler"], dem["mean_Z_ci95"])))
    return rows


# ----------------------------------------------------------------------------- assembly
def _dem_entry(e: Mapping, beta: bool) -> dict:
    keys = ("value", "ci95", "n", "paper", "status", "method", "lsq") + (("moments",) if beta else ())
    return {k: e.get(k) for k in keys}


def fit_parameters(dem_fits: Mapping, theories: Mapping, *, scene: str,
                   scene_parameters: Mapping, loadings: Mapping | None = None,
                   figure_loading: str | None = None, packings: Sequence[Mapping] = (),
                   timings: Mapping | None = None, versions: Mapping | None = None,
                   git_commit: str | None = None,
                   theory_commits: Mapping[str, str] | None = None) -> dict:
    """Assemble the ``fit_parameters.json`` mapping (schema in the module docstring).

    ``dem_fits``: the parsed ``dem_fits.json``; ``theories``: {loading: TransportResult};
    ``packings``: :func:`read_packing_attrs`; ``timings``: :func:`read_benchmarks`.
    """
    th = {name: theory_entry(r) for name, r in theories.items()}
    loads = list(theories)
    if figure_loading is None:
        figure_loading = "isotropic" if "isotropic" in loads else (loads[0] if loads else None)
    _, mean_z_ci = mean_z_interval(dem_fits["Z_count"])
    pf = dem_fits["pf_features"]
    dem = {
        "n_packings": int(dem_fits["n_packings"]), "seeds": list(dem_fits["seeds"]),
        "n_interior_grains": int(dem_fits["n_interior_grains"]),
        "n_rattlers": int(dem_fits["n_rattlers"]),
        "rattler_fraction": dem_fits.get("rattler_fraction"),
        "n_nonrattlers": int(dem_fits["n_nonrattlers"]),
        "n_contacts": int(pf["n_contacts"]),
        "Z_count": dict(dem_fits["Z_count"]), "Z_fraction": dict(dem_fits["Z_fraction"]),
        "mean_Z_nonrattler": dem_fits["mean_Z_nonrattler"], "mean_Z_ci95": mean_z_ci,
        "resampled": dem_fits.get("resampled"), "n_bootstrap": dem_fits.get("n_bootstrap"),
        "sigma": {k: _dem_entry(e, False) for k, e in dem_fits["sigma"].items()},
        "beta": {k: _dem_entry(e, True) for k, e in dem_fits["beta"].items()},
        "pf_features": {"p0": pf["p0"], "peak": pf["peak"], "tail_slope": pf["tail_slope"],
                        "p0_positive": bool(pf["p0_positive"]), "n_contacts": pf["n_contacts"]},
        "boundary_width": dem_fits.get("boundary_width"),
        "packings": [dict(p) for p in packings],
        "protocol": packings[0].get("protocol") if packings else None,
    }
    out = {
        "schema_version": SCHEMA_VERSION,
        "scene": scene,
        "scene_parameters": dict(scene_parameters),
        "loadings": dict(loadings or {}),
        "figure_loading": figure_loading,
        "dem": dem,
        "theory": th,
        "claims": claims(dem, th, figure_loading),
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


def render_markdown(fp: Mapping) -> str:
    """``report.md`` from the :func:`fit_parameters` mapping."""
    dem, th = fp["dem"], fp["theory"]
    L = [f"# Fit parameters: scene `{fp['scene']}`", "",
         "Metzger & Donahue, *Elegance of disordered granular packings: a validation of "
         "Edwards' hypothesis*, PRL 94, 148001 (2005): the paper's claims beside this run's "
         "values. Intervals are bootstrap 95% percentile intervals (resampling "
         f"{dem['resampled']}, {dem['n_bootstrap']} replicates) unless stated.", ""]
    bad = [c for c in fp["claims"] if c["agrees"] is False]
    L += ["## Summary", ""]
    if bad:
        L.append(f"**{len(bad)} of {len(fp['claims'])} checks disagree with the paper:**")
        L.append("")
        L += [f"- {c['claim']} ({c['source']}, {c['quantity']}): {c['verdict']}" for c in bad]
    else:
        L.append(f"All {len(fp['claims'])} checks agree with the paper (or cannot be judged).")
    if dem["resampled"] == "grains":
        L += ["", f"Note: with {dem['n_packings']} packings the bootstrap resamples grains, "
              "not packings; intervals ignore correlations within a packing and are too narrow."]
    L += ["", "## The paper's claims and this run", ""]
    L += _table(["claim", "source", "quantity", "paper", "this run", "95% interval", "n",
                 "verdict"],
                [[c["claim"], c["source"], c["quantity"], _fmt(c["paper"]), _fmt(c["value"]),
                  _fmt_ci(c["ci95"]), _fmt(c["n"]), c["verdict"]] for c in fp["claims"]])
    L += ["", "## DEM fits by population", "",
          "sigma of P_s(s) = cos(pi s/2) exp(-s^2/2 sigma^2) and beta of "
          "P_t(t) = t^(beta-1) exp(-beta t) (t in units of its mean within the population); "
          "maximum likelihood (mle) with least squares on the histogram (lsq) and, for beta, "
          "the moment estimator 1/Var(t/<t>).", ""]
    rows = []
    for k in dem["sigma"]:
        s, b = dem["sigma"][k], dem["beta"].get(k, {})
        rows.append([k, _fmt(s.get("n")), _fmt(s.get("value")), _fmt_ci(s.get("ci95")),
                     _fmt((s.get("lsq") or {}).get("value")), _fmt(s.get("paper")),
                     _fmt(b.get("value")), _fmt_ci(b.get("ci95")),
                     _fmt((b.get("lsq") or {}).get("value")),
                     _fmt((b.get("moments") or {}).get("value")), _fmt(b.get("paper")),
                     s.get("status")])
    L += _table(["Z", "n", "sigma mle", "95%", "sigma lsq", "paper", "beta mle", "95%",
                 "beta lsq", "beta moments", "paper", "status"], rows)
    pf = dem["pf_features"]
    L += ["", "P_f features (f/<f>, unique contacts of interior non-rattlers): "
          f"P_f(0) = {_fmt(pf['p0']['value'])} {_fmt_ci(pf['p0']['ci95'])}, peak at "
          f"{_fmt(pf['peak']['value'])} {_fmt_ci(pf['peak']['ci95'])}, tail slope "
          f"{_fmt(pf['tail_slope']['value'])} {_fmt_ci(pf['tail_slope']['ci95'])}.", ""]
    L += ["## Theory (transport equation, eqs. 2-4)", ""]
    rows = []
    for name, t in th.items():
        rows.append([name, _fmt(t["ratio_target"]), _fmt(t["ratio_achieved"]), t["mode"],
                     _fmt(t["n_fabrics"]), _fmt(t["n_loads"]),
                     "yes" if t["converged"] else "**NO**", _fmt(t["iterations"]),
                     ", ".join(f"{k} {_fmt(v)}" for k, v in t["sigma"].items()),
                     ", ".join(f"{k}{'*' if k == t['beta_paper_estimator'] else ''} {_fmt(v)}"
                               for k, v in t["beta"].items())])
    L += _table(["loading", "ratio target", "achieved", "mode", "fabrics", "loads per fabric",
                 "converged", "iterations", "sigma (estimator value)",
                 "beta (estimator value; * = compared with 5)"], rows)
    L += ["", "Fabric: " + "; ".join(f"{n}: {t['fabric_source']}" for n, t in th.items()), ""]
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
        keys = [k for k in ("seed", "n_grains", "pressure", "packing_fraction",
                            "max_force_ratio", "fire_steps", "newton_steps", "wall_seconds")]
        L += _table(keys, [[_fmt(p.get(k)) for k in keys] for p in dem["packings"]])
        L.append("")
    L += ["## Wall time per rule (benchmark files)", ""]
    tm = fp["timings"]
    L += _table(["rule", "jobs", "total s", "max s", "max RSS MB"],
                [[r, v["jobs"], f"{v['total_s']:.1f}", f"{v['max_s']:.1f}",
                  _fmt(v["max_rss_mb"])] for r, v in sorted(tm["rules"].items())])
    L += ["", f"Sum over jobs: {tm['total_s']:.1f} s (serial CPU-time equivalent; a parallel "
          "run's elapsed time is shorter). Figure rules appear only if their benchmark files "
          "existed when the report was written.", ""]
    pv = fp["provenance"]
    L += ["## Versions", "", f"- git commit (report): `{pv['git_commit']}`",
          f"- git commit (DEM fits): `{pv['dem_fits_git_commit']}`", ""]
    L += _table(["package", "version"], sorted(pv["versions"].items()))
    L.append("")
    return "\n".join(L)


def write_json(obj: Mapping, path: str | Path) -> None:
    """Write ``obj`` as JSON (no NaN allowed), creating the folder."""
    atomic.write_json(path, obj)
