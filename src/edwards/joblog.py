"""The log file of a workflow job, whose write errors fail the job.

``logging``'s own handlers report a failed write (a full disk, a removed folder) on stderr
and carry on, so a job could end with exit code 0 and an empty log. :func:`basic_config`
is :func:`logging.basicConfig` with a file handler that raises instead: the job fails with
the ``OSError`` of the write.
"""

from __future__ import annotations

import logging

__all__ = ["StrictFileHandler", "basic_config"]


class StrictFileHandler(logging.FileHandler):
    """A :class:`logging.FileHandler` that raises the error of a failed write."""

    def handleError(self, record):  # noqa: N802  (logging's name)
        raise  # the exception being handled by Handler.emit: the write's OSError


def basic_config(filename, *, filemode: str = "a", level=logging.INFO,
                 format: str = "%(asctime)s %(levelname)s %(message)s") -> None:  # noqa: A002
    """:func:`logging.basicConfig` logging to ``filename`` through :class:`StrictFileHandler`
    (every record flushed, a failed write raised)."""
    handler = StrictFileHandler(filename, mode=filemode, encoding="utf-8")
    logging.basicConfig(level=level, format=format, handlers=[handler], force=True)
