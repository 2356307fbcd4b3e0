"""The recovery after an interrupted run, refused while the run or its orphan jobs are alive.

``python -m edwards.pipeline.recover [snakemake arguments]`` (from the workflow's folder) first
looks for live processes of this workflow: every process of this machine, other than itself and
its ancestors, whose working directory is this folder and whose command line names
snakemake (a run, or a job it started: Snakemake runs each job as a ``snakemake`` process in
the workflow's folder, and a job whose run was killed goes on as an orphan). It reads
``/proc`` (Linux); processes of other users are not visible, nor jobs on other machines (on
a cluster, check the queue first). If any is alive it lists them and refuses (exit code 2):
unlocking would let a second run execute the same jobs beside them, and an orphan finishing
during the recovery would rename its output over the new one. Otherwise it runs
``snakemake --unlock ARGS`` and then ``snakemake --rerun-incomplete ARGS``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

__all__ = ["live_processes", "main"]


def _ancestors() -> set[int]:
    """This process and its ancestors (their command lines may name snakemake too)."""
    out, pid = set(), os.getpid()
    while pid > 1 and pid not in out:
        out.add(pid)
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            break
        pid = int(stat.rsplit(")", 1)[1].split()[1])
    return out


def live_processes(workdir: str | Path, proc: str | Path = "/proc") -> list[tuple[int, str]]:
    """(pid, command line) of every live process in ``workdir`` whose command line names
    snakemake, except this one and its ancestors. Raises ``OSError`` if ``proc`` cannot be
    listed (not Linux)."""
    workdir = Path(workdir).resolve()
    skip = _ancestors()
    found = []
    for entry in sorted(Path(proc).iterdir(), key=lambda p: p.name):
        if not entry.name.isdigit() or int(entry.name) in skip:
            continue
        try:
            cwd = Path(os.readlink(entry / "cwd")).resolve()
            args = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:  # gone, a zombie, or another user's process
            continue
        if cwd == workdir and any(b"snakemake" in a for a in args):
            found.append((int(entry.name), " ".join(a.decode(errors="replace") for a in args if a)))
    return found


#: What ``-h`` / ``--help`` prints (the recovery's own purpose; every other argument goes to
#: Snakemake).
USAGE = """usage: python -m edwards.pipeline.recover [SNAKEMAKE ARGUMENTS]

Recover after an interrupted run (Ctrl-C, a killed snakemake or job, a lost node), from the
workflow's folder. It first looks for live processes of this workflow on this machine (a run,
or jobs of a killed run finishing as orphans) and, if there are any, lists them and refuses
(exit code 2): wait for them or stop them with `kill PID`, then run it again. Otherwise it runs
`snakemake --unlock ARGS` and then `snakemake --rerun-incomplete ARGS`.

Give the same arguments as the interrupted run, e.g.
  python -m edwards.pipeline.recover --cores 2 --config scene=smoke

It cannot see jobs on other machines: on a cluster, check the queue first.
Snakemake's own options: python -m snakemake --help"""


def main(argv: list[str] | None = None) -> int:
    """Refuse while a run or a job of this folder is alive, else unlock and resume;
    ``-h`` / ``--help``: print :data:`USAGE`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    try:
        alive = live_processes(Path.cwd())
    except OSError as exc:
        print(
            f"edwards.pipeline.recover: cannot list the processes of this machine ({exc}); "
            f"make sure no snakemake run or job of this folder is alive, then run "
            f"`snakemake --unlock` and `snakemake --rerun-incomplete` yourself",
            file=sys.stderr,
        )
        return 2
    if alive:
        lines = "\n".join(f"  {pid}  {cmd[:160]}" for pid, cmd in alive)
        print(
            f"edwards.pipeline.recover: refused: {len(alive)} process(es) of this workflow are "
            f"still alive (a run, or jobs of a killed run finishing as orphans):\n{lines}\n"
            f"Wait until they end (an orphan job completes its output), or stop them with "
            f"`kill PID` (a killed job leaves no output under its final name); then run this "
            f"command again.",
            file=sys.stderr,
        )
        return 2
    snakemake = [sys.executable, "-m", "snakemake"]
    code = subprocess.run([*snakemake, "--unlock", *argv]).returncode
    if code != 0:
        return code
    return subprocess.run([*snakemake, "--rerun-incomplete", *argv]).returncode


if __name__ == "__main__":
    sys.exit(main())
