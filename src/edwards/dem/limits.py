"""The DEM's limits: the ranges of its parameters that it can run, the float64 floor of its
force balance, and the one check of them, :func:`check_parameters`.

:meth:`edwards.dem.spec.DemSpec.check` (so :func:`edwards.dem.pack`) and
:func:`edwards.pipeline.config.check_scene` both call :func:`check_parameters`, the config with
its key paths (``scenes.<name>.<key>``, ``dem.<key>``) and its error type, so a scene is refused
before any job exactly when the DEM would refuse it (the config imports this module; the DEM
does not import the config).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping

from ..base.isotropy import is_anisotropic

#: Largest target pressure P/k accepted. In 2-D with f = k * overlap, the mean overlap is
#: about P/k of the mean diameter; beyond 5% the linear spring no longer stands for rigid
#: grains (overlaps of several percent change who touches whom) and the paper's
#: "near jamming" regime is left.
PRESSURE_MAX = 0.05
#: Accepted range of a scene's ``stress_ratio`` (sigma_xx / sigma_yy of the biaxial DEM,
#: the biaxial loading of
#: ``edwards.dem.cell``), symmetric under exchanging x and y. Frictionless discs have a
#: macroscopic friction mu ~ 0.1, so no blocked state exists much beyond (1 + mu) / (1 - mu)
#: ~ 1.22: measured, 1.3 and 1.5 flow at 4,000 grains and 1.2 flows at 17,000 (README,
#: "Biaxial stress"); a ratio inside the range that flows stops with an error naming it.
STRESS_RATIO_RANGE = (0.8, 1.25)
#: The DEM's ``stress_ratio`` when none is given: the isotropic packing of the paper (a
#: scene's default in the schema is the same number; :func:`edwards.pipeline.scene.stress_ratio`).
STRESS_RATIO_DEFAULT = 1.0

#: The packing protocol's pressure ladder when none is given (a scene's ``ladder``, a
#: :class:`~.spec.DemSpec`'s field): the pressures above the target relaxed first, in this
#: order, each only if it exceeds 3x the target; the protocol of every packing made before
#: the key existed. An empty ladder compresses the random deposition directly to the target.
LADDER = (1e-2, 1e-3)

#: Diameters are refused outside this range (lengths are squared and multiplied by the
#: number of grains to size the cell: beyond it float64 overflows or underflows).
DIAMETER_RANGE = (1e-100, 1e100)

#: Minimisers of the packing protocol's slow phase at the target pressure (``pack(minimiser=)``,
#: a scene's ``minimiser``): FIRE, or L-BFGS on the enthalpy (:mod:`edwards.dem.lbfgs`,
#: isotropic cells only). The default is FIRE, the protocol of every packing made before.
MINIMISERS = ("fire", "lbfgs")
MINIMISER_DEFAULT = "fire"

#: Stability limit of the explicit integrator for grain mass m = 1 and spring constant k = 1:
#: the fastest contact mode has omega = sqrt(2 Z_max k / m) with Z_max = 6, and a symplectic
#: Euler step is stable only for dt < 2 / omega.
DT_STABILITY_LIMIT = 2.0 / math.sqrt(12.0)
#: Default largest FIRE time step. 0.57 (just below the limit) took 21% fewer FIRE steps on
#: 4,000 grains x 12 seeds but 2% more on the paper scene (17,000 x 8), the same physics
#: either way (perf/bench_dem.md): not worth changing every packing for.
DT_MAX = 0.5

#: Number of float64 rounding units (relative 2**-52) of the largest coordinate that one net
#: force can be resolved to, measured on blocked packings (see README, "Precision floor").
ROUNDING_UNITS = 4.0


def normal_ladder(value):
    """A pressure ladder as the DEM holds it: a list or tuple of real numbers (bools aside) as a
    tuple of floats, so that ``[0.01, 0.001]``, ``(1e-2, 1e-3)`` and :data:`LADDER` are one
    value; anything else unchanged (for :func:`check_parameters` to refuse, naming it)."""
    if isinstance(value, (list, tuple)) and all(
        isinstance(p, numbers.Real) and not isinstance(p, bool) for p in value
    ):
        return tuple(float(p) for p in value)
    return value


def precision_floor(
    n_grains: int,
    pressure: float,
    diameter_min: float,
    diameter_max: float,
    packing_fraction: float = 0.84,
) -> float:
    r"""Smallest reachable ``max |net force| / <f>`` in float64, estimated before packing.

    Positions of magnitude :math:`L/2` (the cell is centred on the origin) carry an absolute
    rounding error :math:`\epsilon L/2`; a contact force :math:`k\delta` inherits it, while the
    mean contact force is about :math:`k\,p\,\langle d\rangle`. Hence

    .. math::  r_\mathrm{floor} \approx c\,\epsilon\,\frac{L/2}{p\,\langle d\rangle},
               \qquad L = \sqrt{N \pi \langle d^2\rangle / (4 \phi)}

    with :math:`c` = :data:`ROUNDING_UNITS`. Dimensionless.
    """
    d_mean = 0.5 * (diameter_min + diameter_max)
    d2_mean = mean_d2(diameter_min, diameter_max)
    box = math.sqrt(n_grains * math.pi * d2_mean / (4.0 * packing_fraction))
    return ROUNDING_UNITS * 2.0**-52 * (0.5 * box) / (pressure * d_mean)


def mean_d2(diameter_min: float, diameter_max: float) -> float:
    """<d^2> of diameters uniform in [min, max]."""
    if diameter_max > diameter_min:
        return (diameter_max**3 - diameter_min**3) / (3.0 * (diameter_max - diameter_min))
    return diameter_min**2


def check_parameters(
    values: Mapping, name: Callable[[str], str] = str, error: type[Exception] = ValueError
) -> None:
    """Refuse DEM parameters the DEM cannot run, before any work.

    ``values`` maps every field of :class:`edwards.dem.spec.DemSpec` to its value (lengths in
    diameters, stresses in units of k). ``name(key)`` is how a message names a parameter
    (default: the key itself; the config passes its key path) and ``error`` the exception
    raised (default ValueError; the config passes its ConfigError). Each message names the
    parameter and its value. The steps, in order: n_grains, diameters, pressure, stress_ratio,
    minimiser, the two tolerances (range and float64 floor, :func:`precision_floor`), dt_max
    and max_steps, and the ladder.
    """
    for step in (
        _check_n_grains,
        _check_diameters,
        _check_pressure,
        _check_stress_ratio,
        _check_minimiser,
        _check_tolerances,
        _check_integrator,
        _check_ladder,
    ):
        step(values, name, error)


def _check_n_grains(v: Mapping, name, error) -> None:
    """At least 2 grains."""
    n = v["n_grains"]
    if not n >= 2:
        raise error(f"{name('n_grains')} = {n!r}: a packing needs at least 2 grains")


def _check_diameters(v: Mapping, name, error) -> None:
    """Both diameters positive, finite, within :data:`DIAMETER_RANGE`, min <= max."""
    dmin, dmax = v["diameter_min"], v["diameter_max"]
    lo_d, hi_d = DIAMETER_RANGE
    for k, d in (("diameter_min", dmin), ("diameter_max", dmax)):
        if not (d > 0 and math.isfinite(d)):
            raise error(f"{name(k)} = {d!r}: diameters must be positive and finite")
        if not lo_d <= d <= hi_d:
            raise error(
                f"{name(k)} = {d!r}: diameters must lie in [{lo_d:g}, {hi_d:g}] "
                f"(the cell size, from N x diameter^2, must stay a finite float64)"
            )
    if dmin > dmax:
        raise error(
            f"{name('diameter_min')} = {dmin!r} is larger than "
            f"{name('diameter_max')} = {dmax!r} (diameters are uniform in [min, max])"
        )


def _check_pressure(v: Mapping, name, error) -> None:
    """The target pressure in (0, :data:`PRESSURE_MAX`]."""
    p = v["pressure"]
    if not (p > 0 and math.isfinite(p)):
        raise error(f"{name('pressure')} = {p!r}: the target pressure must be positive")
    if p > PRESSURE_MAX:
        raise error(
            f"{name('pressure')} = {p!r} exceeds {PRESSURE_MAX}: overlaps would be about "
            f"{p:.0%} of a diameter, too deformed for linear springs to stand for rigid grains"
        )


def _check_stress_ratio(v: Mapping, name, error) -> None:
    """The stress ratio within :data:`STRESS_RATIO_RANGE`."""
    ratio = v["stress_ratio"]
    lo, hi = STRESS_RATIO_RANGE
    if not (lo <= ratio <= hi):
        raise error(
            f"{name('stress_ratio')} = {ratio!r}: sigma_xx / sigma_yy must lie in "
            f"[{lo:g}, {hi:g}] (frictionless discs flow beyond it)"
        )


def _check_minimiser(v: Mapping, name, error) -> None:
    """The slow phase's minimiser one of :data:`MINIMISERS`; ``lbfgs`` only on the isotropic
    loading (its enthalpy has no cell-aspect degree of freedom)."""
    minimiser, ratio = v["minimiser"], v["stress_ratio"]
    if minimiser not in MINIMISERS:
        raise error(f"{name('minimiser')} = {minimiser!r}: must be one of {list(MINIMISERS)}")
    if minimiser == "lbfgs" and is_anisotropic(ratio):
        raise error(
            f"{name('minimiser')} = 'lbfgs' with {name('stress_ratio')} = {ratio!r}: "
            f"the L-BFGS slow phase has no cell-aspect degree of freedom "
            f"(edwards.dem.lbfgs); use minimiser fire for a biaxial loading"
        )


def _check_tolerances(v: Mapping, name, error) -> None:
    """Force and pressure tolerances in (0, 1) and above the float64 precision floor
    (:func:`precision_floor`) of the packing's size and pressure."""
    n, p = v["n_grains"], v["pressure"]
    floor = precision_floor(n, p, v["diameter_min"], v["diameter_max"])
    why = {
        "force_tolerance": "positions of size L/2 resolve overlaps only to ~1e-16 L, while "
        "overlaps are ~pressure x diameter",
        "pressure_tolerance": "the smallest wall move, 1e-16 L, changes the overlaps by "
        "that fraction of pressure x diameter",
    }
    for k, reason in why.items():
        tol = v[k]
        if not (0 < tol < 1):
            raise error(f"{name(k)} = {tol!r}: must lie in (0, 1)")
        if tol < floor:
            raise error(
                f"{name(k)} = {tol!r} is below the float64 precision floor "
                f"~{floor:.1e} for n_grains = {n} at pressure = {p!r} ({reason}); "
                f"raise {k} to at least {floor:.1e} or raise the pressure"
            )


