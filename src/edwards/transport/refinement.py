r"""Is a solve converged in its numerical choices? The refinement check of the theory.

The force table :math:`P_{f\theta}` that the iteration feeds back is a histogram (bin width
``f_max / n_f`` in f/<f>), its own density where the data are and a log-linear tail model
beyond them (:func:`.density.smooth_log_density`: a bin is data with ``tail_n_min`` effective
samples; the tail is fitted on the last ``tail_width`` of data), and the ensemble is
represented by ``n_loads`` load samples per fabric. None of these is physics; a result that
depends on them is a property of the numerics. On narrow-cone fabrics (hard-core separations
of 65-75 deg) the thin tail carries the states that set :math:`\beta`, so these choices matter
most there.

:func:`check` solves once at the given settings and once per refinement of :data:`REFINEMENTS`
(each changes one choice), and reports, for :data:`QUANTITIES` (sigma ``mle`` and ``sd``, beta
``mle`` and the paper's estimator), the value at every setting and the relative change from the
base. The check *passes* when every quantity moves by less than its threshold under every
refinement: :data:`TOLERANCE` (1 %) for a refinement that keeps the samples (the change is the
numerics' alone). A refinement of :data:`REDRAWS` (``loads_x2``) draws new load samples (the
stratified samples are redrawn with twice as many points), so its change also holds the Monte
Carlo noise of the loads, which bounds how small a change it can resolve: its threshold for a
quantity is

.. math::  \max\big(\mathrm{TOLERANCE},\ z\,\sqrt{\mathrm{se}_0^2 + \mathrm{se}_1^2}\,/\,|v_0|\big),

with :math:`\mathrm{se}_0, \mathrm{se}_1` the Monte Carlo errors of the base's and the
variant's value from their load samples (a delete-a-group jackknife over :data:`MC_GROUPS`
groups of load samples, :func:`.fitting.jackknife_errors`) and :math:`z` = :data:`MC_Z`: a change
inside it is not evidence that the numerics are unconverged. The jackknife omits the fixed
point's feedback (the force table estimated from the same states); where that feedback is
large (Z = 6's lsq_log beta on the paper scene) the threshold is stricter than the real Monte
Carlo error would make it (docs/theory-numerics.md). The record keeps every threshold
and Monte Carlo error beside the change, and the *worst* quantity: the largest change in units
of its threshold.

Each variant starts from the base's converged log density (``warm_start``, the default;
:mod:`.warm`, re-binned onto the variant's force grid), not from the flat measure: the same
fixed point in fewer iterations. A variant stops at :data:`VARIANT_TOLERANCES` (or the base's
tolerances where those are looser): its stopping error is far below the check's tolerance.
The record says so (``warm_start``). A variant fits only
the :data:`QUANTITIES` it is compared on (``fit_only``).

The record (:func:`check`) is JSON-able and is written into the theory file (group
``refinement/``, :func:`edwards.transport.write_theory`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from .fitting import BETA_PAPER_ESTIMATOR
from .fabric import check_fabric
from ..base.numbers import finite
from .solver import GRID_DEFAULTS, TOLERANCE_L1, TOLERANCE_PARAMS, make_samples, samples_key, solve

#: Relative change of sigma and beta below which a solve counts as converged in its numerics.
TOLERANCE = 0.01
#: The quantities compared: (kind, estimator).
QUANTITIES = (("sigma", "mle"), ("sigma", "sd"), ("beta", "mle"), ("beta", BETA_PAPER_ESTIMATOR))
#: The refinements that draw new samples (their change includes the samples' Monte Carlo noise).
REDRAWS = frozenset({"loads_x2"})
#: Load-sample groups of the jackknife Monte Carlo errors (:func:`.fitting.jackknife_errors`)
#: and the number of combined Monte Carlo errors a redrawing refinement's change may reach
#: before it counts.
MC_GROUPS = 8
MC_Z = 3.0
#: The stopping rule of a refinement variant (each at least the base's): a variant is compared
#: with the base to the check's 1% tolerance, so its own stopping error need only be far below
#: that. On the paper scene's separable_by_z these stop the variants 20% sooner and move their
#: values by at most 1e-4 relative against the base's stopping rule (docs/theory-numerics.md).
VARIANT_TOLERANCES = {"tolerance_l1": 1e-4, "tolerance_params": 1e-4}
#: The keyword arguments of a base solve whose refinement check is to judge redrawn samples by
#: their Monte Carlo errors (:func:`edwards.transport.solve`, ``solve_mixture``).
BASE_MC = {"mc_quantities": QUANTITIES, "mc_groups": MC_GROUPS}


def _grids(kw: Mapping) -> dict:
    g = dict(GRID_DEFAULTS)
    g.update(kw.get("grids") or {})
    return g


def _with_grid(kw: Mapping, **changes) -> dict:
    return {**kw, "grids": {**_grids(kw), **changes}}


#: name -> (description, function(solve keyword arguments) -> refined keyword arguments).
REFINEMENTS: dict[str, tuple[str, Callable[[Mapping], dict]]] = {
    "half_f_bins": (
        "force-table bin width halved (n_f x 2)",
        lambda kw: _with_grid(kw, n_f=2 * int(_grids(kw)["n_f"])),
    ),
    "tail_n_min_x4": (
        "the data end moved in: a bin needs 4 x the samples to be data (tail_n_min x 4)",
        lambda kw: _with_grid(kw, tail_n_min=4.0 * float(_grids(kw)["tail_n_min"])),
    ),
    "tail_width_x2": (
        "the tail model fitted on twice the stretch of data (tail_width x 2)",
        lambda kw: _with_grid(kw, tail_width=2.0 * float(_grids(kw)["tail_width"])),
    ),
    "loads_x2": (
        "twice the load samples per fabric (n_loads x 2; new samples)",
        lambda kw: {**kw, "n_loads": 2 * int(kw.get("n_loads", 64))},
    ),
}


def _values(res) -> dict[str, float]:
    return {f"{q}_{e}": float((res.sigma if q == "sigma" else res.beta)[e]) for q, e in QUANTITIES}


def _rel(a: float, b: float) -> float | None:
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return None
    return a / b - 1.0


def record(
    base_values: Mapping[str, float],
    refined: Mapping[str, Mapping],
    tolerance: float = TOLERANCE,
    warm_start: bool = False,
    base_mc: Mapping[str, float] | None = None,
) -> dict:
    """The refinement record from the base values {quantity: value} and, per refinement,
    {``values``: {quantity: value}, ``converged``: bool, ``mc_error``: {quantity: se} or
    None}: relative changes, the threshold of each (module docstring; ``base_mc`` the base's
    Monte Carlo errors), the largest change, the worst quantity (the largest change in units of
    its threshold) and whether every change is below its threshold (a quantity that is not
    fitted at one setting fails the check); ``warm_start``: whether the variants started from
    the base's log density."""
    settings = {}
    for name, r in refined.items():
        rel = {k: _rel(r["values"][k], base_values[k]) for k in base_values}
        thr = {
            k: _threshold(name, k, base_values, base_mc, r.get("mc_error"), tolerance)
            for k in base_values
        }
        settings[name] = {
            "description": REFINEMENTS[name][0] if name in REFINEMENTS else name,
            "values": {k: finite(v) for k, v in r["values"].items()},
            "relative_change": rel,
            "threshold": thr,
            "mc_error": {k: finite((r.get("mc_error") or {}).get(k)) for k in base_values},
            "converged": bool(r.get("converged", True)),
        }
    out = {
        "tolerance": float(tolerance),
        "quantities": list(base_values),
        "base": {k: finite(v) for k, v in base_values.items()},
        "mc_error": {k: finite((base_mc or {}).get(k)) for k in base_values},
        "mc_z": MC_Z,
        "mc_groups": MC_GROUPS,
        "settings": settings,
        "warm_start": bool(warm_start),
    }
    return _summarised(out)


