r"""DEM engine: seeded blocked packings of frictionless discs in a hard-walled square cell.

The paper's DEM section, as a function of a seed: discs with diameters uniform in
``[diameter_min, diameter_max]`` are deposited at random without overlap at low density into a
square cell with flat fixed walls, then their diameters grow by a common factor while they
relax, until the packing is *blocked* at the target isotropic pressure.

Model
-----
* Contact law (disc-disc and disc-wall): repulsive linear spring along the centre line,
  :math:`f = k\,\delta` with overlap :math:`\delta = r_i + r_j - |x_i - x_j|` (or
  :math:`r_i - h` for a wall at distance :math:`h`). No friction, no rotation, no gravity.
  Units: :math:`k = 1`, grain mass :math:`m = 1` for every grain (statics do not depend on
  masses), lengths in the units of the configured diameters.
* Pressure (2-D virial, wall contacts included), dimensionless in units of :math:`k`:

  .. math:: P = \frac{1}{2A}\Big[\sum_{\text{pairs}} f_{ij}\, d_{ij}
            + \sum_{\text{wall contacts}} f_{iw}\, h_{iw}\Big],\qquad A = L^2 .

Protocol
--------
Pressure-controlled FIRE 2.0 (Bitzek et al. 2006; Guénolé et al. 2020) with the common radius
scale as one more degree of freedom driven by :math:`2A(p_\mathrm{target} - P)`, down a pressure
ladder (1e-2, 1e-3, then the target; loose tolerance on the intermediate rungs), followed by a
Newton polish of the final state on its fixed contact network (sparse direct solve of the
bordered system: Hessian plus the pressure constraint) that takes the residual forces to the
float64 floor in a few iterations. Afterwards all lengths are rescaled so that the diameters are
exactly the drawn ones in ``[diameter_min, diameter_max]``; :math:`P/k` is scale invariant in 2-D.

Blocked criterion: ``max_i |F_i| <= force_tolerance * <f>`` (wall forces included, ``<f>`` the
mean contact force) and ``|P/p_target - 1| <= pressure_tolerance``.

Rattlers: grains with fewer than 3 contacts (walls count), removed iteratively; a contact counts
only if its overlap exceeds ``CONTACT_THRESHOLD`` times the mean overlap.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import __version__
from .config import DT_STABILITY_LIMIT, PRESSURE_MAX, precision_floor
from .packing_io import Packing

#: A contact counts toward Z only if overlap > CONTACT_THRESHOLD * mean overlap.
CONTACT_THRESHOLD = 1e-8
#: Pressure ladder above the target (each rung used only if it exceeds 3x the target).
LADDER = (1e-2, 1e-3)
#: Loose force tolerance (fraction of <f>) and pressure tolerance on intermediate rungs.
RUNG_FORCE_TOL = 1e-2
RUNG_PRESSURE_TOL = 1e-2
#: Force tolerance at which FIRE hands over to the Newton polish at the target.
POLISH_FORCE_TOL = 1e-5
#: Initial packing fraction of the random deposition (lower for a handful of grains, where a
#: random sequential addition at 0.4 can fail to fit the last disc into the small cell).
PHI_START = 0.4
PHI_START_FEW = 0.2
#: Verlet skin as a fraction of the smallest diameter.
SKIN = 0.3
#: FIRE 2.0 parameters (Guénolé et al. 2020, table 1).
FIRE_N_DELAY = 20
FIRE_F_INC = 1.1
FIRE_F_DEC = 0.5
FIRE_ALPHA0 = 0.25
FIRE_F_ALPHA = 0.99
FIRE_N_NEG_MAX = 20000

# status codes returned by the FIRE kernel
_RUNNING, _CONVERGED, _NAN, _ESCAPED, _OVERFLOW = 0, 1, 2, 3, 4


class PackingError(RuntimeError):
    """A packing run that failed: NaN, a grain leaving the cell, or no convergence."""


# --------------------------------------------------------------------------------------------
# Numba kernels. Arrays: x (N, 2) positions, r0 (N,) unscaled radii, s the radius scale (radii
# are s * r0), half the box side `h` (walls at -h and +h in x and y).


@nb.njit(cache=True)
def _rsa_place(cand, r0, h, cell):
    """Random sequential addition of discs (in the given order) at candidate points.

    cand : (K, 2) candidate centres uniform in [-1, 1]^2 (mapped into the admissible square
    [-h + r, h - r]^2 of each disc). Returns (positions (N, 2), number placed, candidates used).
    """
    n = r0.shape[0]
    nc = int(2.0 * h / cell) + 1
    head = -np.ones(nc * nc, np.int64)
    nxt = -np.ones(n, np.int64)
    pos = np.zeros((n, 2))
    k = 0
    placed = 0
    while placed < n and k < cand.shape[0]:
        ri = r0[placed]
        px = cand[k, 0] * (h - ri)
        py = cand[k, 1] * (h - ri)
        k += 1
        cx = min(int((px + h) / cell), nc - 1)
        cy = min(int((py + h) / cell), nc - 1)
        ok = True
        for ix in range(max(cx - 1, 0), min(cx + 2, nc)):
            for iy in range(max(cy - 1, 0), min(cy + 2, nc)):
                j = head[ix * nc + iy]
                while j >= 0:
                    dx = px - pos[j, 0]
                    dy = py - pos[j, 1]
                    rr = ri + r0[j]
                    if dx * dx + dy * dy < rr * rr:
                        ok = False
                        break
                    j = nxt[j]
                if not ok:
                    break
            if not ok:
                break
        if ok:
            pos[placed, 0] = px
            pos[placed, 1] = py
            c = cx * nc + cy
            nxt[placed] = head[c]
            head[c] = placed
            placed += 1
    return pos, placed, k


@nb.njit(cache=True)
def _neighbour_list(x, r, h, cutoff_extra, pi, pj, wall):
    """Flat half Verlet list of pairs i < j with |x_i - x_j| < r_i + r_j + cutoff_extra.

    pi, pj (capacity,) int32 receive the pairs (sorted by i); wall (N + 1,) int32 receives the
    grains within r_i + cutoff_extra of a wall, its last entry the count. Returns the number of
    pairs, or -1 if ``pi`` is too small.
    """
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, r[i])
    cell = 2.0 * rmax + cutoff_extra
    nc = max(int(2.0 * h / cell), 1)
    cell = 2.0 * h / nc
    ncell = nc * nc
    count = np.zeros(ncell + 1, np.int64)
    cidx = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(int((x[i, 0] + h) / cell), 0), nc - 1)
        cy = min(max(int((x[i, 1] + h) / cell), 0), nc - 1)
        cidx[i] = cx * nc + cy
        count[cidx[i] + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    order = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cidx[i]]] = i
        fill[cidx[i]] += 1
    m = 0
    nw = 0
    cap = pi.shape[0]
    for i in range(n):
        reach = r[i] + cutoff_extra
        if (x[i, 0] + h < reach or h - x[i, 0] < reach or x[i, 1] + h < reach
                or h - x[i, 1] < reach):
            wall[nw] = i
            nw += 1
        c = cidx[i]
        cx = c // nc
        cy = c - cx * nc
        for ix in range(max(cx - 1, 0), min(cx + 2, nc)):
            for iy in range(max(cy - 1, 0), min(cy + 2, nc)):
                cc = ix * nc + iy
                for kk in range(count[cc], count[cc + 1]):
                    j = order[kk]
                    if j <= i:
                        continue
                    dx = x[i, 0] - x[j, 0]
                    dy = x[i, 1] - x[j, 1]
                    rc = r[i] + r[j] + cutoff_extra
                    if dx * dx + dy * dy < rc * rc:
                        if m >= cap:
                            return -1
                        pi[m] = i
                        pj[m] = j
                        m += 1
    wall[n] = nw
    return m


@nb.njit(cache=True, error_model="numpy")
def _forces(x, r0, s, h, k, pi, pj, m, wall, f):
    """Contact and wall forces into f (N, 2) from the flat pair list.

    Returns (virial sum, sum of contact forces, number of contacts, max |F_i|); the virial
    sum is :math:`\\sum f d + \\sum f h`, so that P = virial / (2 A).
    """
    n = x.shape[0]
    for i in range(n):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
    vir, fsum, nc = _add_forces(x, r0, s, h, k, pi, pj, m, wall, f)
    fmax2 = 0.0
    for i in range(n):
        fmax2 = max(fmax2, f[i, 0] * f[i, 0] + f[i, 1] * f[i, 1])
    return vir, fsum, nc, math.sqrt(fmax2)


@nb.njit(cache=True, error_model="numpy")
def _add_forces(x, r0, s, h, k, pi, pj, m, wall, f):
    """Add contact and wall forces to f (N, 2) (branch-free pair loop over the flat list).

    Radii are s * r0. Returns (virial sum, sum of contact forces, number of contacts).
    """
    n = x.shape[0]
    vir = 0.0
    fsum = 0.0
    nc = 0
    for p in range(m):
        i = pi[p]
        j = pj[p]
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        d = math.sqrt(dx * dx + dy * dy)
        ov = max(s * (r0[i] + r0[j]) - d, 0.0)
        fm = k * ov
        g = fm / d
        gx = g * dx
        gy = g * dy
        f[i, 0] += gx
        f[i, 1] += gy
        f[j, 0] -= gx
        f[j, 1] -= gy
        vir += fm * d
        fsum += fm
        nc += ov > 0.0
    # walls at -h (ids -1, -3) and +h (ids -2, -4)
    for w in range(wall[n]):
        i = wall[w]
        ri = s * r0[i]
        for side in range(4):
            if side == 0:
                gap = x[i, 0] + h
            elif side == 1:
                gap = h - x[i, 0]
            elif side == 2:
                gap = x[i, 1] + h
            else:
                gap = h - x[i, 1]
            if gap < ri:
                fm = k * (ri - gap)
                if side == 0:
                    f[i, 0] += fm
                elif side == 1:
                    f[i, 0] -= fm
                elif side == 2:
                    f[i, 1] += fm
                else:
                    f[i, 1] -= fm
                vir += fm * gap
                fsum += fm
                nc += 1
    return vir, fsum, nc


@nb.njit(cache=True, error_model="numpy")
def _fire(x, v, r0, st, h, k, p_target, ftol, ptol, dt_max, max_steps, skin,
          nb_i, nb_j, nb_m, wall, xref, f, fire_state):
    """Run pressure-controlled FIRE 2.0 for at most ``max_steps`` steps.

    x, v, f : (N, 2) positions, velocities and forces, updated in place.
    st : (3,) float array [q, q_dot, s_ref]: the scale coordinate q (radius scale
        s = exp(q / q_unit), q_unit = sqrt(N) <d>), its velocity, and s at the last
        neighbour-list build.
    nb_i, nb_j : flat pair list, nb_m (1,) its length; wall : wall candidates (see
        :func:`_neighbour_list`); all rebuilt in place when the skin is used up.
    fire_state : (6,) float array [dt, alpha, n_pos, n_neg, steps_total, rebuilds].
    Returns (status, steps taken, P, max|F| / <f>).
    """
    n = x.shape[0]
    area = 4.0 * h * h
    q_unit = math.sqrt(n) * 2.0 * np.mean(r0)
    dt = fire_state[0]
    alpha = fire_state[1]
    n_pos = int(fire_state[2])
    n_neg = int(fire_state[3])
    dt_min = 0.02 * dt_max
    r0max = np.max(r0)
    q = st[0]
    vq = st[1]
    s = math.exp(q / q_unit)
    m = nb_m[0]
    vir, fsum, nc, fmax = _forces(x, r0, s, h, k, nb_i, nb_j, m, wall, f)
    P = vir / (2.0 * area)
    fq = 2.0 * area * (p_target - P) / q_unit
    status = _RUNNING
    steps = 0
    ratio = np.inf
    for step in range(max_steps + 1):
        # pass A: power F.v, |F|^2, |v|^2 and max |F_i| over all degrees of freedom
        power = fq * vq
        fn2 = fq * fq
        vn2 = vq * vq
        fmax2 = 0.0
        for i in range(n):
            fx = f[i, 0]
            fy = f[i, 1]
            a = fx * fx + fy * fy
            fmax2 = max(fmax2, a)
            fn2 += a
            power += fx * v[i, 0] + fy * v[i, 1]
            vn2 += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
        fmax = math.sqrt(fmax2)
        fmean = fsum / nc if nc > 0 else 0.0
        ratio = fmax / fmean if fmean > 0 else np.inf
        if not (math.isfinite(P) and math.isfinite(fmax)):
            status = _NAN
            break
        if fmean > 0 and ratio <= ftol and abs(P / p_target - 1.0) <= ptol:
            status = _CONVERGED
            break
        if step == max_steps:
            break
        if power > 0.0:
            n_pos += 1
            n_neg = 0
            if n_pos > FIRE_N_DELAY:
                dt = min(dt * FIRE_F_INC, dt_max)
                alpha *= FIRE_F_ALPHA
        else:
            n_pos = 0
            n_neg += 1
            if n_neg > FIRE_N_NEG_MAX:
                break
            if dt * FIRE_F_DEC >= dt_min:
                dt *= FIRE_F_DEC
            alpha = FIRE_ALPHA0
            for i in range(n):
                x[i, 0] -= 0.5 * dt * v[i, 0]
                x[i, 1] -= 0.5 * dt * v[i, 1]
                v[i, 0] = 0.0
                v[i, 1] = 0.0
            q -= 0.5 * dt * vq
            vq = 0.0
            vn2 = 0.0
            power = 0.0
        # semi-implicit Euler v' = v + dt F with FIRE mixing v'' = (1 - a) v' + a |v'| F/|F|;
        # |v'|^2 = |v|^2 + 2 dt F.v + dt^2 |F|^2 from pass A, so one pass does it all
        mix = power > 0.0 and fn2 > 0.0
        a1 = 1.0 - alpha if mix else 1.0
        vp2 = max(vn2 + 2.0 * dt * power + dt * dt * fn2, 0.0)
        a2 = alpha * math.sqrt(vp2 / fn2) if mix else 0.0
        b2 = a1 * dt + a2
        vq = a1 * vq + b2 * fq
        maxd2 = 0.0
        for i in range(n):
            vx = a1 * v[i, 0] + b2 * f[i, 0]
            vy = a1 * v[i, 1] + b2 * f[i, 1]
            v[i, 0] = vx
            v[i, 1] = vy
            x[i, 0] += dt * vx
            x[i, 1] += dt * vy
            f[i, 0] = 0.0
            f[i, 1] = 0.0
            dx = x[i, 0] - xref[i, 0]
            dy = x[i, 1] - xref[i, 1]
            maxd2 = max(maxd2, dx * dx + dy * dy)
        q += dt * vq
        s = math.exp(q / q_unit)
        steps += 1
        # Verlet list still valid while 2 max displacement + 2 r0max (s - s_ref) < skin
        if 2.0 * math.sqrt(maxd2) + 2.0 * r0max * max(s - st[2], 0.0) >= skin:
            for i in range(n):
                if not (abs(x[i, 0]) < h + 1.0 and abs(x[i, 1]) < h + 1.0):
                    status = _ESCAPED if math.isfinite(x[i, 0] + x[i, 1]) else _NAN
                    break
            if status != _RUNNING:
                break
            m = _neighbour_list(x, s * r0, h, skin, nb_i, nb_j, wall)
            if m < 0:
                status = _OVERFLOW
                break
            nb_m[0] = m
            for i in range(n):
                xref[i, 0] = x[i, 0]
                xref[i, 1] = x[i, 1]
            st[2] = s
            fire_state[5] += 1
        vir, fsum, nc = _add_forces(x, r0, s, h, k, nb_i, nb_j, m, wall, f)
        P = vir / (2.0 * area)
        fq = 2.0 * area * (p_target - P) / q_unit
    st[0] = q
    st[1] = vq
    fire_state[0] = dt
    fire_state[1] = alpha
    fire_state[2] = n_pos
    fire_state[3] = n_neg
    fire_state[4] += steps
    return status, steps, P, ratio


@nb.njit(cache=True)
def _contact_list(x, r, h, pi, pj, m):
    """All overlapping pairs and wall contacts: (i, j, overlap, d_or_h, nx, ny).

    (nx, ny) is the unit vector from i towards j (or towards the wall); wall ids -1 x_min,
    -2 x_max, -3 y_min, -4 y_max. Pairs come from the flat list (pi, pj)[:m].
    """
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
            ci[c] = i
            cj[c] = j
            ov[c] = rr - d
            dist[c] = d
            nx[c] = dx / d
            ny[c] = dy / d
            c += 1
    for i in range(n):
        for w in range(4):
            if w == 0:
                gap, ux, uy = x[i, 0] + h, -1.0, 0.0
            elif w == 1:
                gap, ux, uy = h - x[i, 0], 1.0, 0.0
            elif w == 2:
                gap, ux, uy = x[i, 1] + h, 0.0, -1.0
            else:
                gap, ux, uy = h - x[i, 1], 0.0, 1.0
            if gap < r[i]:
                ci[c] = i
                cj[c] = -(w + 1)
                ov[c] = r[i] - gap
                dist[c] = gap
                nx[c] = ux
                ny[c] = uy
                c += 1
    return ci[:c], cj[:c], ov[:c], dist[:c], nx[:c], ny[:c]


# --------------------------------------------------------------------------------------------
# Python-level functions


@dataclass
class Contacts:
    """Contact list of a configuration. Arrays of shape (M,); see :func:`contact_list`."""

    i: np.ndarray
    j: np.ndarray
    overlap: np.ndarray
    distance: np.ndarray
    normal: np.ndarray  # (M, 2) unit vector from i towards j or the wall

    @property
    def force(self) -> np.ndarray:
        return self.overlap  # k = 1


class NeighbourList:
    """Flat half Verlet list: pairs ``i[:m] < j[:m]`` and the wall candidates ``wall``."""

    def __init__(self, x: np.ndarray, r: np.ndarray, half_box: float, extra: float,
                 capacity: int | None = None):
        n = x.shape[0]
        cap = capacity if capacity is not None else 6 * n + 16
        self.wall = np.zeros(n + 1, np.int32)
        self.m = np.zeros(1, np.int64)
        while True:
            self.i = np.empty(cap, np.int32)
            self.j = np.empty(cap, np.int32)
            m = _neighbour_list(x, r, half_box, extra, self.i, self.j, self.wall)
            if m >= 0:
                self.m[0] = m
                return
            cap *= 2

    def grow(self):
        """Double the capacity (contents must be rebuilt by the caller)."""
        self.i = np.empty(2 * self.i.size, np.int32)
        self.j = np.empty(2 * self.j.size, np.int32)


def contact_list(x: np.ndarray, r: np.ndarray, half_box: float) -> Contacts:
    """Every overlapping grain pair (i < j) and grain-wall contact of a configuration.

    x : (N, 2) centres; r : (N,) radii; walls at +-half_box. Returns :class:`Contacts`.
    """
    nl = NeighbourList(x, r, half_box, 0.0)
    ci, cj, ov, dist, nx, ny = _contact_list(x, r, half_box, nl.i, nl.j, nl.m[0])
    return Contacts(ci, cj, ov, dist, np.stack([nx, ny], axis=1))


def net_forces(x: np.ndarray, r: np.ndarray, half_box: float, k: float = 1.0):
    """Net contact + wall force on each grain and the virial pressure.

    x : (N, 2) centres, r : (N,) radii, walls at +-half_box, k the spring constant.
    Returns (forces (N, 2), pressure P = virial / (2 L^2), mean contact force, max |F_i|).
    """
    nl = NeighbourList(x, r, half_box, 0.0)
    f = np.zeros_like(x)
    vir, fsum, nc, fmax = _forces(x, r, 1.0, half_box, k, nl.i, nl.j, nl.m[0], nl.wall, f)
    area = 4.0 * half_box**2
    return f, vir / (2.0 * area), (fsum / nc if nc else 0.0), fmax


def find_rattlers(n: int, c: Contacts, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Iteratively flag grains with fewer than 3 counted contacts (walls count).

    Returns (rattler (N,) bool, z (N,) int32): z counts contacts with overlap > threshold; for
    non-rattlers only those with non-rattlers (walls included).
    """
    counted = c.overlap > threshold
    ci, cj = c.i[counted], c.j[counted]
    pair = cj >= 0
    rattler = np.zeros(n, bool)
    while True:
        alive = ~rattler[ci] & np.where(pair, ~rattler[np.maximum(cj, 0)], True)
        z = np.bincount(ci[alive], minlength=n) + np.bincount(cj[alive & pair], minlength=n)
        new = (z < 3) & ~rattler
        if not new.any():
            break
        rattler |= new
    z_all = np.bincount(ci, minlength=n) + np.bincount(cj[pair], minlength=n)
    z = np.where(rattler, z_all, z)
    return rattler, z.astype(np.int32)


