"""Numerical stability at the extremes: a valid result or a clear refusal, never NaN, Inf, a
hang or a crash.

This module gathers the extremes that no other module covers (the others: N = 2 and 3,
monodisperse and ratio 3, p = 1e-2, the refusals of bad DEM arguments and dt_max near the
limit in test_dem_protocol.py; every bad scene value and the precision floor in
test_config.py; singular fabrics in test_transport.py). Here: p = 1e-7 (with a tolerance
above the float64 floor) and p at the model limit 0.05, scene-level refusals of p = 1e-1 and
of a tolerance below the floor (with the value that would work), N at the scene level (the
boundary layer must leave grains to fit), dt_max just above the stability limit,
monodisperse packings' floor, nearly collinear fabrics, Z populations of 0, 1 and 5 grains,
histograms with empty bins, fits on a handful of samples.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from edwards import dem
from edwards.stats import ensemble
from edwards import transport as tr
from edwards.pipeline.config import (
    DT_STABILITY_LIMIT,
    PRESSURE_MAX,
    ConfigError,
    check_scene,
    precision_floor,
)
from helpers import synthetic_tables

DEG = np.pi / 180
SCENE = dict(
    n_grains=17000,
    diameter_min=1.0,
    diameter_max=1.5,
    seeds=[1],
    pressure=1e-4,
    force_tolerance=1e-9,
    pressure_tolerance=1e-6,
    boundary_width=4.0,
    loadings=["isotropic"],
)


def scene(**kw):
    s = copy.deepcopy(SCENE)
    s.update(kw)
    return s


def assert_blocked(res, ftol, p):
    pk, a = res.packing, res.packing.attrs
    assert a["max_force_ratio"] <= ftol
    assert abs(a["pressure"] / p - 1) <= 1e-6
    for arr in (pk.positions, pk.radii, pk.contact_force, pk.residual_force):
        assert np.all(np.isfinite(arr))
    assert np.all(np.abs(pk.positions) < pk.walls[1])
    assert res.eigenvalues.size and res.eigenvalues[0] > 0  # mechanically stable


# ----------------------------------------------------------------------------- pressure
def test_pressure_1e7_is_reached_above_the_float64_floor():
    n, p = 60, 1e-7
    floor = precision_floor(n, p, 1.0, 1.5)
    assert 1e-9 < floor < 1e-6
    ftol = 3 * floor
    res = dem.pack(n, 1.0, 1.5, p, 3, force_tolerance=ftol)
    assert_blocked(res, ftol, p)
    # overlaps ~ p <d>: the grains are rigid to 1e-7
    assert np.mean(res.packing.contact_overlap) < 10 * p * 1.25


def test_pressure_at_the_model_limit_is_valid_and_beyond_is_refused():
    res = dem.pack(80, 1.0, 1.5, PRESSURE_MAX, 2)
    assert_blocked(res, 1e-9, PRESSURE_MAX)
    # mean overlap ~ 5% of a diameter: the edge of linear springs standing for rigid grains
    rel = np.mean(res.packing.contact_overlap) / np.mean(2 * res.packing.radii)
    assert 0.01 < rel < 0.1
    with pytest.raises(ConfigError, match=r"pressure = 0\.1 exceeds 0\.05"):
        check_scene("x", scene(pressure=0.1))
    with pytest.raises(ValueError, match="pressure = 0.1"):
        dem.pack(80, 1.0, 1.5, 0.1, 2)


def test_tolerance_below_the_floor_is_refused_with_the_value_that_works():
    floor = f"{precision_floor(1000, 1e-7, 1.0, 1.5):.1e}"
    with pytest.raises(
        ConfigError,
        match=rf"force_tolerance = 1e-09 .* floor ~{floor} .* "
        rf"pressure = 1e-07.*at least {floor}",
    ):
        check_scene("x", scene(n_grains=1000, pressure=1e-7))
    check_scene("x", scene(n_grains=1000, pressure=1e-7, force_tolerance=3e-7))
    # the paper scene sits just above its floor, p = 1e-5 just below
    check_scene("paper", scene())
    with pytest.raises(ConfigError, match="5.6e-09"):
        check_scene("x", scene(pressure=1e-5))


# ----------------------------------------------------------------------------- grains, dt
@pytest.mark.parametrize("n", [2, 3, 5, 12])
def test_n_from_two_up_is_accepted_without_a_boundary_layer_and_one_refused(n):
    check_scene("x", scene(n_grains=n, boundary_width=0.0))
    with pytest.raises(ConfigError, match="n_grains = 1"):
        check_scene("x", scene(n_grains=1))


@pytest.mark.parametrize("n", [5, 12])
def test_few_grains_give_blocked_packings(n):
    assert_blocked(dem.pack(n, 1.0, 1.5, 1e-4, 11), 1e-9, 1e-4)


def test_monodisperse_and_ratio_3_floors_are_finite_and_accepted():
    for dmax in (1.0, 3.0):
        f = precision_floor(17000, 1e-4, 1.0, dmax)
        assert math.isfinite(f) and 0 < f < 1e-9
        check_scene("x", scene(diameter_max=dmax))


def test_time_step_just_above_the_stability_limit_is_refused():
    dt = 1.001 * DT_STABILITY_LIMIT
    with pytest.raises(ValueError, match="dt_max"):
        dem.pack(50, 1.0, 1.5, 1e-3, 1, dt_max=dt)
    with pytest.raises(ConfigError, match=r"dem\.dt_max = 0\.57"):
        check_scene("x", scene(), dem={"dt_max": dt})
    check_scene("x", scene(), dem={"dt_max": 0.999 * DT_STABILITY_LIMIT})


# ----------------------------------------------------------------------------- fabrics
@pytest.mark.parametrize("eps", [1e-12, 1e-9, 1e-6, 1e-3])
def test_nearly_collinear_fabrics_are_finite_or_dropped(eps):
    base = (
        np.array(
            [
                [0.0, 90.0, 180.0, 270.0],  # square, two diametric pairs
                [0.0, 60.0, 180.0, 240.0],  # two diametric pairs at 60 deg
                [0.0, 0.0, 180.0, 180.0],  # all four on one line
                [0.0, 120.0, 240.0, 240.0],
            ]
        )
        * DEG
    )
    theta = base + eps * np.array([[0, 1, -1, 1], [1, 0, 1, -1], [0, 1, 0, -1], [0, 1, -1, 1]])
    rf, rs, n = tr.stable_rays(theta)
    assert np.all(np.isfinite(rf)) and np.all(np.isfinite(rs))
    assert np.all(rf >= -1e-12) and np.all(np.abs(rs) <= 1)
    for i in np.flatnonzero(n > 0):
        for r in rf[i]:
            assert abs(np.sum(r * np.cos(theta[i]))) < 1e-6
            assert abs(np.sum(r * np.sin(theta[i]))) < 1e-6
    res = tr.solve(np.repeat(theta, 30, axis=0), 1.0, n_loads=8, max_iterations=10)
    for arr in (res.P_f, res.P_s, res.P_t, res.P_ftheta):
        assert np.all(np.isfinite(arr))
    # a fit is finite or explicitly not fitted (here <s^2> can exceed what the P_s form reaches)
    for name in ("sigma_mle", "beta_lsq_log"):
        q, est = name.split("_", 1)
        v = getattr(res, q)[est]
        assert np.isfinite(v) or (np.isnan(v) and res.fit_status[name].startswith("not fitted"))
    assert res.n_fabrics + res.n_fabrics_dropped == theta.shape[0] * 30


# ----------------------------------------------------------------------------- statistics
def test_z_populations_of_0_1_and_5_grains_are_reported_not_invented():
    # per packing: 300 Z = 3, 400 Z = 4, 5 Z = 5 (one packing: 5 grains), no Z = 6
    g, c = synthetic_tables(n_per_seed=(300, 400, 5, 0), n_seeds=1, seed=2)
    # and one packing where Z = 5 has exactly 1 grain
    g1, c1 = synthetic_tables(n_per_seed=(300, 400, 1, 0), n_seeds=1, seed=3)
    for gg, cc, n5 in ((g, c, 5), (g1, c1, 1)):
        out = ensemble.dem_summary(gg, cc, n_bootstrap=20, min_samples=20)
        json.dumps(out, allow_nan=False)
        assert out["sigma"]["5"]["n"] == n5
        assert out["sigma"]["5"]["value"] is None
        assert out["sigma"]["5"]["status"] == f"not fitted (n = {n5})"
        assert out["sigma"]["4"]["status"] == "fitted"
        assert "6" not in out["sigma"]
    # with min_samples = 2 the 5-grain population is fitted (or refused by the likelihood),
    # never NaN
    out = ensemble.dem_summary(g, c, n_bootstrap=20, min_samples=2)
    text = json.dumps(out, allow_nan=False)
    assert "NaN" not in text
    e = out["sigma"]["5"]
    assert (e["value"] is None) == (e["status"] != "fitted")
    # no grain with Z = 5 at all
    g0 = g.loc[g["z"] != 5]
    out = ensemble.dem_summary(g0, c.loc[c["grain"].isin(g0["grain"])], n_bootstrap=10)
    assert out["sigma"]["5"]["n"] == 0 and out["sigma"]["5"]["value"] is None
    json.dumps(out, allow_nan=False)


def test_histograms_with_empty_bins_and_no_samples():
    bins = np.linspace(0.0, 1.0, 11)
    v = np.full(50, 0.05)  # every sample in the first bin
    c, d, e = ensemble.density_histogram(v, bins, n_resample=20)
    assert d[0] == pytest.approx(10.0) and np.all(d[1:] == 0)
    assert np.all(np.isfinite(e)) and np.all(e == 0)
    c, d, e = ensemble.density_histogram(np.array([np.nan, np.inf]), bins, n_resample=20)
    assert np.all(d == 0) and np.all(e == 0)
    c, d, e = ensemble.density_histogram(np.array([5.0, -1.0]), bins, n_resample=20)
    assert np.all(d == 0) and np.all(np.isfinite(e))  # outside the range


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_fits_on_a_handful_of_samples_are_finite_or_nan(n):
    rng = np.random.default_rng(n)
    s = rng.uniform(-0.3, 0.3, n)
    t = rng.gamma(4.0, 0.25, n)
    for v, lo, hi in (
        (ensemble.fit_sigma_mle(s), *ensemble.SIGMA_BOUNDS),
        (ensemble.fit_beta_mle(t), *ensemble.BETA_BOUNDS),
        (ensemble.fit_sigma_lsq(s), *ensemble.SIGMA_BOUNDS),
        (ensemble.fit_beta_lsq(t), *ensemble.BETA_BOUNDS),
    ):
        assert np.isnan(v) or lo <= v <= hi
        assert not np.isinf(v)
    # identical loads: no finite beta maximises the likelihood -> NaN, not Inf
    assert np.isnan(ensemble.fit_beta_mle(np.full(n, 2.0)))
    est, ci = ensemble.bootstrap_interval(t, ensemble.fit_beta_mle, n_bootstrap=20)
    assert (np.isnan(est) or np.isfinite(est)) and (ci is None or np.all(np.isfinite(ci)))
