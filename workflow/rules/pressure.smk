# The answer across pressure (target `pressure`, not part of `all`; config `pressure:`, see
# edwards.studies.pressure and docs/pressure.md). The generated scenes (pressure_p1e-03, ...)
# are added to config["scenes"] in common.smk, at parse time, validated like hand-written ones
# (a scene whose FNE would not fit fne.max_memory_gb is refused there); their packs, tables,
# fits, theory and fne jobs are the existing rules', reached through pressure_table's inputs
# (_pressure_study, _pressure_inputs in common.smk).
#
#   snakemake --cores 2 pressure      # results/pressure/{pressure.csv,.md,.json,
#                                     #   fig_pressure.pdf,.png,.csv}

import edwards.studies.pressure_figure
from edwards.base.provenance import source_file


rule pressure_table:
    """The study across pressure: per pressure and Z the DEM, the FNE, z, the theory by Z and the paper; the fit <Z> - 4 = A p^a; the p -> 0 limits (results/pressure/pressure.csv, .md, .json)."""
    input:
        unpack(_pressure_inputs),
    output:
        csv=paths.RESULTS["pressure_csv"],
        md=paths.RESULTS["pressure_md"],
        json=paths.RESULTS["pressure_json"],
    log:
        paths.PRESSURE_LOG.format(rule="pressure_table"),
    benchmark:
        paths.PRESSURE_BENCHMARK.format(rule="pressure_table")
    params:
        rows=lambda w: _pressure_study(),
        # what each row's fits and ensemble must record (edwards.pipeline.lineage.check_study)
        expect=lambda w: {r["scene"]: _lineage.expectation(
            ("fits", "ensemble", "mixtures", "packings"), scene_cfg(r["scene"]), config["dem"],
            {PRESSURE_CFG["loading"]: config["loadings"][PRESSURE_CFG["loading"]]})
            for r in PRESSURE_ROWS},
        n_bootstrap=PRESSURE_CFG["n_bootstrap"],
        seed=PRESSURE_CFG["seed"],
        # the scene whose report takes the fitted <Z> - 4 = A p^a as its reference
        base=PRESSURE_CFG["base"],
        # the code it runs, by content (the rerun policy of common.smk)
        code=code_digest("workflow/scripts/pressure_table.py", source_file(_pressure)),
    threads: 1
    resources:
        # one ensemble table at a time plus the theory files
        mem_mb=lambda w: 800 + max([scene_cfg(r["scene"])["n_grains"]
                                    * len(scene_seeds(r["scene"])) for r in PRESSURE_ROWS]
                                   or [0]) // 200,
        runtime=10,
    script:
        "../scripts/pressure_table.py"


rule pressure_figure:
    """sd(s) and beta per Z against <Z> - 4 (DEM with intervals, FNE, full_by_z, dem_p_by_z, 1/Z and 2Z - 4) and <Z> - 4 against p with the fitted power law (results/pressure/fig_pressure.*)."""
    input:
        json=paths.RESULTS["pressure_json"],
    output:
        pdf=paths.path("pressure_figure", ext="pdf"),
        png=paths.path("pressure_figure", ext="png"),
        data=paths.path("pressure_figure", ext="csv"),
    log:
        paths.PRESSURE_LOG.format(rule="pressure_figure"),
    benchmark:
        paths.PRESSURE_BENCHMARK.format(rule="pressure_figure")
    params:
        code=code_digest("workflow/scripts/pressure_figure.py",
                         source_file(edwards.studies.pressure_figure), *package_files("figures")),
    threads: 1
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/pressure_figure.py"


# the study is its own target (not part of `rule all`): snakemake --cores 2 pressure
rule pressure:
    """The study across pressure (not part of `all`): its table and figure."""
    input:
        rules.pressure_table.output,
        rules.pressure_figure.output,


localrules:
    pressure,
