"""Benchmark and physics of biaxial packings (``edwards.dem.pack(..., stress_ratio=R)``).

    python perf/bench_biaxial.py [--sizes 4000] [--ratios 1.1 1.2] [--seeds 1]
                                 [--pressure 1e-4] [--out perf/bench_biaxial]

For every (N, ratio, seed): FIRE steps, Newton rounds, CPU seconds of ``pack`` (certificate
included), the achieved sigma_xx/sigma_yy and cell aspect hx/hy, the packing fraction, the
mean Z and the mean w_x/w_y of interior non-rattlers (4 mean diameters dropped, as in the
tables), or the error if no blocked state was reached (a stress ratio the frictionless
packing cannot sustain). Appends rows to ``<out>.csv`` (so that runs can be split) and
rewrites ``<out>.md`` from all rows. A 100-grain warm-up runs first (no timing includes
compilation).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import pandas as pd

from edwards import dem
from edwards.base.atomic import write_text
from edwards.tables.loads import packing_tables


def measure(n: int, ratio: float, seed: int, pressure: float) -> dict:
    """One packing's row (see the module docstring)."""
    row = dict(
        n_grains=n, stress_ratio=ratio, seed=seed, pressure=pressure, load=os.getloadavg()[0]
    )
    t = time.process_time()
    try:
        res = dem.pack(n, 1.0, 1.5, pressure, seed, stress_ratio=ratio)
    except dem.PackingError as exc:
        row.update(cpu_seconds=round(time.process_time() - t, 1), error=str(exc))
        return row
    pk = res.packing
    a = pk.attrs
    grains, _ = packing_tables(pk, 4.0)
    nonr = ~grains["rattler"]
    row.update(
        cpu_seconds=round(time.process_time() - t, 1),
        fire_steps=a["fire_steps"],
        newton_rounds=a["newton_steps"],
        sxx_over_syy=a["stress_xx"] / a["stress_yy"],
        hx_over_hy=pk.walls[1] / pk.walls[3],
        packing_fraction=a["packing_fraction"],
        mean_z=grains["z"][nonr].mean(),
        wx_over_wy=grains["w_x"][nonr].mean() / grains["w_y"][nonr].mean(),
        interior_nonrattlers=int(nonr.sum()),
        lowest_eigenvalue=a["lowest_eigenvalue"],
        max_force_ratio=a["max_force_ratio"],
        error="",
    )
    return row


#: Everything from this line on in the markdown file is kept when the table is rewritten.
NOTES_MARKER = "## Notes"


def write_markdown(path: Path, df: pd.DataFrame) -> None:
    """The table of all rows, followed by the file's existing notes section (if any)."""
    notes = ""
    if path.exists():
        old = path.read_text()
        if NOTES_MARKER in old:
            notes = "\n" + old[old.index(NOTES_MARKER) :]
    write_text(
        path,
        "# Biaxial packings\n\n`python perf/bench_biaxial.py` (CPU seconds of "
        "`pack`, certificate included; load = 1-minute load average at the start; "
        "w_x/w_y = ratio of the interior non-rattlers' means)\n\n"
        + _counts_as_int(df).to_markdown(index=False, floatfmt=".4g")
        + "\n"
        + notes,
    )


def _counts_as_int(df: pd.DataFrame) -> pd.DataFrame:
    """Counts as whole numbers (blank where a run failed), not as floats in e-notation."""
    df = df.copy()
    for col in ("fire_steps", "newton_rounds", "interior_nonrattlers"):
        if col in df:
            df[col] = [f"{int(float(v))}" if v != "" and pd.notna(v) else "" for v in df[col]]
    return df


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4000])
    ap.add_argument("--ratios", type=float, nargs="+", default=[1.1, 1.2])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--pressure", type=float, default=1e-4)
    ap.add_argument("--out", default="perf/bench_biaxial")
    args = ap.parse_args(argv)
    dem.pack(100, 1.0, 1.5, 1e-3, 0, stress_ratio=1.1)  # compile (cached kernels) first
    out = Path(args.out)
    csv = out.with_suffix(".csv")
    for n in args.sizes:
        for ratio in args.ratios:
            for seed in args.seeds:
                row = measure(n, ratio, seed, args.pressure)
                print(row, flush=True)
                old = pd.read_csv(csv, keep_default_na=False) if csv.exists() else None
                df = (
                    pd.DataFrame([row])
                    if old is None
                    else pd.concat([old, pd.DataFrame([row])], ignore_index=True)
                )
                write_text(csv, df.to_csv(index=False))
                write_markdown(out.with_suffix(".md"), df)


if __name__ == "__main__":
    main()
