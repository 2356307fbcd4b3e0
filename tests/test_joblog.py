"""A job's log whose write fails (a full disk) fails the job instead of leaving an empty log."""

from __future__ import annotations

import logging
import os

import pytest

from edwards import joblog


@pytest.fixture
def restore_logging():
    root = logging.getLogger()
    saved = (root.handlers[:], root.level)
    yield
    for h in root.handlers:
        if h not in saved[0]:
            try:
                h.close()
            except OSError:     # the full device refuses the final flush too
                pass
    root.handlers[:], root.level = saved


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_a_full_disk_raises_instead_of_being_reported_and_ignored(restore_logging):
    joblog.basic_config("/dev/full", filemode="w")       # every write: ENOSPC
    with pytest.raises(OSError, match="No space left"):
        logging.getLogger("job").info("a record")


def test_records_reach_the_file(tmp_path, restore_logging):
    path = tmp_path / "job.log"
    joblog.basic_config(path, filemode="w", format="%(levelname)s %(message)s")
    logging.getLogger("job").info("step %d", 3)
    assert path.read_text() == "INFO step 3\n"
