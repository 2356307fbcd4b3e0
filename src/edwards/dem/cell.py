r"""The cell and its barostat: the two values that every DEM kernel and stage is a function of.

:class:`Cell` -- the hard-walled rectangle :math:`[-h_x, h_x] \times [-h_y, h_y]` (a square
when :math:`h_x = h_y`), as freud's ``Box`` or jax-md's ``space`` make the simulation cell a
value: forces, contact lists, the Verlet list, FIRE and the Newton polish take one and serve
every shape.

:class:`Barostat` -- what the walls are asked to carry (the barostat): target normal stresses
:math:`t_{xx}, t_{yy}` (units of k) and which shapes of the cell may change to reach them.

* ``aspect_free = False`` (isotropic barostat, the paper's): the cell's aspect
  :math:`h_x/h_y` is frozen; only the mean stress :math:`(\sigma_{xx} + \sigma_{yy})/2` is
  controlled (the cell's size, through the common radius scale in FIRE and the walls in the
  Newton polish).
* ``aspect_free = True`` (biaxial barostat): the log-aspect :math:`\eta` is a further degree of
  freedom, :math:`h_x = h_{x0} e^{\eta/2}`, :math:`h_y = h_{y0} e^{-\eta/2}` (area-preserving
  pure shear); a change of :math:`\eta` moves the grains affinely with the walls (as a
  Parrinello-Rahman barostat), so its generalised force is the exact derivative of the
  enthalpy,

  .. math:: F_\eta = \frac{A}{2}\big[(\sigma_{xx} - \sigma_{yy}) - D\big],\qquad
            D = t_{xx} - t_{yy} = 2p\,\frac{\rho - 1}{\rho + 1},

  with :math:`\rho = t_{xx}/t_{yy}` and :math:`p` the target mean stress; both normal stresses
  are controlled.

The blocked criterion's stress part is :meth:`Barostat.stress_error`: the relative error of the
mean stress on a frozen aspect, the larger of the two normal stresses' otherwise. In the Newton
polish the loading's :meth:`Barostat.strain_basis` B (2 x k) says which log-strains
:math:`(\varepsilon_x, \varepsilon_y) = B u` of the walls are unknowns, and its rows
:math:`B^T (S - tA) = 0` are the stress equations (:mod:`.newton`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..base.isotropy import is_anisotropic

#: Largest cell aspect max(hx/hy, hy/hx) before a run with a free aspect is stopped:
#: frictionless discs have a small macroscopic friction, and above the stress ratio they can
#: sustain the packing flows (the cell keeps stretching) instead of blocking.
MAX_ASPECT = 4.0
#: Unit of the aspect coordinate xi = eta * ASPECT_UNIT * q_u in FIRE, in units of the radius
#: scale's unit q_u (the FIRE "mass" of the cell's shape relative to that of its size).
ASPECT_UNIT = 1.0


class Cell(NamedTuple):
    """Walls at x = +-hx and y = +-hy (lengths), the cell centred on the origin."""

    hx: float
    hy: float

    @classmethod
    def square(cls, h: float) -> "Cell":
        """The square cell of half side ``h``."""
        return cls(float(h), float(h))

    @classmethod
    def from_walls(cls, walls) -> "Cell":
        """The cell of a packing file's ``walls`` (x_min, x_max, y_min, y_max), centred."""
        x0, x1, y0, y1 = (float(w) for w in walls)
        if x0 != -x1 or y0 != -y1:
            raise ValueError(f"walls {list(walls)}: the DEM's cell is centred on the origin")
        return cls(x1, y1)

    @property
    def area(self) -> float:
        return 4.0 * self.hx * self.hy

    @property
    def aspect(self) -> float:
        """hx / hy."""
        return self.hx / self.hy

    @property
    def walls(self) -> np.ndarray:
        """(4,) x_min, x_max, y_min, y_max (the packing file's ``walls``)."""
        return np.array([-self.hx, self.hx, -self.hy, self.hy])

    def scaled(self, factor: float) -> "Cell":
        """Every length times ``factor``."""
        return Cell(self.hx * factor, self.hy * factor)

    def sheared(self, eta: float) -> "Cell":
        """The cell after the area-preserving pure shear of log-aspect ``eta``."""
        return Cell(self.hx * math.exp(0.5 * eta), self.hy * math.exp(-0.5 * eta))

    def contains(self, x: np.ndarray) -> bool:
        """True if every centre of x (N, 2) lies strictly inside the walls."""
        return bool(np.all(np.abs(x[:, 0]) < self.hx) and np.all(np.abs(x[:, 1]) < self.hy))