def _threshold(name, q, base_values, base_mc, mc, tolerance) -> float:
    """The threshold of quantity ``q`` under refinement ``name`` (module docstring)."""
    if name not in REDRAWS or not base_mc or not mc:
        return float(tolerance)
    v0, s0, s1 = base_values[q], base_mc.get(q), mc.get(q)
    if not all(x is not None and math.isfinite(x) for x in (v0, s0, s1)) or v0 == 0:
        return float(tolerance)
    return max(float(tolerance), MC_Z * math.hypot(s0, s1) / abs(v0))


def _summarised(rec: dict) -> dict:
    """``rec`` with, per setting, ``max_relative_change``; overall ``max_relative_change``,
    ``worst`` ({setting, quantity, relative_change, threshold}: the largest change in units of
    its threshold) and ``passes``."""
    worst, wratio, largest = None, -1.0, 0.0
    for name, st in rec["settings"].items():
        m = 0.0
        for q in rec["quantities"]:
            r, t = st["relative_change"][q], st["threshold"][q]
            a = abs(r) if r is not None else math.inf
            m = max(m, a)
            if a / t > wratio:
                wratio = a / t
                worst = {
                    "setting": name,
                    "quantity": q,
                    "relative_change": finite(r),
                    "threshold": t,
                }
        st["max_relative_change"] = finite(m)
        largest = max(largest, m)
    rec["max_relative_change"] = finite(largest)
    rec["worst"] = worst
    rec["passes"] = bool(wratio < 1.0 and all(s["converged"] for s in rec["settings"].values()))
    return rec