def hessian(x: np.ndarray, r: np.ndarray, half_box: float, active: np.ndarray | None = None,
            k: float = 1.0) -> sp.csr_matrix:
    r"""Sparse Hessian (2N, 2N) of the elastic energy :math:`U = \frac{k}{2}\sum \delta^2`.

    Pair block: :math:`k\,[\hat n\hat n^T - (\delta/d)(I - \hat n\hat n^T)]`; wall contact: k on
    the wall-normal coordinate. If ``active`` (N,) bool is given, the matrix is restricted to
    the degrees of freedom of the active grains (rows/columns 2i, 2i+1 in active order).
    """
    c = contact_list(x, r, half_box)
    return _hessian_from_contacts(x.shape[0], c, active, k)


def _hessian_from_contacts(n, c: Contacts, active, k=1.0):
    pair = c.j >= 0
    i, j = c.i[pair], c.j[pair]
    nrm = c.normal[pair]
    dl = c.overlap[pair] / c.distance[pair]
    blocks = np.empty((i.size, 2, 2))
    for a in range(2):
        for b in range(2):
            nn = nrm[:, a] * nrm[:, b]
            blocks[:, a, b] = k * (nn - dl * ((a == b) - nn))
    rows, cols, vals = [], [], []
    for a in range(2):
        for b in range(2):
            kab = blocks[:, a, b]
            rows += [2 * i + a, 2 * j + a, 2 * i + a, 2 * j + a]
            cols += [2 * i + b, 2 * j + b, 2 * j + b, 2 * i + b]
            vals += [kab, kab, -kab, -kab]
    w = ~pair
    wi = c.i[w]
    axis = np.where(np.abs(c.normal[w, 0]) > 0.5, 0, 1)
    rows.append(2 * wi + axis)
    cols.append(2 * wi + axis)
    vals.append(np.full(wi.size, k))
    H = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(2 * n, 2 * n)).tocsr()
    if active is not None:
        dof = np.flatnonzero(np.repeat(active, 2))
        H = H[dof][:, dof]
    return H


