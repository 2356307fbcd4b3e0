# Helpers shared by every rules file: config validation, scene lookup, target lists.

import json
import math

from snakemake.utils import validate

from edwards.config import ConfigError, check_scene

validate(config, schema="../schemas/config.schema.yaml")

SCENE = config["scene"]
if SCENE not in config["scenes"]:
    raise ConfigError(
        f"scene = {SCENE!r} does not exist (defined: {sorted(config['scenes'])})"
    )
for _name, _scene in config["scenes"].items():
    check_scene(_name, _scene, config.get("dem"), config.get("loadings"))


wildcard_constraints:
    scene="[A-Za-z0-9_.-]+",
    seed=r"\d+",
    loading="[A-Za-z0-9_.-]+",


def scene_cfg(scene):
    """The validated mapping of scene ``scene``."""
    return config["scenes"][scene]


def scene_seeds(scene):
    return list(scene_cfg(scene)["seeds"])


def packing_files(scene):
    return expand("results/{scene}/packings/seed{seed}.h5", scene=scene, seed=scene_seeds(scene))


def all_targets(scene):
    """Everything `rule all` builds for one scene."""
    targets = packing_files(scene)
    for fn in TARGET_HOOKS:
        targets += fn(scene)
    return targets


# Rules files append functions scene -> [paths] here to join `rule all`.
TARGET_HOOKS = []


def pack_mem_mb(scene):
    """Memory request of one packing job (MB)."""
    return 300 + scene["n_grains"] // 50


def pack_runtime_min(scene):
    """Wall-time request of one packing job (minutes)."""
    steps_factor = math.sqrt(1e-4 / scene["pressure"])
    return 2 + math.ceil(scene["n_grains"] / 1500 * max(steps_factor, 0.3))


# --- used by tables.smk ---

def _n_rows(scene):
    """Grains of all packings of a scene (sizes memory and time of merge and dem_fits)."""
    return scene_cfg(scene)["n_grains"] * len(scene_seeds(scene))


def reuse_scene(scene, what):
    """The scene whose ``what`` ("packings" or "tables") scene ``scene`` uses: the scene named
    by its ``<what>_from`` key (e.g. a generated tradeoff scene reusing the paper's packings),
    else ``scene`` itself. Jobs are shared across scenes only through these paths."""
    return scene_cfg(scene).get(f"{what}_from") or scene


# --- used by theory.smk ---

def _theory_input(wildcards):
    th = scene_cfg(wildcards.scene).get("theory", {})
    if th.get("fabric", "packings") == "packings":
        return {"ensemble": f"results/{reuse_scene(wildcards.scene, 'tables')}/tables/ensemble.h5"}
    return {}


def _theory_runtime(wildcards):
    # measured: ~0.25 s per iteration per 1.3 M states on one busy core; x3 margin, plus start-up
    th = scene_cfg(wildcards.scene).get("theory", {})
    states = th.get("n_fabrics", 20000) * th.get("n_loads", 64)
    its = th.get("max_iterations", 200)
    return 5 + int(3 * its * 0.25 * states / 1.3e6 / 60)


def _theory_mem(wildcards):
    # about ten float64 arrays of n_fabrics x n_loads plus the interpreter and numba
    th = scene_cfg(wildcards.scene).get("theory", {})
    states = th.get("n_fabrics", 20000) * th.get("n_loads", 64)
    return 600 + int(12 * 8 * states / 1e6)
