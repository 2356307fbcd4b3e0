# Metzger & Donahue (PRL 2005), "Elegance of disordered granular packings": the whole study.
#
#   snakemake --cores 2                      # the paper scene: every figure and the report
#   snakemake --cores 2 --config scene=smoke # a quick look (2 small packings: not evidence)
#   snakemake --cores 2 fig4 --config scene=smoke   # one figure by its number
#
# Stages, one rules file each: pack (DEM) -> tables (boundary layer, loads, merge)
# -> theory (transport equation per loading) -> figures and report.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/pack.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/fne.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/tradeoff.smk"
include: "workflow/rules/pressure.smk"
include: "workflow/rules/sensitivity.smk"


# `all` only collects targets: never submit it to a cluster
localrules:
    all,


rule all:
    """Every output of the scene of --config (default `paper`): packings, tables, fits, theory, figures 1-5, report."""
    input:
        all_targets(SCENE),
    default_target: True
