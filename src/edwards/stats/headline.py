r"""One declared headline estimator per quantity, and the measured robustness that justifies it.

The claims, the by-Z answer and the figures state one estimator per quantity
(:data:`HEADLINE`); every other estimator is shown beside it and never changes a verdict.
The choice is made once, on measured robustness, and re-measured by every report
(:func:`robustness`, :func:`most_robust`), which says whether the declared estimator is still
the most robust on the scene:

* **bootstrap spread** -- the median over the significant Z populations of the relative half
  width of the 95% bootstrap interval over packings,
  :math:`\tilde h = \mathrm{median}_Z\, (c_{hi} - c_{lo}) / (2 |\hat\theta_Z|)`;
* **monotonicity in Z** -- the number of inversions of the estimates in increasing Z (the
  paper's patterns 1/Z and 2Z - 4 are monotone; an estimator that reverses them at some Z
  measures its bins, not the population);
* **stability under refinement** -- the largest relative change of the theory's value when
  a numerical choice of the solve is refined (:mod:`edwards.transport.refinement`; ``None``
  where the refinement check does not record the estimator).

Rule of :func:`most_robust`: among the estimators with no inversion (all of them if none is
monotone), those whose stability is measured and passes (refinement change recorded and below
the refinement tolerance) come first -- an estimator the refinement check does not record
cannot be called stable; among them (else among all the monotone ones) the smallest bootstrap
spread.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

#: The headline estimator of each quantity (:mod:`edwards.stats.fits` names). sigma: the
#: Gaussian parameter of the paper's form by maximum likelihood (sd(s) is its own quantity,
#: the other reading); beta: maximum likelihood. Chosen on the paper scene: the smallest
#: bootstrap spread among the estimators monotone in Z (docs/verdicts.md).
HEADLINE = {"sigma": "mle", "beta": "mle"}


def headline(quantity: str) -> str:
    """The headline estimator of ``quantity`` ("sigma" or "beta"); ValueError otherwise."""
    if quantity not in HEADLINE:
        raise ValueError(
            f"quantity {quantity!r}: the headline estimators are declared for {sorted(HEADLINE)}"
        )
    return HEADLINE[quantity]


def inversions(values: Sequence[float | None]) -> int:
    """Pairs (i < j) of the finite ``values`` (in increasing Z) out of the order of the
    majority direction: 0 for a monotone sequence."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    up = sum(v[j] > v[i] for i in range(len(v)) for j in range(i + 1, len(v)))
    down = sum(v[j] < v[i] for i in range(len(v)) for j in range(i + 1, len(v)))
    return min(up, down)


def relative_spread(value, ci) -> float | None:
    """:math:`(c_{hi} - c_{lo}) / (2|\\hat\\theta|)`, or None without a value or an interval."""
    if value is None or ci is None or None in ci or value == 0:
        return None
    return float((ci[1] - ci[0]) / (2 * abs(value)))


def robustness(
    estimates: Mapping[str, Mapping[str, tuple]],
    zs: Sequence[str],
    refinement: Mapping[str, float | None] | None = None,
    spread_zs: Sequence[str] | None = None,
) -> dict[str, dict]:
    """The robustness of every estimator: ``estimates`` {estimator: {str(Z): (value, ci95)}}
    of the DEM, ``zs`` the Z keys of the monotonicity check in increasing order (every fitted
    population), ``spread_zs`` those of the spread (the significant ones; default ``zs``),
    ``refinement`` {estimator: largest relative change of the theory's value, or None}.
    Returns {estimator: {``spread`` (median relative half width), ``inversions``, ``values``
    [per Z of ``zs``], ``refinement``}}."""
    out = {}
    for est, by_z in estimates.items():
        vals = [(by_z.get(z) or (None, None))[0] for z in zs]
        sp = [
            relative_spread(*(by_z.get(z) or (None, None)))
            for z in (zs if spread_zs is None else spread_zs)
        ]
        sp = [s for s in sp if s is not None]
        out[est] = {
            "spread": float(np.median(sp)) if sp else None,
            "inversions": inversions(vals),
            "values": vals,
            "refinement": (refinement or {}).get(est),
        }
    return out


def most_robust(rob: Mapping[str, Mapping], tolerance: float = 0.01) -> str | None:
    """The most robust estimator by the rule of the module docstring (None if none has a
    spread)."""
    ok = {k: r for k, r in rob.items() if r["spread"] is not None}
    mono = {k: r for k, r in ok.items() if r["inversions"] == 0} or ok
    stable = {
        k: r
        for k, r in mono.items()
        if r["refinement"] is not None and abs(r["refinement"]) < tolerance
    } or mono
    return min(stable, key=lambda k: stable[k]["spread"]) if stable else None


__all__ = ["HEADLINE", "headline", "inversions", "most_robust", "relative_spread", "robustness"]
