"""No function of the package is longer than 80 lines, numba kernels apart: a longer one is
split into named steps. Read from the source with ast (every function and method, nested
ones too; a function's length runs from its ``def`` line to its last line, docstring
included)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
MAX_LINES = 80


def _is_numba(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Decorated with numba (``njit``, ``numba.jit(...)``, ``vectorize``, ...)."""
    return any(word in ast.unparse(d) for d in fn.decorator_list
               for word in ("jit", "vectorize", "numba"))


def long_functions(root: Path = SRC, limit: int = MAX_LINES) -> list[str]:
    """``file:line name (n lines)`` of every function under ``root`` longer than ``limit``
    lines that is not a numba kernel."""
    out = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                    and not _is_numba(node):
                n = node.end_lineno - node.lineno + 1
                if n > limit:
                    out.append(f"{path.relative_to(root)}:{node.lineno} {node.name} ({n} lines)")
    return out


def test_no_function_outside_numba_kernels_is_longer_than_80_lines():
    assert long_functions() == []


def test_the_scan_counts_lines_and_spares_numba_kernels(tmp_path):
    body = "".join(f"    x{i} = {i}\n" for i in range(80))
    (tmp_path / "m.py").write_text(
        f"def long():\n{body}\n"                          # 81 lines: too long
        f"def fits():\n{body[:-len('    x79 = 79')-1]}\n"  # 80 lines: allowed
        f"class C:\n    def method(self):\n{body.replace('    ', '        ')}\n"
        f"@numba.njit(cache=True)\ndef kernel():\n{body}\n"
        f"@njit\ndef kernel2():\n{body}\n")
    assert long_functions(tmp_path) == ["m.py:1 long (81 lines)", "m.py:165 method (81 lines)"]
