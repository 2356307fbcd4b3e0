"""What every output records about how it was made: versions, git commit, parameters."""

from __future__ import annotations

import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path

#: The package's version (also ``edwards.__version__``; pyproject.toml, CITATION.cff and
#: CHANGELOG.md name the same, tests/test_release.py checks it), recorded in every output.
__version__ = "0.8.0"

#: Packages whose versions are recorded in every output.
TRACKED = (
    "numpy",
    "scipy",
    "numba",
    "llvmlite",
    "pandas",
    "h5py",
    "matplotlib",
    "seaborn",
    "snakemake",
)


def versions() -> dict[str, str]:
    """Versions of Python, this package and the tracked dependencies, as strings."""
    out = {"python": platform.python_version(), "edwards": __version__}
    for name in TRACKED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_commit(path: str | Path | None = None) -> str:
    """The git commit of the checkout holding ``path`` (default: this file), or ``"unknown"``.

    A ``+dirty`` suffix marks uncommitted changes to tracked files.
    """
    where = Path(path) if path is not None else Path(__file__).resolve().parent
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _workflow_path(path) -> str:
    import os

    path = os.path.abspath(path)
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


def source_file(module) -> str:
    """The source file of an imported module: relative to the working directory when below
    it, absolute otherwise (a workflow input, so editing that code makes its outputs stale)."""
    return _workflow_path(module.__file__)


def package_files(folder: str) -> list[str]:
    """Every source file of one folder of the package (``folder`` below ``edwards/``, e.g. a
    stage ``"report"`` or ``"studies/sensitivity"``), subfolders included, in path order, as
    :func:`source_file` gives them: the code of the rules of that stage, so that a module
    added to the folder is covered without editing a list."""
    root = Path(__file__).resolve().parents[1]
    where = root / folder
    if not (where / "__init__.py").is_file():
        raise ValueError(f"'{folder}' is not a folder of the package ({root})")
    return [_workflow_path(p) for p in sorted(where.rglob("*.py"))]


def h5_attrs(h5obj, params: dict | None = None, made_from: dict | None = None) -> None:
    """Write versions, git commit, ``params`` and ``made_from`` (the parameters of the inputs,
    checked by the consumers: :mod:`edwards.pipeline.lineage`), both as JSON, into the
    attributes of ``h5obj``."""
    h5obj.attrs["package_version"] = __version__
    h5obj.attrs["versions"] = json.dumps(versions(), sort_keys=True)
    h5obj.attrs["git_commit"] = git_commit()
    if params is not None:
        h5obj.attrs["parameters"] = json.dumps(params, sort_keys=True, default=str)
    if made_from is not None:
        h5obj.attrs["made_from"] = json.dumps(made_from, sort_keys=True)
