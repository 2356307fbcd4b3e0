r"""``report.md`` from the report's model (:class:`edwards.report.model.Report`,
:func:`edwards.report.sections.build_report`): :func:`render` (the whole page),
:func:`render_markdown` (all but the sections by Z and of the FNE, which
:func:`edwards.report.byz.render` and :func:`edwards.report.fne.render` draw from their JSON
form) and its sections, one function each. A number that is not finite is printed "–"."""

from __future__ import annotations

import json
import numbers
from collections.abc import Mapping, Sequence

import numpy as np

from ..base.numbers import finite
from ..transport import modes as _modes
from . import model as M


def _missing(v) -> bool:
    """No number to print: None, or a real number that is not finite."""
    return v is None or (
        isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) and finite(v) is None
    )


def _fmt(v, digits: int = 4) -> str:
    if _missing(v):
        return "–"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, numbers.Integral):
        return str(int(v))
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
    from ..tables.order import PSI6_WARN, Z6_WARN

    keys = (
        "seed",
        "n_grains",
        "pressure",
        "packing_fraction",
        "max_force_ratio",
        "fire_steps",
        "newton_steps",
        "wall_seconds",
        "psi6_local",
        "z6_fraction",
    )
    L = _table(keys, [[_fmt(p.get(k)) for k in keys] for p in packings])
    L += [
        "",
        f"Crystallisation: psi6_local is the mean hexatic bond order |psi_6| of the "
        f"non-rattlers (about 0.64 for the paper's disordered packings, 1 on a triangular "
        f"lattice), z6_fraction the fraction of non-rattlers with Z = 6; a packing above "
        f"{PSI6_WARN} or {Z6_WARN} is flagged (edwards.tables.order).",
    ]
    warned = [(p.get("seed"), w) for p in packings for w in p.get("crystal_warnings") or []]
    L += [
        f"- **WARNING: packing seed {seed} looks crystallised: {w}.** Its statistics are "
        f"those of a lattice, not of a disordered packing."
        for seed, w in warned
    ]
    L.append("")
    return L


def _thresholds(v) -> str:
    """The thresholds a row's verdict (:class:`edwards.report.verdicts.Verdict`) used, with
    their source."""
    th = {k: x for k, x in (v.thresholds or {}).items() if not _missing(x)}
    parts = [
        f"{k.replace('_', ' ')} {_fmt_ci(x) if isinstance(x, (list, tuple)) else _fmt(x, 3)}"
        for k, x in th.items()
        if k != "scale"
    ]
    src = v.threshold_source or ""
    return ("; ".join(parts) + (f" ({src})" if src else "")) if parts else (src or "–")


def _claim_table(rows: Sequence[M.ClaimRow]) -> list[str]:
    out = _table(
        [
            "claim",
            "source",
            "population",
            "quantity",
            "paper",
            "this run",
            "95% interval",
            "estimators' range",
            "n",
            "verdict",
            "thresholds",
        ],
        [
            [
                r.claim,
                r.source,
                r.population or "–",
                r.quantity,
                _fmt(r.paper),
                _fmt(r.value),
                _fmt_ci(r.ci95),
                _fmt_ci(r.range),
                _fmt(r.n),
                (f"**{r.verdict.code}**" if r.counts else r.verdict.code)
                + ": "
                + r.verdict.text.split(" (", 1)[-1].rstrip(")"),
                _thresholds(r.verdict),
            ]
            for r in rows
        ],
    )
    return out


def _dem_table(dem: M.DemSection) -> list[str]:
    rows = []
    for k in dem.sigma:
        s, b = dem.sigma[k], dem.beta.get(k, {})
        se, be = s.get("estimators") or {}, b.get("estimators") or {}

        def v(e, name):
            x = e.get(name) or {}
            return (
                f"{_fmt(x.get('value'))} {_fmt_ci(x.get('ci95'))}"
                if x.get("value") is not None
                else "–"
            )

        rows.append(
            [
                k,
                _fmt(s.get("n")),
                v(se, "mle"),
                v(se, "sd"),
                _fmt((se.get("lsq") or {}).get("value")),
                _fmt(s.get("paper")),
                v(be, "mle"),
                ", ".join(
                    f"{e} {_fmt((be.get(e) or {}).get('value'))}"
                    for e in ("moments", "lsq", "lsq_log", "tail")
                ),
                _fmt(b.get("paper")),
                s.get("status"),
            ]
        )
    return _table(
        [
            "Z",
            "n",
            "sigma_form (mle) [95%]",
            "sigma_sd [95%]",
            "sigma lsq",
            "paper 1/Z",
            "beta mle [95%]",
            "beta, other estimators",
            "paper 2Z-4",
            "status",
        ],
        rows,
    )


