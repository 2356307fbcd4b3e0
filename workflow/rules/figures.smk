# Stage 4: the paper's figures, one rule per entry of edwards.figures.specs.SPECS (inputs,
# data and plot functions, title, caption), all run by workflow/scripts/figure.py. Every rule
# pulls only what its figure draws (fig. 2: one packing; figs. 1 and 3: the tables and one
# theory file; figs. 4 and 5: the tables and the DEM fits, and the theory files only for a
# scene whose configuration is anisotropic, edwards.pipeline.scene.Scene.anisotropic). Outputs: PDF (paper), PNG (quick
# look) and CSV (the plotted numbers) under results/{scene}/figures/.

import edwards.figures.specs
from edwards.base.provenance import package_files
from edwards.pipeline.shown import brief, shown  # params as the HTML report shows them

# the plotting code (by content, a param of every figure rule: any module of
# src/edwards/figures/): editing it reruns the figures only
FIGURES_CODE = code_digest("workflow/scripts/figure.py", *package_files("figures"))
# where each input kind of a specification comes from (reuse resolved)
FIGURE_INPUTS = {
    "tables": lambda w: ensemble_file(w.scene),
    "theories": lambda w: figure_theory_files(w.scene),
    "fits": lambda w: paths.path("dem_fits", scene=w.scene),
    "packing": lambda w: packing_files(w.scene)[0],
    "mixtures": lambda w: figure_mixture_files(w.scene),
}


def figure_loadings(scene):
    """The config's entry of the one loading whose theory the figures draw (a change to
    another loading's ratio reruns no figure)."""
    name = SCENES[scene].figure_loading
    return {name: config["loadings"][name]}


def anisotropic_scene(scene):
    """The scene's configuration is anisotropic (edwards.pipeline.scene.Scene.anisotropic)."""
    return SCENES[scene].anisotropic


def figure_mem_mb(wildcards, inputs):
    """Memory request (MB): the tables of all grains and contacts, or one packing, plus
    matplotlib."""
    n = scene_cfg(wildcards.scene)["n_grains"]
    if "tables" in inputs:
        return 600 + n * len(scene_seeds(wildcards.scene)) // 250
    return 600 + n // 100


def figure_runtime_min(wildcards, inputs):
    """Wall-time request (minutes)."""
    if "tables" in inputs:
        return 3 + scene_cfg(wildcards.scene)["n_grains"] * len(scene_seeds(wildcards.scene)) // 100_000
    return 3


for _spec in edwards.figures.specs.SPECS.values():

    rule:
        """One of the paper's figures of a scene (its title in edwards.figures.specs): PDF, PNG, CSV."""
        name:
            _spec.name
        input:
            **{k: FIGURE_INPUTS[k] for k in _spec.inputs},
            # kinds drawn only away from isotropy (figs. 4 and 5: the theory on Z = 4)
            **{k: (lambda w, _k=k: FIGURE_INPUTS[_k](w) if anisotropic_scene(w.scene) else [])
               for k in _spec.anisotropic_inputs},
        output:
            pdf=paths.pattern(paths.RESULTS["figure"], name=_spec.name, ext="pdf"),
            # one entry per figure in snakemake --report (the PNG; the PDF beside it on disk)
            png=report(
                paths.pattern(paths.RESULTS["figure"], name=_spec.name, ext="png"),
                caption="../report/figure.rst",
                category="Figures",
                labels={"figure": _spec.name},
            ),
            data=paths.pattern(paths.RESULTS["figure"], name=_spec.name, ext="csv"),
        log:
            paths.log(_spec.name, _spec.name),
        benchmark:
            paths.benchmark(_spec.name, _spec.name)
        params:
            figure=_spec.name,
            # the caption (reStructuredText, rendered in the report's figure entry); its
            # title where the report lists the job's parameters
            # (a function's value: Snakemake keeps it as it is, no wildcards applied)
            caption=lambda w, _s=_spec: shown(_s.caption, _s.title),
            # only the scene keys the figure reads (edwards.figures.specs.scene_settings)
            scene=lambda w, _n=_spec.name: (lambda s: shown(s, brief(s)))(
                edwards.figures.specs.scene_settings(_n, scene_cfg(w.scene))),
            code=FIGURES_CODE,
            # what the inputs must record (edwards.pipeline.lineage.check_inputs), only for the kinds
            # this figure reads
            expect=lambda w, _k=_spec.inputs, _a=_spec.anisotropic_inputs: shown(
                _lineage.expectation((*(k for k in _k if k != "mixtures" or figure_mixture_files(w.scene)),
                                   *(_a if anisotropic_scene(w.scene) else ())),
                                  scene_cfg(w.scene), config["dem"], figure_loadings(w.scene)),
                "what its inputs must record (edwards.pipeline.lineage)"),
        threads: 1
        resources:
            mem_mb=lambda w, _i=_spec.inputs: figure_mem_mb(w, _i),
            runtime=lambda w, _i=_spec.inputs: figure_runtime_min(w, _i),
        script:
            "../scripts/figure.py"


# each figure by its number, for the scene of --config (default `paper`): snakemake --cores 2 fig4
for _spec in edwards.figures.specs.SPECS.values():

    rule:
        """A figure by its number, for the scene of --config: its PDF, PNG and CSV."""
        name:
            edwards.figures.specs.short_name(_spec.name)
        input:
            expand(paths.RESULTS["figure"], scene=SCENE, name=_spec.name, ext=("pdf", "png", "csv")),


# the targets by number only collect files: never submitted to a cluster (tests/test_workflow_dag.py
# checks that this list is every figure's)
localrules:
    fig1,
    fig2,
    fig3,
    fig4,
    fig5,


TARGET_HOOKS.append(
    lambda scene: expand(
        paths.RESULTS["figure"],
        scene=scene,
        name=edwards.figures.specs.FIGURES,
        ext=("pdf", "png"),
    )
)
