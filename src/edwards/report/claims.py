r"""The paper's claims, each judged once against this run: the verdict rule and the summary.

Every claim of Metzger & Donahue (PRL 2005) that a number can test is one entry of
:data:`CLAIMS`, with the sentence of the paper it tests; its rows are made here (a new claim:
its entry, its rows in :func:`_dem_rows` or :func:`_theory_rows`, and its test; the JSON, the
schema and ``report.md`` take any row). :func:`claims` turns the report model's DEM section
(:class:`edwards.report.model.DemSection`), its theory entries
(:class:`edwards.report.model.TheoryEntry`) and the shape distances into the rows of the
report's claim table, reading the dataclasses' fields as they are; one claim can
have several rows (a row per Z population, per reading of :math:`\sigma`, per theory mode),
and :func:`summary` counts each claim once.

Verdict rules
-------------
The rules, the distances and the thresholds are :mod:`edwards.report.verdicts`; every row carries
its
verdict, the thresholds it used (``thresholds``) and where they came from
(``threshold_source``), so a reader can redo the judgement.

* **Fit claims** (``sigma`` read as the parameter of the paper's form, ``beta`` per
  population, the theory's ``sigma = 1/4`` and ``beta = 5``): the excess of the paper's form
  over the best form of its family (maximum likelihood) in L1 to the population, with its
  bootstrap interval over packings, against 0; the family's own misfit against the upper noise;
  the separation of the two forms against half the distance to the neighbouring population
  (:func:`edwards.report.verdicts.fit_verdict`; the theory under the same rule). The headline
  estimate and every other estimator are shown; none of them widens a verdict.
* **Numbers** (``sigma`` read as the standard deviation of s, <beta> and <Z>): the paper's value
  inside the 95% interval (``agrees``), within half the gap between the measured values of
  neighbouring Z populations (``close``; only where such a scale exists), else ``disagrees``.
* **Shapes** (theory against DEM): L1 against the DEM's upper noise and half the distance
  between the DEM's Z = 4 population and its nearest significant neighbour
  (:func:`edwards.report.verdicts.shape_verdict`).
* **P_f(0) and the tail**: the DEM's P_f(0) > 0 and its tail slope < 0 by their 95% intervals;
  the DEM's tail tested for its form (exponential, or curved, over
  :data:`edwards.report.verdicts.TAIL_RANGE`); the theory's P_f(0), tail slope and tail curvature
  compared in magnitude with the DEM's, like for like (the DEM's samples on the theory's bins,
  the one definition :func:`edwards.stats.fits.density_features`).
* ``not judged``: no estimate; ``not applicable``: a claim that assumes isotropy
  (:data:`ISOTROPIC_CLAIMS`) on an anisotropic loading; shown, never counted.

Readings
--------
* :math:`\sigma`: the paper fits :math:`P_s \propto \cos(\pi s/2)\,e^{-s^2/2\sigma^2}` and
  calls :math:`\sigma` "the standard deviation". Reading ``form`` -- the paper's reading, a fit
  of its form -- and reading ``sd``, the standard deviation of :math:`s`: both judged, as
  separate rows; the summary states the paper's reading first and never picks the better one.
* :math:`\beta`: a fit claim; the headline estimate shown beside it is the declared headline
  estimator (:data:`edwards.stats.headline.HEADLINE`, maximum likelihood) for the DEM and the
  theory alike; the others are shown in the estimators' range.
* The theory: ``the theory`` of the paper is the separable solution of eq. (4)
  (``paper_mode``); the full fixed point of eqs. (2)-(3) is judged in rows of its own, named,
  and does not set a claim's verdict in the summary.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

from ..base import paper
from ..base.numbers import finite
from ..stats import headline as _headline
from . import verdicts as V
from .model import ClaimRow, DemSection, TheoryEntry
from ..transport import modes as _modes

#: The mode that stands for the paper's theory when none is named (the registry's paper mode).
PAPER_MODE = _modes.headline(_modes.names())


#: A Z population is "significant" above this fraction of the interior non-rattlers.
SIGNIFICANT_FRACTION = V.SIGNIFICANT_FRACTION
Z_KEYS = tuple(str(z) for z in paper.Z_POPULATIONS)
#: Claims that assume isotropy: the centred P_s form (sigma = 1/4, 1/Z; s is the shear of a
#: grain in the x-y frame) and the isotropic solution's beta = 5. Away from isotropy their
#: rows are shown with the verdict ``not applicable`` and do not count
#: (:func:`edwards.report.sections.anisotropy_section` states the like-for-like comparison
#: instead).
#: The claims on t by Z, Z, P_f and the shapes make no reference to a direction and stay
#: judged.
ISOTROPIC_CLAIMS = ("sigma_dem", "sigma_theory", "sigma_by_z", "beta_theory")
NOT_APPLICABLE = (
    V.NOT_APPLICABLE,
    "not applicable (an isotropic law; the loading is anisotropic: see 'Away from isotropy')",
)

#: id -> (short name, the paper's sentence it tests)
CLAIMS: dict[str, tuple[str, str]] = {
    "sigma_dem": (
        "sigma = 1/4 for the DEM (fig. 3)",
        "We can fit them to a functional form, P_s(s) = cos(pi s/2) exp(-s^2/2 sigma^2)"
        " with sigma = 1/4.",
    ),
    "sigma_theory": (
        "sigma = 1/4 for the theory (fig. 3)",
        "The distribution of the latter, P_s(s) ... demonstrates remarkable "
        "agreement between the DEM data and the theory. We can fit them to a "
        "functional form ... with sigma = 1/4.",
    ),
    "sigma_by_z": (
        "sigma = 1/Z per population (fig. 4)",
        "a good fit to each population is made simply by writing sigma = 1/Z.",
    ),
    "beta_theory": (
        "beta = 5 for the theory (eq. 5)",
        "The other statistically independent variable, t, was also analyzed in the "
        "theory and found to have the distribution P_t(t) = t^(beta-1) e^(-beta t)"
        " ... where beta = 5.",
    ),
    "beta_by_z": (
        "beta = 2Z - 4 per population (fig. 5)",
        "all three populations are fit perfectly by Eq. 5, using beta = 2Z - 4 as the "
        "only parameter.",
    ),
    "mean_beta": (
        "<beta> = <Z> iff <Z> = 4",
        "averaging over all the grains in the packing, <beta> = <Z> if and only if "
        "<Z> = 4. This also happens to be the condition for mechanical isostaticity "
        "and ... it really is satisfied for the present case.",
    ),
    "populations": (
        "significant Z = 3, 4, 5 populations",
        "the DEM produces significant populations for Z = 3, 4, and 5.",
    ),
    "pf_zero": (
        "P_f(0) > 0 (fragility, fig. 1)",
        "the non-zero probability density at zero force, P_f(0) > 0, related to the "
        "tipping of grains (fragility).",
    ),
    "tail": (
        "an exponential tail of P_f (fig. 1)",
        "the wide tail related to the heterogeneity of stresses in a packing (force chains).",
    ),
    "forms": (
        "the theory predicts the correct forms of P_f, P_x, P_s, P_t",
        "In summary, the theory predicts the correct forms for P_f(f), P_x(f_x), P_s(s) "
        "and P_t(t).",
    ),
}


# ----------------------------------------------------------------------------- the rule


def _row(
    claim: str,
    source: str,
    quantity: str,
    paper,
    value,
    ci=None,
    estimates=None,
    *,
    n=None,
    population=None,
    reading=None,
    headline=None,
    counts=True,
    verdict: V.Verdict | Mapping | None = None,
) -> ClaimRow:
    """One row (:class:`edwards.report.model.ClaimRow`); ``verdict``: a
    :class:`edwards.report.verdicts.Verdict` or its :meth:`~edwards.report.verdicts.Verdict.as_dict`
    (None: not judged). A number that is not finite is no estimate (None)."""
    est = {k: finite(v) for k, v in (estimates or {}).items()}
    vals = [v for v in [finite(value), *est.values()] if v is not None]
    v = (
        verdict
        if isinstance(verdict, V.Verdict)
        else (V.Verdict.from_dict(verdict) if verdict else V.not_judged("no verdict"))
    )
    return ClaimRow(
        claim_id=claim,
        claim=CLAIMS[claim][0],
        sentence=CLAIMS[claim][1],
        source=source,
        population=population,
        reading=reading,
        quantity=quantity,
        headline=headline,
        paper=finite(paper),
        value=finite(value),
        ci95=None if ci is None else [finite(c) for c in ci],
        estimates=est,
        range=[min(vals), max(vals)] if vals else None,
        n=None if n is None else int(n),
        verdict=v,
        counts=bool(counts),
    )


# ----------------------------------------------------------------------------- the model, read
#: The readings of sigma: (reading, estimator of :mod:`edwards.stats.fits`). The paper's reading
#: ``form`` is the maximum-likelihood parameter of its form; ``sd`` the standard deviation of s.
SIGMA_READINGS = (("form", "mle"), ("lsq", "lsq"), ("sd", "sd"))


def _estimators(entry: Mapping | None) -> dict:
    """{estimator: {value, ci95, ...}} of one DEM population of
    :attr:`edwards.report.model.DemSection.sigma` or ``.beta`` (its ``estimators``)."""
    return dict((entry or {}).get("estimators") or {})


def _dem_sigma(entry: Mapping | None) -> dict:
    """{reading: {value, ci95}} of one DEM population of ``DemSection.sigma``
    (:data:`SIGMA_READINGS`; None for an estimator not fitted)."""
    est = _estimators(entry)
    return {r: est.get(e) for r, e in SIGMA_READINGS}


def _theory_values(values: Mapping[str, float]) -> dict:
    """{estimator: {value}} of a theory entry's ``sigma`` or ``beta`` (no interval; a number
    that is not finite is no estimate)."""
    return {k: {"value": finite(v)} for k, v in values.items()}


def _theory_sigma(th: TheoryEntry) -> dict:
    """{reading: {value}} of a theory entry's sigma (:data:`SIGMA_READINGS`)."""
    return {r: {"value": finite(th.sigma.get(e))} for r, e in SIGMA_READINGS if e in th.sigma}


