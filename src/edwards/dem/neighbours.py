"""Cell-list construction of the flat half Verlet list (pairs i < j) and the wall candidates.

Arrays: x (N, 2) centres, r (N,) radii (lengths); the cell's walls at +-hx, +-hy
(:class:`~.cell.Cell`). The grid of the cell list is nx x ny rectangles no smaller than the
largest cutoff (a square grid in a square cell).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from .cell import Cell


@nb.njit(cache=True)
def _neighbour_list(x, r, hx, hy, cutoff_extra, pi, pj, wall):
    """Flat half Verlet list of pairs i < j with |x_i - x_j| < r_i + r_j + cutoff_extra.

    pi, pj (capacity,) int32 receive the pairs (sorted by i); wall (N + 1,) int32 receives the
    grains within r_i + cutoff_extra of a wall at +-hx or +-hy, its last entry the count.
    Returns the number of pairs, or -1 if ``pi`` is too small.
    """
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, r[i])
    cut = 2.0 * rmax + cutoff_extra
    nx = max(int(2.0 * hx / cut), 1)
    ny = max(int(2.0 * hy / cut), 1)
    cidx, count, order = _cell_order(x, hx, hy, 2.0 * hx / nx, 2.0 * hy / ny, nx, ny)
    m = 0
    cap = pi.shape[0]
    for i in range(n):
        c = cidx[i]
        cx = c // ny
        cy = c - cx * ny
        for ix in range(max(cx - 1, 0), min(cx + 2, nx)):
            for iy in range(max(cy - 1, 0), min(cy + 2, ny)):
                cc = ix * ny + iy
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
    _wall_candidates(x, r, hx, hy, cutoff_extra, wall)
    return m


@nb.njit(cache=True, inline="always")
def _wall_candidates(x, r, hx, hy, extra, wall):
    """The grains within r_i + extra of a wall at +-hx or +-hy into wall (N + 1,), in index
    order, the count in its last entry."""
    n = x.shape[0]
    nw = 0
    for i in range(n):
        reach = r[i] + extra
        if (
            x[i, 0] + hx < reach
            or hx - x[i, 0] < reach
            or x[i, 1] + hy < reach
            or hy - x[i, 1] < reach
        ):
            wall[nw] = i
            nw += 1
    wall[n] = nw


@nb.njit(cache=True)
def _cell_order(x, hx, hy, wx, wy, nx, ny):
    """Counting sort of grains into an nx x ny grid of wx x wy rectangles.

    Returns (grid cell index (N,), cell start offsets (nx ny + 1,), grains in cell order (N,)).
    """
    n = x.shape[0]
    ncell = nx * ny
    count = np.zeros(ncell + 1, np.int64)
    cidx = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(int((x[i, 0] + hx) / wx), 0), nx - 1)
        cy = min(max(int((x[i, 1] + hy) / wy), 0), ny - 1)
        cidx[i] = cx * ny + cy
        count[cidx[i] + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    order = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cidx[i]]] = i
        fill[cidx[i]] += 1
    return cidx, count, order


class NeighbourList(NamedTuple):
    """Flat half Verlet list: pairs ``i[:m[0]] < j[:m[0]]`` and the wall candidates ``wall``.

    i, j : (capacity,) int32 pairs; m : (1,) int64 their number; wall : (N + 1,) int32 the
    grains within r + extra of a wall, its last entry their count; x_ref : (N, 2) the positions
    at the last build (the FIRE kernel rebuilds the list in place when the skin is used up).
    The numba kernels take it as one argument. Build with :meth:`build`.
    """

    i: np.ndarray
    j: np.ndarray
    m: np.ndarray
    wall: np.ndarray
    x_ref: np.ndarray

    @classmethod
    def build(
        cls, x: np.ndarray, r: np.ndarray, cell: Cell, extra: float, capacity: int | None = None
    ) -> "NeighbourList":
        """The list of centres x (N, 2) with radii r (N,) in ``cell``, cutoffs r_i + r_j +
        ``extra`` (the Verlet skin, a length); ``capacity`` pairs to start with (doubled
        until they fit; default 6 N + 16)."""
        n = x.shape[0]
        cap = capacity if capacity is not None else 6 * n + 16
        wall = np.zeros(n + 1, np.int32)
        while True:
            i = np.empty(cap, np.int32)
            j = np.empty(cap, np.int32)
            m = _neighbour_list(x, r, cell.hx, cell.hy, extra, i, j, wall)
            if m >= 0:
                return cls(i, j, np.array([m], np.int64), wall, x.copy())
            cap *= 2

    @property
    def pairs(self) -> int:
        return int(self.m[0])
