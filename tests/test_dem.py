"""Tests of the DEM engine (edwards.dem): forces, pressure, blocked packings, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from edwards import dem
from edwards.config import DT_STABILITY_LIMIT


def brute_force(x, r, h, k=1.0):
    """O(N^2) reference: net forces (N, 2) and virial pressure, walls at +-h."""
    n = x.shape[0]
    f = np.zeros((n, 2))
    vir = 0.0
    for i in range(n):
        for j in range(i + 1, n):
            d = np.linalg.norm(x[i] - x[j])
            ov = r[i] + r[j] - d
            if ov > 0:
                fij = k * ov * (x[i] - x[j]) / d
                f[i] += fij
                f[j] -= fij
                vir += k * ov * d
        for axis in range(2):
            for sign in (-1.0, 1.0):
                gap = h - sign * x[i, axis]
                if gap < r[i]:
                    f[i, axis] -= sign * k * (r[i] - gap)
                    vir += k * (r[i] - gap) * gap
    return f, vir / (2 * (2 * h) ** 2)


def random_overlapping(n, seed, phi=0.9):
    """Random centres in the cell with radii in [0.5, 0.75]: many overlaps and wall contacts."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.5, 0.75, n)
    h = 0.5 * np.sqrt(np.pi * np.sum(r**2) / phi)
    x = rng.uniform(-h, h, (n, 2))
    return x, r, h


@pytest.mark.parametrize("n,seed", [(2, 0), (7, 1), (60, 2), (300, 3)])
def test_forces_and_pressure_match_brute_force(n, seed):
    x, r, h = random_overlapping(n, seed)
    f, P, fmean, fmax = dem.net_forces(x, r, h)
    f_ref, P_ref = brute_force(x, r, h)
    scale = np.abs(f_ref).max()
    assert np.abs(f - f_ref).max() <= 1e-12 * scale
    assert P == pytest.approx(P_ref, rel=1e-12)
    assert fmax == pytest.approx(np.linalg.norm(f_ref, axis=1).max(), rel=1e-12)


