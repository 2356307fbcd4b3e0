"""Rule `fig3_shear_ratio`: ensemble tables + theory -> fig. 3 (PDF, PNG, plotted data)."""

import logging

from edwards import figures
from edwards.tables import read_tables
from edwards.transport import read_theory

logging.basicConfig(filename=snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger("fig3_shear_ratio")
log.setLevel(logging.INFO)

try:
    p = snakemake.params
    grains, _ = read_tables(snakemake.input.ensemble)
    theory = read_theory(snakemake.input.theory)
    data = figures.shear_curves(grains, theory, n_resample=p.n_resample, seed=p.seed)
    fig, ax = figures.new_figure()
    figures.plot_shear_ratio(ax, data)
    figures.write_outputs(
        fig, data, *snakemake.output, title="Fig. 3: distribution of the shear ratio P_s(s)",
        provenance=figures.provenance(snakemake.wildcards.scene, p.scene,
                                      theory_loading=theory.loading))
    log.info("fig3: %d grains, theory loading %s", len(grains), theory.loading)
except Exception:
    log.exception("fig3_shear_ratio failed")
    raise
