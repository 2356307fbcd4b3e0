"""Force network ensemble: the billiard's column cache against the facets a chain meets.

Per packing: the network, its null space and the Dikin frame (as the fne job builds them),
then one chain of N billiard trajectories (length 160, cap 2000) from the frame's centre with
the same random numbers for every cache size C (sampler.billiard_cache: the first C facets met
keep their column D D^T e_m, a reflection off them costs O(M), off any other a pass over the
(M, k) directions). Reported: the facets the chain met (the cache's fill when C >= M),
reflections per trajectory, CPU seconds per trajectory (time.process_time, fills included) and
how far the final state lies from the largest cache's (round-off: the cached column and the
pass compute the same product in another order). A cache above M holds M columns
(sampler.billiard_cache caps it).

    python perf/bench_fne_cache.py PACKING.h5 [PACKING.h5 ...] --trajectories 50 \
        --caches 1024,20000
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from edwards.fne import basis, sampler
from edwards.fne.network import build_network
from edwards.formats.packing import read_packing

OUT = Path(__file__).with_suffix(".md")


def measure(path: str, n: int, caches: list[int]) -> list[dict]:
    """One row per cache size of the packing at ``path`` (module docstring)."""
    net = build_network(read_packing(path), source=path)
    B = basis.null_space(net, np.random.default_rng(0))
    r = sampler.Rounding.of(net.dem_force, B, source=path)
    rows, ends = [], {}
    for c in caches:
        cache = sampler.billiard_cache(r, c)
        t0 = time.process_time()
        _, y, refl, capped = sampler.run_billiard(
            r, np.zeros(r.k), n, np.random.default_rng(1), length=160.0, cap=2000, cache=cache
        )
        cpu = time.process_time() - t0
        ends[c] = y
        rows.append(
            {
                "packing": path,
                "k": net.k,
                "M": net.n_contacts,
                "cache": c,
                "columns": int(cache[1].shape[0]),
                "facets met (cached)": int(cache[2][0]),
                "reflections / trajectory": refl / n,
                "capped": capped,
                "CPU s / trajectory": cpu / n,
                "cache GB": cache[1].nbytes / 2**30,
            }
        )
    ref = ends[max(caches)]
    for row in rows:
        row["max abs(y - y with the largest cache)"] = float(
            np.max(np.abs(ends[row["cache"]] - ref))
        )
    return rows


def markdown(rows: list[dict], n: int, command: str) -> str:
    cols = list(rows[0])
    lines = [
        "# The billiard's column cache (perf/bench_fne_cache.py)",
        "",
        f"One chain of {n} trajectories per cache size, the same random numbers; "
        "CPU seconds on a shared 2-core machine. `cache GB` is the array allocated "
        "(`numpy.empty`: its pages are touched only as facets fill it).",
        "",
        f"    {command}",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    for r in rows:
        cells = [
            Path(v).parent.parent.name + "/" + Path(v).name
            if k == "packing"
            else f"{v:.3g}"
            if isinstance(v, float)
            else str(v)
            for k, v in r.items()
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packings", nargs="+")
    ap.add_argument("--trajectories", type=int, default=50)
    ap.add_argument("--caches", default="1024,20000")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    caches = [int(c) for c in a.caches.split(",")]
    rows = [row for p in a.packings for row in measure(p, a.trajectories, caches)]
    command = (
        f"python perf/bench_fne_cache.py {' '.join(a.packings)} "
        f"--trajectories {a.trajectories} --caches {a.caches}"
    )
    Path(a.out).write_text(markdown(rows, a.trajectories, command))
    print(Path(a.out).read_text())


if __name__ == "__main__":
    main()
