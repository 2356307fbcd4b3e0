# Stage 2: packings -> per-seed grain and contact tables -> ensemble tables -> DEM fits
# (boundary layer, Cartesian loads of eq. 1, Z populations; see edwards.tables.loads, edwards.formats.tables,
# edwards.stats.ensemble).

rule grains:
    """One packing -> its grain and contact tables, boundary layer discarded (tables/seed<k>.h5)."""
    input:
        lambda w: paths.path("packing", scene=reuse_scene(w.scene, "packings"), seed=w.seed),
    output:
        paths.RESULTS["tables"],
    log:
        paths.log("grains", paths.STEMS["grains"]),
    benchmark:
        paths.benchmark("grains", paths.STEMS["grains"])
    params:
        boundary_width=lambda w: scene_cfg(w.scene)["boundary_width"],
        # what the packing must record (refused otherwise: a file of another config)
        packing=lambda w: _lineage.packing_parameters(scene_cfg(w.scene), config["dem"]),
        code=code_digest("workflow/scripts/grains.py"),
    threads: 1
    resources:
        mem_mb=lambda w: 400 + scene_cfg(w.scene)["n_grains"] // 50,
        runtime=lambda w: 2 + scene_cfg(w.scene)["n_grains"] // 50000,
    script:
        "../scripts/grains.py"


rule merge:
    """All seeds' tables of a scene -> the ensemble tables (tables/ensemble.h5)."""
    input:
        lambda w: expand(paths.RESULTS["tables"], scene=w.scene, seed=scene_seeds(w.scene)),
    output:
        paths.RESULTS["ensemble"],
    log:
        paths.log("merge", paths.STEMS["merge"]),
    benchmark:
        paths.benchmark("merge", paths.STEMS["merge"])
    params:
        packing=lambda w: _lineage.packing_parameters(scene_cfg(w.scene), config["dem"]),
        boundary_width=lambda w: scene_cfg(w.scene)["boundary_width"],
        code=code_digest("workflow/scripts/merge.py"),
    threads: 1
    resources:
        mem_mb=lambda w: 400 + _n_rows(w.scene) // 500,
        runtime=lambda w: 2 + _n_rows(w.scene) // 200000,
    script:
        "../scripts/merge.py"


rule dem_fits:
    """The DEM fits: sigma and beta per coordination number with bootstrap intervals, P_f features (tables/dem_fits.json)."""
    input:
        lambda w: ensemble_file(w.scene),
    output:
        paths.RESULTS["dem_fits"],
    log:
        paths.log("dem_fits", paths.STEMS["dem_fits"]),
    benchmark:
        paths.benchmark("dem_fits", paths.STEMS["dem_fits"])
    params:
        fit=lambda w: scene_cfg(w.scene)["fit"],
        tables=lambda w: _lineage.tables_expectation(scene_cfg(w.scene), config["dem"]),
        code=code_digest("workflow/scripts/dem_fits.py"),
    threads: 1
    resources:
        mem_mb=lambda w: 600 + _n_rows(w.scene) // 500,
        # measured ~55 ms per bootstrap replicate at 10^5 grains on one idle core (MLE and
        # least squares for ~5 populations, P_f features); x3 for a loaded machine
        runtime=lambda w: 3 + scene_cfg(w.scene)["fit"]["n_bootstrap"] * _n_rows(w.scene) // 40_000_000,
    script:
        "../scripts/dem_fits.py"


TARGET_HOOKS.append(
    # the per-seed tables are outputs too (README): a deleted one is rebuilt by `all`
    lambda scene: [ensemble_file(scene), paths.path("dem_fits", scene=scene),
                   *expand(paths.RESULTS["tables"], scene=reuse_scene(scene, "tables"),
                           seed=scene_seeds(scene))]
)