def lowest_eigenvalues(H: sp.spmatrix, k: int = 6) -> np.ndarray:
    """The ``k`` smallest eigenvalues of the symmetric sparse matrix ``H`` (shift-invert).

    The Lanczos start vector is fixed, so the same matrix gives the same numbers bit for bit.
    """
    k = min(k, H.shape[0] - 2)
    if k < 1 or H.shape[0] < 8:
        return np.linalg.eigvalsh(H.toarray())[: max(k, 1)]
    shift = -1e-3 * abs(H.diagonal()).mean()
    v0 = np.random.default_rng(0).standard_normal(H.shape[0])  # ARPACK's start, fixed
    vals = spla.eigsh(H.tocsc(), k=k, sigma=shift, which="LM", v0=v0,
                      return_eigenvectors=False)
    return np.sort(vals)


def draw_radii(n: int, diameter_min: float, diameter_max: float,
               rng: np.random.Generator) -> np.ndarray:
    """Radii (n,) of diameters uniform in [diameter_min, diameter_max], from ``rng``."""
    return 0.5 * rng.uniform(diameter_min, diameter_max, size=n)


def deposit(r0: np.ndarray, phi: float, rng: np.random.Generator):
    """Random non-overlapping deposition of discs of radii r0 (N,) at packing fraction ``phi``.

    Returns (positions (N, 2), half box side h): the cell is [-h, h]^2 with
    :math:`(2h)^2 = \\sum \\pi r^2 / \\phi`. Grains are then sorted along a serpentine of
    cells for memory locality (the permutation is applied to r0 by the caller via the returned
    order).

    Returns (positions (N, 2) in sorted order, h, order (N,) with positions = placed[order]).
    """
    n = r0.size
    h = 0.5 * math.sqrt(np.pi * np.sum(r0**2) / phi)
    cell = 2.0 * r0.max()
    cand = rng.uniform(-1.0, 1.0, size=(4 * n + 64, 2))
    while True:
        pos, placed, used = _rsa_place(cand, r0, h, cell)
        if placed == n:
            break
        if cand.shape[0] > max(1000 * n, 200_000):
            raise PackingError(f"random deposition of {n} grains at phi = {phi} failed "
                               f"after {cand.shape[0]} attempts")
        cand = np.concatenate([cand, rng.uniform(-1.0, 1.0, size=cand.shape)])
    # serpentine cell order for locality
    nc = max(int(2 * h / cell), 1)
    cx = np.minimum(((pos[:, 0] + h) / (2 * h) * nc).astype(np.int64), nc - 1)
    cy = np.minimum(((pos[:, 1] + h) / (2 * h) * nc).astype(np.int64), nc - 1)
    cy_s = np.where(cx % 2 == 0, cy, nc - 1 - cy)
    order = np.lexsort((pos[:, 1], cy_s, cx))
    return pos[order], h, order


