r"""Verdicts a referee would accept: fit claims tested as fits, every threshold from the data.

A claim of the paper that "a form with the paper's parameter fits a population" is tested as a
fit, not as a parameter value; a claim that two densities agree is judged against the scale
that separates the DEM's own populations. Every verdict is a :class:`Verdict`: its code, its
text, the distances it used, the thresholds it compared them with and where each threshold
came from (:attr:`Verdict.threshold_source`).

Distances
---------
The primary distance is L1 between densities on fixed bins,
:math:`L_1(p, q) = \sum_b |p_b - q_b|\Delta_b \in [0, 2]` (:func:`edwards.stats.l1.l1_distance`;
bins :data:`edwards.stats.fits.S_BINS` for :math:`P_s`, :data:`edwards.stats.fits.T_BINS` for
:math:`P_t`
in units of the population's mean t). The Kolmogorov-Smirnov distance of samples to the form
is shown beside it (:func:`ks_distance`) and never changes a verdict. The best form of a family
is its maximum-likelihood member (the primary estimator, declared here; the other estimators of
:mod:`edwards.stats.fits` are shown by the report and never widen a verdict).

Thresholds
----------
* **Noise floor** :math:`N` (:func:`noise_floor`, :func:`edwards.stats.noise.noise_floor`): the
  mean over every split of the population's packings into two halves (35 for 8 packings) of
  the L1 distance between the halves' densities, each corrected to the full sample (times
  :math:`(n/n_A + n/n_B)^{-1/2}`, 1/2 for equal halves): the expected L1 between the
  population's density and its law. The **upper noise** :math:`N_{97.5}`: :math:`N` times the
  97.5th percentile of the null distribution of that L1 in units of its mean
  (:func:`edwards.stats.noise.noise_quantile`), the largest distance pure noise gives. For the
  theory (one deterministic solve) the floor is that of the DEM population it is compared with:
  the resolution of the data against which the paper judged it.
* **Physical scale** :math:`S`: the distance to the neighbouring population. For a DEM Z
  population, the smallest L1 distance between its density and that of a neighbouring
  significant Z population (Z +- 1), measured; for a population without measured neighbours
  (all grains, the theory), the smallest L1 distance between the paper's form and the forms of
  the paper's neighbouring parameters (sigma = 1/(Z +- 1); beta +- 2, the step of
  beta = 2Z - 4). For a single number (the standard deviation of s), the smallest gap between
  the measured values of neighbouring Z populations.

Rules
-----
Fit claim (:func:`fit_verdict`, :func:`density_fit_verdict`; distances
:func:`edwards.stats.excess.fit_distances`): :math:`D_p` the L1 of the population to the form
with the paper's parameter, :math:`D_b` to the best form (the family's misfit), the excess
:math:`E = D_p - D_b` and the separation of the two forms :math:`\Delta`, each with its 95%
bootstrap interval over packings (every replicate renormalised, rebinned and refitted):

* ``agrees`` ("fits perfectly") -- :math:`E`'s interval contains 0 (the paper's form fits as
  well as the best), :math:`D_b \le N_{97.5}` (the family fits the data within noise) and
  :math:`E`'s upper end :math:`\le S/2` (the data resolve the neighbour);
* ``close`` -- not so, but :math:`\Delta`'s interval lies within :math:`S/2`: the best form is
  nearer the paper's form than half-way to the neighbour; the text says which part failed
  (:math:`E > 0` resolved, or the family misses the data);
* ``not judged`` -- :math:`E`'s interval contains 0 and the family fits, but the interval
  reaches beyond :math:`S/2` (unresolved);
* ``disagrees`` -- otherwise.

:math:`|E| \le \Delta` (triangle inequality): a family that misses the data lowers :math:`E`
(both forms miss it alike) but not :math:`\Delta`, so the misfit cannot buy an ``agrees`` or a
``close``. The theory is judged by the same rule: its distances are exact, their intervals the
exact value plus the offsets of the DEM population's intervals (:func:`resolution_of`), so a
theory whose best sigma is 0.297 and a DEM population whose best sigma is 0.299 get one verdict.

Shape claim (:func:`shape_verdict`, theory against DEM): ``agrees`` when L1
:math:`\le N_{97.5}` (the rule of the family's misfit: a distance of data to a curve within
noise); ``close`` when L1 :math:`\le S/2`; else ``disagrees``.

Number against the paper's (:func:`value_verdict`): ``agrees`` inside the 95% interval;
``close`` within :math:`S/2` of the paper's value (when a scale exists); else ``disagrees``.

Theory against DEM, like for like (:func:`feature_comparison`): :math:`P_f(0)`, the tail slope
(the one definition, :func:`edwards.stats.fits.density_features`) and the tail's curvature
(:func:`tail_curvature`) of the DEM's samples binned on the theory's own edges, with bootstrap
intervals over packings; the theory's value ``agrees`` inside the DEM's interval, else
``disagrees`` with the relative difference stated.

Tail form (:func:`tail_form_verdict`): is :math:`\ln P_f` straight (exponential) over
:data:`TAIL_RANGE`? A Poisson maximum-likelihood fit of :math:`\ln P = a + b x + c x^2` to the
bin counts; ``agrees`` (exponential) when the 95% bootstrap interval of the curvature :math:`c`
contains 0, else ``disagrees`` with the local slopes at both ends of the range.

Every function takes samples (with optional weights and packing ids) or densities on bins and
returns a :class:`Verdict`; :meth:`Verdict.as_dict` is JSON through
:func:`edwards.report.model.to_json`. Seeds are explicit.

Public API: :class:`Verdict`, :class:`Sample` (:mod:`edwards.stats.populations`), :data:`FAMILIES`;
:func:`fit_verdict` (samples),
:func:`density_fit_verdict` (a density), :func:`shape_verdict`, :func:`theory_vs_population`
(a theory density against a DEM Z population, e.g. a theory solved per coordination number),
:func:`value_verdict`, :func:`sign_verdict`, :func:`tail_form` / :func:`tail_form_verdict`,
:func:`feature_comparison`; the scales :func:`noise_floor`, :func:`population_distance`,
:func:`form_scale`; the DEM's populations :func:`edwards.stats.populations.dem_samples`; everything
the report needs at
once, :func:`report_verdicts`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
from scipy import special

from ..stats import bootstrap, fits
from ..stats import excess as _excess
from ..stats import noise as _noise
from ..stats.noise import NoiseFloor
from ..stats.populations import Sample, dem_samples  # noqa: F401  (the populations, re-exported)
from ..base import paper
from ..base.numbers import finite
from ..stats.distances import SHAPE_NAMES as _SHAPE_NAMES
from ..stats.distances import component_of, l1_distance, rebin_density

#: Primary distance of every fit and shape verdict (the Kolmogorov-Smirnov distance is shown).
PRIMARY_DISTANCE = "l1"
#: Range (f/<f>) over which the tail's form is tested, and its bins.
TAIL_RANGE = (fits.TAIL_START, 5.0)
TAIL_FORM_EDGES = np.arange(TAIL_RANGE[0], TAIL_RANGE[1] + 1e-9, 0.25)
#: Bootstrap replicates of the like-for-like features and of the tail form (default).
N_BOOTSTRAP = 200

AGREES, CLOSE, DISAGREES, NOT_JUDGED = "agrees", "close", "disagrees", "not judged"
#: A claim shown but not judged: one that assumes isotropy on an anisotropic loading.
NOT_APPLICABLE = "not applicable"
#: Every verdict code, from the best to the worst (the order in which a claim's verdict
#: over its rows is the worst; :func:`edwards.report.claims.claim_verdicts`).
CODES = (AGREES, CLOSE, DISAGREES, NOT_JUDGED, NOT_APPLICABLE)
#: The codes that judge (counted in a summary), in that order.
JUDGED = (AGREES, CLOSE, DISAGREES)


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One verdict: ``code`` (agrees / close / disagrees / not judged), ``text`` (the report's
    words), ``distances`` {name: value}, ``thresholds`` {name: value}, ``threshold_source``
    (where each threshold came from, in words) and ``parameters`` {name: value} (e.g. the
    paper's and the best form's parameter)."""

    code: str
    text: str
    distances: Mapping = dataclasses.field(default_factory=dict)
    thresholds: Mapping = dataclasses.field(default_factory=dict)
    threshold_source: str = ""
    parameters: Mapping = dataclasses.field(default_factory=dict)

    def as_dict(self) -> dict:
        """{``verdict``, ``verdict_text``, ``distances``, ``thresholds``,
        ``threshold_source``, ``parameters``} with the numbers as they are (intervals as
        lists); :func:`edwards.report.model.to_json` makes it JSON."""

        def seq(v):
            return list(v) if isinstance(v, tuple) else v

        return {
            "verdict": self.code,
            "verdict_text": self.text,
            "distances": {k: seq(v) for k, v in self.distances.items()},
            "thresholds": {k: seq(v) for k, v in self.thresholds.items()},
            "threshold_source": self.threshold_source,
            "parameters": {k: seq(v) for k, v in self.parameters.items()},
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "Verdict":
        """The verdict of its :meth:`as_dict` mapping (missing parts empty)."""
        return cls(
            d["verdict"],
            d["verdict_text"],
            dict(d.get("distances") or {}),
            dict(d.get("thresholds") or {}),
            d.get("threshold_source") or "",
            dict(d.get("parameters") or {}),
        )


def not_judged(why: str) -> Verdict:
    return Verdict(NOT_JUDGED, f"not judged ({why})")


# ----------------------------------------------------------------------------- families
class Family(NamedTuple):
    """A one-parameter form of the paper: ``name``, ``parameter``, fixed ``edges`` of its L1
    distance, the form averaged over bins ``bin_average(edges, p)``, its CDF ``cdf(x, p)``,
    the maximum-likelihood fit ``fit(x, w) -> Fit`` and the samples' units ``normalise(x, w)``
    (t in units of its weighted mean; s as it is)."""

    name: str
    parameter: str
    edges: np.ndarray
    bin_average: callable
    cdf: callable
    fit: callable
    normalise: callable


_S_FINE = np.linspace(-1.0, 1.0, 4001)


def _ps_cdf(x, sigma):
    edges = _S_FINE
    mass = fits.ps_bin_average(edges, sigma) * np.diff(edges)
    cdf = np.concatenate([[0.0], np.cumsum(mass)])
    return np.interp(x, edges, cdf / cdf[-1])


def _wmean(x, w):
    return float(np.mean(x)) if w is None else float(np.sum(w * x) / np.sum(w))


FAMILIES = {
    "P_s": Family(
        "P_s",
        "sigma",
        fits.S_BINS,
        fits.ps_bin_average,
        _ps_cdf,
        lambda x, w: fits.fit_sigma(x, w, "mle"),
        lambda x, w: x,
    ),
    "P_t": Family(
        "P_t",
        "beta",
        fits.T_BINS,
        fits.pt_bin_average,
        lambda x, b: special.gammainc(b, b * np.maximum(x, 0.0)),
        lambda x, w: fits.fit_beta(x, w, "mle"),
        lambda x, w: x / _wmean(x, w),
    ),
}


def _family(f) -> Family:
    if isinstance(f, Family):
        return f
    if f not in FAMILIES:
        raise ValueError(f"family {f!r}: choose from {sorted(FAMILIES)}")
    return FAMILIES[f]


# ----------------------------------------------------------------------------- distances
def ks_distance(x, cdf, weights=None) -> float:
    """Kolmogorov-Smirnov distance sup |F_n - F| of (weighted) samples ``x`` (n,) to a CDF
    (a callable of an array)."""
    x = np.asarray(x, dtype=np.float64)
    w = np.ones(x.size) if weights is None else np.asarray(weights, dtype=np.float64)
    o = np.argsort(x, kind="stable")
    xs, ws = x[o], w[o] / w.sum()
    hi = np.cumsum(ws)
    lo = hi - ws
    f = cdf(xs)
    return float(max(np.max(hi - f), np.max(f - lo)))


def noise_floor(sample: Sample, edges, normalise=None, seed: int = 0) -> NoiseFloor:
    """The noise floor of ``sample``'s density on ``edges`` (each half in its own units,
    ``normalise(x, w)``, e.g. t/<t>): :func:`edwards.stats.noise.noise_floor`, the mean over
    the splits of the packings into halves corrected to the full sample, with its upper
    value; ``numpy.random.default_rng(seed)``."""
    return _noise.noise_floor(
        sample.values,
        edges,
        groups=sample.groups,
        weights=sample.weights,
        normalise=normalise,
        rng=np.random.default_rng(seed),
    )


def population_distance(a: Sample, b: Sample, edges, normalise=None) -> float:
    """L1 distance between the densities of two populations on ``edges`` (each in its own
    units, ``normalise``)."""
    norm = normalise or (lambda v, u: v)
    d = [
        fits.density(norm(np.asarray(s.values, float), s.weights), edges, s.weights) for s in (a, b)
    ]
    return l1_distance(d[0], d[1], edges)


def form_scale(family, paper: float, neighbour_params: Sequence[float]) -> float | None:
    """Smallest L1 distance between the form at ``paper`` and the forms at the neighbouring
    parameters (on the family's edges); None without neighbours."""
    fam = _family(family)
    e = fam.edges
    ref = fam.bin_average(e, paper)
    ds = [l1_distance(ref, fam.bin_average(e, q), e) for q in neighbour_params]
    return min(ds) if ds else None


# ----------------------------------------------------------------------------- the rules
def _g(v) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:.3g}"


