r"""Certificate of mechanical stability: the lowest eigenvalues of the Hessian restricted to
the non-rattlers (all positive for a stable packing; units of k).

Method (:func:`lowest_eigenvalues`): one sparse LU factorisation of :math:`H - \sigma I` with
diagonal pivoting (SuperLU in symmetric mode, COLAMD order applied to rows and columns), with
:math:`\sigma = -10^{-9}\,\overline{|H_{ii}|}` just below zero. The pivots are those of an
:math:`LDL^T` factorisation, so by Sylvester's law of inertia the number of negative pivots is
the number of eigenvalues below :math:`\sigma`. If there is none, the eigenvalues nearest
:math:`\sigma` are the lowest ones, and shift-invert Lanczos (ARPACK, mode 3) with the same
factorisation finds them in a few dozen iterations, because :math:`1/(\lambda - \sigma)`
separates them well (relative accuracy ``tol`` = 1e-10 of each eigenvalue). Otherwise (or if
the factorisation fails) the general method runs: shift-invert about
:math:`-10^{-3}\,\overline{|H_{ii}|}`, which finds negative eigenvalues too but needs hundreds
of iterations for a near-jamming packing, whose lowest eigenvalues are ~1e-5 of the diagonal.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .forces import Contacts, hessian_from_contacts

#: Shift of the fast path and of the general method, in units of the mean |diagonal|.
NEAR_SHIFT = -1e-9
FAR_SHIFT = -1e-3
#: Relative accuracy of the eigenvalues on the fast path (ARPACK's ``tol``).
EIGEN_TOL = 1e-10


def lowest_eigenvalues(H: sp.spmatrix, k: int = 6) -> np.ndarray:
    """The ``k`` smallest eigenvalues (ascending) of the symmetric sparse matrix ``H``.

    H : (D, D) sparse symmetric. The Lanczos start vector is fixed, so the same matrix gives
    the same numbers bit for bit. See the module docstring for the method.
    """
    k = min(k, H.shape[0] - 2)
    if k < 1 or H.shape[0] < 8:
        return np.linalg.eigvalsh(H.toarray())[: max(k, 1)]
    H = H.tocsc()
    scale = abs(H.diagonal()).mean()
    v0 = np.random.default_rng(0).standard_normal(H.shape[0])  # ARPACK's start, fixed
    shift = NEAR_SHIFT * scale
    lu = _ldl_pivoted_lu(H, shift)
    if lu is not None and not np.any(lu.U.diagonal() < 0):
        op = spla.LinearOperator(H.shape, matvec=lu.solve, dtype=float)
        vals = spla.eigsh(
            H,
            k=k,
            sigma=shift,
            which="LM",
            v0=v0,
            OPinv=op,
            tol=EIGEN_TOL,
            return_eigenvectors=False,
        )
        return np.sort(vals)
    vals = spla.eigsh(H, k=k, sigma=FAR_SHIFT * scale, which="LM", v0=v0, return_eigenvectors=False)
    return np.sort(vals)


def _ldl_pivoted_lu(H: sp.csc_matrix, shift: float):
    """SuperLU factorisation of H - shift I with diagonal pivots (None if singular)."""
    A = (H - shift * sp.identity(H.shape[0], format="csc")).tocsc()
    with warnings.catch_warnings():
        warnings.simplefilter("error", spla.MatrixRankWarning)
        try:
            return spla.splu(
                A, permc_spec="COLAMD", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True)
            )
        except (RuntimeError, spla.MatrixRankWarning):
            return None


def stability_eigenvalues(n: int, c: Contacts, rattler: np.ndarray, k: int = 6) -> np.ndarray:
    """The ``k`` lowest eigenvalues (ascending) of the Hessian of the non-rattlers.

    n : number of grains; c : the packing's contacts; rattler : (N,) bool. Empty if fewer than
    2 grains are non-rattlers.
    """
    if (~rattler).sum() < 2:
        return np.array([])
    return lowest_eigenvalues(hessian_from_contacts(n, c, ~rattler), k)


def unstable_mode(n: int, c: Contacts, rattler: np.ndarray) -> tuple[float, np.ndarray]:
    """The lowest eigenvalue of the non-rattlers' Hessian and its eigenvector as grain
    displacements.

    n : number of grains; c : the packing's contacts; rattler : (N,) bool. Returns
    (eigenvalue in units of k, mode (N, 2) of unit 2-norm, zero on rattlers). Shift-invert
    Lanczos about :data:`FAR_SHIFT` (the general method of :func:`lowest_eigenvalues`), with
    the same fixed start vector, so the same packing gives the same mode; the mode's sign is
    fixed by making its largest component positive.
    """
    active = ~rattler
    H = hessian_from_contacts(n, c, active).tocsc()
    if H.shape[0] < 8:
        vals, vecs = np.linalg.eigh(H.toarray())
        val, vec = vals[0], vecs[:, 0]
    else:
        v0 = np.random.default_rng(0).standard_normal(H.shape[0])
        vals, vecs = spla.eigsh(
            H, k=1, sigma=FAR_SHIFT * abs(H.diagonal()).mean(), which="LM", v0=v0
        )
        val, vec = vals[0], vecs[:, 0]
    vec = vec * np.sign(vec[np.argmax(np.abs(vec))])
    mode = np.zeros((n, 2))
    mode[active] = vec.reshape(-1, 2)
    return float(val), mode
