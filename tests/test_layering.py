"""The package's import graph, read from the source (ast, every import including those inside
functions): no cycle, and the layering rules of the stages."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = "edwards"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in (SRC / PKG).rglob("*.py")}


def _resolve(node: ast.ImportFrom, here: str, is_pkg: bool) -> str:
    if not node.level:
        return node.module or ""
    base = here.split(".") if is_pkg else here.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """{module: modules of the package it imports} (``from X import y`` counts as an import
    of ``X.y`` when that is a module, else of ``X``)."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node, name, path.name == "__init__.py")
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    targets.append(sub if sub in mods else base)
            for t in targets:
                while t and t not in mods:        # edwards.x.y.attr -> the module edwards.x.y
                    t = t.rpartition(".")[0]
                if t and t != name:
                    graph[name].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_scan_sees_a_cycle_when_there_is_one():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(g) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_scan_reads_relative_and_lazy_imports():
    g = import_graph()
    assert "edwards.fits" in g["edwards.transport.solver"]          # from .. import fits
    assert "edwards.transport.modes" in g["edwards.config"]          # inside a function
    assert "edwards.transport.modes" in g["edwards.scene"]           # from .transport import modes


def test_the_package_has_no_import_cycle():
    assert cycles(import_graph()) == []


@pytest.mark.parametrize("module, forbidden", [
    ("edwards.dem", ("edwards.config",)),                 # the DEM does not read the validator
    ("edwards.report_aniso", ("edwards.figures", "edwards.figures_aniso",
                              "edwards.figure_specs")),   # the report draws nothing
    ("edwards.results_io", ("edwards.report", "edwards.report_md")),  # a reader, not a writer
    ("edwards.figures", ("edwards.figures_aniso",)),      # the extension imports the base
])
def test_layering(module, forbidden):
    """No module of ``module`` (a module or a subpackage) imports, directly or through other
    modules, any of ``forbidden``."""
    g = import_graph()
    starts = [m for m in g if m == module or m.startswith(module + ".")]
    seen, todo = set(), list(starts)
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo += g[m]
    assert not seen & set(forbidden), (module, sorted(seen & set(forbidden)))
