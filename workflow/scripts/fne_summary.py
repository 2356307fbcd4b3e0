"""Rule `fne_summary`: the packings' FNE files -> the scene's per-Z numbers
(edwards.fne.ensemble)."""

import json

from edwards.base.atomic import write_json
from edwards.fne.ensemble import summarise
from edwards.fne.io import read_fne, summary_provenance
from edwards.pipeline.joblog import job_log
from edwards.pipeline.lineage import check_parameters

with job_log(snakemake.log[0], "fne_summary") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    expect = dict(smk.params.expect)
    runs = []
    for path in smk.input:
        run = read_fne(path)
        check_parameters(path, json.loads(run.attrs["made_from"]), expect["made_from"])
        runs.append(run)
    out = summarise(runs, smk.params.seeds)
    out["made_from"] = expect["made_from"]
    out["provenance"] = summary_provenance(list(smk.input), code=smk.params.code)
    write_json(smk.output[0], out)
    log.info(
        "%d packings, %d members; %s",
        len(runs),
        out["n_members"],
        {k: round(v["mean"], 4) for k, v in out["numbers"].items() if k.startswith("beta_lsq")},
    )
