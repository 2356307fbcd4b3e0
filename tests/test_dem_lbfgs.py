"""Tests of edwards.dem.lbfgs: the enthalpy and its gradient, the compact L-BFGS direction, the
minimiser's fixed point, and the protocol and config setting ``minimiser``."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from snakemake.utils import validate

from dem_reference import brute_force, random_overlapping
from edwards import dem
from edwards.pipeline.config import ConfigError, check_scene
from edwards.dem import lbfgs
from edwards.dem.cell import Cell
from edwards.dem.fire import CONVERGED
from helpers import SCHEMA, load_config


def _q_unit(x, r):
    return math.sqrt(x.shape[0]) * 2.0 * np.mean(r)


@pytest.mark.parametrize("seed", [1, 2])
def test_gradient_is_the_derivative_of_the_enthalpy(seed):
    """Central differences of phi in every coordinate and in q (the scale DOF) against the
    analytic gradient -F/s^2, 2A(P - p)/(s^2 q_u); offset reference q_ref away from q."""
    x, r, h = random_overlapping(30, seed, phi=0.9)
    qu = _q_unit(x, r)
    q, q_ref, p = 0.3 * qu * 0.05, -0.2, 2e-2
    phi, grad = lbfgs.enthalpy(x, q, r, h, p, qu, q_ref)
    assert grad.shape == (2 * x.shape[0] + 1,)
    fd = np.empty_like(grad)
    eps = 1e-6
    for a in range(grad.size):

        def at(t):
            xx, qq = x.copy().reshape(-1), q
            if a < xx.size:
                xx[a] += t
            else:
                qq += t
            return lbfgs.enthalpy(xx.reshape(x.shape), qq, r, h, p, qu, q_ref)[0]

        fd[a] = (at(eps) - at(-eps)) / (2 * eps)
    scale = np.abs(grad).max()
    assert np.abs(fd - grad).max() <= 1e-6 * scale
    assert abs(fd[-1] - grad[-1]) <= 1e-6 * max(abs(grad[-1]), 1e-3 * scale)
    # the analytic pieces, from the brute-force forces and pressure at radii s r
    s = math.exp(q / qu)
    f_ref, P_ref = brute_force(x, s * r, h)
    np.testing.assert_allclose(grad[:-1], -f_ref.reshape(-1) / s**2, rtol=1e-12, atol=1e-15)
    area = 4 * h * h
    assert grad[-1] == pytest.approx(2 * area * (P_ref - p) / (s**2 * qu), rel=1e-12)


def test_enthalpy_offset_differs_from_the_plain_form_by_a_constant():
    x, r, h = random_overlapping(20, 3)
    qu = _q_unit(x, r)
    p = 1e-2
    for q in (0.0, 0.7, -1.3):
        s = math.exp(q / qu)
        phi, _ = lbfgs.enthalpy(x, q, r, h, p, qu, q_ref=0.4)
        c = dem.contact_list(x, s * r, Cell.square(h))
        plain = (0.5 * np.sum(c.overlap**2) + p * 4 * h * h) / s**2
        const = p * 4 * h * h * math.exp(-2 * 0.4 / qu)
        assert phi + const == pytest.approx(plain, rel=1e-13)


def _two_loop(S, Y, g):
    """L-BFGS two-loop recursion (Nocedal & Wright, alg. 7.4), H0 = gamma I, oldest first."""
    q = g.copy()
    rho = [1.0 / (y @ s) for s, y in zip(S, Y)]
    a = []
    for s, y, rh in reversed(list(zip(S, Y, rho))):
        a.append(rh * (s @ q))
        q -= a[-1] * y
    gamma = (S[-1] @ Y[-1]) / (Y[-1] @ Y[-1])
    z = gamma * q
    for (s, y, rh), ai in zip(zip(S, Y, rho), reversed(a)):
        b = rh * (y @ z)
        z += (ai - b) * s
    return -z, gamma


@pytest.mark.parametrize("cnt,first", [(1, 0), (3, 2), (5, 0), (5, 3)])
def test_compact_direction_equals_the_two_loop_recursion(cnt, first):
    """The kernel's compact-form coefficients give the two-loop direction, with the history
    in a ring buffer that starts at slot ``first``."""
    rng = np.random.default_rng(cnt + 10 * first)
    m, dim = 5, 40
    A = rng.standard_normal((dim, dim))
    A = A @ A.T + dim * np.eye(dim)  # SPD: s . y > 0
    S = [rng.standard_normal(dim) for _ in range(cnt)]
    Y = [A @ s + 0.1 * rng.standard_normal(dim) for s in S]
    g = rng.standard_normal(dim)
    d_ref, gamma = _two_loop(S, Y, g)
    order = np.array([(first + a) % m for a in range(cnt)] + [0] * (m - cnt), np.int64)
    Sb, Yb = np.zeros((m, dim)), np.zeros((m, dim))
    for a in range(cnt):
        Sb[order[a]], Yb[order[a]] = S[a], Y[a]
    cs, cy = np.zeros(m), np.zeros(m)
    lbfgs.compact_coefficients(order, cnt, Sb @ g, Yb @ g, Sb @ Yb.T, Yb @ Yb.T, gamma, cs, cy)
    d = -gamma * g - cs @ Sb - cy @ Yb
    np.testing.assert_allclose(d, d_ref, rtol=1e-10, atol=1e-12 * np.abs(d_ref).max())


@pytest.mark.parametrize("float32", [False, True])
def test_lbfgs_reaches_force_balance_at_the_target_pressure(float32):
    x, r, h = random_overlapping(80, 6, phi=0.85)
    nl = dem.NeighbourList.build(x, r, Cell.square(h), 0.3)
    params = lbfgs.LbfgsParams(
        k=1.0, p_target=1e-2, force_tol=1e-9, pressure_tol=1e-9, skin=0.3, float32=float32
    )
    out = lbfgs.run_lbfgs(x, r, h, nl, dem.FireState.start(0.5), params, 200_000)
    assert out.status == CONVERGED and out.force_ratio <= 1e-9
    assert 0 < out.iterations <= out.evaluations
    s = math.exp(out.state.q / _q_unit(x, r))
    f_ref, P_ref = brute_force(x, s * r, h)
    assert abs(P_ref / 1e-2 - 1) <= 1e-9
    assert abs(P_ref / out.pressure - 1) <= 1e-12
    mean_force = dem.contact_list(x, s * r, Cell.square(h)).overlap.mean()
    assert np.linalg.norm(f_ref, axis=1).max() <= 1.01e-9 * mean_force


@pytest.fixture(scope="module")
def lbfgs_packing():
    return dem.pack(300, 1.0, 1.5, 1e-3, 11, minimiser="lbfgs")


def test_lbfgs_packing_is_blocked_and_certified(lbfgs_packing):
    pk = lbfgs_packing.packing
    a = pk.attrs
    assert a["minimiser"] == "lbfgs" and a["lbfgs_evaluations"] > 0
    assert "L-BFGS" in a["protocol"]
    assert a["max_force_ratio"] <= 1e-9 and abs(a["pressure"] / 1e-3 - 1) <= 1e-6
    f, P = brute_force(pk.positions, pk.radii, pk.walls[1])
    assert np.linalg.norm(f, axis=1).max() <= 1e-9 * a["mean_contact_force"]
    assert P == pytest.approx(a["pressure"], rel=1e-12)
    assert lbfgs_packing.eigenvalues.size > 0 and lbfgs_packing.eigenvalues[0] > 0
    c = dem.contact_list(pk.positions, pk.radii, Cell.from_walls(pk.walls))
    ratt, z = dem.find_rattlers(pk.radii.size, c, dem.contact_threshold(c))
    np.testing.assert_array_equal(ratt, pk.rattler)
    assert np.all(z[~ratt] >= 3)


def test_lbfgs_same_seed_same_packing(lbfgs_packing):
    again = dem.pack(300, 1.0, 1.5, 1e-3, 11, minimiser="lbfgs").packing
    pk = lbfgs_packing.packing
    np.testing.assert_array_equal(again.positions, pk.positions)
    np.testing.assert_array_equal(again.walls, pk.walls)
    assert again.attrs["lbfgs_evaluations"] == pk.attrs["lbfgs_evaluations"]
    fire = dem.pack(300, 1.0, 1.5, 1e-3, 11, certify=False).packing
    assert fire.attrs["minimiser"] == "fire" and fire.attrs["lbfgs_evaluations"] == 0
    assert not np.array_equal(fire.positions, pk.positions)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(minimiser="bfgs"), "minimiser = 'bfgs'"),
        (dict(minimiser="lbfgs", stress_ratio=1.1), "minimiser = 'lbfgs' with stress_ratio"),
    ],
)
def test_pack_refuses_a_bad_minimiser(kwargs, match):
    with pytest.raises(ValueError, match=match):
        dem.pack(50, 1.0, 1.5, 1e-3, 1, **kwargs)


def test_config_refuses_lbfgs_on_a_biaxial_scene_naming_the_key():
    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["biaxial_smoke"])
    scene["minimiser"] = "lbfgs"
    with pytest.raises(
        ConfigError,
        match=r"scenes\.biaxial_smoke\.minimiser = 'lbfgs' with "
        r"scenes\.biaxial_smoke\.stress_ratio = 1\.1",
    ):
        check_scene("biaxial_smoke", scene, cfg["dem"], cfg["loadings"])
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene["minimiser"] = "lbfgs"
    check_scene("smoke", scene, cfg["dem"], cfg["loadings"])
    scene["minimiser"] = "newton"
    with pytest.raises(ConfigError, match=r"scenes\.smoke\.minimiser = 'newton'"):
        check_scene("smoke", scene, cfg["dem"], cfg["loadings"])


def test_schema_fills_the_minimiser_and_rejects_an_unknown_one():
    cfg = load_config()
    assert cfg["scenes"]["smoke"]["minimiser"] in ("fire", "lbfgs")
    assert cfg["scenes"]["biaxial"]["minimiser"] == "fire"
    bad = copy.deepcopy(cfg)
    bad["scenes"]["smoke"]["minimiser"] = "gradient"
    with pytest.raises(Exception, match="gradient"):
        validate(bad, SCHEMA)


def test_packing_record_names_the_minimiser_only_when_not_fire():
    from edwards.pipeline.lineage import packing_record
    from edwards.pipeline.scene import dem_spec

    cfg = load_config()
    scene = copy.deepcopy(cfg["scenes"]["smoke"])
    scene["minimiser"] = "fire"
    assert "minimiser" not in packing_record(dem_spec(scene, cfg["dem"]))
    scene["minimiser"] = "lbfgs"
    assert packing_record(dem_spec(scene, cfg["dem"]))["minimiser"] == "lbfgs"
