# Stage 1: one seeded DEM packing per job (see edwards.dem and edwards.formats.packing).

rule pack:
    """One seeded DEM packing of frictionless discs, blocked at the target pressure (results/<scene>/packings/seed<k>.h5)."""
    output:
        paths.RESULTS["packing"],
    log:
        paths.log("pack", paths.STEMS["pack"]),
    benchmark:
        paths.benchmark("pack", paths.STEMS["pack"])
    params:
        # only what the job reads (a change to fits, theory, figures or report re-plans no
        # packing): the DEM's parameters as one mapping (edwards.pipeline.scene.Scene.dem: the scene's
        # DEM keys and the shared dem: block, edwards.pipeline.config.DEM_PARAMETERS), the script's digest
        dem=lambda w: SCENES[w.scene].dem,
        code=code_digest("workflow/scripts/pack.py"),
    threads: 1
    resources:
        # measured on the paper scene (17,000 grains, p = 1e-4): max RSS 180-310 MB, 32-60 s
        # to blocked on a free core (81-197 s wall on a shared one), then ~1 s for the
        # stability certificate; FIRE steps grow roughly as p^(-1/2) towards jamming.
        # Requests carry >= 2x memory and >= 4x time headroom (pack_mem_mb, pack_runtime_min).
        mem_mb=lambda w: pack_mem_mb(scene_cfg(w.scene)),
        runtime=lambda w: pack_runtime_min(scene_cfg(w.scene)),
    script:
        "../scripts/pack.py"