def test_contact_list_newtons_third_law_and_angles():
    x, r, h = random_overlapping(200, 4)
    c = dem.contact_list(x, r, h)
    pair = c.j >= 0
    assert np.all(c.i[pair] < c.j[pair])
    assert np.all(c.overlap > 0)
    # the force on i from each contact, summed with the reaction on j, gives the net forces
    f = np.zeros_like(x)
    np.add.at(f, c.i, -c.overlap[:, None] * c.normal)
    np.add.at(f, c.j[pair], c.overlap[pair, None] * c.normal[pair])
    f_ref, _ = brute_force(x, r, h)
    assert np.abs(f - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    # normals are unit vectors pointing from i to j
    d = x[c.j[pair]] - x[c.i[pair]]
    assert np.allclose(c.normal[pair], d / np.linalg.norm(d, axis=1)[:, None], atol=1e-14)


def test_hessian_matches_finite_differences_of_forces():
    x, r, h = random_overlapping(40, 5)
    H = dem.hessian(x, r, h).toarray()
    assert np.allclose(H, H.T, atol=1e-14)
    eps = 1e-7
    num = np.zeros_like(H)
    for a in range(x.size):
        xp = x.copy().reshape(-1)
        xm = x.copy().reshape(-1)
        xp[a] += eps
        xm[a] -= eps
        fp = dem.net_forces(xp.reshape(-1, 2), r, h)[0].reshape(-1)
        fm = dem.net_forces(xm.reshape(-1, 2), r, h)[0].reshape(-1)
        num[:, a] = -(fp - fm) / (2 * eps)
    assert np.abs(H - num).max() < 1e-6


@pytest.fixture(scope="module")
def small_packing():
    return dem.pack(300, 1.0, 1.5, 1e-3, 11)


def test_small_packing_is_blocked_and_stable(small_packing):
    pk = small_packing.packing
    a = pk.attrs
    assert a["max_force_ratio"] <= 1e-9
    assert abs(a["pressure"] / 1e-3 - 1) <= 1e-6
    # independent check of the criterion from the stored arrays
    f, P = brute_force(pk.positions, pk.radii, pk.walls[1])
    assert np.linalg.norm(f, axis=1).max() <= 1e-9 * a["mean_contact_force"]
    assert P == pytest.approx(a["pressure"], rel=1e-12)
    # Hessian restricted to non-rattlers is positive definite
    assert small_packing.eigenvalues.size > 0 and small_packing.eigenvalues[0] > 0
    # diameters are the drawn ones, within the configured range
    assert pk.radii.min() >= 0.5 and pk.radii.max() <= 0.75
    assert 0.80 < a["packing_fraction"] < 0.86


def test_equilibrium_wall_forces_and_virial(small_packing):
    pk = small_packing.packing
    wall = pk.contact_j < 0
    fw = {w: pk.contact_force[wall & (pk.contact_j == w)].sum() for w in (-1, -2, -3, -4)}
    mean = np.mean(list(fw.values()))
    # total force on the grains vanishes: opposite walls push equally
    assert fw[-1] == pytest.approx(fw[-2], rel=1e-6)
    assert fw[-3] == pytest.approx(fw[-4], rel=1e-6)
    assert np.abs(pk.residual_force.sum(axis=0)).max() <= 1e-9 * mean
    # the virial pressure equals the mean force per length on the walls
    side = pk.walls[1] - pk.walls[0]
    assert pk.attrs["pressure"] == pytest.approx(sum(fw.values()) / (4 * side), rel=1e-8)


def test_rattlers_and_coordination(small_packing):
    pk = small_packing.packing
    nonr = ~pk.rattler
    assert np.all(pk.z[nonr] >= 3)
    # z of non-rattlers counts contacts above threshold with non-rattlers, walls included
    thr = pk.attrs["contact_threshold"]
    keep = pk.contact_overlap > thr
    i, j = pk.contact_i[keep], pk.contact_j[keep]
    ok = ~pk.rattler[i] & ((j < 0) | ~pk.rattler[np.maximum(j, 0)])
    z = np.bincount(i[ok], minlength=pk.n_grains) + np.bincount(j[ok & (j >= 0)],
                                                                minlength=pk.n_grains)
    assert np.array_equal(z[nonr], pk.z[nonr])


def test_same_seed_same_packing_different_seed_different():
    a = dem.pack(120, 1.0, 1.5, 1e-3, 3, certify=False).packing
    b = dem.pack(120, 1.0, 1.5, 1e-3, 3, certify=False).packing
    c = dem.pack(120, 1.0, 1.5, 1e-3, 4, certify=False).packing
    for name in ("positions", "radii", "walls", "residual_force", "contact_force"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.radii, c.radii)


@pytest.mark.parametrize("n,dmin,dmax,p", [
    (2, 1.0, 1.5, 1e-4),     # two discs wedged along a diagonal
    (3, 1.0, 1.5, 1e-4),
    (200, 1.0, 1.0, 1e-4),   # monodisperse (crystallises in patches)
    (200, 1.0, 1.5, 1e-2),   # strongly compressed
    (200, 1.0, 3.0, 1e-4),   # diameter ratio 3
])
def test_extremes_give_valid_blocked_packings(n, dmin, dmax, p):
    res = dem.pack(n, dmin, dmax, p, 7)
    a = res.packing.attrs
    assert a["max_force_ratio"] <= 1e-9
    assert abs(a["pressure"] / p - 1) <= 1e-6
    assert np.all(np.isfinite(res.packing.positions))
    assert np.all(np.abs(res.packing.positions) < res.packing.walls[1])
    assert res.eigenvalues[0] > 0


@pytest.mark.parametrize("kwargs,match", [
    (dict(n_grains=1), "at least 2"),
    (dict(diameter_min=0.0), "diameters"),
    (dict(diameter_min=2.0), "diameters"),
    (dict(pressure=0.0), "pressure"),
    (dict(pressure=0.1), "pressure"),
    (dict(pressure=1e-7), "float64 floor"),
    (dict(dt_max=DT_STABILITY_LIMIT), "dt_max"),
])
def test_bad_arguments_are_refused_before_work(kwargs, match):
    args = dict(n_grains=100, diameter_min=1.0, diameter_max=1.5, pressure=1e-4, seed=0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dem.pack(**args)


def test_time_step_just_below_the_limit_still_converges():
    res = dem.pack(150, 1.0, 1.5, 1e-3, 2, dt_max=0.99 * DT_STABILITY_LIMIT)
    assert res.packing.attrs["max_force_ratio"] <= 1e-9


def test_step_budget_exhaustion_raises():
    with pytest.raises(dem.PackingError, match="max_steps"):
        dem.pack(300, 1.0, 1.5, 1e-4, 1, max_steps=500)


def test_fire_without_newton_reaches_the_same_criterion():
    res = dem.pack(150, 1.0, 1.5, 1e-3, 9, newton=False)
    assert res.packing.attrs["max_force_ratio"] <= 1e-9
    assert res.packing.attrs["newton_steps"] == 0
