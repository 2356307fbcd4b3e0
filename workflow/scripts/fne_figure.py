"""Rule `fne_figure`: fit_parameters.json -> the figure of "Which part of Edwards' construction
fails" (edwards.figures.fne)."""

import json

from edwards.figures import fne
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "fne_figure") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    with open(smk.input[0]) as fh:
        fp = json.load(fh)
    df = fne.render(fp, smk.wildcards.scene, smk.output.pdf, smk.output.png, smk.output.data)
    log.info("fig_fne: %d plotted points", len(df))