def _newton_polish(x, r, h, p_target, rattler, ftol, ptol, k=1.0, max_iter=12, log=None):
    """Newton iterations on all positions and the radius scale ln s.

    Solves F(x, s) = 0 and P(x, s) = p_target on the current contact network with the bordered
    sparse system

    .. math:: \\begin{pmatrix} H & -b \\\\ g^T/2A & g_s/2A \\end{pmatrix}
              \\begin{pmatrix}\\Delta x \\\\ \\Delta \\ln s\\end{pmatrix}
              = \\begin{pmatrix} F \\\\ p - P \\end{pmatrix}

    with H the Hessian, b = dF/d ln s, g = d(2AP)/dx and g_s = d(2AP)/d ln s. Rattler degrees
    of freedom get a tiny diagonal regularisation (their Hessian rows may vanish). Stops when the
    blocked criterion is met or the residual stops falling. The radii r stay fixed: a change
    of the scale is applied as a rescaling of positions and cell. Returns (x, h), the best
    state seen, or None if the system could not be solved.
    """
    x = x.copy()
    n = x.shape[0]
    area = 4.0 * h * h
    reg = sp.diags(np.repeat(rattler.astype(float), 2) * 1e-6 * k)
    best = None
    stalled = 0
    for it in range(max_iter + 1):
        c = contact_list(x, r, h)
        f, P, fmean, fmax = net_forces(x, r, h, k)
        ratio = fmax / fmean
        if log is not None:
            log(f"newton {it}: P/p - 1 = {P / p_target - 1:.3e}, max|F|/<f> = {ratio:.3e}")
        if best is not None and ratio >= 0.5 * best[0] and ratio <= ftol:
            break
        # the first steps may open or close contacts of numerically zero overlap and raise
        # the residual by orders of magnitude before the active set settles; give up only
        # when five iterations in a row bring no new best state
        if best is not None and ratio >= best[0]:
            stalled += 1
            if stalled >= 5:
                break
        else:
            stalled = 0
        if best is None or ratio < best[0]:
            best = (ratio, x.copy(), h)
        if (ratio <= 0.1 * ftol and abs(P / p_target - 1) <= 0.1 * ptol) or it == max_iter:
            break
        H = _hessian_from_contacts(n, c, None, k) + reg
        pair = c.j >= 0
        R = np.where(pair, r[c.i] + r[np.maximum(c.j, 0)], r[c.i])
        b = np.zeros((n, 2))
        np.add.at(b, c.i, -k * R[:, None] * c.normal)
        np.add.at(b, c.j[pair], k * R[pair, None] * c.normal[pair])
        dl = k * (R - 2.0 * c.distance)
        g = np.zeros((n, 2))
        np.add.at(g, c.i, -dl[:, None] * c.normal)
        np.add.at(g, c.j[pair], dl[pair, None] * c.normal[pair])
        gs = np.sum(k * R * c.distance)
        bvec = b.reshape(-1)
        gvec = g.reshape(-1) / (2 * area)
        J = sp.bmat([[H, -bvec[:, None]], [gvec[None, :], np.array([[gs / (2 * area)]])]],
                    format="csc")
        rhs = np.concatenate([f.reshape(-1), [p_target - P]])
        with warnings.catch_warnings():
            # an exactly singular bordered system (a floppy cluster) is not an error: the
            # polish gives up and FIRE continues
            warnings.simplefilter("error", spla.MatrixRankWarning)
            try:
                delta = spla.spsolve(J, rhs)
            except (spla.MatrixRankWarning, RuntimeError):
                return None
        if not np.all(np.isfinite(delta)):
            return None
        # grow the radii by exp(d ln s) as rescaling lengths by exp(-d ln s): the radii stay
        # exactly the drawn ones and the state checked is the state written
        shrink = math.exp(-delta[-1])
        x = (x + delta[:-1].reshape(n, 2)) * shrink
        h = h * shrink
        area = 4.0 * h * h
    return best[1], best[2]


