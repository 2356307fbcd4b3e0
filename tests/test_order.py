"""Crystallisation diagnostics (edwards.tables.order): exact lattices, disorder, the thresholds."""

from __future__ import annotations

import numpy as np
import pytest

from edwards import dem
from edwards.tables import order


def _lattice_contacts(nx=8, ny=8):
    """A triangular lattice of unit spacing: every nearest-neighbour pair once (i < j)."""
    pts = np.array([(x + 0.5 * (y % 2), y * np.sqrt(3) / 2) for y in range(ny) for x in range(nx)])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    i, j = np.nonzero(np.triu(np.isclose(d, 1.0), 1))
    ang = np.arctan2(*(pts[j] - pts[i])[:, ::-1].T)
    return pts, i, j, ang


def test_a_triangular_lattice_has_psi6_one_and_interior_z6():
    pts, i, j, ang = _lattice_contacts()
    n = len(pts)
    z = np.bincount(np.concatenate([i, j]), minlength=n)
    for rot in (0.0, 0.3):  # any orientation of the lattice
        o = order.crystal_order(i, j, ang + rot, np.ones(i.size), 0.5, np.zeros(n, bool), z)
        assert o["psi6_local"] == pytest.approx(1.0)
        assert o["psi6_global"] == pytest.approx(1.0)
        assert o["z6_fraction"] == pytest.approx(np.mean(z == 6))
    assert order.crystallised(o)


def test_bonds_below_the_threshold_walls_and_rattlers_are_ignored():
    # grain 0: three bonds at 0, 60 and 90 degrees, one wall contact, one uncounted bond
    i = np.array([0, 0, 0, 0, 0])
    j = np.array([1, 2, 3, -1, 4])
    ang = np.deg2rad([0.0, 60.0, 90.0, 180.0, 30.0])
    ov = np.array([1.0, 1.0, 1.0, 1.0, 1e-12])
    rattler = np.array([False, True, True, True, True])
    o = order.crystal_order(i, j, ang, ov, 1e-9, rattler, np.array([4, 1, 1, 1, 0]))
    # |(1 + 1 + e^{i 6 pi/2}) / 3| = |(1 + 1 - 1)/3| = 1/3
    assert o["psi6_local"] == pytest.approx(1 / 3)
    assert o["z6_fraction"] == 0.0


def test_the_paper_packings_are_below_and_a_monodisperse_one_above_the_threshold():
    bi = order.packing_order(dem.pack(200, 1.0, 1.5, 1e-3, 1).packing)
    mono = order.packing_order(dem.pack(200, 1.0, 1.0, 1e-3, 1).packing)
    assert bi["psi6_local"] < order.PSI6_WARN < mono["psi6_local"]
    assert not order.crystallised(bi) and order.crystallised(mono)