# ----------------------------------------------------------------------------- rows
def _value(e: Mapping | None):
    return None if not e else e.get("value")


def _ci(e: Mapping | None):
    return None if not e else e.get("ci95")


def _fit(verdicts: Mapping | None, *path) -> dict:
    """A verdict of the :func:`edwards.report.verdicts.report_verdicts` mapping, or
    ``not judged``."""
    d = verdicts
    for k in path:
        d = (d or {}).get(k) if isinstance(d, Mapping) else None
    return d if d else V.not_judged("no samples given for a fit verdict").as_dict()


def sd_scale(dem_sigma: Mapping, key: str, significant: Sequence[str]) -> tuple[float | None, str]:
    """The scale of the standard-deviation reading: the smallest gap between the measured sd
    of s of population ``key`` (Z = 4 for "all" and the theory) and of a neighbouring
    significant Z population (:func:`edwards.report.verdicts.neighbour_gap`); ``dem_sigma``:
    :attr:`edwards.report.model.DemSection.sigma`."""
    return V.neighbour_gap(
        {k: _value(_estimators(e).get("sd")) for k, e in dem_sigma.items()},
        "4" if key == "all" else key,
        significant,
        "sd of s",
    )


def _sigma_rows(
    claim, source, readings, n, paper, population, *, counts, form_verdict, sd_sc, mode=None
):
    """Two rows of a sigma claim: reading ``form`` (the paper's: a fit of its form, judged as
    a fit) and reading ``sd`` (the standard deviation of s, judged as a number);
    ``readings``: {reading: {value, ci95}} (:func:`_dem_sigma`, :func:`_theory_sigma`)."""
    m = f", {mode}" if mode else ""
    f = readings.get("form") or {}
    rows = [
        _row(
            claim,
            source,
            f"sigma (Gaussian parameter of the paper's form{m})",
            paper,
            _value(f),
            _ci(f),
            {"lsq": _value(readings.get("lsq"))},
            n=n,
            population=population,
            reading="form",
            headline="mle",
            counts=counts,
            verdict=form_verdict,
        )
    ]
    sd = readings.get("sd") or {}
    rows.append(
        _row(
            claim,
            source,
            f"sigma (standard deviation of s{m})",
            paper,
            _value(sd),
            _ci(sd),
            n=n,
            population=population,
            reading="sd",
            headline="sd",
            counts=counts,
            verdict=V.value_verdict(
                paper, _value(sd), _ci(sd), scale=sd_sc[0], scale_source=sd_sc[1]
            ),
        )
    )
    return rows


