"""Histograms, sigma and beta fits, P_f features, populations and the DEM summary."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import integrate

from edwards.stats import ensemble
from helpers import sample_s, sample_t, synthetic_tables


@pytest.mark.parametrize("sigma", [0.1, 0.25, 0.5, 1.0])
def test_ps_density_is_normalised(sigma):
    assert integrate.quad(ensemble.ps_density, -1, 1, args=(sigma,))[0] == pytest.approx(
        1, abs=1e-9
    )


@pytest.mark.parametrize("beta", [0.7, 1.5, 5.0, 8.0])
def test_pt_density_is_normalised_with_mean_one(beta):
    assert integrate.quad(ensemble.pt_density, 0, 60, args=(beta,))[0] == pytest.approx(1, abs=1e-8)
    mean = integrate.quad(lambda t: t * ensemble.pt_density(t, beta), 0, 60)[0]
    assert mean == pytest.approx(1.0, abs=1e-8)


def _coverage(draw, truth, estimators, n_sets=20, n=1000, n_bootstrap=40):
    """How often the bootstrap 95% interval of each estimator holds ``truth`` (of n_sets)."""
    groups = np.repeat(np.arange(10), n // 10)
    hits = dict.fromkeys(estimators, 0)
    for k in range(n_sets):
        x = draw(n, k)
        for est in estimators:
            _, (lo, hi) = ensemble.bootstrap_interval(
                x, est, groups, n_bootstrap=n_bootstrap, seed=k
            )
            hits[est] += lo <= truth <= hi
    return {est.__name__: h for est, h in hits.items()}


@pytest.mark.parametrize("sigma", [0.1, 0.25, 0.5])
def test_sigma_is_recovered_within_its_interval(sigma):
    rng = np.random.default_rng(11)
    s = sample_s(sigma, 20000, rng)
    assert ensemble.fit_sigma_mle(s) == pytest.approx(sigma, rel=0.04)
    assert ensemble.fit_sigma_lsq(s) == pytest.approx(sigma, rel=0.04)
    # 95% intervals hold the true value in most of 20 independent ensembles; a biased or
    # too narrow interval (coverage <= 0.6) fails this with probability > 0.99
    hits = _coverage(
        lambda n, k: sample_s(sigma, n, np.random.default_rng(100 + k)),
        sigma,
        (ensemble.fit_sigma_mle, ensemble.fit_sigma_lsq),
    )
    assert hits["fit_sigma_mle"] >= 15, hits
    # at sigma = 0.1 the 40 bins on [-1, 1] put only ~4 bins under one sigma: the least-squares
    # percentile interval of 40 replicates over 10 packings is then a little narrow
    assert hits["fit_sigma_lsq"] >= (15 if sigma >= 0.25 else 12), hits


@pytest.mark.parametrize("beta", [1.5, 4.0, 8.0])
def test_beta_is_recovered_within_its_interval(beta):
    rng = np.random.default_rng(12)
    t = sample_t(beta, 20000, rng)
    for est in (ensemble.fit_beta_mle, ensemble.fit_beta_lsq):
        assert est(t) == pytest.approx(beta, rel=0.05), est.__name__
    assert ensemble.fit_beta_moments(t / t.mean()) == pytest.approx(beta, rel=0.05)
    hits = _coverage(
        lambda n, k: sample_t(beta, n, np.random.default_rng(200 + k)),
        beta,
        (ensemble.fit_beta_mle, ensemble.fit_beta_lsq),
    )
    assert min(hits.values()) >= 15, hits


def test_fits_refuse_to_invent_numbers():
    assert np.isnan(ensemble.fit_sigma_mle(np.array([])))
    # s uniform on +-1 has E[s^2] = 1/3 > 1 - 8/pi^2: no finite sigma maximises the likelihood
    assert np.isnan(ensemble.fit_sigma_mle(np.linspace(-1, 1, 101)))
    assert np.isnan(ensemble.fit_beta_mle(np.array([1.0])))


def test_density_histogram_normalisation_and_binomial_errors():
    rng = np.random.default_rng(0)
    v = rng.normal(0, 1, 20000)
    groups = np.repeat(np.arange(20), 1000)
    bins = np.linspace(-2, 2, 21)
    c, d, e = ensemble.density_histogram(v, bins, groups, n_resample=300, seed=4)
    np.testing.assert_allclose(c, 0.5 * (bins[1:] + bins[:-1]))
    inside = np.mean(np.abs(v) <= 2)
    assert np.sum(d * np.diff(bins)) == pytest.approx(inside, rel=1e-12)
    exact = np.exp(-0.5 * c**2) / np.sqrt(2 * np.pi)
    assert np.all(np.abs(d - exact) < 5 * e)
    p = d * 0.2
    binomial = np.sqrt(p * (1 - p) / v.size) / 0.2
    # iid packings: the bootstrap over 20 packings estimates the binomial error
    assert np.mean(e / binomial) == pytest.approx(1.0, abs=0.1)
    np.testing.assert_allclose(e, binomial, rtol=0.5)
    # same seed, same numbers; one packing resamples samples
    assert np.array_equal(e, ensemble.density_histogram(v, bins, groups, n_resample=300, seed=4)[2])
    e1 = ensemble.density_histogram(v, bins, None, n_resample=300, seed=4)[2]
    assert np.mean(e1 / binomial) == pytest.approx(1.0, abs=0.1)


def test_pf_features_of_known_laws():
    rng = np.random.default_rng(8)
    f = rng.exponential(2.0, 200_000)  # P(x) = e^-x: P(0) = 1, tail slope -1
    feat = ensemble.pf_features(f)
    assert feat["p0"] == pytest.approx(1.0, abs=0.03)
    assert feat["tail_slope"] == pytest.approx(-1.0, abs=0.02)
    assert feat["peak"] == pytest.approx(0.05)  # no interior peak
    g = rng.gamma(2.0, 0.5, 200_000)  # P(x) = 4x e^-2x: P(0) = 0, mode 0.5
    feat = ensemble.pf_features(g)
    assert feat["p0"] == pytest.approx(0.0, abs=0.05)
    assert feat["peak"] == pytest.approx(0.5, abs=0.11)
    assert ensemble.pf_features(rng.gamma(4.0, 0.25, 200_000))["peak"] == pytest.approx(
        0.75, abs=0.11
    )


def test_dem_summary_recovers_the_paper_laws_and_is_json():
    g, c = synthetic_tables()
    out = ensemble.dem_summary(g, c, n_bootstrap=40, seed=3, min_samples=20)
    text = json.dumps(out, allow_nan=False)  # JSON-able, no NaN anywhere
    assert json.loads(text)["n_packings"] == 6
    assert out["resampled"] == "packings"
    assert out["Z_count"] == {"3": 2400, "4": 3600, "5": 1800, "6": 48}
    assert out["Z_fraction"]["4"] == pytest.approx(3600 / 7848)
    assert out["rattler_fraction"] == pytest.approx(120 / (7848 + 120))
    assert out["mean_Z_nonrattler"] == pytest.approx(
        (3 * 2400 + 4 * 3600 + 5 * 1800 + 6 * 48) / 7848
    )
    for zz in (3, 4, 5):
        sig, bet = out["sigma"][str(zz)], out["beta"][str(zz)]
        assert sig["status"] == "fitted" and sig["paper"] == pytest.approx(1 / zz)
        # within ~3 standard errors (1.5 x the 95% width) of the truth, interval holds estimate
        for e, truth in (
            (sig, 1 / zz),
            (sig["lsq"], 1 / zz),
            (bet, 2 * zz - 4),
            (bet["lsq"], 2 * zz - 4),
        ):
            lo, hi = e["ci95"]
            assert lo <= e["value"] <= hi and abs(e["value"] - truth) <= 1.5 * (hi - lo)
            assert e["value"] == pytest.approx(truth, rel=0.08)
        assert bet["paper"] == 2 * zz - 4
        assert bet["n"] == {3: 2400, 4: 3600, 5: 1800}[zz]
    for q in ("sigma", "beta"):
        e = out[q]["6"]
        assert e["status"] == "not fitted (n = 48)" or e["n"] >= 20
    out2 = ensemble.dem_summary(g, c, n_bootstrap=40, seed=3, min_samples=50)
    assert out2["sigma"]["6"]["status"] == "not fitted (n = 48)"
    assert out2["sigma"]["6"]["value"] is None and out2["beta"]["6"]["ci95"] is None
    assert out["sigma"]["all"]["paper"] == 0.25 and out["beta"]["all"]["paper"] == 5.0
    assert out["sigma"]["all"]["status"] == "fitted"
    pf = out["pf_features"]
    assert pf["n_contacts"] == 7848  # unique rows of non-rattlers only
    assert pf["p0"]["value"] == pytest.approx(1.0, abs=0.15) and pf["p0_positive"]
    assert pf["tail_slope"]["value"] == pytest.approx(-1.0, abs=0.1)
    assert pf["tail_slope"]["ci95"][0] < pf["tail_slope"]["value"] < pf["tail_slope"]["ci95"][1]
    h = out["histograms"]
    assert set(h["P_s"]) == {"all", "3", "4", "5", "6"}
    ps3 = np.array(h["P_s"]["3"]["density"])
    exact = ensemble.ps_density(np.array(h["P_s"]["3"]["centers"]), 1 / 3)
    err = np.array(h["P_s"]["3"]["stderr"])
    busy = exact * 2400 * 0.05 >= 50  # bins with >= 50 expected grains
    assert busy.sum() >= 12 and np.all(err[busy] > 0)
    assert np.mean(np.abs(ps3 - exact)[busy] / err[busy]) < 1.5  # ~0.8 if errors are right
    # same seed, same numbers
    assert (
        json.dumps(
            ensemble.dem_summary(g, c, n_bootstrap=40, seed=3, min_samples=20), allow_nan=False
        )
        == text
    )


def test_dem_summary_with_few_packings_resamples_grains_and_reports_small_populations():
    g, c = synthetic_tables(n_per_seed=(200, 300, 10, 0), n_seeds=2, seed=1)
    out = ensemble.dem_summary(g, c, n_bootstrap=30, seed=0, min_samples=25, histograms=False)
    assert out["resampled"] == "grains" and out["n_packings"] == 2
    assert out["sigma"]["5"]["status"] == "not fitted (n = 20)"
    assert out["beta"]["5"]["value"] is None
    assert out["sigma"]["3"]["status"] == "fitted"
    assert "6" not in out["Z_count"] and "histograms" not in out
    json.dumps(out, allow_nan=False)


def test_populations_count_every_z():
    g = pd.DataFrame(
        {"seed": 1, "grain": range(7), "z": [3, 3, 4, 4, 4, 7, 1], "rattler": [False] * 6 + [True]}
    )
    p = ensemble.populations(g)
    assert p["Z_count"] == {"3": 2, "4": 3, "7": 1}
    assert p["Z_fraction"]["4"] == pytest.approx(0.5)
    assert p["mean_Z_nonrattler"] == pytest.approx(25 / 6)
    assert p["rattler_fraction"] == pytest.approx(1 / 7)


@pytest.mark.parametrize("min_packings", [5, 10])  # 6 packings: resample packings / grains
def test_bootstrap_from_sufficient_statistics_matches_refitting_samples(min_packings):
    """The fast bootstrap (per-unit sums and fine histograms) against the reference path that
    refits every replicate from its samples, on the same multiplicities: ML and moment
    estimates equal to rounding; histogram-based interval ends within 2% of the width."""
    from edwards.stats import bootstrap, fits

    g, _ = synthetic_tables(n_per_seed=(100, 150, 80, 8))
    g = g[~g.rattler]
    seeds = np.unique(g.seed)
    by_packing = seeds.size >= min_packings
    codes = np.searchsorted(seeds, g.seed) if by_packing else np.arange(len(g))
    n_units = seeds.size if by_packing else len(g)
    draws = bootstrap.draw(n_units, n_units, 60, np.random.default_rng(3), by_packing)
    for zz in (3, 4, 5):
        m = (g.z == zz).to_numpy()
        s, t = g.s.to_numpy()[m], g.t.to_numpy()[m]
        fast = bootstrap.population_replicates(
            bootstrap.population_units(s, t, codes[m], n_units, by_packing), draws.grains
        )
        raw = bootstrap.raw_population_replicates(s, t, codes[m], draws.grains)
        for k in ("sigma_mle", "sigma_sd", "beta_mle", "beta_moments"):
            np.testing.assert_allclose(fast[k], raw[k], rtol=1e-9, err_msg=k)
        # the s histogram is exact: sigma lsq equal to the minimiser's precision
        np.testing.assert_allclose(fast["sigma_lsq"], raw["sigma_lsq"], rtol=1e-6)
        for est in fits.BETA_ESTIMATORS:
            a, b = (np.nanpercentile(x[f"beta_{est}"], [2.5, 97.5]) for x in (fast, raw))
            assert np.all(np.abs(a - b) <= 0.02 * (b[1] - b[0])), (zz, est, a, b)


def test_dem_summary_carries_every_estimator_and_both_sigmas():
    g, c = synthetic_tables()
    out = ensemble.dem_summary(g, c, n_bootstrap=50, seed=1, min_samples=50, histograms=False)
    assert out["format_version"] == ensemble.DEM_FITS_VERSION == 2
    for key in ("all", "3", "4", "5", "6"):
        for q, names in (
            ("sigma", ("mle", "lsq", "sd")),
            ("beta", ("mle", "moments", "lsq", "lsq_log", "tail")),
        ):
            ests = out[q][key]["estimators"]
            assert set(ests) == set(names)
            for e in ests.values():
                assert set(e) == {"value", "ci95", "n", "status"}
                assert (e["value"] is None) == (e["status"] != "fitted")
                assert (e["ci95"] is None) or e["status"] == "fitted"
        assert out["sigma_sd"][key]["value"] == out["sigma"][key]["estimators"]["sd"]["value"]
    for zz in (3, 4, 5):
        sd = out["sigma_sd"][str(zz)]
        assert sd["status"] == "fitted" and sd["ci95"][0] < sd["value"] < sd["ci95"][1]
        # sigma_form = 1/Z by construction; the sd of that form is smaller
        assert sd["value"] < out["sigma"][str(zz)]["value"]
    assert out["sigma_sd"]["6"]["status"] == "not fitted (n = 48)"
