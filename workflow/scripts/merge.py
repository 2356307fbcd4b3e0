"""Rule `merge`: all per-seed tables of a scene -> results/<scene>/tables/ensemble.h5."""

import logging

from edwards.provenance import check_tables, tables_made_from
from edwards.tables import merge_tables, read_attrs
from edwards import joblog

joblog.basic_config(snakemake.log[0], level=logging.INFO,
                    format="%(asctime)s %(levelname)s %(message)s")
log = logging.getLogger("merge")

try:
    scene = snakemake.wildcards.scene
    paths = list(snakemake.input)
    made_from = tables_made_from(snakemake.params.packing, snakemake.params.boundary_width)
    for p in paths:     # every per-seed table made from packings of this config
        check_tables(p, {"made_from": made_from})
    attrs = merge_tables(paths, snakemake.output[0], scene=scene,
                         params={"scene": scene, "inputs": paths}, made_from=made_from)
    log.info("merged %d files, seeds %s, into %s", len(paths), attrs["seeds"],
             snakemake.output[0])
except Exception:
    log.exception("merge failed")
    raise
