"""Rule `tradeoff_table`: theory files, DEM fits, ensembles and benchmarks of every setting
-> results/tradeoff/tradeoff.csv, tradeoff.md, recommendation.md (edwards.studies.tradeoff)."""

import pandas as pd

from edwards.base import atomic
from edwards.pipeline import lineage
from edwards.studies import tradeoff
from edwards.formats.fits_json import read_dem_fits
from edwards.formats.tables import read_tables
from edwards.transport import read_theory
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "tradeoff_table") as log:  # noqa: F821
    rows = list(snakemake.params.rows)
    # every theory, fits and ensemble file made by its row's scene (edwards.pipeline.lineage)
    lineage.check_study(rows, dict(snakemake.params.expect))
    theory = {p: read_theory(p) for p in {r["theory"] for r in rows}}
    fits = {p: read_dem_fits(p) for p in {r["fits"] for r in rows if r["fits"]}}
    densities = {}
    for p in sorted({r["ensemble"] for r in rows if r["ensemble"]}):
        densities[p] = tradeoff.dem_densities(*read_tables(p))
        log.info("densities of %s", p)
    bench = {tuple(j): b for r in rows for j, b in zip(r["jobs"], r["benchmarks"])}
    seconds = {j: tradeoff.read_benchmark_seconds(b) for j, b in bench.items()}
    cpu = {j: tradeoff.read_benchmark_seconds(b, "cpu_time") for j, b in bench.items()}
    records = tradeoff.study_table(rows, theory, fits, densities, seconds, cpu)
    df = pd.DataFrame(records)
    with atomic.atomic_path(snakemake.output.csv) as tmp:
        df.to_csv(tmp, index=False)
    base = snakemake.params.base
    atomic.write_text(
        snakemake.output.md,
        "# Speed against accuracy\n\n"
        f"One knob at a time from the base scene `{base}` (bold); Δ = setting − the "
        "knob's reference (ref, its most expensive setting). Time: single-core wall "
        "seconds of every job the setting needs (benchmarks/), reused jobs counted "
        "in full; 'own': jobs run for this setting only; CPU: the same jobs' CPU time "
        "(free of waiting for a core on a shared machine). DEM knobs: Δσ, Δβ of the "
        "maximum-likelihood fits (dem_fits.json), L1 of the DEM densities, 95% "
        "interval widths; theory knobs: L1 of the theory densities. Δσ/Δβ theory: "
        f"σ (mle) and β (lsq_log) of results/<scene>/theory/{snakemake.params.loading}.h5.\n\n"
        + tradeoff.markdown_table(records, base),
    )
    atomic.write_text(snakemake.output.recommendation, tradeoff.recommendation_text(records))
    log.info("%d settings written", len(records))
