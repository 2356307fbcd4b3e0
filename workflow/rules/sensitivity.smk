# Fabric and closure sensitivity of the theory (target `sensitivity`; config `sensitivity:`,
# see edwards.sensitivity): one job per (fabric, closure) solve, then a table and fig. 6.
#
#   snakemake --cores 2 sensitivity   # results/<scene>/sensitivity/{sensitivity.csv,.md,
#                                     #   fig6_sensitivity.pdf,.png,.csv}

import edwards.sensitivity as _sensitivity

SENS_CFG = config["sensitivity"]
try:
    # closures: the registry's Z = 4 predictions (edwards.transport.modes)
    SENS_FABRICS, SENS_CLOSURES = _sensitivity.grid(SENS_CFG)
except ValueError as _e:
    raise ConfigError(str(_e)) from None
if SENS_CFG["loading"] not in config["loadings"]:
    raise ConfigError(f"sensitivity.loading = {SENS_CFG['loading']!r} is not defined in "
                      f"`loadings:` (defined: {sorted(config['loadings'])})")
if not isinstance(config["loadings"][SENS_CFG["loading"]]["ratio"], (int, float)):
    raise ConfigError(f"sensitivity.loading = {SENS_CFG['loading']!r} has ratio "
                      f"{config['loadings'][SENS_CFG['loading']]['ratio']!r}: the sensitivity "
                      f"study solves synthetic fabrics too, which have no DEM tables; give it a "
                      f"loading with a numeric ratio")
SENS_FABRIC = {f["name"]: f for f in SENS_FABRICS}


SENS_TABLES = lambda scene: f"results/{reuse_scene(scene, 'tables')}/tables"  # noqa: E731


rule sensitivity_solve:
    wildcard_constraints:
        fabric="|".join(SENS_FABRIC),
        closure="|".join(SENS_CLOSURES),
    input:
        unpack(lambda w: {"ensemble": f"{SENS_TABLES(w.scene)}/ensemble.h5"}
               if SENS_FABRIC[w.fabric]["source"] == "packings" else {}),
    output:
        "results/{scene}/sensitivity/solves/{fabric}/{closure}.h5",
    log:
        "logs/{scene}/sensitivity_solve/{fabric}/{closure}.log",
    benchmark:
        "benchmarks/{scene}/sensitivity_solve/{fabric}/{closure}.tsv"
    params:
        theory=lambda w: scene_cfg(w.scene)["theory"],
        fabric=lambda w: SENS_FABRIC[w.fabric],
        loading=SENS_CFG["loading"],
        ratio=config["loadings"][SENS_CFG["loading"]]["ratio"],
        min_fabrics=SENS_CFG["min_fabrics"],
        n_bootstrap=SENS_CFG["n_bootstrap"],
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=_theory_mem,
        # one theory solve, plus the bootstrap replicates of a fabric that uses all its grains
        runtime=lambda w: _theory_runtime(w) * (1 + SENS_CFG["n_bootstrap"] // 4
                                                 if SENS_FABRIC[w.fabric]["source"] == "packings"
                                                 else 1),
    script:
        "../scripts/sensitivity_solve.py"


rule sensitivity_table:
    input:
        solves=lambda w: _sensitivity.solve_files(w.scene, SENS_FABRIC, SENS_CLOSURES),
        ensemble=lambda w: f"{SENS_TABLES(w.scene)}/ensemble.h5",
        fits=lambda w: f"{SENS_TABLES(w.scene)}/dem_fits.json",
        code=_sensitivity.source_files(),
    output:
        csv="results/{scene}/sensitivity/sensitivity.csv",
        md="results/{scene}/sensitivity/sensitivity.md",
    log:
        "logs/{scene}/sensitivity_table/sensitivity_table.log",
    benchmark:
        "benchmarks/{scene}/sensitivity_table/sensitivity_table.tsv"
    params:
        min_fabrics=SENS_CFG["min_fabrics"],
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        # one ensemble table (~120 k grains, ~470 k contact rows) and the solve files
        mem_mb=lambda w: 800 + _n_rows(w.scene) // 200,
        runtime=10,
    script:
        "../scripts/sensitivity_table.py"


rule sensitivity_figure:
    input:
        csv="results/{scene}/sensitivity/sensitivity.csv",
        fits=lambda w: f"{SENS_TABLES(w.scene)}/dem_fits.json",
        code=_sensitivity.source_files(),
    output:
        pdf="results/{scene}/sensitivity/fig6_sensitivity.pdf",
        png="results/{scene}/sensitivity/fig6_sensitivity.png",
        csv="results/{scene}/sensitivity/fig6_sensitivity.csv",
    log:
        "logs/{scene}/sensitivity_figure/fig6_sensitivity.log",
    benchmark:
        "benchmarks/{scene}/sensitivity_figure/fig6_sensitivity.tsv"
    params:
        scene=lambda w: scene_cfg(w.scene),
    threads: 1
    conda:
        "../../environment.yml"
    resources:
        mem_mb=600,
        runtime=3,
    script:
        "../scripts/sensitivity_figure.py"


# the study is its own target (not part of `rule all`): snakemake --cores 2 sensitivity
rule sensitivity:
    input:
        f"results/{SCENE}/sensitivity/sensitivity.csv",
        f"results/{SCENE}/sensitivity/sensitivity.md",
        f"results/{SCENE}/sensitivity/fig6_sensitivity.pdf",
        f"results/{SCENE}/sensitivity/fig6_sensitivity.png",
        f"results/{SCENE}/sensitivity/fig6_sensitivity.csv",


localrules:
    sensitivity,
