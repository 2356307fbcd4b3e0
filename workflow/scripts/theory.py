"""Rule `theory`: solve the transport equation for one scene and loading (thin wrapper).

Reads the fabric (ensemble.h5, or a synthetic fabric), calls :func:`edwards.transport.solve`,
writes ``results/<scene>/theory/<loading>.h5`` atomically and logs the convergence history.
"""

import logging
import time

import numpy as np

from edwards import transport

DEFAULTS = dict(mode="full", fabric="packings", min_separation_deg=60.0, n_fabrics=20000,
                n_loads=64, seed=0, max_iterations=200, tolerance_l1=1e-4,
                tolerance_params=1e-3)


def main(smk):
    logging.basicConfig(filename=smk.log[0], level=logging.INFO, filemode="w",
                        format="%(asctime)s %(levelname)s %(message)s")
    log = logging.getLogger("theory")
    scene, loading = smk.wildcards.scene, smk.wildcards.loading
    if loading not in smk.params.scene_loadings:
        raise ValueError(f"loading {loading!r} is not listed for scene {scene!r} "
                         f"(listed: {list(smk.params.scene_loadings)})")
    th = {**DEFAULTS, **dict(smk.params.theory)}
    ratio = float(smk.params.loading["ratio"])
    t0 = time.time()
    rng = transport.stream_rng(int(th["seed"]), "fabric")
    if th["fabric"] == "packings":
        path = smk.input["ensemble"]
        theta_all = transport.read_fabric(path)
        if theta_all.shape[0] == 0:
            raise ValueError(f"{path}: no non-rattler grain with z == 4")
        n = min(int(th["n_fabrics"]), theta_all.shape[0])
        # a seeded subsample (without replacement) when the packings hold more than n_fabrics
        idx = np.sort(rng.choice(theta_all.shape[0], size=n, replace=False))
        theta = theta_all[idx]
        source = (f"packings: {path}, {n} of {theta_all.shape[0]} Z = 4 non-rattler fabrics")
    else:
        theta = transport.synthetic_fabric(int(th["n_fabrics"]), float(th["min_separation_deg"]),
                                           rng)
        source = f"synthetic, min separation {float(th['min_separation_deg']):g} deg"
    log.info("scene %s loading %s ratio %g mode %s; fabric %s", scene, loading, ratio,
             th["mode"], source)
    res = transport.solve(theta, ratio, mode=th["mode"], n_loads=int(th["n_loads"]),
                          seed=int(th["seed"]), max_iterations=int(th["max_iterations"]),
                          tolerance_l1=float(th["tolerance_l1"]),
                          tolerance_params=float(th["tolerance_params"]), loading=loading,
                          fabric_source=source, log=log.info)
    if not res.converged:
        log.warning("theory NOT CONVERGED for %s/%s after %d iterations", scene, loading,
                    res.iterations)
    transport.write_theory(res, smk.output[0],
                           extra_params={"scene": scene, "theory": th,
                                         "loading": {"name": loading, "ratio": ratio}})
    log.info("converged=%s iterations=%d sigma=%s beta=%s lambda=(%.6g, %.6g) ratio=%.6g "
             "(%.1f s)", res.converged, res.iterations, res.sigma, res.beta, res.lambda_x,
             res.lambda_y, res.ratio_achieved, time.time() - t0)


try:
    main(snakemake)  # noqa: F821  (injected by Snakemake's `script:` directive)
except Exception:
    logging.getLogger("theory").exception("theory failed")
    raise
