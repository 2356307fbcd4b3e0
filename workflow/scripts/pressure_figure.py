"""Rule `pressure_figure`: pressure.json -> sd(s) and beta per Z against <Z> - 4, and
<Z> - 4 against p (edwards.studies.pressure_figure), written through the figure helpers
(PDF, PNG, CSV, provenance)."""

import json

from edwards.figures import plots
from edwards.pipeline.joblog import job_log
from edwards.studies import pressure_figure

with job_log(snakemake.log[0], "pressure_figure") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    with open(smk.input.json) as fh:
        result = json.load(fh)
    data = pressure_figure.figure_data(result)
    fig = pressure_figure.new_pressure_figure()
    pressure_figure.plot(fig, data, result)
    plots.write_outputs(
        fig,
        data,
        smk.output.pdf,
        smk.output.png,
        smk.output.data,
        title="The answer across pressure: sd(s) and beta per Z against <Z> - 4",
        provenance=plots.provenance("pressure", {}, table=smk.input.json),
    )
    log.info("%d plotted points", len(data))