def _fit_rule(
    point: Mapping,
    ci: Mapping,
    floor,
    scale,
    *,
    paper,
    parameter,
    floor_src,
    scale_src,
    ks=None,
    resolution: str = "",
) -> Verdict:
    """The fit rule of the module docstring from the distances ``point`` / ``ci``
    (:class:`edwards.stats.excess.FitDistances`), the floor (``value``, ``upper``) and the
    neighbour scale."""
    E, d_b, d_p, sep, best = (
        point[k] for k in ("excess", "best", "paper", "separation", "parameter")
    )
    e_ci = ci.get("excess") or [E, E]
    s_ci = ci.get("separation") or [sep, sep]
    half = None if scale is None else scale / 2
    misfit = d_b > floor.upper
    zero = e_ci[0] <= 0.0
    resolved = half is None or e_ci[1] <= half
    head = (
        f"excess E {_g(E)} [{_g(e_ci[0])}, {_g(e_ci[1])}] (L1 to the paper's form "
        f"{parameter} = {paper:.4g} {_g(d_p)}, to the best form {parameter} = {_g(best)} "
        f"{_g(d_b)}); separation of the forms {_g(sep)} [{_g(s_ci[0])}, {_g(s_ci[1])}]"
    )
    fam = (
        f"the family fits the data within noise (best form {_g(d_b)} <= upper noise "
        f"{_g(floor.upper)})"
        if not misfit
        else f"the family misses the data (best form {_g(d_b)} from it > upper noise "
        f"{_g(floor.upper)}, floor {_g(floor.value)})"
    )
    exc = (
        "E's interval lies below 0: the paper's form fits the data better than the "
        "maximum-likelihood form"
        if e_ci[1] < 0
        else "E's interval contains 0"
        if zero
        else "E's interval excludes 0: the paper's form fits worse than the best"
    )
    near = (
        "no neighbour scale"
        if half is None
        else f"the separation's interval {'within' if s_ci[1] <= half else 'reaches beyond'} "
        f"half the neighbour scale {_g(half)}"
    )
    if zero and not misfit and resolved:
        code = AGREES
        rule = f"the paper's form fits as well as the best form and {fam}: {head}; {exc}" + (
            "" if half is None else f", its upper end <= half the neighbour scale {_g(half)}"
        )
    elif half is not None and s_ci[1] <= half:
        code, rule = CLOSE, f"{exc}; {fam}; {near}: {head}"
    elif zero and not misfit:
        code, rule = (
            NOT_JUDGED,
            (f"unresolved: {exc} but its upper end > half the neighbour scale {_g(half)}: {head}"),
        )
    else:
        code, rule = DISAGREES, f"{exc}; {fam}; {near}: {head}"
    dist = {
        "paper": d_p,
        "best": d_b,
        "excess": E,
        "separation": sep,
        "excess_ci95": list(e_ci),
        "separation_ci95": list(s_ci),
    }
    if ks is not None:
        dist.update({"ks_paper": ks[0], "ks_best": ks[1]})
    return Verdict(
        code,
        f"{code} ({rule}{resolution})",
        dist,
        {
            "noise_floor": floor.value,
            "noise_upper": floor.upper,
            "half_scale": half,
            "scale": scale,
        },
        f"noise floor: {floor_src}; scale: {scale_src}",
        {"paper": paper, "best": best},
    )