def _beta_row(
    claim, source, estimates, n, paper, population, headline, *, counts, verdict, mode=None
):
    """The row of a beta claim; ``estimates``: {estimator: {value, ci95}} (:func:`_estimators`
    of the DEM, :func:`_theory_values` of the theory)."""
    e = estimates.get(headline) or {}
    est = {
        k: _value(v)
        for k, v in estimates.items()
        if k != headline and isinstance(v, Mapping) and "value" in v
    }
    q = f"beta (fit of eq. 5; headline {headline}{', ' + mode if mode else ''})"
    return _row(
        claim,
        source,
        q,
        paper,
        _value(e),
        _ci(e),
        est,
        n=n,
        population=population,
        headline=headline,
        counts=counts,
        verdict=verdict,
    )


def mean_beta(
    beta: Mapping[str, Mapping], fraction: Mapping[str, float], estimator: str = "mle"
) -> tuple[float | None, list[float] | None]:
    r"""Population average :math:`\langle\beta\rangle = \sum_Z x_Z \beta_Z` over the fitted
    Z populations (fractions :math:`x_Z` renormalised over them), with a normal-approximation
    95% interval from the per-population intervals (standard error = width / 3.92, the
    populations treated as independent, the fractions as fixed); ``beta``:
    :attr:`edwards.report.model.DemSection.beta` (each population's ``estimators``)."""
    num, var, tot = 0.0, 0.0, 0.0
    for z, e in beta.items():
        if z == "all" or z not in fraction:
            continue
        est = _estimators(e).get(estimator) or {}
        v, ci = finite(est.get("value")), est.get("ci95")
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


