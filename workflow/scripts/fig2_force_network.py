"""Rule `fig2_force_network`: one packing -> fig. 2, a corner of the force network (PDF, PNG, data)."""

import logging

from edwards import figures
from edwards.packing_io import read_packing

logging.basicConfig(filename=snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger("fig2_force_network")
log.setLevel(logging.INFO)

try:
    p = snakemake.params
    packing = read_packing(snakemake.input.packing)
    net = figures.network_window(packing, p.boundary_width, p.window_diameters)
    fig, ax = figures.new_figure(height=figures.COLUMN_WIDTH)
    figures.plot_force_network(ax, net)
    figures.write_outputs(
        fig, figures.network_frame(net), *snakemake.output,
        title="Fig. 2: portion of a DEM packing, line width proportional to contact force",
        provenance=figures.provenance(snakemake.wildcards.scene, p.scene,
                                      packing=snakemake.input.packing,
                                      seed=int(packing.attrs["seed"]),
                                      window=[float(v) for v in net["window"]]))
    log.info("fig2: %d grains, %d contacts in window %s", len(net["grains"]),
             len(net["contacts"]), net["window"])
except Exception:
    log.exception("fig2_force_network failed")
    raise
