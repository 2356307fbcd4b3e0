r"""An orthonormal basis of the null space of the equilibrium matrix, from one sparse LU.

With the reduced matrix :math:`A'` (r x M, r = 2N + 2, full row rank when the network has no
floppy modes) and k = M - r random sparse rows :math:`R^\top` (each with :data:`ROW_NNZ`
Gaussian entries), the square completion

.. math::  T = \begin{pmatrix} A' \\ R^\top \end{pmatrix}, \qquad
           T X = \begin{pmatrix} 0 \\ I_k \end{pmatrix}

gives k columns X with :math:`A' X = 0` and :math:`R^\top X = I_k` (so rank k): one
``scipy.sparse.linalg.splu`` of T and k sparse solves. T is singular exactly when
:math:`A'` has dependent rows (a floppy mode: a motion no contact resists) or R is degenerate
(probability 0). X is orthonormalised by a thin QR (M k^2 work; the k x k factor is checked for
rank). A sparse completion can miss a null direction (a mode carried by contacts that no
random row touches) and leave T singular although :math:`A'` has full rank: measured on a
4,000-grain packing at p = 1e-2 (k = 1,040), 1 draw in 16 of the rows failed. So a failed
completion is drawn again, up to :data:`COMPLETIONS` times, before the network is refused as
floppy; the first draw is the one used whenever it succeeds (so bases already made are
unchanged). Shapes: (M, k).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .network import Network, NetworkError

#: Non-zeros of each random completion row.
ROW_NNZ = 4
#: Largest max|A' B| / max|A'| accepted as "the basis spans the null space".
NULL_TOLERANCE = 1e-9
#: Smallest |diag R| / max |diag R| of the QR factor accepted as rank k.
RANK_TOLERANCE = 1e-10
#: Random completions drawn before a network is refused as floppy (module docstring).
COMPLETIONS = 4


def completion_rows(k: int, m: int, rng: np.random.Generator, nnz: int = ROW_NNZ):
    """(k, m) sparse CSR: random rows with ``nnz`` standard normal entries at distinct columns."""
    cols = (
        np.concatenate([rng.choice(m, size=min(nnz, m), replace=False) for _ in range(k)])
        if k
        else np.zeros(0, np.int64)
    )
    rows = np.repeat(np.arange(k), min(nnz, m))
    return sp.csr_matrix((rng.standard_normal(rows.size), (rows, cols)), shape=(k, m))


def null_space(net: Network, rng: np.random.Generator) -> np.ndarray:
    """Orthonormal (M, k) basis B of the null space of the reduced equilibrium matrix,
    :math:`A' B = 0` to round-off. Refuses (:class:`NetworkError`) a network with floppy modes:
    fewer contacts than rows, or :data:`COMPLETIONS` random completions in a row that are
    singular or give a basis that is not null or of rank < k."""
    A, _ = net.reduced()
    r, m = A.shape
    k = m - r
    if k < 0:
        raise NetworkError(
            f"{net.source}: floppy modes: {m} network contacts for {r} "
            f"independent balance rows (2N + 2, N = {net.n_grains}): at least "
            f"{-k} motions no contact resists"
        )
    if k == 0:
        return np.zeros((m, 0))
    reasons = []
    for _ in range(COMPLETIONS):
        Q, why = _completed_basis(A, k, rng)
        if Q is not None:
            return Q
        reasons.append(why)
    raise NetworkError(
        f"{net.source}: floppy modes: {COMPLETIONS} random completions of the equilibrium "
        f"matrix failed ({'; '.join(reasons)})"
    )


def _completed_basis(A, k: int, rng: np.random.Generator):
    """(Q (M, k) or None, why): the basis from one random completion (module docstring), or
    None with the reason it failed (singular, not null, rank deficient)."""
    r, m = A.shape
    T = sp.vstack([A, completion_rows(k, m, rng)]).tocsc()
    try:
        lu = spla.splu(T, permc_spec="COLAMD")
    except RuntimeError as exc:
        return None, f"singular: {exc}"
    rhs = np.zeros((m, k))
    rhs[r + np.arange(k), np.arange(k)] = 1.0
    X = lu.solve(rhs)
    Q, R = sla.qr(X, mode="economic", overwrite_a=True, check_finite=False)
    d = np.abs(np.diag(R))
    bad = np.max(np.abs(A @ Q)) / abs(A).max() if np.all(np.isfinite(Q)) else np.inf
    if not (d.min() > RANK_TOLERANCE * d.max() and bad <= NULL_TOLERANCE):
        return None, f"max|A B| = {bad:.3g}, rank ratio {d.min() / d.max():.3g}"
    return Q, ""
