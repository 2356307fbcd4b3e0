"""The DEM's limits: the ranges of its parameters that it can run, and the float64 floor
of its force balance. :func:`edwards.dem.pack` refuses values outside them, and
:mod:`edwards.pipeline.config` refuses a scene with them before any job (the config imports them from
here; the DEM does not import the config).
"""

from __future__ import annotations

import math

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


def precision_floor(n_grains: int, pressure: float, diameter_min: float, diameter_max: float,
                    packing_fraction: float = 0.84) -> float:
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