def _best(fam: Family):
    def fit(x, w):
        f = fam.fit(x, w)
        return f.value if f.fitted else float("nan")

    return fit


def fit_verdict(
    sample: Sample,
    family,
    paper: float,
    *,
    neighbours: Mapping[str, Sample] | None = None,
    neighbour_params: Sequence[float] = (),
    seed: int = 0,
    min_samples: int = 20,
    n_bootstrap: int = N_BOOTSTRAP,
) -> Verdict:
    """Does the form with the paper's parameter fit this population as well as the best form
    of its family, and does the family fit it? (the rule of the module docstring).

    ``sample``: the population (values in any units: ``family.normalise`` puts them in the
    form's); ``family``: "P_s" or "P_t" (or a :class:`Family`); ``paper``: the paper's
    parameter; ``neighbours``: {label: Sample} of the neighbouring populations (the scale, when
    given), else ``neighbour_params`` (the paper's parameters of the neighbours); the
    intervals: ``n_bootstrap`` replicates over packings from ``default_rng(seed)``.
    """
    fam = _family(family)
    x = np.asarray(sample.values, dtype=np.float64)
    w = sample.weights
    if x.size < min_samples:
        return not_judged(f"n = {x.size} < {min_samples}")
    fit = fam.fit(x, w)
    if not fit.fitted:
        return not_judged(f"best form {fit.status}")
    fd = fit_distances(sample, fam, paper, n_bootstrap=n_bootstrap, seed=seed)
    floor = noise_floor(sample, fam.edges, fam.normalise, seed)
    xn = fam.normalise(x, w)
    ks = (
        ks_distance(xn, lambda v: fam.cdf(v, paper), w),
        ks_distance(xn, lambda v: fam.cdf(v, fit.value), w),
    )
    if neighbours:
        ds = {
            k: population_distance(sample, s, fam.edges, fam.normalise)
            for k, s in neighbours.items()
        }
        lab = min(ds, key=ds.get)
        scale, src = ds[lab], f"L1 to the neighbouring population {lab}"
    else:
        scale = form_scale(fam, paper, neighbour_params)
        src = (
            (
                "L1 between the paper's form and the forms at the neighbouring parameters "
                + ", ".join(f"{q:.4g}" for q in neighbour_params)
            )
            if scale is not None
            else "none"
        )
    return _fit_rule(
        fd.point,
        fd.ci95,
        floor,
        scale,
        paper=paper,
        parameter=fam.parameter,
        ks=ks,
        scale_src=src,
        floor_src=floor.source(),
    )


