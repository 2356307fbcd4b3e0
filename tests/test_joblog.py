"""The one logging helper of the workflow scripts (edwards.pipeline.joblog.job_log)."""

from __future__ import annotations

import logging
import subprocess
import sys
import textwrap

import pytest

from edwards.pipeline.joblog import job_log


def _run(tmp_path, body: str) -> subprocess.CompletedProcess:
    """Run ``body`` in a fresh interpreter (logging is process-global, as in a job)."""
    script = tmp_path / "job.py"
    script.write_text(textwrap.dedent(body))
    return subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path
    )


def test_a_rerun_overwrites_the_log_and_levels_are_per_logger(tmp_path):
    body = f"""
        import logging
        from edwards.pipeline.joblog import job_log
        with job_log({str(tmp_path / "job.log")!r}, "job") as log:
            log.info("run %s", open("n").read() if __import__("os").path.exists("n") else "1")
            logging.getLogger("some.library").info("library chatter")
            logging.getLogger("some.library").warning("library warning")
        """
    assert _run(tmp_path, body).returncode == 0
    (tmp_path / "n").write_text("2")
    assert _run(tmp_path, body).returncode == 0
    text = (tmp_path / "job.log").read_text()
    assert "run 2" in text and "run 1" not in text  # overwritten, not appended
    assert "library warning" in text and "library chatter" not in text
    assert " INFO job run 2" in text


def test_a_failure_inside_the_block_is_logged_and_raised(tmp_path):
    body = f"""
        from edwards.pipeline.joblog import job_log
        params = {{}}
        with job_log({str(tmp_path / "job.log")!r}, "job", failure="job failed; no output") as log:
            n = params["n_grains"]            # reading a parameter is inside the block
        """
    proc = _run(tmp_path, body)
    assert proc.returncode != 0 and "KeyError" in proc.stderr
    text = (tmp_path / "job.log").read_text()
    assert "ERROR job job failed; no output" in text
    assert "KeyError: 'n_grains'" in text and "Traceback" in text


def test_in_process_the_exception_propagates(tmp_path):
    with pytest.raises(ValueError, match="bad"):
        with job_log(tmp_path / "a.log", "unit") as log:
            log.info("start")
            raise ValueError("bad")
    text = (tmp_path / "a.log").read_text()
    assert "INFO unit start" in text and "ERROR unit unit failed" in text
    logging.basicConfig(force=True)  # leave the test process's logging as it was


@pytest.mark.skipif(not __import__("os").path.exists("/dev/full"), reason="needs /dev/full")
def test_a_log_that_cannot_be_written_fails_the_job(tmp_path):
    """A full disk under logs/ (here /dev/full: every write ENOSPC): the job fails instead of
    ending with exit code 0 and an empty log."""
    body = """
        from edwards.pipeline.joblog import job_log
        with job_log("/dev/full", "job") as log:
            log.info("a record")
        print("finished")
        """
    proc = _run(tmp_path, body)
    assert proc.returncode != 0 and "No space left" in proc.stderr
    assert "finished" not in proc.stdout


def test_a_full_disk_is_the_logs_last_line_and_leaves_no_output(tmp_path):
    """A theory write that fails with ENOSPC (a monkeypatched dataset write), then an error
    of the library cleaning up after it: the log's last line names the full disk, and no file
    is at the output path."""
    out = tmp_path / "theory.h5"
    body = f"""
        import errno, os
        import numpy as np
        from edwards import transport
        from edwards.formats import h5io
        from edwards.pipeline.joblog import job_log

        def full(*a, **k):
            try:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            except OSError:
                raise RuntimeError("Can't destroy cache (a library cleaning up)")

        res = transport.solve(transport.synthetic_fabric(100, 60.0, np.random.default_rng(0)),
                              n_loads=8, max_iterations=2)
        h5io.write_dataset = full
        with job_log({str(tmp_path / "job.log")!r}, "theory"):
            transport.write_theory(res, {str(out)!r})
        """
    run = _run(tmp_path, body)
    assert run.returncode != 0
    lines = (tmp_path / "job.log").read_text().strip().splitlines()
    assert "Can't destroy cache" in "\n".join(lines[:-1])
    assert lines[-1].endswith(
        "theory failed: caused by OSError: [Errno 28] No space left on device"
    ), lines[-1]
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.suffix == ".h5" or ".tmp" in p.name]
