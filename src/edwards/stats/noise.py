r"""The noise floor of a binned density: how far the density of a finite population lies from
the density of its law, measured on the population itself.

A split of the population into two halves A and B (whole packings to each half, so the
correlations within a packing stay inside one half) gives :math:`L_1(\hat p_A, \hat p_B)`.
One split is a noisy measurement (the 35 splits of 8 packings spread by a factor 1.5); the
floor is the mean over every balanced split (:func:`balanced_splits`; a random subset when
there are more than ``max_splits``). A half-sample L1 is not the noise of the full sample:

Derivation of the correction. Per bin the density estimate of :math:`n` samples has variance
:math:`v_b/n` (:math:`v_b` per sample, or per packing with clustered samples: only the
:math:`1/n` scaling is used). For many counts per bin the errors are Gaussian and
:math:`E|X| = \sqrt{2/\pi}\,\mathrm{sd}(X)`, so the L1 of pure noise is proportional to the
standard deviation:

.. math::

    E\,L_1(\hat p_A, \hat p_B) = \sqrt{\tfrac{2}{\pi}} \sum_b \Delta_b
        \sqrt{v_b\,(1/n_A + 1/n_B)}, \qquad
    E\,L_1(\hat p_n, p) = \sqrt{\tfrac{2}{\pi}} \sum_b \Delta_b \sqrt{v_b/n},

hence :math:`E\,L_1(\hat p_n, p) = c\, E\,L_1(\hat p_A, \hat p_B)` with
:math:`c = (n/n_A + n/n_B)^{-1/2}` (:func:`full_sample_correction`; :math:`c = 1/2` for equal
halves: one factor :math:`\sqrt 2` because two independent estimates are subtracted, one
because each holds half the samples). The floor :math:`N` is the mean over the splits of
:math:`c_k L_1(\hat p_{A_k}, \hat p_{B_k})`: the expected L1 between the full population's
density and its law, the distance a form that *is* the law would have from the data.
The tests check it against Monte Carlo on synthetic populations (within 15%, sparse tail bins
included). The spread over the splits of one population is not the sampling spread of a distance
(the splits share the data: on populations drawn from the family, 12000 and 8000 samples in
10 packings, the best form lay above the 97.5th percentile over the splits in 17% and 8% of
draws; above the upper noise below, in 2.5-5%). The upper noise
:math:`N_{97.5}` -- the threshold of "within noise" -- is :math:`N` times the 97.5th percentile
of the null distribution of the L1 in units of its mean, drawn as multinomial samples of the
population's size from its own binned density (:func:`noise_quantile`): the shape of the
noise from the counts, exact in sparse bins; its scale from the splits, which carry the
correlations within a packing.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from . import fits
from .l1 import l1_distance

#: Most splits averaged (all of them when there are at most this many).
MAX_SPLITS = 64
#: Random halves of a population from one packing (values split, not packings).
N_VALUE_SPLITS = 32
#: Multinomial draws of the null distribution's shape (:func:`noise_quantile`).
N_DRAWS = 400


class NoiseFloor(NamedTuple):
    """A population's noise floor (module docstring): ``value`` :math:`N` (full-sample
    noise), ``upper`` :math:`N_{97.5}`, the uncorrected half-sample L1s' ``half_mean`` and
    ``half_range`` (min, max), the ``correction`` :math:`c` (mean over splits), ``n_splits``
    and ``by`` ("packings" or "values")."""

    value: float
    upper: float
    half_mean: float
    half_range: tuple[float, float]
    correction: float
    n_splits: int
    by: str

    def source(self) -> str:
        """The floor's origin in words (printed beside a verdict)."""
        return (
            f"mean over {self.n_splits} splits of the {self.by} into halves of the L1 "
            f"between the halves (mean {self.half_mean:.3g}, range "
            f"{self.half_range[0]:.3g}-{self.half_range[1]:.3g}) times {self.correction:.3g}"
            " (full-sample correction)"
        )


def full_sample_correction(n_a: float, n_b: float) -> float:
    r""":math:`c = (n/n_A + n/n_B)^{-1/2}`, :math:`n = n_A + n_B`: the factor that turns the L1
    between two independent halves of sizes ``n_a``, ``n_b`` into the L1 of the full sample
    to its law (module docstring). 1/2 for equal halves."""
    if not (n_a > 0 and n_b > 0):
        raise ValueError(f"halves of sizes {n_a} and {n_b}: both must be positive")
    n = n_a + n_b
    return 1.0 / math.sqrt(n / n_a + n / n_b)


def balanced_splits(groups, max_splits: int = MAX_SPLITS, rng=None) -> list[np.ndarray]:
    """Masks (n,) of the first half of every split of the packings ``groups`` (n,) into halves
    of :math:`\\lfloor G/2\\rfloor` and :math:`\\lceil G/2\\rceil` packings, each unordered split
    once: :math:`\\binom{G}{G/2}/2` splits for even G (35 for 8), :math:`\\binom{G}{\\lfloor
    G/2\\rfloor}` for odd G; ``max_splits`` of them drawn without replacement by ``rng``
    (:class:`numpy.random.Generator`, required then) when there are more. ValueError with
    fewer than two packings."""
    g = np.asarray(groups)
    seeds = np.unique(g)
    G = seeds.size
    if G < 2:
        raise ValueError(f"{G} packing(s): a split into halves needs at least two")
    k = G // 2
    total = math.comb(G, k) // (2 if 2 * k == G else 1)
    if total <= max_splits:
        combos = [c for c in itertools.combinations(range(G), k) if 2 * k != G or 0 in c]
    else:
        if rng is None:
            raise ValueError(f"{total} splits > max_splits = {max_splits}: give an rng")
        combos, seen = [], set()
        while len(combos) < max_splits:
            c = tuple(sorted(rng.choice(G, k, replace=False)))
            if 2 * k == G and 0 not in c:
                c = tuple(sorted(set(range(G)) - set(c)))
            if c not in seen:
                seen.add(c)
                combos.append(c)
    return [np.isin(g, seeds[list(c)]) for c in combos]