def stress_targets(pressure: float, ratio: float) -> tuple[float, float]:
    """(t_xx, t_yy) for mean stress ``pressure`` and t_xx / t_yy = ``ratio``."""
    d = 2.0 * pressure * (ratio - 1.0) / (ratio + 1.0)
    return pressure + 0.5 * d, pressure - 0.5 * d


class Barostat(NamedTuple):
    """Target mean stress ``pressure`` (units of k), target sigma_xx / sigma_yy ``ratio`` and
    whether the cell's aspect is free (module docstring). Build with :meth:`isotropic`,
    :meth:`biaxial` or :meth:`from_stress_ratio`."""

    pressure: float
    ratio: float
    aspect_free: bool

    @classmethod
    def isotropic(cls, pressure: float) -> "Barostat":
        """Mean stress ``pressure`` on a cell of frozen aspect."""
        return cls(float(pressure), 1.0, False)

    @classmethod
    def biaxial(cls, pressure: float, ratio: float) -> "Barostat":
        """Mean stress ``pressure`` and sigma_xx / sigma_yy = ``ratio``, the aspect free."""
        return cls(float(pressure), float(ratio), True)

    @classmethod
    def from_stress_ratio(cls, pressure: float, ratio: float) -> "Barostat":
        """The DEM's loading for a scene's ``stress_ratio``: isotropic at 1 (the paper's; up
        to rounding, :func:`edwards.base.isotropy.is_anisotropic`), biaxial otherwise."""
        return cls.biaxial(pressure, ratio) if is_anisotropic(ratio) else cls.isotropic(pressure)

    @property
    def txx(self) -> float:
        return stress_targets(self.pressure, self.ratio)[0]

    @property
    def tyy(self) -> float:
        return stress_targets(self.pressure, self.ratio)[1]

    @property
    def difference(self) -> float:
        """The target stress difference D = t_xx - t_yy (0 on the isotropic barostat)."""
        txx, tyy = stress_targets(self.pressure, self.ratio)
        return txx - tyy

    def at(self, pressure: float) -> "Barostat":
        """The same loading (ratio, free aspect) at another mean stress (a ladder rung)."""
        return self._replace(pressure=float(pressure))

    def stress_error(self, sxx: float, syy: float) -> float:
        """The blocked criterion's stress error of a state with normal stresses sxx, syy:
        |P/p - 1| (mean) on a frozen aspect, max_a |sigma_aa / t_aa - 1| on a free one."""
        if self.aspect_free:
            return max(abs(sxx / self.txx - 1.0), abs(syy / self.tyy - 1.0))
        return abs(0.5 * (sxx + syy) / self.pressure - 1.0)

    def strain_basis(self) -> np.ndarray:
        """B (2, k): the log-strains (eps_x, eps_y) of the walls that the Newton polish solves
        for, B u with u its k cell unknowns (one, at a fixed aspect; two, when free)."""
        return np.eye(2) if self.aspect_free else np.ones((2, 1))

    def describe(self) -> str:
        """The protocol's words for this loading (recorded in each packing file)."""
        if self.aspect_free:
            return (
                f"FIRE2 biaxial stress-controlled (sigma_xx/sigma_yy = {self.ratio:g}, "
                f"affine cell aspect)"
            )
        return "FIRE2 pressure-controlled"

    def check_aspect(self, cell: Cell) -> str | None:
        """Why a run in ``cell`` must stop (its aspect beyond :data:`MAX_ASPECT` on a free
        aspect: the packing flows), or None."""
        a = cell.aspect
        if self.aspect_free and max(a, 1.0 / a) > MAX_ASPECT:
            return (
                f"the packing flows at stress_ratio = {self.ratio:g}: cell aspect hx/hy = "
                f"{a:.3f} beyond {MAX_ASPECT:g}; frictionless discs cannot sustain this "
                f"stress ratio, use one closer to 1"
            )
        return None
