"""Rule `theory`: solve the transport equation for one scene, loading and mode (thin wrapper).

Reads the fabric (ensemble.h5 through the checked tables reader, or a synthetic fabric) and
the target ratio (the config's number, or for ``ratio: from_tables`` the DEM's measured
<w_x>/<w_y> from the same tables), calls
:func:`edwards.transport.solve`, writes ``results/<scene>/theory/<loading>_<mode>.h5``
atomically and logs the convergence history. Settings come from the validated scene config.
"""

import dataclasses
import time

import numpy as np

from edwards.base.isotropy import is_anisotropic
from edwards.pipeline import lineage
from edwards import transport
from edwards.pipeline.joblog import job_log
from edwards.pipeline.progress import with_elapsed
from edwards.formats.tables import read_tables
from edwards.transport import angles, mixture, modes, refinement


def fabric(th, ensemble, log):
    """(theta (F, 4), description) of the scene's fabric."""
    rng = transport.stream_rng(int(th["seed"]), "fabric")
    if th["fabric"] == "synthetic":
        theta = transport.synthetic_fabric(
            int(th["n_fabrics"]), float(th["min_separation_deg"]), rng
        )
        return theta, f"synthetic, min separation {float(th['min_separation_deg']):g} deg"
    theta_all = transport.read_fabric(ensemble)
    if theta_all.shape[0] < transport.MIN_FABRICS:
        raise ValueError(
            f"{ensemble}: {theta_all.shape[0]} non-rattler grain(s) with z == 4, "
            f"need >= {transport.MIN_FABRICS} for the theory"
        )
    n = min(int(th["n_fabrics"]), theta_all.shape[0])
    # a seeded subsample (without replacement) when the packings hold more than n_fabrics
    idx = np.sort(rng.choice(theta_all.shape[0], size=n, replace=False))
    return theta_all[idx], (
        f"packings: {ensemble}, {n} of {theta_all.shape[0]} Z = 4 non-rattler fabrics"
    )


def target_ratio(loading, spec, ensemble, log):
    """(ratio, loading source dict) of a loading: its number, or (``ratio: from_tables``) the
    DEM's <w_x>/<w_y> measured on the scene's tables."""
    if spec["ratio"] != transport.FROM_TABLES:
        return float(spec["ratio"]), {"ratio_source": "config"}
    if ensemble is None:
        raise ValueError(
            f"loading {loading!r}: ratio {transport.FROM_TABLES!r} needs the "
            f"scene's ensemble tables as input"
        )
    dem = transport.read_dem_load_ratio(ensemble)
    log.info(
        "loading %s: ratio from tables %s: <w_x>/<w_y> = %.6g over %d interior "
        "non-rattler grains (Z = 4: %.6g over %d)",
        loading,
        ensemble,
        dem["ratio"],
        dem["n"],
        dem["ratio_z4"],
        dem["n_z4"],
    )
    return dem["ratio"], {
        "ratio_source": "tables",
        "ratio_dem": dem["ratio"],
        "ratio_dem_z4": dem["ratio_z4"],
        "n_dem_grains": dem["n"],
        "n_dem_grains_z4": dem["n_z4"],
    }


def solve_mixture_mode(smk, scene, loading, mode, th, ratio, log, t0):
    """A mixture mode: every coordination number of the tables in the DEM's proportions."""
    if is_anisotropic(ratio):
        raise ValueError(
            f"mode {mode!r} solves isotropic loadings only; loading {loading!r} has ratio {ratio:g}"
        )
    ensemble = smk.input.get("ensemble")
    grains, contacts = read_tables(ensemble)
    inp = mixture.inputs_from_tables(
        grains, contacts, th["populations"], int(th["n_fabrics"]), int(th["seed"]), source=ensemble
    )
    log.info("scene %s loading %s mode %s; %s", scene, loading, mode, inp.description)
    test, grids = angles.force_table_grids((grains, contacts), is_anisotropic(ratio), log.info)
    kw = dict(
        closure=modes.get(mode).closure,
        n_loads=int(th["n_loads"]),
        seed=int(th["seed"]),
        max_iterations=int(th["max_iterations"]),
        tolerance_l1=float(th["tolerance_l1"]),
        tolerance_params=float(th["tolerance_params"]),
        dem_p=(inp.dem_forces, inp.dem_angles),
        n_available=inp.n_available,
        min_population=int(th["min_population"]),
        grids=grids,
    )
    # one sample set for the solve and the refinements that keep the sampling settings
    samples = mixture.make_populations(
        inp.fabrics,
        inp.fractions,
        n_loads=kw["n_loads"],
        seed=kw["seed"],
        grids=grids,
        n_available=inp.n_available,
    )
    res = mixture.solve_mixture(
        inp.fabrics,
        inp.fractions,
        **kw,
        samples=samples,
        excluded=inp.excluded,
        **refinement.BASE_MC,
        n_bootstrap=int(th["n_bootstrap_fabrics"]),
        loading=loading,
        mode=mode,
        fabric_source=inp.description,
        log=with_elapsed(
            log.info,
            max_iterations=int(th["max_iterations"]),
            tolerance_l1=float(th["tolerance_l1"]),
        ),
    )
    check = None
    if modes.get(mode).closure not in mixture.DIAGNOSTIC_CLOSURES:
        # the refinement check of the numerical choices, for every population
        check = refinement.check_mixture(
            inp.fabrics, inp.fractions, base=res, samples=samples, **kw
        )
        log.info("refinement check: %s", refinement.summary(check))
    res = dataclasses.replace(res, angle_test=test, refinement=check)
    if not res.converged:
        log.warning(
            "theory NOT CONVERGED for %s/%s/%s after %d iterations",
            scene,
            loading,
            mode,
            res.iterations,
        )
    transport.write_theory(
        res,
        smk.output[0],
        made_from=dict(smk.params.tables),
        extra_params={"scene": scene, "theory": th, "loading": {"name": loading, "ratio": ratio}},
    )
    log.info(
        "converged=%s iterations=%d lambda=%.6g identity %.5f vs %.5f; convergence %s; %s (%.1f s)",
        res.converged,
        res.iterations,
        res.lambda_,
        res.identity_lhs,
        res.identity_rhs,
        res.convergence,
        "; ".join(
            f"Z={z}: sigma_mle={p.sigma['mle']:.4f} beta_lsq_log={p.beta['lsq_log']:.3f}"
            for z, p in res.populations.items()
        ),
        time.time() - t0,
    )