def _significant(dem: DemSection, verdicts: Mapping | None) -> list[str]:
    if verdicts and verdicts.get("significant") is not None:
        return list(verdicts["significant"])
    return V.significant_z(dem.Z_count)


def _isostatic_row(mz, mz_ci, n, z_reference: Mapping | None) -> ClaimRow:
    """The DEM's interior <Z> against the isostatic 4 of the claim <beta> = <Z> iff <Z> = 4:
    against 4 + A p^a at the scene's pressure when the pressure study has run
    (``z_reference``: :func:`edwards.stats.scaling.reference`; agrees when it lies inside the
    DEM's 95% interval, close within half the width of its own interval), else against 4 with
    no finite-pressure reference (and the row says so)."""
    if not z_reference:
        return _row(
            "mean_beta",
            "DEM",
            "<Z> of non-rattlers against 4 (isostatic; no "
            "finite-pressure reference: the pressure study has not run)",
            4.0,
            mz,
            mz_ci,
            n=n,
            population="all",
            verdict=V.value_verdict(4.0, mz, mz_ci),
        )
    ref, (lo, hi) = z_reference["value"], z_reference["ci"]
    a, (a_lo, a_hi) = z_reference["a"], z_reference["a_ci"]
    span = (
        f"fitted over p = {z_reference['pressures']}"
        if z_reference.get("pressures")
        else "fitted by the pressure study"
    )
    quantity = (
        f"<Z> of non-rattlers against 4 + A p^a at p = {z_reference['pressure']:g} "
        f"(finite-pressure reference of the pressure study, {span}: a = {a:.3f} "
        f"[{a_lo:.3f}, {a_hi:.3f}], reference [{lo:.4f}, {hi:.4f}]; 4 at p -> 0)"
    )
    verdict = V.value_verdict(
        ref,
        mz,
        mz_ci,
        scale=hi - lo,
        scale_source="the width of the reference's 95% interval",
        claimed="finite-pressure reference",
    )
    return _row(
        "mean_beta", "DEM", quantity, ref, mz, mz_ci, n=n, population="all", verdict=verdict
    )


