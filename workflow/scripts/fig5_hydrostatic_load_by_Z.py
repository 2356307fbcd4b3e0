"""Rule `fig5_hydrostatic_load_by_Z`: ensemble tables + DEM fits -> fig. 5 (PDF, PNG, data)."""

import json
import logging

from edwards import figures
from edwards.tables import read_tables

logging.basicConfig(filename=snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger("fig5_hydrostatic_load_by_Z")
log.setLevel(logging.INFO)

try:
    p = snakemake.params
    grains, _ = read_tables(snakemake.input.ensemble)
    fits = json.loads(open(snakemake.input.fits).read())
    data = figures.load_curves_by_z(grains, n_resample=p.n_resample, seed=p.seed)
    fig, ax = figures.new_figure(height=3.4)
    figures.plot_hydrostatic_load_by_z(ax, data, fits["beta"])
    figures.write_outputs(
        fig, data, *snakemake.output,
        title="Fig. 5: P_t(t) by coordination number Z with beta = 2Z - 4",
        provenance=figures.provenance(snakemake.wildcards.scene, p.scene,
                                      free_beta={k: fits["beta"][k]["value"]
                                                 for k in ("3", "4", "5")}))
    log.info("fig5: free beta %s", {k: fits["beta"][k]["value"] for k in ("3", "4", "5")})
except Exception:
    log.exception("fig5_hydrostatic_load_by_Z failed")
    raise
