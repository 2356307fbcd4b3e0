"""Atomic output: every file the study writes appears under its final name only when complete.

A writer gets a temporary path in the destination's own folder (same file system, so the
final ``os.replace`` is atomic), writes there, and the file is renamed when the block ends
without an exception. An exception, Ctrl-C or SIGKILL leaves no file under the final name;
an exception also removes the temporary file (a SIGKILL can leave a hidden
``.<name>.<random>.tmp`` beside it, which no rule reads and the next write does not reuse).

Files are created with mode 0644 less the process umask, like any ``open(..., "w")``.

.. code-block:: python

    with atomic_path("results/paper/figures/fig1.pdf") as tmp:
        fig.savefig(tmp, format="pdf")
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Iterator, Mapping

__all__ = ["atomic_path", "write_text", "write_json"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds.

    The parent folder is created. The temporary name keeps the destination's suffix (some
    writers, e.g. matplotlib, pick the format from it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                               dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: str | Path, obj: Mapping) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically; NaN and infinity are refused
    (``ValueError``) so that every number in a JSON output is finite or ``null``."""
    return write_text(path, json.dumps(obj, indent=1, allow_nan=False) + "\n")
