"""The layout of the workflow's files: one template per kind of file, the only place where a
path under ``results/``, ``logs/`` or ``benchmarks/`` is spelled. The rules
(``workflow/rules/*.smk``), the job list (:mod:`edwards.pipeline.jobs`) and the library
(:func:`edwards.studies.sensitivity.solve_files`) build every path from here; ``results/README.md``
documents the files.

Templates are Snakemake patterns: their fields (``{scene}``, ``{seed}``, ...) are the rules'
wildcards. :func:`pattern` fills some fields and leaves the others as wildcards; :func:`path`
fills every field.
"""

from __future__ import annotations

import string
from collections.abc import Iterable

#: The stem of every job's log and benchmark, by rule (:data:`LOG`, :data:`BENCHMARK`): the
#: stem of the file the job writes, so that a job's output, log and benchmark share one name.
#: The rules (``workflow/rules/*.smk``) and the job list (:mod:`edwards.pipeline.jobs`) take
#: the stems from here; :func:`theory_stem` and :func:`split_theory_stem` build and parse the
#: theory's.
STEMS = {
    "pack": "seed{seed}",
    "grains": "seed{seed}",
    "merge": "ensemble",
    "dem_fits": "dem_fits",
    "theory": "{loading}_{mode}",
    "fne": "seed{seed}",
    "fne_summary": "summary",
}

#: Output files, by kind.
RESULTS = {
    "packing": "results/{scene}/packings/seed{seed}.h5",
    "tables": "results/{scene}/tables/seed{seed}.h5",
    "ensemble": "results/{scene}/tables/ensemble.h5",
    "dem_fits": "results/{scene}/tables/dem_fits.json",
    "theory": "results/{scene}/theory/" + STEMS["theory"] + ".h5",
    "fne": "results/{scene}/fne/seed{seed}.h5",
    "fne_summary": "results/{scene}/fne/summary.json",
    "fne_figure": "results/{scene}/figures/fig_fne.{ext}",
    "figure": "results/{scene}/figures/{name}.{ext}",
    "report_md": "results/{scene}/report/report.md",
    "summary_html": "results/{scene}/report/summary.html",
    "fit_parameters": "results/{scene}/report/fit_parameters.json",
    "sensitivity_solve": "results/{scene}/sensitivity/solves/{fabric}/{closure}.h5",
    "sensitivity_csv": "results/{scene}/sensitivity/sensitivity.csv",
    "sensitivity_md": "results/{scene}/sensitivity/sensitivity.md",
    "sensitivity_figure": "results/{scene}/sensitivity/fig6_sensitivity.{ext}",
    "tradeoff_csv": "results/tradeoff/tradeoff.csv",
    "tradeoff_md": "results/tradeoff/tradeoff.md",
    "tradeoff_recommendation": "results/tradeoff/recommendation.md",
    "tradeoff_figure": "results/tradeoff/tradeoff_error_vs_time.{ext}",
    "pressure_csv": "results/pressure/pressure.csv",
    "pressure_md": "results/pressure/pressure.md",
    "pressure_json": "results/pressure/pressure.json",
    "pressure_figure": "results/pressure/fig_pressure.{ext}",
}
#: Log and benchmark (wall time, memory) of a job ``(scene, rule, stem)`` of a scene.
LOG = "logs/{scene}/{rule}/{stem}.log"
BENCHMARK = "benchmarks/{scene}/{rule}/{stem}.tsv"
#: Log and benchmark of a job of the speed-accuracy study (no scene).
STUDY_LOG = "logs/tradeoff/{rule}.log"
STUDY_BENCHMARK = "benchmarks/tradeoff/{rule}.tsv"
#: Log and benchmark of a job of the study across pressure (no scene).
PRESSURE_LOG = "logs/pressure/{rule}.log"
PRESSURE_BENCHMARK = "benchmarks/pressure/{rule}.tsv"


def fields(template: str) -> tuple[str, ...]:
    """The fields of a template, in order (``"results/{scene}/x/{seed}.h5"`` -> scene, seed)."""
    return tuple(f for _, f, _, _ in string.Formatter().parse(template) if f)


def pattern(template: str, **values) -> str:
    """``template`` with the fields in ``values`` filled and the others left as wildcards
    (``pattern(RESULTS["figure"], name="fig1", ext="pdf")`` ->
    ``"results/{scene}/figures/fig1.pdf"``). ValueError naming a field the template lacks."""
    have = fields(template)
    extra = sorted(set(values) - set(have))
    if extra:
        raise ValueError(f"{template!r} has no field {extra} (fields: {list(have)})")
    return template.format(**{f: values.get(f, "{" + f + "}") for f in have})


def path(kind: str, **values) -> str:
    """The file of kind ``kind`` (a key of :data:`RESULTS`) with every field filled;
    ValueError naming an unknown kind or a missing or unknown field."""
    if kind not in RESULTS:
        raise ValueError(f"file kind {kind!r}: choose from {sorted(RESULTS)}")
    missing = [f for f in fields(RESULTS[kind]) if f not in values]
    if missing:
        raise ValueError(f"{kind} file {RESULTS[kind]!r}: give {missing}")
    return pattern(RESULTS[kind], **values)


def log(rule: str, stem: str, scene: str = "{scene}") -> str:
    """The log of a job (``scene`` a wildcard unless given)."""
    return LOG.format(scene=scene, rule=rule, stem=stem)


def benchmark(rule: str, stem: str, scene: str = "{scene}") -> str:
    """The benchmark file of a job (``scene`` a wildcard unless given)."""
    return BENCHMARK.format(scene=scene, rule=rule, stem=stem)


def theory_stem(loading: str, mode: str) -> str:
    """The stem ``<loading>_<mode>`` of a theory file, its job's log and benchmark
    (:data:`STEMS`); :func:`split_theory_stem` is its inverse."""
    return STEMS["theory"].format(loading=loading, mode=mode)


def split_theory_stem(stem: str, modes: Iterable[str]) -> tuple[str, str]:
    """(loading, mode) of a theory stem ``<loading>_<mode>`` (:func:`theory_stem`), the mode one
    of ``modes`` (the registry's names, or a scene's ``theory.modes``). Loadings and modes
    contain ``_``: the longest mode of ``modes`` that ends the stem after a non-empty loading
    (no registered mode ends with ``_<another mode>``, :func:`edwards.transport.modes.register`,
    so the split is unique). ValueError naming the stem when no mode fits."""
    fit = [m for m in modes if stem.endswith("_" + m) and len(stem) > len(m) + 1]
    if not fit:
        raise ValueError(f"{stem!r} is not <loading>_<mode> for a mode of {sorted(modes)}")
    mode = max(fit, key=len)
    return stem[: -len(mode) - 1], mode
