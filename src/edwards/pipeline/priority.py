"""Job priorities from expected cost: the longest jobs start first when the cores are few.

Snakemake starts, among the jobs whose inputs are ready, the one of highest ``priority``; on two
cores the five theory jobs of the paper scene finish soonest when the longest starts first
(the last job to start should be a short one). Each rule that wants a priority registers a
*cost model* here, ``model(scene_cfg, wildcards) -> expected CPU seconds`` (``scene_cfg`` the
validated scene block, ``wildcards`` the job's wildcards as a mapping), and declares
``priority: lambda w: job_priority("<rule>", scene_cfg(w.scene), w)`` in its rules file.
A new rule (for instance a per-packing force-network ensemble) adds its own model with
:func:`register` beside its rule; :func:`job_priority` of an unregistered rule is 0.

The theory's model (:func:`theory_cost`) is a start-up cost plus a per-mode cost per million
states, measured from the paper scene's benchmark files (``perf/bench_workflow.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ..transport import modes as _modes

#: rule name -> cost model (module docstring).
COST_MODELS: dict[str, Callable[[Mapping, Mapping], float]] = {}

#: CPU seconds of a theory job besides its solves: imports, numba cache, reading the tables.
THEORY_STARTUP_S = 4.0
#: CPU seconds of one theory job per million states of one population (n_fabrics x n_loads),
#: by mode: the paper scene's theory jobs (20,000 x 128 states; each job with its refinement
#: check, a by-Z job with its populations) on a shared 2-core machine,
#: perf/bench_theory_floor.md (``separable_geometric``, which iterates plainly: the plain
#: separable job's cost there). Only the order matters for priorities.
THEORY_S_PER_MSTATE = {
    "full": 12.0,
    "separable": 11.0,
    "separable_geometric": 27.0,
    "full_by_z": 61.0,
    "separable_by_z": 57.0,
    "dem_p_by_z": 8.0,
}


def register(rule: str, model: Callable[[Mapping, Mapping], float]) -> None:
    """Give ``rule`` the cost model ``model(scene_cfg, wildcards) -> CPU seconds``."""
    if not callable(model):
        raise TypeError(f"cost model of rule {rule!r}: {model!r} is not callable")
    COST_MODELS[rule] = model


def theory_cost(scene_cfg: Mapping, wildcards: Mapping) -> float:
    """Expected CPU seconds of the theory job of ``wildcards["mode"]`` in a scene whose
    ``theory:`` block is ``scene_cfg["theory"]``; ValueError naming an unknown mode."""
    mode = wildcards["mode"]
    if mode not in THEORY_S_PER_MSTATE:
        _modes.get(mode)  # ValueError for a mode that is not registered at all
        per = max(THEORY_S_PER_MSTATE.values())  # a new mode: assume it is long
    else:
        per = THEORY_S_PER_MSTATE[mode]
    th = scene_cfg["theory"]
    return THEORY_STARTUP_S + per * float(th["n_fabrics"]) * float(th["n_loads"]) / 1e6


def job_priority(rule: str, scene_cfg: Mapping, wildcards: Mapping) -> float:
    """The ``priority`` of a job of ``rule``: its expected CPU seconds to 0.01 s (0 for a rule
    without a cost model), so that small scenes keep the order too."""
    model = COST_MODELS.get(rule)
    return 0.0 if model is None else round(float(model(scene_cfg, wildcards)), 2)


register("theory", theory_cost)
