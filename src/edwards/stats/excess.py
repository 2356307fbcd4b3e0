r"""The distances of a fit claim with their bootstrap intervals over packings.

For a population with binned density :math:`\hat p` (fixed ``edges``), a one-parameter family
of forms :math:`q_\theta` (bin averages), the paper's parameter :math:`\theta_p` and the best
(maximum-likelihood) parameter :math:`\hat\theta`:

.. math::

    D_p = L_1(\hat p, q_{\theta_p}), \quad D_b = L_1(\hat p, q_{\hat\theta}), \quad
    E = D_p - D_b, \quad \Delta = L_1(q_{\theta_p}, q_{\hat\theta}).

:math:`E` is the excess (how much worse the paper's form fits than the best one), :math:`D_b`
the family's own misfit, :math:`\Delta` the distance between the two forms. By the triangle
inequality :math:`|E| \le \Delta`, with :math:`E = \Delta` when the data lie on the family;
a family that misses the data lowers :math:`E` (both forms miss it alike) but not
:math:`\Delta`, which depends on :math:`\hat\theta` alone.

:func:`fit_distances` returns the point values and their 95% percentile intervals
(:func:`edwards.stats.bootstrap.ci95`) over replicates that resample whole packings
(:func:`edwards.stats.bootstrap.resample_packings`; single values with fewer packings): every
replicate is renormalised (``normalise``, e.g. t in units of its own mean), rebinned and
refitted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from . import bootstrap, fits
from .l1 import l1_distance

#: The four distances of a fit claim, in the order of :attr:`FitDistances.point`.
NAMES = ("paper", "best", "excess", "separation")


class FitDistances(NamedTuple):
    """``point`` {name: value} and ``ci95`` {name: [low, high] or None} for the names of
    :data:`NAMES` and ``"parameter"`` (the best parameter); ``n_bootstrap`` replicates,
    resampled ``by`` "packings" or "values"."""

    point: dict
    ci95: dict
    n_bootstrap: int
    by: str


def _identity(x, w):
    return x


def distances_of(density, edges, form: Callable, paper: float, best: float) -> dict:
    """{paper, best, excess, separation, parameter} of a density (B,) on ``edges`` (module
    docstring); ``form(edges, theta)`` the family's bin averages, ``best`` its best
    parameter (NaN: every distance NaN but ``paper``)."""
    e = np.asarray(edges, dtype=np.float64)
    qp = form(e, paper)
    d_p = l1_distance(density, qp, e)
    if best is None or not np.isfinite(best):
        return {
            "paper": d_p,
            "best": np.nan,
            "excess": np.nan,
            "separation": np.nan,
            "parameter": np.nan,
        }
    qb = form(e, best)
    d_b = l1_distance(density, qb, e)
    return {
        "paper": d_p,
        "best": d_b,
        "excess": d_p - d_b,
        "separation": l1_distance(qp, qb, e),
        "parameter": float(best),
    }


def fit_distances(
    values,
    edges,
    *,
    form: Callable,
    fit: Callable,
    paper: float,
    groups=None,
    weights=None,
    normalise: Callable | None = None,
    n_bootstrap: int = 200,
    rng=None,
    min_packings: int = bootstrap.MIN_PACKINGS,
) -> FitDistances:
    """The distances of a fit claim (module docstring) of the population ``values`` (n,) with
    their bootstrap intervals.

    ``form(edges, theta)``: bin averages of the family; ``fit(x, w) -> float`` its best
    parameter (NaN if not fitted) from samples and weights (None or (n,)); ``paper``: the
    paper's parameter; ``groups`` (n,): packing of each value; ``normalise(x, w)``: the
    values in the form's units; ``rng``: :class:`numpy.random.Generator` (default
    ``default_rng(0)``)."""
    x = np.asarray(values, dtype=np.float64)
    w0 = np.ones(x.size) if weights is None else np.asarray(weights, dtype=np.float64)
    e = np.asarray(edges, dtype=np.float64)
    norm = normalise or _identity
    rng = np.random.default_rng(0) if rng is None else rng

    def measure(w):
        keep = w > 0
        xs, ws = x[keep], w[keep]
        xn = norm(xs, ws)
        return distances_of(fits.density(xn, e, ws), e, form, paper, fit(xn, ws))

    point = measure(w0)
    g = np.zeros(x.size, np.int64) if groups is None else np.asarray(groups)
    seeds, code = np.unique(g, return_inverse=True)
    by_packing = bootstrap.resample_packings(seeds.size, min_packings)
    units, ucode = (seeds.size, code) if by_packing else (x.size, np.arange(x.size))
    M = rng.multinomial(units, np.full(units, 1.0 / units), size=int(n_bootstrap))
    reps = [measure(w0 * m[ucode]) for m in M]
    ci = {k: bootstrap.ci95([r[k] for r in reps]) for k in point}
    return FitDistances(point, ci, int(n_bootstrap), "packings" if by_packing else "values")


__all__ = ["FitDistances", "NAMES", "distances_of", "fit_distances"]
