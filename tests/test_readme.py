"""The README's two set-up commands, CI running exactly the README's test command, the
rerun table of docs/running.md against the plans of tests/test_rerun.py, and the
documentation's links."""

import re

import pytest

from conftest import ROOT

#: What each group of tests/test_rerun.py changes, as the rerun table says it.
CHANGED = {
    "DEM key": "a DEM key (`n_grains`, `diameter_min`, `diameter_max`, `pressure`, "
    "`stress_ratio`, `force_tolerance`, `pressure_tolerance`, `minimiser`)",
    "DEM integrator": "a key of `dem:` (e.g. `dem.dt_max`)",
    "boundary": "`boundary_width`",
    "fit.n_bootstrap": "`fit.n_bootstrap`, `fit.min_samples`",
    "fit.seed": "`fit.seed` (also the figures' resampling seed)",
    "theory": "a `theory:` key",
    "loading": "a loading's `ratio` (a loading the figures do not draw)",
    "figures.n_resample": "`figures.n_resample`",
    "figures.window_diameters": "`figures.window_diameters`",
    "report": "a `report:` key",
}
MARK = "<!-- rerun table: generated from tests/helpers.py GROUPS (tests/test_readme.py) -->"


def _jobs(plan: dict) -> str:
    """The rules of a plan in workflow order, figures by number."""
    order = ["pack", "grains", "merge", "dem_fits", "theory"]
    rules = sorted(plan, key=lambda r: (order.index(r) if r in order else len(order), r))
    out = [f"`{r}`" if not r.startswith("fig") else f"fig. {r[3]}" for r in rules]
    return ", ".join(out)


def rerun_table() -> str:
    """The rerun table of docs/running.md, rendered from the plans of tests/test_rerun.py."""
    from helpers import GROUPS

    rows = ["| changed | rerun (the smoke scene's plan) |", "|---|---|"]
    rows += [f"| {CHANGED[g]} | {_jobs(plan)} |" for g, (_, plan) in GROUPS.items()]
    return "\n".join(rows)


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    test_cmd = 'python -m pip install -e ".[test]" && python -m pytest'
    assert test_cmd in readme
    assert test_cmd in ci.splitlines()
    # the first command installs the exact versions of the lock (tests/test_environment.py)
    assert "pip install -r requirements.lock -e . && snakemake --cores 2" in readme


def test_the_rerun_table_is_the_plans_of_test_rerun():
    """docs/running.md holds the table rendered from tests/test_rerun.py's plans (that test
    dry-runs each change on the smoke scene and checks the plan); regenerate it with
    ``python -c "import sys; sys.path.insert(0, 'tests'); import test_readme;
    print(test_readme.rerun_table())"``."""
    text = (ROOT / "docs" / "running.md").read_text()
    assert MARK in text
    table = text.split(MARK, 1)[1].strip().split("\n\n", 1)[0]
    assert table == rerun_table()
    from helpers import GROUPS

    assert set(CHANGED) == set(GROUPS)
    # the theory reruns figs. 1, 3, 4 and 5 on a scene with a theory by Z (issue 35's stale row)
    assert "| a `theory:` key | `theory`, fig. 1, fig. 3, fig. 4, fig. 5, `report` |" in table


@pytest.mark.parametrize(
    "page", ["README.md", "docs/README.md", "results/README.md", "config/README.md"]
)
def test_relative_links_point_to_files(page):
    """Every relative link of the README and the documentation index names a file of the
    repository (the pages others add, docs/fne.md, docs/verdicts.md, docs/theory-numerics.md,
    may be absent while they are written)."""
    path = ROOT / page
    pending = {"fne.md", "verdicts.md", "theory-numerics.md"}
    for target in re.findall(r"\]\(([^)#:]+)\)", path.read_text()):
        if target.split("/")[-1] in pending:
            continue
        assert (path.parent / target).exists(), f"{page}: link to {target}"


def test_the_readme_is_a_quick_start():
    """One screen a section, no counts or timings that go stale (those live in perf/)."""
    text = (ROOT / "README.md").read_text()
    sections = re.split(r"(?m)^## ", text)[1:]
    assert [s.split("\n", 1)[0] for s in sections] == [
        "1. Install",
        "2. A first run: the smoke scene",
        "3. The paper's scene",
        "4. One figure",
        "5. The HTML report",
        "6. Reading the results in Python",
        "7. Citing",
    ]
    for s in sections:
        assert len(s.splitlines()) <= 30, s.split("\n", 1)[0]
    assert not re.search(r"\d+(\.\d+)? ?(s|min|minutes|seconds)\b", text)


def _config_readme():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "config_readme", ROOT / "tools" / "config_readme.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_config_readme_documents_every_key_of_the_schema():
    """config/README.md is generated from the schema (tools/config_readme.py): every key path
    with its type, default and a description; rerun the script after a schema change."""
    import yaml

    mod = _config_readme()
    schema = yaml.safe_load(mod.SCHEMA.read_text())
    assert (ROOT / "config" / "README.md").read_text() == mod.render(schema)
    paths = [p for p, _ in mod.keys(schema)]
    assert {
        "scene",
        "scenes.<name>.seeds",
        "scenes.<name>.theory.n_loads",
        "loadings.<name>.ratio",
        "dem.dt_max",
        "tradeoff.knobs.<name>.settings",
    } <= set(paths)
    for path, node in mod.keys(schema):
        assert node.get("description"), f"{path}: no description in the schema"
