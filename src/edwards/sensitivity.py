r"""Fabric and closure sensitivity of the transport equation (target ``sensitivity``).

Where does the theory's :math:`\beta = 5` come from? The paper solved eqs. (2)-(4) for
monodisperse round grains with Z = 4 and an isotropic fabric; this solver takes the fabric
:math:`P_{4\theta}` as input. The isotropic equation is solved on a grid of fabrics x closures
(:func:`grid`, config block ``sensitivity:``) with the scene's ``theory`` sample sizes.

Fabrics (quadruples of contact angles, radians, (F, 4); :func:`select_fabric`):
``dem`` -- the Z = 4 interior non-rattler grains of the packings (the rule ``theory``'s
subsample); ``dem_mono_<p>`` -- those whose four neighbours' diameters lie within ±p % of their
own (:func:`monodisperse_grains`; a small sample is flagged, and a fabric using all its grains
gets a bootstrap over them, :func:`bootstrap_fabric`); ``hardcore_<d>`` -- synthetic isotropic
hard-core fabrics, every gap between contacts >= d (:func:`edwards.transport.synthetic_fabric`,
the equilibrium "Tonks gas" of four hard arcs on the circle; d = 60 deg is the paper's
monodisperse idealisation, equal discs touching each other subtend 60 deg); ``rsa_<d>`` -- a
derivable alternative with the same hard core and other gap statistics, random sequential
addition of the contacts (Renyi's parking process on the circle, :func:`rsa_fabric`).
Literature: steric exclusion of contacts is the ingredient of the texture model of Troadec,
Radjai, Roux & Charmet, Phys. Rev. E 66, 041305 (2002), the paper's reference for
:math:`P_{4\theta}`; the Kirkwood superposition of pair angular correlations of contacting
neighbours of Jin, Puckett & Makse, Phys. Rev. E 89, 052207 (2014) would reduce to the
hard-core fabric for a bare 60 deg pair correlation. No tabulated :math:`P_{4\theta}` of
monodisperse random disc packings was found.

Closures: ``edwards.transport.MODES`` without the diagnostic ``flat`` (``full``, eqs. 2-3;
``separable``, eq. 4; any further reading of eq. 4 the solver offers).

Per solve (:func:`summary_row`): σ in both readings (the Gaussian parameter of
:math:`P_s \propto \cos(\pi s/2) e^{-s^2/2\sigma^2}`, ``mle``/``lsq``, and the standard
deviation of s -- the paper calls its σ "the standard deviation"), β by every estimator,
:math:`P_f(0)` and the tail slope (:func:`pf_features_density`), L1 shape distances of
:math:`P_f, P_s, P_t` to the DEM's (:mod:`edwards.distances`; theory densities moved onto the
DEM's bins by :func:`rebin_density`), iterations, convergence. A solve *reaches* the paper's
(σ, β) = (1/4, 5) if both lie within the report's theory tolerance (±10 %); *closest* is the
smallest largest relative deviation (:func:`recommendation`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from . import stats

PAPER_SIGMA = 0.25
PAPER_BETA = 5.0
#: Relative tolerance at which a theory value "reaches" the paper's (the report's).
TOLERANCE = 0.10
#: Seed stream of the fabric bootstrap (0 and 1 are the solver's fabric and load streams).
BOOTSTRAP_STREAM = 2


# ----------------------------------------------------------------------------- grid
def grid(cfg: Mapping, modes: Sequence[str]) -> tuple[list[dict], list[str]]:
    """Fabrics and closures of the ``sensitivity:`` block (schema defaults filled in).

    Returns ``(fabrics, closures)``: fabrics as dicts ``{name, source, ...}`` with ``source``
    in (``packings``, ``synthetic``, ``rsa``), in the order dem, dem_mono_*, hardcore_*,
    rsa_*; closures validated against ``modes`` (``edwards.transport.MODES``); ``closures:
    null`` means every mode but ``flat``. Raises ``ValueError`` naming a bad value.
    """
    closures = cfg.get("closures")
    if closures is None:
        closures = [m for m in modes if m != "flat"]
    closures = list(closures)
    for c in closures:
        if c not in modes or c == "flat":
            raise ValueError(f"sensitivity.closures: {c!r} is not a closure of the solver "
                             f"(choose from {[m for m in modes if m != 'flat']})")
    if not closures or len(set(closures)) != len(closures):
        raise ValueError(f"sensitivity.closures = {closures}: need distinct closures")
    fabrics = []
    if cfg.get("dem", True):
        fabrics.append({"name": "dem", "source": "packings", "tolerance": None})
    for tol in cfg.get("monodisperse_tolerances", []):
        if not 0 < tol < 1:
            raise ValueError(f"sensitivity.monodisperse_tolerances: {tol} must be in (0, 1)")
        fabrics.append({"name": f"dem_mono_{100 * tol:g}", "source": "packings",
                        "tolerance": float(tol)})
    for key, src, label in (("separations_deg", "synthetic", "hardcore"),
                            ("rsa_separations_deg", "rsa", "rsa")):
        for d in cfg.get(key, []):
            if not 0 <= d < 90:
                raise ValueError(f"sensitivity.{key}: {d} deg must be in [0, 90)")
            fabrics.append({"name": f"{label}_{float(d):g}", "source": src,
                            "min_separation_deg": float(d)})
    names = [f["name"] for f in fabrics]
    if not fabrics or len(set(names)) != len(names):
        raise ValueError(f"sensitivity: fabrics {names} are empty or repeat a name")
    return fabrics, closures


def solve_files(scene: str, fabrics, closures: Sequence[str]) -> list[str]:
    """The solve files of the grid: ``results/<scene>/sensitivity/solves/<fabric>/<closure>.h5``
    (``fabrics``: names, or specs with ``name``), fabric-major."""
    names = [f if isinstance(f, str) else f["name"] for f in fabrics]
    return [f"results/{scene}/sensitivity/solves/{f}/{c}.h5" for f in names for c in closures]


# ----------------------------------------------------------------------------- fabrics
def min_separation_deg(theta) -> np.ndarray:
    """Smallest circular gap between the contacts of each quadruple: (F, 4) rad -> (F,) deg."""
    th = np.sort(np.mod(np.asarray(theta, dtype=np.float64), 2 * np.pi), axis=1)
    gaps = np.diff(np.concatenate([th, th[:, :1] + 2 * np.pi], axis=1), axis=1)
    return np.rad2deg(gaps.min(axis=1))


def grain_anisotropy(theta) -> np.ndarray:
    r"""Quadrupolar anisotropy of each grain's contacts, :math:`a_2 = |\langle e^{2i\theta_\gamma}
    \rangle_\gamma|`: (F, 4) rad -> (F,) in [0, 1] (0 for contacts at 90 deg steps, 1 for
    contacts along one line). The loads see the contacts only through :math:`|\cos\theta|`,
    :math:`|\sin\theta|`; reported beside the smallest gap as a second scalar of the fabric."""
    return np.abs(np.mean(np.exp(2j * np.asarray(theta, dtype=np.float64)), axis=1))


def rsa_fabric(n: int, min_separation_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Random sequential addition of four contacts on the circle: (n, 4) sorted radians.

    Each contact is uniform on the part of the circle farther than ``min_separation_deg``
    from every contact already placed (the first uniform). Sequences that jam before the
    fourth contact, and quadruples with a gap >= pi (no stable state), are redrawn.
    """
    d = np.deg2rad(float(min_separation_deg))
    if int(n) < 1 or not 0 <= min_separation_deg < 90:
        raise ValueError(f"rsa_fabric: n = {n}, min_separation_deg = {min_separation_deg}")
    out = np.empty((0, 4))
    while out.shape[0] < n:
        m = 2 * (n - out.shape[0]) + 16
        ang = rng.uniform(0.0, 2 * np.pi, size=(m, 1))
        ok = np.ones(m, bool)
        for _ in range(3):
            a = np.sort(ang, axis=1)
            gaps = np.diff(np.concatenate([a, a[:, :1] + 2 * np.pi], axis=1), axis=1)
            free = np.maximum(gaps - 2 * d, 0.0)
            cum = np.cumsum(free, axis=1)
            x = rng.uniform(size=m) * cum[:, -1]
            j = np.minimum((cum <= x[:, None]).sum(axis=1), a.shape[1] - 1)
            before = np.where(j > 0, np.take_along_axis(cum, (j - 1)[:, None].clip(0), 1)[:, 0],
                              0.0)
            new = np.take_along_axis(a, j[:, None], 1)[:, 0] + d + (x - before)
            ok &= cum[:, -1] > 0
            ang = np.concatenate([a, np.mod(new, 2 * np.pi)[:, None]], axis=1)
        a = np.sort(ang, axis=1)
        gaps = np.diff(np.concatenate([a, a[:, :1] + 2 * np.pi], axis=1), axis=1)
        ok &= gaps.max(axis=1) < np.pi - 1e-9
        out = np.vstack([out, a[ok]])
    return out[:n].copy()


def monodisperse_grains(grains: pd.DataFrame, contacts: pd.DataFrame, tolerance: float,
                        z: int = 4) -> tuple[pd.DataFrame, dict]:
    """Non-rattler grains with ``z`` contacts whose neighbours' diameters all lie within
    ``±tolerance`` (relative) of their own: ``(grains rows, counts)``.

    Tables in the ``ensemble.h5`` format (``grains``: seed, grain, diameter, z, rattler;
    ``contacts``: seed, grain, other). A grain with a contact outside the grains table (a wall,
    or a grain of the discarded boundary layer) has an unknown neighbour and is left out.
    ``counts``: ``n_candidates`` (z-grains), ``n_unknown_neighbour``, ``n_selected``.
    """
    cand = grains.loc[(grains["z"].to_numpy() == z) & ~grains["rattler"].to_numpy(bool)]
    diam = pd.Series(grains["diameter"].to_numpy(np.float64),
                     index=pd.MultiIndex.from_arrays([grains["seed"], grains["grain"]]))
    c = contacts[["seed", "grain", "other"]].merge(cand[["seed", "grain", "diameter"]],
                                                   on=["seed", "grain"], how="inner")
    other = c["other"].to_numpy()
    dn = diam.reindex(pd.MultiIndex.from_arrays([c["seed"], np.where(other < 0, -1, other)]))
    dn = np.where(other < 0, np.nan, dn.to_numpy())
    rel = np.abs(dn / c["diameter"].to_numpy(np.float64) - 1.0)
    c = c.assign(unknown=np.isnan(dn), close=rel <= tolerance)
    per = c.groupby(["seed", "grain"], sort=True).agg(unknown=("unknown", "any"),
                                                      close=("close", "all"))
    keep = per.index[per["close"].to_numpy() & ~per["unknown"].to_numpy()]
    sel = cand.set_index(["seed", "grain"]).loc[keep].reset_index()
    return sel, {"n_candidates": int(len(cand)), "n_unknown_neighbour": int(per["unknown"].sum()),
                 "n_selected": int(len(sel))}


def bootstrap_rng(seed: int) -> np.random.Generator:
    """Generator of the fabric bootstrap, independent of the solver's two streams."""
    return np.random.default_rng(np.random.SeedSequence(int(seed),
                                                        spawn_key=(BOOTSTRAP_STREAM,)))


def select_fabric(spec: Mapping, n_fabrics: int, rng: np.random.Generator, tables=None,
                  min_fabrics: int = 0) -> tuple[np.ndarray, dict]:
    """The fabric of one grid point: ``(theta (F, 4) rad, info)``.

    ``packings`` fabrics need ``tables = (grains, contacts)``; more than ``n_fabrics``
    quadruples are subsampled without replacement exactly as the rule ``theory`` does (so
    ``dem`` reproduces the scene's theory), fewer are all used. ``info``: ``source`` text,
    ``n_available``, ``n_used``, ``median_min_separation_deg``, ``small_sample`` (a
    packings fabric with fewer than ``min_fabrics`` quadruples) and, for a restricted fabric,
    the counts of :func:`monodisperse_grains`.
    """
    from . import transport

    info: dict = {"fabric": spec["name"], "kind": spec["source"]}
    if spec["source"] == "packings":
        grains, contacts = tables
        if spec.get("tolerance") is not None:
            grains, counts = monodisperse_grains(grains, contacts, spec["tolerance"])
            info.update(counts, tolerance=spec["tolerance"])
        theta_all = transport.fabric_from_tables(grains, contacts)
        if theta_all.shape[0] == 0:
            raise ValueError(f"fabric {spec['name']}: no Z = 4 non-rattler grain qualifies")
        n = min(int(n_fabrics), theta_all.shape[0])
        idx = np.sort(rng.choice(theta_all.shape[0], size=n, replace=False))
        theta = theta_all[idx]
        info["n_available"] = int(theta_all.shape[0])
        info["source"] = (f"packings, {n} of {theta_all.shape[0]} Z = 4 non-rattler fabrics"
                          + (f" with neighbours within ±{100 * spec['tolerance']:g}% in diameter"
                             if spec.get("tolerance") is not None else ""))
    else:
        gen = transport.synthetic_fabric if spec["source"] == "synthetic" else rsa_fabric
        theta = gen(int(n_fabrics), spec["min_separation_deg"], rng)
        info["n_available"] = int(n_fabrics)
        info["min_separation_deg"] = spec["min_separation_deg"]
        kind = ("synthetic hard-core" if spec["source"] == "synthetic"
                else "random sequential addition")
        info["source"] = f"{kind}, min separation {spec['min_separation_deg']:g} deg"
    info["n_used"] = int(theta.shape[0])
    info["small_sample"] = spec["source"] == "packings" and info["n_available"] < min_fabrics
    info["median_min_separation_deg"] = float(np.median(min_separation_deg(theta)))
    info["mean_anisotropy"] = float(np.mean(grain_anisotropy(theta)))
    return theta, info


# ----------------------------------------------------------------------------- observables
def state_sd(weights, s) -> float:
    """Standard deviation of s over the solver's states: ``weights``, ``s`` (F, L); each
    fabric's weights sum to 1, so every fabric counts equally."""
    w = np.asarray(weights, dtype=np.float64).ravel()
    x = np.asarray(s, dtype=np.float64).ravel()
    w = w / w.sum()
    m = float(np.sum(w * x))
    return float(np.sqrt(np.sum(w * (x - m) ** 2)))


def rms_s_from_sigma(sigma: float) -> float:
    r"""Root mean square of s under :math:`P_s \propto \cos(\pi s/2) e^{-s^2/2\sigma^2}`: the
    standard deviation of a symmetric P_s of that form; for a maximum-likelihood σ it equals
    the sample's :math:`\sqrt{\overline{s^2}}` (the likelihood equation is moment matching)."""
    from scipy import integrate

    g = lambda s: np.cos(np.pi * s / 2) * np.exp(-s * s / (2 * sigma * sigma))  # noqa: E731
    z = integrate.quad(g, -1, 1)[0]
    return float(np.sqrt(integrate.quad(lambda s: s * s * g(s), -1, 1)[0] / z))


def rebin_density(density, edges, new_edges) -> np.ndarray:
    """A piecewise-constant density on ``edges`` (B+1,) integrated over ``new_edges`` (C+1,)
    and divided by their widths: exact where ``new_edges`` are a subset of ``edges``; mass
    outside ``edges`` is zero."""
    p, e, n = (np.asarray(a, dtype=np.float64) for a in (density, edges, new_edges))
    cdf = np.concatenate([[0.0], np.cumsum(p * np.diff(e))])
    return np.diff(np.interp(n, e, cdf)) / np.diff(n)


def pf_features_density(P_f, edges) -> dict[str, float]:
    r"""``p0`` and ``tail_slope`` of a P_f density (B,) on ``edges`` (B+1,) in f/<f>, as
    :func:`edwards.stats.pf_features` defines them for samples: ``p0`` the intercept of a
    least-squares quadratic through the bins within [0, :data:`edwards.stats.P0_RANGE`]
    (at least three bins), ``tail_slope`` :math:`-1/\overline{x - x_0}` over
    :math:`x > x_0 =` :data:`edwards.stats.TAIL_START` (bin centres, density weights)."""
    p, e = np.asarray(P_f, dtype=np.float64), np.asarray(edges, dtype=np.float64)
    c = 0.5 * (e[1:] + e[:-1])
    k = max(3, int(np.sum(e[1:] <= stats.P0_RANGE + 1e-12)))
    p0 = float(np.polyfit(c[:k], p[:k], 2)[2])
    tail = c > stats.TAIL_START
    mass = p[tail] * np.diff(e)[tail]
    mean = float(np.sum(mass * (c[tail] - stats.TAIL_START)) / mass.sum()) if mass.sum() > 0 \
        else float("nan")
    return {"p0": p0, "tail_slope": -1.0 / mean if mean > 0 else float("nan")}


def dem_reference(dem_fits: Mapping, beta_estimator: str = "mle", z: str = "4") -> dict:
    """The DEM Z = ``z`` population's values from ``dem_fits.json``: ``sigma`` (maximum
    likelihood), ``sd`` (its ``sigma_sd`` entry, the standard deviation of s, where the file
    has one; else the rms of s implied by σ, :func:`rms_s_from_sigma`), ``beta`` by
    ``beta_estimator`` where the file lists the estimators (else maximum likelihood), and
    ``sd_source``, ``beta_estimator`` saying which was used."""
    sig, b = dem_fits["sigma"][z], dem_fits["beta"][z]
    if sig.get("value") is None or b.get("value") is None:
        raise ValueError(f"dem_fits.json: population Z = {z} is not fitted")
    sd = (dem_fits.get("sigma_sd") or {}).get(z, {}).get("value")
    est = (b.get("estimators") or {}).get(beta_estimator, {}).get("value")
    return {"sigma": float(sig["value"]),
            "sd": float(sd) if sd is not None else rms_s_from_sigma(float(sig["value"])),
            "sd_source": "sigma_sd" if sd is not None else "rms of s from sigma",
            "beta": float(est) if est is not None else float(b["value"]),
            "beta_estimator": beta_estimator if est is not None else "mle"}


def summary_row(result, info: Mapping, dem_densities: Mapping, s_sd: float) -> dict:
    """One row of sensitivity.csv from a solve (a :class:`edwards.transport.TransportResult`),
    its fabric ``info`` (:func:`select_fabric`, plus ``bootstrap`` if any), the DEM densities
    (:func:`edwards.distances.dem_densities`) and the standard deviation of s."""
    from .distances import l1_distance, theory_densities

    row = {"fabric": info["fabric"], "kind": info["kind"], "closure": result.mode,
           "x_deg": info.get("min_separation_deg", info["median_min_separation_deg"]),
           "median_min_separation_deg": info["median_min_separation_deg"],
           "fabric_a2": info.get("mean_anisotropy", float("nan")),
           "n_available": info["n_available"], "n_fabrics": int(result.n_fabrics),
           "n_loads": int(result.n_loads)}
    row.update({f"sigma_{k}": float(v) for k, v in result.sigma.items() if k != "sd"})
    row["sigma_sd"] = float(s_sd)
    row.update({f"beta_{k}": float(v) for k, v in result.beta.items()})
    from .transport import BETA_PAPER_ESTIMATOR

    row["beta_paper"] = row[f"beta_{BETA_PAPER_ESTIMATOR}"]
    bvals = [v for k, v in row.items() if k.startswith("beta_") and k != "beta_paper"]
    row["beta_min"], row["beta_max"] = float(np.min(bvals)), float(np.max(bvals))
    row.update({f"pf_{k}": v for k, v in pf_features_density(result.P_f, result.f_edges).items()})
    for name, (p, e) in theory_densities(result).items():
        dp, de = dem_densities[name]
        row[f"l1_{name}"] = l1_distance(rebin_density(p, e, de), dp, de)
    row["iterations"] = int(result.iterations)
    row["converged"] = bool(result.converged)
    row["small_sample"] = bool(info.get("small_sample", False))
    boot = info.get("bootstrap") or {}
    for k in ("sigma_mle", "sigma_sd", "beta_paper"):
        row[f"boot_sd_{k}"] = boot.get(k, float("nan"))
    return row


def bootstrap_fabric(theta, n_replicates: int, rng: np.random.Generator, solve_kw: Mapping
                     ) -> dict:
    """Standard deviations of σ (``mle``), of the sd of s and of β (the paper's estimator)
    over ``n_replicates`` solves on fabrics resampled with replacement from ``theta`` (F, 4):
    the sampling error of a fabric known only through F quadruples. ``solve_kw``: keyword
    arguments of :func:`edwards.transport.solve` (the loads are the same in every replicate).
    """
    from .transport import BETA_PAPER_ESTIMATOR, solve

    vals = []
    for _ in range(int(n_replicates)):
        idx = np.sort(rng.integers(0, theta.shape[0], size=theta.shape[0]))
        r = solve(theta[idx], keep_states=True, **solve_kw)
        vals.append((r.sigma["mle"], state_sd(r.weights, r.s), r.beta[BETA_PAPER_ESTIMATOR]))
    if len(vals) < 2:
        return {}
    sd = np.std(np.asarray(vals), axis=0, ddof=1)
    return {"n": len(vals), "sigma_mle": float(sd[0]), "sigma_sd": float(sd[1]),
            "beta_paper": float(sd[2])}


# ----------------------------------------------------------------------------- verdicts
def deviation(row: Mapping, sigma_column: str, beta_column: str = "beta_paper") -> float:
    """Largest relative deviation of a row's (σ, β) from the paper's (1/4, 5)."""
    return max(abs(row[sigma_column] / PAPER_SIGMA - 1), abs(row[beta_column] / PAPER_BETA - 1))


def _reaches_beta_band(row: Mapping) -> bool:
    lo, hi = row["beta_min"], row["beta_max"]
    return lo * (1 - 1e-12) <= PAPER_BETA * (1 + TOLERANCE) and hi >= PAPER_BETA * (1 - TOLERANCE)


def _pt(row: Mapping, sigma_column: str) -> str:
    return (f"({row['fabric']}, {row['closure']}) with σ = {row[sigma_column]:.3f} "
            f"({row[sigma_column] / PAPER_SIGMA - 1:+.0%}) and β = {row['beta_paper']:.2f} "
            f"({row['beta_paper'] / PAPER_BETA - 1:+.0%})")


READINGS = (("sigma_mle", "σ read as the Gaussian parameter of P_s"),
            ("sigma_sd", "σ read as the standard deviation of s"))


def recommendation(records: Sequence[Mapping], beta_estimator: str) -> list[str]:
    """Sentences from the numbers: for each reading of σ the (fabric, closure) closest to the
    paper's (σ = 1/4, β = 5) (smallest largest relative deviation, β by ``beta_estimator``),
    which solves reach both within ±:data:`TOLERANCE`, and which would with some β estimator
    (the estimators' range overlapping 5 ± 10 %). The first sentence is the one to quote."""
    out = []
    for col, text in READINGS:
        best = min(records, key=lambda r: deviation(r, col))
        ok = [r for r in records if deviation(r, col) <= TOLERANCE]
        band = [r for r in records if abs(r[col] / PAPER_SIGMA - 1) <= TOLERANCE
                and _reaches_beta_band(r) and r not in ok]
        s = (f"With {text} and β by `{beta_estimator}`, the closest to the paper's "
             f"(σ = 1/4, β = 5) is {_pt(best, col)}; ")
        if ok:
            s += ("within ±10% of both: " + "; ".join(f"({r['fabric']}, {r['closure']})"
                                                      for r in ok) + ".")
        else:
            s += f"no (fabric, closure) reaches both within ±{TOLERANCE:.0%}."
        if band:
            s += (" With another β estimator inside its range, both would be reached by "
                  + "; ".join(f"({r['fabric']}, {r['closure']}: β {r['beta_min']:.2f}–"
                              f"{r['beta_max']:.2f})" for r in band) + ".")
        out.append(s)
    out += ordering(records)
    dem = [r for r in records if r["fabric"] == "dem"]
    if dem:
        b = min(dem, key=lambda r: deviation(r, "sigma_mle"))
        out.append(f"With the DEM's own fabric the closest closure is {_pt(b, 'sigma_mle')}.")
    return out


def ordering(records: Sequence[Mapping]) -> list[str]:
    """Per closure, Spearman rank correlations of σ (mle) and β (paper's estimator) across
    fabrics with the fabric's mean grain anisotropy a₂ and with its median minimum contact
    separation: which property of the fabric orders the results (closures with >= 4 fabrics)."""
    from scipy.stats import spearmanr

    out = []
    for closure in dict.fromkeys(r["closure"] for r in records):
        rs = [r for r in records if r["closure"] == closure and np.isfinite(r.get("fabric_a2",
                                                                                  np.nan))]
        if len(rs) < 4:
            continue
        rho = {(q, x): spearmanr([r[q] for r in rs], [r[x] for r in rs])[0]
               for q in ("sigma_mle", "beta_paper")
               for x in ("fabric_a2", "median_min_separation_deg")}
        sep = "median_min_separation_deg"
        out.append(f"Across the {len(rs)} fabrics of closure `{closure}`, the rank correlation "
                   f"with the mean grain anisotropy a₂ is {rho['sigma_mle', 'fabric_a2']:+.2f} "
                   f"for σ and {rho['beta_paper', 'fabric_a2']:+.2f} for β; with the median "
                   f"minimum contact separation {rho['sigma_mle', sep]:+.2f} and "
                   f"{rho['beta_paper', sep]:+.2f}.")
    return out


MD_COLUMNS = (("fabric", "fabric"), ("closure", "closure"), ("n_fabrics", "F"),
              ("median_min_separation_deg", "median min sep (°)"), ("fabric_a2", "a₂"),
              ("sigma_mle", "σ mle"), ("sigma_lsq", "σ lsq"), ("sigma_sd", "sd(s)"),
              ("beta_moments", "β moments"), ("beta_mle", "β mle"), ("beta_lsq", "β lsq"),
              ("beta_lsq_log", "β lsq_log"), ("beta_tail", "β tail"),
              ("pf_p0", "P_f(0)"), ("pf_tail_slope", "tail slope"), ("l1_P_f", "L1 P_f"),
              ("l1_P_s", "L1 P_s"), ("l1_P_t", "L1 P_t"), ("iterations", "iter."),
              ("converged", "conv."), ("note", "note"))


def _note(r: Mapping, min_fabrics: int) -> str:
    parts = []
    if r.get("small_sample"):
        parts.append(f"small sample: {r['n_available']} < {min_fabrics} grains")
    if np.isfinite(r.get("boot_sd_sigma_mle", np.nan)):
        parts.append(f"bootstrap sd: σ ±{r['boot_sd_sigma_mle']:.3f}, sd(s) "
                     f"±{r['boot_sd_sigma_sd']:.3f}, β ±{r['boot_sd_beta_paper']:.2f}")
    return "; ".join(parts)


def markdown(records: Sequence[Mapping], dem_ref: Mapping, *, scene: str, beta_estimator: str,
             min_fabrics: int) -> str:
    """sensitivity.md: recommendation sentences, the DEM's reference values, one row per
    solve."""
    head = [h for _, h in MD_COLUMNS]
    lines = [f"# Fabric and closure sensitivity of the theory (scene `{scene}`)", "",
             "**Recommendation.** " + recommendation(records, beta_estimator)[0], ""]
    lines += [f"- {s}" for s in recommendation(records, beta_estimator)[1:]]
    lines += ["", f"Paper: σ = 1/4, β = 5 (theory); DEM Z = 4 population of this scene "
              f"(dem_fits.json): σ = {dem_ref['sigma']:.3f} (mle), sd(s) = {dem_ref['sd']:.3f} "
              f"({dem_ref['sd_source']}), β = {dem_ref['beta']:.2f} "
              f"({dem_ref['beta_estimator']}). A value reaches the paper's "
              f"within ±{TOLERANCE:.0%}. σ mle/lsq: Gaussian parameter of P_s ∝ cos(πs/2) "
              "exp(−s²/2σ²); sd(s): standard deviation of s. L1: shape distance to the DEM's "
              "P_f, P_s, P_t (all non-rattlers). median min sep: median over quadruples of the "
              "smallest gap between contacts (synthetic fabrics: the hard-core bound is in "
              "the name); a₂: mean over grains of |⟨exp(2iθ)⟩| over their four contacts.", "",
              "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in records:
        cells = []
        for k, _ in MD_COLUMNS:
            v = _note(r, min_fabrics) if k == "note" else r.get(k)
            if isinstance(v, bool):
                cells.append("yes" if v else "**no**")
            elif isinstance(v, float):
                cells.append("–" if not math.isfinite(v) else
                             f"{v:.1f}" if k.startswith("median") else f"{v:.3f}")
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def read_recommendation(path) -> str | None:
    """The recommendation sentence of a sensitivity.md (the text after "**Recommendation.**"),
    or None if the file does not exist (the report builds without the sensitivity outputs)."""
    from pathlib import Path

    path = Path(path)
    if not path.exists():
        return None
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("**Recommendation.** "):
            return line[len("**Recommendation.** "):].strip()
    raise ValueError(f"{path}: no '**Recommendation.**' line")


# ----------------------------------------------------------------------------- figure 6
PANELS = (("sigma", "sigma_mle", r"$\sigma$ (Gaussian parameter)"),
          ("sd", "sigma_sd", r"sd of $s$"),
          ("beta", "beta_paper", r"$\beta$"))


def figure_frame(df: pd.DataFrame) -> pd.DataFrame:
    """The numbers fig. 6 plots, in the columns of :data:`edwards.figures.COLUMNS`: per panel
    one point per solve, curve ``<closure>: hard-core`` for the synthetic fabrics (``x`` = the
    bound, deg) and ``<closure>: <fabric>`` for the others (``x`` = the RSA bound, or the DEM
    fabric's median minimum separation); ``yerr`` the bootstrap sd (NaN without); in the β
    panel also the estimators' range (curves ``...: estimators min`` / ``max``)."""
    from .figures import COLUMNS

    out = []
    for panel, col, _ in PANELS:
        for _, r in df.sort_values(["closure", "x_deg"], kind="mergesort").iterrows():
            curve = f"{r['closure']}: " + ("hard-core" if r["kind"] == "synthetic"
                                           else r["fabric"])
            out.append((panel, curve, r["x_deg"], r[col], r.get(f"boot_sd_{col}", np.nan), 0.0))
            if panel == "beta":
                out += [(panel, f"{curve}: estimators {b}", r["x_deg"], r[f"beta_{b}"], np.nan,
                         0.0) for b in ("min", "max")]
    return pd.DataFrame(out, columns=list(COLUMNS))


#: Markers of the fabrics drawn as points: (marker, filled), by fabric name.
MARKERS = {"dem": ("o", True), "dem_mono_5": ("o", False), "dem_mono_10": ("s", False)}
#: Horizontal offset (deg) between the closures' points at the same abscissa (readability only;
#: the CSV keeps the true abscissae).
DODGE_DEG = 0.35


def _marker(fabric: str) -> tuple[str, bool]:
    if fabric in MARKERS:
        return MARKERS[fabric]
    return ("D", False) if fabric.startswith("dem_mono") else ("^", True)


def _legend(fig, closures: Sequence[str], cols: Mapping, fabrics: Sequence[str]) -> None:
    from matplotlib.lines import Line2D

    h = [Line2D([], [], color=cols[c], linestyle="--", marker=".", label=f"{c}, hard-core")
         for c in closures]
    for f in fabrics:
        m, filled = _marker(f)
        h.append(Line2D([], [], color="0.3", marker=m, mfc="0.3" if filled else "none",
                        linestyle="none", markersize=4, label=f))
    h += [Line2D([], [], color="k", linestyle=":", label="paper"),
          Line2D([], [], color="0.5", linestyle="-.", label="DEM Z = 4")]
    fig.legend(handles=h, loc="outside lower center", ncol=3, fontsize=5.5)


def plot_sensitivity(axes, df: pd.DataFrame, dem_ref: Mapping, beta_estimator: str) -> None:
    """Fig. 6 on three Axes (σ, sd of s, β) from sensitivity.csv rows ``df``: one dashed curve
    per closure over the synthetic hard-core fabrics, markers for the DEM-derived and the RSA
    fabrics (bootstrap sd as error bars; the closures' points dodged by :data:`DODGE_DEG`), the
    β estimators' range as a band (bars for the points), lines at the paper's values (σ = 1/4
    in both readings, β = 5) and at the DEM Z = 4 population's; legend below the panels."""
    from .figures import THEORY_STYLE, colors

    closures = list(df["closure"].unique())
    cols = dict(zip(closures, colors(8)))
    refs = {"sigma": (PAPER_SIGMA, dem_ref["sigma"]), "sd": (PAPER_SIGMA, dem_ref["sd"]),
            "beta": (PAPER_BETA, dem_ref["beta"])}
    points = df[df["kind"] != "synthetic"]
    for ax, (panel, col, ylabel) in zip(axes, PANELS):
        for k, (closure, g) in enumerate(df.groupby("closure", sort=False)):
            c = cols[closure]
            syn = g[g["kind"] == "synthetic"].sort_values("x_deg")
            ax.plot(syn["x_deg"], syn[col], color=c, marker=".", **THEORY_STYLE)
            if panel == "beta":
                ax.fill_between(syn["x_deg"], syn["beta_min"], syn["beta_max"], color=c,
                                alpha=0.15, linewidth=0)
            dx = (k - (len(closures) - 1) / 2) * DODGE_DEG
            for _, r in g[g["kind"] != "synthetic"].iterrows():
                m, filled = _marker(r["fabric"])
                ax.errorbar(r["x_deg"] + dx, r[col], yerr=r.get(f"boot_sd_{col}"), color=c,
                            marker=m, mfc=c if filled else "none", markersize=4,
                            linestyle="none", capsize=1.5, elinewidth=0.6)
                if panel == "beta":
                    ax.vlines(r["x_deg"] + dx, r["beta_min"], r["beta_max"], color=c,
                              alpha=0.3, linewidth=2.5)
        paper, dem = refs[panel]
        ax.axhline(paper, color="k", linestyle=":", linewidth=0.8)
        ax.axhline(dem, color="0.5", linestyle="-.", linewidth=0.8)
        ax.set_ylabel(ylabel)
    notes = ("paper's σ = 1/4 as the Gaussian parameter",
             "paper's σ = 1/4 read as the sd of s",
             f"β by {beta_estimator}; band and bars: range of all estimators")
    for ax, text, y, va in zip(axes, notes, (0.03, 0.03, 0.97), ("bottom", "bottom", "top")):
        ax.text(0.02, y, text, transform=ax.transAxes, ha="left", va=va, fontsize=5.5)
    axes[-1].set_xlabel("min. contact separation (deg; DEM fabrics: median)", fontsize=7)
    _legend(axes[0].figure, closures, cols, list(dict.fromkeys(points["fabric"])))
