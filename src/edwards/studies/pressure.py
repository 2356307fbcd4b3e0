r"""The answer across pressure: generated scenes, the jamming exponent, DEM against the FNE,
and the limit p -> 0 (target ``pressure``, outputs under ``results/pressure/``).

Planning (:func:`plan`): the ``pressure:`` block names a ``base`` scene (the paper scene by
default), ``common`` overrides of it (scene keys, ``n_seeds``; ``theory``, ``fit``, ``fne``
merged key by key: :func:`edwards.studies.tradeoff.apply_overrides`) and a list of ``pressures``,
each a number or a mapping ``{pressure: p, <overrides>}`` (e.g. a looser force tolerance at
1e-5, the float64 floor). One scene per pressure, named :func:`scene_name` (``pressure_p1e-03``),
with ``loadings = [pressure.loading]``; a pressure whose scene equals the base *is* the base.
Reuse (:func:`edwards.pipeline.config.assign_reuse`): a generated scene whose DEM keys equal
those of the base or of another scene that makes its own packings (e.g. a tradeoff scene) and
whose seeds are a subset of its seeds reuses those packings (and, with equal seeds and
boundary width, its tables). ``variants``: other scenes at one of the study's pressures, each
compared with the study's own there -- ``{name, pressure, <overrides>}`` makes the scene
``pressure_p1e-03_<name>`` (another packing protocol: ``ladder: []``; another size:
``n_grains``), ``{name, pressure, scene}`` takes an existing scene (the paper scene at 1e-4).

Analysis (pure functions; inputs already loaded):

- :func:`fit_power_law`: :math:`\langle Z\rangle - 4 = A p^a` (O'Hern et al. 2003: a = 1/2
  near jamming) on the per-packing interior :math:`\langle Z\rangle` (non-rattlers outside
  the boundary layer, the tables' grains), by weighted least squares on the per-pressure
  means (``scipy.optimize.curve_fit``, weights the standard errors over packings); the 95%
  intervals of a and A are percentiles of a seeded bootstrap over packings within each
  pressure (the curve_fit covariance is reported beside them).
- :func:`rows_at_pressure`: per Z and quantity (sd(s), beta by maximum likelihood) the DEM
  with its bootstrap interval (``dem_fits.json``), the FNE's mean, member sd and Monte Carlo
  error (``fne/summary.json``), the theory by coordination number (``full_by_z``,
  ``dem_p_by_z``), the paper's 1/Z and 2Z - 4, and :math:`z = (\mathrm{DEM} -
  \overline{\mathrm{FNE}}) / \mathrm{sd_{members}}`: "is the DEM a typical member of the FNE?".
- :func:`chi_square`: the z's of one pressure and quantity combined as
  :math:`\chi^2 = \sum_Z z_Z^2` with one degree of freedom per Z, *assuming the populations'
  z's independent* (the populations are disjoint sets of grains, but they share one contact
  network, so forces of neighbouring grains of different Z are correlated; the p-value is
  indicative). sd(s) at Z = 3 is fixed by the fabric (every measure gives the DEM's) and is
  left out.
- :func:`typicality`, :func:`correlated_tests`: the same question with the correlations
  between populations measured from the FNE's members: Hotelling's test of one point against
  the members (:math:`D^2 = d^\top \hat\Sigma^{-1} d`, an F distribution with the members'
  effective number), for the DEM and for the analytic centre of the same polytopes (another
  point measure): where the centre is not typical the test tells measures apart.
- :func:`variant_comparison`: a variant's DEM values against the study's own at the same
  pressure (difference and its z) and each one's answer against its own FNE.
- :func:`extrapolate`: per Z and quantity, a weighted linear fit of the DEM's values against
  :math:`x = \langle Z\rangle - 4` (weights from the 95% intervals, half width / 1.96), the
  intercept at x = 0 with a 95% interval (covariance scaled by the reduced chi-square when it
  exceeds 1, Birge), and whether the paper's value lies inside.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg as sla
from scipy import optimize, stats

from ..base import paper
from ..base.numbers import finite
from ..pipeline.config import ConfigError, assign_reuse
from ..report.byz import fixed_by_fabric
from ..stats import headline as _headline
from .tradeoff import MERGED_BLOCKS, _fmt, apply_overrides

PREFIX = "pressure_"
#: Z populations of the table: the paper's (3, 4, 5) and 6 (the mixture modes' default
#: populations; few grains, and the crystallisation flag's coordination).
Z_POPULATIONS = (*(int(z) for z in paper.Z_POPULATIONS), 6)
#: (key, dem_fits group, dem_fits estimator, FNE summary key, theory group, theory estimator,
#: paper's value as a function of Z): the quantities compared.
QUANTITIES = (
    ("sd_s", "sigma_sd", None, "sd_s", "sigma", "sd", lambda z: 1.0 / z),
    (
        "beta",
        "beta",
        "mle",
        "beta_mle",
        "beta",
        _headline.headline("beta"),
        lambda z: 2.0 * z - 4.0,
    ),
)
#: Theory modes by coordination number shown beside the DEM and the FNE.
THEORY_MODES = ("full_by_z", "dem_p_by_z")
#: The label of the study's own scenes (those of ``pressures``), against which every variant
#: (another packing protocol, another size) is compared.
DEFAULT_VARIANT = "default"


class PressureError(ConfigError):
    """A ``pressure:`` block that cannot be planned; the message names the entry."""


# ----------------------------------------------------------------------------- planning
def scene_name(pressure: float) -> str:
    """Name of the generated scene at ``pressure``: ``pressure_p1e-03``."""
    return f"{PREFIX}p{_fmt(float(pressure))}"


def _entry(item, i: int) -> dict:
    """One ``pressures`` entry as overrides with ``pressure`` (a number or a mapping)."""
    where = f"pressure.pressures[{i}]"
    own = dict(item) if isinstance(item, Mapping) else {"pressure": item}
    p = own.get("pressure")
    if isinstance(p, bool) or not isinstance(p, (int, float)) or not (math.isfinite(p) and p > 0):
        raise PressureError(f"{where}: pressure = {p!r}: must be a number > 0")
    own["pressure"] = float(p)
    return own


def _owners(scenes: Mapping, base_name: str) -> list[tuple[str, Mapping]]:
    """Existing scenes that make their own packings (candidates for reuse), base excluded."""
    return [
        (n, s) for n, s in sorted(scenes.items()) if n != base_name and not s.get("packings_from")
    ]


def _scene_at(base: Mapping, common: Mapping, own: Mapping, loading: str, where: str) -> dict:
    """The base with the common and the entry's overrides (``theory``, ``fit`` and ``fne``
    merged key by key, the entry's last) and ``loadings = [loading]``."""
    merged = {**common, **own}
    for sub in MERGED_BLOCKS:
        if sub in common and sub in own:
            merged[sub] = {**common[sub], **own[sub]}
    sc = apply_overrides(base, merged, where=where)
    sc["loadings"] = [loading]
    return sc