def _dem_rows(
    dem: DemSection, verdicts: Mapping | None, z_reference: Mapping | None = None
) -> list[ClaimRow]:
    rows = []
    sig, beta = dem.sigma, dem.beta
    signif = _significant(dem, verdicts)

    def n(entries, z):
        return (entries.get(z) or {}).get("n")

    rows += _sigma_rows(
        "sigma_dem",
        "DEM",
        _dem_sigma(sig.get("all")),
        n(sig, "all"),
        paper.SIGMA,
        "all",
        counts=True,
        form_verdict=_fit(verdicts, "sigma_form", "all"),
        sd_sc=sd_scale(sig, "all", signif),
    )
    for z in Z_KEYS:
        rows += _sigma_rows(
            "sigma_by_z",
            "DEM",
            _dem_sigma(sig.get(z)),
            n(sig, z),
            paper.sigma(z),
            f"Z = {z}",
            counts=True,
            form_verdict=_fit(verdicts, "sigma_form", z),
            sd_sc=sd_scale(sig, z, signif),
        )
    for z in Z_KEYS:
        rows.append(
            _beta_row(
                "beta_by_z",
                "DEM",
                _estimators(beta.get(z)),
                n(beta, z),
                paper.beta(z),
                f"Z = {z}",
                "mle",
                counts=True,
                verdict=_fit(verdicts, "beta_form", z),
            )
        )
    mz, mz_ci = dem.mean_Z_nonrattler, dem.mean_Z_ci95
    mb, mb_ci = mean_beta(beta, dem.Z_fraction)
    rows.append(
        _row(
            "mean_beta",
            "DEM",
            "<beta> = sum_Z x_Z beta_Z (mle) against <Z>",
            mz,
            mb,
            mb_ci,
            n=dem.n_nonrattlers,
            population="all",
            headline="mle",
            verdict=V.value_verdict(mz, mb, mb_ci) if mz is not None else None,
        )
    )
    rows.append(_isostatic_row(mz, mz_ci, dem.n_nonrattlers, z_reference))
    frac, cnt = dem.Z_fraction, dem.Z_count
    small = [z for z in Z_KEYS if float(frac.get(z, 0.0)) < SIGNIFICANT_FRACTION]
    text = (
        "agrees ("
        + ", ".join(f"Z = {z}: {float(frac.get(z, 0.0)):.1%}" for z in Z_KEYS)
        + f"; each >= {SIGNIFICANT_FRACTION:.0%})"
        if not small
        else "disagrees (below 5%: Z = " + ", ".join(small) + ")"
    )
    rows.append(
        _row(
            "populations",
            "DEM",
            "fractions of Z = 3, 4, 5 among interior non-rattlers",
            SIGNIFICANT_FRACTION,
            min(float(frac.get(z, 0.0)) for z in Z_KEYS),
            estimates={f"Z = {z}": frac.get(z, 0.0) for z in Z_KEYS},
            n=sum(int(cnt.get(z, 0)) for z in Z_KEYS),
            population="Z = 3, 4, 5",
            verdict=V.Verdict(
                V.DISAGREES if small else V.AGREES,
                text,
                thresholds={"fraction": SIGNIFICANT_FRACTION},
                threshold_source="a population is significant above 5% of the grains",
            ),
        )
    )
    pf = dem.pf_features
    n_c = pf.get("n_contacts")
    rows.append(
        _row(
            "pf_zero",
            "DEM",
            "P_f(0) (f/<f>)",
            0.0,
            _value(pf.get("p0")),
            _ci(pf.get("p0")),
            n=n_c,
            verdict=V.sign_verdict(_value(pf.get("p0")), _ci(pf.get("p0")), +1),
        )
    )
    ts = pf.get("tail_slope")
    rows.append(
        _row(
            "tail",
            "DEM",
            "tail slope of f/<f> > 1.5 (mle)",
            0.0,
            _value(ts),
            _ci(ts),
            n=n_c,
            verdict=V.sign_verdict(_value(ts), _ci(ts), -1),
        )
    )
    dt = (verdicts or {}).get("dem_tail")
    rows.append(
        _row(
            "tail",
            "DEM",
            "form of the tail: curvature of ln P_f over f/<f> in "
            f"[{V.TAIL_RANGE[0]:g}, {V.TAIL_RANGE[1]:g}] (0: exponential)",
            0.0,
            None if not dt else dt.get("curvature"),
            None if not dt else dt.get("ci95"),
            n=None if not dt else dt.get("n_tail"),
            verdict=None if not dt else dt["verdict"],
        )
    )
    return rows


