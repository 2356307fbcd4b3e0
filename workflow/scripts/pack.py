"""Rule `pack`: one seeded blocked packing -> results/{scene}/packings/seed{seed}.h5."""

import json

from edwards import dem
from edwards.pipeline import lineage
from edwards.tables import order
from edwards.base import provenance
from edwards.pipeline.progress import with_elapsed
from edwards.pipeline.joblog import job_log
from edwards.formats.packing import write_packing

with job_log(
    snakemake.log[0],
    "pack",  # noqa: F821
    failure="packing failed; no output written",
) as log:
    seed = int(snakemake.wildcards.seed)
    # the DEM's parameters: one spec from the scene and the shared dem: block
    # (edwards.pipeline.scene.Scene.dem, edwards.pipeline.config.DEM_PARAMETERS); nothing else
    # of the scene
    spec = dict(snakemake.params.dem)
    # recorded as every consumer expects them (edwards.pipeline.lineage.packing_record: stress_ratio
    # only when biaxial, so isotropic packings keep the parameters they always had)
    params = dict(scene=snakemake.wildcards.scene, seed=seed, **lineage.packing_record(spec))
    log.info("pack %s", json.dumps(params, sort_keys=True))
    result = dem.pack_spec(dem.DemSpec.from_mapping(spec), seed, progress=with_elapsed(log.info))
    packing = result.packing
    packing.attrs.update(
        versions=json.dumps(provenance.versions(), sort_keys=True),
        git_commit=provenance.git_commit(),
        parameters=json.dumps(params),
    )
    # crystallisation diagnostics (hexatic order, Z = 6 fraction), warned about above thresholds
    crystal = order.packing_order(packing)
    packing.attrs.update(crystal)
    for warning in order.crystallised(crystal):
        log.warning("WARNING seed %d looks crystallised: %s", seed, warning)
    write_packing(snakemake.output[0], packing)
    log.info(
        "wrote %s: %s",
        snakemake.output[0],
        json.dumps(
            {
                k: packing.attrs[k]
                for k in (
                    "pressure",
                    "packing_fraction",
                    "max_force_ratio",
                    "fire_steps",
                    "newton_steps",
                    "wall_seconds",
                    "n_rattlers",
                    "lowest_eigenvalue",
                    *order.ORDER_ATTRS,
                )
            }
        ),
    )
