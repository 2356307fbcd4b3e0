r"""Per-grain loads of force-network states, exactly as the tables compute them.

The tables' grains and rows (:func:`edwards.tables.loads.kept_rows`: the same boundary layer,
rattler rule and ``unique`` rows) give two sparse operators over the packing's contacts,

.. math::  (W_x)_{g c} = \tfrac12 \sum_{\gamma \in g,\ c_\gamma = c} |\cos\theta_\gamma|, \qquad
           (W_y)_{g c} = \tfrac12 \sum_{\gamma \in g,\ c_\gamma = c} |\sin\theta_\gamma|,

so that eq. (1) of the paper is :math:`w_x = W_x F`, :math:`w_y = W_y F` for the contact forces
F of any state; t and s are :func:`edwards.tables.loads.shape_variables`. A network state
replaces the DEM's forces on the network contacts (:func:`full_forces`); the others
(rattlers' contacts) keep the DEM's. Shapes: kept grains G, packing contacts C, snapshots S.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from ..formats.packing import Packing
from ..tables.loads import kept_rows, shape_variables


@dataclasses.dataclass(frozen=True)
class LoadOperator:
    """grain (G,) ids of the kept grains (the tables' order), z (G,), rattler (G,),
    Wx, Wy (G, C) sparse, pf_contact (P,) the packing contacts of the P_f rows (unique rows of
    kept non-rattlers, :func:`edwards.stats.ensemble.force_rows`), dem_force (C,)."""

    grain: np.ndarray
    z: np.ndarray
    rattler: np.ndarray
    Wx: sp.csr_matrix
    Wy: sp.csr_matrix
    pf_contact: np.ndarray
    dem_force: np.ndarray

    @classmethod
    def of(cls, packing: Packing, boundary_width: float, *, source: str = "<packing>"):
        kept, rows, unique = kept_rows(packing, boundary_width, source=source)
        grain = np.flatnonzero(kept)
        pos = np.full(packing.n_grains, -1, np.int64)
        pos[grain] = np.arange(grain.size)
        shape = (grain.size, packing.contact_i.size)
        r, c, a = pos[rows["grain"]], rows["contact"], rows["angle"]
        Wx = sp.csr_matrix((0.5 * np.abs(np.cos(a)), (r, c)), shape=shape)
        Wy = sp.csr_matrix((0.5 * np.abs(np.sin(a)), (r, c)), shape=shape)
        ratt = np.asarray(packing.rattler, bool)
        pf = rows["contact"][unique & ~ratt[rows["grain"]]]
        return cls(
            grain,
            np.asarray(packing.z, np.int64)[grain],
            ratt[grain],
            Wx,
            Wy,
            pf,
            np.asarray(packing.contact_force, np.float64),
        )

    def full_forces(self, contact: np.ndarray, f) -> np.ndarray:
        """(C,) or (S, C): the DEM's forces with the network contacts ``contact`` set to ``f``
        ((M,) or (S, M))."""
        f = np.asarray(f, np.float64)
        F = np.broadcast_to(self.dem_force, f.shape[:-1] + self.dem_force.shape).copy()
        F[..., contact] = f
        return F

    def loads(self, F) -> tuple[np.ndarray, np.ndarray]:
        """(w_x, w_y) of every kept grain, (G,) or (S, G), from forces F (C,) or (S, C)."""
        F = np.asarray(F, np.float64)
        return (self.Wx @ F.T).T, (self.Wy @ F.T).T

    def shape(self, F) -> dict[str, np.ndarray]:
        """w_x, w_y, t, s of every kept grain (:func:`edwards.tables.loads.shape_variables`)."""
        w_x, w_y = self.loads(F)
        t, s = shape_variables(w_x, w_y)
        return {"w_x": w_x, "w_y": w_y, "t": t, "s": s}
