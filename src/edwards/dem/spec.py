"""The DEM's parameters as one value: :class:`DemSpec` (what a scene sets, besides the seed).

Its fields are the keywords of :func:`edwards.dem.pack` besides the seed and the run switches
(:data:`edwards.pipeline.config.DEM_PARAMETERS` lists where a config holds each);
:meth:`DemSpec.check` refuses a value the DEM cannot run, naming it, before any work (the one check
of the DEM's limits, :func:`.limits.check_parameters`, that the config's validation calls too);
:meth:`DemSpec.barostat` is the loading of the cell (:class:`~.cell.Barostat`) that its
``stress_ratio`` asks for.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

from .cell import Barostat
from .limits import (
    DT_MAX,
    LADDER,
    MINIMISER_DEFAULT,
    STRESS_RATIO_DEFAULT,
    check_parameters,
    normal_ladder,
)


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
    ladder : the pressures above the target relaxed first (FIRE at a loose tolerance), in this
        order, each used only if it exceeds 3x the target; () compresses the random
        deposition directly to the target (a quench). Default :data:`~.limits.LADDER`; a list
        is held as a tuple of floats (:func:`~.limits.normal_ladder`).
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
    ladder: tuple = LADDER

    def __post_init__(self):
        object.__setattr__(self, "ladder", normal_ladder(self.ladder))

    @classmethod
    def from_mapping(cls, m: Mapping) -> "DemSpec":
        """The spec of a mapping with these keys (e.g. :attr:`edwards.pipeline.scene.Scene.dem`);
        ValueError naming an unknown key."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(m) - names)
        if unknown:
            raise ValueError(
                f"DEM spec keys {unknown} are not DEM parameters (known: {sorted(names)})"
            )
        return cls(**m)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def barostat(self) -> Barostat:
        """The cell's barostat: isotropic at stress_ratio 1 (up to rounding,
        :func:`edwards.base.isotropy.is_anisotropic`), biaxial otherwise."""
        return Barostat.from_stress_ratio(self.pressure, self.stress_ratio)

    def check(
        self, name: Callable[[str], str] = str, error: type[Exception] = ValueError
    ) -> "DemSpec":
        """Refuse bad parameters with the offending value, before any work
        (:func:`.limits.check_parameters`: ``name`` names a parameter in a message, ``error``
        is raised); returns self."""
        check_parameters(self.as_dict(), name, error)
        return self
