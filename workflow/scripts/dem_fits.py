"""Rule `dem_fits`: ensemble tables -> dem_fits.json (edwards.stats.ensemble.dem_summary)."""

from pathlib import Path

from edwards.pipeline.lineage import check_tables
from edwards.base.provenance import git_commit, versions
from edwards.formats.fits_json import write_dem_fits
from edwards.stats.ensemble import dem_summary
from edwards.formats.tables import read_attrs, read_tables
from edwards.pipeline.joblog import job_log

with job_log(snakemake.log[0], "dem_fits") as log:  # noqa: F821
    src, out = snakemake.input[0], Path(snakemake.output[0])
    fit = dict(snakemake.params.fit)
    check_tables(src, dict(snakemake.params.tables))  # made from this config's packings
    grains, contacts = read_tables(src)
    summary = dem_summary(
        grains,
        contacts,
        n_bootstrap=int(fit.get("n_bootstrap", 1000)),
        seed=int(fit.get("seed", 0)),
        min_samples=int(fit.get("min_samples", 20)),
    )
    summary["scene"] = snakemake.wildcards.scene
    summary["source"] = Path(src).as_posix()
    summary["boundary_width"] = read_attrs(src)["boundary_width"]
    summary["provenance"] = {"versions": versions(), "git_commit": git_commit(), "parameters": fit}
    summary["made_from"] = dict(snakemake.params.tables)  # checked by figures and report
    write_dem_fits(out, summary)
    for q in ("sigma", "beta"):
        for k, e in summary[q].items():
            log.info(
                "%s[%s] = %s %s (%s; paper %s)",
                q,
                k,
                e["value"],
                e["ci95"],
                e["status"],
                e["paper"],
            )
            log.info(
                "  %s[%s] by estimator: %s",
                q,
                k,
                {n: (x["value"], x["ci95"], x["status"]) for n, x in e["estimators"].items()},
            )
    log.info(
        "P_f features: %s", {k: summary["pf_features"][k] for k in ("p0", "peak", "tail_slope")}
    )
