"""Rule `report`: DEM fits + theory files + ensemble tables + packings + benchmarks ->
report.md, its HTML page summary.html, fit_parameters.json (edwards.report.parameters,
edwards.report.claims, edwards.report.html)."""

from collections import defaultdict

from edwards.base import atomic
from edwards.formats import h5io
from edwards.pipeline import lineage
from edwards.report import parameters, byz, fne as fne_report, html as report_html
from edwards.pipeline.scene import stress_ratio
from edwards.base.provenance import git_commit, versions
from edwards.formats.fits_json import read_dem_fits
from edwards.studies.sensitivity import read_recommendation
from edwards.formats.tables import read_tables
from edwards.transport import TheoryFormatError, read_theory
from edwards.transport.mixture_io import is_mixture_file, read_mixture
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "report") as log:  # noqa: F821
    p = snakemake.params
    scene = snakemake.wildcards.scene
    lineage.check_inputs({"fits": snakemake.input.fits, "ensemble": snakemake.input.ensemble,
                          "theory": list(snakemake.input.theory),
                          "packings": list(snakemake.input.packings)}, p.expect)
    dem_fits = read_dem_fits(snakemake.input.fits)
    theories, mixtures, commits = defaultdict(dict), defaultdict(dict), {}
    for path in snakemake.input.theory:
        if is_mixture_file(path):
            r = read_mixture(path)
            mixtures[r.loading][r.mode] = r
        else:
            r = read_theory(path)
            theories[r.loading][r.mode] = r
        with h5io.open_file(path, TheoryFormatError, "theory") as h5:   # digest checked
            commits[f"{r.loading}/{r.mode}"] = str(h5.attrs.get("git_commit", "unknown"))
    grains, contacts = read_tables(snakemake.input.ensemble)
    cfg = p.report
    fig_th = theories.get(p.figure_loading, {})
    stress = parameters.packing_stress(snakemake.input.packings)
    aniso = parameters.anisotropic([r.ratio_target for r in fig_th.values()],
                                   stress_ratio(p.scene), [s["stress_ratio"] for s in stress])
    inputs = parameters.table_inputs(grains, contacts, fig_th, stress, anisotropic=aniso,
                                     n_bootstrap=cfg["n_bootstrap"], seed=cfg["seed"])
    fp = parameters.fit_parameters(
        dem_fits, dict(theories), scene=scene, scene_parameters=p.scene, loadings=p.loadings,
        figure_loading=p.figure_loading, shapes=inputs["shapes"],
        sensitivity=read_recommendation(p.sensitivity_md),
        packings=parameters.read_packing_attrs(snakemake.input.packings),
        timings=parameters.read_benchmarks(snakemake.input.benchmarks, root="."),
        versions=versions(), git_commit=git_commit(), theory_commits=commits,
        anisotropy_inputs=inputs["anisotropy_inputs"], verdicts=inputs["verdicts"])
    by_z = byz.section(grains, contacts, dem_fits,
                       mixtures.get(p.figure_loading, {}))
    fp["theory_by_z"] = parameters._clean(by_z) if by_z else None
    fne_sec = fne_report.section(fne_report.read_summary(snakemake.input.fne, p.expect),
                                 fp["theory_by_z"], dem_fits.pf_features.get("p0"))
    fp["fne"] = parameters._clean(fne_sec) if fne_sec else None
    parameters.write_json(fp, snakemake.output.json)
    md = (parameters.render_markdown(fp) + "\n" + "\n".join(byz.render(fp["theory_by_z"] or {}))
          + "\n" + "\n".join(fne_report.render(fp["fne"] or {})))
    atomic.write_text(snakemake.output.md, md)
    atomic.write_text(snakemake.output.html,
                      report_html.markdown_page(md, f"Fit parameters: scene {scene}"))
    if by_z:
        log.info("theory by coordination number: %s", by_z["answer"])
    if fne_sec:
        log.info("which part of Edwards' construction fails: %s", fne_sec["answer"])
    for pk in fp["dem"]["packings"]:
        for w in pk["crystal_warnings"]:
            log.warning("packing seed %s looks crystallised: %s", pk["seed"], w)
    for c in fp["claims"]:
        if c["counts"] and c["verdict"] == "disagrees":
            log.warning("%s (%s, %s): %s", c["claim"], c["source"], c["quantity"],
                        c["verdict_text"])
    log.info("report: %s", fp["summary"])