def summary(rec: Mapping) -> str:
    """One line of a log: the verdict, the largest change and the worst quantity against its
    threshold."""
    w = rec.get("worst") or {}
    r = w.get("relative_change")
    return (
        f"{'passes' if rec['passes'] else 'FAILS'}: largest relative change "
        f"{rec['max_relative_change']}; worst {w.get('setting')} {w.get('quantity')} "
        f"{'n/a' if r is None else f'{abs(r):.4%}'} against its threshold "
        f"{w.get('threshold', float('nan')):.4%}"
    )


def _key(theta, kw: Mapping) -> tuple:
    """The sample key (:func:`.solver.samples_key`) of a solve at keyword arguments ``kw``."""
    return samples_key(
        check_fabric(theta),
        int(kw.get("n_loads", 64)),
        int(kw.get("seed", 0)),
        float(kw.get("t_scale_factor", 1.25)),
        int(_grids(kw)["n_phi"]),
    )


def check(
    theta,
    ratio: float = 1.0,
    *,
    base=None,
    refinements=None,
    tolerance: float = TOLERANCE,
    samples=None,
    warm_start: bool = True,
    **solve_kw,
) -> dict:
    """Solve at ``solve_kw`` (or take ``base``, a :class:`TransportResult` already solved at
    them) and at each refinement (names of :data:`REFINEMENTS`, default all); returns the
    JSON-able record of :func:`record` plus ``settings_base`` (the base grid settings and
    ``n_loads``). ``theta`` (F, 4) radians, ``ratio`` the target <w_x>/<w_y>.

    The base's sample set (``samples``, from :func:`.solver.make_samples`, or drawn here once)
    is reused by every refinement that keeps the sampling settings (all but ``loads_x2``):
    the same numbers as drawing them again, without the cost. With ``warm_start`` every
    refinement starts from the base's converged log density (``base.final_density``,
    :mod:`.warm`); without it (or a ``base`` read from a file, which has none), cold."""
    kw = {
        k: v
        for k, v in solve_kw.items()
        if k not in ("log", "keep_states", "samples", "warm_start")
    }
    if samples is None:
        samples = make_samples(
            theta,
            n_loads=int(kw.get("n_loads", 64)),
            seed=int(kw.get("seed", 0)),
            t_scale_factor=float(kw.get("t_scale_factor", 1.25)),
            grids=kw.get("grids"),
        )
    if base is None:
        base = solve(theta, ratio, samples=samples, **BASE_MC, **kw)
    start = _warm_of(base, warm_start)

    def run(rkw, redraws):
        shared = samples if _key(theta, rkw) == tuple(samples.key) else None
        return solve(
            theta,
            ratio,
            samples=shared,
            warm_start=start,
            fit_only=QUANTITIES,
            mc_quantities=QUANTITIES if redraws else None,
            mc_groups=MC_GROUPS,
            **rkw,
        )

    return _checked(
        kw,
        refinements,
        run,
        _values,
        _values(base),
        tolerance,
        start is not None,
        getattr(base, "mc_error", None),
    )


def _warm_of(base, warm_start: bool):
    """The base's final log density if the variants are to be warm-started, else None."""
    return getattr(base, "final_density", None) if warm_start else None