def _identity(x, w):
    return x


def noise_floor(
    values,
    edges,
    *,
    groups=None,
    weights=None,
    normalise: Callable | None = None,
    max_splits: int = MAX_SPLITS,
    rng=None,
) -> NoiseFloor:
    """The noise floor (module docstring) of the density of ``values`` (n,) on ``edges``
    (B+1,), each half in its own units ``normalise(x, w)`` (e.g. t/<t>; default: as given).
    ``groups`` (n,): the packing of each value (splits of whole packings when there are at
    least two, else :data:`N_VALUE_SPLITS` random halves of the values); ``weights`` (n,) >= 0;
    ``rng``: :class:`numpy.random.Generator` (default ``default_rng(0)``)."""
    x = np.asarray(values, dtype=np.float64)
    w = np.ones(x.size) if weights is None else np.asarray(weights, dtype=np.float64)
    e = np.asarray(edges, dtype=np.float64)
    rng = np.random.default_rng(0) if rng is None else rng
    norm = normalise or _identity
    if groups is not None and np.unique(groups).size >= 2:
        masks, by = balanced_splits(groups, max_splits, rng), "packings"
    else:
        if x.size < 4:
            raise ValueError(f"{x.size} values: too few to split into halves")
        masks, by = [], "values"
        for _ in range(N_VALUE_SPLITS):
            m = np.zeros(x.size, bool)
            m[rng.permutation(x.size)[: x.size // 2]] = True
            masks.append(m)
    half, corr = [], []
    for m in masks:
        dens = [fits.density(norm(x[h], w[h]), e, w[h]) for h in (m, ~m)]
        half.append(l1_distance(dens[0], dens[1], e))
        corr.append(full_sample_correction(w[m].sum(), w[~m].sum()))
    half, corr = np.asarray(half), np.asarray(corr)
    full = float(np.mean(half * corr))
    xn = norm(x, w)
    inside = fits.density(xn, e, w) * np.diff(e)
    upper = full * noise_quantile(inside, w.sum(), rng=rng)
    return NoiseFloor(
        full,
        upper,
        float(half.mean()),
        (float(half.min()), float(half.max())),
        float(corr.mean()),
        len(masks),
        by,
    )


def noise_quantile(
    probabilities, n: float, *, q: float = 97.5, n_draws: int = N_DRAWS, rng=None
) -> float:
    r"""The ``q``-th percentile of the L1 of pure noise in units of its mean: ``n_draws``
    multinomial samples of size ``n`` from the bin probabilities ``probabilities`` (B,) (the
    rest of the mass in one cell outside the bins), each one's L1 to the law
    :math:`\sum_b |\hat q_b - q_b|` divided by the mean of them. The shape of the null
    distribution of a distance of data to their law, exact in sparse bins; its scale is the
    measured floor (which carries the correlations within a packing), so
    :math:`N_{97.5} = N 	imes` this ratio. ``rng``: :class:`numpy.random.Generator`."""
    p = np.asarray(probabilities, dtype=np.float64)
    if np.any(p < 0) or p.sum() > 1 + 1e-9 or not n >= 1:
        raise ValueError(
            f"bin probabilities (sum {p.sum():.6g}) and n = {n}: need p >= 0, sum <= 1, n >= 1"
        )
    rng = np.random.default_rng(0) if rng is None else rng
    full = np.append(p, max(0.0, 1.0 - p.sum()))
    m = int(round(n))
    draws = rng.multinomial(m, full / full.sum(), size=int(n_draws))[:, :-1] / m
    l1 = np.abs(draws - p[None, :]).sum(axis=1)
    return float(np.percentile(l1, q) / l1.mean())


def expected_noise_l1(probabilities, n: int) -> float:
    r"""The expected L1 between the density of ``n`` independent draws binned with bin
    probabilities ``probabilities`` (B,) and the binned law itself, in the
    Gaussian approximation of every bin: :math:`\sqrt{2/\pi}\sum_b \sqrt{q_b(1-q_b)/n}`
    (:math:`q_b` the bin probability; the density's :math:`\Delta_b` cancels). The reference
    of the tests of :func:`noise_floor`."""
    q = np.asarray(probabilities, dtype=np.float64)
    if np.any(q < 0) or n <= 0:
        raise ValueError(f"bin probabilities must be >= 0 and n > 0 (n = {n})")
    return float(math.sqrt(2.0 / math.pi) * np.sum(np.sqrt(q * (1 - q) / n)))


__all__ = [
    "MAX_SPLITS",
    "N_DRAWS",
    "N_VALUE_SPLITS",
    "NoiseFloor",
    "balanced_splits",
    "expected_noise_l1",
    "full_sample_correction",
    "noise_floor",
    "noise_quantile",
]
