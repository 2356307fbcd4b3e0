"""The DEM's parameters as one value: :class:`DemSpec` (what a scene sets, besides the seed).

Its fields are the keywords of :func:`edwards.dem.pack` besides the seed and the run switches
(:data:`edwards.pipeline.config.DEM_PARAMETERS` lists where a config holds each); :meth:`DemSpec.check`
refuses a value the DEM cannot run, naming it, before any work; :meth:`DemSpec.loading` is the
loading of the cell (:class:`~.cell.Loading`) that its ``stress_ratio`` asks for.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from .cell import Loading
from .limits import (DT_MAX, DT_STABILITY_LIMIT, MINIMISER_DEFAULT, MINIMISERS, PRESSURE_MAX,
                     STRESS_RATIO_DEFAULT, STRESS_RATIO_RANGE, precision_floor)


@dataclasses.dataclass(frozen=True)
class DemSpec:
    """One packing's physical and integrator parameters (units: lengths of the diameters, k).

    n_grains : number of discs N >= 2.
    diameter_min, diameter_max : diameters are uniform in [min, max] (lengths).
    pressure : target mean stress P/k (dimensionless), 0 < p <= PRESSURE_MAX.
    force_tolerance, pressure_tolerance : the blocked criterion (see :mod:`edwards.dem`).
    dt_max : largest FIRE time step, below DT_STABILITY_LIMIT (mass 1, k 1).
    max_steps : FIRE step budget over all rungs; exceeding it raises PackingError.
    stress_ratio : target sigma_xx / sigma_yy in STRESS_RATIO_RANGE at mean stress
        ``pressure``; 1 is the isotropic loading (the cell's aspect frozen), otherwise the
        aspect is free (biaxial).
    minimiser : the slow phase at the target pressure, one of MINIMISERS: "fire" (FIRE to the
        polish tolerance) or "lbfgs" (FIRE to max|F|/<f> <= 1e-2, then the L-BFGS of
        :mod:`.lbfgs` on the enthalpy; isotropic loading only), both before the Newton polish.
    """

    n_grains: int
    diameter_min: float
    diameter_max: float
    pressure: float
    force_tolerance: float = 1e-9
    pressure_tolerance: float = 1e-6
    dt_max: float = DT_MAX
    max_steps: int = 3_000_000
    stress_ratio: float = STRESS_RATIO_DEFAULT
    minimiser: str = MINIMISER_DEFAULT

    @classmethod
    def from_mapping(cls, m: Mapping) -> "DemSpec":
        """The spec of a mapping with these keys (e.g. :attr:`edwards.pipeline.scene.Scene.dem`);
        ValueError naming an unknown key."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(m) - names)
        if unknown:
            raise ValueError(f"DEM spec keys {unknown} are not DEM parameters "
                             f"(known: {sorted(names)})")
        return cls(**m)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def loading(self) -> Loading:
        """The cell's loading: isotropic at stress_ratio 1 (up to rounding,
        :func:`edwards.base.loading.is_anisotropic`), biaxial otherwise."""
        return Loading.from_stress_ratio(self.pressure, self.stress_ratio)

    def check(self) -> "DemSpec":
        """Refuse bad parameters with the offending value, before any work; returns self."""
        lo, hi = STRESS_RATIO_RANGE
        if not (lo <= self.stress_ratio <= hi):
            raise ValueError(f"stress_ratio = {self.stress_ratio}: sigma_xx / sigma_yy must lie "
                             f"in [{lo:g}, {hi:g}] (frictionless discs flow beyond it)")
        if self.minimiser not in MINIMISERS:
            raise ValueError(f"minimiser = {self.minimiser!r}: must be one of "
                             f"{list(MINIMISERS)}")
        if self.minimiser == "lbfgs" and self.loading().aspect_free:
            raise ValueError(f"minimiser = 'lbfgs' with stress_ratio = {self.stress_ratio}: the "
                             f"L-BFGS slow phase is isotropic only (use minimiser = 'fire')")
        if self.n_grains < 2:
            raise ValueError(f"n_grains = {self.n_grains}: a packing needs at least 2 grains")
        if not (0 < self.diameter_min <= self.diameter_max):
            raise ValueError(f"diameters [{self.diameter_min}, {self.diameter_max}]: need "
                             f"0 < min <= max")
        if not (0 < self.pressure <= PRESSURE_MAX):
            raise ValueError(f"pressure = {self.pressure}: need 0 < pressure <= {PRESSURE_MAX}")
        if not (0 < self.dt_max < DT_STABILITY_LIMIT):
            raise ValueError(f"dt_max = {self.dt_max}: need 0 < dt_max < "
                             f"{DT_STABILITY_LIMIT:.4f}")
        floor = precision_floor(self.n_grains, self.pressure, self.diameter_min,
                                self.diameter_max)
        if self.force_tolerance < floor:
            raise ValueError(f"force_tolerance = {self.force_tolerance} is below the float64 "
                             f"floor ~{floor:.1e} for n_grains = {self.n_grains} at pressure = "
                             f"{self.pressure}")
        return self
