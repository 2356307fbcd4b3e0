"""The package's import graph, read from the source (ast, every import including those inside
functions): no cycle, and no stage imports a later one (the order is :data:`edwards.STAGES`)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import edwards

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = "edwards"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules(src: Path = SRC) -> dict[str, Path]:
    return {_module_name(p): p for p in (src / PKG).rglob("*.py")}


def _resolve(node: ast.ImportFrom, here: str, is_pkg: bool) -> str:
    if not node.level:
        return node.module or ""
    base = here.split(".") if is_pkg else here.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(sources: dict[str, str] | None = None) -> dict[str, set[str]]:
    """{module: modules of the package it imports} (``from X import y`` counts as an import
    of ``X.y`` when that is a module, else of ``X``). ``sources``: {module: its text} to use
    instead of the files (a test's changed tree)."""
    mods = _modules()
    texts = {m: p.read_text() for m, p in mods.items()} | (sources or {})
    graph: dict[str, set[str]] = {m: set() for m in texts}
    for name, text in texts.items():
        is_pkg = name == PKG or (name in mods and mods[name].name == "__init__.py")
        for node in ast.walk(ast.parse(text, filename=name)):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node, name, is_pkg)
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    targets.append(sub if sub in texts else base)
            for t in targets:
                while t and t not in texts:  # edwards.x.y.attr -> the module edwards.x.y
                    t = t.rpartition(".")[0]
                if t and t != name:
                    graph[name].add(t)
    return graph


def stage(module: str) -> int:
    """Rank of a module's stage in :data:`edwards.STAGES`; the package's face and its modules
    at the top level (:mod:`edwards.results`) come after every stage."""
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in edwards.STAGES:
        return edwards.STAGES.index(parts[1])
    return len(edwards.STAGES)


def later_stage_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Every (importer, imported) where the imported module's stage comes later."""
    return sorted((m, t) for m, ts in graph.items() for t in ts if stage(t) > stage(m))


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
    assert "edwards.stats.fits" in g["edwards.transport.solver"]  # absolute
    assert "edwards.transport.fitting" in g["edwards.transport.io"]  # from .fitting import
    assert "edwards.transport.modes" in g["edwards.pipeline.config"]  # inside a function


def test_every_module_is_in_a_stage_or_at_the_top():
    tops = {m for m in import_graph() if stage(m) == len(edwards.STAGES)}
    assert tops == {"edwards", "edwards.results"}


def test_the_package_has_no_import_cycle():
    assert cycles(import_graph()) == []


def test_no_stage_imports_a_later_stage():
    assert later_stage_imports(import_graph()) == []


@pytest.mark.parametrize(
    "module, line, found",
    [
        # a format that reads the report's writer (the edge results_io -> report once had)
        (
            "edwards.formats.fits_json",
            "from edwards.report import sections",
            ("edwards.formats.fits_json", "edwards.report.sections"),
        ),
        # the DEM reading the config validator, relatively and inside a function
        (
            "edwards.dem.protocol",
            "def f():\n    from ..pipeline.config import check_scene",
            ("edwards.dem.protocol", "edwards.pipeline.config"),
        ),
    ],
)
def test_the_scan_catches_an_import_from_a_later_stage(module, line, found):
    text = _modules()[module].read_text() + "\n\n" + line + "\n"
    assert found in later_stage_imports(import_graph({module: text}))


def test_the_scan_catches_a_cycle_inside_one_stage():
    """figures.plots importing figures.specs (which imports plots) closes a cycle."""
    text = _modules()["edwards.figures.plots"].read_text() + "\nfrom . import specs\n"
    assert ["edwards.figures.plots", "edwards.figures.specs"] in cycles(
        import_graph({"edwards.figures.plots": text})
    )


@pytest.mark.parametrize(
    "module, forbidden",
    [
        ("edwards.report", ("edwards.figures",))  # the report draws nothing
    ],
)
def test_layering(module, forbidden):
    """No module of ``module`` imports, directly or through other modules, a module of any of
    the packages ``forbidden`` (rules within the order of the stages)."""
    g = import_graph()
    seen, todo = set(), [m for m in g if m == module or m.startswith(module + ".")]
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo += g[m]
    bad = sorted(m for m in seen for f in forbidden if m == f or m.startswith(f + "."))
    assert not bad, (module, bad)
