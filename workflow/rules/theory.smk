# Stage 3: the transport equation of eqs. (2)-(4), solved once per loading of the scene
# (see edwards.transport; fabric = the Z = 4 grains of the scene's packings, or synthetic).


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


rule transport:
    input:
        unpack(_theory_input),
    output:
        "results/{scene}/theory/{loading}.h5",
    log:
        "logs/{scene}/theory/{loading}.log",
    benchmark:
        "benchmarks/{scene}/theory/{loading}.tsv"
    params:
        theory=lambda w: scene_cfg(w.scene).get("theory", {}),
        loading=lambda w: config["loadings"][w.loading],
        scene_loadings=lambda w: scene_cfg(w.scene)["loadings"],
    threads: 1
    resources:
        mem_mb=_theory_mem,
        runtime=_theory_runtime,
    script:
        "../scripts/transport.py"


TARGET_HOOKS.append(
    lambda scene: expand(
        "results/{scene}/theory/{loading}.h5", scene=scene, loading=scene_cfg(scene)["loadings"]
    )
)
