# Fabric and closure sensitivity of the theory (target `sensitivity`; config `sensitivity:`,
# see edwards.studies.sensitivity): one job per (fabric, closure) solve, then a table and fig. 6.
#
#   snakemake --cores 2 sensitivity   # results/<scene>/sensitivity/{sensitivity.csv,.md,
#                                     #   fig6_sensitivity.pdf,.png,.csv}

import edwards.studies.sensitivity as _sensitivity
from edwards.base.provenance import package_files

SENS_CFG = config["sensitivity"]
try:
    # closures: the registry's Z = 4 predictions (edwards.transport.modes)
    SENS_FABRICS, SENS_CLOSURES = _sensitivity.grid(SENS_CFG)
    _sensitivity.check_loading(SENS_CFG, config["loadings"])
except ValueError as _e:
    raise ConfigError(str(_e)) from None
SENS_FABRIC = {f["name"]: f for f in SENS_FABRICS}


SENS_FITS = lambda scene: paths.path("dem_fits", scene=reuse_scene(scene, "tables"))  # noqa: E731


rule sensitivity_solve:
    """One theory solve of the sensitivity study: one fabric and one closure."""
    wildcard_constraints:
        fabric="|".join(SENS_FABRIC),
        closure="|".join(SENS_CLOSURES),
    input:
        unpack(lambda w: {"ensemble": ensemble_file(w.scene)}
               if SENS_FABRIC[w.fabric]["source"] == "packings" else {}),
    output:
        paths.RESULTS["sensitivity_solve"],
    log:
        paths.log("sensitivity_solve", "{fabric}/{closure}"),
    benchmark:
        paths.benchmark("sensitivity_solve", "{fabric}/{closure}")
    params:
        theory=lambda w: scene_cfg(w.scene)["theory"],
        fabric=lambda w: SENS_FABRIC[w.fabric],
        loading=SENS_CFG["loading"],
        ratio=config["loadings"][SENS_CFG["loading"]]["ratio"],
        min_fabrics=SENS_CFG["min_fabrics"],
        n_bootstrap=SENS_CFG["n_bootstrap"],
        # what its tables must record (edwards.pipeline.lineage), when it reads them
        expect=lambda w: _lineage.expectation(("tables",), scene_cfg(w.scene), config["dem"]),
        # the code it runs, by content (the rerun policy of common.smk), as the theory rule's
        code=code_digest("workflow/scripts/sensitivity_solve.py"),
    threads: 1
    resources:
        mem_mb=_theory_mem,
        # one theory solve, plus the bootstrap replicates of a fabric that uses all its grains
        runtime=lambda w: _theory_runtime(w) * (1 + SENS_CFG["n_bootstrap"] // 4
                                                 if SENS_FABRIC[w.fabric]["source"] == "packings"
                                                 else 1),
    script:
        "../scripts/sensitivity_solve.py"


rule sensitivity_table:
    """The sensitivity of the theory to fabric and closure: sensitivity.csv and .md."""
    input:
        solves=lambda w: _sensitivity.solve_files(w.scene, SENS_FABRIC, SENS_CLOSURES),
        ensemble=lambda w: ensemble_file(w.scene),
        fits=lambda w: SENS_FITS(w.scene),
    output:
        csv=paths.RESULTS["sensitivity_csv"],
        md=paths.RESULTS["sensitivity_md"],
    log:
        paths.log("sensitivity_table", "sensitivity_table"),
    benchmark:
        paths.benchmark("sensitivity_table", "sensitivity_table")
    params:
        min_fabrics=SENS_CFG["min_fabrics"],
        # what its tables and fits must record (edwards.pipeline.lineage)
        expect=lambda w: _lineage.expectation(("tables", "fits"), scene_cfg(w.scene),
                                           config["dem"]),
        code=code_digest("workflow/scripts/sensitivity_table.py", *_sensitivity.source_files()),
    threads: 1
    resources:
        # one ensemble table (~120 k grains, ~470 k contact rows) and the solve files
        mem_mb=lambda w: 800 + _n_rows(w.scene) // 200,
        runtime=10,
    script:
        "../scripts/sensitivity_table.py"


rule sensitivity_figure:
    """The figure of the sensitivity study (fig6_sensitivity)."""
    input:
        csv=paths.RESULTS["sensitivity_csv"],
        fits=lambda w: SENS_FITS(w.scene),
    output:
        pdf=paths.pattern(paths.RESULTS["sensitivity_figure"], ext="pdf"),
        png=paths.pattern(paths.RESULTS["sensitivity_figure"], ext="png"),
        csv=paths.pattern(paths.RESULTS["sensitivity_figure"], ext="csv"),
    log:
        paths.log("sensitivity_figure", "fig6_sensitivity"),
    benchmark:
        paths.benchmark("sensitivity_figure", "fig6_sensitivity")
    params:
        scene=lambda w: scene_cfg(w.scene),
        code=code_digest("workflow/scripts/sensitivity_figure.py", *_sensitivity.source_files(),
                         *package_files("figures")),
    threads: 1
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/sensitivity_figure.py"


# the study is its own target (not part of `rule all`): snakemake --cores 2 sensitivity
rule sensitivity:
    """The fabric and closure sensitivity study of the scene of --config (not part of `all`)."""
    input:
        paths.path("sensitivity_csv", scene=SCENE),
        paths.path("sensitivity_md", scene=SCENE),
        *(paths.path("sensitivity_figure", scene=SCENE, ext=e) for e in ("pdf", "png", "csv")),


localrules:
    sensitivity,
