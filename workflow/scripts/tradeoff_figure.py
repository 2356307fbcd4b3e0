"""Rule `tradeoff_figure`: tradeoff.csv -> error against wall time, one curve per knob
(edwards.studies.tradeoff_figure), written through the figure helpers
(PDF, PNG, CSV, provenance)."""

import pandas as pd

from edwards.figures import plots
from edwards.studies import tradeoff_figure
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "tradeoff_figure") as log:  # noqa: F821
    p = snakemake.params
    data = tradeoff_figure.error_vs_time_data(pd.read_csv(snakemake.input.csv), p.base)
    fig = tradeoff_figure.new_tradeoff_figure()
    tradeoff_figure.plot_error_vs_time(fig, data)
    plots.write_outputs(
        fig,
        data,
        snakemake.output.pdf,
        snakemake.output.png,
        snakemake.output.data,
        title="Speed against accuracy: error against wall time, one curve per knob",
        provenance=plots.provenance(
            "tradeoff", p.base_scene, base=p.base, table=snakemake.input.csv
        ),
    )
