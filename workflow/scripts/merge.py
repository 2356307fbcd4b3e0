"""Rule `merge`: all per-seed tables of a scene -> results/<scene>/tables/ensemble.h5."""

from edwards.pipeline.lineage import check_tables, tables_made_from
from edwards.formats.tables import merge_tables
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "merge") as log:  # noqa: F821
    scene = snakemake.wildcards.scene
    paths = list(snakemake.input)
    made_from = tables_made_from(snakemake.params.packing, snakemake.params.boundary_width)
    for p in paths:  # every per-seed table made from packings of this config
        check_tables(p, {"made_from": made_from}, kind="tables")
    attrs = merge_tables(
        paths,
        snakemake.output[0],
        scene=scene,
        params={"scene": scene, "inputs": paths},
        made_from=made_from,
    )
    log.info("merged %d files, seeds %s, into %s", len(paths), attrs["seeds"], snakemake.output[0])
