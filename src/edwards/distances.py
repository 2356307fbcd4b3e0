r"""Shape distances between densities on the same bins: DEM against theory, setting against
setting.

A density is a pair ``(density (B,), edges (B+1,))`` on fixed bins; the DEM's come from the
tables through :func:`edwards.stats.distributions` (bins :data:`edwards.stats.PF_BINS`,
``PS_BINS``, ``PT_BINS``), the theory's from a :class:`edwards.transport.TransportResult`.

.. math::

    L_1(p, q) = \sum_b |p_b - q_b|\,\Delta_b \in [0, 2]
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def l1_distance(p, q, edges) -> float:
    r"""L1 distance :math:`\sum_b |p_b - q_b|\,\Delta_b` of two densities on the same bins.

    ``p``, ``q``: (B,) densities; ``edges``: (B+1,). 0 for identical densities, 2 for
    normalised densities with disjoint supports. NaN entries are refused (ValueError).
    """
    p, q, e = (np.asarray(a, dtype=np.float64) for a in (p, q, edges))
    if p.shape != q.shape or e.shape != (p.size + 1,):
        raise ValueError(f"l1_distance: shapes {p.shape}, {q.shape} and edges {e.shape} "
                         f"do not match")
    if not (np.isfinite(p).all() and np.isfinite(q).all()):
        raise ValueError("l1_distance: densities must be finite")
    return float(np.sum(np.abs(p - q) * np.diff(e)))


def dem_densities(grains, contacts) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """P_f (f/<f>), P_s and P_t (t/<t>, all non-rattlers) of DEM tables on the fixed bins of
    :mod:`edwards.stats` (:func:`edwards.stats.distributions`, i.e.
    :func:`edwards.stats.density_histogram`): {name: (density (B,), edges (B+1,))}."""
    from . import stats

    d = stats.distributions(grains, contacts, n_resample=2, seed=0)
    return {"P_f": (np.asarray(d["P_f"]["density"]), stats.PF_BINS),
            "P_s": (np.asarray(d["P_s"]["all"]["density"]), stats.PS_BINS),
            "P_t": (np.asarray(d["P_t"]["all"]["density"]), stats.PT_BINS)}


def theory_densities(result) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """P_f, P_s, P_t of a :class:`edwards.transport.TransportResult` with their edges."""
    return {"P_f": (np.asarray(result.P_f), np.asarray(result.f_edges)),
            "P_s": (np.asarray(result.P_s), np.asarray(result.s_edges)),
            "P_t": (np.asarray(result.P_t), np.asarray(result.t_edges))}


def density_l1(a: Mapping, b: Mapping) -> dict[str, float]:
    """L1 distance per density name of two ``{name: (density, edges)}`` mappings."""
    out = {}
    for k in a:
        (pa, ea), (pb, eb) = a[k], b[k]
        if not np.array_equal(np.asarray(ea), np.asarray(eb)):
            raise ValueError(f"density_l1: {k} is on different bins")
        out[k] = l1_distance(pa, pb, ea)
    return out
