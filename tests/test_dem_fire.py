"""Tests of edwards.dem.fire: the named FIRE state and a pressure-controlled relaxation."""

from __future__ import annotations

import math

import numpy as np

import pytest

from dem_reference import brute_force, brute_force_rect, random_overlapping
from edwards import dem
from edwards.dem import Cell, Barostat
from edwards.dem.fire import CONVERGED


def test_fire_state_round_trips_through_the_kernel_array():
    st = dem.FireState(
        q=0.3,
        q_dot=-1e-3,
        s_ref=1.01,
        dt=0.2,
        alpha=0.1,
        n_pos=5.0,
        n_neg=0.0,
        steps=123.0,
        rebuilds=4.0,
        restarts=2.0,
    )
    a = st.to_array()
    assert a.shape == (len(dem.FireState._fields),) and a.dtype == np.float64
    assert dem.FireState.from_array(a) == st
    assert dem.FireState.start(0.5).dt == 0.05


def test_fire_reaches_force_balance_at_the_target_pressure():
    x, r, h = random_overlapping(80, 6, phi=0.85)
    v, f = np.zeros_like(x), np.zeros_like(x)
    cell = Cell.square(h)
    nl = dem.NeighbourList.build(x, r, cell, 0.3)
    params = dem.FireParams.for_barostat(
        Barostat.isotropic(1e-2), force_tol=1e-8, pressure_tol=1e-8, dt_max=0.5, skin=0.3
    )
    out = dem.run_fire(x, v, f, r, cell, nl, dem.FireState.start(0.5), params, 200_000)
    assert out.status == CONVERGED and out.force_ratio <= 1e-8
    assert out.state.steps == out.steps > 0 and out.state.rebuilds >= 1
    # the frozen aspect never moved: the cell is the one given
    assert out.state.xi == 0.0 and out.state.xi_dot == 0.0
    assert dem.fire_cell(cell, out.state, params, r) == cell
    # the state is the configuration at radius scale s = exp(q / q_unit): check it by brute force
    s = math.exp(out.state.q / (math.sqrt(x.shape[0]) * 2.0 * np.mean(r)))
    f_ref, P_ref = brute_force(x, s * r, h)
    assert abs(P_ref / 1e-2 - 1) <= 1e-8
    assert abs(P_ref / out.pressure - 1) <= 1e-12
    mean_force = dem.contact_list(x, s * r, cell).overlap.mean()
    assert np.linalg.norm(f_ref, axis=1).max() <= 1.01e-8 * mean_force


def test_fire_with_a_free_aspect_reaches_both_normal_stresses():
    """The same kernel with the biaxial loading: the aspect moves the walls and strains the
    grains affinely until sigma_xx and sigma_yy are at their targets (brute force check)."""
    x, r, h = random_overlapping(120, 8, phi=0.85)
    v, f = np.zeros_like(x), np.zeros_like(x)
    cell0 = Cell.square(h)
    loading = Barostat.biaxial(1e-2, 1.15)
    nl = dem.NeighbourList.build(x, r, cell0, 0.3)
    params = dem.FireParams.for_barostat(
        loading, force_tol=1e-8, pressure_tol=1e-8, dt_max=0.5, skin=0.3
    )
    out = dem.run_fire(x, v, f, r, cell0, nl, dem.FireState.start(0.5), params, 400_000)
    assert out.status == CONVERGED
    cell = dem.fire_cell(cell0, out.state, params, r)
    assert cell.hx < cell.hy and cell.area == pytest.approx(cell0.area, rel=1e-12)
    s = math.exp(out.state.q / dem.scale_unit(r, 1.0))
    f_ref, s_ref = brute_force_rect(x, s * r, cell.hx, cell.hy)
    assert abs(s_ref[0] / loading.txx - 1) <= 1e-8 and abs(s_ref[1] / loading.tyy - 1) <= 1e-8
    assert (out.stress_xx, out.stress_yy) == pytest.approx((s_ref[0], s_ref[1]), rel=1e-12)
    mean_force = dem.contact_list(x, s * r, cell).overlap.mean()
    assert np.linalg.norm(f_ref, axis=1).max() <= 1.01e-8 * mean_force
