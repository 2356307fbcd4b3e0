"""Per-solve numbers, verdicts against the paper and sensitivity.md; see
:mod:`edwards.studies.sensitivity`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ...base import paper
from ...formats.fits_json import DemFits

#: The paper's theory values (:mod:`edwards.base.paper`).
PAPER_SIGMA = paper.SIGMA
PAPER_BETA = paper.BETA
#: Relative tolerance at which a theory value "reaches" the paper's (the report's).
TOLERANCE = 0.10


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
    """:func:`edwards.stats.distances.rebin_density` (its home)."""
    from ...stats.distances import rebin_density as _rebin

    return _rebin(density, edges, new_edges)


def pf_features_density(P_f, edges) -> dict[str, float]:
    r"""``p0`` and ``tail_slope`` of a P_f density (B,) on ``edges`` (B+1,) in f/<f> by the one
    definition, :func:`edwards.stats.fits.density_features` (NaN where it gives none)."""
    from ...stats import fits

    f = fits.density_features(P_f, edges)
    return {
        k: float("nan") if f[k]["value"] is None else float(f[k]["value"])
        for k in ("p0", "tail_slope")
    }


def dem_reference(dem_fits: DemFits, beta_estimator: str = "mle", z: str = "4") -> dict:
    """The DEM Z = ``z`` population's values from ``dem_fits.json``: ``sigma`` (maximum
    likelihood), ``sd`` (its ``sigma_sd`` estimate, the standard deviation of s, where fitted;
    else the rms of s implied by σ, :func:`rms_s_from_sigma`), ``beta`` by ``beta_estimator``
    where fitted (else maximum likelihood), and ``sd_source``, ``beta_estimator`` saying which
    was used."""
    sig, b = dem_fits.estimate("sigma", z), dem_fits.estimate("beta", z)
    if not (sig.fitted and b.fitted):
        raise ValueError(f"{dem_fits.path}: population Z = {z} is not fitted")
    sd, est = dem_fits.estimate("sigma_sd", z), dem_fits.estimate("beta", z, beta_estimator)
    return {
        "sigma": sig.value,
        "sd": sd.value if sd.fitted else rms_s_from_sigma(sig.value),
        "sd_source": "sigma_sd" if sd.fitted else "rms of s from sigma",
        "beta": est.value if est.fitted else b.value,
        "beta_estimator": beta_estimator if est.fitted else "mle",
    }


def summary_row(result, info: Mapping, dem_densities: Mapping, s_sd: float) -> dict:
    """One row of sensitivity.csv from a solve (a :class:`edwards.transport.TransportResult`),
    its fabric ``info`` (:func:`select_fabric`, plus ``bootstrap`` if any), the DEM densities
    (:func:`edwards.stats.distances.dem_densities`) and the standard deviation of s."""
    from ...stats.distances import l1_distance, theory_densities

    row = {
        "fabric": info["fabric"],
        "kind": info["kind"],
        "closure": result.mode,
        "x_deg": info.get("min_separation_deg", info["median_min_separation_deg"]),
        "median_min_separation_deg": info["median_min_separation_deg"],
        "fabric_a2": info.get("mean_anisotropy", float("nan")),
        "n_available": info["n_available"],
        "n_fabrics": int(result.n_fabrics),
        "n_loads": int(result.n_loads),
    }
    row.update({f"sigma_{k}": float(v) for k, v in result.sigma.items() if k != "sd"})
    row["sigma_sd"] = float(s_sd)
    row.update({f"beta_{k}": float(v) for k, v in result.beta.items()})
    from ...transport import BETA_PAPER_ESTIMATOR

    row["beta_paper"] = row[f"beta_{BETA_PAPER_ESTIMATOR}"]
    bvals = [v for k, v in row.items() if k.startswith("beta_") and k != "beta_paper"]
    fin = [v for v in bvals if np.isfinite(v)]  # a fit at a bound is NaN ("not fitted")
    row["beta_min"], row["beta_max"] = (
        (float(min(fin)), float(max(fin))) if fin else (float("nan"), float("nan"))
    )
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


def bootstrap_fabric(theta, n_replicates: int, rng: np.random.Generator, solve_kw: Mapping) -> dict:
    """Standard deviations of σ (``mle``), of the sd of s and of β (the paper's estimator)
    over ``n_replicates`` solves on fabrics resampled with replacement from ``theta`` (F, 4):
    the sampling error of a fabric known only through F quadruples. ``solve_kw``: keyword
    arguments of :func:`edwards.transport.solve` (the loads are the same in every replicate).
    """
    from ...transport import BETA_PAPER_ESTIMATOR, solve

    vals = []
    for _ in range(int(n_replicates)):
        idx = np.sort(rng.integers(0, theta.shape[0], size=theta.shape[0]))
        r = solve(theta[idx], keep_states=True, **solve_kw)
        vals.append((r.sigma["mle"], state_sd(r.weights, r.s), r.beta[BETA_PAPER_ESTIMATOR]))
    if len(vals) < 2:
        return {}
    sd = np.std(np.asarray(vals), axis=0, ddof=1)
    return {
        "n": len(vals),
        "sigma_mle": float(sd[0]),
        "sigma_sd": float(sd[1]),
        "beta_paper": float(sd[2]),
    }


# ----------------------------------------------------------------------------- verdicts
def deviation(row: Mapping, sigma_column: str, beta_column: str = "beta_paper") -> float:
    """Largest relative deviation of a row's (σ, β) from the paper's (1/4, 5); infinite if
    either is not fitted (NaN)."""
    d = (abs(row[sigma_column] / PAPER_SIGMA - 1), abs(row[beta_column] / PAPER_BETA - 1))
    return max(d) if all(math.isfinite(x) for x in d) else math.inf


def _reaches_beta_band(row: Mapping) -> bool:
    lo, hi = row["beta_min"], row["beta_max"]
    return lo * (1 - 1e-12) <= PAPER_BETA * (1 + TOLERANCE) and hi >= PAPER_BETA * (1 - TOLERANCE)


def _pt(row: Mapping, sigma_column: str) -> str:
    return (
        f"({row['fabric']}, {row['closure']}) with σ = {row[sigma_column]:.3f} "
        f"({row[sigma_column] / PAPER_SIGMA - 1:+.0%}) and β = {row['beta_paper']:.2f} "
        f"({row['beta_paper'] / PAPER_BETA - 1:+.0%})"
    )


READINGS = (
    ("sigma_mle", "σ read as the Gaussian parameter of P_s"),
    ("sigma_sd", "σ read as the standard deviation of s"),
)


def recommendation(records: Sequence[Mapping], beta_estimator: str) -> list[str]:
    """Sentences from the numbers: for each reading of σ the (fabric, closure) closest to the
    paper's (σ = 1/4, β = 5) (smallest largest relative deviation, β by ``beta_estimator``),
    which solves reach both within ±:data:`TOLERANCE`, and which would with some β estimator
    (the estimators' range overlapping 5 ± 10 %). The first sentence is the one to quote."""
    out = []
    for col, text in READINGS:
        best = min(records, key=lambda r: deviation(r, col))
        ok = [r for r in records if deviation(r, col) <= TOLERANCE]
        band = [
            r
            for r in records
            if abs(r[col] / PAPER_SIGMA - 1) <= TOLERANCE and _reaches_beta_band(r) and r not in ok
        ]
        s = (
            f"With {text} and β by `{beta_estimator}`, the closest to the paper's "
            f"(σ = 1/4, β = 5) is {_pt(best, col)}; "
        )
        if ok:
            s += (
                "within ±10% of both: "
                + "; ".join(f"({r['fabric']}, {r['closure']})" for r in ok)
                + "."
            )
        else:
            s += f"no (fabric, closure) reaches both within ±{TOLERANCE:.0%}."
        if band:
            s += (
                " With another β estimator inside its range, both would be reached by "
                + "; ".join(
                    f"({r['fabric']}, {r['closure']}: β {r['beta_min']:.2f}–{r['beta_max']:.2f})"
                    for r in band
                )
                + "."
            )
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
        rs = [
            r
            for r in records
            if r["closure"] == closure and np.isfinite(r.get("fabric_a2", np.nan))
        ]
        if len(rs) < 4:
            continue
        rho = {
            (q, x): spearmanr([r[q] for r in rs], [r[x] for r in rs])[0]
            for q in ("sigma_mle", "beta_paper")
            for x in ("fabric_a2", "median_min_separation_deg")
        }
        sep = "median_min_separation_deg"
        out.append(
            f"Across the {len(rs)} fabrics of closure `{closure}`, the rank correlation "
            f"with the mean grain anisotropy a₂ is {rho['sigma_mle', 'fabric_a2']:+.2f} "
            f"for σ and {rho['beta_paper', 'fabric_a2']:+.2f} for β; with the median "
            f"minimum contact separation {rho['sigma_mle', sep]:+.2f} and "
            f"{rho['beta_paper', sep]:+.2f}."
        )
    return out


MD_COLUMNS = (
    ("fabric", "fabric"),
    ("closure", "closure"),
    ("n_fabrics", "F"),
    ("median_min_separation_deg", "median min sep (°)"),
    ("fabric_a2", "a₂"),
    ("sigma_mle", "σ mle"),
    ("sigma_lsq", "σ lsq"),
    ("sigma_sd", "sd(s)"),
    ("beta_moments", "β moments"),
    ("beta_mle", "β mle"),
    ("beta_lsq", "β lsq"),
    ("beta_lsq_log", "β lsq_log"),
    ("beta_tail", "β tail"),
    ("pf_p0", "P_f(0)"),
    ("pf_tail_slope", "tail slope"),
    ("l1_P_f", "L1 P_f"),
    ("l1_P_s", "L1 P_s"),
    ("l1_P_t", "L1 P_t"),
    ("iterations", "iter."),
    ("converged", "conv."),
    ("note", "note"),
)


def _note(r: Mapping, min_fabrics: int) -> str:
    parts = []
    if r.get("small_sample"):
        parts.append(f"small sample: {r['n_available']} < {min_fabrics} grains")
    if np.isfinite(r.get("boot_sd_sigma_mle", np.nan)):
        parts.append(
            f"bootstrap sd: σ ±{r['boot_sd_sigma_mle']:.3f}, sd(s) "
            f"±{r['boot_sd_sigma_sd']:.3f}, β ±{r['boot_sd_beta_paper']:.2f}"
        )
    return "; ".join(parts)


def markdown(
    records: Sequence[Mapping],
    dem_ref: Mapping,
    *,
    scene: str,
    beta_estimator: str,
    min_fabrics: int,
) -> str:
    """sensitivity.md: recommendation sentences, the DEM's reference values, one row per
    solve."""
    head = [h for _, h in MD_COLUMNS]
    lines = [
        f"# Fabric and closure sensitivity of the theory (scene `{scene}`)",
        "",
        "**Recommendation.** " + recommendation(records, beta_estimator)[0],
        "",
    ]
    lines += [f"- {s}" for s in recommendation(records, beta_estimator)[1:]]
    lines += [
        "",
        f"Paper: σ = 1/4, β = 5 (theory); DEM Z = 4 population of this scene "
        f"(dem_fits.json): σ = {dem_ref['sigma']:.3f} (mle), sd(s) = {dem_ref['sd']:.3f} "
        f"({dem_ref['sd_source']}), β = {dem_ref['beta']:.2f} "
        f"({dem_ref['beta_estimator']}). A value reaches the paper's "
        f"within ±{TOLERANCE:.0%}. σ mle/lsq: Gaussian parameter of P_s ∝ cos(πs/2) "
        "exp(−s²/2σ²); sd(s): standard deviation of s. L1: shape distance to the DEM's "
        "P_f, P_s, P_t (all non-rattlers). median min sep: median over quadruples of the "
        "smallest gap between contacts (synthetic fabrics: the hard-core bound is in "
        "the name); a₂: mean over grains of |⟨exp(2iθ)⟩| over their four contacts.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for r in records:
        cells = []
        for k, _ in MD_COLUMNS:
            v = _note(r, min_fabrics) if k == "note" else r.get(k)
            if isinstance(v, bool):
                cells.append("yes" if v else "**no**")
            elif isinstance(v, float):
                cells.append(
                    "–"
                    if not math.isfinite(v)
                    else f"{v:.1f}"
                    if k.startswith("median")
                    else f"{v:.3f}"
                )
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
            return line[len("**Recommendation.** ") :].strip()
    raise ValueError(f"{path}: no '**Recommendation.**' line")
