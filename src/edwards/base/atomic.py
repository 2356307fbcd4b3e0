"""Atomic output: every file the study writes appears under its final name only when complete.

A writer gets a temporary path in the destination's own folder (same file system, so the
final ``os.replace`` is atomic), writes there, and the file is renamed when the block ends
without an exception. An exception, Ctrl-C or SIGKILL leaves no file under the final name;
an exception also removes the temporary file (a SIGKILL can leave a hidden
``.<name>.<random>.tmp`` beside it, which no rule reads and the next write does not reuse).

The temporary file is fsync'ed before the rename and the folder after it, so a crash of
the machine cannot leave a complete name on incomplete content.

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


def _fsync(path: Path) -> None:
    """Flush a file's (or a folder's) data to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds.

    The parent folder is created. The temporary name keeps the destination's suffix (some
    writers, e.g. matplotlib, pick the format from it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        _fsync(tmp)  # the content on disk before the name points at it
        os.replace(tmp, path)
        _fsync(path.parent)  # and the rename itself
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
