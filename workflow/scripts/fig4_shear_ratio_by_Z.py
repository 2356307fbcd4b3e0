"""Rule `fig4_shear_ratio_by_Z`: ensemble tables + DEM fits -> fig. 4 (PDF, PNG, plotted data)."""

import json
import logging

from edwards import figures
from edwards.tables import read_tables

logging.basicConfig(filename=snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger("fig4_shear_ratio_by_Z")
log.setLevel(logging.INFO)

try:
    p = snakemake.params
    grains, _ = read_tables(snakemake.input.ensemble)
    fits = json.loads(open(snakemake.input.fits).read())
    data = figures.shear_curves_by_z(grains, n_resample=p.n_resample, seed=p.seed)
    fig, ax = figures.new_figure(height=3.4)
    figures.plot_shear_ratio_by_z(ax, data, fits["sigma"])
    figures.write_outputs(
        fig, data, *snakemake.output,
        title="Fig. 4: P_s(s) by coordination number Z with sigma = 1/Z",
        provenance=figures.provenance(snakemake.wildcards.scene, p.scene,
                                      free_sigma={k: fits["sigma"][k]["value"]
                                                  for k in ("3", "4", "5")}))
    log.info("fig4: free sigma %s", {k: fits["sigma"][k]["value"] for k in ("3", "4", "5")})
except Exception:
    log.exception("fig4_shear_ratio_by_Z failed")
    raise
