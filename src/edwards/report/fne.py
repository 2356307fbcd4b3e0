r"""The report's section "Which part of Edwards' construction fails": the force network ensemble
(Edwards' flat measure on the packings' own contact networks, no single-grain closure;
:mod:`edwards.fne`) beside the theory by coordination number (the flat measure *inside* the
single-grain closure, :mod:`edwards.report.byz`) and the DEM.

Per population Z and quantity (sd(s), the form's :math:`\sigma`, :math:`\beta` by the
headline estimator (maximum likelihood, :data:`edwards.stats.headline.HEADLINE`) and by least
squares on ln P_t and moments, from the by-Z section's rows): the DEM with its bootstrap 95%
interval, the FNE's mean over its members with its Monte Carlo error and the
members' spread, every mode of the by-Z section, and the paper's 1/Z or 2Z - 4; P_f(0) beside
them. The answer (:func:`answer`) counts, for :math:`\beta` and sd(s), the populations where
the FNE and :data:`edwards.report.byz.PRIMARY_MODE` lie inside the DEM's interval (widened for
the FNE by :func:`fne_widening`: the larger of twice its Monte Carlo error and half the range of
its chains' means), and states the polytope's thinness: what this pressure can
tell (the network's constraints against the closure) and cannot (the flat measure against other
measures on so thin a polytope).
"""

from __future__ import annotations

from collections.abc import Mapping

from ..stats.headline import headline
from .byz import PRIMARY_MODE, _cell as byz_cell, fixed_by_fabric

#: by-Z quantity key -> the FNE summary's quantity key (``beta``: the headline estimator, as in
#: the by-Z section and the claims).
FNE_KEYS = {
    "sd_s": "sd_s",
    "sigma": "sigma",
    "beta": f"beta_{headline('beta')}",
    "beta_lsq_log": "beta_lsq_log",
    "beta_moments": "beta_moments",
}


def _fne_cell(summary: Mapping, key: str, z) -> dict | None:
    n = summary["numbers"].get(f"{FNE_KEYS[key]}_{z}")
    if n is None:
        return None
    return {
        "value": n["mean"],
        "mc_error": n.get("mc_error"),
        "member_sd": n.get("sd"),
        "rhat": n.get("rhat"),
        "ess": n.get("ess"),
        "tau_int": n.get("tau_int"),
        "by_chain": n.get("by_chain"),
    }


def fne_widening(f: Mapping | None) -> float:
    """How far the FNE may sit outside the DEM's interval and count as inside: the larger of
    twice its Monte Carlo error and half the range of its chains' means (chains that have not
    met, R-hat > 1.1, leave the mean uncertain by at least their disagreement)."""
    if not f:
        return 0.0
    bc = [v for v in (f.get("by_chain") or []) if v is not None]
    half_range = 0.5 * (max(bc) - min(bc)) if len(bc) >= 2 else 0.0
    return max(2.0 * float(f.get("mc_error") or 0.0), half_range)


def _inside(dem: Mapping, fne: Mapping | None, value, widen: float = 0.0):
    ci = dem.get("ci95")
    if value is None or not ci or ci[0] is None:
        return None
    return bool(ci[0] - widen <= value <= ci[1] + widen)


def section(summary: Mapping | None, by_z: Mapping | None, dem_pf: Mapping | None = None) -> dict:
    """The section as a JSON-able dict (empty without an FNE summary): ``rows`` (per by-Z row:
    DEM, FNE, each theory mode, paper, and whether FNE and the primary mode lie inside the
    DEM's interval), ``pf0``, ``freedom``, ``convergence`` (per packing), ``starts``
    (:func:`starts`), ``answer``."""
    if not summary:
        return {}
    rows = []
    for r in (by_z or {}).get("rows", ()):
        f = _fne_cell(summary, r["quantity"], r["z"])
        widen = fne_widening(f)
        prim = r["theory"].get(PRIMARY_MODE, {}).get("value")
        rows.append(
            {
                **r,
                "fne": f,
                "fne_inside": _inside(r["dem"], f, f and f["value"], widen),
                "primary_inside": _inside(r["dem"], None, prim),
            }
        )
    pf = summary["numbers"].get("pf_p0")
    out = {
        "rows": rows,
        "modes": list((by_z or {}).get("modes", {})),
        "pf0": {"fne": pf, "dem": dict(dem_pf or {})},
        "freedom": summary["freedom"],
        "settings": summary["settings"],
        "n_members": summary["n_members"],
        "convergence": [
            {
                "seed": p["seed"],
                "network": p["network"],
                "seconds": p["seconds"],
                "max_rhat": max((c["rhat"] for c in p["convergence"].values()), default=1.0),
                "max_tau": max((c["tau_int"] for c in p["convergence"].values()), default=1.0),
                "min_ess": min((c["ess"] for c in p["convergence"].values()), default=None),
            }
            for p in summary["packings"]
        ],
    }
    out["starts"] = starts(rows, summary.get("chain_starts") or [])
    out["answer"] = answer(out)
    return out


