"""Rule `report`: DEM fits + theory files + ensemble tables + packings + benchmarks ->
report.md, its HTML page summary.html, fit_parameters.json. Reads the inputs, builds the
report's model (edwards.report.build.build) and writes it (edwards.report.build.write)."""

from collections import defaultdict

from edwards.base.provenance import git_commit, versions
from edwards.formats import h5io
from edwards.formats.fits_json import read_dem_fits
from edwards.formats.tables import read_tables
from edwards.pipeline import lineage
from edwards.pipeline.joblog import job_log
from edwards.report import build as report_build
from edwards.report import fne as fne_report
from edwards.report import sections
from edwards.report.verdicts import DISAGREES
from edwards.studies.sensitivity import read_recommendation
from edwards.transport import TheoryFormatError, modes, read_theory


def read_theories(paths):
    """{loading: {mode: result}} of the Z = 4 theory files and of the files by Z (the
    registry's predicate, edwards.transport.modes.by_z), and {"<loading>/<mode>": git commit}
    (each file's digest checked)."""
    theories, mixtures, commits = defaultdict(dict), defaultdict(dict), {}
    for path in paths:
        r = read_theory(path)
        (mixtures if modes.by_z(r.mode) else theories)[r.loading][r.mode] = r
        with h5io.open_file(path, TheoryFormatError, "theory") as h5:
            commits[f"{r.loading}/{r.mode}"] = str(h5.attrs.get("git_commit", "unknown"))
    return dict(theories), dict(mixtures), commits


with job_log(snakemake.log[0], "report") as log:  # noqa: F821
    p, inp = snakemake.params, snakemake.input  # noqa: F821
    lineage.check_inputs(
        {
            "fits": inp.fits,
            "ensemble": inp.ensemble,
            "theory": list(inp.theory),
            "packings": list(inp.packings),
        },
        p.expect,
    )
    theories, mixtures, commits = read_theories(inp.theory)
    grains, contacts = read_tables(inp.ensemble)
    report = report_build.build(
        report_build.ReportInputs(
            scene=snakemake.wildcards.scene,
            scene_parameters=p.scene,  # noqa: F821
            loadings=p.loadings,
            figure_loading=p.figure_loading,
            dem_fits=read_dem_fits(inp.fits),
            theories=theories,
            mixtures=mixtures,
            grains=grains,
            contacts=contacts,
            stress=sections.packing_stress(inp.packings),
            packings=sections.read_packing_attrs(inp.packings),
            n_bootstrap=p.report["n_bootstrap"],
            seed=p.report["seed"],
            theory_commits=commits,
            sensitivity=read_recommendation(p.sensitivity_md),
            timings=sections.read_benchmarks(inp.benchmarks, root="."),
            versions=versions(),
            git_commit=git_commit(),
            fne_summary=fne_report.read_summary(inp.fne, p.expect),
            pressure_study=sections.read_pressure_study(p.pressure_json, snakemake.wildcards.scene),
        )
    )  # noqa: F821
    report_build.write(
        report,
        snakemake.output.json,
        snakemake.output.md,  # noqa: F821
        snakemake.output.html,
    )
    if report.theory_by_z:
        log.info("theory by coordination number: %s", report.theory_by_z.answer)
    if report.fne:
        log.info("which part of Edwards' construction fails: %s", report.fne.answer)
    for pk in report.dem.packings:
        for w in pk["crystal_warnings"]:
            log.warning("packing seed %s looks crystallised: %s", pk["seed"], w)
    for c in report.claims:
        if c.counts and c.verdict.code == DISAGREES:
            log.warning("%s (%s, %s): %s", c.claim, c.source, c.quantity, c.verdict.text)
    log.info("report: %s", report.summary)
