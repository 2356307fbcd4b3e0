"""Rule `pack`: one seeded blocked packing -> results/{scene}/packings/seed{seed}.h5."""

import json
import logging

from edwards import dem, order, provenance
from edwards.progress import with_elapsed
from edwards.packing_io import write_packing

logging.basicConfig(filename=snakemake.log[0], filemode="w", level=logging.INFO,
                    format="%(asctime)s %(message)s")
log = logging.getLogger("pack")

scene = snakemake.params.scene
dem_cfg = snakemake.params.dem
seed = int(snakemake.wildcards.seed)
params = dict(scene=snakemake.wildcards.scene, seed=seed, n_grains=scene["n_grains"],
              diameter_min=scene["diameter_min"], diameter_max=scene["diameter_max"],
              pressure=scene["pressure"], force_tolerance=scene["force_tolerance"],
              pressure_tolerance=scene["pressure_tolerance"], dt_max=dem_cfg["dt_max"],
              max_steps=dem_cfg["max_steps"])
if scene.get("stress_ratio", 1.0) != 1.0:   # recorded only when biaxial: isotropic packings
    params["stress_ratio"] = scene["stress_ratio"]    # keep the parameters they always had
log.info("pack %s", json.dumps(params, sort_keys=True))
try:
    result = dem.pack(scene["n_grains"], scene["diameter_min"], scene["diameter_max"],
                      scene["pressure"], seed, force_tolerance=scene["force_tolerance"],
                      pressure_tolerance=scene["pressure_tolerance"],
                      dt_max=dem_cfg["dt_max"], max_steps=dem_cfg["max_steps"],
                      stress_ratio=scene.get("stress_ratio", 1.0),
                      progress=with_elapsed(log.info))
except Exception:
    log.exception("packing failed; no output written")
    raise
packing = result.packing
packing.attrs.update(versions=json.dumps(provenance.versions(), sort_keys=True),
                     git_commit=provenance.git_commit(), parameters=json.dumps(params))
# crystallisation diagnostics (hexatic order, Z = 6 fraction), warned about above thresholds
crystal = order.packing_order(packing)
packing.attrs.update(crystal)
for warning in order.crystallised(crystal):
    log.warning("WARNING seed %d looks crystallised: %s", seed, warning)
write_packing(snakemake.output[0], packing)
log.info("wrote %s: %s", snakemake.output[0],
         json.dumps({k: packing.attrs[k] for k in ("pressure", "packing_fraction",
                     "max_force_ratio", "fire_steps", "newton_steps", "wall_seconds",
                     "n_rattlers", "lowest_eigenvalue", *order.ORDER_ATTRS)}))
