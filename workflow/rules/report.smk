# Stage 5: the fit-parameter report (see edwards.report.sections): the paper's claims beside this run's
# values, sample sizes, scene, protocol, versions and the wall time of every upstream rule.

from edwards.base.provenance import package_files
from edwards.pipeline.shown import brief, shown  # params as the HTML report shows them

# editing the report code (any module of src/edwards/report/: the claims, the verdicts, the
# by-Z section, the text) reruns the report only (by content, a param)
REPORT_CODE = code_digest("workflow/scripts/report.py", *package_files("report"))


rule report:
    """The paper's claims beside this run's values: report.md, summary.html, fit_parameters.json."""
    input:
        fits=paths.RESULTS["dem_fits"],
        ensemble=lambda w: ensemble_file(w.scene),
        theory=lambda w: theory_files(w.scene),
        packings=lambda w: packing_files(w.scene),
        # the force network ensemble's summary, when the scene lists the mode fne (fne.smk)
        fne=lambda w: [paths.path("fne_summary", scene=w.scene)] if fne_listed(w.scene) else [],
        # every upstream job, in the folder of the scene that runs it (reuse resolved); the
        # timing table reads exactly these files
        benchmarks=lambda w: scene_benchmarks(w.scene),
    output:
        md=paths.RESULTS["report_md"],
        # report.md as a page: the summary and the claims table shown inside snakemake --report
        html=report(
            paths.RESULTS["summary_html"],
            caption="../report/report_md.rst",
            category="Report",
            labels={"what": "summary and claims"},
        ),
        json=report(
            paths.RESULTS["fit_parameters"],
            caption="../report/fit_parameters.rst",
            category="Report",
            labels={"what": "fit parameters (JSON)"},
        ),
    log:
        paths.log("report", "report"),
    benchmark:
        paths.benchmark("report", "report")
    params:
        # the whole scene (report.md lists it under "Scene parameters")
        scene=lambda w: shown(report_scene(w.scene), f"the settings of scene {w.scene} "
                              f"(report.md, 'Scene parameters')"),
        loadings=lambda w: (lambda l: shown(l, brief(l)))(
            {k: config["loadings"][k] for k in scene_cfg(w.scene)["loadings"]}),
        report=lambda w: scene_cfg(w.scene)["report"],
        # quoted when the sensitivity study of the scene has run; not an input (the report
        # builds without it)
        sensitivity_md=lambda w: paths.path("sensitivity_md", scene=w.scene),
        # the pressure study's fit <Z> - 4 = A p^a, the reference of the <Z> = 4 row when the
        # study has run from this scene (target `pressure`); not an input either
        pressure_json=paths.path("pressure_json"),
        figure_loading=lambda w: SCENES[w.scene].figure_loading,
        # what the inputs must record (edwards.pipeline.lineage.check_inputs)
        expect=lambda w: shown(_lineage.scene_expectation(scene_cfg(w.scene), config["dem"],
                                                      config["loadings"]),
                               "what its inputs must record (edwards.pipeline.lineage)"),
        code=REPORT_CODE,
    threads: 1
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/report.py"


TARGET_HOOKS.append(
    lambda scene: [paths.path(k, scene=scene) for k in ("report_md", "summary_html",
                                                        "fit_parameters")]
)