def _theory_table(th: Mapping[str, Mapping[str, M.TheoryEntry]]) -> list[str]:
    rows = []
    for name, by_mode in th.items():
        for mode, t in by_mode.items():
            rows.append(
                [
                    name,
                    mode,
                    _fmt(t.ratio_target),
                    _fmt(t.ratio_achieved),
                    _fmt(t.n_fabrics),
                    _fmt(t.n_loads),
                    "yes" if t.converged else "**NO**",
                    _fmt(t.iterations),
                    ", ".join(f"{k} {_fmt(v)}" for k, v in t.sigma.items()),
                    ", ".join(
                        f"{k}{'*' if k == t.beta_paper_estimator else ''} {_fmt(v)}"
                        for k, v in t.beta.items()
                    ),
                    _fmt(t.pf_features.get("p0")),
                    _fmt(t.pf_features.get("tail_slope")),
                ]
            )
    return _table(
        [
            "loading",
            "mode",
            "ratio target",
            "achieved",
            "fabrics",
            "loads per fabric",
            "converged",
            "iterations",
            "sigma (estimator value)",
            "beta (estimator value; * = compared with 5)",
            "P_f(0)",
            "tail slope",
        ],
        rows,
    )


def _convergence_rows(name, mode, t: M.TheoryEntry) -> list[list[str]]:
    """Rows of the convergence measures of one solve (edwards.transport.solver.convergence)
    and of the angle test that chose its force table's columns (edwards.transport.angles)."""
    rows = []
    c = t.convergence
    if c:
        rows.append(
            [
                name,
                mode,
                "J (-> -1)",
                _fmt(c.get("J")),
                f"identity gap {_fmt(c.get('identity_gap'))}, scaling residual "
                f"{_fmt(c.get('scaling_residual'))}, mean force {_fmt(c.get('mean_force'))}",
            ]
        )
    a = t.angle_test
    if a:
        rows.append(
            [
                name,
                mode,
                "angle test of the DEM's P(f | angle)",
                a["verdict"],
                f"chi2 {_fmt(a['statistic'])} on {a['dof']} dof, p = {_fmt(a['p'])}",
            ]
        )
    return rows


def _refinement_md(th: Mapping[str, Mapping[str, M.TheoryEntry]]) -> list[str]:
    """The refinement check of every solve (edwards.transport.refinement)."""
    rows = []
    for name, by_mode in th.items():
        for mode, t in by_mode.items():
            ref = t.refinement
            if not ref:
                continue
            for q in ref["quantities"]:
                ch = ", ".join(
                    f"{k} {_pct(s['relative_change'].get(q))}"
                    + _threshold_phrase(s, q, ref["tolerance"])
                    for k, s in ref["settings"].items()
                )
                rows.append([name, mode, q, _fmt(ref["base"].get(q)), ch])
            rows.append([name, mode, "largest change", "–", _worst_phrase(ref)])
            rows += _convergence_rows(name, mode, t)
    if not rows:
        return []
    first = next(t.refinement for b in th.values() for t in b.values() if t.refinement)
    return [
        "",
        "Refinement check of the numerical choices (edwards.transport.refinement): "
        "each solve repeated with "
        + "; ".join(f"`{k}` = {s['description']}" for k, s in first["settings"].items())
        + _warm_phrase(first)
        + ". A solve passes when sigma and beta move by less than "
        f"{first['tolerance']:.0%} under every refinement that keeps the samples, and under "
        "one that redraws them by less than the larger of that and "
        f"{first.get('mc_z', 3):g} combined Monte Carlo errors of the base and the variant "
        f"(a delete-a-group jackknife over {first.get('mc_groups', 8)} groups of load "
        "samples; printed in brackets beside the change where it is the larger).",
        "",
    ] + _table(["loading", "mode", "quantity", "value", "relative change per refinement"], rows)


def _threshold_phrase(setting: Mapping, q: str, tolerance: float) -> str:
    """`` (threshold x%)`` where a refinement's threshold for ``q`` exceeds the tolerance."""
    t = (setting.get("threshold") or {}).get(q)
    return "" if t is None or t <= tolerance else f" (threshold {t:.2%})"