@dataclass
class PackResult:
    """A blocked packing and how it was made; ``packing`` is ready for ``write_packing``."""

    packing: Packing
    eigenvalues: np.ndarray


def pack(n_grains: int, diameter_min: float, diameter_max: float, pressure: float, seed: int,
         *, force_tolerance: float = 1e-9, pressure_tolerance: float = 1e-6,
         dt_max: float = 0.5, max_steps: int = 3_000_000, newton: bool = True,
         ladder: tuple = LADDER, polish_tolerance: float = POLISH_FORCE_TOL, progress=None, progress_seconds: float = 5.0,
         certify: bool = True) -> PackResult:
    """Make one blocked packing from ``seed``.

    Parameters
    ----------
    n_grains : number of discs N >= 2.
    diameter_min, diameter_max : diameters are uniform in [min, max] (lengths).
    pressure : target virial pressure P/k (dimensionless), 0 < p <= PRESSURE_MAX.
    seed : seed of the numpy Generator (PCG64) that draws diameters and the deposition.
    force_tolerance, pressure_tolerance : the blocked criterion (see module docstring).
    dt_max : largest FIRE time step, below DT_STABILITY_LIMIT (mass 1, k 1).
    max_steps : FIRE step budget over all rungs; exceeding it raises PackingError.
    newton : polish the final state with Newton iterations (default True).
    progress : callable taking one line of text, called every ``progress_seconds`` seconds.
    certify : compute the lowest Hessian eigenvalues of the non-rattler subsystem.

    Returns
    -------
    PackResult with the packing (arrays and attributes of the packing file) and eigenvalues.
    """
    t0 = time.perf_counter()
    if n_grains < 2:
        raise ValueError(f"n_grains = {n_grains}: a packing needs at least 2 grains")
    if not (0 < diameter_min <= diameter_max):
        raise ValueError(f"diameters [{diameter_min}, {diameter_max}]: need 0 < min <= max")
    if not (0 < pressure <= PRESSURE_MAX):
        raise ValueError(f"pressure = {pressure}: need 0 < pressure <= {PRESSURE_MAX}")
    if not (0 < dt_max < DT_STABILITY_LIMIT):
        raise ValueError(f"dt_max = {dt_max}: need 0 < dt_max < {DT_STABILITY_LIMIT:.4f}")
    floor = precision_floor(n_grains, pressure, diameter_min, diameter_max)
    if force_tolerance < floor:
        raise ValueError(f"force_tolerance = {force_tolerance} is below the float64 floor "
                         f"~{floor:.1e} for n_grains = {n_grains} at pressure = {pressure}")
    say = progress if progress is not None else (lambda line: None)
    rng = np.random.default_rng(seed)
    r0 = draw_radii(n_grains, diameter_min, diameter_max, rng)
    x, h, order = deposit(r0, PHI_START if n_grains >= 50 else PHI_START_FEW, rng)
    r0 = r0[order]
    k = 1.0
    skin = SKIN * diameter_min
    v = np.zeros_like(x)
    f = np.zeros_like(x)
    n = n_grains
    q_unit = math.sqrt(n) * 2.0 * np.mean(r0)
    st = np.array([0.0, 0.0, 1.0])  # q, q_dot, s_ref
    fire_state = np.array([0.1 * dt_max, FIRE_ALPHA0, 0.0, 0.0, 0.0, 0.0])
    nl = NeighbourList(x, r0, h, skin)
    xref = x.copy()
    rungs = [p for p in ladder if p > 3 * pressure] + [pressure]
    steps_total = 0
    newton_steps = 0
    protocol = ("FIRE2 pressure-controlled, ladder " + " -> ".join(f"{p:g}" for p in rungs)
                + (f", FIRE to {polish_tolerance:g} then Newton polish" if newton else ""))
    last = time.perf_counter()
    ratio = np.inf
    P = 0.0
    final_state = None
    for irung, p_rung in enumerate(rungs):
        final = irung == len(rungs) - 1
        ftol = (max(polish_tolerance, force_tolerance) if newton else force_tolerance) \
            if final else RUNG_FORCE_TOL
        ptol = (max(1e-3, pressure_tolerance) if newton else pressure_tolerance) \
            if final else RUNG_PRESSURE_TOL
        stage = f"p={p_rung:g}"
        attempts = 0
        while True:
            chunk = 2000
            while True:
                budget = max_steps - steps_total
                if budget <= 0:
                    raise PackingError(
                        f"no convergence within max_steps = {max_steps} FIRE steps (seed "
                        f"{seed}, stage {stage}: P = {P:.4e}, max|F|/<f> = {ratio:.3e}, "
                        f"target {ftol:g})")
                status, steps, P, ratio = _fire(
                    x, v, r0, st, h, k, p_rung, ftol, ptol, dt_max, min(chunk, budget), skin,
                    nl.i, nl.j, nl.m, nl.wall, xref, f, fire_state)
                steps_total += steps
                if status == _OVERFLOW:
                    s = math.exp(st[0] / q_unit)
                    nl = NeighbourList(x, s * r0, h, skin, capacity=2 * nl.i.size)
                    xref[:] = x
                    st[2] = s
                    continue
                if status == _NAN:
                    raise PackingError(f"NaN in the FIRE state (seed {seed}, stage {stage}, "
                                       f"step {steps_total})")
                if status == _ESCAPED:
                    bad = np.flatnonzero(~(np.abs(x) < h + 1.0).all(axis=1))
                    raise PackingError(f"grain {int(bad[0])} left the cell (seed {seed}, stage "
                                       f"{stage}, step {steps_total}, position {x[bad[0]]})")
                now = time.perf_counter()
                if now - last >= progress_seconds:
                    say(f"stage {stage} step {steps_total} P = {P:.6e} "
                        f"max|F|/<f> = {ratio:.3e} dt = {fire_state[0]:.3f}")
                    last = now
                if status == _CONVERGED:
                    break
                chunk = min(2 * chunk, 50000)
            if not (final and newton):
                break
            # Newton polish on the fixed contact network at the target, in final units (radii
            # exactly r0: lengths rescaled by 1/s)
            s = math.exp(st[0] / q_unit)
            xs, hs = x / s, h / s
            c = contact_list(xs, r0, hs)
            thr = CONTACT_THRESHOLD * c.overlap.mean() if c.overlap.size else 0.0
            ratt, _ = find_rattlers(n, c, thr)
            out = _newton_polish(xs, r0, hs, pressure, ratt, force_tolerance,
                                 pressure_tolerance, k, log=say)
            newton_steps += 1
            ok = False
            if out is not None:
                xn, hn = out
                fn, Pn, fmn, fmaxn = net_forces(xn, r0, hn, k)
                say(f"after Newton: P = {Pn:.9e}, max|F|/<f> = {fmaxn / fmn:.3e}")
                if (fmaxn / fmn <= force_tolerance
                        and abs(Pn / pressure - 1) <= pressure_tolerance
                        and np.all(np.abs(xn) < hn)):
                    final_state = (xn, hn)
                    ok = True
            if ok:
                break
            attempts += 1
            # the contact network changed or the polish failed: tighten FIRE and retry
            ftol = max(ftol * 0.1, force_tolerance)
            ptol = max(ptol * 0.1, pressure_tolerance)
            say(f"Newton polish did not reach the criterion; FIRE continues to "
                f"max|F|/<f> <= {ftol:g}")
            if ftol <= force_tolerance and ptol <= pressure_tolerance and attempts > 3:
                newton = False
                ftol, ptol = force_tolerance, pressure_tolerance
    if final_state is not None:
        x, h = final_state
    else:
        # rescale lengths so that radii are exactly r0 (P/k is scale invariant in 2-D); the
        # rounding of the rescaling can lift the residual above the tolerance at the float64
        # floor, which one more Newton polish in final units removes
        s = math.exp(st[0] / q_unit)
        x = x / s
        h = h / s
        fn, Pn, fmn, fmaxn = net_forces(x, r0, h, k)
        if fmaxn / fmn > force_tolerance or abs(Pn / pressure - 1) > pressure_tolerance:
            c = contact_list(x, r0, h)
            ratt, _ = find_rattlers(n, c, CONTACT_THRESHOLD * c.overlap.mean())
            out = _newton_polish(x, r0, h, pressure, ratt, force_tolerance,
                                 pressure_tolerance, k, log=say)
            newton_steps += 1
            if out is not None:
                x, h = out
    return _finish(x, r0, h, seed, pressure, force_tolerance, pressure_tolerance,
                   steps_total, newton_steps, time.perf_counter() - t0, protocol,
                   diameter_min, diameter_max, dt_max, certify, say)


