r"""DEM engine: seeded blocked packings of frictionless discs in a hard-walled cell.

The paper's DEM section, as a function of a seed: discs with diameters uniform in
``[diameter_min, diameter_max]`` are deposited at random without overlap at low density into a
square cell with flat walls, then their diameters grow by a common factor while they relax,
until the packing is *blocked* at the target stress.

The cell is a value, :class:`Cell` (walls at :math:`\pm h_x, \pm h_y`), and what its walls
carry is another, :class:`Barostat` (:mod:`.cell`): the isotropic loading of the paper freezes
the cell's aspect and controls the mean stress; the biaxial one (``stress_ratio`` =
:math:`\sigma_{xx}/\sigma_{yy} \ne 1`) frees the aspect and controls both normal stresses. One
force kernel, one Verlet list, one FIRE kernel, one Newton polish and one protocol driver
serve every cell and barostat.

Model
-----
* Contact law (disc-disc and disc-wall): repulsive linear spring along the centre line,
  :math:`f = k\,\delta` with overlap :math:`\delta = r_i + r_j - |x_i - x_j|` (or
  :math:`r_i - \mathrm{gap}` for a wall at distance gap). No friction, no rotation, no
  gravity. Units: :math:`k = 1`, grain mass :math:`m = 1` for every grain (statics do not
  depend on masses), lengths in the units of the configured diameters.
* Stress (2-D virial, wall contacts included), dimensionless in units of :math:`k`
  (:mod:`.forces`); the pressure is half its trace,

  .. math:: P = \frac{1}{2A}\Big[\sum_{\text{pairs}} f_{ij}\, d_{ij}
            + \sum_{\text{wall contacts}} f_{iw}\, \mathrm{gap}_{iw}\Big],\qquad A = 4h_xh_y .

Protocol
--------
Stress-controlled FIRE 2.0 (Bitzek et al. 2006; Guénolé et al. 2020) with the common radius
scale as one more degree of freedom driven by :math:`2A(p_\mathrm{target} - P)` (and the cell's
log-aspect when the loading frees it, :mod:`.fire`), down a pressure ladder (1e-2, 1e-3, then
the target; loose tolerance on the intermediate rungs), followed by a Newton polish of the
final state on its fixed contact network (sparse direct solve of the Hessian bordered by the
loading's stress rows, the walls moving, :mod:`.newton`) that takes the residual forces to the
float64 floor in a few iterations. Afterwards all lengths are rescaled so that the diameters are
exactly the drawn ones in ``[diameter_min, diameter_max]``; :math:`P/k` is scale invariant in 2-D.

Blocked criterion: ``max_i |F_i| <= force_tolerance * <f>`` (wall forces included, ``<f>`` the
mean contact force) and the loading's stress error (:meth:`Barostat.stress_error`: ``|P/p - 1|``
on a frozen aspect, each normal stress's on a free one) ``<= pressure_tolerance``.

Rattlers: grains with fewer than 3 contacts (walls count), removed iteratively; a contact counts
only if its overlap exceeds ``CONTACT_THRESHOLD`` times the mean overlap.

Modules, one concept each: :mod:`.cell` (the cell and its barostat), :mod:`.spec` (the DEM's
parameters as one value), :mod:`.neighbours` (cell list, Verlet list), :mod:`.forces` (forces,
stress, contact list, Hessian), :mod:`.fire` (the FIRE integrator and its state),
:mod:`.newton` (the Newton polish), :mod:`.deposit` (diameters, random deposition),
:mod:`.rattlers`, :mod:`.certificate` (lowest Hessian eigenvalues), :mod:`.protocol`
(:func:`pack`, :func:`pack_spec`).
"""

from .cell import ASPECT_UNIT, MAX_ASPECT, Cell, Barostat, stress_targets
from .certificate import lowest_eigenvalues, stability_eigenvalues
from .deposit import deposit, draw_radii
from .errors import PackingError
from .fire import (
    FIRE_ALPHA0,
    FIRE_F_ALPHA,
    FIRE_F_DEC,
    FIRE_F_INC,
    FIRE_N_DELAY,
    FIRE_N_NEG_MAX,
    FireOutcome,
    FireParams,
    FireState,
    fire_cell,
    run_fire,
    scale_unit,
)
from .forces import (
    Balance,
    Contacts,
    contact_list,
    forces_on_list,
    hessian,
    hessian_from_contacts,
    net_forces,
    stress_tensor,
)
from .neighbours import NeighbourList
from .newton import newton_polish
from .protocol import (
    LADDER,
    PHI_START,
    PHI_START_FEW,
    POLISH_FORCE_TOL,
    RUNG_FORCE_TOL,
    RUNG_PRESSURE_TOL,
    SKIN,
    PackResult,
    pack,
    pack_spec,
)
from .rattlers import CONTACT_THRESHOLD, contact_threshold, find_rattlers
from .spec import DemSpec

__all__ = [
    "ASPECT_UNIT",
    "Balance",
    "CONTACT_THRESHOLD",
    "Cell",
    "Contacts",
    "DemSpec",
    "FIRE_ALPHA0",
    "FIRE_F_ALPHA",
    "FIRE_F_DEC",
    "FIRE_F_INC",
    "FIRE_N_DELAY",
    "FIRE_N_NEG_MAX",
    "FireOutcome",
    "FireParams",
    "FireState",
    "LADDER",
    "Barostat",
    "MAX_ASPECT",
    "NeighbourList",
    "PHI_START",
    "PHI_START_FEW",
    "POLISH_FORCE_TOL",
    "PackResult",
    "PackingError",
    "RUNG_FORCE_TOL",
    "RUNG_PRESSURE_TOL",
    "SKIN",
    "contact_list",
    "contact_threshold",
    "deposit",
    "draw_radii",
    "find_rattlers",
    "fire_cell",
    "forces_on_list",
    "hessian",
    "hessian_from_contacts",
    "lowest_eigenvalues",
    "net_forces",
    "newton_polish",
    "pack",
    "pack_spec",
    "run_fire",
    "scale_unit",
    "stability_eigenvalues",
    "stress_targets",
    "stress_tensor",
]
