"""Rule `report`: DEM fits + theory files + packings + benchmarks -> report.md, fit_parameters.json."""

import glob
import logging

import h5py

from edwards import atomic, report
from edwards.provenance import git_commit, versions
from edwards.results_io import read_dem_fits
from edwards.transport import read_theory

logging.basicConfig(filename=snakemake.log[0], level=logging.WARNING, filemode="w",
                    format="%(asctime)s %(levelname)s %(name)s %(message)s")
log = logging.getLogger("report")
log.setLevel(logging.INFO)

try:
    p = snakemake.params
    scene = snakemake.wildcards.scene
    dem_fits = read_dem_fits(snakemake.input.fits)
    theories, commits = {}, {}
    for path in snakemake.input.theory:
        r = read_theory(path)
        theories[r.loading] = r
        with h5py.File(path, "r") as h5:
            commits[r.loading] = str(h5.attrs.get("git_commit", "unknown"))
    # declared inputs (the upstream rules) plus whatever other benchmark files of the scene
    # exist now (the figure rules, if they already ran)
    bench = set(snakemake.input.benchmarks) | set(glob.glob(f"benchmarks/{scene}/*/*.tsv"))
    fp = report.fit_parameters(
        dem_fits, theories, scene=scene, scene_parameters=p.scene, loadings=p.loadings,
        figure_loading=p.figure_loading,
        packings=report.read_packing_attrs(snakemake.input.packings),
        timings=report.read_benchmarks(sorted(bench), root="."),
        versions=versions(), git_commit=git_commit(), theory_commits=commits)
    report.write_json(fp, snakemake.output.json)
    atomic.write_text(snakemake.output.md, report.render_markdown(fp))
    for c in fp["claims"]:
        if c["agrees"] is False:
            log.warning("%s (%s): %s", c["claim"], c["source"], c["verdict"])
    log.info("report: %d claims, %d disagree", len(fp["claims"]),
             sum(c["agrees"] is False for c in fp["claims"]))
except Exception:
    log.exception("report failed")
    raise
