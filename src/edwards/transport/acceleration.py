r"""Anderson acceleration of the fixed-point iteration of the transport equation.

The iteration is a deterministic map :math:`x \mapsto g(x)` of the tabulated log density
(``x`` = ln P at the bin centres of every column and the tail slopes, flattened): the same
samples every step (:mod:`edwards.transport.solver`). Plainly iterated it converges
geometrically at about 0.8 per step (theory.md), so a fixed point converged to the digits
reported takes 60-70 steps. Anderson mixing of depth ``m`` (Walker & Ni 2011, "type II")
replaces the next iterate by the combination of the last ``m + 1`` map values whose residuals
:math:`f = g(x) - x` combine to the least-squares smallest:

.. math::

    \gamma = \arg\min_\gamma \| f_k - \Delta F \gamma \|_2, \qquad
    x_{k+1} = g(x_k) - \Delta G\, \gamma ,

with :math:`\Delta F`, :math:`\Delta G` the differences of consecutive residuals and map
values (least squares by :func:`scipy.linalg.lstsq`). A step whose residual grew is dropped
from the history (restart), so the method never does worse than the plain iteration by more
than one step. ``perf/bench_anderson.md`` measures iterations and time against the plain map.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

#: Depth of the mixing history.
DEPTH = 5


class Anderson:
    """The history of one accelerated iteration: call :meth:`step` with every ``(x, g(x))``."""

    def __init__(self, depth: int = DEPTH):
        if int(depth) < 1:
            raise ValueError(f"Anderson depth = {depth}: need >= 1")
        self.depth = int(depth)
        self.xs: list[np.ndarray] = []
        self.gs: list[np.ndarray] = []
        self.last_norm = np.inf

    def step(self, x, gx) -> np.ndarray:
        """The next iterate from the current ``x`` and its map value ``gx`` (same shape)."""
        x, gx = np.asarray(x, dtype=np.float64), np.asarray(gx, dtype=np.float64)
        norm = float(np.linalg.norm(gx - x))
        if not np.isfinite(norm):
            raise ValueError("Anderson step: the map value is not finite")
        if norm > self.last_norm:  # the residual grew: restart from the plain step
            self.xs, self.gs = [], []
        self.last_norm = norm
        self.xs.append(x.ravel().copy())
        self.gs.append(gx.ravel().copy())
        self.xs, self.gs = self.xs[-(self.depth + 1) :], self.gs[-(self.depth + 1) :]
        return mix(np.array(self.xs), np.array(self.gs)).reshape(gx.shape)


def mix(X, G) -> np.ndarray:
    """The Anderson (type II) iterate from the histories ``X`` (k, n) of points and ``G``
    (k, n) of their map values, most recent last; with one point, the plain step ``G[-1]``."""
    X, G = np.asarray(X, dtype=np.float64), np.asarray(G, dtype=np.float64)
    if X.shape != G.shape or X.ndim != 2:
        raise ValueError(f"Anderson histories of shapes {X.shape} and {G.shape}: need equal (k, n)")
    if X.shape[0] < 2:
        return G[-1].copy()
    Fr = G - X
    dF = np.diff(Fr, axis=0).T  # (n, k-1)
    dG = np.diff(G, axis=0).T
    gamma = linalg.lstsq(dF, Fr[-1], cond=1e-12)[0]
    return G[-1] - dG @ gamma


class CellAnderson:
    r"""Anderson mixing of the separable closure's cell values (eq. 4, the arithmetic reading,
    :func:`edwards.transport.solver._load_factor`).

    The separable map remembers the previous weights (the conditional mean over a (t, s) cell
    is weighted by them), so its state is not the log density but the per-cell log load factor
    :math:`x_c = \ln\rho_w(t, s)` that made those weights: the weights, the histogram, the
    log density and the next cell values :math:`g(x)_c` are functions of ``x`` alone (at an
    isotropic loading; in the mixture with the multiplier solved from them). :meth:`step`
    mixes these (n_cells,) vectors with :class:`Anderson` (its restart when the residual grows
    included). The first call returns its map value unchanged (no point yet); cells without
    weight (``mass`` 0) enter the mixing as 0 at both the point and the map value.
    """

    def __init__(self, depth: int = DEPTH, start=None):
        self.anderson = Anderson(depth)
        #: the point: the cell values that made the current weights (``start``, e.g. a warm
        #: start's, NaN where it had no weight, else None until the first step)
        self.x: np.ndarray | None = (
            None if start is None else np.nan_to_num(np.asarray(start, np.float64), nan=0.0)
        )
        self.mass: np.ndarray | None = None

    def step(self, gx, mass) -> np.ndarray:
        """The next cell values from the map value ``gx`` (n,) at the last point and the cells'
        weight ``mass`` (n,) (:func:`.kernels._cell_logmean`)."""
        gx = np.asarray(gx, dtype=np.float64)
        self.mass = np.asarray(mass, dtype=np.float64)
        if self.x is None or self.x.shape != gx.shape:
            self.x = gx.copy()
            return self.x
        keep = self.mass > 0
        self.x = self.anderson.step(np.where(keep, self.x, 0.0), np.where(keep, gx, 0.0))
        return self.x

    def values(self) -> np.ndarray | None:
        """The current point (n,) with NaN in the cells without weight (a warm start's cell
        values, :class:`.warm.WarmStart`), or None before the first step."""
        if self.x is None or self.mass is None:
            return None
        return np.where(self.mass > 0, self.x, np.nan)
