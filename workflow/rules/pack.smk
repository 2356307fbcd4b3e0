# Stage 1: one seeded DEM packing per job (see edwards.dem and edwards.packing_io).

rule pack:
    output:
        paths.RESULTS["packing"],
    log:
        paths.log("pack", "seed{seed}"),
    benchmark:
        paths.benchmark("pack", "seed{seed}")
    params:
        scene=lambda w: scene_cfg(w.scene),
        dem=config["dem"],
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        # measured on the paper scene (17,000 grains, p = 1e-4): max RSS 180-310 MB, 32-60 s
        # to blocked on a free core (81-197 s wall on a shared one), then ~1 s for the
        # stability certificate; FIRE steps grow roughly as p^(-1/2) towards jamming.
        # Requests carry >= 2x memory and >= 4x time headroom (pack_mem_mb, pack_runtime_min).
        mem_mb=lambda w: pack_mem_mb(scene_cfg(w.scene)),
        runtime=lambda w: pack_runtime_min(scene_cfg(w.scene)),
    script:
        "../scripts/pack.py"
