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
    conda:
        "../../environment.yml"
    resources:
        # measured on the paper scene (17,000 grains, p = 1e-4): max RSS 180-270 MB, 32-60 s
        # to blocked on a free core (up to 2 min on a shared one); FIRE steps grow roughly as
        # p^(-1/2) towards jamming. Requests carry 2.5x memory and >= 5x time headroom.
        mem_mb=lambda w: pack_mem_mb(scene_cfg(w.scene)),
        runtime=lambda w: pack_runtime_min(scene_cfg(w.scene)),
    script:
        "../scripts/pack.py"
