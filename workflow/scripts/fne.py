"""Rule `fne`: one packing -> its force network ensemble file (edwards.fne; thin wrapper)."""

from pathlib import Path

from edwards.fne.chains import FNESettings, sample_packing
from edwards.fne.io import write_fne
from edwards.pipeline.joblog import job_log
from edwards.pipeline.lineage import read_checked_packing, tables_made_from

with job_log(snakemake.log[0], "fne") as log:  # noqa: F821
    smk = snakemake  # noqa: F821
    src, seed = smk.input[0], int(smk.wildcards.seed)
    cfg, width = dict(smk.params.fne), float(smk.params.boundary_width)
    settings = FNESettings(
        n_chains=int(cfg["n_chains"]),
        n_sweeps=int(cfg["n_sweeps"]),
        burn_in=float(cfg["burn_in"]),
        thin=int(cfg["thin"]),
        seed=int(cfg["seed"]) + seed,
        radial_every=int(cfg.get("radial_every", 0)),
        reround_sweeps=int(cfg.get("reround_sweeps", 0)),
        move=str(cfg.get("move", "hit_and_run")),
        billiard_length=float(cfg.get("billiard_length", 160.0)),
        billiard_cap=int(cfg.get("billiard_cap", 2000)),
        billiard_cache=int(cfg.get("billiard_cache", 1024)),
    )
    expected = dict(smk.params.packing)
    packing, made = read_checked_packing(src, seed, expected)  # this config's, this seed's
    run = sample_packing(
        packing,
        width,
        settings,
        source=src,
        log=log.info,
        max_memory_bytes=float(cfg["max_memory_gb"]) * 2**30,
    )
    write_fne(
        run,
        smk.output[0],
        seed=seed,
        source=Path(src).as_posix(),
        params={"scene": smk.wildcards.scene, "seed": seed, "fne": cfg, "boundary_width": width},
        made_from=tables_made_from({k: made[k] for k in expected}, width),
    )
    d = run.diagnostics
    log.info(
        "k = %d; CPU s %s; max R-hat %.3f, min ESS %.1f over the traced scalars",
        run.network["k"],
        {k: round(v, 2) for k, v in run.timings.items()},
        max((v["rhat"] for v in d.values()), default=1.0),
        min((v["ess"] for v in d.values()), default=float("inf")),
    )
