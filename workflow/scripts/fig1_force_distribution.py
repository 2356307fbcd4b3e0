"""Rule `fig1_force_distribution`: ensemble tables + theory -> fig. 1 (PDF, PNG, plotted data)."""

import logging

from edwards import figures
from edwards.tables import read_tables
from edwards.transport import read_theory

logging.basicConfig(filename=snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger("fig1_force_distribution")
log.setLevel(logging.INFO)

try:
    p = snakemake.params
    grains, contacts = read_tables(snakemake.input.ensemble)
    theory = read_theory(snakemake.input.theory)
    data = figures.force_curves(grains, contacts, theory, n_resample=p.n_resample, seed=p.seed)
    fig, ax = figures.new_figure()
    figures.plot_force_distribution(ax, data)
    figures.write_outputs(
        fig, data, *snakemake.output,
        title="Fig. 1: contact force distribution P_f(f), inset P_x(f_x)",
        provenance=figures.provenance(snakemake.wildcards.scene, p.scene,
                                      theory_loading=theory.loading))
    log.info("fig1: %d contacts, theory loading %s", len(contacts), theory.loading)
except Exception:
    log.exception("fig1_force_distribution failed")
    raise
