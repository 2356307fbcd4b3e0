"""Cost of the whole-file digest of the HDF5 files (edwards.formats.h5io) on a paper-sized
ensemble tables file.

Writes a synthetic ensemble of the paper's size (8 packings of 17,000 grains: 119,921
interior grain rows and 465,437 contact rows, the counts of the paper scene's ensemble) with
:func:`edwards.formats.tables.write_tables`, then times, ``--repeat`` times each: the whole
write, the digest's share of it (:func:`edwards.formats.h5io.stamp`), the digest check alone
(:func:`edwards.formats.h5io.check_file_digest`) and the whole checked read
(:func:`edwards.formats.tables.read_tables`, the digest included). Writes
``perf/bench_digest.md`` (median and range of wall seconds). Usage:
``python perf/bench_digest.py [--repeat 5] [--dir DIR]``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from edwards.formats import h5io, tables
from edwards.tables.loads import CONTACT_COLUMNS, GRAIN_COLUMNS

N_GRAIN_ROWS, N_CONTACT_ROWS = 119_921, 465_437


def synthetic(rng):
    """Columns of the documented dtypes, random values (the digest does not look at them)."""

    def cols(spec, n):
        out = {}
        for name, dt in spec.items():
            kind = np.dtype(dt).kind
            out[name] = (
                rng.random(n) < 0.5
                if kind == "b"
                else rng.integers(0, 17_000, n)
                if kind in "iu"
                else rng.random(n)
            )
        return out

    return cols(GRAIN_COLUMNS, N_GRAIN_ROWS), cols(CONTACT_COLUMNS, N_CONTACT_ROWS)


def timed(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--dir", default=None, help="folder of the file (default: a temporary one)")
    ap.add_argument("--out", default=str(Path(__file__).with_suffix(".md")))
    a = ap.parse_args()
    g, c = synthetic(np.random.default_rng(0))
    with tempfile.TemporaryDirectory(dir=a.dir) as d:
        path = Path(d) / "ensemble.h5"

        def write():
            tables.write_tables(
                path, g, c, scene="paper", seeds=list(range(1, 9)), sources=[], boundary_width=4.0
            )

        rows = [
            ("write_tables (digest included)", timed(write, a.repeat)),
            (
                "h5io.stamp (the digest's share of a write)",
                timed(lambda: h5io.stamp(path), a.repeat),
            ),
            (
                "h5io.check_file_digest (before every read)",
                timed(lambda: h5io.check_file_digest(path, ValueError), a.repeat),
            ),
            ("read_tables (digest included)", timed(lambda: tables.read_tables(path), a.repeat)),
        ]
        size = path.stat().st_size
    lines = [
        "# The whole-file digest on a paper-sized tables file",
        "",
        f"`python perf/bench_digest.py --repeat {a.repeat}`: a synthetic ensemble of "
        f"{N_GRAIN_ROWS:,} grain rows and {N_CONTACT_ROWS:,} contact rows "
        f"({size / 1e6:.1f} MB); wall seconds over {a.repeat} runs. Machine: "
        f"{platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}.",
        "",
        "| step | median s | min s | max s |",
        "|---|---|---|---|",
    ]
    for name, t in rows:
        lines.append(f"| {name} | {statistics.median(t):.3f} | {min(t):.3f} | {max(t):.3f} |")
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
