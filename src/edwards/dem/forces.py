r"""Linear spring contacts: forces, the virial stress, contact lists and the Hessian, in any
:class:`~.cell.Cell` (walls at +-hx, +-hy; the square is hx = hy).

Contact law (disc-disc and disc-wall): :math:`f = k\,\delta` along the centre line with overlap
:math:`\delta = r_i + r_j - |x_i - x_j|` (or :math:`r_i - \mathrm{gap}` for a wall at distance
gap). Virial stress (units of k, walls included; n the unit vector between centres or the wall
normal, d the centre distance or the centre-to-wall gap), :math:`A = 4 h_x h_y`:

.. math:: \sigma_{ab} = \frac{1}{A}\Big[\sum_{\text{pairs}} f\, d\, n_a n_b
          + \sum_{x\text{-walls}} f\,\mathrm{gap}\;\delta_{ax}\delta_{bx}
          + \sum_{y\text{-walls}} f\,\mathrm{gap}\;\delta_{ay}\delta_{by}\Big],

and the pressure is half its trace, :math:`P = \frac{1}{2A}\big[\sum_\text{pairs} f d +
\sum_\text{wall contacts} f\,\mathrm{gap}\big]`. At equilibrium :math:`\sigma_{xx}` is the x
walls' force per length :math:`2h_y` and :math:`\sigma_{yy}` the y walls' per :math:`2h_x`.

Arrays: x (N, 2) centres, r0 (N,) radii at scale 1, s the common radius scale (radii s r0).
Wall ids are those of :data:`edwards.formats.packing.WALL_IDS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np
import scipy.sparse as sp

from ..formats.packing import WALL_IDS
from .cell import Cell
from .neighbours import NeighbourList

#: The four walls in the order of the kernels' ``side`` loop: gaps x + hx, hx - x, y + hy,
#: hy - y.
WALL_ORDER = ("x_min", "x_max", "y_min", "y_max")
_WALL_CODES = np.array([WALL_IDS[w] for w in WALL_ORDER], np.int64)


@nb.njit(cache=True, error_model="numpy")
def _forces(x, r0, s, hx, hy, k, nl, f, tensor):
    """Contact and wall forces into f (N, 2) (zeroed first) from the Verlet list ``nl``.

    Returns (S, S_xx, sum of contact forces, number of contacts, max |F_i|); see
    :func:`_add_forces`.
    """
    n = x.shape[0]
    for i in range(n):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
    trace, sxx, fsum, nc = _add_forces(x, r0, s, hx, hy, k, nl, f, tensor)
    fmax2 = 0.0
    for i in range(n):
        fmax2 = max(fmax2, f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1])
    return trace, sxx, fsum, nc, math.sqrt(fmax2)


@nb.njit(cache=True, error_model="numpy")
def _add_forces(x, r0, s, hx, hy, k, nl, f, tensor):
    """Add contact and wall forces to f (N, 2) (branch-free pair loop over the flat list of
    ``nl``); radii s r0, walls at +-hx, +-hy.

    Returns (S, S_xx, sum of contact forces, number of contacts): S = S_xx + S_yy the virial
    trace (2 A P) and S_xx = A sigma_xx if ``tensor``, else NaN (FIRE on a frozen aspect needs
    the trace alone, whose pair loop is ~10% faster: perf/bench_fire_step.md).
    """
    n = x.shape[0]
    if tensor:
        trace, sxx, fsum, nc = _pairs_tensor(x, r0, s, k, nl, f)
    else:
        trace, fsum, nc = _pairs_trace(x, r0, s, k, nl, f)
        sxx = math.nan
    wall = nl.wall
    for w in range(wall[n]):
        i = wall[w]
        ri = s * r0[i]
        for side in range(4):
            gap = _wall_gap(x, i, hx, hy, side)
            if gap < ri:
                fm = _wall_push(f, i, side, k * (ri - gap))
                trace += fm * gap
                if side < 2:
                    sxx += fm * gap
                fsum += fm
                nc += 1
    return trace, sxx, fsum, nc


@nb.njit(cache=True, inline="always")
def _pairs_trace(x, r0, s, k, nl, f):
    """The pair loop of :func:`_add_forces` summing the virial trace: (S, sum f, contacts)."""
    pi = nl.i
    pj = nl.j
    trace = 0.0
    fsum = 0.0
    nc = 0
    for p in range(nl.m[0]):
        fm, d, gx, gy, dx, dy = _pair_force(x, r0, s, k, pi[p], pj[p], f)
        trace += fm * d
        fsum += fm
        nc += fm > 0.0
    return trace, fsum, nc


@nb.njit(cache=True, inline="always")
def _pairs_tensor(x, r0, s, k, nl, f):
    """The pair loop of :func:`_add_forces` summing the virial trace and its xx part:
    (S, S_xx, sum f, contacts)."""
    pi = nl.i
    pj = nl.j
    trace = 0.0
    sxx = 0.0
    fsum = 0.0
    nc = 0
    for p in range(nl.m[0]):
        fm, d, gx, gy, dx, dy = _pair_force(x, r0, s, k, pi[p], pj[p], f)
        trace += fm * d
        sxx += gx * dx
        fsum += fm
        nc += fm > 0.0
    return trace, sxx, fsum, nc


@nb.njit(cache=True, inline="always")
def _pair_force(x, r0, s, k, i, j, f):
    """Add the linear-spring force of pair (i, j) (radii s r0) to f; returns
    (|f|, centre distance d, f_x, f_y, dx, dy) with (dx, dy) = x_i - x_j (zero force apart).

    The indices are used as unsigned integers: numba then drops its negative-index
    wrap-around arithmetic, about a quarter of the pair loop's instructions (the
    floating-point operations and their order are unchanged)."""
    iu = np.uint64(i)
    ju = np.uint64(j)
    dx = x[iu, 0] - x[ju, 0]
    dy = x[iu, 1] - x[ju, 1]
    d = math.sqrt(dx * dx + dy * dy)
    fm = k * max(s * (r0[iu] + r0[ju]) - d, 0.0)
    g = fm / d
    gx = g * dx
    gy = g * dy
    f[iu, 0] += gx
    f[iu, 1] += gy
    f[ju, 0] -= gx
    f[ju, 1] -= gy
    return fm, d, gx, gy, dx, dy


@nb.njit(cache=True, inline="always")
def _wall_push(f, i, side, fm):
    """Add the force fm of wall ``side`` (order of :data:`WALL_ORDER`) on grain i; returns fm."""
    if side == 0:
        f[i, 0] += fm
    elif side == 1:
        f[i, 0] -= fm
    elif side == 2:
        f[i, 1] += fm
    else:
        f[i, 1] -= fm
    return fm


@nb.njit(cache=True, inline="always")
def _wall_gap(x, i, hx, hy, side):
    """Distance of centre i from wall ``side`` (the order of :data:`WALL_ORDER`), walls at
    +-hx in x and +-hy in y."""
    if side == 0:
        return x[i, 0] + hx
    if side == 1:
        return hx - x[i, 0]
    if side == 2:
        return x[i, 1] + hy
    return hy - x[i, 1]


@nb.njit(cache=True)
def _contact_list(x, r, hx, hy, nl):
    """All overlapping pairs and wall contacts: (i, j, overlap, d_or_h, nx, ny).

    (nx, ny) is the unit vector from i towards j (or towards the wall); walls get the ids of
    ``_WALL_CODES``; walls at +-hx in x and +-hy in y. Pairs come from the flat list of the
    NeighbourList ``nl``.
    """
    pi = nl.i
    pj = nl.j
    m = nl.m[0]
    n = x.shape[0]
    cap = m + 4 * n
    ci = np.empty(cap, np.int64)
    cj = np.empty(cap, np.int64)
    ov = np.empty(cap)
    dist = np.empty(cap)
    nx = np.empty(cap)
    ny = np.empty(cap)
    c = 0
    for p in range(m):
        i = pi[p]
        j = pj[p]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        rr = r[i] + r[j]
        d2 = dx * dx + dy * dy
        if d2 < rr * rr:
            d = math.sqrt(d2)
            ci[c], cj[c], ov[c], dist[c] = i, j, rr - d, d
            nx[c] = dx / d
            ny[c] = dy / d
            c += 1
    for i in range(n):
        for w in range(4):
            gap = _wall_gap(x, i, hx, hy, w)
            if gap < r[i]:
                ci[c], cj[c], ov[c], dist[c] = i, _WALL_CODES[w], r[i] - gap, gap
                nx[c] = (-1.0, 1.0, 0.0, 0.0)[w]
                ny[c] = (0.0, 0.0, -1.0, 1.0)[w]
                c += 1
    return ci[:c], cj[:c], ov[:c], dist[:c], nx[:c], ny[:c]


@dataclass
class Contacts:
    """Contact list of a configuration; every array has M rows (see :func:`contact_list`).

    i, j : (M,) int64 grains, i < j, or j a wall id (``WALL_IDS``, negative);
    overlap : (M,) δ > 0; distance : (M,) centre distance d, or centre-to-wall distance h;
    normal : (M, 2) unit vector from i towards j or the wall.
    """

    i: np.ndarray
    j: np.ndarray
    overlap: np.ndarray
    distance: np.ndarray
    normal: np.ndarray


def contact_list(x: np.ndarray, r: np.ndarray, cell: Cell) -> Contacts:
    """Every overlapping grain pair (i < j) and grain-wall contact of a configuration.

    x : (N, 2) centres; r : (N,) radii; ``cell`` the walls. Returns :class:`Contacts`.
    """
    nl = NeighbourList.build(x, r, cell, 0.0)
    ci, cj, ov, dist, nx, ny = _contact_list(x, r, cell.hx, cell.hy, nl)
    return Contacts(ci, cj, ov, dist, np.stack([nx, ny], axis=1))


class Balance(NamedTuple):
    """Net forces and stresses of a configuration (:func:`net_forces`).

    forces : (N, 2) net contact + wall force on each grain; stress_xx, stress_yy : the virial
    normal stresses (units of k); mean_force : mean contact force (0 without contacts);
    max_force : max_i |F_i|.
    """

    forces: np.ndarray
    stress_xx: float
    stress_yy: float
    mean_force: float
    max_force: float

    @property
    def pressure(self) -> float:
        """P = (sigma_xx + sigma_yy) / 2."""
        return 0.5 * (self.stress_xx + self.stress_yy)

    @property
    def force_ratio(self) -> float:
        """max|F_i| / <f> (inf without contacts)."""
        return self.max_force / self.mean_force if self.mean_force > 0 else math.inf


def net_forces(x: np.ndarray, r: np.ndarray, cell: Cell, k: float = 1.0) -> Balance:
    """Net contact + wall force on each grain and the normal stresses.

    x : (N, 2) centres, r : (N,) radii, ``cell`` the walls, k the spring constant.
    """
    nl = NeighbourList.build(x, r, cell, 0.0)
    f = np.zeros_like(x)
    trace, sxx, fsum, nc, fmax = _forces(x, r, 1.0, cell.hx, cell.hy, k, nl, f, True)
    area = cell.area
    return Balance(f, sxx / area, (trace - sxx) / area, (fsum / nc if nc else 0.0), fmax)


def forces_on_list(
    x: np.ndarray,
    r0: np.ndarray,
    s: float,
    cell: Cell,
    nl: NeighbourList,
    f: np.ndarray,
    k: float = 1.0,
    tensor: bool = False,
):
    """Forces into f (N, 2) at radius scale s (radii s r0) from the Verlet list ``nl``, as one
    FIRE step computes them (``tensor``: on a free aspect). Returns (S, S_xx, sum of contact
    forces, contacts, max|F_i|) with S = 2 A P the virial trace and S_xx = A sigma_xx (NaN
    unless ``tensor``)."""
    return _forces(x, r0, s, cell.hx, cell.hy, k, nl, f, tensor)


def stress_tensor(c: Contacts, area: float, k: float = 1.0) -> np.ndarray:
    """Virial stress (sigma_xx, sigma_yy, sigma_xy) (3,) of contacts ``c`` in a cell of
    ``area`` (module docstring; a wall's normal is along its axis, so it adds to one normal
    component only)."""
    fd = k * c.overlap * c.distance
    nx, ny = c.normal[:, 0], c.normal[:, 1]
    return np.array([np.sum(fd * nx * nx), np.sum(fd * ny * ny), np.sum(fd * nx * ny)]) / area


def hessian(
    x: np.ndarray, r: np.ndarray, cell: Cell, active: np.ndarray | None = None, k: float = 1.0
) -> sp.csr_matrix:
    r"""Sparse Hessian (2N, 2N) of the elastic energy :math:`U = \frac{k}{2}\sum \delta^2`.

    Pair block: :math:`k\,[\hat n\hat n^T - (\delta/d)(I - \hat n\hat n^T)]`; wall contact: k on
    the wall-normal coordinate. If ``active`` (N,) bool is given, the matrix is restricted to
    the degrees of freedom of the active grains (rows/columns 2i, 2i+1 in active order).
    """
    return hessian_from_contacts(x.shape[0], contact_list(x, r, cell), active, k)


def hessian_from_contacts(
    n: int, c: Contacts, active: np.ndarray | None = None, k: float = 1.0
) -> sp.csr_matrix:
    """The Hessian of :func:`hessian` from a contact list ``c`` of ``n`` grains."""
    pair = c.j >= 0
    i, j = c.i[pair], c.j[pair]
    nrm = c.normal[pair]
    dl = c.overlap[pair] / c.distance[pair]
    rows, cols, vals = [], [], []
    for a in range(2):
        for b in range(2):
            nn = nrm[:, a] * nrm[:, b]
            kab = k * (nn - dl * ((a == b) - nn))
            rows += [2 * i + a, 2 * j + a, 2 * i + a, 2 * j + a]
            cols += [2 * i + b, 2 * j + b, 2 * j + b, 2 * i + b]
            vals += [kab, kab, -kab, -kab]
    w = ~pair
    wi = c.i[w]
    axis = np.where(np.abs(c.normal[w, 0]) > 0.5, 0, 1)
    rows.append(2 * wi + axis)
    cols.append(2 * wi + axis)
    vals.append(np.full(wi.size, k))
    H = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n, 2 * n)
    ).tocsr()
    if active is not None:
        dof = np.flatnonzero(np.repeat(active, 2))
        H = H[dof][:, dof]
    return H