def fit_distances(
    sample: Sample, family, paper: float, *, n_bootstrap: int = N_BOOTSTRAP, seed: int = 0
):
    """:func:`edwards.stats.excess.fit_distances` of a population against the family's form
    at ``paper`` (its maximum-likelihood best form; intervals over packings,
    ``default_rng(seed)``)."""
    fam = _family(family)
    return _excess.fit_distances(
        sample.values,
        fam.edges,
        form=fam.bin_average,
        fit=_best(fam),
        paper=paper,
        groups=sample.groups,
        weights=sample.weights,
        normalise=fam.normalise,
        n_bootstrap=n_bootstrap,
        rng=np.random.default_rng(seed),
    )


def density_fit_verdict(
    density,
    edges,
    family,
    paper: float,
    best: float,
    *,
    floor,
    floor_source: str,
    neighbour_params: Sequence[float] = (),
    scale: float | None = None,
    scale_source: str | None = None,
    resolution=None,
    resolution_source: str = "",
) -> Verdict:
    """:func:`fit_verdict` for a density on bins (the theory), under the same rule: ``density``
    (B,) on ``edges`` (B+1,) is moved onto the family's edges
    (:func:`edwards.stats.distances.rebin_density`; ``P_t`` densities in units of their mean),
    ``best`` is the family's best parameter for it (the theory's maximum-likelihood fit),
    ``floor`` the noise floor of the data it is judged at (a :class:`NoiseFloor` or a
    number, then also its upper value; the DEM population's, named in ``floor_source``);
    ``resolution``: {``excess``, ``separation``: (low - point, high - point)}, the offsets of
    that DEM population's 95% intervals, which the theory's exact distances borrow (the
    resolution of the data; None: degenerate intervals); the scale is ``scale`` if given,
    else the forms at ``neighbour_params``."""
    fam = _family(family)
    if floor is None:
        return not_judged("no noise floor")
    if best is None or not math.isfinite(best):
        return not_judged("best form not fitted")
    if not hasattr(floor, "upper"):
        floor = _noise.NoiseFloor(
            float(floor), float(floor), float(floor), (float(floor), float(floor)), 1.0, 0, "given"
        )
    d = rebin_density(density, edges, fam.edges)
    point = _excess.distances_of(d, fam.edges, fam.bin_average, paper, best)
    ci = {}
    for k in ("excess", "separation"):
        off = (resolution or {}).get(k)
        ci[k] = (
            [point[k], point[k]]
            if off is None or None in off
            else [point[k] + off[0], point[k] + off[1]]
        )
    if scale is None:
        scale = form_scale(fam, paper, neighbour_params)
        scale_source = (
            "L1 between the paper's form and the forms at the neighbouring "
            "parameters " + ", ".join(f"{q:.4g}" for q in neighbour_params)
            if scale is not None
            else "none"
        )
    note = (
        f"; intervals: the exact distances with the offsets of {resolution_source}"
        if resolution
        else "; no sampling noise: intervals degenerate"
    )
    return _fit_rule(
        point,
        ci,
        floor,
        scale,
        paper=paper,
        parameter=fam.parameter,
        floor_src=floor_source,
        scale_src=scale_source or "none",
        resolution=note,
    )


def resolution_of(fd) -> dict:
    """{``excess``, ``separation``: (low - point, high - point)} of a DEM population's fit
    distances (:func:`fit_distances`): the resolution a theory's exact distances borrow."""
    out = {}
    for k in ("excess", "separation"):
        c, v = fd.ci95.get(k), fd.point.get(k)
        out[k] = None if c is None or v is None or not math.isfinite(v) else (c[0] - v, c[1] - v)
    return out


#: The floor of the shape distances (:func:`edwards.stats.distances.shape_distances`).
SHAPE_FLOOR_SOURCE = (
    "mean over the splits of the DEM's packings into halves of the L1 "
    "between the halves, corrected to the full sample, on the theory's bins"
)


def shape_verdict(
    l1: float | None,
    ci=None,
    floor: float | None = None,
    scale: float | None = None,
    scale_source: str = "",
    floor_source: str = "the DEM's packings split into halves",
    upper: float | None = None,
) -> Verdict:
    """Theory against a DEM population: ``l1`` (its 95% interval ``ci``, shown), the DEM's
    noise floor and its upper value ``upper`` (default: the floor) and the scale (the L1
    distance between the DEM population and its neighbour). The rule of a distance of data
    to a curve, the same as the family's misfit of a fit claim: ``agrees`` when the L1 is not
    above the upper noise; ``close`` when it is within half the scale; else ``disagrees``."""
    if l1 is None or not math.isfinite(l1):
        return not_judged("no distance")
    up = floor if upper is None else upper
    th = {
        "noise_floor": floor,
        "noise_upper": up,
        "half_scale": None if scale is None else scale / 2,
        "scale": scale,
    }
    src = f"noise floor: {floor_source}; scale: {scale_source or 'none'}"
    lo = ci[0] if ci else l1
    if up is not None and l1 <= up:
        code, why = (
            AGREES,
            (f"L1 {_g(l1)} not above the DEM's upper noise {_g(up)} (floor {_g(floor)})"),
        )
    elif scale is not None and l1 <= scale / 2:
        code, why = (
            CLOSE,
            (
                f"L1 {_g(l1)} above the upper noise {_g(up)} but within half "
                f"the distance to the neighbouring population, {_g(scale / 2)}"
            ),
        )
    else:
        code, why = (
            DISAGREES,
            (
                f"L1 {_g(l1)} above the upper noise {_g(up)}"
                + (
                    f" and half the distance to the neighbouring population {_g(scale / 2)}"
                    if scale is not None
                    else ""
                )
            ),
        )
    return Verdict(code, f"{code} ({why})", {"l1": l1, "l1_low": lo}, th, src)


