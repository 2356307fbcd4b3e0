# Stage 4: the paper's figures, one rule each (see edwards.figures). Every rule pulls only
# what its figure draws: fig. 2 one packing; figs. 1 and 3 the tables and one theory file;
# figs. 4 and 5 the tables and the DEM fits (no theory). Outputs: PDF (paper), PNG (quick look)
# and CSV (the plotted numbers) under results/{scene}/figures/.

import edwards.figures

FIGURES = (
    "fig1_force_distribution",
    "fig2_force_network",
    "fig3_shear_ratio",
    "fig4_shear_ratio_by_Z",
    "fig5_hydrostatic_load_by_Z",
)
# the plotting code is an input of every figure rule: editing it reruns the figures only
FIGURES_CODE = edwards.figures.source_file(edwards.figures)
# the theory file the figures compare with ("isotropic", else the scene's first loading)
FIGURE_THEORY = lambda w: theory_file(
    w.scene, edwards.figures.theory_loading(scene_cfg(w.scene)["loadings"])
)
# memory: the tables of all grains and contacts plus matplotlib; runtime in minutes
FIGURE_MEM = lambda w: 600 + scene_cfg(w.scene)["n_grains"] * len(scene_seeds(w.scene)) // 250
FIGURE_RUNTIME = lambda w: 3 + scene_cfg(w.scene)["n_grains"] * len(scene_seeds(w.scene)) // 100_000
FIGURE_SEED = lambda w: int(scene_cfg(w.scene)["fit"].get("seed", 0))


rule fig1_force_distribution:
    input:
        ensemble="results/{scene}/tables/ensemble.h5",
        theory=FIGURE_THEORY,
        code=FIGURES_CODE,
    output:
        pdf=report(
            "results/{scene}/figures/fig1_force_distribution.pdf",
            caption="../report/fig1_force_distribution.rst",
            category="Figures",
            subcategory="PDF",
        ),
        png=report(
            "results/{scene}/figures/fig1_force_distribution.png",
            caption="../report/fig1_force_distribution.rst",
            category="Figures",
            subcategory="PNG",
        ),
        data="results/{scene}/figures/fig1_force_distribution.csv",
    log:
        "logs/{scene}/fig1_force_distribution/fig1_force_distribution.log",
    benchmark:
        "benchmarks/{scene}/fig1_force_distribution/fig1_force_distribution.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
        n_resample=200,
        seed=FIGURE_SEED,
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=FIGURE_MEM,
        runtime=FIGURE_RUNTIME,
    script:
        "../scripts/fig1_force_distribution.py"


rule fig2_force_network:
    input:
        packing=lambda w: packing_files(w.scene)[0],
        code=FIGURES_CODE,
    output:
        pdf=report(
            "results/{scene}/figures/fig2_force_network.pdf",
            caption="../report/fig2_force_network.rst",
            category="Figures",
            subcategory="PDF",
        ),
        png=report(
            "results/{scene}/figures/fig2_force_network.png",
            caption="../report/fig2_force_network.rst",
            category="Figures",
            subcategory="PNG",
        ),
        data="results/{scene}/figures/fig2_force_network.csv",
    log:
        "logs/{scene}/fig2_force_network/fig2_force_network.log",
    benchmark:
        "benchmarks/{scene}/fig2_force_network/fig2_force_network.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
        boundary_width=lambda w: scene_cfg(w.scene)["boundary_width"],
        window_diameters=edwards.figures.WINDOW_DIAMETERS,
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=lambda w: 600 + scene_cfg(w.scene)["n_grains"] // 100,
        runtime=3,
    script:
        "../scripts/fig2_force_network.py"


rule fig3_shear_ratio:
    input:
        ensemble="results/{scene}/tables/ensemble.h5",
        theory=FIGURE_THEORY,
        code=FIGURES_CODE,
    output:
        pdf=report(
            "results/{scene}/figures/fig3_shear_ratio.pdf",
            caption="../report/fig3_shear_ratio.rst",
            category="Figures",
            subcategory="PDF",
        ),
        png=report(
            "results/{scene}/figures/fig3_shear_ratio.png",
            caption="../report/fig3_shear_ratio.rst",
            category="Figures",
            subcategory="PNG",
        ),
        data="results/{scene}/figures/fig3_shear_ratio.csv",
    log:
        "logs/{scene}/fig3_shear_ratio/fig3_shear_ratio.log",
    benchmark:
        "benchmarks/{scene}/fig3_shear_ratio/fig3_shear_ratio.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
        n_resample=200,
        seed=FIGURE_SEED,
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=FIGURE_MEM,
        runtime=FIGURE_RUNTIME,
    script:
        "../scripts/fig3_shear_ratio.py"


rule fig4_shear_ratio_by_Z:
    input:
        ensemble="results/{scene}/tables/ensemble.h5",
        fits="results/{scene}/tables/dem_fits.json",
        code=FIGURES_CODE,
    output:
        pdf=report(
            "results/{scene}/figures/fig4_shear_ratio_by_Z.pdf",
            caption="../report/fig4_shear_ratio_by_Z.rst",
            category="Figures",
            subcategory="PDF",
        ),
        png=report(
            "results/{scene}/figures/fig4_shear_ratio_by_Z.png",
            caption="../report/fig4_shear_ratio_by_Z.rst",
            category="Figures",
            subcategory="PNG",
        ),
        data="results/{scene}/figures/fig4_shear_ratio_by_Z.csv",
    log:
        "logs/{scene}/fig4_shear_ratio_by_Z/fig4_shear_ratio_by_Z.log",
    benchmark:
        "benchmarks/{scene}/fig4_shear_ratio_by_Z/fig4_shear_ratio_by_Z.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
        n_resample=200,
        seed=FIGURE_SEED,
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=FIGURE_MEM,
        runtime=FIGURE_RUNTIME,
    script:
        "../scripts/fig4_shear_ratio_by_Z.py"


rule fig5_hydrostatic_load_by_Z:
    input:
        ensemble="results/{scene}/tables/ensemble.h5",
        fits="results/{scene}/tables/dem_fits.json",
        code=FIGURES_CODE,
    output:
        pdf=report(
            "results/{scene}/figures/fig5_hydrostatic_load_by_Z.pdf",
            caption="../report/fig5_hydrostatic_load_by_Z.rst",
            category="Figures",
            subcategory="PDF",
        ),
        png=report(
            "results/{scene}/figures/fig5_hydrostatic_load_by_Z.png",
            caption="../report/fig5_hydrostatic_load_by_Z.rst",
            category="Figures",
            subcategory="PNG",
        ),
        data="results/{scene}/figures/fig5_hydrostatic_load_by_Z.csv",
    log:
        "logs/{scene}/fig5_hydrostatic_load_by_Z/fig5_hydrostatic_load_by_Z.log",
    benchmark:
        "benchmarks/{scene}/fig5_hydrostatic_load_by_Z/fig5_hydrostatic_load_by_Z.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
        n_resample=200,
        seed=FIGURE_SEED,
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=FIGURE_MEM,
        runtime=FIGURE_RUNTIME,
    script:
        "../scripts/fig5_hydrostatic_load_by_Z.py"


TARGET_HOOKS.append(
    lambda scene: expand(
        "results/{scene}/figures/{name}.{ext}", scene=scene, name=FIGURES, ext=("pdf", "png")
    )
)
