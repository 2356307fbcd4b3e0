# Speed against accuracy (target `tradeoff`): one knob at a time varied from the base scene
# (config `tradeoff:`, see edwards.studies.tradeoff). The generated scenes are added to
# config["scenes"] here, at parse time, validated like hand-written ones, so that one DAG
# builds them all; settings that change only seeds or only the theory reuse the base's
# packings / tables (keys `packings_from` / `tables_from`, resolved by `reuse_scene`).
#
#   snakemake --cores 2 tradeoff      # results/tradeoff/{tradeoff.csv,.md,recommendation.md,
#                                     #   tradeoff_error_vs_time.pdf,.png,.csv}

import edwards.studies.tradeoff_figure
from edwards.base.provenance import package_files, source_file

rule tradeoff_table:
    """Speed against accuracy, per setting of each knob: tradeoff.csv, .md, recommendation.md."""
    input:
        unpack(_tradeoff_inputs),
    output:
        csv=paths.RESULTS["tradeoff_csv"],
        md=paths.RESULTS["tradeoff_md"],
        recommendation=paths.RESULTS["tradeoff_recommendation"],
    log:
        paths.STUDY_LOG.format(rule="tradeoff_table"),
    benchmark:
        paths.STUDY_BENCHMARK.format(rule="tradeoff_table")
    params:
        rows=lambda w: _tradeoff_study(),
        # what each row's theory, fits and ensemble must record (edwards.pipeline.lineage.check_study)
        expect=lambda w: {r["scene"]: _lineage.expectation(_lineage.STUDY_INPUTS, scene_cfg(r["scene"]),
                                                        config["dem"],
                                                        {TRADEOFF_LOADING:
                                                         config["loadings"][TRADEOFF_LOADING]})
                         for r in TRADEOFF_ROWS},
        base=TRADEOFF_CFG["base"],
        loading=TRADEOFF_LOADING,
        # the code it runs, by content (the rerun policy of common.smk)
        code=code_digest("workflow/scripts/tradeoff_table.py", source_file(_tradeoff)),
    threads: 1
    resources:
        # one ensemble table at a time (~130 k grains, ~400 k contact rows) plus the theory files
        mem_mb=lambda w: 800 + max(scene_cfg(r["scene"])["n_grains"]
                                   * len(scene_seeds(r["scene"])) for r in TRADEOFF_ROWS or [{"scene": config["scene"]}]) // 200,
        runtime=10,
    script:
        "../scripts/tradeoff_table.py"


rule tradeoff_figure:
    """The figure of the speed-accuracy study (error against time)."""
    input:
        csv=paths.RESULTS["tradeoff_csv"],
    output:
        pdf=paths.path("tradeoff_figure", ext="pdf"),
        png=paths.path("tradeoff_figure", ext="png"),
        data=paths.path("tradeoff_figure", ext="csv"),
    log:
        paths.STUDY_LOG.format(rule="tradeoff_figure"),
    benchmark:
        paths.STUDY_BENCHMARK.format(rule="tradeoff_figure")
    params:
        base=TRADEOFF_CFG["base"],
        base_scene=lambda w: scene_cfg(TRADEOFF_CFG["base"]),
        code=code_digest("workflow/scripts/tradeoff_figure.py",
                         source_file(edwards.studies.tradeoff_figure), *package_files("figures")),
    threads: 1
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/tradeoff_figure.py"


# the study is its own target (not part of `rule all`): snakemake --cores 2 tradeoff
rule tradeoff:
    """The speed-accuracy study (not part of `all`): its table and figure."""
    input:
        rules.tradeoff_table.output,
        rules.tradeoff_figure.output,


localrules:
    tradeoff,