def value_verdict(
    paper: float,
    value,
    ci=None,
    *,
    scale: float | None = None,
    scale_source: str = "",
    claimed: str = "paper's value",
) -> Verdict:
    """A number against the paper's: inside the 95% interval ``ci`` (agrees), within half the
    ``scale`` (close), else disagrees. No other estimator widens it. ``claimed`` names the
    number in the role of the paper's in the text (e.g. "theory's value")."""
    v = None if value is None else float(value)
    if v is None or not math.isfinite(v):
        return not_judged("no estimate")
    has_ci = ci is not None and all(c is not None and math.isfinite(c) for c in ci)
    th = {
        "ci95": list(ci) if has_ci else None,
        "half_scale": None if scale is None else scale / 2,
        "scale": scale,
    }
    src = ("95% bootstrap interval" if has_ci else "no interval") + (
        f"; scale: {scale_source}" if scale is not None else ""
    )
    where = f"outside the 95% interval [{ci[0]:.4g}, {ci[1]:.4g}]" if has_ci else "no interval"
    if has_ci and ci[0] <= paper <= ci[1]:
        return Verdict(
            AGREES,
            f"agrees ({claimed} inside the 95% interval [{ci[0]:.4g}, {ci[1]:.4g}])",
            {},
            th,
            src,
        )
    diff = v - paper
    rel = f"{diff / abs(paper):+.1%}" if paper else f"{diff:+.3g}"
    if scale is not None and abs(diff) <= scale / 2:
        return Verdict(
            CLOSE,
            f"close ({rel}; {where}; within half the scale {scale / 2:.3g}: {scale_source})",
            {},
            th,
            src,
        )
    return Verdict(
        DISAGREES,
        f"disagrees ({rel}; {where}"
        + (f"; beyond half the scale {scale / 2:.3g}: {scale_source}" if scale is not None else "")
        + ")",
        {},
        th,
        src,
    )


def sign_verdict(value, ci=None, sign: int = +1) -> Verdict:
    """The sign of a number (P_f(0) > 0: ``sign`` +1; a decaying tail: -1): agrees when the
    95% interval lies on that side of 0 (or, without an interval, the value does)."""
    v = None if value is None else float(value)
    if v is None or not math.isfinite(v):
        return not_judged("no estimate")
    side = "above" if sign > 0 else "below"
    if ci is not None and None not in ci:
        ok = ci[0] > 0 if sign > 0 else ci[1] < 0
        return Verdict(
            AGREES if ok else DISAGREES,
            f"agrees (95% interval {side} 0)"
            if ok
            else f"disagrees (95% interval [{ci[0]:.3g}, {ci[1]:.3g}] includes 0)",
            {},
            {"ci95": list(ci)},
            "95% bootstrap interval",
        )
    ok = sign * v > 0
    return Verdict(
        AGREES if ok else DISAGREES,
        ("agrees" if ok else "disagrees") + f" ({v:.3g}; one deterministic solve, no interval)",
        {},
        {},
        "none",
    )


# ----------------------------------------------------------------------------- tails
def tail_curvature(counts, edges) -> tuple[float, float, float] | None:
    r"""Poisson maximum-likelihood fit of :math:`\ln(\text{count}_b/\Delta_b) = a + b x_b +
    c x_b^2` (bin centres, :math:`x` in f/<f>) to bin counts (B,) on ``edges`` (B+1,): returns
    ``(c, slope at the first centre, slope at the last centre)`` or None (fewer than four
    non-empty bins). Counts need not be integers (a theory density times a pseudo-size)."""
    n = np.asarray(counts, dtype=np.float64)
    e = np.asarray(edges, dtype=np.float64)
    x = 0.5 * (e[1:] + e[:-1])
    if np.sum(n > 0) < 4:
        return None
    xc = x - x.mean()
    X = np.stack([np.ones_like(xc), xc, xc * xc], axis=1)
    off = np.log(np.diff(e))
    beta = np.linalg.lstsq(X[n > 0], np.log(n[n > 0]) - off[n > 0], rcond=None)[0]
    for _ in range(50):  # Newton (IRLS) on the Poisson likelihood
        mu = np.exp(np.clip(X @ beta + off, -700, 700))
        step = np.linalg.solve(X.T @ (mu[:, None] * X) + 1e-12 * np.eye(3), X.T @ (n - mu))
        beta = beta + step
        if np.max(np.abs(step)) < 1e-10:
            break
    c, b = beta[2], beta[1]
    return float(c), float(b + 2 * c * xc[0]), float(b + 2 * c * xc[-1])


def _binned_replicates(
    sample: Sample, edge_sets: Sequence[np.ndarray], n_bootstrap: int, rng
) -> tuple[list, list, np.ndarray, np.ndarray]:
    """Bin counts of ``sample`` on each of ``edge_sets``, for the sample and for every bootstrap
    replicate, without materialising a replicate's samples: the values are counted once on the
    union of the edges (plus a cell below and one above), per packing; a replicate is a
    multiplicity of packings (:func:`edwards.stats.bootstrap.resample_packings`) or, resampling
    single
    values, a multinomial draw of the pooled cell counts (the same law). Returns ``(point
    counts per edge set (B_k,), replicate counts per edge set (R, B_k), point total, replicate
    totals (R,))``; totals include the values outside every edge set."""
    from ..stats.bootstrap import resample_packings

    x = np.asarray(sample.values, dtype=np.float64)
    w = np.ones(x.size) if sample.weights is None else np.asarray(sample.weights, float)
    cuts = np.unique(np.concatenate([np.asarray(e, float) for e in edge_sets]))
    cell = np.searchsorted(cuts, x, side="right")  # 0 below, len(cuts) above
    cell[x == cuts[-1]] = len(cuts) - 1  # numpy's closed right edge
    nc = len(cuts) + 1
    groups = np.zeros(x.size, np.int64) if sample.groups is None else sample.groups
    seeds, code = np.unique(groups, return_inverse=True)
    counts = np.zeros((seeds.size, nc))
    np.add.at(counts, (code, cell), w)
    if resample_packings(seeds.size):
        m = rng.multinomial(seeds.size, np.full(seeds.size, 1 / seeds.size), size=n_bootstrap)
        reps = m @ counts
    else:
        pooled = counts.sum(axis=0)
        reps = rng.multinomial(
            int(round(pooled.sum())), pooled / pooled.sum(), size=n_bootstrap
        ).astype(np.float64)
    point = counts.sum(axis=0)
    mids = 0.5 * (np.concatenate([[cuts[0] - 1], cuts]) + np.concatenate([cuts, [cuts[-1] + 1]]))
    pts, rps = [], []
    for e in edge_sets:
        b = np.searchsorted(np.asarray(e, float), mids, side="right") - 1
        A = np.zeros((nc, len(e) - 1))
        ok = (b >= 0) & (b < len(e) - 1)
        A[np.arange(nc)[ok], b[ok]] = 1.0
        pts.append(point @ A)
        rps.append(reps @ A)
    return pts, rps, point.sum(), reps.sum(axis=1)


