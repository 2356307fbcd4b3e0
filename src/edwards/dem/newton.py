r"""Newton polish of a nearly blocked state on its fixed contact network, in any cell and barostat.

Unknowns: all positions x and the k cell unknowns u of the loading
(:meth:`~.cell.Barostat.strain_basis` B, 2 x k): the walls move alone, by the log-strains
:math:`(\varepsilon_x, \varepsilon_y) = B u` (one unknown, :math:`B = (1, 1)^T`, on a frozen
aspect; two, :math:`B = I`, when the aspect is free); the radii stay the drawn ones.
Equations: F(x, h) = 0 and the loading's stress rows :math:`B^T (S - tA) = 0`, with
:math:`S_{aa} = A\sigma_{aa}` the virial sums of :mod:`.forces`, :math:`t` the target normal
stresses and :math:`A = 4 h_x h_y` (on a frozen aspect the one row is :math:`2A(P - p) = 0`).
Each iteration solves the bordered sparse system

.. math:: \begin{pmatrix} H & -b\,D B \\ B^T g / A_0 & B^T (\partial_h S - t\,\partial_h A^T)
          D B / A_0 \end{pmatrix}
          \begin{pmatrix}\Delta x \\ \Delta u\end{pmatrix}
          = \begin{pmatrix} F \\ B^T (tA - S) / A_0 \end{pmatrix}

with H the Hessian, :math:`b = \partial F/\partial h` (2N x 2), :math:`g = \partial S /
\partial x` (2 x 2N), :math:`D = \mathrm{diag}(h_x, h_y)` and :math:`A_0` the starting area
(row scale), and applies :math:`h_a \leftarrow h_a e^{(B\Delta u)_a}`, so that a frozen aspect
stays exactly what it was (a square stays a square).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..formats.packing import WALL_IDS
from .cell import Cell, Barostat
from .forces import Contacts, contact_list, hessian_from_contacts, net_forces


def _stress_gradients(n: int, c: Contacts, k: float):
    """(g_xx (N, 2), g_yy (N, 2), dS_xx/dh_x, dS_yy/dh_y, b_x (N, 2), b_y (N, 2)) of contacts
    ``c``: g_aa = dS_aa/dx, b_a = dF/dh_a (S_xx does not depend on h_y, nor S_yy on h_x)."""
    pair = c.j >= 0
    i, j = c.i[pair], c.j[pair]
    u = -c.normal[pair]  # unit vector from j towards i
    d = c.distance[pair]
    fp = k * c.overlap[pair]
    ux, uy = u[:, 0], u[:, 1]
    dxx = np.stack([-k * d * ux**3 + fp * (2 * ux - ux**3), -(k * d + fp) * ux**2 * uy], 1)
    dyy = np.stack([-(k * d + fp) * uy**2 * ux, -k * d * uy**3 + fp * (2 * uy - uy**3)], 1)
    gxx, gyy = np.zeros((n, 2)), np.zeros((n, 2))
    for g, dd in ((gxx, dxx), (gyy, dyy)):
        np.add.at(g, i, dd)
        np.add.at(g, j, -dd)
    bx, by = np.zeros((n, 2)), np.zeros((n, 2))
    dh = [0.0, 0.0]
    for axis, (lo, hi), g, b in (
        (0, ("x_min", "x_max"), gxx, bx),
        (1, ("y_min", "y_max"), gyy, by),
    ):
        for wall, sign in ((WALL_IDS[lo], 1.0), (WALL_IDS[hi], -1.0)):
            w = c.j == wall
            slope = k * (c.overlap[w] - c.distance[w])  # d(f gap)/d gap
            np.add.at(g[:, axis], c.i[w], sign * slope)
            np.add.at(b[:, axis], c.i[w], -sign * k)
            dh[axis] += slope.sum()
    return gxx, gyy, dh[0], dh[1], bx, by


def bordered_system(
    x: np.ndarray,
    cell: Cell,
    barostat: Barostat,
    c: Contacts,
    area0: float,
    k: float,
    reg: sp.spmatrix,
) -> sp.csc_matrix:
    """The (2N + k) x (2N + k) matrix of the module docstring from contacts ``c``.

    x : (N, 2) centres in ``cell``; area0 : the row scale of the stress rows; reg : (2N, 2N)
    regularisation added to H.
    """
    n = x.shape[0]
    B = barostat.strain_basis()
    DB = np.array([[cell.hx], [cell.hy]]) * B
    H = hessian_from_contacts(n, c, None, k) + reg
    gxx, gyy, sxx_hx, syy_hy, bx, by = _stress_gradients(n, c, k)
    border = np.stack([bx.reshape(-1), by.reshape(-1)], 1) @ DB
    rows = B.T @ np.stack([gxx.reshape(-1), gyy.reshape(-1)], 0) / area0
    t = np.array([barostat.txx, barostat.tyy])
    ds_dh = np.diag([sxx_hx, syy_hy]) - np.outer(t, [4.0 * cell.hy, 4.0 * cell.hx])
    corner = B.T @ ds_dh @ DB / area0
    return sp.bmat([[H, sp.csr_matrix(-border)], [sp.csr_matrix(rows), corner]], format="csc")


def _solve(J: sp.csc_matrix, rhs: np.ndarray) -> np.ndarray | None:
    """Sparse direct solve; None if J is exactly singular (a floppy cluster) or the step is
    not finite."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", spla.MatrixRankWarning)
        try:
            delta = spla.spsolve(J, rhs)
        except (spla.MatrixRankWarning, RuntimeError):
            return None
    return delta if np.all(np.isfinite(delta)) else None


