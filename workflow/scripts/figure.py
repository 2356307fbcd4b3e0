"""Every figure rule (generated from edwards.figure_specs.SPECS): its inputs -> PDF, PNG, CSV."""

import logging

from edwards import figure_specs, joblog, provenance

joblog.basic_config(snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger(snakemake.rule)
log.setLevel(logging.INFO)

try:
    name = snakemake.params.figure
    spec = figure_specs.SPECS[name]
    paths = {k: snakemake.input[k] for k in (*spec.inputs, *spec.anisotropic_inputs)}
    provenance.check_inputs(paths, snakemake.params.expect)   # made by this config
    frame = figure_specs.render(name, paths, snakemake.wildcards.scene, snakemake.params.scene,
                                snakemake.output.pdf, snakemake.output.png, snakemake.output.data)
    log.info("%s: %d plotted rows from %s", name, len(frame), paths)
except Exception:
    log.exception("%s failed", snakemake.rule)
    raise
