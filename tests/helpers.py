"""Helpers shared by several test modules: synthetic data with known answers, small packings,
the shipped config, the smoke build and the tiny scene of the recovery tests.

One home for what test modules used to import from one another; a test module imports from
here (or from ``conftest``, ``dem_reference``, ``h5compare``, ``h5edit``), never from another
test module (``tests/test_package.py`` checks it).
"""

from __future__ import annotations

import re
import shlex
from types import SimpleNamespace

import numpy as np
import pandas as pd
import yaml
from scipy.spatial import cKDTree
from snakemake.utils import validate

from conftest import ROOT, copy_workflow, run_snakemake
from edwards import transport as tr
from edwards.figures.specs import FIGURES
from edwards.formats.packing import ATTRS, Packing
from edwards.formats.tables import write_tables
from edwards.tables.loads import wrap_angle


# --- The shipped config, validated (its defaults filled).

SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.yaml")


def load_config():
    with open(ROOT / "config" / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    validate(cfg, SCHEMA)
    return cfg


# --- Samples of the paper's laws and tables that follow them exactly.


def sample_s(sigma, n, rng):
    """Exact samples of cos(pi s/2) exp(-s^2/2 sigma^2) on [-1, 1] (rejection from a normal)."""
    out, have = [], 0
    while have < n:
        x = rng.normal(0.0, sigma, 4 * n)
        x = x[np.abs(x) <= 1]
        x = x[rng.random(x.size) < np.cos(0.5 * np.pi * x)]
        out.append(x)
        have += x.size
    return np.concatenate(out)[:n] if out else np.zeros(0)


def sample_t(beta, n, rng, scale=3.0):
    """Exact samples of eq. (5) (Gamma, shape = rate = beta) in arbitrary units."""
    return scale * rng.gamma(beta, 1.0 / beta, n)


def synthetic_tables(n_per_seed=(400, 600, 300, 8), n_seeds=6, seed=0):
    """Tables whose grains follow the paper's laws exactly: sigma = 1/Z, beta = 2Z - 4.

    n_per_seed: grains per packing with Z = 3, 4, 5, 6 (Z = 6 too few for a fit). Each seed
    also has 20 rattlers. Contact forces are exponential (P_f(0) = 1, tail slope -1).
    """
    rng = np.random.default_rng(seed)
    rows = []
    for sd in range(1, n_seeds + 1):
        for zz, n in zip((3, 4, 5, 6), n_per_seed):
            beta = max(2 * zz - 4, 1.0)
            rows.append(
                pd.DataFrame(
                    {
                        "seed": sd,
                        "z": zz,
                        "rattler": False,
                        "s": sample_s(1.0 / zz, n, rng),
                        "t": sample_t(beta, n, rng),
                    }
                )
            )
        rows.append(
            pd.DataFrame(
                {"seed": sd, "z": 1, "rattler": True, "s": np.nan, "t": 0.0}, index=range(20)
            )
        )
    g = pd.concat(rows, ignore_index=True)
    g["grain"] = g.groupby("seed").cumcount()
    c = pd.DataFrame(
        {"seed": g["seed"].repeat(2).to_numpy(), "grain": g["grain"].repeat(2).to_numpy()}
    )
    c["force"] = rng.exponential(1.0, len(c))
    c["f_x"] = c["force"] * np.abs(np.cos(rng.uniform(-np.pi, np.pi, len(c))))
    c["unique"] = np.tile([True, False], len(g))
    return g, c


# --- Small packings with contacts, z, rattlers and residuals from their geometry.

THRESHOLD = 1e-12


def geometry_packing(positions, radii, walls, seed=1, threshold=THRESHOLD) -> Packing:
    """Contacts, z, rattlers and residual forces computed from positions and radii."""
    pos = np.asarray(positions, float)
    radii = np.asarray(radii, float)
    n = len(radii)
    pairs = cKDTree(pos).query_pairs(2 * radii.max(), output_type="ndarray")
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    i, j = pairs[:, 0], pairs[:, 1]
    d = pos[j] - pos[i]
    dist = np.hypot(d[:, 0], d[:, 1])
    ov = radii[i] + radii[j] - dist
    m = ov > 0
    i, j, ov, ang = i[m], j[m], ov[m], np.arctan2(d[m, 1], d[m, 0])
    wi, wj, wov, wang = [], [], [], []
    for wid, (axis, bound, sign, a) in enumerate(
        [
            (0, walls[0], -1, np.pi),
            (0, walls[1], 1, 0.0),
            (1, walls[2], -1, -np.pi / 2),
            (1, walls[3], 1, np.pi / 2),
        ],
        start=1,
    ):
        o = radii - sign * (bound - pos[:, axis])
        k = np.flatnonzero(o > 0)
        wi.append(k)
        wj.append(np.full(k.size, -wid))
        wov.append(o[k])
        wang.append(np.full(k.size, a))
    ci = np.concatenate([i, *wi]).astype(np.int64)
    cj = np.concatenate([j, *wj]).astype(np.int64)
    cov = np.concatenate([ov, *wov])
    cang = wrap_angle(np.concatenate([ang, *wang]))
    counted = cov > threshold
    rattler = np.zeros(n, bool)
    while True:  # iterative removal: fewer than 3 counted contacts with non-rattlers/walls
        ok = counted & ~rattler[ci] & ((cj < 0) | ~rattler[np.maximum(cj, 0)])
        zz = np.bincount(ci[ok], minlength=n) + np.bincount(cj[ok & (cj >= 0)], minlength=n)
        new = ~rattler & (zz < 3)
        if not new.any():
            break
        rattler |= new
    z_all = np.bincount(ci[counted], minlength=n) + np.bincount(
        cj[counted & (cj >= 0)], minlength=n
    )
    z = np.where(rattler, z_all, zz).astype(np.int32)
    fvec = np.stack([np.cos(cang), np.sin(cang)], 1) * cov[:, None]
    res = np.zeros((n, 2))
    np.add.at(res, ci, -fvec)
    np.add.at(res, cj[cj >= 0], fvec[cj >= 0])
    attrs = {k: 0.0 for k in ATTRS if k != "format_version"}
    attrs.update(
        seed=seed,
        n_grains=n,
        protocol="test",
        contact_threshold=threshold,
        diameter_min=float(2 * radii.min()),
        diameter_max=float(2 * radii.max()),
        package_version="test",
        mean_contact_force=float(cov.mean()) if cov.size else 0.0,
    )
    return Packing(
        positions=pos,
        radii=radii,
        walls=np.asarray(walls, float),
        residual_force=res,
        z=z,
        rattler=rattler,
        contact_i=ci,
        contact_j=cj,
        contact_overlap=cov,
        contact_force=cov.copy(),
        contact_angle=cang,
        attrs=attrs,
    )


def make_packing(n_side=20, seed=1, spacing=1.0) -> Packing:
    """A jittered n_side x n_side lattice of discs, diameters in [0.95, 1.45], centred cell."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) - (n_side - 1) / 2) * spacing
    pos = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    pos = pos + rng.uniform(-0.08, 0.08, pos.shape)
    radii = 0.5 * rng.uniform(0.95, 1.45, len(pos))
    half = (n_side / 2) * spacing
    return geometry_packing(pos, radii, [-half, half, -half, half], seed=seed)


# --- The scene and DEM settings of the lineage tests.

LINEAGE_SCENE = {
    "n_grains": 600,
    "diameter_min": 1.0,
    "diameter_max": 1.5,
    "pressure": 1e-3,
    "force_tolerance": 1e-9,
    "pressure_tolerance": 1e-6,
    "boundary_width": 4.0,
    "seeds": [1, 2],
}


LINEAGE_DEM = {"dt_max": 0.5, "max_steps": 3_000_000}


# --- A stand-in for a theory result, for the report's builder.


def fake_result(loading="isotropic", ratio=1.0, beta_lsq_log=5.2, converged=True, mode="full"):
    edges = np.linspace(0.0, 10.0, 81)
    c = 0.5 * (edges[1:] + edges[:-1])
    return SimpleNamespace(
        loading=loading,
        ratio_target=ratio,
        ratio_achieved=ratio,
        mode=mode,
        fabric_source="synthetic",
        n_fabrics=100,
        n_fabrics_dropped=0,
        n_loads=16,
        lambda_x=0.0,
        lambda_y=0.0,
        mean_ess=10.0,
        converged=converged,
        iterations=17,
        sigma={"mle": 0.26, "lsq": float("nan"), "sd": 0.25},
        beta={"moments": 4.8, "mle": 4.9, "lsq": 5.1, "lsq_log": beta_lsq_log, "tail": 3.0},
        P_f=0.5 * np.exp(-0.5 * c) + 0.5 * c * np.exp(-c),
        f_edges=edges,
    )


# --- The tiny scene of the interruption and recovery tests.

TINY_SCENE = "tiny"


TINY = dict(
    n_grains=400,
    diameter_min=1.0,
    diameter_max=1.5,
    seeds=[1],
    pressure=1e-3,
    boundary_width=2.0,
    loadings=["isotropic"],
    theory=dict(n_fabrics=300, n_loads=8, max_iterations=20),
    fit=dict(n_bootstrap=20),
    figures=dict(n_resample=20),
)


def recovery_commands() -> list[list[str]]:
    """The commands of the "Interrupted runs" section of docs/running.md (its first bash
    block)."""
    text = (ROOT / "docs" / "running.md").read_text()
    section = text.split("## Interrupted runs", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)\n```", section, re.S).group(1)
    return [shlex.split(c) for c in block.strip().split("&&")]


def tiny_workflow(path):
    wf = copy_workflow(path)
    cfg_path = wf / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["scenes"][TINY_SCENE] = TINY
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return wf


# --- The smoke scene, built once per session (rule all).

_BUILD: dict = {}


def build_smoke(wf):
    """Run ``snakemake --cores 2`` (rule all) on the smoke scene once; the completed process."""
    if "proc" not in _BUILD:
        _BUILD["proc"] = run_snakemake(wf, "--config", "scene=smoke")
    return _BUILD["proc"]


# --- Dry-run plans: job counts.


def job_counts(text: str) -> dict[str, int]:
    """The "Job stats" table of a Snakemake (9) run or dry run: {rule: count}, without total."""
    m = re.search(r"Job stats:\njob\s+count\n[- ]+\n(.*?)\n(?:\n|$)", text, re.S)
    if m is None:
        return {}
    out = {}
    for line in m.group(1).splitlines():
        name, count = line.split()
        out[name] = int(count)
    out.pop("total", None)
    return out


def n_theory(scene, loadings=None, populations=None, diagnostic=None):
    """Theory jobs of a scene of the shipped config: one per loading and mode (a theory by Z
    only at a loading of ratio 1), optionally only modes of the given registry
    ``populations`` / ``diagnostic`` flag."""
    from edwards.transport import modes
    import yaml
    from snakemake.utils import validate

    from conftest import ROOT

    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    validate(cfg, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))  # defaults
    sc = cfg["scenes"][scene]
    n = 0
    for lo in sc["loadings"] if loadings is None else loadings:
        for m in sc["theory"]["modes"]:
            mode = modes.get(m)
            if mode.populations == "network":  # edwards.fne: fne jobs, not theory jobs
                continue
            if mode.populations == "mixture" and cfg["loadings"][lo]["ratio"] != 1:
                continue
            if populations not in (None, mode.populations):
                continue
            if diagnostic not in (None, mode.diagnostic):
                continue
            n += 1
    return n


# --- The rerun plans: the jobs a change to one key of each group must plan (test_rerun.py;
# docs/running.md's rerun table is generated from them, test_readme.py).

FIGS = {n: 1 for n in FIGURES}


#: figures drawing DEM bands (figures.n_resample, fit.seed), and the one drawing a packing
BANDS = {n: 1 for n in FIGURES if n != "fig2_force_network"}


THEORY_FIGS = {"fig1_force_distribution": 1, "fig3_shear_ratio": 1}  # the theory drawn


FITS_FIGS = {"fig4_shear_ratio_by_Z": 1, "fig5_hydrostatic_load_by_Z": 1}


TABLES = {"grains": 2, "merge": 1, "dem_fits": 1}


#: the force network ensemble of the smoke scene (mode fne): one job per packing, the summary
FNE = {"fne": 2, "fne_summary": 1}


def _report(jobs: dict) -> dict:
    """``jobs`` with the FNE figure wherever the report is planned (it draws the report's
    numbers)."""
    return {**jobs, "fne_figure": 1} if "report" in jobs else jobs


#: group -> (overlay onto config/config.yaml, the jobs a dry run must plan)
GROUPS = {
    "DEM key": (
        {"scenes": {"smoke": {"pressure_tolerance": 2.0e-6}}},
        {"pack": 2, **TABLES, "theory": n_theory("smoke"), **FIGS, **FNE, "report": 1},
    ),
    "DEM integrator": (
        {"dem": {"dt_max": 0.4}},
        {"pack": 2, **TABLES, "theory": n_theory("smoke"), **FIGS, **FNE, "report": 1},
    ),
    "boundary": (
        {"scenes": {"smoke": {"boundary_width": 3.5}}},
        {**TABLES, "theory": n_theory("smoke"), **FIGS, **FNE, "report": 1},
    ),
    "fit.n_bootstrap": (
        {"scenes": {"smoke": {"fit": {"n_bootstrap": 100}}}},
        {"dem_fits": 1, **FITS_FIGS, "report": 1},
    ),
    "fit.seed": (
        {"scenes": {"smoke": {"fit": {"seed": 7}}}},
        {"dem_fits": 1, **BANDS, "report": 1},
    ),
    # every theory job, the figures that draw them (figs. 4 and 5: the theory by Z) and the
    # report
    "theory": (
        {"scenes": {"smoke": {"theory": {"n_loads": 12}}}},
        {
            "theory": n_theory("smoke"),
            **THEORY_FIGS,
            **(
                {"fig4_shear_ratio_by_Z": 1, "fig5_hydrostatic_load_by_Z": 1}
                if n_theory("smoke", populations="mixture")
                else {}
            ),
            "report": 1,
        },
    ),
    # a loading the figures do not draw (they draw `isotropic`): its solves and the report
    "loading": (
        {"loadings": {"compressed_x": {"ratio": 1.4}}},
        {"theory": n_theory("smoke", ["compressed_x"]), "report": 1},
    ),
    "figures.n_resample": ({"scenes": {"smoke": {"figures": {"n_resample": 50}}}}, BANDS),
    "figures.window_diameters": (
        {"scenes": {"smoke": {"figures": {"window_diameters": 20}}}},
        {"fig2_force_network": 1},
    ),
    "report": ({"scenes": {"smoke": {"report": {"seed": 3}}}}, {"report": 1}),
}


# --- A tables file for the theory rule, and what the smoke tables record.


def smoke_made_from() -> dict:
    """What the smoke scene's tables record in ``made_from`` (what the theory rule expects:
    edwards.pipeline.lineage.tables_expectation of the shipped config)."""
    import yaml
    from snakemake.utils import validate

    from conftest import ROOT
    from edwards.pipeline.lineage import tables_expectation

    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    validate(cfg, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))
    return tables_expectation(cfg["scenes"]["smoke"], cfg["dem"])["made_from"]


def write_fixture_ensemble(path, n_z4=2500, seed=5, w_x=(1.0, 1.0, 1.0)):
    """An ensemble.h5 in the tables format: Z = 4 grains (60 deg hard-core fabric), plus Z = 3
    grains and Z = 4 rattlers that the fabric must leave out. ``w_x``: the loads w_x of the
    three groups (w_y = 1)."""
    rng = np.random.default_rng(seed)
    fab4 = tr.synthetic_fabric(n_z4, 60.0, rng)
    fab3 = tr.synthetic_fabric(300, 60.0, rng)[:, :3]
    rat = tr.synthetic_fabric(200, 60.0, rng)
    angs = list(fab4) + list(fab3) + list(rat)
    z = np.array([4] * n_z4 + [3] * 300 + [4] * 200)
    rattler = np.array([False] * (n_z4 + 300) + [True] * 200)
    n = len(angs)
    seeds = np.where(np.arange(n) % 2 == 0, 1, 2).astype(np.int64)
    grain = np.arange(n, dtype=np.int64)
    grains = {
        "seed": seeds,
        "grain": grain,
        "x": rng.uniform(size=n),
        "y": rng.uniform(size=n),
        "diameter": rng.uniform(1, 1.5, size=n),
        "z": z.astype(np.int64),
        "rattler": rattler,
        "w_x": np.repeat(np.asarray(w_x, float), [n_z4, 300, 200]),
        "w_y": np.ones(n),
        "t": 2 * np.ones(n),
        "s": np.zeros(n),
        "residual_force": np.zeros(n),
    }
    cs, cg, ca = [], [], []
    for i, a in enumerate(angs):
        for v in a:
            cs.append(seeds[i]), cg.append(i), ca.append(np.angle(np.exp(1j * v)))
    m = len(ca)
    ca = np.asarray(ca)
    contacts = {
        "seed": np.asarray(cs, np.int64),
        "grain": np.asarray(cg, np.int64),
        "other": rng.integers(0, n, size=m),
        "force": rng.exponential(size=m),
        "angle": ca,
        "f_x": np.cos(ca),
        "f_y": np.sin(ca),
        "unique": np.ones(m, bool),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    write_tables(
        path,
        grains,
        contacts,
        scene="smoke",
        seeds=[1, 2],
        sources=[],
        boundary_width=4.0,
        made_from=smoke_made_from(),
    )
    return fab4


def _fit_entry(w=0.01, **estimates):
    return {
        "n": 1000,
        "estimators": {k: {"value": x, "ci95": [x - w, x + w]} for k, x in estimates.items()},
    }


def dem_section(sd, form):
    """The report model's DEM section (:class:`edwards.report.model.DemSection`) of synthetic
    fits: sigma by ``sd`` and ``form`` {population: value}; the claims read its fields as they
    are."""
    sig = {
        k: {
            "n": 1000,
            "estimators": {
                "mle": {"value": form[k], "ci95": [form[k] - 0.005, form[k] + 0.005]},
                "lsq": {"value": form[k]},
                "sd": {"value": sd[k], "ci95": [sd[k] - 0.005, sd[k] + 0.005]},
            },
        }
        for k in sd
    }
    beta = {
        k: _fit_entry(mle=b, moments=b + 0.4, lsq=b + 0.1)
        for k, b in {"all": 2.5, "3": 1.7, "4": 3.9, "5": 6.2}.items()
    }
    from edwards.report import model as M

    return M.DemSection(
        n_packings=8,
        seeds=list(range(1, 9)),
        n_interior_grains=1000,
        n_rattlers=0,
        rattler_fraction=0.0,
        n_nonrattlers=1000,
        n_contacts=2000,
        Z_count={"3": 280, "4": 440, "5": 250},
        Z_fraction={"3": 0.28, "4": 0.44, "5": 0.25},
        mean_Z_nonrattler=4.04,
        mean_Z_ci95=[4.03, 4.05],
        resampled="packings",
        n_bootstrap=10,
        sigma=sig,
        sigma_sd={},
        beta=beta,
        pf_features={
            "p0": {"value": 0.49, "ci95": [0.48, 0.5]},
            "tail_slope": {"value": -1.77, "ci95": [-1.79, -1.76]},
            "n_contacts": 2000,
        },
        boundary_width=None,
        packings=[],
        protocol=None,
    )
