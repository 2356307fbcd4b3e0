"""Every figure rule (generated from edwards.figures.specs.SPECS): its inputs -> PDF, PNG, CSV."""

from edwards.figures import specs
from edwards.pipeline import lineage
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], snakemake.rule) as log:  # noqa: F821
    name = snakemake.params.figure
    spec = specs.SPECS[name]
    paths = {k: snakemake.input[k] for k in (*spec.inputs, *spec.anisotropic_inputs)}
    lineage.check_inputs(paths, snakemake.params.expect)  # made by this config
    frame = specs.render(
        name,
        paths,
        snakemake.wildcards.scene,
        snakemake.params.scene,
        snakemake.output.pdf,
        snakemake.output.png,
        snakemake.output.data,
    )
    log.info("%s: %d plotted rows from %s", name, len(frame), paths)
