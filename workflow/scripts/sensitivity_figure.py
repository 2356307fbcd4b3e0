"""Rule `sensitivity_figure`: sensitivity.csv + dem_fits.json -> fig. 6 (σ, sd of s and β
against the minimum contact separation; PDF, PNG and the plotted numbers)."""

import pandas as pd

from edwards.formats.fits_json import read_dem_fits
from edwards.figures import plots
from edwards.studies import sensitivity
from edwards.transport import BETA_PAPER_ESTIMATOR
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "sensitivity_figure") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    df = pd.read_csv(smk.input.csv)
    # through the checked reader (format version, digest, fields), as every other consumer
    dem_ref = sensitivity.dem_reference(read_dem_fits(smk.input.fits), BETA_PAPER_ESTIMATOR)
    fig, ax = plots.new_figure(height=6.2)
    ax.remove()
    axes = fig.subplots(3, 1, sharex=True)
    sensitivity.plot_sensitivity(axes, df, dem_ref, BETA_PAPER_ESTIMATOR)
    plots.write_outputs(
        fig,
        sensitivity.figure_frame(df),
        smk.output.pdf,
        smk.output.png,
        smk.output.csv,
        title="Fig. 6: fabric and closure sensitivity of the theory's sigma and beta",
        provenance=plots.provenance(smk.wildcards.scene, smk.params.scene, dem_reference=dem_ref),
    )
    log.info("fig6: %d solves", len(df))