def _theory_rows(
    theory: Mapping[str, TheoryEntry],
    shapes: Mapping[str, Mapping],
    paper_mode: str | None,
    verdicts: Mapping | None,
    dem: DemSection,
) -> list[ClaimRow]:
    """Rows of the theory claims, for every mode (``theory``: {mode: TheoryEntry}); the paper's
    mode sets the summary."""
    rows = []
    signif = _significant(dem, verdicts)
    sd_sc = sd_scale(dem.sigma, "4", signif)
    scales = (verdicts or {}).get("shape_scale") or {}
    for mode, th in theory.items():
        src = f"theory ({mode})"
        counts = mode == paper_mode
        rows += _sigma_rows(
            "sigma_theory",
            src,
            _theory_sigma(th),
            None,
            paper.SIGMA,
            "Z = 4 (theory)",
            counts=counts,
            mode=mode,
            sd_sc=sd_sc,
            form_verdict=_fit(verdicts, "theory", mode, "sigma_form"),
        )
        rows.append(
            _beta_row(
                "beta_theory",
                src,
                _theory_values(th.beta),
                None,
                paper.BETA,
                "Z = 4 (theory)",
                _headline.headline("beta"),
                counts=counts,
                mode=mode,
                verdict=_fit(verdicts, "theory", mode, "beta_form"),
            )
        )
        feats = ((verdicts or {}).get("theory") or {}).get(mode, {}).get("features") or {}
        for cid, key, q in (
            ("pf_zero", "p0", "P_f(0) against the DEM's, like for like"),
            ("tail", "tail_slope", "tail slope against the DEM's, like for like"),
            ("tail", "tail_curvature", "tail curvature against the DEM's, like for like"),
        ):
            f = feats.get(key)
            value = (f or {}).get("theory")
            if f is None and key != "tail_curvature":
                value = finite(th.pf_features.get(key))
            rows.append(
                _row(
                    cid,
                    src,
                    f"{q} ({mode})",
                    None if not f else f["dem"],
                    value,
                    None if not f else f["dem_ci95"],
                    None,
                    counts=counts,
                    verdict=None if not f else f["verdict"],
                )
            )
        for name, d in (shapes.get(mode) or {}).items():
            sc = scales.get(name) or {}
            v = V.shape_verdict(
                d.get("l1"),
                d.get("ci95"),
                d.get("noise_floor"),
                sc.get("scale"),
                sc.get("source", ""),
                upper=d.get("noise_upper"),
                floor_source=V.SHAPE_FLOOR_SOURCE,
            )
            rows.append(
                _row(
                    "forms",
                    src,
                    f"L1({name}: theory {mode}, DEM)",
                    0.0,
                    d.get("l1"),
                    d.get("ci95"),
                    None,
                    n=d.get("n"),
                    population="all",
                    counts=counts,
                    verdict=v,
                )
            )
    return rows


