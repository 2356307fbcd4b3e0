"""Progress lines of long jobs: elapsed time and the stopping rule in every line (unit), the
DEM protocol's step and residual lines, and the smoke scene's theory log."""

from __future__ import annotations

import re

import pytest

from edwards import dem
from edwards.pipeline.progress import with_elapsed


def test_with_elapsed_prefixes_the_time_and_adds_the_stopping_rule():
    ticks = iter([100.0, 101.5, 163.25])
    lines: list[str] = []
    say = with_elapsed(
        lines.append, clock=lambda: next(ticks), max_iterations=60, tolerance_l1=1e-4
    )
    say("start (flat measure): sigma=0.3")
    say("iteration 7: L1=3.2e-03 dpar=1e-02")
    assert lines == [
        "[elapsed     1.5 s] start (flat measure): sigma=0.3",
        "[elapsed    63.2 s] iteration 7: L1=3.2e-03 dpar=1e-02 [7/60; stops at L1 < 0.0001]",
    ]
    plain: list[str] = []
    ticks2 = iter([0.0, 2.0])
    with_elapsed(plain.append, clock=lambda: next(ticks2))("iteration 3: L1=1")
    assert plain == ["[elapsed     2.0 s] iteration 3: L1=1"]  # no rule given


def test_the_dem_protocol_reports_step_residual_and_its_targets():
    lines: list[str] = []
    dem.pack(
        120,
        1.0,
        1.5,
        1e-3,
        3,
        progress=with_elapsed(lines.append),
        progress_seconds=0.0,
        certify=False,
    )
    steps = [ln for ln in lines if " step " in ln]
    assert len(steps) >= 2  # at least one line per stage (two rungs)
    pat = re.compile(
        r"^\[elapsed +([\d.]+) s\] stage p=\S+ step (\d+) \(budget (\d+)\) "
        r"P = \S+ max\|F\|/<f> = (\S+) \(stage stops at (\S+)\)"
    )
    parsed = [pat.match(ln) for ln in steps]
    assert all(parsed), steps[:3]
    elapsed = [float(m.group(1)) for m in parsed]
    step = [int(m.group(2)) for m in parsed]
    assert elapsed == sorted(elapsed) and step == sorted(step) and step[0] > 0
    assert all(int(m.group(3)) == 3_000_000 for m in parsed)  # pack()'s default budget
    # the last line of the final stage has reached its target
    last = parsed[-1]
    assert float(last.group(4)) <= float(last.group(5))


@pytest.mark.slow
def test_the_theory_log_of_the_smoke_scene_shows_each_iteration_against_its_rule(smoke_workflow):
    from helpers import build_smoke

    build_smoke(smoke_workflow)
    text = (smoke_workflow / "logs/smoke/theory/isotropic_full.log").read_text()
    # the stopping rule the log must state: the smoke scene's own settings (schema defaults
    # filled in), not numbers copied here
    theory = _smoke_theory(smoke_workflow)
    tol = re.escape(format(float(theory["tolerance_l1"]), "g"))
    rule = rf"\[(\d+)/{int(theory['max_iterations'])}; stops at L1 < {tol}\]$"
    its = re.findall(
        r"\[elapsed +([\d.]+) s\] iteration (\d+): L1=(\S+) .*" + rule, text, flags=re.M
    )
    assert len(its) >= 3
    assert [int(i[1]) for i in its] == list(range(1, len(its) + 1))
    assert all(int(i[1]) == int(i[3]) for i in its)
    assert [float(i[0]) for i in its] == sorted(float(i[0]) for i in its)


def _smoke_theory(workflow) -> dict:
    """The smoke scene's ``theory:`` block as the workflow validates it (defaults filled)."""
    import yaml
    from snakemake.utils import validate

    with open(workflow / "config" / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    validate(cfg, str(workflow / "workflow" / "schemas" / "config.schema.yaml"))
    return cfg["scenes"]["smoke"]["theory"]
