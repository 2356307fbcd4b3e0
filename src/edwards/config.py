"""Cross-field validation of a scene, run before any job starts.

The JSON schema (``workflow/schemas/config.schema.yaml``) checks types and fills defaults;
the checks here need more than one field or some physics. Every message names the key and
the offending value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

#: Largest target pressure P/k accepted. In 2-D with f = k * overlap, the mean overlap is
#: about P/k of the mean diameter; beyond 5% the linear spring no longer stands for rigid
#: grains (overlaps of several percent change who touches whom) and the paper's
#: "near jamming" regime is left.
PRESSURE_MAX = 0.05

#: Stability limit of the explicit integrator for grain mass m = 1 and spring constant k = 1:
#: the fastest contact mode has omega = sqrt(2 Z_max k / m) with Z_max = 6, and a symplectic
#: Euler step is stable only for dt < 2 / omega.
DT_STABILITY_LIMIT = 2.0 / math.sqrt(12.0)

#: Number of float64 rounding units (relative 2**-52) of the largest coordinate that one net
#: force can be resolved to, measured on blocked packings (see README, "Precision floor").
ROUNDING_UNITS = 4.0


class ConfigError(ValueError):
    """A configuration value that cannot be run; the message names the key and the value."""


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
    d2_mean = (diameter_max**3 - diameter_min**3) / (3.0 * (diameter_max - diameter_min)) \
        if diameter_max > diameter_min else diameter_min**2
    box = math.sqrt(n_grains * math.pi * d2_mean / (4.0 * packing_fraction))
    return ROUNDING_UNITS * 2.0**-52 * (0.5 * box) / (pressure * d_mean)


def check_scene(name: str, scene: Mapping, dem: Mapping | None = None,
                loadings: Mapping | None = None) -> None:
    """Raise :class:`ConfigError` if ``scene`` cannot be run.

    Parameters
    ----------
    name : scene name, used in messages as ``scenes.<name>.<key>``.
    scene : the scene mapping after schema validation (defaults filled).
    dem : the top-level ``dem`` mapping (``dt_max``, ``max_steps``), optional.
    loadings : the top-level ``loadings`` mapping, optional; every name in
        ``scene['loadings']`` must be a key of it.
    """
    def key(k):
        return f"scenes.{name}.{k}"

    n = scene["n_grains"]
    if not isinstance(n, int) or n < 2:
        raise ConfigError(f"{key('n_grains')} = {n!r}: a packing needs at least 2 grains")
    dmin, dmax = scene["diameter_min"], scene["diameter_max"]
    if not (dmin > 0 and math.isfinite(dmin)):
        raise ConfigError(f"{key('diameter_min')} = {dmin!r}: diameters must be positive and finite")
    if not (dmax > 0 and math.isfinite(dmax)):
        raise ConfigError(f"{key('diameter_max')} = {dmax!r}: diameters must be positive and finite")
    if dmin > dmax:
        raise ConfigError(f"{key('diameter_min')} = {dmin!r} is larger than "
                          f"{key('diameter_max')} = {dmax!r}")
    seeds = list(scene["seeds"])
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        raise ConfigError(f"{key('seeds')} = {seeds!r}: duplicate seeds {dup}")
    p = scene["pressure"]
    if not (p > 0 and math.isfinite(p)):
        raise ConfigError(f"{key('pressure')} = {p!r}: the target pressure must be positive")
    if p > PRESSURE_MAX:
        raise ConfigError(
            f"{key('pressure')} = {p!r} exceeds {PRESSURE_MAX}: overlaps would be about "
            f"{p:.0%} of a diameter, too deformed for linear springs to stand for rigid grains")
    ftol = scene["force_tolerance"]
    if not (0 < ftol < 1):
        raise ConfigError(f"{key('force_tolerance')} = {ftol!r}: must lie in (0, 1)")
    floor = precision_floor(n, p, dmin, dmax)
    if ftol < floor:
        raise ConfigError(
            f"{key('force_tolerance')} = {ftol!r} is below the float64 precision floor "
            f"~{floor:.1e} for n_grains = {n} at pressure = {p!r} (positions of size L/2 "
            f"resolve overlaps only to ~1e-16 L, while overlaps are ~pressure x diameter); "
            f"raise force_tolerance to at least {floor:.1e} or raise the pressure")
    ptol = scene["pressure_tolerance"]
    if not (0 < ptol < 1):
        raise ConfigError(f"{key('pressure_tolerance')} = {ptol!r}: must lie in (0, 1)")
    bw = scene["boundary_width"]
    if not (bw >= 0 and math.isfinite(bw)):
        raise ConfigError(f"{key('boundary_width')} = {bw!r}: must be >= 0")
    if dem is not None:
        dt = dem.get("dt_max", 0.5)
        if not (dt > 0) or dt >= DT_STABILITY_LIMIT:
            raise ConfigError(
                f"dem.dt_max = {dt!r}: must lie in (0, {DT_STABILITY_LIMIT:.4f}), the stability "
                f"limit 2/sqrt(2 Z_max k/m) for Z_max = 6, k = m = 1")
    if loadings is not None:
        for lname in scene.get("loadings", []):
            if lname not in loadings:
                raise ConfigError(f"{key('loadings')}: loading {lname!r} is not defined under "
                                  f"`loadings:` (defined: {sorted(loadings)})")


def check_config(config: Mapping) -> Mapping:
    """Check the chosen scene of a schema-validated config; return that scene's mapping."""
    name = config["scene"]
    if name not in config["scenes"]:
        raise ConfigError(f"scene = {name!r} does not exist (defined: {sorted(config['scenes'])})")
    scene = config["scenes"][name]
    check_scene(name, scene, config.get("dem"), config.get("loadings"))
    return scene