def _worst_phrase(ref: Mapping) -> str:
    """The largest change and the worst quantity against its threshold, and the verdict."""
    verdict = "passes" if ref["passes"] else "**FAILS**"
    w = ref.get("worst")
    if w is None:
        return f"{_pct(ref['max_relative_change'])}: {verdict} the {ref['tolerance']:.0%} check"
    r = w["relative_change"]
    return (
        f"{_pct(ref['max_relative_change'])}; worst against its threshold: "
        f"{w['setting']} {w['quantity']} {'–' if r is None else f'{abs(r):.3%}'} against "
        f"{w['threshold']:.3%}: {verdict}"
    )


def _warm_phrase(ref: Mapping) -> str:
    """How the refinement variants started, as a phrase of the table's text."""
    if ref.get("warm_start"):
        return (
            " (each refined solve warm-started from the base's converged P, re-binned "
            "onto its force grid: the same fixed point)"
        )
    return ""


def _pct(v) -> str:
    return "–" if _missing(v) else f"{v:+.2%}"


def _beyond_table(rows: Sequence[Mapping]) -> list[str]:
    modes = sorted({m for r in rows for m in r["theory"]})
    body = []
    for r in rows:
        d = r["dem"] or {}
        body.append(
            [
                r["quantity"],
                r["estimator"],
                f"{_fmt(d.get('value'))} {_fmt_ci(d.get('ci95'))}",
                *[f"{_fmt(r['theory'].get(m))} ({r['verdicts'].get(m, '–')})" for m in modes],
                r["verdicts"].get("paper 5", "–"),
            ]
        )
    return _table(
        ["quantity", "estimator", "DEM [95%]", *[f"theory {m}" for m in modes], "against 5"], body
    )


def mode_name(mode: str) -> str:
    """A mode's text: its label in the registry (:mod:`edwards.transport.modes`), else its
    name."""
    m = _modes.MODES.get(mode)
    return m.label if m else mode


def _claims_md(fp: M.Report) -> list[str]:
    """The claim table and the paper's sentences."""
    L: list[str] = []
    L += [
        "## The paper's claims and this run",
        "",
        "Verdicts (edwards.report.verdicts; every rule and threshold in docs/verdicts.md; "
        "every threshold is printed beside its verdict). **Fit claims** (sigma read as the "
        "parameter of the paper's form, beta per population, the theory's sigma = 1/4 and "
        "beta = 5): the excess E = L1(data, paper's form) − L1(data, best form) with its 95% "
        "bootstrap interval over packings, the family's misfit (the best form's L1 to the "
        "data) against the upper noise, and the separation of the two forms against half "
        "the neighbour scale; **agrees** = E's interval contains 0, the family fits within "
        "noise and E's interval stays below half the neighbour scale; **close** = not so, "
        "but the separation's interval lies within half the neighbour scale; "
        "**disagrees** = beyond. The theory is judged under the same rule, its exact "
        "distances with the interval offsets of the DEM population it is compared with. "
        "**Noise floor**: the mean over every split of the packings into halves of the L1 "
        "between the halves, corrected to the full sample (× 1/2 for equal halves); the "
        "upper noise is its 97.5% point. **Numbers** (sigma read as the standard deviation "
        "of s, <beta>, <Z>): **agrees** inside the 95% interval, **close** within half the "
        "gap to the neighbouring Z population's value, **disagrees** beyond. **Shapes**: L1 "
        "of the theory to the DEM against the DEM's upper noise and half the distance between "
        "the DEM's Z = 4 population and its neighbour, on the theory's bins. **P_f(0) and the "
        "tail**: the DEM's signs by their intervals and its tail's form (curvature of "
        "ln P_f), the theory's values against the DEM's interval on the theory's bins (like "
        "for like). One headline estimator per quantity (below); the others are shown in "
        "the estimators' range and never widen a verdict. Rows in bold count for the "
        "summary; rows of other theory modes are shown but do not count.",
        "",
    ]
    L += _claim_table(fp.claims)
    L += _headline_md((fp.verdicts or {}).get("headline") or {})
    L += ["", "The sentences of the paper tested:", ""]
    seen = []
    for r in fp.claims:
        if r.claim_id not in seen:
            seen.append(r.claim_id)
            L.append(f'- *{r.claim}*: "{r.sentence}"')
    return L


