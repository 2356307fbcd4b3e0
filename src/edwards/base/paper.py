r"""The numbers of Metzger & Donahue, PRL 94, 148001 (2005), in one place.

Every module that compares with the paper, or sets up its experiment, takes them from here.
The sentences they come from:

* "we have performed discrete element modeling (DEM) of 17,000 two dimensional, round,
  frictionless grains" -- :data:`N_GRAINS`;
* "The grain diameters are uniformly distributed from 1.0 to 1.5 to reduce
  crystallization" -- :data:`DIAMETERS`;
* "Data from grains in the boundary layer (chosen to be 4 grain diameters along each wall)
  were discarded" -- :data:`BOUNDARY_DIAMETERS`;
* "the DEM produces significant populations for Z=3, 4, and 5" -- :data:`Z_POPULATIONS`;
  "We focus on the frictionless case so that Z=4" -- :data:`Z_THEORY`;
* "P_s(s) = cos(pi s/2) exp(-s^2/2 sigma^2) with sigma=1/4" -- :data:`SIGMA` (the theory
  and all DEM grains); "a good fit to each population is made simply by writing
  sigma=1/Z" -- :func:`sigma_z`;
* "P_t(t)=t^{beta-1} e^{-beta t} [eq. 5] where t has been normalized and where beta = 5"
  -- :data:`BETA` (the theory); "all three populations are fit perfectly by Eq. 5, using
  beta=2Z-4 as the only parameter" -- :func:`beta_z`.

Units: s and beta are dimensionless (t in units of its mean); diameters in units of the
smallest diameter's scale (the packing's length unit), the boundary in mean diameters.
"""

from __future__ import annotations

#: Grains of the paper's DEM packing.
N_GRAINS = 17000
#: Smallest and largest grain diameter (uniform distribution).
DIAMETERS = (1.0, 1.5)
#: Discarded boundary layer along each wall, in grain diameters.
BOUNDARY_DIAMETERS = 4.0
#: Coordination numbers of the DEM populations the paper segregates (figs. 4 and 5).
Z_POPULATIONS = (3, 4, 5)
#: Coordination number the theory assumes for every grain (frictionless, isostatic).
Z_THEORY = 4
#: Width of the centred form of P_s (the theory's and all DEM grains'), eq. below fig. 3.
SIGMA = 0.25
#: Shape parameter of P_t of the theory, eq. (5).
BETA = 5.0


def sigma_z(z: int) -> float:
    """The paper's width of P_s for the DEM grains with ``z`` contacts: 1/Z (fig. 4)."""
    return 1.0 / z


def beta_z(z: int) -> float:
    """The paper's shape parameter of P_t for the DEM grains with ``z`` contacts: 2Z - 4
    (fig. 5)."""
    return float(2 * z - 4)


def sigma(population: str | int) -> float:
    """:data:`SIGMA` for ``"all"``, else :func:`sigma_z` of the population's Z ("3" or 3)."""
    return SIGMA if population == "all" else sigma_z(int(population))


def beta(population: str | int) -> float:
    """:data:`BETA` for ``"all"``, else :func:`beta_z` of the population's Z ("3" or 3)."""
    return BETA if population == "all" else beta_z(int(population))
