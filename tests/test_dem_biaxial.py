"""Tests of the biaxial loading of the DEM (edwards.dem.cell.Barostat with a free aspect): the
stress-controlled cell of two side lengths, its stress tensor and Newton polish, and the
isotropic loading (aspect frozen) of the same driver."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import scipy.sparse as sp

from dem_reference import brute_force_rect, random_overlapping
from edwards import dem
from edwards.pipeline.config import DEM_KEYS, ConfigError, check_config, check_scene, reuse_keys
from edwards.dem import Cell, Barostat, contact_list, net_forces, stress_targets
from edwards.dem.newton import bordered_system
from edwards.figures.plots import network_window
from edwards.tables.loads import interior_mask
from edwards.tables.order import packing_order
from edwards.formats.packing import read_packing, write_packing
from make_isotropic_reference import ARGS as REFERENCE_ARGS
from make_isotropic_reference import PATH as REFERENCE_PATH
from helpers import load_config

RATIO = 1.1


@pytest.fixture(scope="module")
def biaxial():
    return dem.pack(300, 1.0, 1.5, 1e-3, 4, stress_ratio=RATIO)


def test_the_reference_packing_is_reproduced_bit_for_bit():
    # a regression pin of the whole protocol (regenerated on purpose only:
    # tests/make_isotropic_reference.py)
    ref = np.load(REFERENCE_PATH)
    pk = dem.pack(*REFERENCE_ARGS, stress_ratio=1.0).packing
    for name in (
        "positions",
        "radii",
        "walls",
        "residual_force",
        "contact_i",
        "contact_j",
        "contact_overlap",
    ):
        assert np.array_equal(getattr(pk, name), ref[name]), name
    assert pk.attrs["fire_steps"] == int(ref["fire_steps"])
    assert pk.attrs["pressure"] == float(ref["pressure"])
    # the isotropic loading keeps the square exactly; the stress tensor's trace is 2P
    a = pk.attrs
    assert pk.walls[1] == pk.walls[3] == -pk.walls[0] == -pk.walls[2]
    assert a["stress_ratio_target"] == 1.0
    assert 0.5 * (a["stress_xx"] + a["stress_yy"]) == pytest.approx(a["pressure"], rel=1e-12)


@pytest.mark.parametrize("free", [False, True])
def test_bordered_system_matches_finite_differences(free):
    """The Newton matrix of either loading is the Jacobian of its residual (forces and the
    loading's stress rows B^T (S - tA) / A0) in the positions and the walls' log-strains u."""
    x, r, h = random_overlapping(40, 5)
    cell = Cell(1.1 * h, h / 1.1)
    loading = Barostat(1.5e-2, 2.0, True) if free else Barostat.isotropic(1.5e-2)
    B = loading.strain_basis()
    t = np.array([loading.txx, loading.tyy])
    area0 = 0.7 * cell.area
    J = bordered_system(
        x, cell, loading, contact_list(x, r, cell), area0, 1.0, sp.csr_matrix((2 * x.shape[0],) * 2)
    ).toarray()
    n2 = 2 * x.shape[0]

    def residual(z):
        eps = B @ z[n2:]
        c = Cell(cell.hx * np.exp(eps[0]), cell.hy * np.exp(eps[1]))
        bal = net_forces(z[:n2].reshape(-1, 2), r, c)
        S = np.array([bal.stress_xx, bal.stress_yy]) * c.area
        # the system's rows: -F (Hessian sign) and the stress rows
        return np.concatenate([-bal.forces.reshape(-1), B.T @ (S - t * c.area) / area0])

    z0 = np.concatenate([x.reshape(-1), np.zeros(B.shape[1])])
    step = 1e-7
    num = np.empty_like(J)
    for k in range(z0.size):
        dz = np.zeros_like(z0)
        dz[k] = step
        num[:, k] = (residual(z0 + dz) - residual(z0 - dz)) / (2 * step)
    assert J.shape == (n2 + B.shape[1],) * 2
    assert np.abs(J - num).max() <= 1e-6 * np.abs(J).max()


def test_biaxial_packing_is_blocked_for_both_stress_components(biaxial):
    pk = biaxial.packing
    a = pk.attrs
    hx, hy = pk.walls[1], pk.walls[3]
    assert pk.walls[0] == -hx and pk.walls[2] == -hy and hx < hy  # sigma_xx > sigma_yy
    f_ref, s_ref = brute_force_rect(pk.positions, pk.radii, hx, hy)
    txx, tyy = stress_targets(1e-3, RATIO)
    assert abs(s_ref[0] / txx - 1) <= 1e-6 and abs(s_ref[1] / tyy - 1) <= 1e-6
    assert np.linalg.norm(f_ref, axis=1).max() <= 1e-9 * a["mean_contact_force"]
    assert a["stress_xx"] / a["stress_yy"] == pytest.approx(RATIO, rel=2e-6)
    assert a["pressure"] == pytest.approx(1e-3, rel=1e-6)
    assert a["stress_ratio_target"] == RATIO
    assert (s_ref[0], s_ref[1], s_ref[2]) == pytest.approx(
        (a["stress_xx"], a["stress_yy"], a["stress_xy"]), rel=1e-10, abs=1e-15
    )
    assert biaxial.eigenvalues[0] > 0
    assert a["packing_fraction"] == pytest.approx(
        np.pi * np.sum(pk.radii**2) / (4 * hx * hy), rel=1e-14
    )


def test_virial_stress_equals_each_walls_force_per_length(biaxial):
    pk = biaxial.packing
    hx, hy = pk.walls[1], pk.walls[3]
    fw = {w: pk.contact_force[pk.contact_j == w].sum() for w in (-1, -2, -3, -4)}
    # opposite walls push equally (the grains' total force vanishes)
    assert fw[-1] == pytest.approx(fw[-2], rel=1e-6)
    assert fw[-3] == pytest.approx(fw[-4], rel=1e-6)
    assert np.abs(pk.residual_force.sum(axis=0)).max() <= 1e-9 * fw[-1]
    # sigma_xx is the x walls' force per length of wall (2 hy), sigma_yy that of the y walls
    a = pk.attrs
    assert a["stress_xx"] == pytest.approx(fw[-1] / (2 * hy), rel=1e-8)
    assert a["stress_xx"] == pytest.approx(fw[-2] / (2 * hy), rel=1e-8)
    assert a["stress_yy"] == pytest.approx(fw[-3] / (2 * hx), rel=1e-8)
    assert a["stress_yy"] == pytest.approx(fw[-4] / (2 * hx), rel=1e-8)


def test_biaxial_packing_round_trips_and_its_interior_uses_both_sides(biaxial, tmp_path):
    pk = biaxial.packing
    pk.attrs.update(versions="{}", git_commit="test", parameters="{}")
    path = tmp_path / "seed4.h5"
    write_packing(path, pk)
    back = read_packing(path)
    assert np.array_equal(back.walls, pk.walls)
    assert back.attrs["stress_xx"] == pk.attrs["stress_xx"]
    hx, hy = pk.walls[1], pk.walls[3]
    width = 2.0
    keep = interior_mask(back.positions, back.walls, width)
    x, y = back.positions.T
    expect = (np.abs(x) < hx - width) & (np.abs(y) < hy - width)
    assert np.array_equal(keep, expect) and keep.sum() > 0
    # every grain is inside the rectangle, and wall contacts sit on the true walls
    assert np.all(np.abs(x) < hx) and np.all(np.abs(y) < hy)
    on_x = np.isin(back.contact_j, (-1, -2))
    gap = hx - np.abs(x[back.contact_i[on_x]])
    assert np.allclose(
        back.radii[back.contact_i[on_x]] - gap, back.contact_overlap[on_x], rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("ratio", [0.75, 1.3, 1.5, 3.5, 0.0, -1.0])
def test_stress_ratios_outside_the_range_are_refused(ratio):
    with pytest.raises(ValueError, match=f"stress_ratio = {ratio}"):
        dem.pack(10**7, 1.0, 1.5, 1e-3, 1, stress_ratio=ratio)  # refused before any work
    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene["stress_ratio"] = ratio
    with pytest.raises(ConfigError, match=f"scenes.smoke.stress_ratio = {ratio}"):
        check_scene("smoke", scene, cfg["dem"], cfg["loadings"])


def test_a_ratio_frictionless_discs_cannot_sustain_stops_with_a_clear_error(monkeypatch):
    # 200 grains block at ratios the accepted range allows (finite size); widen the range to
    # reach one at which they flow, so that the run's own guard (the cell aspect) is what stops it
    from edwards.dem import limits

    monkeypatch.setattr(limits, "STRESS_RATIO_RANGE", (1.0 / 3.0, 3.0))
    with pytest.raises(dem.PackingError, match="flows at stress_ratio = 2"):
        dem.pack(200, 1.0, 1.5, 1e-3, 2, stress_ratio=2.0)


def test_a_free_aspect_at_ratio_one_blocks_with_both_stresses_at_the_pressure():
    """The biaxial barostat at sigma_xx / sigma_yy = 1 (the aspect free, unlike the isotropic
    loading): blocked and certified with each normal stress at the target, not only the mean,
    and a cell that is no longer exactly square."""
    spec = dem.DemSpec(300, 1.0, 1.5, 1e-3)
    res = dem.pack_spec(spec, 6, barostat=Barostat.biaxial(1e-3, 1.0))
    pk, a = res.packing, res.packing.attrs
    hx, hy = pk.walls[1], pk.walls[3]
    f_ref, s_ref = brute_force_rect(pk.positions, pk.radii, hx, hy)
    assert abs(s_ref[0] / 1e-3 - 1) <= 1e-6 and abs(s_ref[1] / 1e-3 - 1) <= 1e-6
    assert np.linalg.norm(f_ref, axis=1).max() <= 1e-9 * a["mean_contact_force"]
    assert hx != hy and res.eigenvalues[0] > 0
    # the isotropic loading of the same spec and seed controls the mean only, in a square
    iso = dem.pack_spec(spec, 6).packing
    assert iso.walls[1] == iso.walls[3]
    assert iso.attrs["pressure"] == pytest.approx(1e-3, rel=1e-6)


def test_force_network_window_and_order_use_the_true_walls(biaxial):
    pk = biaxial.packing
    hx, hy = pk.walls[1], pk.walls[3]
    net = network_window(pk, 4.0, 1e3)  # a window larger than the cell: all of it
    assert net["window"] == (-hx, hx, -hy, hy)
    c = net["contacts"]
    assert np.all(c.loc[c["j"] == -2, "x1"] == hx) and np.all(c.loc[c["j"] == -4, "y1"] == hy)
    g = net["grains"]
    dist = np.minimum.reduce([g.x + hx, hx - g.x, g.y + hy, hy - g.y])
    assert np.array_equal(g["interior"].to_numpy(), dist > net["boundary"])
    assert 0.5 < packing_order(pk)["psi6_local"] < 0.75  # disordered, as the isotropic ones


def test_biaxial_scenes_are_valid_and_never_reuse_isotropic_packings():
    cfg = load_config()
    check_config(cfg)
    scenes = cfg["scenes"]
    for name in ("biaxial", "biaxial_smoke"):
        assert scenes[name]["stress_ratio"] == 1.1
    assert scenes["paper"]["stress_ratio"] == 1.0  # the schema's default
    # the stress ratio is a DEM key: same grains and pressure, other packings
    assert "stress_ratio" in DEM_KEYS
    assert reuse_keys("smoke", scenes["smoke"], scenes["biaxial_smoke"]) == {}
    assert reuse_keys("paper", scenes["paper"], scenes["biaxial"]) == {}
