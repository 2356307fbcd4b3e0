"""Rule `pressure_table`: the DEM fits, ensembles, packings, FNE summaries, theory files and
benchmarks of every pressure -> results/pressure/pressure.csv, .md, .json
(edwards.studies.pressure)."""

import json

import pandas as pd

from edwards.base import atomic
from edwards.formats.tables import read_tables
from edwards.pipeline import lineage
from edwards.pipeline.joblog import job_log
from edwards.report.sections import read_packing_attrs
from edwards.studies import pressure
from edwards.studies.tradeoff import read_benchmark_seconds
from edwards.transport.io import read_theory


def _load(row):
    with open(row["fits"]) as fh:
        dem_fits = json.load(fh)
    fne = None
    if row["fne"]:
        with open(row["fne"]) as fh:
            fne = json.load(fh)
    grains, _ = read_tables(row["ensemble"])
    seconds = {}
    for job, b in zip(row["jobs"], row["benchmarks"]):
        seconds[job[1]] = seconds.get(job[1], 0.0) + read_benchmark_seconds(b)
    return {
        "dem_fits": dem_fits,
        "fne": fne,
        "theory": {m: pressure.mixture_values(read_theory(p)) for m, p in row["theory"].items()},
        "mean_z": pressure.packing_mean_z(grains["seed"], grains["z"], grains["rattler"]),
        "packings": read_packing_attrs(row["packings"]),
        "seconds": seconds,
    }


with job_log(snakemake.log[0], "pressure_table") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    rows = list(smk.params.rows)
    for r in rows:  # every input made by its row's scene (edwards.pipeline.lineage)
        lineage.check_inputs(
            {
                "fits": r["fits"],
                "ensemble": r["ensemble"],
                "mixtures": list(r["theory"].values()),
                "packings": r["packings"],
            },
            smk.params.expect[r["scene"]],
        )
    inputs = {}
    for r in rows:
        inputs[r["scene"]] = _load(r)
        log.info("read %s (p = %g)", r["scene"], r["pressure"])
    result = pressure.study(
        rows, inputs, n_bootstrap=int(smk.params.n_bootstrap), seed=int(smk.params.seed)
    )
    result["base"] = str(smk.params.base)  # the scene whose report reads the reference
    with atomic.atomic_path(smk.output.csv) as tmp:
        pd.DataFrame(result["records"]).to_csv(tmp, index=False)
    atomic.write_text(smk.output.json, json.dumps(result, indent=1, default=float) + "\n")
    atomic.write_text(smk.output.md, pressure.markdown(result))
    log.info("a = %.3f %s", result["power_law"]["a"], result["power_law"]["a_ci"])
