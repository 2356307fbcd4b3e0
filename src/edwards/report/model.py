r"""The report as a typed model: frozen dataclasses, one per section, and :func:`to_json`.

:func:`edwards.report.build.build` turns the report's inputs into a :class:`Report`;
:func:`to_json` turns the model into the ``fit_parameters.json`` mapping (the only place where
a non-finite number becomes ``null`` and a numpy scalar a Python one); the renderers
(:mod:`edwards.report.markdown`, :mod:`edwards.report.html`) read the model. The JSON Schema
``fit_parameters.schema.json`` names exactly the fields of these dataclasses (tested), and the
key list of ``results/README.md`` is :func:`schema_keys_markdown` of that schema (tested).

Sections
--------
:class:`Report` (the top level), :class:`DemSection` (``dem``), :class:`TheoryEntry`
(``theory[loading][mode]``), :class:`ClaimRow` (``claims[i]``, with its
:class:`edwards.report.verdicts.Verdict`), :class:`AnisotropySection` (``anisotropy``, the
comparison away from isotropy), :class:`ByZSection` (``theory_by_z``,
:mod:`edwards.report.byz`), :class:`FneSection` (``fne``, :mod:`edwards.report.fne`).
Deeper levels (a fit entry, a verdict's distances, a by-Z row) stay mappings, documented in
the module that makes them.

Schema of ``fit_parameters.json`` (``schema_version`` 4)
--------------------------------------------------------
Every number is a JSON number or ``null`` (never NaN); intervals are ``[low, high]`` or
``null``. The fields of each section are listed by :func:`schema_keys_markdown`; their
meaning:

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
    ``p0_positive`` (bool), ``n_contacts``; ``boundary_width`` (mean diameters);
    ``packings``: [{``seed``, ``n_grains``, ``pressure``, ``pressure_target``,
    ``packing_fraction``, ``max_force_ratio``, ``fire_steps``, ``newton_steps``,
    ``wall_seconds``, ``n_rattlers``, ``psi6_local``, ``psi6_global``, ``z6_fraction``
    (crystallisation diagnostics, :mod:`edwards.tables.order`), ``crystal_warnings`` (list of text,
    empty unless above :data:`edwards.tables.order.PSI6_WARN` /
    :data:`edwards.tables.order.Z6_WARN`)}] and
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
    ``passes``; null when the file has none), ``convergence`` (J, identity gap:
    :func:`edwards.transport.solver.convergence`) and ``angle_test`` (the test that chose the
    force table's columns, :mod:`edwards.transport.angles`), each null when not recorded}}}.
``verdicts``
    The inputs of the fit and tail verdicts, :func:`edwards.report.verdicts.report_verdicts`
    (``significant`` Z keys, ``primary_distance``, ``sigma_form`` and ``beta_form`` {key:
    verdict}, ``noise_floor`` and ``noise_upper`` {``P_s``, ``P_t``: {key: L1}} (the noise
    floor and the upper noise, :mod:`edwards.stats.noise`), ``headline`` {``sigma``,
    ``beta``: {``declared``, ``most_robust``, ``robustness`` {estimator: {``spread``,
    ``inversions``, ``values``, ``refinement``}}}}
    (:func:`edwards.report.sections.headline_section`), ``shape_scale`` {name: {``scale``,
    ``neighbour``, ``source``}} (:func:`edwards.report.verdicts.shape_scales`, on the
    theory's bins; the scale of every shape verdict, in the claim table and in
    ``anisotropy``), ``dem_tail`` {``curvature``, ``ci95``, ``slope_start``, ``slope_end``,
    ``n_tail``, ``range``, ``verdict``}, ``theory`` {mode: {``sigma_form``, ``beta_form``,
    ``features`` {``p0``, ``tail_slope``, ``tail_curvature``: {``dem``, ``dem_ci95``,
    ``theory``, ``verdict``}}}}); a verdict is {``verdict``, ``verdict_text``, ``distances``,
    ``thresholds``, ``threshold_source``, ``parameters``}; a fit verdict's ``distances`` are
    ``paper``, ``best``, ``excess``, ``separation``, ``excess_ci95``, ``separation_ci95``
    (and ``ks_paper``, ``ks_best`` for samples), its ``thresholds`` ``noise_floor``,
    ``noise_upper``, ``half_scale``, ``scale``. Null when the report was built without the
    tables.
``shapes``
    {mode: {``P_f``, ``P_fx``, ``P_s``, ``P_t``: {``l1``, ``ci95``, ``noise_floor``,
    ``noise_upper``, ``noise_floor_splits``, ``n``, ``resampled``}}}
    (:func:`edwards.stats.distances.shape_distances`,
    theory of the figure loading against the DEM's interior non-rattlers).
``claims``
    [{``claim_id``, ``claim``, ``sentence`` (the paper's), ``source`` ("DEM" or "theory
    (<mode>)"), ``population``, ``reading`` ("form", "sd" or null), ``quantity``, ``headline``
    (estimator), ``paper``, ``value``, ``ci95``, ``estimates`` {estimator: value}, ``range``,
    ``n``, ``verdict`` (:data:`edwards.report.verdicts.CODES`), ``verdict_text``,
    ``distances``, ``thresholds`` {name: value} and ``threshold_source`` (what the verdict
    compared, with what, and where each threshold came from; :mod:`edwards.report.verdicts`),
    ``counts`` (false for theory modes other than ``paper_mode``)}], the rows of the claim
    table (:func:`edwards.report.claims.claims`, :class:`ClaimRow`; verdict ``not applicable``,
    not counted, for the claims that assume isotropy on an anisotropic loading);
    ``claim_verdicts`` {claim_id: {reading: verdict}} (each claim once); ``summary``
    (sentences); ``beyond_paper`` (:func:`edwards.report.claims.beyond_rows`); ``sensitivity``
    (the sensitivity study's recommendation, or null).
``anisotropic``, ``anisotropy``
    Whether the figures' loading or the packings' stress state is anisotropic
    (:func:`edwards.pipeline.scene.is_anisotropic`), and then the like-for-like comparison
    :func:`edwards.report.sections.anisotropy_section` (else ``null``): ``loading``,
    ``paper_mode``, ``not_applicable``, ``theory``, ``moments``, ``shapes``, ``ratio``,
    ``stress``, ``summary``.
``theory_by_z``
    The theory by coordination number (:func:`edwards.report.byz.section`; ``null`` when the
    scene solves no ``*_by_z`` mode): ``primary_mode``, ``populations`` {Z: ``fraction``,
    ``n_fabrics``, ``n_available``, ``small_sample``, ``n_fabrics_dropped``}, ``rows``
    [{``quantity``, ``label``, ``z``, ``dem`` {``value``, ``ci95``, ``n``}, ``theory`` {mode:
    {``value``, ``spread``}}, ``paper``}] (quantities ``sd_s``, ``sigma``, ``beta`` (the
    headline estimator), ``beta_lsq_log``, ``beta_moments``), ``shapes`` [{``z``,
    ``variable``, ``fixed_by_fabric``, ``noise_floor``, ``neighbour``, ``theory`` {mode:
    L1}}], ``modes`` {mode: ``closure``, ``converged``, ``iterations``, ``lambda``,
    ``mean_z``, ``identity_lhs``, ``identity_rhs``}, ``excluded`` {Z: DEM count},
    ``headline`` {quantity: estimator}, ``beta_slope`` {``slope``, ``ci95``, ``values``,
    ``n_bootstrap``, ``by``} (:func:`edwards.report.byz.beta_slope`), ``answer`` (sentence).
``fne``
    Which part of Edwards' construction fails (:func:`edwards.report.fne.section`; ``null``
    without the force network ensemble): ``rows``, ``modes``, ``pf0``, ``freedom``,
    ``settings``, ``n_members``, ``convergence``, ``answer``, ``starts`` (per chain start the
    answer's counts from that chain alone; the chains' largest spread against the DEM's
    interval; :func:`edwards.report.fne.starts`).
``timings``
    {``rules``: {rule: {``jobs``, ``total_s``, ``max_s``, ``max_rss_mb``}}, ``total_s`` (sum
    over jobs, i.e. CPU-serial time, not the elapsed time of a parallel run), ``files``
    (benchmark files read, relative paths)}.
``provenance``
    {``versions``, ``git_commit`` (at report time), ``dem_fits_git_commit``,
    ``theory_git_commits`` {"<loading>/<mode>": commit}}.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..base.numbers import json_number
from .verdicts import Verdict


def to_json(obj) -> Any:
    """The JSON form of the model or of any part of it: a dataclass as {field: value} in field
    order (:class:`ClaimRow` with its verdict's fields inline), a mapping with string keys, a
    sequence or array as a list, a number by :func:`edwards.base.numbers.json_number` (NaN and
    inf -> None, numpy scalars -> Python); the one place where that happens."""
    if isinstance(obj, Verdict):
        return to_json(obj.as_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        items = (
            obj.json_items()
            if hasattr(obj, "json_items")
            else ((f.name, getattr(obj, f.name)) for f in dataclasses.fields(obj))
        )
        return {k: to_json(v) for k, v in items}
    if isinstance(obj, Mapping):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [to_json(v) for v in obj]
    if isinstance(obj, (str, type(None))):
        return obj
    return json_number(obj)


def json_keys(cls) -> tuple[str, ...]:
    """The JSON keys of a section's dataclass, in order (:meth:`ClaimRow.json_keys` for a
    claim row)."""
    return (
        cls.json_keys()
        if hasattr(cls, "json_keys")
        else tuple(f.name for f in dataclasses.fields(cls))
    )


class _FromMapping:
    @classmethod
    def from_mapping(cls, d: Mapping):
        """The section from its mapping (exactly the dataclass's fields, else ValueError)."""
        names = [f.name for f in dataclasses.fields(cls)]
        extra, missing = set(d) - set(names), set(names) - set(d)
        if extra or missing:
            raise ValueError(
                f"{cls.__name__}: unknown fields {sorted(extra)}, missing {sorted(missing)}"
            )
        return cls(**{k: d[k] for k in names})


@dataclasses.dataclass(frozen=True)
class DemSection(_FromMapping):
    """``dem``: the DEM's fits and sample sizes (units in the module docstring)."""

    n_packings: int
    seeds: Sequence[int]
    n_interior_grains: int
    n_rattlers: int
    rattler_fraction: float
    n_nonrattlers: int
    n_contacts: int
    Z_count: Mapping[str, int]
    Z_fraction: Mapping[str, float]
    mean_Z_nonrattler: float | None
    mean_Z_ci95: Sequence[float] | None
    resampled: str
    n_bootstrap: int
    sigma: Mapping[str, Mapping]
    sigma_sd: Mapping[str, Mapping]
    beta: Mapping[str, Mapping]
    pf_features: Mapping[str, Any]
    boundary_width: float | None
    packings: Sequence[Mapping]
    protocol: str | None


@dataclasses.dataclass(frozen=True)
class TheoryEntry(_FromMapping):
    """``theory[loading][mode]``: one solve of the transport equation (ratios
    dimensionless; sigma and beta by estimator; P_f features in f/<f>)."""

    ratio_target: float | None
    ratio_achieved: float | None
    mode: str
    fabric_source: str
    n_fabrics: int
    n_fabrics_dropped: int
    n_loads: int
    lambda_x: float | None
    lambda_y: float | None
    mean_ess: float | None
    converged: bool
    iterations: int
    sigma: Mapping[str, float]
    beta: Mapping[str, float]
    beta_paper_estimator: str
    pf_features: Mapping[str, float]
    refinement: Mapping | None
    convergence: Mapping | None
    angle_test: Mapping | None


@dataclasses.dataclass(frozen=True)
class ClaimRow:
    """One row of the claim table: a claim of the paper (:data:`edwards.report.claims.CLAIMS`)
    for one source, population and reading, with its :class:`Verdict`. ``counts``: the row
    counts for the summary (the paper's theory mode, or the DEM)."""

    claim_id: str
    claim: str
    sentence: str
    source: str
    population: str | None
    reading: str | None
    quantity: str
    headline: str | None
    paper: float | None
    value: float | None
    ci95: Sequence[float | None] | None
    estimates: Mapping[str, float | None]
    range: Sequence[float] | None
    n: int | None
    verdict: Verdict
    counts: bool

    _VERDICT_KEYS = ("verdict", "verdict_text", "distances", "thresholds", "threshold_source")

    @classmethod
    def json_keys(cls) -> tuple[str, ...]:
        names = [f.name for f in dataclasses.fields(cls)]
        i = names.index("verdict")
        return (*names[:i], *cls._VERDICT_KEYS, *names[i + 1 :])

    @classmethod
    def from_json(cls, d: Mapping) -> "ClaimRow":
        """The row of its JSON mapping (:meth:`json_items`)."""
        fields = {f.name for f in dataclasses.fields(cls)} - {"verdict"}
        return cls(**{k: d[k] for k in fields}, verdict=Verdict.from_dict(d))

    def json_items(self):
        v = self.verdict
        flat = {
            "verdict": v.code,
            "verdict_text": v.text,
            "distances": dict(v.distances),
            "thresholds": dict(v.thresholds),
            "threshold_source": v.threshold_source,
        }
        for name in self.json_keys():
            yield name, flat[name] if name in flat else getattr(self, name)


@dataclasses.dataclass(frozen=True)
class AnisotropySection(_FromMapping):
    """``anisotropy``: the DEM against the theory solved at its own loading, like for like
    (:func:`edwards.report.sections.anisotropy_section`)."""

    loading: str
    paper_mode: str | None
    not_applicable: Sequence[str]
    theory: Mapping[str, Mapping]
    moments: Sequence[Mapping]
    shapes: Sequence[Mapping]
    ratio: Mapping
    stress: Mapping
    summary: str


@dataclasses.dataclass(frozen=True)
class ByZSection(_FromMapping):
    """``theory_by_z``: the theory by coordination number (:func:`edwards.report.byz.section`)."""

    primary_mode: str
    populations: Mapping[str, Mapping]
    rows: Sequence[Mapping]
    shapes: Sequence[Mapping]
    modes: Mapping[str, Mapping]
    excluded: Mapping[str, int]
    headline: Mapping[str, str]
    beta_slope: Mapping | None
    answer: str


@dataclasses.dataclass(frozen=True)
class FneSection(_FromMapping):
    """``fne``: which part of Edwards' construction fails (:func:`edwards.report.fne.section`)."""

    rows: Sequence[Mapping]
    modes: Sequence[str]
    pf0: Mapping
    freedom: Any
    settings: Any
    n_members: Any
    convergence: Sequence[Mapping]
    answer: str
    #: does the answer depend on where the chains started (:func:`edwards.report.fne.starts`)
    starts: Mapping | None = None


@dataclasses.dataclass(frozen=True)
class Report:
    """The whole report: ``fit_parameters.json`` is :func:`to_json` of it, ``report.md``
    :func:`edwards.report.markdown.render` of it."""

    schema_version: int
    scene: str
    scene_parameters: Mapping
    loadings: Mapping
    figure_loading: str | None
    paper_mode: str | None
    dem: DemSection
    theory: Mapping[str, Mapping[str, TheoryEntry]]
    shapes: Mapping[str, Mapping]
    verdicts: Mapping | None
    claims: Sequence[ClaimRow]
    claim_verdicts: Mapping[str, Mapping[str, str]]
    summary: str
    beyond_paper: Sequence[Mapping]
    sensitivity: str | None
    anisotropic: bool
    anisotropy: AnisotropySection | None
    timings: Mapping
    provenance: Mapping
    theory_by_z: ByZSection | None = None
    fne: FneSection | None = None

    @classmethod
    def from_json(cls, d: Mapping) -> "Report":
        """The model of a ``fit_parameters.json`` mapping (:func:`to_json` of a report, or the
        file as read): the inverse of :func:`to_json` up to the numbers it made null."""

        def opt(section, key):
            return section.from_mapping(d[key]) if d.get(key) else None

        top = {f.name: d.get(f.name) for f in dataclasses.fields(cls)}
        return cls(
            **{
                **top,
                "dem": DemSection.from_mapping(d["dem"]),
                "theory": {
                    n: {m: TheoryEntry.from_mapping(e) for m, e in b.items()}
                    for n, b in d["theory"].items()
                },
                "claims": tuple(ClaimRow.from_json(r) for r in d["claims"]),
                "anisotropy": opt(AnisotropySection, "anisotropy"),
                "theory_by_z": opt(ByZSection, "theory_by_z"),
                "fne": opt(FneSection, "fne"),
            }
        )


#: {schema $defs name (or "" for the top level): the dataclass whose JSON keys it names}.
SCHEMA_SECTIONS = {
    "": Report,
    "dem": DemSection,
    "theory": TheoryEntry,
    "claim": ClaimRow,
    "anisotropy": AnisotropySection,
    "theory_by_z": ByZSection,
    "fne": FneSection,
}


def schema_properties(schema: Mapping, section: str) -> list[str]:
    """The property names of one section of ``fit_parameters.schema.json`` (``section``: a
    key of :data:`SCHEMA_SECTIONS`), the digest field left out."""
    node = schema if section == "" else schema["$defs"][section]
    return [k for k in node["properties"] if k != "digest_sha256"]


def schema_keys_markdown(schema: Mapping) -> str:
    """The key list of ``fit_parameters.json`` for ``results/README.md``, generated from its
    JSON Schema: one line per section, its keys in order."""
    names = {
        "": "top level",
        "dem": "`dem`",
        "theory": "`theory[loading][mode]`",
        "claim": "`claims[i]`",
        "anisotropy": "`anisotropy`",
        "theory_by_z": "`theory_by_z`",
        "fne": "`fne`",
    }
    return (
        "\n".join(
            f"* {names[s]}: " + ", ".join(f"`{k}`" for k in schema_properties(schema, s))
            for s in SCHEMA_SECTIONS
        )
        + "\n"
    )
