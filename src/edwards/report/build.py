"""The report in one step: its inputs (:class:`ReportInputs`, as the rule ``report`` reads
them) -> :func:`build` -> the model (:class:`edwards.report.model.Report`) -> :func:`write`
(``fit_parameters.json``, ``report.md``, ``summary.html``).

:func:`build` runs every statistic the report needs on the DEM tables once
(:func:`edwards.report.sections.table_inputs`: shape distances, verdict inputs, the moments
away from isotropy), the section by coordination number (:func:`edwards.report.byz.section`)
and the FNE section (:func:`edwards.report.fne.section`), and assembles the model
(:func:`edwards.report.sections.build_report`). Bootstraps draw from
``numpy.random.default_rng(seed)`` with ``n_bootstrap`` replicates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..base import atomic
from ..formats.fits_json import DemFits
from ..pipeline.scene import anisotropic_loading, stress_ratio
from . import byz, fne, sections
from . import html as report_html
from . import markdown
from . import model as M


@dataclasses.dataclass(frozen=True)
class ReportInputs:
    """What the report reads. ``theories``, ``mixtures``: {loading: {mode:
    :class:`edwards.transport.result.TheoryResult`}} of the Z = 4 modes and of the modes by Z
    (:func:`edwards.transport.modes.by_z`; both read by :func:`edwards.transport.read_theory`);
    ``theory_commits``: {"<loading>/<mode>":
    git commit}; ``grains``, ``contacts``: the ensemble tables
    (:func:`edwards.formats.tables.read_tables`); ``stress``:
    :func:`edwards.report.sections.packing_stress`; ``packings``:
    :func:`edwards.report.sections.read_packing_attrs`; ``timings``:
    :func:`edwards.report.sections.read_benchmarks`; ``sensitivity``: the sensitivity
    study's recommendation (or None); ``fne_summary``: :func:`edwards.report.fne.read_summary`
    (or None); ``pressure_study``: the pressure study's ``pressure.json`` (or None: it has not
    run), whose power law is the finite-pressure reference of <Z>."""

    scene: str
    scene_parameters: Mapping
    loadings: Mapping
    figure_loading: str
    dem_fits: DemFits
    theories: Mapping[str, Mapping]
    mixtures: Mapping[str, Mapping]
    grains: Any
    contacts: Any
    stress: Sequence[Mapping]
    packings: Sequence[Mapping]
    n_bootstrap: int
    seed: int
    theory_commits: Mapping[str, str] = dataclasses.field(default_factory=dict)
    sensitivity: str | None = None
    timings: Mapping | None = None
    versions: Mapping | None = None
    git_commit: str | None = None
    fne_summary: Mapping | None = None
    pressure_study: Mapping | None = None


def build(inp: ReportInputs) -> M.Report:
    """The report's model from its inputs (module docstring)."""
    fig_th = inp.theories.get(inp.figure_loading, {})
    aniso = anisotropic_loading(
        [r.ratio_target for r in fig_th.values()],
        stress_ratio(inp.scene_parameters),
        [s["stress_ratio"] for s in inp.stress],
    )
    tables = sections.table_inputs(
        inp.grains,
        inp.contacts,
        fig_th,
        inp.stress,
        anisotropic=aniso,
        n_bootstrap=inp.n_bootstrap,
        seed=inp.seed,
    )
    by_z = byz.section(
        inp.grains, inp.contacts, inp.dem_fits, inp.mixtures.get(inp.figure_loading, {})
    )
    fne_sec = fne.section(
        inp.fne_summary, M.to_json(by_z) if by_z else None, inp.dem_fits.pf_features.get("p0")
    )
    return sections.build_report(
        inp.dem_fits,
        dict(inp.theories),
        scene=inp.scene,
        scene_parameters=inp.scene_parameters,
        loadings=inp.loadings,
        figure_loading=inp.figure_loading,
        shapes=tables["shapes"],
        sensitivity=inp.sensitivity,
        packings=inp.packings,
        timings=inp.timings,
        versions=inp.versions,
        git_commit=inp.git_commit,
        theory_commits=inp.theory_commits,
        anisotropy_inputs=tables["anisotropy_inputs"],
        verdicts=tables["verdicts"],
        theory_by_z=by_z or None,
        fne=fne_sec or None,
        z_reference=sections.z_reference(inp.pressure_study, inp.scene_parameters),
    )


def write(
    report: M.Report, json_path: str | Path, md_path: str | Path, html_path: str | Path
) -> str:
    """Write ``fit_parameters.json`` (:func:`edwards.report.model.to_json`, schema-checked),
    ``report.md`` (:func:`edwards.report.markdown.render`) and its HTML page; returns the
    markdown text."""
    sections.write_json(report, json_path)
    md = markdown.render(report)
    atomic.write_text(md_path, md)
    atomic.write_text(
        html_path, report_html.markdown_page(md, f"Fit parameters: scene {report.scene}")
    )
    return md