def starts(rows, names) -> dict:
    """Does the answer depend on where the chains started? Per chain c (``names[c]``: its
    start in every packing) the counts of :func:`answer` from that chain's members alone
    (``beta``, ``sd_s``: [inside the DEM's interval, populations]); and per quantity the
    largest spread of the chains' means over the populations against the DEM's 95% half-width
    there (``spread``: {quantity: {``z``, ``spread``, ``fraction_of_dem_halfwidth``}})."""
    per, spread = [], {}
    for c, name in enumerate(names):
        counts = {}
        for q in ("beta", "sd_s"):
            ok = n = 0
            for r in rows:
                bc = (r["fne"] or {}).get("by_chain") or []
                if r["quantity"] != q or fixed_by_fabric(q, r["z"]) or c >= len(bc):
                    continue
                inside = _inside(r["dem"], None, bc[c], fne_widening(r["fne"]))
                if inside is not None:
                    ok, n = ok + inside, n + 1
            counts[q] = [int(ok), int(n)]
        per.append({"chain": c, "start": str(name), **counts})
    for q in ("beta", "sd_s"):
        best = None
        for r in rows:
            bc = (r["fne"] or {}).get("by_chain") or []
            ci = r["dem"].get("ci95")
            if (
                r["quantity"] != q
                or fixed_by_fabric(q, r["z"])
                or len(bc) < 2
                or not ci
                or ci[0] is None
            ):
                continue
            sp, half = max(bc) - min(bc), 0.5 * (ci[1] - ci[0])
            frac = sp / half if half > 0 else None
            if best is None or (frac or 0) > (best["fraction_of_dem_halfwidth"] or 0):
                best = {"z": r["z"], "spread": sp, "fraction_of_dem_halfwidth": frac}
        if best:
            spread[q] = best
    return {"chains": per, "spread": spread}


def _starts_sentence(st: Mapping) -> str:
    """The start-dependence sentence of the section (empty without chains)."""
    if not st or not st.get("chains"):
        return ""
    ch = st["chains"]
    same = all(c["beta"] == ch[0]["beta"] and c["sd_s"] == ch[0]["sd_s"] for c in ch)
    sp = "; ".join(
        f"{'beta' if q == 'beta' else 'sd(s)'} by at most {d['spread']:.3g} (Z = {d['z']}, "
        + (
            "n/a"
            if d["fraction_of_dem_halfwidth"] is None
            else f"{100 * d['fraction_of_dem_halfwidth']:.0f}%"
        )
        + " of the DEM's 95% half-width)"
        for q, d in st["spread"].items()
    )
    counts = ", ".join(
        f"{c['start']} (chain {c['chain']}): beta {c['beta'][0]} of "
        f"{c['beta'][1]}, sd(s) {c['sd_s'][0]} of {c['sd_s'][1]}"
        for c in ch
    )
    return (
        f"Each chain's members alone, by where the chain started in every packing: {counts} "
        f"inside the DEM's interval. The chains' means differ by {sp}: "
        + (
            "every start gives the answer above."
            if same
            else "the answer depends on where the chains started: the chains have not "
            "forgotten their starts at this precision."
        )
    )


def _counts(sec, quantity, which):
    # s at Z = 3 is fixed by the fabric (every measure gives it): shown, not counted
    rows = [
        r
        for r in sec["rows"]
        if r["quantity"] == quantity
        and r[which] is not None
        and not fixed_by_fabric(quantity, r["z"])
    ]
    return sum(r[which] for r in rows), len(rows)