def _checked(
    kw: Mapping,
    refinements,
    run,
    values,
    base_values: dict,
    tolerance,
    warm: bool = False,
    base_mc: Mapping | None = None,
) -> dict:
    """Solve every refinement (``run(refined keyword arguments, redraws) -> result``, with
    ``redraws`` whether it is one of :data:`REDRAWS` (its Monte Carlo errors are wanted); a
    ValueError, e.g. a ratio the refined samples cannot reach, fails that refinement) and
    return the record of :func:`record` with ``settings_base``."""
    refined = {}
    for name in list(REFINEMENTS) if refinements is None else refinements:
        if name not in REFINEMENTS:
            raise ValueError(f"refinement {name!r}: choose from {list(REFINEMENTS)}")
        try:
            r = run(_variant_stop(REFINEMENTS[name][1](kw)), name in REDRAWS)
        except ValueError:
            refined[name] = {"values": {k: float("nan") for k in base_values}, "converged": False}
            continue
        refined[name] = {
            "values": values(r),
            "converged": r.converged,
            "mc_error": getattr(r, "mc_error", None),
        }
    out = record(base_values, refined, tolerance, warm, base_mc)
    out["settings_base"] = {"grids": _grids(kw), "n_loads": int(kw.get("n_loads", 64))}
    out["variant_tolerances"] = {
        k: v for k, v in _variant_stop(kw).items() if k in VARIANT_TOLERANCES
    }
    return out


def _variant_stop(kw: Mapping) -> dict:
    """``kw`` with the variant's stopping rule: each tolerance the larger of the base's (the
    solvers' defaults if not given) and :data:`VARIANT_TOLERANCES`."""
    base = {"tolerance_l1": TOLERANCE_L1, "tolerance_params": TOLERANCE_PARAMS}
    return {**kw, **{k: max(float(kw.get(k, base[k])), v) for k, v in VARIANT_TOLERANCES.items()}}


def _mixture_values(res) -> dict[str, float]:
    """{``Z<z>_<quantity>``: value} of every population of a mixture result."""
    return {
        f"Z{z}_{q}_{e}": float((p.sigma if q == "sigma" else p.beta)[e])
        for z, p in res.populations.items()
        for q, e in QUANTITIES
    }


def check_mixture(
    fabrics: Mapping,
    fractions: Mapping,
    *,
    base=None,
    refinements=None,
    tolerance: float = TOLERANCE,
    samples=None,
    warm_start: bool = True,
    **solve_kw,
) -> dict:
    """The refinement check of a theory by coordination number
    (:func:`edwards.transport.mixture.solve_mixture` at ``solve_kw``, or ``base`` already
    solved there): the same record as :func:`check`, with the quantities of every population
    (``Z<z>_sigma_mle``, ...). Refinements that keep the sampling reuse ``samples``
    (:func:`edwards.transport.mixture.make_populations`, drawn here once if None); with
    ``warm_start`` every refinement starts from the base's converged log density."""
    from . import mixture

    kw = {k: v for k, v in solve_kw.items() if k not in ("log", "samples", "warm_start")}
    kw["n_bootstrap"] = 0  # the spread is the base's; the variants need the values
    sample_kw = dict(
        n_loads=int(kw.get("n_loads", 64)),
        seed=int(kw.get("seed", 0)),
        t_scale_factor=float(kw.get("t_scale_factor", 1.25)),
    )
    if samples is None:
        samples = mixture.make_populations(
            fabrics,
            fractions,
            grids=kw.get("grids"),
            n_available=kw.get("n_available"),
            **sample_kw,
        )
    if base is None:
        base = mixture.solve_mixture(fabrics, fractions, samples=samples, **BASE_MC, **kw)
    fabrics = {int(z): v for z, v in fabrics.items()}
    fractions = {int(z): float(v) for z, v in fractions.items()}

    def run(rkw, redraws):
        key = mixture.mixture_key(
            fabrics,
            fractions,
            int(rkw.get("n_loads", 64)),
            int(rkw.get("seed", 0)),
            float(rkw.get("t_scale_factor", 1.25)),
            int(_grids(rkw)["n_phi"]),
        )
        shared = samples if key == tuple(samples[0]) else None
        return mixture.solve_mixture(
            fabrics,
            fractions,
            samples=shared,
            warm_start=start,
            fit_only=QUANTITIES,
            mc_quantities=QUANTITIES if redraws else None,
            mc_groups=MC_GROUPS,
            **rkw,
        )

    start = _warm_of(base, warm_start)
    return _checked(
        kw,
        refinements,
        run,
        _mixture_values,
        _mixture_values(base),
        tolerance,
        start is not None,
        getattr(base, "mc_error", None),
    )


