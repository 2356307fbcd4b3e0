"""The stable cone of a Z-contact grain (edwards.transport.cone): Lami rays, the pulling
triangulation against rejection sampling in the force-balance null space, and DEM grains."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from edwards import dem
from edwards.tables.loads import packing_tables
from edwards.transport import cone, fabric_from_tables, stable_rays, synthetic_fabric


def _slice_frame(theta):
    """A point of the t = 1 slice and an orthonormal basis (Z, Z-3) of its directions."""
    A = np.stack([np.cos(theta), np.sin(theta)])
    g = 0.5 * (np.abs(np.cos(theta)) + np.abs(np.sin(theta)))
    N = np.linalg.svd(A)[2][2:].T  # (Z, Z-2): null space of A
    gN = g @ N
    c0 = N @ (gN / (gN @ gN))  # in N with g.f = 1
    D = N @ np.linalg.svd(gN[None, :])[2][1:].T  # (Z, Z-3): in N with g.f = 0
    return c0, D


def _rejection(theta, n, rng):
    """Uniform points of the stable slice by rejection from a box in slice coordinates, the
    acceptance (slice volume estimate) and the box volume."""
    _, rays, valid = cone.lami_rays(theta[None])
    c0, D = _slice_frame(theta)
    y = (rays[0, valid[0]] - c0) @ D  # vertices in slice coordinates
    lo, hi = y.min(0) - 1e-9, y.max(0) + 1e-9
    u = lo + (hi - lo) * rng.uniform(size=(n, D.shape[1]))
    f = c0 + u @ D.T
    keep = f.min(axis=1) >= 0
    return f[keep], keep.mean() * np.prod(hi - lo)


def _fabrics(z, n, rng, sep):
    return synthetic_fabric(n, sep, rng, z=z)


def test_lami_rays_are_balanced_non_negative_and_at_unit_t():
    rng = np.random.default_rng(0)
    for z in (3, 4, 5, 6):
        th = _fabrics(z, 200, rng, 20.0)
        _, rays, valid = cone.lami_rays(th)
        assert valid.any(axis=1).all()
        r = rays[valid]
        thv = np.broadcast_to(th[:, None, :], rays.shape)[valid]
        assert np.abs((r * np.cos(thv)).sum(1)).max() < 1e-12
        assert np.abs((r * np.sin(thv)).sum(1)).max() < 1e-12
        assert r.min() >= 0
        t = 0.5 * (r * (np.abs(np.cos(thv)) + np.abs(np.sin(thv)))).sum(1)
        np.testing.assert_allclose(t, 1.0, rtol=1e-12)


def test_z4_triangulation_is_the_segment_between_the_two_rays():
    th = synthetic_fabric(500, 30.0, np.random.default_rng(1))
    rf, _, n = stable_rays(th)
    simp = cone.simplices(th)
    a, b = simp.vertices[:, 0, 0], simp.vertices[:, 0, 1]
    same = np.abs(a - rf[:, 0]).sum(1) + np.abs(b - rf[:, 1]).sum(1)
    swap = np.abs(a - rf[:, 1]).sum(1) + np.abs(b - rf[:, 0]).sum(1)
    assert np.minimum(same, swap)[n > 0].max() < 1e-12


@pytest.mark.parametrize("z", [5, 6])
def test_triangulation_volume_equals_the_rejection_estimate(z):
    rng = np.random.default_rng(10 + z)
    th = _fabrics(z, 6, rng, 15.0)
    simp = cone.simplices(th)
    for i in range(th.shape[0]):
        pts, vol = _rejection(th[i], 200_000, rng)
        se = vol / np.sqrt(max(len(pts), 1))
        assert abs(simp.volume[i].sum() - vol) < 5 * se + 1e-12, (i, simp.volume[i].sum(), vol)


@pytest.mark.parametrize("z", [5, 6])
def test_slice_samples_are_uniform_in_the_lebesgue_measure(z):
    """Every force component's distribution under the triangulation's sampler equals that of
    rejection sampling in the null space (two-sample KS, fixed seeds)."""
    rng = np.random.default_rng(20 + z)
    th = _fabrics(z, 4, rng, 15.0)
    simp = cone.simplices(th)
    for i in range(th.shape[0]):
        ref, _ = _rejection(th[i], 300_000, rng)
        one = cone.Simplices(
            simp.vertices[i : i + 1], simp.volume[i : i + 1], simp.n_rays[i : i + 1]
        )
        x = cone.sample_slice(one, rng.uniform(size=(1, 20_000)), rng)[0]
        assert len(ref) > 2000
        for g in range(z):
            p = stats.ks_2samp(ref[:, g], x[:, g]).pvalue
            assert p > 1e-4, (i, g, p)
        assert cone.in_cone(np.repeat(th[i : i + 1], 50, 0), x[:50]).all()


def test_a_point_outside_the_cone_is_refused():
    th = _fabrics(5, 50, np.random.default_rng(3), 20.0)
    simp = cone.simplices(th)
    big = simp.volume.argmax(axis=1)
    inside = simp.vertices[np.arange(50), big].mean(axis=1)  # the largest simplex's centroid
    assert cone.in_cone(th, inside).all()
    out = inside.copy()
    out[:, 0] = -0.1  # a tensile contact
    assert not cone.in_cone(th, out).any()
    bent = inside + 0.2 * np.eye(5)[None, 1]  # out of force balance
    assert not cone.in_cone(th, bent).any()


@pytest.fixture(scope="module")
def dem_tables():
    res = dem.pack(600, 1.0, 1.5, 1e-3, 7)
    g, c = packing_tables(res.packing, 2.0)
    return pd.DataFrame(g), pd.DataFrame(c)


def _grain_forces(grains, contacts, z):
    sel = grains.loc[(grains["z"] == z) & ~grains["rattler"], ["seed", "grain", "s"]]
    c = contacts.merge(sel, on=["seed", "grain"]).sort_values(
        ["seed", "grain", "angle"], kind="mergesort"
    )
    th = np.mod(c["angle"].to_numpy().reshape(-1, z), 2 * np.pi)
    f = c["force"].to_numpy().reshape(-1, z)
    o = np.argsort(th, axis=1)
    s = c.groupby(["seed", "grain"], sort=True)["s"].first().to_numpy()
    return np.take_along_axis(th, o, 1), np.take_along_axis(f, o, 1), s


def test_every_dem_grain_force_lies_in_its_own_stable_cone(dem_tables):
    grains, contacts = dem_tables
    seen = 0
    for z in (3, 4, 5, 6):
        th, f, _ = _grain_forces(grains, contacts, z)
        if th.shape[0] == 0:
            continue
        assert np.array_equal(th, fabric_from_tables(grains, contacts, z=z))
        assert cone.in_cone(th, f, tol=1e-6).all(), z
        seen += th.shape[0]
    assert seen > 200


def test_dem_z3_grains_have_the_lami_s_of_their_contact_angles(dem_tables):
    grains, contacts = dem_tables
    th, _, s = _grain_forces(grains, contacts, 3)
    assert th.shape[0] >= 10
    _, rays, valid = cone.lami_rays(th)
    assert valid[:, 0].all()
    s_lami = (rays[:, 0] * np.abs(np.cos(th))).sum(1) - 1.0  # 2 w_x - 1 at t = 1
    np.testing.assert_allclose(s_lami, s, atol=1e-7)
