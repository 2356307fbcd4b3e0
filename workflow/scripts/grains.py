"""Rule `grains`: one packing -> per-seed grain and contact tables (edwards.tables.loads)."""

from pathlib import Path

from edwards.tables.loads import boundary_length, packing_tables
from edwards.formats.packing import PackingFormatError, read_packing
from edwards.pipeline.lineage import check_packing, tables_made_from
from edwards.formats.tables import write_tables
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "grains") as log:  # noqa: F821
    src = snakemake.input[0]
    scene, seed = snakemake.wildcards.scene, int(snakemake.wildcards.seed)
    width = float(snakemake.params.boundary_width)
    packing = read_packing(src)
    if int(packing.attrs["seed"]) != seed:
        raise PackingFormatError(f"{src}: attribute 'seed' = {packing.attrs['seed']} but the "
                                 f"file name says seed {seed}")
    # the packing its path stands for (scene and seed), made by this config (a packing of an
    # edited config, e.g. renamed over the new one by an orphan job of an interrupted run, is
    # refused naming the file and the key)
    expected = dict(snakemake.params.packing)
    made = check_packing(src, expected)
    grains, contacts = packing_tables(packing, width, source=src)
    length = boundary_length(packing.radii, width)
    write_tables(snakemake.output[0], grains, contacts, scene=scene, seeds=[seed],
                 sources=[Path(src).as_posix()], boundary_width=width,
                 boundary_lengths={seed: length},
                 params={"scene": scene, "seed": seed, "boundary_width": width},
                 made_from=tables_made_from({k: made[k] for k in expected}, width))
    log.info("%s: kept %d of %d grains (layer %.4g = %g mean diameters), %d contact rows, "
             "%d rattlers kept", src, len(grains["grain"]), packing.n_grains, length, width,
             len(contacts["grain"]), int(grains["rattler"].sum()))