def _headline_md(hl: Mapping) -> list[str]:
    """The declared headline estimators beside the measured robustness of every estimator."""
    if not hl:
        return []
    L = [
        "",
        "Headline estimators (edwards.stats.headline): declared once, re-measured here. "
        "Bootstrap spread = median over the significant Z of the 95% interval's relative half "
        "width; inversions = pairs of fitted Z populations out of monotone order; refinement = "
        "the largest relative change of the paper mode's theory value under the refinement "
        "check (– where not recorded). Rule: among the estimators monotone in Z, those "
        "measured stable under refinement first, then the smallest spread.",
        "",
    ]
    rows = []
    for q, h in hl.items():
        for e, r in h["robustness"].items():
            tag = " (headline)" if e == h["declared"] else ""
            rows.append(
                [
                    q,
                    e + tag,
                    _pct_abs(r.get("spread")),
                    _fmt(r.get("inversions")),
                    ", ".join(_fmt(v) for v in r.get("values") or []),
                    _pct_abs(r.get("refinement")),
                ]
            )
        same = h["most_robust"] == h["declared"]
        rows.append(
            [
                q,
                "most robust by the rule",
                h["most_robust"] or "–",
                "–",
                "the declared headline" if same else f"**not the declared {h['declared']}**",
                "–",
            ]
        )
    return L + _table(
        [
            "quantity",
            "estimator",
            "bootstrap spread",
            "inversions in Z",
            "DEM values by Z (every fitted Z)",
            "refinement",
        ],
        rows,
    )


def _pct_abs(v) -> str:
    return "–" if _missing(v) else f"{v:.2%}"


def _dem_md(fp: M.Report) -> list[str]:
    """The DEM fits by population and the P_f features."""
    dem = fp.dem
    L: list[str] = []
    L += [
        "",
        "## DEM fits by population",
        "",
        "sigma_form: the Gaussian parameter of P_s(s) = cos(pi s/2) exp(-s^2/2 sigma^2) "
        "(maximum likelihood); sigma_sd: the standard deviation of s (the paper calls sigma "
        '"the standard deviation"); beta of P_t(t) = t^(beta-1) exp(-beta t) (t in units of '
        "its mean within the population) by every estimator of `edwards.stats.fits`: maximum "
        "likelihood, moments 1/Var, least squares on P_t and on log P_t, and the tail "
        "t in [1.5, 3.5].",
        "",
    ]
    L += _dem_table(dem)
    pf = dem.pf_features
    L += [
        "",
        "P_f features (f/<f>, unique contacts of interior non-rattlers): "
        f"P_f(0) = {_fmt(pf['p0']['value'])} {_fmt_ci(pf['p0']['ci95'])}, peak at "
        f"{_fmt(pf['peak']['value'])} {_fmt_ci(pf['peak']['ci95'])}, tail slope "
        f"{_fmt(pf['tail_slope']['value'])} {_fmt_ci(pf['tail_slope']['ci95'])}.",
        "",
    ]
    return L


def _theory_md(fp: M.Report) -> list[str]:
    """The theory per loading and mode, and the beyond-the-paper comparisons."""
    th = fp.theory
    L: list[str] = []
    L += [
        "## Theory (transport equation, eqs. 2-4)",
        "",
        "Modes: "
        + "; ".join(f"`{m}`: {mode_name(m)}" for m in sorted({m for b in th.values() for m in b}))
        + ". "
        "P_f(0) and the tail slope, for the theory and the DEM alike (edwards.stats.fits."
        "density_features): the intercept of a least-squares quadratic through the density "
        "below f/<f> = 0.4 and the maximum-likelihood slope of an exponential tail beyond "
        "f/<f> = 1.5.",
        "",
    ]
    L += _theory_table(th)
    L += _refinement_md(th)
    L += [
        "",
        "Fabric: "
        + "; ".join(f"{n} ({m}): {t.fabric_source}" for n, b in th.items() for m, t in b.items()),
        "",
    ]
    L += [
        "## Beyond the paper",
        "",
        "Comparisons the paper does not make. The theory assumes Z = 4 and its fabric is "
        "that of the DEM's Z = 4 grains, so the like-for-like test of the theory is the DEM's "
        "Z = 4 population with the same estimator; the verdicts judge the theory's value "
        "against the DEM's interval. The paper's beta = 5 is the theory's value: the DEM's "
        "P_t of all grains is compared with it here only.",
        "",
    ]
    L += _beyond_table(fp.beyond_paper)
    L.append("")
    return L