def _verdict(fne_ok, fne_n, prim_ok, prim_n) -> str:
    if fne_n == 0:
        return "cannot be judged (no population has both numbers)"
    if fne_ok == fne_n and prim_ok < prim_n:
        return (
            "what fails is the single-grain closure (grains independent, one shared "
            "P_fθ), not Edwards' flat measure"
        )
    if fne_ok < fne_n and prim_ok < prim_n:
        return (
            "the flat measure fails on the packings' own networks too, not only inside the closure"
        )
    if fne_ok < fne_n:
        return (
            "the flat measure on the networks misses the DEM where the closure happens to reach it"
        )
    return "neither fails at this precision"


def answer(sec: Mapping) -> str:
    """The section's sentence (module docstring)."""
    fmt = lambda v: "n/a" if v is None else f"{v:.2f}"  # noqa: E731
    b = [r for r in sec["rows"] if r["quantity"] == "beta"]
    fb, nb = _counts(sec, "beta", "fne_inside")
    pb, npb = _counts(sec, "beta", "primary_inside")
    fs, ns = _counts(sec, "sd_s", "fne_inside")
    ps_, nps = _counts(sec, "sd_s", "primary_inside")
    fr = sec["freedom"]
    kn = [c["network"]["k"] / c["network"]["n_nonrattlers"] for c in sec["convergence"]]
    return (
        f"On the packings' own contact networks Edwards' flat measure (the force network "
        f"ensemble) gives beta = {', '.join(fmt((r['fne'] or {}).get('value')) for r in b)} "
        f"for Z = {', '.join(str(r['z']) for r in b)} ({headline('beta')}, the headline "
        f"estimator; DEM "
        f"{', '.join(fmt(r['dem']['value']) for r in b)}; inside the closure, {PRIMARY_MODE}, "
        f"{', '.join(fmt(r['theory'].get(PRIMARY_MODE, {}).get('value')) for r in b)}; the "
        f"paper's 2Z - 4): the FNE lies inside the DEM's 95% interval for {fb} of {nb} "
        f"populations in beta and {fs} of {ns} in sd(s) (Z = 3 not counted: fixed by the "
        f"fabric), {PRIMARY_MODE} for {pb} of {npb} and "
        f"{ps_} of {nps}, so {_verdict(fb + fs, nb + ns, pb + ps_, npb + nps)}. At this "
        f"pressure the network leaves the forces little room (k/N = "
        f"{min(kn):.3f}-{max(kn):.3f} free directions per grain; a contact force moves by "
        f"{100 * fr['contact_sd_over_mean']:.1f}% of its mean over the ensemble, a grain's "
        f"load t by {100 * fr['grain_sd_t_over_mean_t']:.1f}% of ⟨t⟩): the comparison is a "
        f"sharp test of the network's constraints against the single-grain closure, and only "
        f"a weak one of the flat measure against other measures on the same polytope, which "
        f"would give nearly the same loads."
    )


def _cell(d: Mapping | None, err_key: str | None = None) -> str:
    """:func:`edwards.report.byz._cell`; an FNE cell (``err_key``) with its Monte Carlo
    error and the members' spread."""
    if d and d.get("value") is not None and err_key and d.get(err_key) is not None:
        return f"{d['value']:.3f} ± {d[err_key]:.3f} (members ± {d.get('member_sd') or 0:.3f})"
    return byz_cell(d)


def step_unit(settings) -> str:
    """What one step of a chain is, in words: ``trajectories`` of the billiard walk (the
    summary's ``move``), ``sweeps`` of coordinate hit-and-run (also a summary written before
    the move was recorded)."""
    return "trajectories" if (settings or {}).get("move") == "billiard" else "sweeps"


