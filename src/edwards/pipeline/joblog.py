"""The log of one workflow job: every script in ``workflow/scripts/`` runs inside
:func:`job_log`.

* The file is **overwritten** (a rerun's log holds that run only; an interrupted run's log
  is replaced by the next attempt's).
* The job's own logger records INFO and above; every other logger (the libraries': numba,
  matplotlib, h5py...) WARNING and above.
* A failed write of the log (a full disk, a removed folder) fails the job
  (:class:`StrictFileHandler`) instead of being reported on stderr and ignored, which would
  end the job with exit code 0 and an empty log.
* Everything inside the block is covered, reading the rule's parameters included: an
  exception is logged with its traceback and re-raised, so Snakemake fails the job and the
  log says why. Its last line names the cause: a full disk (or another failed write of the
  operating system, :func:`cause`) that an error of the library cleaning up after it (h5py's
  "Can't destroy cache") would otherwise bury mid-traceback.
"""

from __future__ import annotations

import contextlib
import errno
import logging
from collections.abc import Iterator

#: Format of every record: time, level, logger, message.
FORMAT = "%(asctime)s %(levelname)s %(name)s %(message)s"


class StrictFileHandler(logging.FileHandler):
    """A :class:`logging.FileHandler` that raises the error of a failed write."""

    def handleError(self, record):  # noqa: N802  (logging's name)
        raise  # the exception being handled by Handler.emit: the write's OSError


#: Errors of the operating system that are the cause of whatever fails after them.
SYSTEM_CAUSES = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO)


def cause(exc: BaseException) -> BaseException:
    """The exception that explains ``exc``: the first :data:`SYSTEM_CAUSES` OSError (disk
    full, quota, read-only file system, I/O error) among it and the exceptions it was raised
    from or while handling, else ``exc``."""
    seen, e = set(), exc
    while e is not None and id(e) not in seen:
        if isinstance(e, OSError) and e.errno in SYSTEM_CAUSES:
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return exc


@contextlib.contextmanager
def job_log(path, name: str, *, failure: str | None = None) -> Iterator[logging.Logger]:
    """Log the job ``name`` to ``path`` (overwritten) for the duration of the block and yield
    its logger; an exception inside is logged (``failure``, default ``"<name> failed"``,
    with the traceback) and re-raised."""
    logging.basicConfig(
        handlers=[StrictFileHandler(str(path), mode="w", encoding="utf-8")],
        level=logging.WARNING,
        format=FORMAT,
        force=True,
    )
    log = logging.getLogger(name)
    log.setLevel(logging.INFO)
    try:
        yield log
    except Exception as exc:
        log.exception(failure or f"{name} failed")
        root = cause(exc)
        if root is not exc:
            log.error(
                "%s: caused by %s: %s", failure or f"{name} failed", type(root).__name__, root
            )
        raise
    finally:
        for h in logging.getLogger().handlers:
            h.flush()
