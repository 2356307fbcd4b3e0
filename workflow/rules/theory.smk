# Stage 3: the transport equation of eqs. (2)-(4), solved once per (loading, mode) of the scene
# (see edwards.transport; fabric = the Z = 4 grains of the scene's packings, or synthetic).

from edwards.transport import modes as _modes


rule theory:
    input:
        unpack(_theory_input),
    output:
        "results/{scene}/theory/{loading}_{mode}.h5",
    log:
        "logs/{scene}/theory/{loading}_{mode}.log",
    benchmark:
        "benchmarks/{scene}/theory/{loading}_{mode}.tsv"
    wildcard_constraints:
        mode="|".join(_modes.names(listable=True)),  # every mode a scene may list
    params:
        theory=lambda w: scene_cfg(w.scene)["theory"],
        loading=lambda w: config["loadings"][w.loading],
        scene_loadings=lambda w: scene_cfg(w.scene)["loadings"],
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=_theory_mem,
        runtime=_theory_runtime,
    script:
        "../scripts/theory.py"


TARGET_HOOKS.append(theory_files)
