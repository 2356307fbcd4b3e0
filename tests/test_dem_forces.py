"""Tests of edwards.dem.forces: forces, pressure, contact list and Hessian against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from dem_reference import brute_force, random_overlapping
from edwards import dem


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
