"""What every output records about how it was made: versions, git commit, parameters."""

from __future__ import annotations

import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from . import __version__

#: Packages whose versions are recorded in every output.
TRACKED = ("numpy", "scipy", "numba", "llvmlite", "pandas", "h5py", "matplotlib",
           "seaborn", "snakemake")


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
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=where, capture_output=True, text=True, timeout=10).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def source_file(module) -> str:
    """The source file of an imported module: relative to the working directory when below
    it, absolute otherwise (a workflow input, so editing that code makes its outputs stale)."""
    import os

    path = os.path.abspath(module.__file__)
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


def h5_attrs(h5obj, params: dict | None = None) -> None:
    """Write versions, git commit and ``params`` (as JSON) into the attributes of ``h5obj``."""
    h5obj.attrs["package_version"] = __version__
    h5obj.attrs["versions"] = json.dumps(versions(), sort_keys=True)
    h5obj.attrs["git_commit"] = git_commit()
    if params is not None:
        h5obj.attrs["parameters"] = json.dumps(params, sort_keys=True, default=str)


class ProvenanceError(ValueError):
    """An input made with other parameters than the ones its consumer expects; the message
    names the file and the first differing key."""


def packing_parameters(scene, dem) -> dict:
    """The parameters that make a packing (besides the scene name and the seed), as the rule
    ``pack`` records them in the packing's ``parameters`` attribute and every consumer
    expects them: the DEM keys of the scene and the shared ``dem:`` settings
    (``stress_ratio`` only when it is not 1, so isotropic packings keep the parameters
    they always had)."""
    out = {k: scene[k] for k in ("n_grains", "diameter_min", "diameter_max", "pressure",
                                 "force_tolerance", "pressure_tolerance")}
    out.update(dt_max=dem["dt_max"], max_steps=dem["max_steps"])
    if scene.get("stress_ratio", 1.0) != 1.0:
        out["stress_ratio"] = scene["stress_ratio"]
    return out


def recorded_parameters(attrs, path, error=ProvenanceError) -> dict:
    """The ``parameters`` JSON of an HDF5 output's attributes, as a dict."""
    raw = attrs.get("parameters")
    if raw is None:
        raise error(f"{path}: attribute 'parameters' is missing: it does not say how it was "
                    f"made")
    try:
        out = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
    except (TypeError, ValueError) as exc:
        raise error(f"{path}: attribute 'parameters' is not JSON ({exc})") from exc
    if not isinstance(out, dict):
        raise error(f"{path}: attribute 'parameters' is not a JSON object")
    return out


def check_parameters(path, recorded, expected, *, what: str = "",
                     error=ProvenanceError) -> None:
    """Refuse an input whose recorded parameters differ from ``expected`` at any key of
    ``expected`` (a stale file of another config, e.g. written by an orphan job of an
    interrupted run after the config was edited). ``what`` prefixes the key in messages."""
    for k, want in expected.items():
        got = recorded.get(k, "<not recorded>") if isinstance(recorded, dict) else recorded
        if isinstance(want, dict) and isinstance(got, dict):
            check_parameters(path, got, want, what=f"{what}{k}.", error=error)
            continue
        if json.dumps(got, sort_keys=True) != json.dumps(want, sort_keys=True):
            raise error(f"{path}: made with {what}{k} = {got!r}, but this run expects "
                        f"{want!r}: it comes from another config (an orphan job of an "
                        f"interrupted run?); delete it and rerun")


def check_tables(path, expected: dict, error=ProvenanceError) -> None:
    """Refuse a tables file (per-seed or ensemble) not made from packings of ``expected``
    (:func:`tables_expectation`): its recorded packing parameters and boundary width, and its
    ``seeds``."""
    from .tables import read_attrs

    attrs = read_attrs(path)
    made = recorded_parameters(attrs, path, error)
    check_parameters(path, made, {k: v for k, v in expected.items() if k != "seeds"},
                     error=error)
    if "seeds" in expected and list(attrs["seeds"]) != list(expected["seeds"]):
        raise error(f"{path}: holds seeds {attrs['seeds']}, but this run expects "
                    f"{list(expected['seeds'])}: it comes from another config; delete it and "
                    f"rerun")


def tables_expectation(scene, dem) -> dict:
    """What a scene's ensemble tables must record: the packing parameters
    (:func:`packing_parameters`), ``boundary_width`` and the seeds in order."""
    return {"packing": packing_parameters(scene, dem),
            "boundary_width": scene["boundary_width"], "seeds": list(scene["seeds"])}