def _check_integrator(v: Mapping, name, error) -> None:
    """The FIRE time step below :data:`DT_STABILITY_LIMIT`, a step budget of at least 1."""
    dt = v["dt_max"]
    if not (0 < dt < DT_STABILITY_LIMIT):
        raise error(
            f"{name('dt_max')} = {dt!r}: must lie in (0, {DT_STABILITY_LIMIT:.4f}), "
            f"the stability limit 2/sqrt(2 Z_max k/m) for Z_max = 6, k = m = 1"
        )
    if not v["max_steps"] >= 1:
        raise error(f"{name('max_steps')} = {v['max_steps']!r}: the step budget must be at least 1")


def _check_ladder(v: Mapping, name, error) -> None:
    """The pressure ladder a list (or tuple) of positive finite numbers, none above
    :data:`PRESSURE_MAX` (empty: direct compression to the target)."""
    ladder = v["ladder"]
    if not isinstance(ladder, (list, tuple)):
        raise error(
            f"{name('ladder')} = {ladder!r}: must be a list of pressures relaxed before the target "
            f"([] compresses directly to the target)"
        )
    for p in ladder:
        if (
            isinstance(p, bool)
            or not isinstance(p, numbers.Real)
            or not (p > 0 and math.isfinite(p))
        ):
            raise error(
                f"{name('ladder')} = {list(ladder)!r}: rung {p!r} is not a positive finite pressure"
            )
        if p > PRESSURE_MAX:
            raise error(
                f"{name('ladder')} = {list(ladder)!r}: rung {p!r} exceeds {PRESSURE_MAX} (the "
                f"largest pressure linear springs stand for rigid grains at)"
            )