def render(sec: Mapping) -> list[str]:
    """Markdown lines of the section (empty without the FNE)."""
    if not sec:
        return []
    modes = sec["modes"]
    st = sec["settings"]
    unit = step_unit(st)
    L = [
        "## Which part of Edwards' construction fails",
        "",
        "The force network ensemble (FNE, edwards.fne): every non-negative set of normal "
        "contact forces on each packing's own contact network that balances every non-rattler "
        "and puts the DEM's total force on each wall, equally likely (no single-grain "
        "closure); the per-grain loads of its members measured exactly as the tables measure "
        "the DEM's. The theory by Z (`*_by_z`) is the flat measure inside the single-grain "
        f"closure. FNE: mean over {sec['n_members']} members (each pooled over the packings "
        f"like the DEM; {st['n_chains']} chains x {st['n_sweeps']} {unit} per packing, the "
        f"first {100 * st['burn_in']:.0f}% discarded, a member every {st['thin']} {unit}) ± "
        "its Monte Carlo error (members ± their spread).",
        "",
        f"**Answer.** {sec['answer']}",
        "",
        "| quantity | Z | DEM [95%] | FNE | " + " | ".join(modes) + " | paper |",
        "|---|---|---|---|" + "---|" * len(modes) + "---|",
    ]
    for r in sec["rows"]:
        L.append(
            f"| {r['label']} | {r['z']} | {_cell(r['dem'])} | {_cell(r['fne'], 'mc_error')}"
            f" | " + " | ".join(_cell(r["theory"].get(m)) for m in modes) + f" | {r['paper']:.3f} |"
        )
    pf = sec["pf0"]
    if pf.get("fne"):
        L += [
            "",
            f"P_f(0): FNE {pf['fne']['mean']:.3f} ± {pf['fne'].get('mc_error', 0):.3f}; "
            f"DEM {_cell(pf['dem'])}.",
        ]
    fr = sec["freedom"]
    L += [
        "",
        "The polytope's freedom: per-contact force sd / ⟨f⟩ = "
        f"{fr['contact_sd_over_mean']:.4f}; per-grain sd(t) / ⟨t⟩ = "
        f"{fr['grain_sd_t_over_mean_t']:.4f} (by Z: "
        + ", ".join(f"Z = {z}: {v:.4f}" for z, v in fr["grain_sd_t_over_mean_t_by_z"].items())
        + ").",
        "",
        f"| seed | N | M | k | max R̂ | max τ_int ({unit}) | min ESS | CPU s: matrix, "
        "basis, start, sampling, centre |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in sec["convergence"]:
        n, s = c["network"], c["seconds"]
        ess = "n/a" if c["min_ess"] is None else f"{c['min_ess']:.1f}"
        L.append(
            f"| {c['seed']} | {n['n_nonrattlers']} | {n['n_contacts']} | {n['k']} | "
            f"{c['max_rhat']:.3f} | {c['max_tau']:.1f} | {ess} | "
            f"{s['matrix']:.1f}, {s['basis']:.1f}, {s['start']:.1f}, {s['sampling']:.1f}, "
            f"{s.get('centre', 0.0):.1f} |"
        )
    if any(c["max_rhat"] > 1.1 for c in sec["convergence"]):
        L += [
            "",
            "R̂ above 1.1: the chains from different starts have not met in the slowest "
            f"directions of the polytope within the kept {unit}, so τ_int (from the kept {unit} "
            "of each chain) is a lower bound; every Monte Carlo error above is the larger of "
            "sd/√ESS and the scatter of the chain means, which covers it only as far as the "
            "chains' starts span the polytope: a lower bound. The FNE counts as inside the "
            "DEM's interval when within the larger of twice its Monte Carlo error and half "
            "the range of its chains' means of it.",
        ]
    if _starts_sentence(sec.get("starts") or {}):
        L += ["", _starts_sentence(sec["starts"])]
    return L + [""]


def read_summary(paths, expect: Mapping | None = None) -> dict | None:
    """The scene's FNE summary (``fne/summary.json``; the first of ``paths``, None if none),
    refused (:class:`edwards.pipeline.lineage.ProvenanceError`) when its ``made_from`` differs
    from ``expect["tables"]["made_from"]``."""
    import json

    from ..pipeline.lineage import check_parameters

    paths = [paths] if isinstance(paths, str) else list(paths or ())
    if not paths:
        return None
    with open(paths[0]) as fh:
        out = json.load(fh)
    if expect is not None:
        check_parameters(
            paths[0], out.get("made_from", "<not recorded>"), expect["tables"]["made_from"]
        )
    return out
