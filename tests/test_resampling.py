"""One resampling rule (edwards.stats.bootstrap.resample_packings) and one density normaliser
(edwards.stats.fits.normalise_counts). Every bootstrap of the DEM resamples whole packings from
MIN_PACKINGS packings on, single rows below, and switches at the same count.

Observable: copies of one packing are identical, so resampling whole packings cannot move any
statistic (zero spread), while resampling rows of the pooled copies does."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from edwards.stats import bootstrap, distances, ensemble
from edwards.stats import populations

K = bootstrap.MIN_PACKINGS


def test_the_rule():
    assert bootstrap.resample_packings(K) and bootstrap.resample_packings(K + 3)
    assert not bootstrap.resample_packings(K - 1) and not bootstrap.resample_packings(1)
    assert bootstrap.resample_packings(2, min_packings=2)
    assert ensemble.MIN_PACKINGS == K


def _copies(n_packings, n=400, seed=1):
    x = np.random.default_rng(seed).gamma(4.0, 0.25, n)
    return np.tile(x, n_packings), np.repeat(np.arange(n_packings), n)


@pytest.mark.parametrize("n_packings, spread", [(K - 1, True), (K, False)])
def test_every_bootstrap_switches_at_the_same_count(n_packings, spread):
    v, g = _copies(n_packings)
    # histogram error bars
    _, _, err = ensemble.density_histogram(v, np.linspace(0, 3, 13), g, n_resample=50)
    assert bool(err.max() > 1e-9) == spread
    # intervals of an estimator
    _, ci = ensemble.bootstrap_interval(v, np.mean, g, n_bootstrap=50)
    assert bool(ci[1] - ci[0] > 1e-9) == spread
    # shape distances
    edges = np.linspace(0, 3, 13)
    ref = (np.full(12, 1 / 3), edges)
    d = distances.shape_distances({"P": (v, g)}, {"P": ref}, n_bootstrap=50)["P"]
    assert bool(d["ci95"][1] - d["ci95"][0] > 1e-9) == spread
    # moments of s away from isotropy
    s = np.tanh(v - 1.0)
    grains = pd.DataFrame({"rattler": False, "s": s, "z": 4, "t": v, "seed": g})
    m = populations.dem_moments(grains, n_bootstrap=50)["mean_s"]["all"]["ci95"]
    assert bool(m[1] - m[0] > 1e-9) == spread


def test_one_density_normaliser():
    """fits.normalise_counts: counts / (total x width), outside samples in the total, rows
    vectorised; the histograms of the package agree with it."""
    from edwards.stats import fits

    edges = np.array([0.0, 0.5, 1.5, 2.0])
    counts = np.array([[2, 4, 2], [1, 1, 0]])
    d = fits.normalise_counts(counts, np.array([10, 4]), edges)
    np.testing.assert_array_equal(d[0], fits.normalise_counts(counts[0], 10, edges))
    # integral = fraction of the total inside the edges (8 of 10, 2 of 4)
    np.testing.assert_allclose((d * np.diff(edges)).sum(axis=1), [0.8, 0.5], rtol=1e-15)
    x = np.concatenate([np.full(2, 0.25), np.full(4, 1.0), np.full(2, 1.75), [5.0, -1.0]])
    np.testing.assert_array_equal(fits.density(x, edges), d[0])
    _, dens, _ = ensemble.density_histogram(x, edges, n_resample=2)
    np.testing.assert_array_equal(dens, d[0])
    np.testing.assert_array_equal(distances._density_on(x, None, edges), d[0])