def _variant_entry(item, i: int, pressures: Sequence[float]) -> tuple[str, dict]:
    """(name, the rest with ``pressure``) of one ``variants`` entry; its pressure must be one
    of the study's (a variant is compared at equal pressure)."""
    where = f"pressure.variants[{i}]"
    if not isinstance(item, Mapping) or not isinstance(item.get("name"), str):
        raise PressureError(f"{where} = {item!r}: need a mapping with a name and a pressure")
    own = dict(item)
    name = own.pop("name")
    if not name or name == DEFAULT_VARIANT or not name.replace("_", "").isalnum():
        raise PressureError(
            f"{where}: name = {name!r}: need letters, digits and _ (not {DEFAULT_VARIANT!r})"
        )
    own = _entry(own, i)
    if not any(math.isclose(own["pressure"], p, rel_tol=1e-12) for p in pressures):
        raise PressureError(
            f"{where} ({name}): pressure = {own['pressure']:g} is not one of the study's "
            f"pressures {[float(p) for p in pressures]}: a variant is compared at equal pressure"
        )
    return name, own


def _existing_variant(own: Mapping, scenes: Mapping, loading: str, where: str) -> str:
    """The scene an entry ``{scene: name, pressure: p}`` names, checked: it exists, is at p,
    lists the study's loading; no other key."""
    name = own["scene"]
    extra = sorted(set(own) - {"scene", "pressure"})
    if extra:
        raise PressureError(f"{where}: scene = {name!r} takes no overrides (got {extra})")
    sc = scenes.get(name)
    if sc is None:
        raise PressureError(f"{where}: scene = {name!r}: no such scene (defined: {sorted(scenes)})")
    if not math.isclose(float(sc["pressure"]), own["pressure"], rel_tol=1e-12):
        raise PressureError(
            f"{where}: scene {name!r} is at p = {sc['pressure']:g}, not {own['pressure']:g}"
        )
    if loading not in sc.get("loadings", []):
        raise PressureError(f"{where}: scene {name!r} does not solve the loading {loading!r}")
    return name


def _variants(block, scenes, base, common, at, new) -> list[dict]:
    """The variants' rows; generated variant scenes are added to ``new`` (module docstring)."""
    rows = []
    for i, item in enumerate(block.get("variants") or []):
        label, own = _variant_entry(item, i, list(at))
        where = f"pressure.variants[{i}] ({label})"
        if "scene" in own:
            name = _existing_variant(own, scenes, block["loading"], where)
        else:
            sc = _scene_at(base, common, own, block["loading"], where)
            sc.pop("packings_from", None)
            sc.pop("tables_from", None)
            ref = next(v for p, v in at.items() if math.isclose(p, own["pressure"], rel_tol=1e-12))
            if sc == ref:
                raise PressureError(f"{where}: the same scene as the study's at this pressure")
            name = f"{scene_name(own['pressure'])}_{label}"
            if name in new:
                raise PressureError(f"{where}: variant {label!r} is listed twice")
            new[name] = sc
        rows.append({"pressure": own["pressure"], "scene": name, "index": i, "variant": label})
    return rows