def newton_polish(
    x: np.ndarray,
    r: np.ndarray,
    cell: Cell,
    barostat: Barostat,
    rattler: np.ndarray,
    ftol: float,
    ptol: float,
    k: float = 1.0,
    max_iter: int = 12,
    log=None,
) -> tuple[np.ndarray, Cell] | None:
    """Newton iterations on all positions and the loading's cell unknowns (module docstring).

    x : (N, 2) centres, r : (N,) radii, ``cell`` the walls; rattler : (N,) bool, whose degrees
    of freedom get a tiny diagonal regularisation (their Hessian rows may vanish); ftol, ptol :
    the blocked criterion (ptol on :meth:`.Barostat.stress_error`). Stops when the criterion is
    met or the residual stops falling. Returns (x, cell), the best state seen, or None if the
    system could not be solved.
    """
    x = x.copy()
    n = x.shape[0]
    B = barostat.strain_basis()
    reg = sp.diags(np.repeat(rattler.astype(float), 2) * 1e-6 * k)
    area0 = cell.area
    t = np.array([barostat.txx, barostat.tyy])
    best = None
    stalled = 0
    history = []
    for it in range(max_iter + 1):
        c = contact_list(x, r, cell)
        bal = net_forces(x, r, cell, k)
        ratio = bal.force_ratio
        err = barostat.stress_error(bal.stress_xx, bal.stress_yy)
        if log is not None:
            log(f"newton {it}: stress error = {err:.3e}, max|F|/<f> = {ratio:.3e}")
        # the first steps may open or close contacts of numerically zero overlap and raise
        # the residual by orders of magnitude before the active set settles; give up only
        # when five iterations in a row bring no new best state. Once the criterion is met
        # and the residual no longer halves, the iteration stops: the state returned is the
        # best one that met it before, or this one if none had (it was once dropped there).
        # Far above the tolerance, a residual that fell less than tenfold in three iterations
        # is a contact opening and closing from step to step (linear, not quadratic,
        # convergence): FIRE gets through that faster.
        prev = best[0] if best is not None else np.inf
        if ratio <= ftol and ratio >= 0.5 * prev:
            if prev > ftol:
                best = (ratio, x.copy(), cell)
            break
        if ratio < prev:
            best = (ratio, x.copy(), cell)
            stalled = 0
        else:
            stalled += 1
        history.append(ratio)
        slow = it >= 4 and ratio > 100 * ftol and ratio > 0.1 * history[-4]
        if stalled >= 5 or slow:
            break
        if (ratio <= 0.1 * ftol and err <= 0.1 * ptol) or it == max_iter:
            break
        J = bordered_system(x, cell, barostat, c, area0, k, reg)
        s = np.array([bal.stress_xx, bal.stress_yy]) * cell.area
        rhs = np.concatenate([bal.forces.reshape(-1), B.T @ (t * cell.area - s) / area0])
        delta = _solve(J, rhs)
        if delta is None:
            return None
        x = x + delta[: 2 * n].reshape(n, 2)
        eps = B @ delta[2 * n :]
        cell = Cell(cell.hx * math.exp(eps[0]), cell.hy * math.exp(eps[1]))
    return best[1], best[2]
