"""Every figure rule (generated from edwards.figure_specs.SPECS): its inputs -> PDF, PNG, CSV."""

from edwards import figure_specs, lineage
from edwards.joblog import job_log

with job_log(snakemake.log[0], snakemake.rule) as log:  # noqa: F821
    name = snakemake.params.figure
    spec = figure_specs.SPECS[name]
    paths = {k: snakemake.input[k] for k in (*spec.inputs, *spec.anisotropic_inputs)}
    lineage.check_inputs(paths, snakemake.params.expect)   # made by this config
    frame = figure_specs.render(name, paths, snakemake.wildcards.scene, snakemake.params.scene,
                                snakemake.output.pdf, snakemake.output.png, snakemake.output.data)
    log.info("%s: %d plotted rows from %s", name, len(frame), paths)