def tail_form(
    sample: Sample, *, n_bootstrap: int = N_BOOTSTRAP, seed: int = 0, edges=TAIL_FORM_EDGES
) -> dict:
    """Curvature of ln P_f over :data:`TAIL_RANGE` of samples f/<f> (already in those units)
    with its bootstrap interval: {``curvature``, ``ci95``, ``slope_start``, ``slope_end``,
    ``n_tail``, ``range``}."""
    edges = np.asarray(edges, dtype=np.float64)
    (pc,), (rc,), _, _ = _binned_replicates(
        sample, [edges], n_bootstrap, np.random.default_rng(seed)
    )
    point = tail_curvature(pc, edges)
    reps = [np.nan if r is None else r[0] for r in (tail_curvature(c, edges) for c in rc)]
    return {
        "curvature": None if point is None else point[0],
        "ci95": bootstrap.ci95(reps),
        "slope_start": None if point is None else point[1],
        "slope_end": None if point is None else point[2],
        "n_tail": int(round(pc.sum())),
        "range": [float(edges[0]), float(edges[-1])],
    }


def tail_form_verdict(form: Mapping) -> Verdict:
    """``agrees`` (exponential over the range) when the curvature's 95% interval contains 0;
    else ``disagrees`` (the tail curves), with the local slopes at both ends."""
    c, ci = form.get("curvature"), form.get("ci95")
    if c is None:
        return not_judged("too few tail bins")
    lo, hi = form["range"]
    slopes = (
        f"local slope of ln P_f {form['slope_start']:.3g} near f/<f> = {lo:g} and "
        f"{form['slope_end']:.3g} near {hi:g}"
    )
    th = {"ci95": ci}
    if ci is None:
        return Verdict(NOT_JUDGED, f"not judged (no interval; {slopes})", {"curvature": c}, th)
    if ci[0] <= 0 <= ci[1]:
        return Verdict(
            AGREES,
            f"agrees (exponential over f/<f> in [{lo:g}, {hi:g}]: curvature "
            f"{c:.3g}, 95% interval [{ci[0]:.3g}, {ci[1]:.3g}] contains 0; "
            f"{slopes})",
            {"curvature": c},
            th,
            "95% bootstrap interval of the curvature",
        )
    return Verdict(
        DISAGREES,
        f"disagrees (the tail curves over f/<f> in [{lo:g}, {hi:g}]: "
        f"curvature {c:.3g}, 95% interval [{ci[0]:.3g}, {ci[1]:.3g}]; "
        f"{slopes})",
        {"curvature": c},
        th,
        "95% bootstrap interval of the curvature",
    )


def feature_comparison(
    sample: Sample, density, edges, *, n_bootstrap: int = N_BOOTSTRAP, seed: int = 0
) -> dict[str, dict]:
    """The theory's P_f against the DEM's, like for like: the DEM's samples f/<f> binned on the
    theory's ``edges`` (B+1,), P_f(0) and the tail slope by the one definition
    (:func:`edwards.stats.fits.density_features`) and the tail curvature (:func:`tail_curvature` on
    :data:`TAIL_FORM_EDGES`, the theory's density moved onto them), each with the DEM's
    bootstrap interval. Returns {``p0``, ``tail_slope``, ``tail_curvature``: {``dem``,
    ``dem_ci95``, ``theory``, ``verdict`` (:meth:`Verdict.as_dict`)}}."""
    e = np.asarray(edges, dtype=np.float64)
    th = fits.density_features(density, e)
    th_tail = np.asarray(rebin_density(density, e, TAIL_FORM_EDGES)) * np.diff(TAIL_FORM_EDGES)
    th_c = tail_curvature(th_tail * 1e6, TAIL_FORM_EDGES)
    (pe, pt), (re_, rt), tot, rtot = _binned_replicates(
        sample, [e, TAIL_FORM_EDGES], n_bootstrap, np.random.default_rng(seed)
    )

    def measure(ce, ct, total):
        f = fits.density_features(fits.normalise_counts(ce, total, e), e)
        c = tail_curvature(ct, TAIL_FORM_EDGES)
        return (f["p0"]["value"], f["tail_slope"]["value"], None if c is None else c[0])

    point = measure(pe, pt, tot)
    reps = np.array(
        [[np.nan if v is None else v for v in measure(a, b, t)] for a, b, t in zip(re_, rt, rtot)]
    )
    theory = (th["p0"]["value"], th["tail_slope"]["value"], None if th_c is None else th_c[0])
    out = {}
    for k, name in enumerate(("p0", "tail_slope", "tail_curvature")):
        ci = bootstrap.ci95(reps[:, k])
        out[name] = {
            "dem": point[k],
            "dem_ci95": ci,
            "theory": theory[k],
            "verdict": _like_for_like(theory[k], point[k], ci, name).as_dict(),
        }
    return out


_FEATURE_NAMES = {"p0": "P_f(0)", "tail_slope": "tail slope", "tail_curvature": "tail curvature"}


def _like_for_like(theory, dem, ci, name) -> Verdict:
    if theory is None or dem is None:
        return not_judged("no estimate")
    th = {"ci95": ci}
    src = "the DEM's 95% bootstrap interval on the theory's bins"
    if ci is not None and ci[0] <= theory <= ci[1]:
        return Verdict(
            AGREES,
            f"agrees (the theory's {_FEATURE_NAMES[name]} {theory:.3g} inside "
            f"the DEM's 95% interval [{ci[0]:.3g}, {ci[1]:.3g}])",
            {"theory": theory, "dem": dem},
            th,
            src,
        )
    rel = f"{theory / dem - 1:+.0%} against the DEM's {dem:.3g}" if dem else f"DEM {dem:.3g}"
    where = f"outside its 95% interval [{ci[0]:.3g}, {ci[1]:.3g}]" if ci else "no interval"
    return Verdict(
        DISAGREES,
        f"disagrees (the theory's {_FEATURE_NAMES[name]} {theory:.3g}: {rel}, {where})",
        {"theory": theory, "dem": dem},
        th,
        src,
    )