def claims(
    dem: DemSection,
    theory: Mapping[str, TheoryEntry],
    *,
    shapes: Mapping | None = None,
    paper_mode: str | None = PAPER_MODE,
    verdicts: Mapping | None = None,
    anisotropic: bool = False,
    tolerance: float | None = None,
    z_reference: Mapping | None = None,
) -> list[ClaimRow]:
    """Every row of the claim table (:class:`edwards.report.model.ClaimRow`, in the order of
    :data:`CLAIMS`).

    ``dem``: the report's :class:`edwards.report.model.DemSection` (read: ``sigma`` and
    ``beta`` {population: {``estimators``: {estimator: {value, ci95}}, ``n``}}, ``Z_fraction``,
    ``Z_count``, ``mean_Z_nonrattler``, ``mean_Z_ci95``, ``n_nonrattlers``, ``pf_features``
    ({``p0``, ``tail_slope``: {value, ci95}}, ``n_contacts``)). ``theory``: {mode:
    :class:`edwards.report.model.TheoryEntry`} of the loading the paper discusses (isotropic;
    read: ``sigma``, ``beta`` {estimator: value}, ``pf_features``). ``shapes``: {mode:
    :func:`edwards.stats.distances.shape_distances`}.
    ``verdicts``: :func:`edwards.report.verdicts.report_verdicts` (the fit claims, the tail's form,
    the like-for-like features and the shape scales; without it those rows are ``not
    judged``). ``anisotropic``: the loading is not isotropic; rows of :data:`ISOTROPIC_CLAIMS`
    get the verdict ``not applicable`` and do not count. ``tolerance``: unused (kept for old
    callers; no verdict of the paper's claims uses a fixed tolerance). ``z_reference``: the
    finite-pressure reference of <Z> (:func:`edwards.stats.scaling.reference`; None: the
    pressure study has not run).
    """
    rows = _dem_rows(dem, verdicts, z_reference)
    rows += _theory_rows(theory, shapes or {}, paper_mode, verdicts, dem)
    if anisotropic:
        code, text = NOT_APPLICABLE
        rows = [
            dataclasses.replace(
                r, counts=False, verdict=dataclasses.replace(r.verdict, code=code, text=text)
            )
            if r.claim_id in ISOTROPIC_CLAIMS
            else r
            for r in rows
        ]
    order = list(CLAIMS)
    return sorted(rows, key=lambda r: order.index(r.claim_id))


# ----------------------------------------------------------------------------- beyond
def beyond_rows(
    dem: DemSection, theory: Mapping[str, TheoryEntry], tolerance: float | None = None
) -> list[dict]:
    """Comparisons the paper does not make: beta = 5 for the DEM P_t of all grains, and the
    theory against the DEM's Z = 4 grains (the theory's own fabric) estimator by estimator.

    Rows: {``quantity``, ``estimator``, ``dem`` {value, ci95}, ``theory`` {mode: value},
    ``verdicts`` {mode: code}}: the theory's value judged against the DEM's interval
    (:func:`edwards.report.verdicts.value_verdict`, no scale: agrees or disagrees). ``tolerance``:
    unused."""
    out = []
    b_all = _estimators(dem.beta.get("all"))
    out.append(
        {
            "quantity": "beta of the DEM P_t of all grains against 5 (eq. 5 is the "
            "theory's value, not a claim about the DEM)",
            "estimator": "mle",
            "dem": b_all.get("mle"),
            "theory": {},
            "verdicts": {
                "paper 5": V.value_verdict(
                    paper.BETA, _value(b_all.get("mle")), _ci(b_all.get("mle"))
                ).code
            },
        }
    )
    of_theory = {
        m: {"sigma": _theory_sigma(t), "beta": _theory_values(t.beta)} for m, t in theory.items()
    }
    for q, d4 in (
        ("sigma", _dem_sigma(dem.sigma.get("4"))),
        ("beta", _estimators(dem.beta.get("4"))),
    ):
        for est, e in d4.items():
            if not isinstance(e, Mapping) or "value" not in e:
                continue
            th = {m: _value(t[q].get(est)) for m, t in of_theory.items()}
            out.append(
                {
                    "quantity": f"{q} (Z = 4)",
                    "estimator": est,
                    "dem": dict(e),
                    "theory": th,
                    # the theory's value in the role of the claim, the DEM's estimate
                    # with its interval in the role of the measurement
                    "verdicts": {
                        m: V.value_verdict(v, _value(e), _ci(e)).code
                        if finite(v) is not None
                        else V.NOT_JUDGED
                        for m, v in th.items()
                    },
                }
            )
    return out


