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

#: Output files, by kind.
RESULTS = {
    "packing": "results/{scene}/packings/seed{seed}.h5",
    "tables": "results/{scene}/tables/seed{seed}.h5",
    "ensemble": "results/{scene}/tables/ensemble.h5",
    "dem_fits": "results/{scene}/tables/dem_fits.json",
    "theory": "results/{scene}/theory/{loading}_{mode}.h5",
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
}
#: Log and benchmark (wall time, memory) of a job ``(scene, rule, stem)`` of a scene.
LOG = "logs/{scene}/{rule}/{stem}.log"
BENCHMARK = "benchmarks/{scene}/{rule}/{stem}.tsv"
#: Log and benchmark of a job of the speed-accuracy study (no scene).
STUDY_LOG = "logs/tradeoff/{rule}.log"
STUDY_BENCHMARK = "benchmarks/tradeoff/{rule}.tsv"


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
