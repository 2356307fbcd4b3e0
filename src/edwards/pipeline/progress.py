"""Progress lines of long jobs (the pack and theory logs): each line of a job's ``log`` or
``progress`` callback prefixed with the seconds since the job started, and the transport
solver's iteration lines followed by the stopping rule, so a reader of the log can judge the
time left (README, "Following a long job")."""

from __future__ import annotations

import time
from collections.abc import Callable


def with_elapsed(
    say: Callable[[str], None],
    *,
    clock: Callable[[], float] = time.perf_counter,
    max_iterations: int | None = None,
    tolerance_l1: float | None = None,
) -> Callable[[str], None]:
    """A callback that passes each line to ``say`` as ``"[elapsed  12.3 s] <line>"``, the
    elapsed time counted by ``clock`` (seconds) from this call. With ``max_iterations`` (and
    ``tolerance_l1``), a line starting ``"iteration N:"`` (:func:`edwards.transport.solve`'s
    per-iteration line) gets ``" [N/max_iterations; stops at L1 < tolerance_l1]"`` appended."""
    t0 = clock()

    def out(line: str) -> None:
        extra = ""
        if max_iterations is not None and line.startswith("iteration "):
            it = line[len("iteration ") :].split(":", 1)[0]
            extra = f" [{it}/{max_iterations}"
            extra += f"; stops at L1 < {tolerance_l1:g}]" if tolerance_l1 is not None else "]"
        say(f"[elapsed {clock() - t0:7.1f} s] {line}{extra}")

    return out