def flat_attrs(rec: Mapping) -> dict[str, float | str | bool]:
    """The record as HDF5 attributes of the ``refinement/`` group: ``tolerance``,
    ``max_relative_change`` (NaN if a quantity was not fitted), ``passes``, ``warm_start``,
    ``mc_z``, ``mc_groups``, ``variant_tolerance_l1``, ``variant_tolerance_params`` (the
    variants' stopping rule), ``base_<q>``, ``mc_error_<q>`` (the base's Monte Carlo error, NaN
    if not estimated) and, per refinement ``r``, ``<r>_<q>``, ``<r>_rel_<q>``,
    ``<r>_threshold_<q>``, ``<r>_mc_error_<q>``, ``<r>_converged``, ``<r>_description``."""
    nan = float("nan")

    def num(v):
        return nan if v is None else v

    out = {
        "tolerance": rec["tolerance"],
        "passes": bool(rec["passes"]),
        "max_relative_change": num(rec["max_relative_change"]),
        "warm_start": bool(rec.get("warm_start", False)),
        "mc_z": float(rec.get("mc_z", MC_Z)),
        "mc_groups": int(rec.get("mc_groups", 0)),
    }
    for k, v in (rec.get("variant_tolerances") or {}).items():
        out[f"variant_{k}"] = float(v)
    for q, v in rec["base"].items():
        out[f"base_{q}"] = num(v)
        out[f"mc_error_{q}"] = num((rec.get("mc_error") or {}).get(q))
    for name, s in rec["settings"].items():
        out[f"{name}_description"] = s["description"]
        out[f"{name}_converged"] = bool(s["converged"])
        for q in rec["quantities"]:
            out[f"{name}_{q}"] = num(s["values"][q])
            out[f"{name}_rel_{q}"] = num(s["relative_change"][q])
            out[f"{name}_threshold_{q}"] = float(s["threshold"][q])
            out[f"{name}_mc_error_{q}"] = num(s["mc_error"][q])
    return out


def from_attrs(attrs: Mapping) -> dict:
    """Inverse of :func:`flat_attrs` (attributes of a ``refinement/`` group) -> the record;
    a group written before the thresholds were recorded reads with every threshold the
    tolerance and no Monte Carlo errors."""

    def num(v):
        v = float(v)
        return v if np.isfinite(v) else None

    tol = float(attrs["tolerance"])
    qs = [k[len("base_") :] for k in attrs if k.startswith("base_")]
    names = [k[: -len("_description")] for k in attrs if k.endswith("_description")]
    settings = {}
    for n in names:
        desc = attrs[f"{n}_description"]
        settings[n] = {
            "description": desc.decode() if isinstance(desc, bytes) else str(desc),
            "values": {q: num(attrs[f"{n}_{q}"]) for q in qs},
            "relative_change": {q: num(attrs[f"{n}_rel_{q}"]) for q in qs},
            "threshold": {q: float(attrs.get(f"{n}_threshold_{q}", tol)) for q in qs},
            "mc_error": {q: num(attrs.get(f"{n}_mc_error_{q}", np.nan)) for q in qs},
            "converged": bool(attrs[f"{n}_converged"]),
        }
    rec = {
        "tolerance": tol,
        "quantities": qs,
        "base": {q: num(attrs[f"base_{q}"]) for q in qs},
        "mc_error": {q: num(attrs.get(f"mc_error_{q}", np.nan)) for q in qs},
        "mc_z": float(attrs.get("mc_z", MC_Z)),
        "mc_groups": int(attrs.get("mc_groups", 0)),
        "settings": settings,
        "warm_start": bool(attrs.get("warm_start", False)),
    }
    vt = {k: float(attrs[f"variant_{k}"]) for k in VARIANT_TOLERANCES if f"variant_{k}" in attrs}
    if vt:
        rec["variant_tolerances"] = vt
    return _summarised(rec)
