"""Rule `sensitivity_table`: the grid's theory files + the DEM's tables and fits ->
results/<scene>/sensitivity/sensitivity.csv and sensitivity.md (edwards.studies.sensitivity)."""

import pandas as pd

from edwards.formats.fits_json import read_dem_fits
from edwards.base import atomic
from edwards.pipeline import lineage
from edwards.studies import sensitivity
from edwards.stats.distances import dem_densities
from edwards.formats.tables import read_tables
from edwards.transport import BETA_PAPER_ESTIMATOR, read_theory
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "sensitivity_table") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    # tables and fits made from this config's packings (edwards.pipeline.lineage)
    lineage.check_inputs(
        {"ensemble": smk.input.ensemble, "fits": smk.input.fits}, dict(smk.params.expect)
    )
    dem = dem_densities(*read_tables(smk.input.ensemble))
    records = []
    for path in smk.input.solves:
        r = read_theory(path)
        info = r.params["sensitivity"]
        records.append(sensitivity.summary_row(r, info, dem, info["s_sd"]))
        log.info("%s: %s", path, records[-1])
    # through the checked reader (format version, digest, fields), as every other consumer
    dem_ref = sensitivity.dem_reference(read_dem_fits(smk.input.fits), BETA_PAPER_ESTIMATOR)
    with atomic.atomic_path(smk.output.csv) as tmp:
        pd.DataFrame(records).to_csv(tmp, index=False, float_format="%.10g")
    atomic.write_text(
        smk.output.md,
        sensitivity.markdown(
            records,
            dem_ref,
            scene=smk.wildcards.scene,
            beta_estimator=BETA_PAPER_ESTIMATOR,
            min_fabrics=smk.params.min_fabrics,
        ),
    )
    log.info("%d solves written", len(records))