def plan(block: Mapping, scenes: Mapping) -> tuple[dict, list[dict]]:
    """Generated scenes and the study's rows (module docstring).

    ``block``: the validated ``pressure:`` block (``base``, ``loading``, ``common``,
    ``pressures``, ``variants``); ``scenes``: every scene so far (the base and any generated
    ones, which may be reused). Returns ``(new_scenes, rows)``: ``new_scenes`` {name: scene}
    to add; ``rows`` one per pressure, sorted by pressure (``pressure``, ``scene``,
    ``index``, ``variant`` = :data:`DEFAULT_VARIANT`), then one per ``variants`` entry
    (``variant`` its name; its scene ``pressure_p1e-03_<name>`` made from the entry's
    overrides, or the existing scene it names with ``scene:``). Raises
    :class:`PressureError` naming the entry.
    """
    base_name = block["base"]
    if base_name not in scenes:
        raise PressureError(
            f"pressure.base = {base_name!r}: no such scene (defined: {sorted(scenes)})"
        )
    base = scenes[base_name]
    common = dict(block.get("common") or {})
    items = list(block.get("pressures") or [])
    if len(items) < 2:
        raise PressureError(f"pressure.pressures = {items!r}: need at least 2 pressures")
    new, rows, at = {}, [], {}
    for i, item in enumerate(items):
        own = _entry(item, i)
        where = f"pressure.pressures[{i}] (p = {own['pressure']:g})"
        sc = _scene_at(base, common, own, block["loading"], where)
        if sc == {**base, "loadings": sc["loadings"]} and block["loading"] in base["loadings"]:
            name = base_name
        else:
            name = scene_name(own["pressure"])
            if name in new:
                raise PressureError(f"{where}: pressure {own['pressure']:g} is listed twice")
            sc.pop("packings_from", None)
            sc.pop("tables_from", None)
            new[name] = sc
        at[own["pressure"]] = sc
        rows.append(
            {"pressure": own["pressure"], "scene": name, "index": i, "variant": DEFAULT_VARIANT}
        )
    rows.sort(key=lambda r: r["pressure"])
    rows += _variants(block, scenes, base, common, at, new)
    assign_reuse(base_name, base, new, others=_owners(scenes, base_name))
    return new, rows


# ----------------------------------------------------------------------------- <Z> - 4 vs p
def _power(p, amp, a):
    return amp * np.power(p, a)


def _fit_means(p, means, sem, p0=None) -> tuple[float, float, np.ndarray]:
    """(A, a, covariance) of the weighted fit of ``means - 4 = A p^a`` (start: ``p0``, else
    a straight line through the positive ``ln(means - 4)``; means at or below 4 -- a finite
    packing's interior can be hypostatic at the lowest pressures -- enter the fit itself)."""
    if p0 is None:
        pos = means > 4.0
        if np.count_nonzero(pos) < 2:
            raise ValueError("fewer than 2 pressures with <Z> > 4: no power law to start from")
        a0, ln_a0 = np.polyfit(np.log(p[pos]), np.log(means[pos] - 4.0), 1)
        p0 = (math.exp(ln_a0), a0)
    sig = sem if np.all(sem > 0) else None
    (amp, a), cov = optimize.curve_fit(
        _power, p, means - 4.0, p0=p0, sigma=sig, absolute_sigma=False, maxfev=10000
    )
    return float(amp), float(a), cov


