"""The package's own index: every module listed once in edwards.MODULES and its docstring."""

from __future__ import annotations

import importlib

import edwards
from conftest import ROOT


def test_the_module_list_is_complete_and_importable():
    pkg = ROOT / "src" / "edwards"
    files = {p.stem for p in pkg.glob("*.py") if p.stem != "__init__"}
    files |= {p.parent.name for p in pkg.glob("*/__init__.py")}     # subpackages (dem, transport)
    assert set(edwards.MODULES) == files
    assert len(edwards.MODULES) == len(set(edwards.MODULES))
    for name in edwards.MODULES:
        importlib.import_module(f"edwards.{name}")
        assert f":mod:`edwards.{name}`" in edwards.__doc__, name
