"""Rule names and benchmark paths of the workflow's jobs (imported by
``workflow/rules/common.smk``; used by the report's timings and the speed-accuracy table).

A *job* is ``(scene_of_job, rule, stem)``: its benchmark file is
``benchmarks/<scene_of_job>/<rule>/<stem>.tsv`` and its log
``logs/<scene_of_job>/<rule>/<stem>.log``. Reuse (``packings_from`` / ``tables_from``) is resolved
here, so that the report and the speed-accuracy table read the benchmark files of the scene that ran
each job.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..base import paths
from .config import reuse_scene


def benchmark_path(job: Sequence[str]) -> str:
    """``benchmarks/<scene>/<rule>/<stem>.tsv`` of a job ``(scene, rule, stem)``
    (:data:`edwards.base.paths.BENCHMARK`)."""
    scene, rule, stem = job
    return paths.benchmark(rule, stem, scene)


def scene_jobs(
    scene: str,
    scenes: Mapping,
    loadings: Sequence[str],
    *,
    fits: str | None = "own",
    modes: Sequence[str] | None = None,
) -> list[tuple[str, str, str]]:
    """The upstream jobs ``(scene_of_job, rule, stem)`` that scene ``scene``'s results need.

    ``pack`` jobs of the packings' owner, ``grains`` and ``merge`` of the tables' owner (one
    per seed of that owner, since its ensemble holds them all), ``dem_fits`` of ``scene``
    itself (``fits="own"``), of the tables' owner (``fits="tables"``) or none (``None``), and
    one ``theory`` job of ``scene`` per loading and mode (stem
    :func:`edwards.base.paths.theory_stem`; ``modes``
    None: every mode of the scene's ``theory.modes``).
    """
    p_scene = reuse_scene(scenes, scene, "packings")
    t_scene = reuse_scene(scenes, scene, "tables")
    seeds = list(scenes[t_scene]["seeds"])
    stem = paths.STEMS
    jobs = [(p_scene, "pack", stem["pack"].format(seed=s)) for s in seeds]
    jobs += [(t_scene, "grains", stem["grains"].format(seed=s)) for s in seeds]
    jobs.append((t_scene, "merge", stem["merge"]))
    if fits == "own":
        jobs.append((scene, "dem_fits", stem["dem_fits"]))
    elif fits == "tables":
        jobs.append((t_scene, "dem_fits", stem["dem_fits"]))
    elif fits is not None:
        raise ValueError(f"fits = {fits!r}: 'own', 'tables' or None")
    if modes is None:
        modes = scenes[scene]["theory"]["modes"]
    from ..transport import modes as _modes

    network = [m for m in modes if _modes.get(m).populations == "network"]
    jobs += [
        (scene, "theory", paths.theory_stem(lo, m))
        for lo in loadings
        for m in modes
        if m not in network
    ]
    if network:  # the force network ensemble: one job per packing and the summary
        jobs += [(scene, "fne", stem["fne"].format(seed=s)) for s in scenes[scene]["seeds"]]
        jobs.append((scene, "fne_summary", stem["fne_summary"]))
    return jobs
