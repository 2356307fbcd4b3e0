# Speed against accuracy (target `tradeoff`): one knob at a time varied from the base scene
# (config `tradeoff:`, see edwards.tradeoff). The generated scenes are added to
# config["scenes"] here, at parse time, validated like hand-written ones, so that one DAG
# builds them all; settings that change only seeds or only the theory reuse the base's
# packings / tables (keys `packings_from` / `tables_from`, resolved by `reuse_scene`).
#
#   snakemake --cores 2 tradeoff      # results/tradeoff/{tradeoff.csv,.md,recommendation.md,
#                                     #   tradeoff_error_vs_time.pdf,.png,.csv}

import edwards.figures
import edwards.tradeoff_figure
from edwards.provenance import source_file

rule tradeoff_table:
    input:
        unpack(_tradeoff_inputs),
        code=source_file(_tradeoff),
    output:
        csv="results/tradeoff/tradeoff.csv",
        md="results/tradeoff/tradeoff.md",
        recommendation="results/tradeoff/recommendation.md",
    log:
        "logs/tradeoff/tradeoff_table.log",
    benchmark:
        "benchmarks/tradeoff/tradeoff_table.tsv"
    params:
        rows=lambda w: _tradeoff_study(),
        base=TRADEOFF_CFG["base"],
        loading=TRADEOFF_LOADING,
    threads: 1
    resources:
        # one ensemble table at a time (~130 k grains, ~400 k contact rows) plus the theory files
        mem_mb=lambda w: 800 + max(scene_cfg(r["scene"])["n_grains"]
                                   * len(scene_seeds(r["scene"])) for r in TRADEOFF_ROWS or [{"scene": config["scene"]}]) // 200,
        runtime=10,
    script:
        "../scripts/tradeoff_table.py"


rule tradeoff_figure:
    input:
        csv="results/tradeoff/tradeoff.csv",
        code=[source_file(edwards.tradeoff_figure), source_file(edwards.figures)],
    output:
        pdf="results/tradeoff/tradeoff_error_vs_time.pdf",
        png="results/tradeoff/tradeoff_error_vs_time.png",
        data="results/tradeoff/tradeoff_error_vs_time.csv",
    log:
        "logs/tradeoff/tradeoff_figure.log",
    benchmark:
        "benchmarks/tradeoff/tradeoff_figure.tsv"
    params:
        base=TRADEOFF_CFG["base"],
        base_scene=lambda w: scene_cfg(TRADEOFF_CFG["base"]),
    threads: 1
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/tradeoff_figure.py"


# the study is its own target (not part of `rule all`): snakemake --cores 2 tradeoff
rule tradeoff:
    input:
        rules.tradeoff_table.output,
        rules.tradeoff_figure.output,


localrules:
    tradeoff,
