# Stage 3: the transport equation of eqs. (2)-(4), solved once per (loading, mode) of the scene
# (see edwards.transport; fabric = the Z = 4 grains of the scene's packings, or synthetic).

from edwards.transport import modes as _modes
from edwards.pipeline import priority as _priority  # expected cost -> priority (longest first)


rule theory:
    """One solve of the transport equation (eqs. 2-4) for one loading and mode (results/<scene>/theory/<loading>_<mode>.h5)."""
    input:
        unpack(_theory_input),
    output:
        paths.RESULTS["theory"],
    log:
        paths.log("theory", paths.STEMS["theory"]),
    benchmark:
        paths.benchmark("theory", paths.STEMS["theory"])
    wildcard_constraints:
        mode="|".join(_modes.transport_names(listable=True)),  # every solver mode a scene may list
    params:
        theory=theory_settings,
        loading=lambda w: config["loadings"][w.loading],
        scene_loadings=listed_loadings,
        code=code_digest("workflow/scripts/theory.py"),
        # what its tables must record (edwards.pipeline.lineage), when it reads them
        tables=lambda w: (_lineage.tables_expectation(scene_cfg(w.scene), config["dem"])
                          if _theory_input(w) else None),
    threads: 1
    # the longest theory jobs start first (edwards.pipeline.priority: measured cost per mode)
    priority: lambda w: _priority.job_priority("theory", scene_cfg(w.scene), dict(w.items()))
    resources:
        # the solve and its refinement check (edwards.transport.refinement): four more solves
        # for every mode but the diagnostic dem_p_by_z, one of them with twice the loads (twice
        # the memory of one solve's states)
        mem_mb=lambda w: 2 * _theory_mem(w) - 600,
        runtime=lambda w: _theory_runtime(w) * 6,
    script:
        "../scripts/theory.py"


TARGET_HOOKS.append(theory_files)