def _provenance_md(fp: M.Report) -> list[str]:
    """Sample sizes, scene parameters, protocol, packings, timings, versions."""
    dem = fp.dem
    L: list[str] = []
    L += ["## Sample sizes", ""]
    L += _table(
        ["quantity", "value"],
        [
            ["packings (seeds)", f"{dem.n_packings} ({', '.join(map(str, dem.seeds))})"],
            ["interior grains", dem.n_interior_grains],
            ["rattlers among them", f"{dem.n_rattlers} ({_fmt(dem.rattler_fraction, 3)})"],
            ["interior non-rattlers", dem.n_nonrattlers],
            ["unique contacts in P_f", dem.n_contacts],
            [
                "Z populations (count, fraction)",
                "; ".join(
                    f"Z = {z}: {dem.Z_count[z]} ({dem.Z_fraction[z]:.3f})"
                    for z in sorted(dem.Z_count, key=int)
                ),
            ],
            ["mean Z (non-rattlers)", f"{_fmt(dem.mean_Z_nonrattler)} {_fmt_ci(dem.mean_Z_ci95)}"],
        ],
    )
    L += [
        "",
        "## Scene parameters",
        "",
        "```json",
        json.dumps(M.to_json(fp.scene_parameters), indent=1, sort_keys=True),
        "```",
        "",
        "Loadings: " + json.dumps(M.to_json(fp.loadings), sort_keys=True),
        "",
    ]
    L += [
        "## Protocol",
        "",
        f"- DEM: {dem.protocol or 'unknown'}.",
        f"- Boundary layer: grains with centres within {_fmt(dem.boundary_width)} mean "
        "diameters of a wall are discarded (as in the paper).",
        "- Populations: interior non-rattlers; P_f and P_fx (f_x/⟨f⟩) from each force-bearing "
        "contact once.",
        f"- Figures compare the DEM with the theory for the `{fp.figure_loading}` loading.",
        "",
    ]
    if dem.packings:
        L += _packing_lines(dem.packings)
    L += ["## Wall time per rule (benchmark files)", ""]
    tm = fp.timings
    L += _table(
        ["rule", "jobs", "total s", "max s", "max RSS MB"],
        [
            [r, v["jobs"], f"{v['total_s']:.1f}", f"{v['max_s']:.1f}", _fmt(v["max_rss_mb"])]
            for r, v in sorted(tm["rules"].items())
        ],
    )
    L += [
        "",
        f"Sum over jobs: {tm['total_s']:.1f} s (serial CPU-time equivalent; a parallel "
        "run's elapsed time is shorter). The jobs are exactly the report's upstream jobs "
        "(pack, grains, merge, dem_fits, theory), each read from the benchmark folder of "
        "the scene that ran it.",
        "",
    ]
    pv = fp.provenance
    L += [
        "## Versions",
        "",
        f"- git commit (report): `{pv['git_commit']}`",
        f"- git commit (DEM fits): `{pv['dem_fits_git_commit']}`",
        "",
    ]
    L += _table(["package", "version"], sorted(pv["versions"].items()))
    L.append("")
    return L


#: Below this many interior grains (all packings) the report and its summary open with
#: :func:`small_sample_banner`: the paper's scene has about 10^5.
SMALL_SAMPLE_GRAINS = 5000


def small_sample_banner(dem: M.DemSection) -> list[str]:
    """The banner of a scene of few small packings (fewer than :data:`SMALL_SAMPLE_GRAINS`
    interior grains, e.g. the smoke scene): its verdicts are not evidence."""
    n = int(dem.n_interior_grains or 0)
    if n >= SMALL_SAMPLE_GRAINS:
        return []
    sizes = sorted({int(p["n_grains"]) for p in dem.packings or []})
    each = f" of {', '.join(map(str, sizes))} grains" if sizes else ""
    return [
        f"> **Few small packings: verdicts are not evidence.** This scene has "
        f"{dem.n_packings} packing(s){each}, {n} interior grains (fewer than "
        f"{SMALL_SAMPLE_GRAINS}): its intervals and noise floors are wide enough to agree "
        f"with almost anything, so the verdicts below only show that the study runs. The "
        f"paper's sizes are the scene `paper`.",
        "",
    ]


def _model(fp) -> M.Report:
    return fp if isinstance(fp, M.Report) else M.Report.from_json(fp)


