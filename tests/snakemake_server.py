"""A Snakemake launcher for the tests: Snakemake imported once, every run a fork of it.

Starting ``python -m snakemake`` costs a few seconds before the Snakefile is read: the imports
of Snakemake, its plugins and the workflow's libraries, and the executor plugins' probes of
the machine (the SLURM plugin asks ``scontrol`` for the cluster's settings, which waits for
its time-out where SLURM is installed but no controller answers). The tests run Snakemake
dozens of times, so :class:`Server` pays that once: a helper process imports everything, and
each run is a ``fork`` of it that calls Snakemake's command-line entry point
(``snakemake.cli.main``, what ``python -m snakemake`` runs) in its own session, working
directory, environment and output files. Jobs are started by that run exactly as by a
command-line run.

:meth:`Server.run` waits for the run like :func:`subprocess.run`; :meth:`Server.start`
returns at once with a handle (``pid``, ``poll``, ``wait``) for the tests that signal a run.

Protocol (one JSON line each way per run): the request ``{"args", "cwd", "env", "stdout",
"stderr"}``; the answers ``{"pid": ...}`` once the run is forked, then
``{"returncode": ...}`` when it ends.
"""

from __future__ import annotations

import json
import logging
import os
import select
import signal
import subprocess
import sys
import time
import traceback

#: Modules the Snakefile's parse imports: loaded once in the helper process.
PRELOAD = (
    "snakemake.cli",
    "edwards.pipeline.config",
    "edwards.studies.tradeoff",
    "edwards.transport",
    "edwards.figures.plots",
    "yaml",
)


def _run_child(req: dict) -> None:
    """In the fork: become a session leader, redirect output, run Snakemake, exit."""
    code = 1
    try:
        os.setsid()
        os.chdir(req["cwd"])
        os.environ.clear()
        os.environ.update(req["env"])
        fds = [os.open(os.devnull, os.O_RDONLY)]
        for name in ("stdout", "stderr"):
            fds.append(os.open(req[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644))
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
            os.close(fd)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        from importlib.util import find_spec

        from snakemake.cli import main

        sys.argv = [find_spec("snakemake.__main__").origin, *req["args"]]
        try:
            main(req["args"])
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # noqa: BLE001  (any failure is the run's, reported as such)
        traceback.print_exc()
    finally:
        _clean_up_temporary_folders()
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001
                pass
        os._exit(code)


def _clean_up_temporary_folders() -> None:
    """Remove the temporary folders this run's Snakemake made (its runtime source cache under
    the user's cache folder, its own temporary folder): ``os._exit`` skips the finalizers that
    would remove them at exit. Only folders created in this fork (the helper never runs
    Snakemake itself, so every such object is the run's)."""
    import gc
    import tempfile

    for obj in gc.get_objects():
        if isinstance(obj, tempfile.TemporaryDirectory):
            name = os.path.basename(str(obj.name))
            parent = os.path.basename(os.path.dirname(str(obj.name)))
            if parent == "snakemake-runtime-cache" or name.startswith("snakemake"):
                try:
                    obj.cleanup()
                except Exception:  # noqa: BLE001  (clean-up must not change the run's code)
                    pass


def _warm_up() -> None:
    """Check the shipped config once, as the Snakefile does, so that the numba kernels of the
    loading-ratio check are loaded from their on-disk cache here rather than in every run."""
    from pathlib import Path

    import yaml
    from snakemake.utils import validate

    from edwards.pipeline.config import check_config

    root = Path(__file__).resolve().parents[1]
    try:
        cfg = yaml.safe_load((root / "config" / "config.yaml").read_text())
        validate(cfg, str(root / "workflow" / "schemas" / "config.schema.yaml"))
        check_config(cfg)
    except Exception:  # noqa: BLE001  (a broken config is reported by the runs themselves)
        pass


def serve() -> None:
    """The helper process: preload, then one fork per request line on stdin."""
    import importlib

    for name in PRELOAD:
        importlib.import_module(name)
    _warm_up()
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:
            _run_child(req)
        print(json.dumps({"pid": pid}), flush=True)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"returncode": os.waitstatus_to_exitcode(status)}), flush=True)


class Server:
    """The test-side handle of the helper process (started on first use)."""

    def __init__(self, python: str = sys.executable):
        self.python = python
        self.proc: subprocess.Popen | None = None
        self.runs = 0
        self.active: Run | None = None

    def _start(self) -> None:
        self.proc = subprocess.Popen(
            [self.python, __file__],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=dict(os.environ),
        )
        self._buffer = b""
        if json.loads(self._readline(None)) != {"ready": True}:
            raise RuntimeError("snakemake_server did not start")

    def _readline(self, deadline: float | None) -> str:
        """The next line from the helper (unbuffered reads: select() sees every byte)."""
        fd = self.proc.stdout.fileno()
        while b"\n" not in self._buffer:
            wait = None if deadline is None else max(0.0, deadline - time.time())
            ready, _, _ = select.select([fd], [], [], wait)
            if not ready:
                raise TimeoutError
            chunk = os.read(fd, 65536)
            if not chunk:
                raise RuntimeError("snakemake_server exited")
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode()

    def start(self, args, cwd, env: dict, out_dir) -> "Run":
        """Start ``snakemake ARGS`` in ``cwd`` in a session of its own (its pid is the session's
        and process group's id); output to files in ``out_dir``. One run at a time."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        if self.active is not None and self.active.poll() is None:
            raise RuntimeError("snakemake_server: the previous run has not ended")
        os.makedirs(out_dir, exist_ok=True)
        self.runs += 1
        paths = {k: os.path.join(out_dir, f"run{self.runs}.{k}") for k in ("stdout", "stderr")}
        req = {"args": [str(a) for a in args], "cwd": str(cwd), "env": env, **paths}
        self.proc.stdin.write((json.dumps(req) + "\n").encode())
        self.proc.stdin.flush()
        self.active = Run(self, json.loads(self._readline(None))["pid"], list(args), paths)
        return self.active

    def run(self, args, cwd, env: dict, timeout: float, out_dir) -> subprocess.CompletedProcess:
        """Run ``snakemake ARGS`` in ``cwd``; like :func:`subprocess.run` with captured text
        output. On ``timeout`` the run's whole session is killed and TimeoutExpired raised."""
        run = self.start(args, cwd, env, out_dir)
        try:
            code = run.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait()
            raise
        text = [open(run.paths[k], errors="replace").read() for k in ("stdout", "stderr")]
        return subprocess.CompletedProcess(["snakemake", *args], code, *text)

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=60)


class Run:
    """A run started by :meth:`Server.start`: ``pid``, ``poll()`` and ``wait()`` as for
    :class:`subprocess.Popen` (the helper, not this process, is the run's parent)."""

    def __init__(self, server: Server, pid: int, args: list, paths: dict):
        self.server, self.pid, self.args, self.paths = server, pid, args, paths
        self.returncode: int | None = None

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            deadline = None if timeout is None else time.time() + timeout
            try:
                line = self.server._readline(deadline)
            except TimeoutError:
                raise subprocess.TimeoutExpired(["snakemake", *self.args], timeout) from None
            self.returncode = json.loads(line)["returncode"]
        return self.returncode

    def poll(self) -> int | None:
        try:
            return self.wait(0)
        except subprocess.TimeoutExpired:
            return None


if __name__ == "__main__":
    serve()
