r"""The paper's claims, each judged once against this run: the verdict rule and the summary.

Every claim of Metzger & Donahue (PRL 2005) that a number can test is one entry of
:data:`CLAIMS`, with the sentence of the paper it tests. :func:`claims` turns the DEM fits, the
theory's fits and the shape distances into the rows of the report's claim table; one claim can
have several rows (a row per Z population, per reading of :math:`\sigma`, per theory mode),
and :func:`summary` counts each claim once.

Verdict rule
------------
Each row has a headline estimate (with its 95% bootstrap interval where one exists) and the
values of every other estimator of the same quantity. The verdict is

* ``agrees``: the paper's value lies inside the 95% interval;
* ``close``: it lies outside the interval (or there is none) but inside the range spanned by
  the estimators (``close (within the estimators' spread)``), or within the relative
  ``tolerance`` of the headline (``close (within 10%)``; ``report.tolerance`` in the config);
* ``disagrees``: neither;
* ``not judged``: no estimate (too few samples, a fit at its bound, a solve that did not run);
* ``not applicable``: a claim that assumes isotropy (:data:`ISOTROPIC_CLAIMS`) on an
  anisotropic loading; shown, never counted.

The paper judged its fits by eye on plots. With :math:`10^5` grains a 95% interval is several
times narrower than the spread between reasonable estimators, so ``close`` is the verdict that
says "fits" in the paper's sense while the interval says how precisely.

Readings
--------
* :math:`\sigma`: the paper fits :math:`P_s \propto \cos(\pi s/2)\,e^{-s^2/2\sigma^2}` and
  calls :math:`\sigma` "the standard deviation". Reading ``form``: the Gaussian parameter of
  that form (maximum likelihood); reading ``sd``: the standard deviation of :math:`s`. Both
  are judged, as separate rows.
* :math:`\beta`: the DEM's headline is maximum likelihood; the theory's headline is the
  estimator named by the theory file (``beta_paper_estimator``, least squares on
  :math:`\log P_t`); the range covers every estimator of the shared fitting module.
* The theory: ``the theory`` of the paper is the separable solution of eq. (4)
  (``paper_mode``); the full fixed point of eqs. (2)–(3) is judged in rows of its own, named,
  and does not set a claim's verdict in the summary.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from . import paper
from .transport import modes as _modes

#: The mode that stands for the paper's theory when none is named (the registry's paper mode).
PAPER_MODE = _modes.headline(_modes.names())


#: Relative tolerance of the ``close`` verdict (overridden by ``report.tolerance``).
TOLERANCE = 0.10
#: A Z population is "significant" above this fraction of the interior non-rattlers.
SIGNIFICANT_FRACTION = 0.05
Z_KEYS = ("3", "4", "5")
SHAPES = ("P_f", "P_x", "P_s", "P_t")
#: Claims that assume isotropy: the centred P_s form (sigma = 1/4, 1/Z; s is the shear of a
#: grain in the x-y frame) and the isotropic solution's beta = 5. Away from isotropy their
#: rows are shown with the verdict ``not applicable`` and do not count
#: (:mod:`edwards.report_aniso` states the like-for-like comparison instead). The claims on
#: t by Z, Z, P_f and the shapes make no reference to a direction and stay judged.
ISOTROPIC_CLAIMS = ("sigma_dem", "sigma_theory", "sigma_by_z", "beta_theory")
NOT_APPLICABLE = ("not applicable", "not applicable (an isotropic law; the loading is "
                  "anisotropic: see 'Away from isotropy')")

#: id -> (short name, the paper's sentence it tests)
CLAIMS: dict[str, tuple[str, str]] = {
    "sigma_dem": ("sigma = 1/4 for the DEM (fig. 3)",
                  "We can fit them to a functional form, P_s(s) = cos(pi s/2) exp(-s^2/2 sigma^2)"
                  " with sigma = 1/4."),
    "sigma_theory": ("sigma = 1/4 for the theory (fig. 3)",
                     "The distribution of the latter, P_s(s) ... demonstrates remarkable "
                     "agreement between the DEM data and the theory. We can fit them to a "
                     "functional form ... with sigma = 1/4."),
    "sigma_by_z": ("sigma = 1/Z per population (fig. 4)",
                   "a good fit to each population is made simply by writing sigma = 1/Z."),
    "beta_theory": ("beta = 5 for the theory (eq. 5)",
                    "The other statistically independent variable, t, was also analyzed in the "
                    "theory and found to have the distribution P_t(t) = t^(beta-1) e^(-beta t)"
                    " ... where beta = 5."),
    "beta_by_z": ("beta = 2Z - 4 per population (fig. 5)",
                  "all three populations are fit perfectly by Eq. 5, using beta = 2Z - 4 as the "
                  "only parameter."),
    "mean_beta": ("<beta> = <Z> iff <Z> = 4",
                  "averaging over all the grains in the packing, <beta> = <Z> if and only if "
                  "<Z> = 4. This also happens to be the condition for mechanical isostaticity "
                  "and ... it really is satisfied for the present case."),
    "populations": ("significant Z = 3, 4, 5 populations",
                    "the DEM produces significant populations for Z = 3, 4, and 5."),
    "pf_zero": ("P_f(0) > 0 (fragility, fig. 1)",
                "the non-zero probability density at zero force, P_f(0) > 0, related to the "
                "tipping of grains (fragility)."),
    "tail": ("an exponential tail of P_f (fig. 1)",
             "the wide tail related to the heterogeneity of stresses in a packing (force "
             "chains)."),
    "forms": ("the theory predicts the correct forms of P_f, P_x, P_s, P_t",
              "In summary, the theory predicts the correct forms for P_f(f), P_x(f_x), P_s(s) "
              "and P_t(t)."),
}


# ----------------------------------------------------------------------------- the rule
def _finite(v) -> float | None:
    if v is None or isinstance(v, bool):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def judge(paper: float, value, ci=None, estimates: Mapping[str, float | None] | None = None,
          tolerance: float = TOLERANCE) -> tuple[str, str]:
    """Verdict code and text for one row (the rule of the module docstring).

    ``paper``: the paper's value; ``value``: the headline estimate; ``ci``: its 95% interval
    ``[low, high]`` or None; ``estimates``: {estimator: value} of every estimator (the
    headline's included or not), used for the spread.
    """
    value = _finite(value)
    if value is None:
        return "not judged", "not judged (no estimate)"
    if ci is not None and _finite(ci[0]) is not None and _finite(ci[1]) is not None:
        lo, hi = float(ci[0]), float(ci[1])
        if lo <= paper <= hi:
            return "agrees", "agrees (paper's value inside the 95% interval)"
        where = f"outside the 95% interval [{lo:.4g}, {hi:.4g}]"
    else:
        where = "no interval"
    vals = [v for v in [value, *((estimates or {}).values())] if _finite(v) is not None]
    lo_e, hi_e = min(vals), max(vals)
    if len(vals) > 1 and lo_e <= paper <= hi_e:
        return "close", (f"close (within the estimators' spread [{lo_e:.4g}, {hi_e:.4g}]; "
                         f"{where})")
    rel = (value - paper) / abs(paper) if paper else math.inf
    if abs(rel) <= tolerance:
        return "close", f"close (within {tolerance:.0%}: {rel:+.1%}; {where})"
    return "disagrees", f"disagrees ({rel:+.1%}; {where}; estimators [{lo_e:.4g}, {hi_e:.4g}])"


def _row(claim: str, source: str, quantity: str, paper, value, ci=None, estimates=None, *,
         n=None, population=None, reading=None, headline=None, counts=True,
         verdict: tuple[str, str] | None = None, tolerance: float = TOLERANCE) -> dict:
    est = {k: _finite(v) for k, v in (estimates or {}).items()}
    vals = [v for v in [_finite(value), *est.values()] if v is not None]
    code, text = verdict or judge(paper, value, ci, est, tolerance)
    return {"claim_id": claim, "claim": CLAIMS[claim][0], "sentence": CLAIMS[claim][1],
            "source": source, "population": population, "reading": reading,
            "quantity": quantity, "headline": headline, "paper": _finite(paper),
            "value": _finite(value), "ci95": None if ci is None else [_finite(c) for c in ci],
            "estimates": est, "range": [min(vals), max(vals)] if vals else None,
            "n": None if n is None else int(n), "verdict": code, "verdict_text": text,
            "counts": bool(counts)}


# ----------------------------------------------------------------------------- rows
def _value(e: Mapping | None):
    return None if not e else e.get("value")


def _ci(e: Mapping | None):
    return None if not e else e.get("ci95")


def _sigma_rows(claim, source, entry, paper, population, *, counts, tolerance, mode=None):
    """Two rows (readings ``form`` and ``sd``) of a sigma claim from a DEM or theory entry
    ``{"form": {value, ci95}, "lsq": {...}, "sd": {...}, "n": ...}``."""
    rows = []
    for reading, head, others, label in (
            ("form", "form", ("lsq",), "Gaussian parameter of the paper's form"),
            ("sd", "sd", (), "standard deviation of s")):
        e = entry.get(head) or {}
        est = {k: _value(entry.get(k)) for k in others}
        q = f"sigma ({label}{', ' + mode if mode else ''})"
        rows.append(_row(claim, source, q, paper, _value(e), _ci(e), est, n=entry.get("n"),
                         population=population, reading=reading,
                         headline="mle" if reading == "form" else "sd", counts=counts,
                         tolerance=tolerance))
    return rows


def _beta_row(claim, source, entry, paper, population, headline, *, counts, tolerance,
              mode=None):
    e = entry.get(headline) or {}
    est = {k: _value(v) for k, v in entry.items()
           if k != headline and isinstance(v, Mapping) and "value" in v}
    q = f"beta ({headline}{', ' + mode if mode else ''})"
    return _row(claim, source, q, paper, _value(e), _ci(e), est, n=entry.get("n"),
                population=population, headline=headline, counts=counts, tolerance=tolerance)


def mean_beta(beta: Mapping[str, Mapping], fraction: Mapping[str, float],
              estimator: str = "mle") -> tuple[float | None, list[float] | None]:
    r"""Population average :math:`\langle\beta\rangle = \sum_Z x_Z \beta_Z` over the fitted
    Z populations (fractions :math:`x_Z` renormalised over them), with a normal-approximation
    95% interval from the per-population intervals (standard error = width / 3.92, the
    populations treated as independent, the fractions as fixed)."""
    num, var, tot = 0.0, 0.0, 0.0
    for z, e in beta.items():
        if z == "all" or z not in fraction:
            continue
        est = e.get(estimator) or {}
        v, ci = _finite(est.get("value")), est.get("ci95")
        if v is None:
            continue
        x = float(fraction[z])
        num += x * v
        tot += x
        if ci is not None and None not in ci:
            var += (x * (ci[1] - ci[0]) / 3.92) ** 2
    if tot == 0:
        return None, None
    m, h = num / tot, 1.96 * math.sqrt(var) / tot
    return m, ([m - h, m + h] if var > 0 else None)


def _dem_rows(dem: Mapping, tolerance: float) -> list[dict]:
    rows = []
    sig, beta = dem["sigma"], dem["beta"]
    rows += _sigma_rows("sigma_dem", "DEM", sig.get("all", {}), paper.SIGMA, "all",
                        counts=True, tolerance=tolerance)
    for z in Z_KEYS:
        rows += _sigma_rows("sigma_by_z", "DEM", sig.get(z, {}), 1.0 / int(z), f"Z = {z}",
                            counts=True, tolerance=tolerance)
    for z in Z_KEYS:
        rows.append(_beta_row("beta_by_z", "DEM", beta.get(z, {}), 2.0 * int(z) - 4.0,
                              f"Z = {z}", "mle", counts=True, tolerance=tolerance))
    mz, mz_ci = dem.get("mean_Z_nonrattler"), dem.get("mean_Z_ci95")
    mb, mb_ci = mean_beta(beta, dem.get("Z_fraction", {}))
    rows.append(_row("mean_beta", "DEM", "<beta> = sum_Z x_Z beta_Z (mle) against <Z>",
                     mz, mb, mb_ci, n=dem.get("n_nonrattlers"), population="all",
                     headline="mle", tolerance=tolerance))
    rows.append(_row("mean_beta", "DEM", "<Z> of non-rattlers against 4 (isostatic)", 4.0, mz,
                     mz_ci, n=dem.get("n_nonrattlers"), population="all", tolerance=tolerance))
    frac, cnt = dem.get("Z_fraction", {}), dem.get("Z_count", {})
    small = [z for z in Z_KEYS if float(frac.get(z, 0.0)) < SIGNIFICANT_FRACTION]
    rows.append(_row(
        "populations", "DEM", "fractions of Z = 3, 4, 5 among interior non-rattlers",
        SIGNIFICANT_FRACTION, min(float(frac.get(z, 0.0)) for z in Z_KEYS),
        estimates={f"Z = {z}": frac.get(z, 0.0) for z in Z_KEYS},
        n=sum(int(cnt.get(z, 0)) for z in Z_KEYS), population="Z = 3, 4, 5",
        verdict=("agrees", "agrees (" + ", ".join(
            f"Z = {z}: {float(frac.get(z, 0.0)):.1%}" for z in Z_KEYS)
            + f"; each >= {SIGNIFICANT_FRACTION:.0%})") if not small else
        ("disagrees", "disagrees (below 5%: Z = " + ", ".join(small) + ")"),
        tolerance=tolerance))
    return rows


def _positive_row(claim, source, quantity, e, n, *, counts, sign=+1):
    v, ci = _finite(_value(e)), _ci(e)
    if v is None:
        verdict = ("not judged", "not judged (no estimate)")
    elif ci is not None and None not in ci:
        ok = sign * ci[0] > 0 if sign > 0 else ci[1] < 0
        verdict = (("agrees", "agrees (95% interval " + ("above" if sign > 0 else "below")
                    + " 0)") if ok else ("disagrees", "disagrees (95% interval includes 0)"))
    else:
        ok = sign * v > 0
        verdict = (("agrees", "agrees (" + ("positive" if sign > 0 else "negative")
                    + "; one deterministic solve, no interval)") if ok else
                   ("disagrees", "disagrees (one deterministic solve)"))
    return _row(claim, source, quantity, 0.0, v, ci, n=n, counts=counts, verdict=verdict)


def _shape_verdict(d: Mapping, tolerance: float) -> tuple[str, str]:
    l1, ci, floor = _finite(d.get("l1")), d.get("ci95"), _finite(d.get("noise_floor"))
    if l1 is None:
        return "not judged", "not judged"
    lo = ci[0] if ci else l1
    fl = f"; DEM noise floor {floor:.3g}" if floor is not None else ""
    if floor is not None and lo <= floor:
        return "agrees", f"agrees (L1 {l1:.3g} not above the DEM's own noise floor{fl})"
    if l1 <= 2 * tolerance:
        return "close", (f"close (L1 {l1:.3g}: at most {l1 / 2:.1%} of the probability moved,"
                         f" within {tolerance:.0%}{fl})")
    return "disagrees", f"disagrees (L1 {l1:.3g}: {l1 / 2:.1%} of the probability moved{fl})"


def _theory_rows(theory: Mapping[str, Mapping], shapes: Mapping[str, Mapping],
                 paper_mode: str | None, tolerance: float) -> list[dict]:
    """Rows of the theory claims, for every mode (``theory``: {mode: entry}); the paper's mode
    sets the summary."""
    rows = []
    for mode, th in theory.items():
        src = f"theory ({mode})"
        counts = mode == paper_mode
        rows += _sigma_rows("sigma_theory", src, th["sigma"], paper.SIGMA, "Z = 4 (theory)",
                            counts=counts, tolerance=tolerance, mode=mode)
        rows.append(_beta_row("beta_theory", src, th["beta"], paper.BETA, "Z = 4 (theory)",
                              th.get("beta_paper_estimator", "lsq_log"), counts=counts,
                              tolerance=tolerance, mode=mode))
        feat = th.get("pf_features", {})
        rows.append(_positive_row("pf_zero", src, f"P_f(0) (f/<f>, {mode})", feat.get("p0"),
                                  None, counts=counts))
        rows.append(_positive_row("tail", src, f"tail slope of log P_f, f/<f> > 1.5 ({mode})",
                                  feat.get("tail_slope"), None, counts=counts, sign=-1))
        for name, d in (shapes.get(mode) or {}).items():
            rows.append(_row("forms", src, f"L1({name}: theory {mode}, DEM)", 0.0, d.get("l1"),
                             d.get("ci95"), None,
                             n=d.get("n"), population="all", counts=counts,
                             verdict=_shape_verdict(d, tolerance), tolerance=tolerance))
    return rows


def claims(dem: Mapping, theory: Mapping[str, Mapping], *, shapes: Mapping | None = None,
           paper_mode: str | None = PAPER_MODE, tolerance: float = TOLERANCE,
           anisotropic: bool = False) -> list[dict]:
    """Every row of the claim table.

    ``dem``: ``sigma`` and ``beta`` {population: entry} (entry: {estimator or reading:
    {value, ci95}, n}), ``Z_fraction``, ``Z_count``, ``mean_Z_nonrattler``, ``mean_Z_ci95``,
    ``n_nonrattlers``, ``pf_features`` ({``p0``, ``tail_slope``: {value, ci95}}, ``n_contacts``).
    ``theory``: {mode: {``sigma``, ``beta`` (entries as the DEM's, without intervals),
    ``beta_paper_estimator``, ``pf_features``}} for the loading the paper discusses
    (isotropic). ``shapes``: {mode: :func:`edwards.distances.shape_distances`}.
    ``anisotropic``: the loading is not isotropic; rows of :data:`ISOTROPIC_CLAIMS` get the
    verdict ``not applicable`` and do not count.
    """
    rows = _dem_rows(dem, tolerance)
    pf = dem.get("pf_features", {})
    rows.append(_positive_row("pf_zero", "DEM", "P_f(0) (f/<f>)", pf.get("p0"),
                              pf.get("n_contacts"), counts=True))
    rows.append(_positive_row("tail", "DEM", "tail slope of f/<f> > 1.5 (mle)",
                              pf.get("tail_slope"), pf.get("n_contacts"), counts=True, sign=-1))
    rows += _theory_rows(theory, shapes or {}, paper_mode, tolerance)
    if anisotropic:
        for r in rows:
            if r["claim_id"] in ISOTROPIC_CLAIMS:
                r["verdict"], r["verdict_text"] = NOT_APPLICABLE
                r["counts"] = False
    order = list(CLAIMS)
    return sorted(rows, key=lambda r: order.index(r["claim_id"]))


# ----------------------------------------------------------------------------- beyond
def beyond_rows(dem: Mapping, theory: Mapping[str, Mapping],
                tolerance: float = TOLERANCE) -> list[dict]:
    """Comparisons the paper does not make: beta = 5 for the DEM P_t of all grains, and the
    theory against the DEM's Z = 4 grains (the theory's own fabric) estimator by estimator.

    Rows: {``quantity``, ``estimator``, ``dem`` {value, ci95}, ``theory`` {mode: value},
    ``verdicts`` {mode: code}}: the theory's value judged against the DEM's interval."""
    out = []
    b_all = dem["beta"].get("all", {})
    out.append({"quantity": "beta of the DEM P_t of all grains against 5 (eq. 5 is the "
                            "theory's value, not a claim about the DEM)",
                "estimator": "mle", "dem": b_all.get("mle"), "theory": {},
                "verdicts": {"paper 5": judge(paper.BETA, _value(b_all.get("mle")),
                                              _ci(b_all.get("mle")), None, tolerance)[0]}})
    for q in ("sigma", "beta"):
        d4 = dem[q].get("4", {})
        for est, e in d4.items():
            if not isinstance(e, Mapping) or "value" not in e:
                continue
            th = {m: _value(t[q].get(est)) for m, t in theory.items()}
            out.append({"quantity": f"{q} (Z = 4)", "estimator": est, "dem": dict(e),
                        "theory": th,
                        # the theory's value in the role of the claim, the DEM's estimate
                        # with its interval in the role of the measurement
                        "verdicts": {m: judge(v, _value(e), _ci(e), None, tolerance)[0]
                                     if v is not None else "not judged"
                                     for m, v in th.items()}})
    return out


# ----------------------------------------------------------------------------- summary
_RANK = {"agrees": 0, "close": 1, "disagrees": 2, "not judged": 3, "not applicable": 4}


def claim_verdicts(rows: Sequence[Mapping]) -> dict[str, dict[str, str]]:
    """{claim_id: {reading: verdict}}: each claim once (per reading of sigma), the worst
    verdict over its counted rows (populations), ignoring rows that do not count (modes other
    than the paper's)."""
    out: dict[str, dict[str, str]] = {}
    for r in rows:
        if not r["counts"]:
            continue
        reading = r["reading"] or "-"
        cur = out.setdefault(r["claim_id"], {}).get(reading)
        if cur is None or _RANK[r["verdict"]] > _RANK[cur]:
            out[r["claim_id"]][reading] = r["verdict"]
    return out


def _reading_text(claim_id: str, verdicts: Mapping[str, str]) -> str:
    name = CLAIMS[claim_id][0]
    if set(verdicts) <= {"-"}:
        return name
    parts = [f"{'read as the Gaussian parameter of the form' if k == 'form' else 'read as the standard deviation of s'}"
             f": {v}" for k, v in sorted(verdicts.items())]
    return f"{name} ({'; '.join(parts)})"


def summary(rows: Sequence[Mapping], paper_mode: str | None = PAPER_MODE) -> str:
    """Two or three plain sentences: what reproduces, what is close, what does not."""
    cv = claim_verdicts(rows)
    groups = {"agrees": [], "close": [], "disagrees": [], "not judged": []}
    for cid, verdicts in cv.items():
        best = min(verdicts.values(), key=_RANK.get)
        groups[best].append(_reading_text(cid, verdicts) if len(verdicts) > 1
                            else CLAIMS[cid][0])
    n = len(cv)
    s = [f"Of the paper's {n} claims tested here (the theory being the paper's "
         f"{paper_mode} solution), {len(groups['agrees'])} {'reproduces' if len(groups['agrees']) == 1 else 'reproduce'} within the 95% intervals"
         + (": " + "; ".join(groups["agrees"]) if groups["agrees"] else "") + "."]
    if groups["close"]:
        s.append(f"{len(groups['close'])} {'holds' if len(groups['close']) == 1 else 'hold'} within the spread of the estimators or the "
                 "stated tolerance but not within the intervals: " + "; ".join(groups["close"])
                 + ".")
    if groups["disagrees"]:
        s.append(f"{len(groups['disagrees'])} "
                 f"{'does' if len(groups['disagrees']) == 1 else 'do'} not reproduce: "
                 + "; ".join(groups["disagrees"]) + ".")
    if groups["not judged"]:
        s.append("Not judged (no estimate): " + "; ".join(groups["not judged"]) + ".")
    na = [c for c in CLAIMS if any(r["claim_id"] == c and r["verdict"] == NOT_APPLICABLE[0]
                                   for r in rows)]
    if na:
        s.append("Not applicable to an anisotropic loading (shown, not judged): "
                 + "; ".join(CLAIMS[c][0] for c in na) + ".")
    return " ".join(s)
