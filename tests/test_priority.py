"""edwards.pipeline.priority: job priorities from expected cost, and the hook for new rules."""

from __future__ import annotations

import pytest

from edwards.pipeline import priority

SCENE = {"theory": {"n_fabrics": 20000, "n_loads": 128}}


def test_the_longest_theory_jobs_come_first():
    p = {
        m: priority.job_priority("theory", SCENE, {"mode": m}) for m in priority.THEORY_S_PER_MSTATE
    }
    order = sorted(p, key=p.get, reverse=True)
    assert order[0] == max(priority.THEORY_S_PER_MSTATE, key=priority.THEORY_S_PER_MSTATE.get)
    assert order[-1] == "dem_p_by_z"
    small = priority.job_priority(
        "theory", {"theory": {"n_fabrics": 2000, "n_loads": 16}}, {"mode": "full"}
    )
    assert 0 < small < p["full"]


def test_a_new_rule_registers_its_cost_model_and_an_unknown_one_has_priority_zero():
    assert priority.job_priority("no_such_rule", SCENE, {}) == 0.0
    priority.register("test_rule", lambda sc, w: 12.345)
    try:
        assert priority.job_priority("test_rule", SCENE, {}) == 12.35
    finally:
        priority.COST_MODELS.pop("test_rule")
    with pytest.raises(TypeError, match="not callable"):
        priority.register("test_rule", 3)
    with pytest.raises(ValueError, match="no_mode"):
        priority.theory_cost(SCENE, {"mode": "no_mode"})
