"""Certificate of mechanical stability: the lowest eigenvalues of the Hessian restricted to
the non-rattlers (all positive for a stable packing; units of k)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .forces import Contacts, hessian_from_contacts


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


def certificate(n: int, c: Contacts, rattler: np.ndarray, k: int = 6) -> np.ndarray:
    """The ``k`` lowest eigenvalues (ascending) of the Hessian of the non-rattlers.

    n : number of grains; c : the packing's contacts; rattler : (N,) bool. Empty if fewer than
    2 grains are non-rattlers.
    """
    if (~rattler).sum() < 2:
        return np.array([])
    return lowest_eigenvalues(hessian_from_contacts(n, c, ~rattler), k)
