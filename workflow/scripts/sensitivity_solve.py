"""Rule `sensitivity_solve`: one (fabric, closure) of the sensitivity grid -> a theory file.

Selects the fabric (edwards.studies.sensitivity.select_fabric), solves the transport equation with
the scene's theory settings, adds the standard deviation of s and, for a fabric that uses all its
quadruples, a fabric bootstrap; everything about the fabric goes into the file's parameters
(key ``sensitivity``).
"""

import time

from edwards.base.isotropy import is_anisotropic
from edwards.pipeline import lineage
from edwards.studies import sensitivity
from edwards import transport
from edwards.transport import angles
from edwards.pipeline.joblog import job_log
from edwards.formats.tables import read_tables


def main(smk, log):
    p, w = smk.params, smk.wildcards
    th, spec = dict(p.theory), dict(p.fabric)
    t0 = time.time()
    if spec["source"] == "packings":  # tables made from this config's packings
        lineage.check_inputs({"ensemble": smk.input["ensemble"]}, dict(p.expect))
    tables = read_tables(smk.input["ensemble"]) if spec["source"] == "packings" else None
    theta, info = sensitivity.select_fabric(
        spec,
        th["n_fabrics"],
        transport.stream_rng(th["seed"], "fabric"),
        tables,
        min_fabrics=p.min_fabrics,
    )
    log.info(
        "scene %s fabric %s closure %s: %s; median min separation %.2f deg%s",
        w.scene,
        w.fabric,
        w.closure,
        info["source"],
        info["median_min_separation_deg"],
        " (SMALL SAMPLE)" if info["small_sample"] else "",
    )
    kw = dict(
        ratio=float(p.ratio),
        mode=w.closure,
        n_loads=int(th["n_loads"]),
        seed=int(th["seed"]),
        max_iterations=int(th["max_iterations"]),
        tolerance_l1=float(th["tolerance_l1"]),
        tolerance_params=float(th["tolerance_params"]),
    )
    # the force table's angle columns decided as the theory rule decides them (the same data)
    _, kw["grids"] = angles.force_table_grids(tables, is_anisotropic(float(p.ratio)), log.info)
    res = transport.solve(
        theta, loading=p.loading, fabric_source=info["source"], keep_states=True, log=log.info, **kw
    )
    info["s_sd"] = float(res.sigma.get("sd", sensitivity.state_sd(res.weights, res.s)))
    if info["n_used"] < th["n_fabrics"] and p.n_bootstrap >= 2:
        info["bootstrap"] = sensitivity.bootstrap_fabric(
            theta, p.n_bootstrap, sensitivity.bootstrap_rng(th["seed"]), kw
        )
        log.info("fabric bootstrap (%d replicates): %s", p.n_bootstrap, info["bootstrap"])
    if not res.converged:
        log.warning("NOT CONVERGED after %d iterations", res.iterations)
    transport.write_theory(
        res,
        smk.output[0],
        extra_params={
            "scene": w.scene,
            "theory": th,
            "loading": {"name": p.loading, "ratio": p.ratio},
            "sensitivity": info,
        },
    )
    log.info(
        "converged=%s iterations=%d sigma=%s sd=%.4f beta=%s (%.1f s)",
        res.converged,
        res.iterations,
        res.sigma,
        info["s_sd"],
        res.beta,
        time.time() - t0,
    )


with job_log(snakemake.log[0], "sensitivity_solve") as log:  # noqa: F821
    main(snakemake, log)  # noqa: F821  (injected by Snakemake's `script:` directive)