# ----------------------------------------------------------------------------- the report's
#: A Z population is a neighbour (and judged) above this fraction of the interior non-rattlers.
SIGNIFICANT_FRACTION = 0.05


#: The paper's neighbouring parameters of a population without measured neighbours: sigma =
#: 1/Z at Z = 3, 5 around sigma = 1/4 (the theory's Z = 4); beta +- 2 (the step of
#: beta = 2Z - 4 between neighbouring Z) around 5.
SIGMA_NEIGHBOURS = (paper.sigma_z(paper.Z_THEORY - 1), paper.sigma_z(paper.Z_THEORY + 1))
BETA_NEIGHBOURS = (paper.BETA - 2.0, paper.BETA + 2.0)


def significant_z(counts: Mapping[str, int]) -> list[str]:
    """The significant Z populations: the keys str(Z) of ``counts`` (interior non-rattlers
    per Z; an "all" key is ignored) holding at least :data:`SIGNIFICANT_FRACTION` of their
    total, in increasing Z. The one rule of which populations are judged and count as
    neighbours (claims, verdicts and the comparison away from isotropy)."""
    n = {str(k): int(v) for k, v in counts.items() if k != "all"}
    tot = sum(n.values())
    return sorted((k for k, v in n.items() if tot and v / tot >= SIGNIFICANT_FRACTION), key=int)


def _significant(samples: Mapping[str, Sample]) -> list[str]:
    return significant_z({k: len(v.values) for k, v in samples.items()})


def neighbour_gap(
    values: Mapping[str, float | None], key: str, significant: Sequence[str], label: str
) -> tuple[float | None, str]:
    """The scale of a number measured per Z population: the smallest gap between the DEM's
    value at Z = ``key`` and at a significant (``significant``) neighbouring Z (Z +- 1);
    ``values``: {str(Z): value or None}, ``label``: the quantity's name in the source text.
    Returns ``(gap, source)``, ``(None, "none")`` without a finite value at ``key`` or at a
    neighbour."""
    here = finite(values.get(key))
    gaps = {
        k: abs(here - finite(values.get(k)))
        for k in significant
        if here is not None and abs(int(k) - int(key)) == 1 and finite(values.get(k)) is not None
    }
    if not gaps:
        return None, "none"
    k = min(gaps, key=gaps.get)
    return gaps[k], f"gap between the DEM's {label} at Z = {key} and Z = {k}"


def _neighbours(key: str, keys: Sequence[str]) -> list[str]:
    return [k for k in keys if k != "all" and abs(int(k) - int(key)) == 1] if key != "all" else []


def _neighbour_scale(
    samples, key, keys, edges, normalise=None
) -> tuple[float | None, str, str | None]:
    """(L1 between population ``key`` and its nearest neighbouring Z population among
    ``keys`` on ``edges``, source text, that neighbour's key); (None, "none", None) without
    a neighbour."""
    nb = _neighbours(key, keys)
    if not nb:
        return None, "none", None
    d = {k: population_distance(samples[key], samples[k], edges, normalise) for k in nb}
    k = min(d, key=d.get)
    return d[k], f"L1 between the DEM's Z = {key} and Z = {k} populations", k


def theory_vs_population(
    density,
    edges,
    name: str,
    populations: Mapping[str, Sample],
    key: str,
    *,
    significant: Sequence[str] | None = None,
    seed: int = 0,
) -> Verdict:
    """A theory density against one DEM population, judged by :func:`shape_verdict`: the L1
    distance between the theory's ``density`` (B,) on ``edges`` (moved onto the DEM's bins:
    :data:`edwards.stats.fits.S_BINS` for "P_s", :data:`edwards.stats.fits.T_BINS` for "P_t" in
    units of
    the mean, :data:`edwards.stats.ensemble.PF_BINS` for "P_f" in units of the mean force) and the
    density of ``populations[key]`` (e.g. :func:`dem_samples` ``[name]``), against that
    population's noise floor (two halves) and half its distance to the nearest significant
    neighbouring Z population (``significant``: the Z keys that count as neighbours; default:
    those above :data:`SIGNIFICANT_FRACTION`). For a theory solved per coordination number,
    ``key`` is its Z."""
    from ..stats.ensemble import PF_BINS

    e_pop, norm = {
        "P_s": (fits.S_BINS, None),
        "P_t": (fits.T_BINS, FAMILIES["P_t"].normalise),
        "P_f": (PF_BINS, None),
    }[name]
    pop = populations[key]
    x = np.asarray(pop.values, dtype=np.float64)
    xn = x if norm is None else norm(x, pop.weights)
    l1 = l1_distance(
        rebin_density(density, edges, e_pop), fits.density(xn, e_pop, pop.weights), e_pop
    )
    floor = noise_floor(pop, e_pop, norm, seed)
    sig = list(significant) if significant is not None else _significant(populations)
    scale, src, _ = _neighbour_scale(populations, key, sig, e_pop, norm)
    return shape_verdict(
        l1,
        None,
        floor.value,
        scale,
        src,
        upper=floor.upper,
        floor_source=f"the DEM's population {key}: {floor.source()}",
    )


#: The densities whose shape scale :func:`shape_scales` measures:
#: :data:`edwards.stats.distances.SHAPE_NAMES`.
SHAPE_NAMES = _SHAPE_NAMES


def shape_scales(
    grains, contacts, references: Mapping, *, significant: Sequence[str] | None = None
) -> dict[str, dict]:
    """The scale of each shape verdict of the theory against the DEM: the L1 distance, on the
    reference's (the theory's) bins, the bins of the L1 it is compared with, between the
    DEM's Z = 4 population (the theory's Z) and its nearest significant neighbouring Z
    population (Z = 3 or 5), each population in its own units (f/<f>_Z, f_x/<f>_Z,
    f_y/<f>_Z, s, t/<t>_Z; :func:`dem_samples`). The one definition, for either loading.

    ``references``: {name: (density (B,), edges (B+1,))}
    (:func:`edwards.stats.distances.theory_shape_densities`); ``significant``: Z keys that count as
    neighbours (default :func:`significant_z`). Returns {name: {``scale`` (None without a
    significant Z = 4 population or neighbour), ``neighbour`` (its Z key or None),
    ``source`` (text)}}."""
    smp = dem_samples(grains, contacts, _components(references))
    sig = _significant(smp["P_s"]) if significant is None else [str(k) for k in significant]
    return _shape_scales(smp, sig, references)


def _components(references: Mapping) -> list[str]:
    return [c for c in map(component_of, references) if c is not None]


