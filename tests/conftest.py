"""Shared fixtures: a copy of the workflow in a temporary folder, and a Snakemake runner."""

from __future__ import annotations

import os

# One BLAS thread in the test process, in Snakemake's own process and in the helper of
# snakemake_server (Snakemake sets the same for every job from its `threads:`): on a machine
# whose cores are already busy, multi-threaded OpenBLAS spins (`numpy.polynomial.legendre.
# leggauss(1024)`, run when edwards.stats.fits is imported: 0.2 s of CPU on one thread, 5.6 s on
# two under load). Read when numpy loads, so set before anything imports it.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import functools  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from snakemake_server import Server  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: The test being run (:func:`pytest_runtest_protocol`), for the rule of :func:`require_slow`.
_RUNNING: dict = {"item": None}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    _RUNNING["item"] = item  # set before its fixtures, so theirs count as its own
    try:
        yield
    finally:
        _RUNNING["item"] = None


def require_slow(what: str = "Snakemake") -> None:
    """The rule of slow marking: a test that starts Snakemake (itself or through a fixture)
    carries ``@pytest.mark.slow``, so the fast loop ``-m "not slow"`` never starts it. Raises
    AssertionError naming the test otherwise; outside a test (no item running) it passes."""
    item = _RUNNING["item"]
    if item is not None and item.get_closest_marker("slow") is None:
        raise AssertionError(
            f"{item.nodeid} starts {what} but is not marked slow: add "
            "@pytest.mark.slow (the rule of tests/conftest.py)"
        )


class _SlowOnlyServer(Server):
    """:class:`snakemake_server.Server` that enforces :func:`require_slow` on every run."""

    def run(self, *args, **kwargs):
        require_slow()
        return super().run(*args, **kwargs)

    def start(self, *args, **kwargs):
        require_slow()
        return super().start(*args, **kwargs)


#: Every :func:`run_snakemake` goes through one helper process (see snakemake_server).
SERVER = _SlowOnlyServer()
_OUT = tempfile.mkdtemp(prefix="snakemake-runs-")
WORKFLOW_PARTS = ("Snakefile", "workflow", "config", "profiles", "environment.yml")


def json_numbers(obj):
    """Every number (not a bool) in a parsed JSON value, depth first."""
    if isinstance(obj, dict):
        for v in obj.values():
            yield from json_numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from json_numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield obj


@functools.cache
def _small_dem_summary() -> str:
    from edwards.stats.ensemble import dem_summary
    from helpers import synthetic_tables

    g, c = synthetic_tables(n_seeds=2)
    return json.dumps(dem_summary(g, c, n_bootstrap=10, histograms=False))


def dem_fits_of(values=None, **fields):
    """A valid :class:`edwards.formats.fits_json.DemFits` of small synthetic tables.
    ``values`` {(quantity, population) or (quantity, population, estimator): (value, ci95)}
    sets those estimates (value None: not fitted); ``fields`` sets top-level fields (e.g.
    ``made_from``)."""
    from edwards.formats.fits_json import DemFits

    obj = json.loads(_small_dem_summary())
    for (q, pop, *est), (v, ci) in (values or {}).items():
        e = obj[q][str(pop)]
        e = e["estimators"][est[0]] if est else e
        e.update(
            value=v,
            ci95=None if v is None or ci is None else list(ci),
            status="fitted" if v is not None else "not fitted (a test)",
        )
    obj.update(fields)
    return DemFits.from_json(obj)


def copy_workflow(dest: Path) -> Path:
    """Copy the Snakefile, workflow/, config/, profiles/ and environment.yml into ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for part in WORKFLOW_PARTS:
        src = ROOT / part
        if src.is_dir():
            shutil.copytree(src, dest / part, ignore=shutil.ignore_patterns("__pycache__"))
        elif src.exists():
            shutil.copy2(src, dest / part)
    return dest


def run_snakemake(
    workdir: Path, *args: str, check: bool = True, timeout: float = 900
) -> subprocess.CompletedProcess:
    """Run ``snakemake --cores 2 ARGS`` in ``workdir`` with this interpreter (as ``python -m
    snakemake`` would, through :data:`SERVER`); return the completed process."""
    proc = SERVER.run(["--cores", "2", *args], workdir, dict(os.environ), timeout, _OUT)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed ({proc.returncode}):\n"
            f"--- stdout ---\n{proc.stdout[-5000:]}\n--- stderr ---\n{proc.stderr[-8000:]}"
        )
    return proc


def start_snakemake(workdir: Path, *args: str):
    """Start ``snakemake --cores 2 ARGS`` in ``workdir`` in a session of its own and return at
    once: a handle with ``pid`` (also the session's and process group's id), ``poll()`` and
    ``wait()`` (:class:`snakemake_server.Run`). Its output goes to files (not read here)."""
    return SERVER.start(["--cores", "2", *args], workdir, dict(os.environ), _OUT)


@pytest.fixture
def workflow_dir(tmp_path):
    """A fresh copy of the workflow in a temporary folder (results/ empty)."""
    return copy_workflow(tmp_path / "wf")


@pytest.fixture(scope="module")
def dem_fits():
    """The DEM's fits (:class:`edwards.formats.fits_json.DemFits`) of synthetic tables that
    follow the paper's laws exactly (``helpers.synthetic_tables``, six packings)."""
    from edwards.formats.fits_json import DemFits
    from edwards.stats.ensemble import dem_summary
    from helpers import synthetic_tables

    g, c = synthetic_tables(n_seeds=6)
    return DemFits.from_json(dem_summary(g, c, n_bootstrap=30, histograms=False))


@pytest.fixture(scope="session")
def smoke_workflow(tmp_path_factory):
    """A session-wide copy of the workflow in which the smoke scene's jobs may be built once.

    Tests that only read smoke outputs share it; build targets with :func:`run_snakemake`.
    """
    return copy_workflow(tmp_path_factory.mktemp("smoke") / "wf")


def pytest_sessionfinish(session, exitstatus):
    SERVER.close()
    shutil.rmtree(_OUT, ignore_errors=True)
