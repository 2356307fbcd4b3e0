# Helpers shared by every rules file: config validation, scene lookup, target lists.

import json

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
