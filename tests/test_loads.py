"""Cartesian loads (eq. 1), the boundary layer and the grain/contact tables of one packing.

``make_packing`` (also used by test_tables.py and test_rule_tables.py) builds a geometrically
consistent packing without the DEM engine: discs on a jittered lattice, every overlapping pair
a contact with force = overlap (k = 1), rattlers removed iteratively as the engine documents.
"""

from __future__ import annotations

import numpy as np
import pytest

from edwards.tables.loads import (
    BoundaryLayerError,
    cartesian_loads,
    interior_mask,
    packing_tables,
    shape_variables,
    wrap_angle,
)
from edwards.formats.packing import ATTRS, Packing, PackingFormatError
from helpers import THRESHOLD, geometry_packing, make_packing


def square_fabric(a, b):
    """Grain 0 at the origin touched at 0, 90, 180, 270 degrees with forces a, b, a, b."""
    forces = np.array([a, b, a, b], float)
    ang = np.array([0.0, 0.5, 1.0, -0.5]) * np.pi
    pos = np.vstack([[0.0, 0.0], np.stack([np.cos(ang), np.sin(ang)], 1) * (1.0 - forces)[:, None]])
    attrs = {k: 0.0 for k in ATTRS if k != "format_version"}
    attrs.update(seed=7, n_grains=5, protocol="test", contact_threshold=THRESHOLD)
    return Packing(
        positions=pos,
        radii=np.full(5, 0.5),
        walls=np.array([-20.0, 20, -20, 20]),
        residual_force=np.zeros((5, 2)),
        z=np.array([4, 1, 1, 1, 1], np.int32),
        rattler=np.zeros(5, bool),
        contact_i=np.zeros(4, np.int64),
        contact_j=np.arange(1, 5, dtype=np.int64),
        contact_overlap=forces.copy(),
        contact_force=forces,
        contact_angle=wrap_angle(ang),
        attrs=attrs,
    )


@pytest.mark.parametrize("a, b", [(0.3, 0.1), (0.05, 0.2), (0.1, 0.1)])
def test_square_fabric_gives_wx_a_wy_b(a, b):
    g, c = packing_tables(square_fabric(a, b), 4.0)
    row = {k: v[g["grain"] == 0][0] for k, v in g.items()}
    assert row["w_x"] == pytest.approx(a, rel=1e-12)
    assert row["w_y"] == pytest.approx(b, rel=1e-12)
    assert row["t"] == pytest.approx(a + b)
    assert row["s"] == pytest.approx((a - b) / (a + b))
    assert row["z"] == 4
    mine = c["grain"] == 0
    np.testing.assert_allclose(
        np.sort(c["angle"][mine]), [-np.pi / 2, 0, np.pi / 2, np.pi], atol=1e-15
    )
    np.testing.assert_allclose(np.sort(c["f_x"][mine]), np.sort([a, a, 0, 0]), atol=1e-15)
    # the neighbours see the contact from the other side: angle + pi, same force
    for k, phi in zip(range(1, 5), [np.pi, -np.pi / 2, 0.0, np.pi / 2]):
        r = c["grain"] == k
        assert c["other"][r].tolist() == [0]
        assert c["angle"][r][0] == pytest.approx(phi, abs=1e-15)
    # each of the 4 contacts is unique exactly once (on grain 0's side, the lower index)
    assert c["unique"].sum() == 4 and c["unique"][mine].all()


def test_cartesian_loads_vectorised_matches_eq1():
    rng = np.random.default_rng(3)
    grain = rng.integers(0, 6, 40)
    f = rng.exponential(1.0, 40)
    a = rng.uniform(-np.pi, np.pi, 40)
    w_x, w_y = cartesian_loads(grain, f, a, 8)
    for k in range(8):
        m = grain == k
        assert w_x[k] == pytest.approx(0.5 * np.sum(f[m] * np.abs(np.cos(a[m]))), abs=1e-14)
        assert w_y[k] == pytest.approx(0.5 * np.sum(f[m] * np.abs(np.sin(a[m]))), abs=1e-14)
    t, s = shape_variables(w_x, w_y)
    assert np.isnan(s[7]) and t[7] == 0  # grain without contacts
    assert np.all(np.abs(s[:6]) <= 1)


def test_grain_exactly_at_the_width_is_dropped():
    walls = [-10.0, 10.0, -10.0, 10.0]
    width = 4.0
    pos = np.array(
        [[-6.0, 0.0], [-5.999, 0.0], [6.0, 0.0], [0.0, 6.0 - 1e-9], [0.0, -6.0], [0.0, 0.0]]
    )
    assert interior_mask(pos, walls, width).tolist() == [False, True, False, True, False, True]
    # through the tables: mean diameter 1.0, width 4 diameters, same decision
    p = geometry_packing(pos, np.full(len(pos), 0.5), walls)
    g, _ = packing_tables(p, 4.0)
    assert g["grain"].tolist() == [1, 3, 5]


def test_width_uses_mean_diameter_of_the_packing():
    # diameters 1 and 3: mean 2, so 2 "diameters" are 4 length units
    pos = np.array([[-5.9, 0.0], [-6.1, 3.0], [0.0, 0.0]])
    p = geometry_packing(pos, np.array([0.5, 1.5, 1.0]), [-10, 10, -10, 10])
    g, _ = packing_tables(p, 2.0)
    assert g["grain"].tolist() == [0, 2]


