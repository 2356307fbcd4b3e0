# Stage 3b: the force network ensemble (edwards.fne): Edwards' flat measure on every packing's
# own contact network, one job per packing, then the scene's per-Z summary with the study's
# estimators. Run when the scene lists the mode `fne` in theory.modes.

from edwards.base.provenance import package_files
from edwards.figures import fne as _fne_figure


rule fne:
    """The force network ensemble of one packing: chains of the flat measure on its non-negative balanced contact forces (fne.move: billiard or hit_and_run) and the analytic centre of the same polytope (results/<scene>/fne/seed<k>.h5)."""
    input:
        lambda w: paths.path("packing", scene=reuse_scene(w.scene, "packings"), seed=w.seed),
    output:
        paths.RESULTS["fne"],
    log:
        paths.log("fne", paths.STEMS["fne"]),
    benchmark:
        paths.benchmark("fne", paths.STEMS["fne"])
    params:
        fne=lambda w: scene_cfg(w.scene)["fne"],
        boundary_width=lambda w: scene_cfg(w.scene)["boundary_width"],
        packing=lambda w: _lineage.packing_parameters(scene_cfg(w.scene), config["dem"]),
        code=code_digest("workflow/scripts/fne.py", *package_files("fne")),
    threads: 1
    # below the packings and the rules on their path to the theory solves (priority 0 and
    # up): each job needs one packing only, so it fills a core the DEM and the long solves
    # leave idle instead of delaying them
    priority: -1
    resources:
        mem_mb=lambda w: 400 + _fne_estimate(w)["memory_bytes"] // 2**20,
        # x3 for a busy machine, plus start-up
        runtime=lambda w: 2 + math.ceil(3 * _fne_estimate(w)["cpu_seconds"] / 60),
    script:
        "../scripts/fne.py"


rule fne_summary:
    """The force network ensemble of every packing merged: the study's estimators per Z with Monte Carlo errors (results/<scene>/fne/summary.json)."""
    input:
        lambda w: fne_files(w.scene),
    output:
        paths.RESULTS["fne_summary"],
    log:
        paths.log("fne_summary", paths.STEMS["fne_summary"]),
    benchmark:
        paths.benchmark("fne_summary", paths.STEMS["fne_summary"])
    params:
        seeds=lambda w: scene_seeds(w.scene),
        expect=lambda w: _lineage.tables_expectation(scene_cfg(w.scene), config["dem"]),
        code=code_digest("workflow/scripts/fne_summary.py", *package_files("fne")),
    threads: 1
    priority: -1
    resources:
        mem_mb=lambda w: 800 + _n_rows(w.scene) // 100,
        runtime=lambda w: 3 + _n_rows(w.scene) // 20000,
    script:
        "../scripts/fne_summary.py"


TARGET_HOOKS.append(
    lambda scene: ([*fne_files(scene), paths.path("fne_summary", scene=scene)]
                   if fne_listed(scene) else [])
)


rule fne_figure:
    """Beta and sd(s) against Z: the DEM, the force network ensemble, each theory mode, 2Z - 4 and 1/Z (results/<scene>/figures/fig_fne.*)."""
    input:
        paths.RESULTS["fit_parameters"],
    output:
        pdf=paths.pattern(paths.RESULTS["fne_figure"], ext="pdf"),
        png=report(paths.pattern(paths.RESULTS["fne_figure"], ext="png"),
                   caption="../report/figure.rst", category="Figures",
                   labels={"figure": "fig_fne"}),
        data=paths.pattern(paths.RESULTS["fne_figure"], ext="csv"),
    log:
        paths.log("fne_figure", "fig_fne"),
    benchmark:
        paths.benchmark("fne_figure", "fig_fne")
    params:
        caption=_fne_figure.CAPTION,     # shown by snakemake --report (figure.rst)
        code=code_digest("workflow/scripts/fne_figure.py", *package_files("figures")),
    threads: 1
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/fne_figure.py"


TARGET_HOOKS.append(
    lambda scene: (expand(paths.RESULTS["fne_figure"], scene=scene, ext=["pdf", "png", "csv"])
                   if fne_listed(scene) else [])
)


# the force network ensemble's figure by name, for the scene of --config: snakemake --cores 2 fig_fne
rule fig_fne:
    """The force network ensemble's figure, for the scene of --config: its PDF, PNG and CSV."""
    input:
        expand(paths.RESULTS["fne_figure"], scene=SCENE, ext=("pdf", "png", "csv")),


localrules:
    fig_fne,