# ----------------------------------------------------------------------------- summary
_RANK = {code: i for i, code in enumerate(V.CODES)}


def claim_verdicts(rows: Sequence[ClaimRow]) -> dict[str, dict[str, str]]:
    """{claim_id: {reading: verdict}}: each claim once (per reading of sigma), the worst
    verdict over its counted rows (populations), ignoring rows that do not count (modes other
    than the paper's)."""
    out: dict[str, dict[str, str]] = {}
    for r in rows:
        if not r.counts:
            continue
        reading = r.reading or "-"
        cur = out.setdefault(r.claim_id, {}).get(reading)
        if cur is None or _RANK[r.verdict.code] > _RANK[cur]:
            out[r.claim_id][reading] = r.verdict.code
    return out


#: The readings of a claim in the order the summary states them: the paper's first.
READING_ORDER = ("form", "sd", "-")
READING_NAMES = {
    "form": "read as the parameter of the paper's form (the paper's reading)",
    "sd": "read as the standard deviation of s",
}


def _paper_reading(verdicts: Mapping[str, str]) -> str:
    return next(k for k in READING_ORDER if k in verdicts)


def _reading_text(claim_id: str, verdicts: Mapping[str, str]) -> str:
    name = CLAIMS[claim_id][0]
    if set(verdicts) <= {"-"}:
        return name
    parts = [f"{READING_NAMES.get(k, k)}: {verdicts[k]}" for k in READING_ORDER if k in verdicts]
    return f"{name} ({'; '.join(parts)})"


def summary(rows: Sequence[ClaimRow], paper_mode: str | None = PAPER_MODE) -> str:
    """Plain sentences: what reproduces, what is close, what does not. A claim with two
    readings is filed under the verdict of the paper's reading and both verdicts are stated,
    the paper's first; the better one is never picked."""
    cv = claim_verdicts(rows)
    groups = {c: [] for c in (*V.JUDGED, V.NOT_JUDGED)}
    for cid, verdicts in cv.items():
        groups[verdicts[_paper_reading(verdicts)]].append(_reading_text(cid, verdicts))
    n = len(cv)
    k = len(groups[V.AGREES])
    s = [
        f"Of the paper's {n} claims tested here (the theory being the paper's "
        f"{paper_mode} solution), {k} {'reproduces' if k == 1 else 'reproduce'} within noise"
        + (": " + "; ".join(groups[V.AGREES]) if groups[V.AGREES] else "")
        + "."
    ]
    if groups[V.CLOSE]:
        k = len(groups[V.CLOSE])
        s.append(
            f"{k} {'is' if k == 1 else 'are'} not within noise (the paper's form fits "
            "resolvably worse than the best form of its family, or the family itself "
            "misses the data; a number outside its interval) but nearer the population "
            "than half the distance to its neighbouring population: "
            + "; ".join(groups[V.CLOSE])
            + "."
        )
    if groups[V.DISAGREES]:
        s.append(
            f"{len(groups[V.DISAGREES])} "
            f"{'does' if len(groups[V.DISAGREES]) == 1 else 'do'} not reproduce: "
            + "; ".join(groups[V.DISAGREES])
            + "."
        )
    if groups[V.NOT_JUDGED]:
        s.append("Not judged (no estimate): " + "; ".join(groups[V.NOT_JUDGED]) + ".")
    na = [
        c
        for c in CLAIMS
        if any(r.claim_id == c and r.verdict.code == V.NOT_APPLICABLE for r in rows)
    ]
    if na:
        s.append(
            "Not applicable to an anisotropic loading (shown, not judged): "
            + "; ".join(CLAIMS[c][0] for c in na)
            + "."
        )
    return " ".join(s)