def test_boundary_layer_leaving_no_grains_is_refused():
    p = make_packing(n_side=6)
    with pytest.raises(BoundaryLayerError, match=r"4 mean diameters.*6 x 6 cell"):
        packing_tables(p, 4.0, source="seed1.h5")


def _transformed(p: Packing, matrix) -> Packing:
    m = np.asarray(matrix, float)
    pos = p.positions @ m.T
    half = p.walls[1]
    return geometry_packing(pos, p.radii, [-half, half, -half, half], seed=p.attrs["seed"])


@pytest.mark.parametrize(
    "matrix, sign, swap",
    [
        ([[-1, 0], [0, 1]], 1, False),  # mirror x -> -x: w_x, w_y and s unchanged
        ([[1, 0], [0, -1]], 1, False),  # mirror y -> -y
        ([[0, -1], [1, 0]], -1, True),  # rotation by 90 degrees: w_x <-> w_y, s -> -s
    ],
)
def test_mirror_and_rotation_symmetries_of_s(matrix, sign, swap):
    p = make_packing(n_side=16, seed=5)
    g0, c0 = packing_tables(p, 2.0)
    g1, c1 = packing_tables(_transformed(p, matrix), 2.0)
    assert g0["grain"].tolist() == g1["grain"].tolist()
    np.testing.assert_array_equal(g0["z"], g1["z"])
    ok = np.isfinite(g0["s"])
    assert ok.sum() > 50
    np.testing.assert_allclose(g1["s"][ok], sign * g0["s"][ok], atol=1e-9)
    np.testing.assert_allclose(g1["w_x"], g0["w_y"] if swap else g0["w_x"], atol=1e-12)
    np.testing.assert_allclose(g1["t"], g0["t"], rtol=1e-9)
    assert len(c0["grain"]) == len(c1["grain"])


def test_rows_follow_the_rattler_rule_and_match_z():
    p = make_packing(n_side=20, seed=2)
    assert 0 < p.rattler.sum() < p.n_grains
    g, c = packing_tables(p, 2.0)
    rows = np.bincount(c["grain"], minlength=p.n_grains)[g["grain"]]
    np.testing.assert_array_equal(rows, g["z"])
    nonratt_rows = ~p.rattler[c["grain"]]
    other = c["other"]
    assert not np.any(nonratt_rows & (other >= 0) & p.rattler[np.maximum(other, 0)])
    # the Z spread of the paper: several populations among non-rattlers
    assert len(np.unique(g["z"][~g["rattler"]])) >= 3
    assert np.all((c["angle"] > -np.pi) & (c["angle"] <= np.pi))
    np.testing.assert_allclose(c["f_x"], c["force"] * np.abs(np.cos(c["angle"])))
    np.testing.assert_allclose(c["f_y"], c["force"] * np.abs(np.sin(c["angle"])))
    # w from all rows of the grain (eq. 1)
    w_x, _ = cartesian_loads(c["grain"], c["force"], c["angle"], p.n_grains)
    np.testing.assert_allclose(g["w_x"], w_x[g["grain"]])


def test_unique_marks_each_contact_once():
    p = make_packing(n_side=20, seed=4)
    g, c = packing_tables(p, 2.0)
    lo = np.minimum(c["grain"], np.where(c["other"] < 0, c["grain"], c["other"]))
    hi = np.where(c["other"] < 0, c["other"], np.maximum(c["grain"], c["other"]))
    key = lo * 10_000 + hi
    keys, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    per_key = np.bincount(inv, weights=c["unique"].astype(float))
    np.testing.assert_array_equal(per_key, 1.0)  # exactly one unique row per contact
    assert (counts == 2).sum() > 100  # many contacts have both rows
    # a contact with a dropped grain appears once, and is unique
    kept = np.zeros(p.n_grains, bool)
    kept[g["grain"]] = True
    to_dropped = (c["other"] >= 0) & ~kept[np.maximum(c["other"], 0)]
    assert to_dropped.any() and c["unique"][to_dropped].all()


def test_z_disagreeing_with_the_contacts_is_refused():
    p = make_packing(n_side=16, seed=3)
    g, _ = packing_tables(p, 2.0)
    k = int(g["grain"][len(g["grain"]) // 2])
    p.z[k] += 1
    with pytest.raises(PackingFormatError, match=rf"seed3\.h5: dataset 'z' says grain {k}"):
        packing_tables(p, 2.0, source="seed3.h5")


def test_bad_contact_list_is_refused_naming_the_field():
    p = make_packing(n_side=8)
    p.contact_j[0] = p.contact_i[0]
    with pytest.raises(PackingFormatError, match=r"bad\.h5: dataset 'contacts/j' row 0"):
        packing_tables(p, 0.5, source="bad.h5")
    p = make_packing(n_side=8)
    del p.attrs["contact_threshold"]
    with pytest.raises(PackingFormatError, match="contact_threshold"):
        packing_tables(p, 0.5, source="bad.h5")


def test_same_packing_same_tables():
    a = packing_tables(make_packing(seed=9), 2.0)
    b = packing_tables(make_packing(seed=9), 2.0)
    for ta, tb in zip(a, b):
        for k in ta:
            np.testing.assert_array_equal(ta[k], tb[k])
