"""The code as written: ruff's lint (pyflakes, pycodestyle at the line length of
pyproject.toml, ``[tool.ruff]``, and the statement limit of a function) finds nothing in the
package, the workflow, the tools, the benchmarks and the tests, and ``ruff format`` would
change none of them (``[tool.ruff.format]``)."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT

#: Every folder of Python code in the checkout.
CODE = ("src", "workflow", "tools", "perf", "tests")


def test_the_code_has_no_lint():
    folders = [d for d in CODE if (ROOT / d).is_dir()]
    assert folders == list(CODE)  # no folder moved away unnoticed
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ruff",
            "check",
            "--no-cache",
            "--output-format",
            "concise",
            *folders,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_the_code_is_formatted():
    folders = [d for d in CODE if (ROOT / d).is_dir()]
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--check", "--no-cache", *folders],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
