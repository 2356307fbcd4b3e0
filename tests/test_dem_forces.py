"""Tests of edwards.dem.forces and .neighbours: forces, stresses, contact list, Verlet list and
Hessian of the one kernel, square and rectangular cells, against O(N^2) brute force."""

from __future__ import annotations

import numpy as np
import pytest

from dem_reference import brute_force, brute_force_rect, random_overlapping
from edwards import dem
from edwards.dem import Cell


def _in_cell(n, seed, aspect):
    """random_overlapping stretched to hx / hy = aspect at the same area."""
    x, r, h = random_overlapping(n, seed)
    a = np.sqrt(aspect)
    return x * [a, 1 / a], r, Cell(h * a, h / a)


@pytest.mark.parametrize("n,seed", [(2, 0), (7, 1), (60, 2), (300, 3)])
def test_forces_and_pressure_match_brute_force_in_a_square(n, seed):
    x, r, h = random_overlapping(n, seed)
    bal = dem.net_forces(x, r, Cell.square(h))
    f_ref, P_ref = brute_force(x, r, h)
    scale = np.abs(f_ref).max()
    assert np.abs(bal.forces - f_ref).max() <= 1e-12 * scale
    assert bal.pressure == pytest.approx(P_ref, rel=1e-12)
    assert bal.max_force == pytest.approx(np.linalg.norm(f_ref, axis=1).max(), rel=1e-12)


@pytest.mark.parametrize(
    "n,seed,aspect", [(7, 1, 1.3), (60, 2, 0.7), (300, 3, 1.1), (300, 4, 2.0), (300, 5, 1.0)]
)
def test_forces_and_stress_match_brute_force_in_a_rectangle(n, seed, aspect):
    x, r, cell = _in_cell(n, seed, aspect)
    bal = dem.net_forces(x, r, cell)
    f_ref, s_ref = brute_force_rect(x, r, cell.hx, cell.hy)
    assert np.abs(bal.forces - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    assert (bal.stress_xx, bal.stress_yy) == pytest.approx((s_ref[0], s_ref[1]), rel=1e-12)
    c = dem.contact_list(x, r, cell)
    assert dem.stress_tensor(c, cell.area) == pytest.approx(s_ref, rel=1e-12, abs=1e-15)
    # Newton's third law: the pair forces cancel, so the total is the walls' force alone
    wall = c.j < 0
    fw = (-c.overlap[wall, None] * c.normal[wall]).sum(axis=0)
    assert bal.forces.sum(axis=0) == pytest.approx(fw, abs=1e-12 * np.abs(f_ref).max())


@pytest.mark.parametrize("aspect", [1.0, 2.0, 0.3])
def test_verlet_list_holds_every_pair_within_the_cutoff(aspect):
    """The cell-list grid (nx x ny rectangles) finds exactly the brute-force pairs and wall
    candidates, in a square and in elongated cells."""
    x, r, cell = _in_cell(400, 7, aspect)
    skin = 0.3
    nl = dem.NeighbourList.build(x, r, cell, skin, capacity=8)  # grown until it fits
    got = set(zip(nl.i[: nl.pairs].tolist(), nl.j[: nl.pairs].tolist()))
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    i, j = np.nonzero(np.triu(d < r[:, None] + r[None] + skin, 1))
    assert got == set(zip(i.tolist(), j.tolist()))
    near = (np.abs(x[:, 0]) > cell.hx - r - skin) | (np.abs(x[:, 1]) > cell.hy - r - skin)
    assert list(nl.wall[: nl.wall[-1]]) == list(np.flatnonzero(near))


def test_contact_list_newtons_third_law_and_angles():
    x, r, h = random_overlapping(200, 4)
    c = dem.contact_list(x, r, Cell.square(h))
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


@pytest.mark.parametrize("aspect", [1.0, 1.6])
def test_hessian_matches_finite_differences_of_forces(aspect):
    x, r, cell = _in_cell(40, 5, aspect)
    H = dem.hessian(x, r, cell).toarray()
    assert np.allclose(H, H.T, atol=1e-14)
    eps = 1e-7
    num = np.zeros_like(H)
    for a in range(x.size):
        xp = x.copy().reshape(-1)
        xm = x.copy().reshape(-1)
        xp[a] += eps
        xm[a] -= eps
        fp = dem.net_forces(xp.reshape(-1, 2), r, cell).forces.reshape(-1)
        fm = dem.net_forces(xm.reshape(-1, 2), r, cell).forces.reshape(-1)
        num[:, a] = -(fp - fm) / (2 * eps)
    assert np.abs(H - num).max() < 1e-6
