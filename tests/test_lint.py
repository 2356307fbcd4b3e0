"""The code as written: ruff's lint (pyflakes and pycodestyle at the line length of
pyproject.toml, ``[tool.ruff]``) finds nothing in the package, the workflow, the tools, the
benchmarks and the tests."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT

#: Every folder of Python code in the checkout.
CODE = ("src", "workflow", "tools", "perf", "tests")


def test_the_code_has_no_lint():
    folders = [d for d in CODE if (ROOT / d).is_dir()]
    assert folders == list(CODE)                       # no folder moved away unnoticed
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache",
                           "--output-format", "concise", *folders],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