def render(fp: M.Report) -> str:
    """The whole ``report.md`` of the model: :func:`render_markdown`, then the sections "The
    theory by coordination number" (:func:`edwards.report.byz.render`) and "Which part of
    Edwards' construction fails" (:func:`edwards.report.fne.render`), each drawn from its JSON
    form (nothing when the scene has no such section)."""
    from . import byz, fne

    fp = _model(fp)
    return (
        render_markdown(fp)
        + "\n"
        + "\n".join(byz.render(M.to_json(fp.theory_by_z) or {}))
        + "\n"
        + "\n".join(fne.render(M.to_json(fp.fne) or {}))
    )


def render_markdown(fp: M.Report) -> str:
    """``report.md`` without the sections by Z and of the FNE, from the model (opening with
    :func:`small_sample_banner` for a scene of few small packings). ``fp``: the model, or its
    JSON mapping (:meth:`edwards.report.model.Report.from_json`)."""
    fp = _model(fp)
    dem, th = fp.dem, fp.theory
    L = [
        f"# Fit parameters: scene `{fp.scene}`",
        "",
        "Metzger & Donahue, *Elegance of disordered granular packings: a validation of "
        "Edwards' hypothesis*, PRL 94, 148001 (2005): the paper's claims beside this run's "
        "values. Intervals are bootstrap 95% percentile intervals (resampling "
        f'{dem.resampled}, {dem.n_bootstrap} replicates) unless stated. "the theory" '
        f"of the paper is the separable solution of eq. (4): here mode `{fp.paper_mode}`, "
        f"{mode_name(fp.paper_mode)}; every theory number names its mode.",
        "",
    ]
    L += ["## Summary", "", *small_sample_banner(dem), fp.summary, ""]
    bad = [f"{n} ({m})" for n, b in th.items() for m, t in b.items() if not t.converged]
    if bad:
        L += [
            f"**Warning: the theory solve NOT CONVERGED for {', '.join(bad)}**; its numbers "
            "are shown but are not a solution of the transport equation.",
            "",
        ]
    unref = [
        f"{n} ({m}: {_pct(t.refinement['max_relative_change'])})"
        for n, b in th.items()
        for m, t in b.items()
        if t.refinement and not t.refinement["passes"]
    ]
    if unref:
        L += [
            "**Refinement check failed** (sigma or beta moves by 1% or more when a numerical "
            'choice is refined; table under "Theory") for ' + ", ".join(unref) + ".",
            "",
        ]
    if fp.sensitivity:
        L += [
            f"Fabric and closure sensitivity (`results/{fp.scene}/sensitivity/"
            f"sensitivity.md`): {fp.sensitivity}",
            "",
        ]
    if dem.resampled == "grains":
        L += [
            f"Note: with {dem.n_packings} packings the bootstrap resamples grains, "
            "not packings; intervals ignore correlations within a packing and are too narrow.",
            "",
        ]
    if fp.anisotropy:
        L += _anisotropy_md(fp.anisotropy)
    L += _claims_md(fp) + _dem_md(fp) + _theory_md(fp) + _provenance_md(fp)
    return "\n".join(L)


