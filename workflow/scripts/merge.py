"""Rule `merge`: all per-seed tables of a scene -> results/<scene>/tables/ensemble.h5."""

import logging

from edwards.provenance import check_parameters, recorded_parameters
from edwards.tables import merge_tables, read_attrs

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO,
                    format="%(asctime)s %(levelname)s %(message)s")
log = logging.getLogger("merge")

try:
    scene = snakemake.wildcards.scene
    paths = list(snakemake.input)
    expected = {"packing": dict(snakemake.params.packing),
                "boundary_width": snakemake.params.boundary_width}
    for p in paths:     # every per-seed table made from packings of this config
        check_parameters(p, recorded_parameters(read_attrs(p), p), expected)
    attrs = merge_tables(paths, snakemake.output[0], scene=scene,
                         params={"scene": scene, "inputs": paths, **expected})
    log.info("merged %d files, seeds %s, into %s", len(paths), attrs["seeds"],
             snakemake.output[0])
except Exception:
    log.exception("merge failed")
    raise