def fit_power_law(
    pressures: Sequence[float],
    mean_z: Sequence[Sequence[float]],
    *,
    n_bootstrap: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> dict:
    r"""Fit :math:`\langle Z\rangle - 4 = A p^a` to per-packing interior means.

    Parameters
    ----------
    pressures : (P,) target pressures (units of the contact stiffness, P >= 2).
    mean_z : P sequences, the interior non-rattler :math:`\langle Z\rangle` of each packing
        at that pressure (at least one each; standard errors need two).
    n_bootstrap, seed : replicates of the bootstrap over packings (within each pressure) and
        the seed of its ``numpy.random.Generator``.

    Returns ``A``, ``a`` (point fit), ``A_ci``, ``a_ci`` (bootstrap percentile intervals),
    ``A_se``, ``a_se`` (curve_fit covariance), ``pressures``, ``mean``, ``sem`` (P,),
    ``n_bootstrap`` and
    ``replicates`` (the bootstrap ``[A, a]`` pairs: :func:`edwards.stats.scaling.reference`
    turns them into the interval of <Z> at one pressure).
    """
    p = np.asarray(pressures, np.float64)
    groups = [np.asarray(g, np.float64) for g in mean_z]
    if p.size < 2 or len(groups) != p.size or any(g.size == 0 for g in groups):
        raise ValueError("need >= 2 pressures, each with >= 1 packing")
    means = np.array([g.mean() for g in groups])
    sem = np.array([g.std(ddof=1) / math.sqrt(g.size) if g.size > 1 else 0.0 for g in groups])
    amp, a, cov = _fit_means(p, means, sem)
    rng = np.random.default_rng(seed)
    reps = []
    for _ in range(int(n_bootstrap)):
        draws = [g[rng.integers(0, g.size, g.size)] for g in groups]
        m = np.array([d.mean() for d in draws])
        s = np.array([d.std(ddof=1) / math.sqrt(d.size) if d.size > 1 else 0.0 for d in draws])
        try:
            reps.append(_fit_means(p, m, s, p0=(amp, a))[:2])
        except (RuntimeError, ValueError):
            continue
    q = 100 * np.array([(1 - level) / 2, (1 + level) / 2])
    r = np.array(reps) if reps else np.full((1, 2), np.nan)
    return {
        "A": amp,
        "a": a,
        "A_ci": [float(v) for v in np.percentile(r[:, 0], q)],
        "a_ci": [float(v) for v in np.percentile(r[:, 1], q)],
        "A_se": float(math.sqrt(cov[0, 0])),
        "a_se": float(math.sqrt(cov[1, 1])),
        "pressures": p.tolist(),
        "mean": means.tolist(),
        "sem": sem.tolist(),
        "n_bootstrap": len(reps),
        "replicates": r.tolist() if reps else [],
    }


def packing_mean_z(seed, z, rattler) -> dict[int, float]:
    """{seed: mean Z of its non-rattlers} from the tables' grain columns (each (G,))."""
    seed, z, keep = np.asarray(seed), np.asarray(z, np.float64), ~np.asarray(rattler, bool)
    return {int(s): float(z[keep & (seed == s)].mean()) for s in np.unique(seed[keep])}


# ----------------------------------------------------------------------------- per Z
def dem_value(dem_fits: Mapping, group: str, est: str | None, z) -> tuple:
    """(value, lo, hi) of one population's fit in a ``dem_fits.json`` mapping (None absent)."""
    e = (dem_fits.get(group) or {}).get(str(z)) or {}
    if est is not None:
        e = (e.get("estimators") or {}).get(est) or {}
    ci = e.get("ci95") or [None, None]
    return finite(e.get("value")), finite(ci[0]), finite(ci[1])


def mixture_values(result) -> dict[int, dict[str, float]]:
    """{Z: {quantity: value}} of a theory by coordination number (a
    :class:`edwards.transport.TheoryResult`: ``populations[Z].sigma`` / ``.beta`` dicts)."""
    out = {}
    for z, pop in result.populations.items():
        out[int(z)] = {
            key: finite(getattr(pop, tg).get(te)) for key, _, _, _, tg, te, _ in QUANTITIES
        }
    return out


def z_value(dem, fne_mean, fne_sd):
    """(DEM - FNE mean) / sd over FNE members; None if undefined (sd 0 or a value absent)."""
    if dem is None or fne_mean is None or not fne_sd:
        return None
    return (dem - fne_mean) / fne_sd


def rows_at_pressure(
    scene: str,
    pressure: float,
    dem_fits: Mapping,
    fne: Mapping | None,
    theory: Mapping[str, Mapping],
    zs: Sequence[int] = Z_POPULATIONS,
    variant: str = DEFAULT_VARIANT,
) -> list[dict]:
    """One record per (Z, quantity) at one pressure (module docstring).

    ``dem_fits``: the scene's ``dem_fits.json`` mapping; ``fne``: its ``fne/summary.json``
    mapping (None: no FNE); ``theory`` {mode: :func:`mixture_values`}; ``variant`` the
    label of the scene (:data:`DEFAULT_VARIANT` or a ``variants`` entry's name).
    ``centre`` and ``zscore_centre``: the analytic centre's value and its z against the
    FNE (None when the summary has no centre).
    """
    mean_z = float(dem_fits["mean_Z_nonrattler"])
    nums = (fne or {}).get("numbers", {})
    centre = (fne or {}).get("centre") or {}
    out = []
    for key, group, est, fkey, _, _, paper_of in QUANTITIES:
        for z in zs:
            dem, lo, hi = dem_value(dem_fits, group, est, z)
            f = nums.get(f"{fkey}_{z}") or {}
            rec = {
                "scene": scene,
                "variant": variant,
                "pressure": float(pressure),
                "mean_Z": mean_z,
                "dZ": mean_z - 4.0,
                "z": int(z),
                "quantity": key,
                "fraction": finite((dem_fits.get("Z_fraction") or {}).get(str(z))),
                "dem": dem,
                "dem_lo": lo,
                "dem_hi": hi,
                "fne_mean": finite(f.get("mean")),
                "fne_sd": finite(f.get("sd")),
                "fne_mc_error": finite(f.get("mc_error")),
                "fixed_by_fabric": fixed_by_fabric(key, z),
                "paper": paper_of(z),
            }
            rec["zscore"] = z_value(dem, rec["fne_mean"], rec["fne_sd"])
            rec["centre"] = finite(centre.get(f"{fkey}_{z}"))
            rec["zscore_centre"] = z_value(rec["centre"], rec["fne_mean"], rec["fne_sd"])
            for mode in THEORY_MODES:
                rec[mode] = (theory.get(mode) or {}).get(int(z), {}).get(key)
            out.append(rec)
    return out


def _tested_groups(records: Sequence[Mapping]) -> list[tuple[tuple, list]]:
    """((pressure, scene, quantity), records) sorted, of the records with a z that the
    fabric does not fix: what the combined tests combine."""
    groups: dict = {}
    for r in records:
        if r["zscore"] is not None and not r["fixed_by_fabric"]:
            groups.setdefault((r["pressure"], r["scene"], r["quantity"]), []).append(r)
    return sorted(groups.items())


def chi_square(records: Sequence[Mapping]) -> list[dict]:
    """Per (scene, quantity): chi2 = sum of z^2 over Z (fixed-by-fabric rows and rows
    without a z left out), dof, the p-value (``scipy.stats.chi2.sf``), the Z's used.
    Assumes the populations' z's independent (module docstring)."""
    out = []
    for (p, scene, q), rs in _tested_groups(records):
        chi2 = float(sum(r["zscore"] ** 2 for r in rs))
        out.append(
            {
                "pressure": p,
                "scene": scene,
                "variant": rs[0]["variant"],
                "quantity": q,
                "chi2": chi2,
                "dof": len(rs),
                "p_value": float(stats.chi2.sf(chi2, len(rs))),
                "zs": [r["z"] for r in rs],
            }
        )
    return out


def typicality(d, members, *, n_eff: float | None = None, level: float = 0.95) -> dict:
    r"""Is a point d away from the FNE mean a typical member? Hotelling's test of one new
    observation against the members' mean and covariance.

    ``d`` (q,): point minus the members' mean per population; ``members`` (S, q): the members'
    values (their sample covariance :math:`\hat\Sigma` carries the correlations between
    populations, which share one contact network); ``n_eff``: the effective number of
    independent members (the members are autocorrelated along their chains; default S).

    .. math::  D^2 = d^\top \hat\Sigma^{-1} d, \qquad
               F = \frac{n}{n+1}\,\frac{n-q}{q(n-1)}\,D^2 \sim F(q, n-q)

    for a point drawn from the members' (Gaussian) distribution, n = ``n_eff``. Returns
    ``d2``, ``p_value`` (``scipy.stats.f.sf``), ``critical`` (the D^2 at which p = 1 -
    ``level``: the threshold, from the data), ``n``, ``dim`` and ``max_abs_corr`` (the largest
    correlation between two populations); p_value and critical None when n <= q or the
    covariance is singular.
    """
    d = np.asarray(d, np.float64)
    X = np.asarray(members, np.float64)
    q = int(d.size)
    n = float(X.shape[0] if n_eff is None else min(float(n_eff), X.shape[0]))
    out = {"d2": None, "p_value": None, "critical": None, "n": n, "dim": q, "max_abs_corr": None}
    if q == 0 or X.shape[0] < 2 or X.shape[1] != q:
        return out
    C = np.atleast_2d(np.cov(X, rowvar=False))
    sd = np.sqrt(np.diag(C))
    if not np.all(sd > 0):
        return out
    R = C / np.outer(sd, sd)
    out["max_abs_corr"] = float(np.max(np.abs(R - np.eye(q)))) if q > 1 else 0.0
    try:
        d2 = float(d @ sla.solve(C, d, assume_a="pos"))
    except (sla.LinAlgError, ValueError):
        return out
    out["d2"] = d2
    if n <= q + 0.5:
        return out
    scale = n / (n + 1.0) * (n - q) / (q * (n - 1.0))
    out["p_value"] = float(stats.f.sf(scale * d2, q, n - q))
    out["critical"] = float(stats.f.ppf(level, q, n - q) / scale)
    return out


def correlated_tests(records: Sequence[Mapping], fne: Mapping[str, Mapping | None]) -> list[dict]:
    """Per (scene, quantity): :func:`typicality` of the DEM and of the analytic centre, over
    the populations with a z (fixed-by-fabric rows left out), with the members of
    ``fne[scene]`` (an ``fne/summary.json`` mapping with ``members``) and n_eff the smallest
    ESS of those populations' numbers. Scenes without members are left out."""
    fkeys = {q[0]: q[3] for q in QUANTITIES}
    out = []
    for (p, scene, q), rs in _tested_groups(records):
        summary = fne.get(scene) or {}
        names = [f"{fkeys[q]}_{r['z']}" for r in rs]
        members = summary.get("members") or {}
        if not all(n in members for n in names):
            continue
        X = np.array([members[n] for n in names]).T
        ess = [float(summary["numbers"][n].get("ess", X.shape[0])) for n in names]
        n_eff = min([X.shape[0], *(e for e in ess if math.isfinite(e))])
        rec = {
            "pressure": p,
            "scene": scene,
            "variant": rs[0]["variant"],
            "quantity": q,
            "zs": [r["z"] for r in rs],
            "dem": typicality([r["dem"] - r["fne_mean"] for r in rs], X, n_eff=n_eff),
        }
        have_centre = all(r["centre"] is not None for r in rs)
        rec["centre"] = (
            typicality([r["centre"] - r["fne_mean"] for r in rs], X, n_eff=n_eff)
            if have_centre
            else None
        )
        out.append(rec)
    return out


def variant_comparison(records: Sequence[Mapping]) -> list[dict]:
    """Per variant (not :data:`DEFAULT_VARIANT`), Z and quantity: the DEM's value against the
    study's own scene's at the same pressure, the difference and its z (standard errors from the 95%
    intervals, half width / 1.96, the two sets of packings independent); None where a value
    or an interval is missing."""
    ref = {
        (r["pressure"], r["quantity"], r["z"]): r
        for r in records
        if r["variant"] == DEFAULT_VARIANT
    }
    out = []
    for r in records:
        if r["variant"] == DEFAULT_VARIANT:
            continue
        b = ref.get((r["pressure"], r["quantity"], r["z"]))
        if b is None:
            continue
        vals = (r["dem"], r["dem_lo"], r["dem_hi"], b["dem"], b["dem_lo"], b["dem_hi"])
        diff = zd = None
        if all(v is not None for v in vals):
            se = math.hypot(r["dem_hi"] - r["dem_lo"], b["dem_hi"] - b["dem_lo"]) / (
                2 * 1.959963984540054
            )
            diff = r["dem"] - b["dem"]
            zd = diff / se if se > 0 else None
        out.append(
            {
                "pressure": r["pressure"],
                "variant": r["variant"],
                "scene": r["scene"],
                "default_scene": b["scene"],
                "quantity": r["quantity"],
                "z": r["z"],
                "fixed_by_fabric": r["fixed_by_fabric"],
                "default": b["dem"],
                "default_ci": [b["dem_lo"], b["dem_hi"]],
                "other": r["dem"],
                "other_ci": [r["dem_lo"], r["dem_hi"]],
                "difference": diff,
                "z_difference": zd,
                "zscore_default": b["zscore"],
                "zscore_other": r["zscore"],
            }
        )
    return out


def extrapolate(x, y, lo, hi, *, level: float = 0.95) -> dict:
    r"""The intercept at x = 0 of a weighted linear fit y = c0 + c1 x.

    ``x`` (P,) :math:`\langle Z\rangle - 4`; ``y`` (P,) values with 95% intervals
    [``lo``, ``hi``] (weights 1 / sd^2, sd = (hi - lo) / (2 x 1.96); equal weights if any is
    missing or zero). Returns ``intercept``, ``slope``, ``ci`` (the intercept's interval at
    ``level``, covariance scaled by max(1, chi2/dof)), ``chi2``, ``dof``; NaN values for
    fewer than 2 points (3 needed for an interval from the scatter).
    """
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    sd = (np.asarray(hi, np.float64) - np.asarray(lo, np.float64)) / (2 * 1.959963984540054)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, sd = x[ok], y[ok], sd[ok]
    nan = {
        "intercept": math.nan,
        "slope": math.nan,
        "ci": [math.nan, math.nan],
        "chi2": math.nan,
        "dof": max(0, int(x.size) - 2),
        "n": int(x.size),
    }
    if x.size < 2:
        return nan
    weighted = bool(np.all(np.isfinite(sd)) and np.all(sd > 0))
    w = 1.0 / sd if weighted else np.ones_like(x)
    (c1, c0), cov = np.polyfit(x, y, 1, w=w, cov="unscaled")
    dof = int(x.size) - 2
    chi2 = float(np.sum((w * (y - (c0 + c1 * x))) ** 2))
    if not weighted:  # unit weights: the scatter is the only yardstick
        cov = cov * (chi2 / dof if dof > 0 else math.nan)
    elif dof > 0:  # Birge: a line that misses the points widens the interval
        cov = cov * max(1.0, chi2 / dof)
    half = float(stats.norm.ppf(0.5 + level / 2) * math.sqrt(cov[1, 1]))
    return {
        "intercept": float(c0),
        "slope": float(c1),
        "ci": [float(c0 - half), float(c0 + half)],
        "chi2": chi2,
        "dof": dof,
        "n": int(x.size),
    }


def limits(records: Sequence[Mapping]) -> list[dict]:
    """Per (Z, quantity): :func:`extrapolate` of the DEM against <Z> - 4 over the pressures
    (the study's own scenes, no variant), the paper's value and whether it lies inside the
    interval (None if no interval)."""
    groups: dict = {}
    for r in records:
        if r["variant"] == DEFAULT_VARIANT:
            groups.setdefault((r["quantity"], r["z"]), []).append(r)
    out = []
    for (q, z), every in sorted(groups.items()):
        rs = [r for r in every if r["dem"] is not None]
        e = extrapolate(
            [r["dZ"] for r in rs],
            [r["dem"] for r in rs],
            [r["dem_lo"] if r["dem_lo"] is not None else math.nan for r in rs],
            [r["dem_hi"] if r["dem_hi"] is not None else math.nan for r in rs],
        )
        paper_v = every[0]["paper"]
        ci = e["ci"]
        inside = (
            None
            if not all(map(math.isfinite, ci)) or paper_v is None
            else bool(ci[0] <= paper_v <= ci[1])
        )
        out.append({"quantity": q, "z": z, **e, "paper": paper_v, "paper_inside": inside})
    return out


# ----------------------------------------------------------------------------- stability
def fne_estimate(scene: Mapping) -> dict:
    r"""Memory and CPU of one packing's FNE before it starts (:func:`edwards.fne.cost.estimate`:
    :math:`k \approx N(\langle Z\rangle - 4)/2` with the measured scaling
    :math:`k/N \approx 0.022 (p/10^{-4})^{0.54}`), with ``gb`` and the limit ``max_gb``."""
    from ..fne import cost

    f = scene.get("fne") or {}
    e = cost.estimate(scene["n_grains"], scene["pressure"], f)
    return {**e, "gb": e["memory_bytes"] / 2**30, "max_gb": float(f.get("max_memory_gb", 4.0))}


def crystal_flags(dem_fits: Mapping, packings: Sequence[Mapping] = ()) -> dict:
    """``z6_fraction`` (interior non-rattlers, ``dem_fits.json``), the packings' largest
    ``psi6_local`` and the warnings (:mod:`edwards.tables.order` thresholds)."""
    from ..tables.order import PSI6_WARN, Z6_WARN

    z6 = finite((dem_fits.get("Z_fraction") or {}).get("6")) or 0.0
    psi = [p["psi6_local"] for p in packings if finite(p.get("psi6_local")) is not None]
    warn = []
    if z6 > Z6_WARN:
        warn.append(f"Z = 6 fraction {z6:.3f} > {Z6_WARN}")
    if psi and max(psi) > PSI6_WARN:
        warn.append(f"psi6 {max(psi):.2f} > {PSI6_WARN}")
    return {
        "z6_fraction": z6,
        "psi6_local_max": max(psi) if psi else None,
        "crystallised": bool(warn),
        "crystal_warnings": "; ".join(warn),
    }


# ----------------------------------------------------------------------------- the study
def pressure_summary(
    row: Mapping,
    dem_fits: Mapping,
    fne: Mapping | None,
    packings: Sequence[Mapping],
    seconds: Mapping[str, float],
) -> dict:
    """One record per pressure: scene, variant, sizes, <Z>, the crystallisation flags, the
    FNE's estimated and measured null-space dimension and memory, its largest split R-hat
    (every packing's traced scalars) and CPU seconds, and the job seconds by rule."""
    nets = [p["network"] for p in (fne or {}).get("packings", [])]
    rhat = [
        finite(d.get("rhat"))
        for p in (fne or {}).get("packings", [])
        for d in (p.get("convergence") or {}).values()
    ]
    rhat = [v for v in rhat if v is not None]
    est = row.get("estimate") or {}
    return {
        "pressure": row["pressure"],
        "scene": row["scene"],
        "variant": row.get("variant", DEFAULT_VARIANT),
        "n_grains": row["n_grains"],
        "n_seeds": len(row["seeds"]),
        "force_tolerance": row["force_tolerance"],
        "packings_from": row.get("packings_from", ""),
        "mean_Z": float(dem_fits["mean_Z_nonrattler"]),
        "dZ": float(dem_fits["mean_Z_nonrattler"]) - 4.0,
        "n_nonrattlers": dem_fits.get("n_nonrattlers"),
        "rattler_fraction": dem_fits.get("rattler_fraction"),
        **crystal_flags(dem_fits, packings),
        "k_estimate": est.get("k"),
        "fne_gb_estimate": est.get("gb"),
        "fne_cpu_s_estimate": est.get("cpu_seconds"),
        "k_measured": float(np.mean([n["k"] for n in nets])) if nets else None,
        "k_per_grain": (
            float(np.mean([n["k"] / n["n_nonrattlers"] for n in nets])) if nets else None
        ),
        "contact_sd_over_mean": ((fne or {}).get("freedom") or {}).get("contact_sd_over_mean"),
        "fne_max_rhat": max(rhat) if rhat else None,
        "fne_cpu_s": (
            float(sum(sum((p.get("seconds") or {}).values()) for p in fne["packings"]))
            if fne and fne.get("packings")
            else None
        ),
        **{f"time_{k}_s": v for k, v in sorted(seconds.items())},
    }


def study(
    rows: Sequence[Mapping],
    inputs: Mapping[str, Mapping],
    *,
    n_bootstrap: int = 2000,
    seed: int = 0,
) -> dict:
    """The whole study from loaded inputs.

    ``rows``: :func:`plan` rows extended with paths (the workflow's); ``inputs`` {scene:
    {"dem_fits": mapping, "fne": mapping or None, "theory": {mode: :func:`mixture_values`},
    "mean_z": {seed: <Z>} (:func:`packing_mean_z`), "packings": [attrs], "seconds":
    {rule: s}}}. Returns ``records`` (per pressure, Z, quantity), ``pressures`` (per
    pressure), ``chi2``, ``typicality`` (:func:`correlated_tests`), ``variants``
    (:func:`variant_comparison`), ``limits`` and ``power_law`` (both of the default
    study's own rows, no variant).
    """
    records, summaries = [], []
    for r in rows:
        d = inputs[r["scene"]]
        records += rows_at_pressure(
            r["scene"],
            r["pressure"],
            d["dem_fits"],
            d["fne"],
            d["theory"],
            variant=r.get("variant", DEFAULT_VARIANT),
        )
        summaries.append(pressure_summary(r, d["dem_fits"], d["fne"], d["packings"], d["seconds"]))
    main = [r for r in rows if r.get("variant", DEFAULT_VARIANT) == DEFAULT_VARIANT]
    fit = fit_power_law(
        [r["pressure"] for r in main],
        [list(inputs[r["scene"]]["mean_z"].values()) for r in main],
        n_bootstrap=n_bootstrap,
        seed=seed,
    )
    return {
        "records": records,
        "pressures": summaries,
        "chi2": chi_square(records),
        "typicality": correlated_tests(
            records, {r["scene"]: inputs[r["scene"]]["fne"] for r in rows}
        ),
        "variants": variant_comparison(records),
        "limits": limits(records),
        "power_law": fit,
    }


def _c(v, fmt=".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, fmt) if isinstance(v, (int, float)) else str(v)


def _ci(lo, hi) -> str:
    return "–" if lo is None or hi is None else f"[{lo:.3g}, {hi:.3g}]"


def _table(intro: Sequence[str], header: Sequence[str], rows) -> list[str]:
    """Markdown lines: ``intro`` (lines), a blank line, the table of ``header`` and ``rows``
    (each a sequence of cell texts)."""
    return [
        *intro,
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(cells) + " |" for cells in rows),
    ]


def _md_pressures(result: Mapping) -> list[str]:
    f = result["power_law"]
    intro = [
        "# The answer across pressure",
        "",
        f"<Z> − 4 = A p^a: **a = {f['a']:.3f}** (95% bootstrap over packings "
        f"{_ci(*f['a_ci'])}; curve_fit ± {f['a_se']:.2g}), A = {f['A']:.3g} "
        f"{_ci(*f['A_ci'])}; O'Hern et al. (2003): a = 1/2.",
    ]
    header = (
        "p, scene, variant, N × seeds, <Z>, <Z> − 4, Z=6 fraction, crystallised, k (est.), "
        "k (measured), FNE GB (est.), contact sd/mean, FNE max R̂, FNE CPU s"
    ).split(", ")
    rows = (
        [
            f"{s['pressure']:g}",
            s["scene"],
            s.get("variant", DEFAULT_VARIANT),
            f"{s['n_grains']} × {s['n_seeds']}",
            f"{s['mean_Z']:.4f}",
            f"{s['dZ']:.4f}",
            _c(s["z6_fraction"]),
            _c(s["crystallised"]),
            _c(s["k_estimate"]),
            _c(s["k_measured"]),
            _c(s["fne_gb_estimate"], ".2f"),
            _c(s["contact_sd_over_mean"]),
            _c(s.get("fne_max_rhat"), ".3f"),
            _c(s.get("fne_cpu_s"), ".0f"),
        ]
        for s in result["pressures"]
    )
    return _table(intro, header, rows)


def _md_records(result: Mapping) -> list[str]:
    intro = [
        "",
        "Per pressure and Z: DEM (95% interval), FNE mean ± Monte Carlo error "
        "(member sd), z = (DEM − FNE) / member sd, the analytic centre of the same "
        "polytopes and its z, the theory by Z and the paper (sd(s): 1/Z; β (mle): 2Z − 4). "
        "sd(s) at Z = 3 is fixed by the fabric (†).",
    ]
    header = (
        "p, variant, quantity, Z, DEM, 95%, FNE, MC err, member sd, z, centre, z (centre), "
        "full_by_z, dem_p_by_z, paper"
    ).split(", ")
    rows = (
        [
            f"{r['pressure']:g}",
            r.get("variant", DEFAULT_VARIANT),
            r["quantity"],
            f"{r['z']}{' †' if r['fixed_by_fabric'] else ''}",
            _c(r["dem"], ".4g"),
            _ci(r["dem_lo"], r["dem_hi"]),
            _c(r["fne_mean"], ".4g"),
            _c(r["fne_mc_error"], ".2g"),
            _c(r["fne_sd"], ".2g"),
            _c(r["zscore"], "+.2f"),
            _c(r.get("centre"), ".4g"),
            _c(r.get("zscore_centre"), "+.2f"),
            _c(r["full_by_z"], ".4g"),
            _c(r["dem_p_by_z"], ".4g"),
            f"{r['paper']:.4g}",
        ]
        for r in result["records"]
    )
    return _table(intro, header, rows)


def _combined_cells(t: Mapping, c: Mapping) -> list[str]:
    dm, ce = t["dem"], t.get("centre") or {}
    return [
        f"{t['pressure']:g}",
        t["variant"],
        t["quantity"],
        str(t["zs"]),
        _c(c.get("chi2")),
        _c(c.get("p_value")),
        _c(dm["d2"]),
        _c(dm["p_value"]),
        _c(ce.get("d2")),
        _c(ce.get("p_value")),
        _c(dm["critical"]),
        _c(dm["n"], ".0f"),
        _c(dm["max_abs_corr"], ".2f"),
    ]


def _md_combined(result: Mapping) -> list[str]:
    intro = [
        "",
        "Combined over Z. Σ z²: the populations' z's taken as independent (χ², one degree of "
        "freedom per Z). D²: Hotelling's test of one point against the FNE members with their "
        "measured covariance between populations (n = the smallest ESS of the populations' "
        "members; F(q, n − q)); a point is typical when its p ≥ 0.05, i.e. D² below the "
        "printed 5% critical value. The analytic centre is tested the same way: where it is "
        "not typical the test tells the flat measure from another measure on the same polytopes.",
    ]
    header = (
        "p, variant, quantity, Z, Σ z², p (indep.), D² DEM, p, D² centre, p, "
        "5% critical D², n, max abs corr"
    ).split(", ")
    chi = {(c["scene"], c["quantity"]): c for c in result["chi2"]}
    rows = (
        _combined_cells(t, chi.get((t["scene"], t["quantity"])) or {})
        for t in result.get("typicality", [])
    )
    return _table(intro, header, rows)


def _md_variants(result: Mapping) -> list[str]:
    found = [r for r in result.get("variants", []) if not r["fixed_by_fabric"]]
    if not found:
        return []
    intro = [
        "",
        "Variants at the same pressure (another packing protocol, another size): the DEM's "
        "values of the study's scene and of the variant (95% intervals), their difference and "
        "its z (standard errors from the intervals, the packings independent), and each "
        "one's z against its own FNE.",
    ]
    header = (
        "p, variant, quantity, Z, default, 95%, other, 95%, difference, z (diff.), "
        "z vs FNE (default), z vs FNE (other)"
    ).split(", ")
    rows = (
        [
            f"{r['pressure']:g}",
            r["variant"],
            r["quantity"],
            str(r["z"]),
            _c(r["default"], ".4g"),
            _ci(*r["default_ci"]),
            _c(r["other"], ".4g"),
            _ci(*r["other_ci"]),
            _c(r["difference"], "+.3g"),
            _c(r["z_difference"], "+.2f"),
            _c(r["zscore_default"], "+.2f"),
            _c(r["zscore_other"], "+.2f"),
        ]
        for r in found
    )
    return _table(intro, header, rows)


def _md_limits(result: Mapping) -> list[str]:
    intro = [
        "",
        "The limit p → 0: the DEM's values extrapolated linearly in <Z> − 4 to 0 "
        "(weighted; 95% interval, widened by the reduced χ² when above 1):",
    ]
    header = "quantity, Z, at <Z> = 4, 95%, slope, χ²/dof, paper, paper inside".split(", ")
    rows = (
        [
            e["quantity"],
            str(e["z"]),
            _c(e["intercept"], ".4g"),
            _ci(*e["ci"]) if all(map(math.isfinite, e["ci"])) else "–",
            _c(e["slope"], ".3g"),
            f"{_c(e['chi2'])}/{e['dof']}",
            _c(e["paper"], ".4g"),
            _c(e["paper_inside"]),
        ]
        for e in result["limits"]
    )
    return _table(intro, header, rows)


def markdown(result: Mapping) -> str:
    """The study as Markdown: the power law, per pressure the state, the flags and the FNE's
    convergence, per (pressure, Z) the numbers, the combined tests (independent and with the
    measured correlations, for the DEM and the analytic centre), the variants and
    the p -> 0 limits."""
    L = (
        _md_pressures(result)
        + _md_records(result)
        + _md_combined(result)
        + _md_variants(result)
        + _md_limits(result)
    )
    return "\n".join(L) + "\n"
