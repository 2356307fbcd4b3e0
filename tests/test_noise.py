"""edwards.stats.noise and edwards.stats.excess: the noise floor corrected to the full sample
and the distances of a fit claim with their intervals, on synthetic populations with known
answers (scipy.stats draws, fixed seeds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from edwards.stats import excess, fits, noise
from edwards.stats.l1 import l1_distance

LAW = sps.gamma(4, scale=0.25)  # eq. (5) at beta = 4, mean 1
EDGES = fits.T_BINS
Q = np.diff(LAW.cdf(EDGES))


def _draw(n, seed, law=LAW):
    return law.rvs(size=n, random_state=np.random.default_rng(seed))


def test_correction_is_one_half_for_equal_halves_and_grows_for_unequal_ones():
    assert noise.full_sample_correction(500, 500) == pytest.approx(0.5)
    assert noise.full_sample_correction(300, 700) == pytest.approx(1 / math.sqrt(10 / 3 + 10 / 7))
    with pytest.raises(ValueError, match="sizes 0 and 5"):
        noise.full_sample_correction(0, 5)


def test_every_balanced_split_once():
    g = np.repeat([11, 3, 7, 5, 2, 9, 4, 8], 3)
    splits = noise.balanced_splits(g)
    assert len(splits) == 35  # C(8, 4) / 2
    keys = {frozenset(np.unique(g[m])) for m in splits}
    assert len(keys) == 35 and all(len(k) == 4 for k in keys)
    assert not any(frozenset(set(g) - k) in keys for k in keys)  # no split twice (A|B, B|A)
    assert len(noise.balanced_splits(np.repeat(np.arange(7), 2))) == 35  # C(7, 3)
    many = noise.balanced_splits(np.arange(20), max_splits=10, rng=np.random.default_rng(0))
    assert len(many) == 10 and len({frozenset(np.flatnonzero(m)) for m in many}) == 10
    with pytest.raises(ValueError, match="1 packing"):
        noise.balanced_splits(np.zeros(5))


@pytest.mark.parametrize("n", [4000, 32000])
def test_floor_is_the_full_sample_noise_and_the_half_split_is_twice_it(n):
    """The corrected floor recovers E L1(full-sample density, law), measured by Monte Carlo
    and in the Gaussian approximation; the uncorrected half-sample L1 is twice it."""
    groups = np.repeat(np.arange(8), n // 8)
    fl = noise.noise_floor(_draw(n, 1), EDGES, groups=groups)
    truth = noise.expected_noise_l1(Q, n)
    mc = np.mean(
        [
            l1_distance(fits.density(_draw(n, 100 + k), EDGES), Q / np.diff(EDGES), EDGES)
            for k in range(40)
        ]
    )
    assert mc == pytest.approx(truth, rel=0.05)
    assert fl.value == pytest.approx(truth, rel=0.15)
    assert fl.half_mean == pytest.approx(2 * truth, rel=0.15)
    assert fl.correction == pytest.approx(0.5) and fl.n_splits == 35 and fl.by == "packings"
    assert fl.value <= fl.upper <= 2 * fl.value
    assert fl.half_range[0] <= fl.half_mean <= fl.half_range[1]


def test_floor_of_one_packing_splits_values_and_scales_as_one_over_root_n():
    fl = [noise.noise_floor(_draw(n, 3), EDGES).value for n in (4000, 64000)]
    assert fl[0] / fl[1] == pytest.approx(4.0, rel=0.2)
    assert noise.noise_floor(_draw(100, 3), EDGES).by == "values"


def _pt(values, groups, paper, n_bootstrap=100, seed=0):
    return excess.fit_distances(
        values,
        EDGES,
        form=fits.pt_bin_average,
        paper=paper,
        groups=groups,
        fit=lambda x, w: fits.fit_beta(x, w, "mle").value,
        normalise=lambda x, w: x / np.average(x, weights=w),
        n_bootstrap=n_bootstrap,
        rng=np.random.default_rng(seed),
    )


def test_excess_interval_contains_zero_for_the_true_form_and_excludes_it_when_off():
    n, g = 40000, np.repeat(np.arange(10), 4000)
    x = 3.0 * _draw(n, 5)  # any units: normalised to mean 1
    on = _pt(x, g, 4.0)
    assert on.ci95["excess"][0] <= 0.0 <= on.ci95["excess"][1]
    assert on.point["parameter"] == pytest.approx(4.0, rel=0.03) and on.by == "packings"
    off = _pt(x, g, 4.4)  # 10% off: small, well resolved
    assert off.ci95["excess"][0] > 0.0
    assert off.point["excess"] == pytest.approx(off.point["paper"] - off.point["best"])
    # |E| <= the separation of the two forms (the triangle inequality); noise lowers E
    assert 0.5 * off.point["separation"] < off.point["excess"] <= off.point["separation"]


def test_a_misfitting_family_lowers_the_excess_but_not_the_separation():
    """Data off the family (a lognormal with eq. 5's mean and variance at beta = 4): the form
    at the paper's and at a neighbouring parameter miss the data alike, E shrinks below the
    separation of the forms and the best form lies far above the noise floor."""
    s = math.sqrt(math.log(1 + 1 / 4))
    law = sps.lognorm(s, scale=math.exp(-s * s / 2))
    n, g = 40000, np.repeat(np.arange(10), 4000)
    x = _draw(n, 9, law)
    d = _pt(x, g, 3.4)
    fl = noise.noise_floor(x, EDGES, groups=g, normalise=lambda v, w: v / v.mean())
    assert d.point["best"] > 3 * fl.upper
    assert d.point["excess"] < 0.8 * d.point["separation"]
