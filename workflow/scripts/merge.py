"""Rule `merge`: all per-seed tables of a scene -> results/<scene>/tables/ensemble.h5."""

from edwards.tables import merge_tables, read_attrs
from edwards.joblog import job_log

with job_log(snakemake.log[0], "merge") as log:  # noqa: F821
    scene = snakemake.wildcards.scene
    paths = list(snakemake.input)
    attrs = merge_tables(paths, snakemake.output[0], scene=scene,
                         params={"scene": scene, "inputs": paths})
    log.info("merged %d files, seeds %s, into %s", len(paths), attrs["seeds"],
             snakemake.output[0])
