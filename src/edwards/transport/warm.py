r"""A warm start of the fixed point: the converged log density of one solve as the start of
another solve of the same equations with a different numerical choice (the refinement check's
variants, :mod:`.refinement`).

The fixed point does not depend on the start, only the number of iterations to reach it does.
A :class:`WarmStart` holds the log density a solve fed back last (``logp`` (n_phi, n_f), at
the bin centres of ``f_edges`` (n_f + 1,), f in units of <f>, and the tail slopes (n_phi,)
beyond the last centre, :func:`.density.smooth_log_density`). :func:`on_grid` evaluates it on
another force grid with the interpolation the kernels use (:func:`.kernels._interp_logp`):
linear between centres, the log-singular start or flat below them, the tail slope beyond the
last.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .kernels import _interp_logp


class WarmStart(NamedTuple):
    """The log density of a converged solve: ``f_edges`` (n_f + 1,) in units of <f>,
    ``logp`` (n_phi, n_f) at the bin centres, ``slope`` (n_phi,) in 1/<f>; for the separable
    closure also ``cells``: its per-(t, s)-cell log load factor (n_cells,) that made the last
    weights (every population's cells in turn for a mixture; NaN in a cell without weight;
    :class:`.acceleration.CellAnderson`), else None."""

    f_edges: np.ndarray
    logp: np.ndarray
    slope: np.ndarray
    cells: np.ndarray | None = None


def cells_for(warm: WarmStart | None, n_cells: int) -> np.ndarray | None:
    """The warm start's separable cell values if there are ``n_cells`` of them, else None."""
    if warm is None or warm.cells is None or warm.cells.shape != (int(n_cells),):
        return None
    return warm.cells


def of(f_edges, logp, slope, cells=None) -> WarmStart:
    """A :class:`WarmStart` of copies of the arrays, checked for consistent shapes."""
    f_edges = np.array(f_edges, dtype=np.float64)
    logp = np.array(logp, dtype=np.float64)
    slope = np.array(slope, dtype=np.float64)
    if logp.ndim != 2 or f_edges.shape != (logp.shape[1] + 1,) or slope.shape != logp.shape[:1]:
        raise ValueError(
            f"warm start: logp {logp.shape}, f_edges {f_edges.shape} and slope "
            f"{slope.shape} do not agree (need (n_phi, n_f), (n_f + 1,), (n_phi,))"
        )
    if not (np.all(np.isfinite(logp)) and np.all(np.isfinite(slope))):
        raise ValueError("warm start: logp and slope must be finite")
    if cells is not None:
        cells = np.array(cells, dtype=np.float64).ravel()
    return WarmStart(f_edges, logp, slope, cells)


def of_result(f_edges, logp, slope, cells=None) -> WarmStart | None:
    """:func:`of` for a solve's last log density (and separable cell values), or None where
    the density is not finite (a solve that failed gives no warm start; the check then starts
    its variants cold)."""
    if not (np.all(np.isfinite(logp)) and np.all(np.isfinite(slope))):
        return None
    return of(f_edges, logp, slope, cells)


def on_grid(warm: WarmStart, f_edges, n_phi: int) -> tuple[np.ndarray, np.ndarray]:
    """``(logp (n_phi, n_f), slope (n_phi,))`` of ``warm`` on the force bins ``f_edges``
    (n_f + 1,): the same function of f as the kernels read from ``warm``, sampled at the new
    centres; the tail slopes carried over. Unchanged arrays (copies) when the grids agree.
    ValueError if the angle columns differ (``n_phi``)."""
    if warm.logp.shape[0] != int(n_phi):
        raise ValueError(
            f"warm start has {warm.logp.shape[0]} angle columns, the solve "
            f"{int(n_phi)}: re-binning is over the force bins only"
        )
    f_edges = np.asarray(f_edges, dtype=np.float64)
    if f_edges.shape == warm.f_edges.shape and np.array_equal(f_edges, warm.f_edges):
        return warm.logp.copy(), warm.slope.copy()
    df_old = float(warm.f_edges[1] - warm.f_edges[0])
    c_new = 0.5 * (f_edges[1:] + f_edges[:-1])
    logp = np.empty((warm.logp.shape[0], c_new.size))
    for p in range(logp.shape[0]):
        logp[p] = _read_column(c_new, p, warm.logp, warm.slope, df_old)
    return logp, warm.slope.copy()


@njit(cache=True)
def _read_column(f, p, logp, slope, df):
    """ln P of column ``p`` of ``logp`` at the forces ``f`` (n,), as the kernels read it."""
    out = np.empty(f.size)
    for i in range(f.size):
        out[i] = _interp_logp(f[i], p, logp, slope, df)
    return out