def _finish(x, r0, h, seed, pressure, ftol, ptol, steps, newton_steps, seconds, protocol,
            dmin, dmax, dt_max, certify, say):
    n = x.shape[0]
    fres, P, fmean, fmax = net_forces(x, r0, h)
    ratio = fmax / fmean if fmean > 0 else np.inf
    if not (ratio <= ftol and abs(P / pressure - 1) <= ptol):
        raise PackingError(f"seed {seed}: final state not blocked after rescaling "
                           f"(P = {P:.6e}, max|F|/<f> = {ratio:.3e})")
    c = contact_list(x, r0, h)
    thr = CONTACT_THRESHOLD * c.overlap.mean()
    rattler, z = find_rattlers(n, c, thr)
    eig = np.array([])
    t_cert = time.perf_counter()
    if certify and (~rattler).sum() >= 2:
        H = _hessian_from_contacts(n, c, ~rattler)
        eig = lowest_eigenvalues(H, 6)
    t_cert = time.perf_counter() - t_cert
    angle = np.arctan2(c.normal[:, 1], c.normal[:, 0])
    phi = float(np.pi * np.sum(r0**2) / (4 * h * h))
    attrs = dict(seed=int(seed), n_grains=int(n), pressure_target=float(pressure),
                 pressure=float(P), packing_fraction=phi, max_force_ratio=float(ratio),
                 force_tolerance=float(ftol), pressure_tolerance=float(ptol),
                 fire_steps=int(steps), newton_steps=int(newton_steps),
                 wall_seconds=float(seconds), spring_constant=1.0, grain_mass=1.0,
                 protocol=protocol, diameter_min=float(dmin), diameter_max=float(dmax),
                 contact_threshold=float(thr), mean_contact_force=float(fmean),
                 n_rattlers=int(rattler.sum()), dt_max=float(dt_max),
                 lowest_eigenvalue=float(eig[0]) if eig.size else float("nan"),
                 certificate_seconds=float(t_cert),
                 package_version=__version__)
    walls = np.array([-h, h, -h, h])
    packing = Packing(positions=x, radii=r0.copy(), walls=walls, residual_force=fres,
                      z=z, rattler=rattler, contact_i=c.i, contact_j=c.j,
                      contact_overlap=c.overlap, contact_force=c.overlap * 1.0,
                      contact_angle=angle, attrs=attrs)
    say(f"blocked: N = {n}, P = {P:.9e}, phi = {phi:.5f}, max|F|/<f> = {ratio:.3e}, "
        f"FIRE steps = {steps}, Newton rounds = {newton_steps}, rattlers = {rattler.sum()}, "
        f"lowest eigenvalue = {attrs['lowest_eigenvalue']:.3e}, {seconds:.1f} s to blocked, "
        f"{t_cert:.1f} s certificate")
    return PackResult(packing=packing, eigenvalues=eig)
