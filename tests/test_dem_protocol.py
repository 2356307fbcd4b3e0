"""Tests of edwards.dem.protocol: blocked packings, rattlers, determinism, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from dem_reference import brute_force
from edwards import dem
from edwards.pipeline.config import DT_STABILITY_LIMIT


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
    z = np.bincount(i[ok], minlength=pk.n_grains) + np.bincount(
        j[ok & (j >= 0)], minlength=pk.n_grains
    )
    assert np.array_equal(z[nonr], pk.z[nonr])


def test_same_seed_same_packing_different_seed_different():
    a = dem.pack(120, 1.0, 1.5, 1e-3, 3, certify=False).packing
    b = dem.pack(120, 1.0, 1.5, 1e-3, 3, certify=False).packing
    c = dem.pack(120, 1.0, 1.5, 1e-3, 4, certify=False).packing
    for name in ("positions", "radii", "walls", "residual_force", "contact_force"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.radii, c.radii)


@pytest.mark.parametrize(
    "n,dmin,dmax,p",
    [
        (2, 1.0, 1.5, 1e-4),  # two discs wedged along a diagonal
        (3, 1.0, 1.5, 1e-4),
        (200, 1.0, 1.0, 1e-4),  # monodisperse (crystallises in patches)
        (200, 1.0, 1.5, 1e-2),  # strongly compressed
        (200, 1.0, 3.0, 1e-4),  # diameter ratio 3
    ],
)
def test_extremes_give_valid_blocked_packings(n, dmin, dmax, p):
    res = dem.pack(n, dmin, dmax, p, 7)
    a = res.packing.attrs
    assert a["max_force_ratio"] <= 1e-9
    assert abs(a["pressure"] / p - 1) <= 1e-6
    assert np.all(np.isfinite(res.packing.positions))
    assert np.all(np.abs(res.packing.positions) < res.packing.walls[1])
    assert res.eigenvalues[0] > 0


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(n_grains=1), "at least 2"),
        (dict(diameter_min=0.0), "diameters"),
        (dict(diameter_min=2.0), "diameters"),
        (dict(pressure=0.0), "pressure"),
        (dict(pressure=0.1), "pressure"),
        (dict(pressure=1e-7), "float64 precision floor"),
        (dict(dt_max=DT_STABILITY_LIMIT), "dt_max"),
        (dict(ladder=[-1]), r"ladder = \[-1\.0\]: rung -1\.0"),
        (dict(ladder=["a"]), r"ladder = \['a'\]: rung 'a'"),
        (dict(ladder=[0.1]), r"ladder = \[0\.1\]: rung 0\.1 exceeds 0\.05"),
        (dict(ladder=[float("inf")]), r"rung inf is not a positive finite"),
        (dict(ladder=[True]), r"rung True"),
        (dict(ladder=0.01), r"ladder = 0\.01: must be a list"),
    ],
)
def test_bad_arguments_are_refused_before_work(kwargs, match):
    args = dict(n_grains=100, diameter_min=1.0, diameter_max=1.5, pressure=1e-4, seed=0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dem.pack(**args)


def test_direct_compression_is_blocked_and_the_default_ladder_unchanged():
    """``ladder=[]`` packs straight from the deposition to the target (a quench): blocked, its
    protocol lists no rung above the target, another packing than the default ladder's;
    the default is the explicit ``LADDER`` (and the same list) bit for bit."""
    spec = dem.DemSpec(120, 1.0, 1.5, 1e-3)
    assert spec.ladder == dem.LADDER == (1e-2, 1e-3)
    quench = dem.pack(120, 1.0, 1.5, 1e-3, 3, ladder=[], certify=False).packing
    a = quench.attrs
    assert a["max_force_ratio"] <= 1e-9 and abs(a["pressure"] / 1e-3 - 1) <= 1e-6
    rungs = a["protocol"].split(", ladder ")[1].split(",")[0].split(" -> ")
    assert rungs == ["0.001"]
    default = dem.pack_spec(spec, 3, certify=False).packing
    assert ", ladder 0.01 -> 0.001, " in default.attrs["protocol"]
    assert not np.array_equal(quench.positions, default.positions)
    explicit = dem.pack_spec(
        dem.DemSpec(120, 1.0, 1.5, 1e-3, ladder=[0.01, 0.001]), 3, certify=False
    ).packing
    for name in ("positions", "radii", "walls", "residual_force", "contact_force"):
        assert np.array_equal(getattr(explicit, name), getattr(default, name)), name
    assert explicit.attrs["fire_steps"] == default.attrs["fire_steps"]
    # a list is held as a tuple of floats: one value, hashable
    assert dem.DemSpec(120, 1.0, 1.5, 1e-3, ladder=[1e-2, 1e-3]) == spec
    assert dem.DemSpec(120, 1.0, 1.5, 1e-3, ladder=[]).ladder == ()
    hash(dem.DemSpec(120, 1.0, 1.5, 1e-3, ladder=[0.02]))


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


def test_newton_polish_returns_the_best_state_it_saw():
    # a FIRE state at max|F|/<f> ~ 1e-5, polished: the state returned is the iterate with the
    # smallest residual up to the first one that met the criterion without halving it
    res = dem.pack(
        400,
        1.0,
        1.5,
        1e-3,
        3,
        newton=False,
        force_tolerance=1e-5,
        pressure_tolerance=1e-3,
        certify=False,
    )
    pk = res.packing
    x, r, cell = pk.positions, pk.radii, dem.Cell.from_walls(pk.walls)
    lines = []
    out = dem.newton_polish(
        x, r, cell, dem.Barostat.isotropic(1e-3), pk.rattler, 1e-9, 1e-6, log=lines.append
    )
    assert out is not None
    logged = [float(line.rsplit("= ", 1)[1]) for line in lines]
    bal = dem.net_forces(out[0], r, out[1])
    fmax, fmean, P = bal.max_force, bal.mean_force, bal.pressure
    assert out[1].hx == out[1].hy  # the frozen aspect keeps the square
    # the documented rule: the smallest residual seen, except that the last iterate, if it
    # met the criterion without halving a best state that had already met it, is not taken
    last, before = logged[-1], min(logged[:-1], default=np.inf)
    stopped_converged = last <= 1e-9 and last >= 0.5 * before
    expected = before if stopped_converged and before <= 1e-9 else min(logged)
    assert fmax / fmean == pytest.approx(expected, rel=1e-3)
    assert fmax / fmean <= 1e-9 and abs(P / 1e-3 - 1) <= 1e-6