def main(smk, log):
    scene, loading, mode = smk.wildcards.scene, smk.wildcards.loading, smk.wildcards.mode
    th = dict(smk.params.theory)
    if loading not in smk.params.scene_loadings:
        raise ValueError(
            f"loading {loading!r} is not listed for scene {scene!r} "
            f"(listed: {list(smk.params.scene_loadings)})"
        )
    if mode not in th["modes"]:
        raise ValueError(
            f"mode {mode!r} is not listed for scene {scene!r} (theory.modes: {list(th['modes'])})"
        )
    t0 = time.time()
    if smk.input.get("ensemble"):  # tables made from this config's packings
        lineage.check_tables(smk.input.get("ensemble"), dict(smk.params.tables))
    ratio, ratio_source = target_ratio(loading, smk.params.loading, smk.input.get("ensemble"), log)
    if modes.by_z(mode):
        return solve_mixture_mode(smk, scene, loading, mode, th, ratio, log, t0)
    theta, source = fabric(th, smk.input.get("ensemble"), log)
    log.info("scene %s loading %s ratio %g mode %s; fabric %s", scene, loading, ratio, mode, source)
    ensemble = smk.input.get("ensemble")
    test, grids = angles.force_table_grids(
        read_tables(ensemble) if ensemble else None, is_anisotropic(ratio), log.info
    )
    # one sample set for the solve and every refinement that keeps the sampling settings
    samples = transport.make_samples(
        theta, n_loads=int(th["n_loads"]), seed=int(th["seed"]), grids=grids, log=log.info
    )
    try:
        res = transport.solve(
            theta,
            ratio,
            mode=mode,
            n_loads=int(th["n_loads"]),
            seed=int(th["seed"]),
            max_iterations=int(th["max_iterations"]),
            samples=samples,
            grids=grids,
            tolerance_l1=float(th["tolerance_l1"]),
            tolerance_params=float(th["tolerance_params"]),
            loading=loading,
            fabric_source=source,
            **refinement.BASE_MC,
            log=with_elapsed(
                log.info,
                max_iterations=int(th["max_iterations"]),
                tolerance_l1=float(th["tolerance_l1"]),
            ),
        )
    except ValueError as exc:
        if ratio_source["ratio_source"] == "config":
            raise
        raise ValueError(
            f"loading {loading!r} (ratio from the tables "
            f"{smk.input.get('ensemble')}: {ratio:.6g}): {exc}"
        ) from exc
    # the refinement check of the numerical choices (bins, tail blend, loads; recorded in the
    # file and the report): four more solves from the same fabric
    check = refinement.check(
        theta,
        ratio,
        base=res,
        samples=samples,
        mode=mode,
        n_loads=int(th["n_loads"]),
        grids=grids,
        seed=int(th["seed"]),
        max_iterations=int(th["max_iterations"]),
        tolerance_l1=float(th["tolerance_l1"]),
        tolerance_params=float(th["tolerance_params"]),
    )
    log.info("refinement check of sigma, beta: %s", refinement.summary(check))
    res = dataclasses.replace(res, loading_source=ratio_source, refinement=check, angle_test=test)
    if not res.converged:
        log.warning(
            "theory NOT CONVERGED for %s/%s/%s after %d iterations",
            scene,
            loading,
            mode,
            res.iterations,
        )
    not_fitted = {k: v for k, v in res.fit_status.items() if v != "fitted"}
    if not_fitted:
        log.warning("fits not fitted: %s", not_fitted)
    transport.write_theory(
        res,
        smk.output[0],
        made_from=(dict(smk.params.tables) if smk.input.get("ensemble") else None),
        extra_params={
            "scene": scene,
            "theory": th,
            "loading": {
                "name": loading,
                "ratio": ratio,
                **({} if ratio_source["ratio_source"] == "config" else ratio_source),
            },
        },
    )
    log.info(
        "converged=%s iterations=%d sigma=%s beta=%s lambda=(%.6g, %.6g) ratio=%.6g; "
        "convergence %s (%.1f s)",
        res.converged,
        res.iterations,
        res.sigma,
        res.beta,
        res.lambda_x,
        res.lambda_y,
        res.ratio_achieved,
        res.convergence,
        time.time() - t0,
    )


with job_log(snakemake.log[0], "theory") as _log:  # noqa: F821  (injected by Snakemake)
    main(snakemake, _log)  # noqa: F821
