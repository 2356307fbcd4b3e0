"""Functions stay short: ruff's too-many-statements rule (PLR0915, at most
``[tool.ruff.lint.pylint] max-statements`` statements per function, pylint's measure; the lint
test runs it), so that the length of a function does not depend on how the formatter lays out
its lines. A numba kernel is one loop nest that is not split into Python calls (a call inside
a hot loop costs numba more than its body), so it alone may carry ``# noqa: PLR0915``; this
test holds every such exemption to a numba kernel and checks the rule is configured."""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = ("src", "workflow", "tools", "perf", "tests")


def _is_numba(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Decorated with numba (``njit``, ``numba.jit(...)``, ``vectorize``, ...)."""
    return any(
        word in ast.unparse(d) for d in fn.decorator_list for word in ("jit", "vectorize", "numba")
    )


def exemptions(root: Path) -> list[tuple[str, str, bool]]:
    """``(file:line, function, is_numba)`` of every function whose ``def`` line carries
    ``noqa: PLR0915`` under ``root``."""
    out = []
    for path in sorted(root.rglob("*.py")):
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text, filename=str(path))):
            if (
                isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                and "PLR0915" in lines[node.lineno - 1]
            ):
                out.append((f"{path.relative_to(root)}:{node.lineno}", node.name, _is_numba(node)))
    return out


def test_the_statement_limit_is_configured_and_checked():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["ruff"]["lint"]
    assert "PLR0915" in cfg["select"]
    assert 0 < cfg["pylint"]["max-statements"] <= 50


def test_only_numba_kernels_are_exempt_from_the_statement_limit():
    found = [e for d in CODE for e in exemptions(ROOT / d)]
    assert found, "no exemption found: the scan or the kernels moved"
    assert [e[:2] for e in found if not e[2]] == []


def test_the_rule_catches_a_long_function(tmp_path):
    def body(n):
        return "".join(f"    x{i} = {i}\n" for i in range(n))

    (tmp_path / "m.py").write_text(f"def long():\n{body(51)}\n\ndef fits():\n{body(50)}\n")
    (tmp_path / "pyproject.toml").write_text(
        '[tool.ruff.lint]\nselect = ["PLR0915"]\n[tool.ruff.lint.pylint]\nmax-statements = 50\n'
    )
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--output-format", "concise", "m.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1
    assert "m.py:1:5: PLR0915" in proc.stdout and "fits" not in proc.stdout
