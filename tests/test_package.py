"""The package's own index: every module listed once in edwards.MODULES and its docstring."""

from __future__ import annotations

import importlib

import pytest

import edwards
from conftest import ROOT


def test_the_module_list_is_complete_and_importable():
    pkg = ROOT / "src" / "edwards"
    files = {p.stem for p in pkg.glob("*.py") if p.stem != "__init__"}
    files |= {p.parent.name for p in pkg.glob("*/__init__.py")}  # subpackages (dem, transport)
    assert set(edwards.MODULES) == files
    assert len(edwards.MODULES) == len(set(edwards.MODULES))
    for name in edwards.MODULES:
        importlib.import_module(f"edwards.{name}")
        assert f":mod:`edwards.{name}`" in edwards.__doc__, name


@pytest.mark.slow  # runs Snakemake
def test_snakemake_runs_of_the_tests_leave_no_runtime_cache_behind(tmp_path):
    """A run through the tests' launcher (a fork that ends with os._exit) removes the runtime
    source cache it made under the user's cache folder (here a private one)."""
    import os

    from conftest import SERVER, copy_workflow

    wf = copy_workflow(tmp_path / "wf")
    cache = tmp_path / "cache"
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    proc = SERVER.run(
        ["--cores", "1", "-n", "--config", "scene=smoke"], wf, env, 300, str(tmp_path)
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    runtime = cache / "snakemake" / "snakemake" / "source-cache" / "snakemake-runtime-cache"
    assert runtime.is_dir()  # the run did use the private cache ...
    assert list(runtime.iterdir()) == []  # ... and left nothing in it


def test_every_module_of_a_stage_folder_is_in_the_module_list():
    """A stage folder whose ``__init__`` is only a docstring (not an engine with its own
    interface, as :mod:`edwards.dem`) has each of its modules named in the package's index."""
    import ast

    for stage in edwards.STAGES:
        folder = ROOT / "src" / "edwards" / stage
        init = ast.parse((folder / "__init__.py").read_text())
        if len(init.body) > 1:
            continue
        names = {p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
        names |= {p.parent.name for p in folder.glob("*/__init__.py")}
        assert names, stage
        for name in names:
            importlib.import_module(f"edwards.{stage}.{name}")
            assert f":mod:`edwards.{stage}.{name}`" in edwards.__doc__, (stage, name)


def test_the_stages_are_the_package_folders():
    folders = {p.parent.name for p in (ROOT / "src" / "edwards").glob("*/__init__.py")}
    assert folders == set(edwards.STAGES)


def test_a_test_that_starts_snakemake_unmarked_is_refused(tmp_path):
    """The rule of slow marking (conftest.require_slow): this test is not marked slow, so
    starting Snakemake from it fails before Snakemake starts, naming the test."""
    from conftest import SERVER, require_slow

    with pytest.raises(
        AssertionError,
        match="test_package.py::test_a_test_that_starts_snakemake"
        "_unmarked_is_refused starts Snakemake but is not",
    ):
        SERVER.run(["--version"], tmp_path, {}, 10, str(tmp_path))
    with pytest.raises(AssertionError, match="not marked slow"):
        require_slow()


@pytest.mark.slow
def test_a_slow_test_may_start_snakemake():
    from conftest import require_slow

    require_slow()  # marked: passes


def test_no_test_module_imports_another():
    """Shared test code lives in tests/helpers.py (or conftest and the reference modules):
    a test module never imports from another test module."""
    import re

    tests = sorted((ROOT / "tests").glob("test_*.py"))
    assert tests
    pattern = re.compile(r"^\s*(from\s+test_\w+\s+import|import\s+test_\w+)", re.M)
    bad = {p.name: pattern.findall(p.read_text()) for p in tests}
    assert {k: v for k, v in bad.items() if v} == {}
