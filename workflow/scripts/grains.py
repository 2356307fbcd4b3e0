"""Rule `grains`: one packing -> per-seed grain and contact tables (edwards.tables.loads)."""

from pathlib import Path

from edwards.tables.loads import boundary_length, packing_tables
from edwards.pipeline.lineage import read_checked_packing, tables_made_from
from edwards.formats.tables import write_tables
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "grains") as log:  # noqa: F821
    src = snakemake.input[0]
    scene, seed = snakemake.wildcards.scene, int(snakemake.wildcards.seed)
    width = float(snakemake.params.boundary_width)
    expected = dict(snakemake.params.packing)
    packing, made = read_checked_packing(src, seed, expected)  # this config's, this seed's
    grains, contacts = packing_tables(packing, width, source=src)
    length = boundary_length(packing.radii, width)
    write_tables(
        snakemake.output[0],
        grains,
        contacts,
        scene=scene,
        seeds=[seed],
        sources=[Path(src).as_posix()],
        boundary_width=width,
        boundary_lengths={seed: length},
        params={"scene": scene, "seed": seed, "boundary_width": width},
        made_from=tables_made_from({k: made[k] for k in expected}, width),
    )
    log.info(
        "%s: kept %d of %d grains (layer %.4g = %g mean diameters), %d contact rows, "
        "%d rattlers kept",
        src,
        len(grains["grain"]),
        packing.n_grains,
        length,
        width,
        len(contacts["grain"]),
        int(grains["rattler"].sum()),
    )
