"""Seeded diameters and the random non-overlapping deposition of the start configuration."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .cell import Cell
from .errors import PackingError


@nb.njit(cache=True)
def _rsa_place(cand, r0, hx, hy, cell):
    """Random sequential addition of discs (in the given order) at candidate points.

    cand : (K, 2) candidate centres uniform in [-1, 1]^2 (mapped into the admissible rectangle
    [-hx + r, hx - r] x [-hy + r, hy - r] of each disc); cell : side of the square cells of
    the overlap search. Returns (positions (N, 2), number placed, candidates used).
    """
    n = r0.shape[0]
    nx = int(2.0 * hx / cell) + 1
    ny = int(2.0 * hy / cell) + 1
    head = -np.ones(nx * ny, np.int64)
    nxt = -np.ones(n, np.int64)
    pos = np.zeros((n, 2))
    k = 0
    placed = 0
    while placed < n and k < cand.shape[0]:
        ri = r0[placed]
        px = cand[k, 0] * (hx - ri)
        py = cand[k, 1] * (hy - ri)
        k += 1
        cx = min(int((px + hx) / cell), nx - 1)
        cy = min(int((py + hy) / cell), ny - 1)
        if _fits(px, py, ri, cx, cy, nx, ny, head, nxt, pos, r0):
            pos[placed, 0] = px
            pos[placed, 1] = py
            c = cx * ny + cy
            nxt[placed] = head[c]
            head[c] = placed
            placed += 1
    return pos, placed, k


@nb.njit(cache=True)
def _fits(px, py, ri, cx, cy, nx, ny, head, nxt, pos, r0):
    """True if a disc of radius ri at (px, py) overlaps none of the discs placed so far."""
    for ix in range(max(cx - 1, 0), min(cx + 2, nx)):
        for iy in range(max(cy - 1, 0), min(cy + 2, ny)):
            j = head[ix * ny + iy]
            while j >= 0:
                dx = px - pos[j, 0]
                dy = py - pos[j, 1]
                rr = ri + r0[j]
                if dx * dx + dy * dy < rr * rr:
                    return False
                j = nxt[j]
    return True


def draw_radii(
    n: int, diameter_min: float, diameter_max: float, rng: np.random.Generator
) -> np.ndarray:
    """Radii (n,) of diameters uniform in [diameter_min, diameter_max], from ``rng``."""
    return 0.5 * rng.uniform(diameter_min, diameter_max, size=n)


def deposit(r0: np.ndarray, phi: float, rng: np.random.Generator, aspect: float = 1.0):
    """Random non-overlapping deposition of discs of radii r0 (N,) at packing fraction ``phi``.

    The cell is [-hx, hx] x [-hy, hy] with hx / hy = ``aspect`` and area
    :math:`4 h_x h_y = \\sum \\pi r^2 / \\phi` (a square, exactly, at aspect 1); discs are placed
    by random sequential addition with candidates drawn from ``rng``, then sorted along a
    serpentine of cells for memory locality (the caller applies the permutation to r0).

    Returns (positions (N, 2) in sorted order, the :class:`~.cell.Cell`, order (N,) with
    positions = placed[order]).
    """
    n = r0.size
    area = np.pi * np.sum(r0**2) / phi
    cell = Cell(0.5 * math.sqrt(area * aspect), 0.5 * math.sqrt(area / aspect))
    grid = 2.0 * r0.max()
    cand = rng.uniform(-1.0, 1.0, size=(4 * n + 64, 2))
    while True:
        pos, placed, used = _rsa_place(cand, r0, cell.hx, cell.hy, grid)
        if placed == n:
            break
        if cand.shape[0] > max(1000 * n, 200_000):
            raise PackingError(
                f"random deposition of {n} grains at phi = {phi} failed "
                f"after {cand.shape[0]} attempts"
            )
        cand = np.concatenate([cand, rng.uniform(-1.0, 1.0, size=cand.shape)])
    nx = max(int(2 * cell.hx / grid), 1)
    ny = max(int(2 * cell.hy / grid), 1)
    cx = np.minimum(((pos[:, 0] + cell.hx) / (2 * cell.hx) * nx).astype(np.int64), nx - 1)
    cy = np.minimum(((pos[:, 1] + cell.hy) / (2 * cell.hy) * ny).astype(np.int64), ny - 1)
    cy_s = np.where(cx % 2 == 0, cy, ny - 1 - cy)
    order = np.lexsort((pos[:, 1], cy_s, cx))
    return pos[order], cell, order
