r"""The L1 distance of two densities on the same bins, the primary distance of every shape
and fit verdict:

.. math::

    L_1(p, q) = \sum_b |p_b - q_b|\,\Delta_b \in [0, 2]
"""

from __future__ import annotations

import numpy as np


def l1_distance(p, q, edges) -> float:
    r"""L1 distance :math:`\sum_b |p_b - q_b|\,\Delta_b` of two densities on the same bins.

    ``p``, ``q``: (B,) densities; ``edges``: (B+1,). 0 for identical densities, 2 for
    normalised densities with disjoint supports. NaN entries are refused (ValueError).
    """
    p, q, e = (np.asarray(a, dtype=np.float64) for a in (p, q, edges))
    if p.shape != q.shape or e.shape != (p.size + 1,):
        raise ValueError(
            f"l1_distance: shapes {p.shape}, {q.shape} and edges {e.shape} do not match"
        )
    if not (np.isfinite(p).all() and np.isfinite(q).all()):
        raise ValueError("l1_distance: densities must be finite")
    return float(np.sum(np.abs(p - q) * np.diff(e)))
