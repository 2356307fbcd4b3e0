r"""The equilibrium matrix of a packing's own contact network (the force network ensemble).

Unknowns: one normal force :math:`f_m \ge 0` per *network contact*: a counted contact
(overlap > ``contact_threshold``) between two non-rattlers or between a non-rattler and a wall.
Rows: the x and y balance of every non-rattler,

.. math::  \sum_{m \ni g} f_m\, \epsilon_{gm}\, \hat n_m = 0, \qquad
           \epsilon_{gm} = -1 \text{ if } g = i_m, \; +1 \text{ if } g = j_m,

(:math:`\hat n_m = (\cos\theta_m, \sin\theta_m)` from :math:`i_m` towards :math:`j_m` or the
wall), and the total normal force on each of the four walls fixed to the DEM's,
:math:`\sum_{m \in w} f_m |\hat n_m \cdot \hat e_w| = F_w`. The opposite walls' totals follow
from the grains' balance, so the rank is at most :math:`2N + 2`; the reduced system
(:attr:`Network.reduced`) drops the x_max and y_max rows. Null-space dimension
:math:`k = M - (2N + 2)`.

Units: forces in k x length (the packing's); angles in radians.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from ..formats.packing import WALL_IDS, Packing

#: Largest |A f_DEM - b| / <f_DEM> accepted as "the DEM's forces balance" on the network.
BALANCE_TOLERANCE = 1e-6
#: Walls whose total rows are kept in the reduced system (the other two follow).
KEPT_WALLS = ("x_min", "y_min")


class NetworkError(ValueError):
    """A contact network the force network ensemble refuses (floppy modes, DEM forces that do
    not balance, no interior grain, no strictly positive state); names the file and the reason."""


@dataclasses.dataclass(frozen=True)
class Network:
    """The equilibrium system of one packing.

    contact : (M,) int, index into the packing's contact list of each network contact.
    i, j : (M,) int, its grains (j < 0: a wall id, :data:`edwards.formats.packing.WALL_IDS`).
    angle : (M,) radians; dem_force : (M,) the DEM's forces.
    grains : (N,) int, the non-rattlers (row block of grain ``grains[q]``: rows 2q, 2q + 1).
    A : (2N + 4, M) sparse CSR, rows: x, y of each non-rattler, then the walls in the order of
        :data:`WALL_IDS`; b : (2N + 4,).
    source : the file name for messages.
    """

    contact: np.ndarray
    i: np.ndarray
    j: np.ndarray
    angle: np.ndarray
    dem_force: np.ndarray
    grains: np.ndarray
    A: sp.csr_matrix
    b: np.ndarray
    source: str = "<packing>"

    @property
    def n_contacts(self) -> int:
        return int(self.contact.size)

    @property
    def n_grains(self) -> int:
        return int(self.grains.size)

    @property
    def n_wall_contacts(self) -> int:
        return int(np.count_nonzero(self.j < 0))

    @property
    def rank(self) -> int:
        """The rank of a network without floppy modes, 2N + 2."""
        return 2 * self.n_grains + 2

    @property
    def k(self) -> int:
        """Null-space dimension M - (2N + 2) (the number of free directions of the forces)."""
        return self.n_contacts - self.rank

    def reduced(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """(A', b'): the grains' rows and the walls of :data:`KEPT_WALLS` (2N + 2 rows)."""
        names = list(WALL_IDS)
        keep = np.r_[
            np.arange(2 * self.n_grains), [2 * self.n_grains + names.index(w) for w in KEPT_WALLS]
        ]
        return self.A[keep], self.b[keep]

    def residual(self, f: np.ndarray) -> float:
        """max |A f - b| / <f_DEM> (every row, the dropped walls included)."""
        return float(np.max(np.abs(self.A @ f - self.b)) / np.mean(self.dem_force))


def network_contacts(packing: Packing) -> np.ndarray:
    """Indices (M,) of the packing's network contacts: counted, between non-rattlers or a
    non-rattler and a wall."""
    thr = float(packing.attrs["contact_threshold"])
    ci = np.asarray(packing.contact_i, dtype=np.int64)
    cj = np.asarray(packing.contact_j, dtype=np.int64)
    ratt = np.asarray(packing.rattler, dtype=bool)
    ok = (np.asarray(packing.contact_overlap) > thr) & ~ratt[ci]
    ok &= (cj < 0) | ~ratt[np.maximum(cj, 0)]
    return np.flatnonzero(ok)


def equilibrium_matrix(i, j, angle, grains, n_all: int) -> sp.csr_matrix:
    r"""The (2N + 4, M) matrix of the module docstring: grains' x, y rows then the four walls'
    totals (:math:`|\cos\theta|` for the x walls, :math:`|\sin\theta|` for the y walls).

    i, j, angle : (M,); grains : (N,) the non-rattlers; n_all : grains of the packing.
    """
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    c, s = np.cos(angle), np.sin(angle)
    row_of = np.full(n_all, -1, np.int64)
    row_of[grains] = np.arange(grains.size)
    m = np.arange(i.size)
    gg = j >= 0
    rows = [2 * row_of[i], 2 * row_of[i] + 1, 2 * row_of[j[gg]], 2 * row_of[j[gg]] + 1]
    cols = [m, m, m[gg], m[gg]]
    vals = [-c, -s, c[gg], s[gg]]
    for q, wid in enumerate(WALL_IDS.values()):
        w = j == wid
        rows.append(np.full(int(w.sum()), 2 * grains.size + q))
        cols.append(m[w])
        vals.append(np.abs(c[w]) if q < 2 else np.abs(s[w]))
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(2 * grains.size + 4, i.size),
    )


def build_network(
    packing: Packing, *, source: str = "<packing>", tolerance: float = BALANCE_TOLERANCE
) -> Network:
    """The :class:`Network` of a packing, with the wall totals of the DEM's forces.

    Refuses (:class:`NetworkError`, naming ``source``): a network without contacts or with a
    non-positive DEM force (no strictly positive state: the polytope's interior is empty), and
    DEM forces whose residual on the network exceeds ``tolerance`` (relative to the mean force).
    """
    cid = network_contacts(packing)
    if cid.size == 0:
        raise NetworkError(f"{source}: no contact between non-rattlers: nothing to sample")
    grains = np.flatnonzero(~np.asarray(packing.rattler, dtype=bool))
    i = np.asarray(packing.contact_i, np.int64)[cid]
    j = np.asarray(packing.contact_j, np.int64)[cid]
    angle = np.asarray(packing.contact_angle, np.float64)[cid]
    f = np.asarray(packing.contact_force, np.float64)[cid]
    if not np.all(f > 0):
        m = int(np.argmin(f))
        raise NetworkError(
            f"{source}: the DEM force of network contact {int(cid[m])} is "
            f"{f[m]:.3g} <= 0: no strictly positive state is known (the force "
            f"polytope's interior may be empty)"
        )
    A = equilibrium_matrix(i, j, angle, grains, packing.n_grains)
    b = np.zeros(A.shape[0])
    b[-4:] = (A @ f)[-4:]
    net = Network(cid, i, j, angle, f, grains, A, b, source)
    res = net.residual(f)
    if not res <= tolerance:
        raise NetworkError(
            f"{source}: the DEM's forces do not balance on the contact network: "
            f"max |A f - b| = {res:.3g} x <f> > {tolerance:g} (an unblocked "
            f"packing, or rattlers carrying force)"
        )
    return net