def _shape_scales(smp: Mapping, sig: Sequence[str], references: Mapping) -> dict[str, dict]:
    here = str(paper.Z_THEORY)
    out = {}
    for name, (_, edges) in references.items():
        pops = (
            {k: v for k, v in (smp.get(name) or {}).items() if k != "all"}
            if name in SHAPE_NAMES
            else {}
        )
        scale, src, nb = None, "none", None
        if here in sig and here in pops:
            norm = FAMILIES["P_t"].normalise if name == "P_t" else None
            scale, src, nb = _neighbour_scale(
                pops, here, sig, np.asarray(edges, dtype=np.float64), norm
            )
        out[name] = (
            {"scale": float(scale), "neighbour": nb, "source": f"{src} on the theory's bins"}
            if scale is not None
            else {
                "scale": None,
                "neighbour": None,
                "source": f"none (no significant Z = {here} population with a "
                "significant neighbour)",
            }
        )
    return out


def _theory_floor_source(fl) -> str:
    return (
        "none"
        if fl is None
        else f"the DEM's Z = {paper.Z_THEORY} population (the theory's fabric): {fl.source()}"
    )


def report_verdicts(
    grains,
    contacts,
    theories: Mapping | None = None,
    *,
    references: Mapping | None = None,
    n_bootstrap: int = N_BOOTSTRAP,
    seed: int = 0,
    min_samples: int = 20,
) -> dict:
    """Every verdict input of the report's claim table, JSON-able (``verdicts`` of
    ``fit_parameters.json``; :func:`edwards.report.claims.claims` turns it into rows).

    ``grains``, ``contacts``: the DEM tables (:func:`edwards.formats.tables.read_tables`);
    ``theories``:
    {mode: :class:`edwards.transport.TheoryResult`} whose fit claims are judged (those of
    an isotropic loading); ``references``: {name: (density, edges)} of the loading's theory
    (:func:`edwards.stats.distances.theory_shape_densities`; its bins and densities compared).
    Returns {``significant``: [Z keys], ``sigma_form`` / ``beta_form``: {key: verdict} (DEM fit
    claims, :func:`fit_verdict`; beta per significant Z), ``noise_floor`` and ``noise_upper``
    {``P_s``, ``P_t``: {key: L1}} (:func:`noise_floor`), ``shape_scale`` {name of ``references``:
    {``scale``, ``neighbour``,
    ``source``}} (:func:`shape_scales`; empty without references), ``dem_tail``
    (:func:`tail_form` with its ``verdict``), ``theory`` {mode: {``sigma_form``, ``beta_form``
    (:func:`density_fit_verdict`, at the resolution of the DEM's Z = 4 population:
    :func:`resolution_of`), ``features`` (:func:`feature_comparison`)}}}.
    """
    smp = dem_samples(grains, contacts, _components(references or {}))
    sig = _significant(smp["P_s"])
    ps, pt = FAMILIES["P_s"], FAMILIES["P_t"]
    out = {
        "significant": sig,
        "sigma_form": {},
        "beta_form": {},
        "noise_floor": {"P_s": {}, "P_t": {}},
        "noise_upper": {"P_s": {}, "P_t": {}},
        "primary_distance": PRIMARY_DISTANCE,
    }
    floors = {}
    for k in ["all"] + [k for k in smp["P_s"] if k != "all"]:
        if len(smp["P_s"][k].values) < min_samples:
            continue
        for name, fam in (("P_s", ps), ("P_t", pt)):
            fl = noise_floor(
                smp[name][k], fam.edges, None if name == "P_s" else fam.normalise, seed
            )
            floors[name, k] = fl
            out["noise_floor"][name][k], out["noise_upper"][name][k] = fl.value, fl.upper
    kw = {"seed": seed, "min_samples": min_samples, "n_bootstrap": n_bootstrap}
    for k in ["all"] + sig:
        nb = {f"Z = {j}": smp["P_s"][j] for j in _neighbours(k, sig)}
        out["sigma_form"][k] = fit_verdict(
            smp["P_s"][k],
            ps,
            paper.sigma(k),
            neighbours=nb,
            neighbour_params=SIGMA_NEIGHBOURS,
            **kw,
        ).as_dict()
        if k != "all":
            nb = {f"Z = {j}": smp["P_t"][j] for j in _neighbours(k, sig)}
            out["beta_form"][k] = fit_verdict(
                smp["P_t"][k], pt, paper.beta(k), neighbours=nb, **kw
            ).as_dict()
    out["shape_scale"] = _shape_scales(smp, sig, references or {})
    form = tail_form(smp["P_f"]["all"], n_bootstrap=n_bootstrap, seed=seed)
    out["dem_tail"] = {**form, "verdict": tail_form_verdict(form).as_dict()}
    th_out = {}
    z4 = str(paper.Z_THEORY)
    res = {}
    if theories and ("P_s", z4) in floors:
        res = {
            name: resolution_of(
                fit_distances(smp[name][z4], fam, claim, n_bootstrap=n_bootstrap, seed=seed)
            )
            for name, fam, claim in (("P_s", ps, paper.SIGMA), ("P_t", pt, paper.BETA))
        }
    src = (
        f"the DEM's Z = {z4} population judged against the same form (the resolution of "
        "the data the theory is compared with)"
    )
    for mode, r in (theories or {}).items():
        th_out[mode] = {
            "sigma_form": density_fit_verdict(
                r.P_s,
                r.s_edges,
                ps,
                paper.SIGMA,
                r.sigma.get("mle"),
                floor=floors.get(("P_s", z4)),
                resolution=res.get("P_s"),
                resolution_source=src,
                neighbour_params=SIGMA_NEIGHBOURS,
                floor_source=_theory_floor_source(floors.get(("P_s", z4))),
            ).as_dict(),
            "beta_form": density_fit_verdict(
                r.P_t,
                r.t_edges,
                pt,
                paper.BETA,
                r.beta.get("mle"),
                floor=floors.get(("P_t", z4)),
                resolution=res.get("P_t"),
                resolution_source=src,
                neighbour_params=BETA_NEIGHBOURS,
                floor_source=_theory_floor_source(floors.get(("P_t", z4))),
            ).as_dict(),
            "features": feature_comparison(
                smp["P_f"]["all"], r.P_f, r.f_edges, n_bootstrap=n_bootstrap, seed=seed
            ),
        }
    out["theory"] = th_out
    return out
