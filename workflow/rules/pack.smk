# Stage 1: one seeded DEM packing per job (see edwards.dem and edwards.packing_io).


rule pack:
    output:
        "results/{scene}/packings/seed{seed}.h5",
    log:
        "logs/{scene}/pack/seed{seed}.log",
    benchmark:
        "benchmarks/{scene}/pack/seed{seed}.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
        dem=config["dem"],
    threads: 1
    resources:
        mem_mb=lambda w: 500 + scene_cfg(w.scene)["n_grains"] // 20,
        runtime=lambda w: 10 + scene_cfg(w.scene)["n_grains"] // 500,
    script:
        "../scripts/pack.py"