def _anisotropy_md(a: M.AnisotropySection) -> list[str]:
    """Section "Away from isotropy" (:func:`edwards.report.sections.anisotropy_section`)."""
    from .claims import CLAIMS

    modes = list(a.theory)
    L = [
        "## Away from isotropy",
        "",
        f"The figures' loading `{a.loading}` is anisotropic (theory target <w_x>/<w_y> = "
        + ", ".join(f"{_fmt(t['ratio_target'])} ({m})" for m, t in a.theory.items())
        + f"; packings' target sigma_xx/sigma_yy = {_fmt(a.stress['target'])}). The "
        "paper's claims that assume isotropy are shown in the claim table as *not "
        "applicable*: " + "; ".join(CLAIMS[c][0] for c in a.not_applicable) + ". In their "
        "place, DEM against the theory solved at this loading, like for like (the ratio "
        "check below says whether the loading is the DEM's own). The "
        "theory's fabric is that of the DEM's Z = 4 grains, so it is judged against the DEM's "
        '"all" and "Z = 4" populations, every threshold from the data and printed beside '
        "the verdict: *agrees* = the theory's value inside the DEM's 95% interval, *close* = "
        "within half the gap between the DEM's values of the quantity at Z = 4 and at its "
        "nearest significant neighbouring Z, *disagrees* = neither. The primary estimator of "
        "beta is maximum likelihood; the lsq_log rows are shown and not counted. Theory: "
        "mean of s from its P_s, the rest from its weighted states.",
        "",
        a.summary,
        "",
    ]

    def thr(r):
        t = r.get("thresholds") or {}
        if not t:
            return "–"
        close = (
            "no scale"
            if t.get("half_scale") is None
            else f"±{_fmt(t['half_scale'], 3)} (half the {r.get('scale_source')})"
        )
        return f"agrees: DEM 95% {_fmt_ci(t.get('ci95'))}; close: {close}"

    body = [
        [
            r["quantity"] + ("" if r.get("primary", True) else " (shown, not counted)"),
            r["population"],
            f"{_fmt(r['dem']['value'])} {_fmt_ci(r['dem']['ci95'])}",
            _fmt(r["dem"]["n"]),
            *[
                (f"{_fmt(r['theory'][m])} ({r['verdicts'][m]})" if m in r["theory"] else "DEM only")
                for m in modes
            ],
            thr(r),
        ]
        for r in a.moments
    ]
    L += _table(
        ["quantity", "population", "DEM [95%]", "n", *[f"theory {m}" for m in modes], "thresholds"],
        body,
    )
    L += [
        "",
        "Shape distances (L1 between the theory's and the DEM's densities, on the "
        "theory's bins): *agrees* = the L1 not above the DEM's upper noise (the noise floor: "
        "the mean over the splits of the packings into halves, corrected to the full "
        "sample), *close* = L1 within half the distance "
        "between the DEM's Z = 4 population and its nearest significant neighbouring Z "
        "population (same bins), *disagrees* = neither.",
        "",
    ]
    L += _table(
        [
            "density",
            "mode",
            "L1 [95%]",
            "noise floor",
            "half neighbour distance",
            "neighbour",
            "verdict",
        ],
        [
            [
                r["name"],
                r["mode"],
                f"{_fmt(r['l1'])} {_fmt_ci(r['ci95'])}",
                _fmt(r["noise_floor"], 3),
                _fmt((r.get("thresholds") or {}).get("half_scale"), 3),
                "–" if r.get("neighbour") is None else f"Z = 4 vs Z = {r['neighbour']}",
                r["verdict"],
            ]
            for r in a.shapes
        ],
    )
    r = a.ratio
    L += [
        "",
        f"Loading ratio: the DEM's <w_x>/<w_y> (interior non-rattlers, all Z) = "
        f"{_fmt(r['dem']['value'])} {_fmt_ci(r['dem']['ci95'])} (n = {r['dem']['n']}); the "
        f"check passes when the theory's achieved ratio is within {r['tolerance']:.0%} of it "
        f"(threshold {r.get('threshold_source') or 'fixed'}).",
        "",
    ]
    rec = {m: t.get("recorded") or {} for m, t in a.theory.items()}
    L += _table(
        [
            "mode",
            "target",
            "target from",
            "achieved",
            "achieved / DEM - 1",
            f"check (threshold ±{r['tolerance']:.0%})",
        ],
        [
            [
                m,
                _fmt(c["target"]),
                rec[m].get("ratio_source", "–"),
                _fmt(c["achieved"]),
                "–" if c["relative_difference"] is None else f"{c['relative_difference']:+.3%}",
                {True: "passes", False: "**FAILS**", None: "–"}[c["passes"]],
            ]
            for m, c in r["theory"].items()
        ],
    )
    st = a.stress
    L.append("")
    if st["recorded"]:
        L += [
            f"Packings' stress (virial, walls included): sigma_xx/sigma_yy = "
            f"{_fmt(st['mean_ratio'])} on average against the target "
            f"{_fmt(st['target'])} (largest relative deviation "
            f"{_fmt(st['max_relative_deviation'], 2)}).",
            "",
        ]
        L += _table(
            ["seed", "sigma_xx", "sigma_yy", "sigma_xy", "sigma_xx/sigma_yy"],
            [
                [
                    p["seed"],
                    _fmt(p["sigma_xx"]),
                    _fmt(p["sigma_yy"]),
                    _fmt(p["sigma_xy"]),
                    _fmt(p["ratio"], 6),
                ]
                for p in st["packings"]
            ],
        )
    else:
        L.append("Packings' stress: not recorded in (every one of) the packing files.")
    L.append("")
    return L
