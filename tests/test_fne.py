"""The force network ensemble (edwards.fne): the sampler is uniform on exact cases, the basis is
the null space, small networks give the known answers, the loads are the tables', refusals."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest
import scipy.linalg as sla
from scipy import optimize, stats

from edwards.fne import basis, diagnostics, sampler
from edwards.fne.chains import FNESettings, sample_packing
from edwards.fne.io import FNEFormatError, read_fne, summary_provenance, write_fne
from edwards.formats import h5io
from edwards.fne.loads import LoadOperator
from edwards.fne.network import NetworkError, build_network
from edwards.formats.packing import Packing
from edwards.tables.loads import packing_tables
from edwards.transport import cone
from helpers import geometry_packing, make_packing


def frame(A, b, f0):
    """The rounded frame of {f >= 0, A f = b} from a strictly positive point f0 (dense A)."""
    B = sla.null_space(np.asarray(A, float))
    return sampler.Rounding.of(np.asarray(f0, float), B)


def chain(rounding, n, rng, y=None, thin=1, radial_every=0):
    """(n // thin, M) thinned states of one chain of n sweeps from y (default the centre),
    with a radial move every ``radial_every`` coordinate steps (0: none)."""
    y = np.zeros(rounding.k) if y is None else y
    out = []
    for s in range(n):
        f, y = sampler.run_sweeps(rounding, y, 1, rng, radial_every=radial_every)
        if (s + 1) % thin == 0:
            out.append(f)
    return np.array(out)


@pytest.mark.parametrize("d, radial_every", [(3, 0), (6, 0), (3, 1), (6, 1), (6, 3)])
def test_simplex_marginals_are_beta_1_d_minus_1(d, radial_every):
    """Uniform on {f >= 0, sum f = 1} in d dimensions: every f_m ~ Beta(1, d - 1), with and
    without radial moves about the centre."""
    rng = np.random.default_rng(d + 10 * radial_every)
    r = frame(np.ones((1, d)), [1.0], np.full(d, 1.0 / d))
    f = chain(r, 6000, rng, thin=3, radial_every=radial_every)
    assert np.allclose(f.sum(axis=1), 1.0, atol=1e-12) and f.min() >= -1e-14
    for m in range(d):
        assert stats.kstest(f[:, m], stats.beta(1, d - 1).cdf).pvalue > 1e-3


@pytest.mark.parametrize("radial_every", [0, 1, 2])
def test_small_polytope_marginals_match_rejection_sampling(radial_every):
    """A 3-dimensional polytope in R^6: the chain's marginals against rejection sampling of
    the null-space coordinates in a bounding box (two-sample KS), with and without radial
    moves."""
    rng = np.random.default_rng(7 + radial_every)
    A = np.array([[1, 1, 1, 1, 1, 1], [1, -1, 0.5, 0, -0.3, 0.2], [0, 1, -1, 1, 0, -0.5]], float)
    f0 = np.array([0.2, 0.15, 0.2, 0.15, 0.2, 0.1])
    b = A @ f0
    r = frame(A, b, f0)
    f = chain(r, 6000, rng, thin=3, radial_every=radial_every)
    B = r.B
    x = rng.uniform(-0.7, 0.7, size=(400000, B.shape[1]))
    g = f0 + x @ B.T
    g = g[np.all(g >= 0, axis=1)]
    assert np.abs((f - f0) @ B).max() < 0.65 and len(g) > 4000  # the box holds the polytope
    assert np.abs(f @ A.T - b).max() < 1e-12
    for m in range(6):
        assert stats.ks_2samp(f[:, m], g[:4000, m]).pvalue > 1e-3


def rerounded_chain(rounding, pilot, n, rng, thin=1, starts=2):
    """(n // thin, M) thinned states of chain 0 after re-rounding: ``starts`` chains (the
    centre and near-boundary points) run ``pilot`` sweeps in the Dikin frame, the frame is
    re-rounded by their pooled pilot covariance, and chain 0 continues n sweeps from its own
    pilot state; also the new frame."""
    ys = [np.zeros(rounding.k)] + [
        sampler.near_boundary_start(rounding, rng) for _ in range(starts - 1)
    ]
    pilots, ends = [], []
    for y in ys:
        for _ in range(pilot):
            _, y = sampler.run_sweeps(rounding, y, 1, rng)
            pilots.append(y)
        ends.append(y)
    new, Lc = rounding.rerounded(sampler.pilot_covariance(np.array(pilots)))
    return chain(new, n, rng, y=sla.solve_triangular(Lc, ends[0], lower=True), thin=thin), new


@pytest.mark.parametrize("d", [3, 6])
def test_simplex_marginals_stay_beta_with_pilot_rerounding(d):
    """The simplex's Beta(1, d - 1) marginals from a chain in the frame re-rounded by a short
    pilot's covariance (two chains of 5 pilot sweeps)."""
    rng = np.random.default_rng(40 + d)
    r = frame(np.ones((1, d)), [1.0], np.full(d, 1.0 / d))
    f, new = rerounded_chain(r, 5, 6000, rng, thin=3)
    assert not np.allclose(new.Dt, r.Dt)  # the frame did change
    assert np.allclose(f.sum(axis=1), 1.0, atol=1e-12) and f.min() >= -1e-14
    for m in range(d):
        assert stats.kstest(f[:, m], stats.beta(1, d - 1).cdf).pvalue > 1e-3


def test_small_polytope_marginals_match_rejection_sampling_with_pilot_rerounding():
    """The 3-dimensional polytope in R^6 of the rejection-sampling test, sampled in the frame
    re-rounded by a pilot: the same marginals (two-sample KS)."""
    rng = np.random.default_rng(17)
    A = np.array([[1, 1, 1, 1, 1, 1], [1, -1, 0.5, 0, -0.3, 0.2], [0, 1, -1, 1, 0, -0.5]], float)
    f0 = np.array([0.2, 0.15, 0.2, 0.15, 0.2, 0.1])
    b = A @ f0
    r = frame(A, b, f0)
    f, new = rerounded_chain(r, 20, 6000, rng, thin=3, starts=3)
    B = r.B
    x = rng.uniform(-0.7, 0.7, size=(400000, B.shape[1]))
    g = f0 + x @ B.T
    g = g[np.all(g >= 0, axis=1)]
    assert np.abs(f @ A.T - b).max() < 1e-12 and len(g) > 4000
    for m in range(6):
        assert stats.ks_2samp(f[:, m], g[:4000, m]).pvalue > 1e-3


def _crowded_parallelogram(R):
    """The parallelogram {0 <= x <= 1, 0 <= u <= 1}, u = y + x / 2, as {f >= 0, A f = b} in
    R^(R + 3) with the facet x >= 0 repeated R times (f_1 = ... = f_R = x, f_(R+1) = 1 - x,
    f_(R+2) = u, f_(R+3) = 1 - u): the analytic centre sits at x = R / (R + 1) and its Dikin
    ellipsoid is R / sqrt(8) times thinner in x than in u, a frame far from the uniform
    measure's shape. Uniform: x, u ~ U(0, 1), independent."""
    A = np.zeros((R + 1, R + 3))
    A[np.arange(R - 1), 0], A[np.arange(R - 1), np.arange(1, R)] = 1.0, -1.0
    A[R - 1, [0, R]] = 1.0
    A[R, [R + 1, R + 2]] = 1.0
    f0 = np.r_[np.full(R, 0.4), 0.6, 0.3, 0.7]
    return A, A @ f0, f0


def test_rerounding_rounds_a_badly_rounded_polytope_and_keeps_its_marginals():
    """On the crowded parallelogram the Dikin frame is elongated: the kept chain's
    coordinates have a covariance far from isotropic (condition number ~ R^2 / 8); in the
    re-rounded frame it is more than ten times closer to isotropic, and the marginals stay
    U(0, 1)."""
    R = 40
    A, b, f0 = _crowded_parallelogram(R)
    r = frame(A, b, f0)
    assert r.centre[0] == pytest.approx(R / (R + 1), rel=1e-4)  # Newton decrement 1e-8
    rng = np.random.default_rng(5)
    f, new = rerounded_chain(r, 200, 8000, rng, thin=2, starts=3)
    assert np.abs(f @ A.T - b).max() < 1e-12 and f.min() >= -1e-14
    for m in (0, R + 1):
        assert stats.kstest(f[:, m], stats.uniform.cdf).pvalue > 1e-3
    cond = [
        np.linalg.cond(np.cov(np.array([fr.coordinates(x) for x in f]), rowvar=False))
        for fr in (r, new)
    ]
    assert cond[0] > 100 and cond[1] < 10  # shrinkage (PILOT_SHRINK) keeps a little


def test_pilot_covariance_is_shrunk_to_full_rank():
    ys = np.random.default_rng(0).standard_normal((3, 5))  # 3 samples in 5 dims
    C = sampler.pilot_covariance(ys, shrink=0.2)
    raw = np.cov(ys, rowvar=False)
    np.testing.assert_allclose(np.diag(C), np.diag(raw), rtol=1e-12)
    np.testing.assert_allclose(
        C - np.diag(np.diag(C)), 0.8 * (raw - np.diag(np.diag(raw))), atol=1e-15
    )
    assert np.linalg.eigvalsh(C).min() > 0 and np.linalg.matrix_rank(raw) == 2
    with pytest.raises(ValueError, match="shrink"):
        sampler.pilot_covariance(ys, shrink=0.0)


def test_rerounded_frame_is_the_same_points_in_new_coordinates():
    """point(L_C^-1 y) of the new frame is point(y) of the old; coordinates() inverts it."""
    d = 7
    r = frame(np.ones((1, d)), [1.0], np.full(d, 1.0 / d))
    rng = np.random.default_rng(1)
    M = rng.standard_normal((r.k, r.k))
    new, Lc = r.rerounded(M @ M.T + np.eye(r.k))
    y = 0.01 * rng.standard_normal(r.k)
    z = sla.solve_triangular(Lc, y, lower=True)
    np.testing.assert_allclose(new.point(z), r.point(y), atol=1e-15)
    np.testing.assert_allclose(new.coordinates(r.point(y)), z, atol=1e-12)


def billiard_chain(rounding, n, rng, length, cap=1000, thin=1, reflect_sign=2.0, columns=3):
    """(n // thin, M) thinned states of n billiard trajectories from the centre, and the
    numbers of reflections and capped (rejected) trajectories; a column cache of ``columns``
    facets (3: some facets cached, the others not)."""
    y, out, refl, capped = np.zeros(rounding.k), [], 0, 0
    cache = sampler.billiard_cache(rounding, columns)
    for s in range(n):
        f, y, a, b = sampler.run_billiard(
            rounding, y, 1, rng, length=length, cap=cap, reflect_sign=reflect_sign, cache=cache
        )
        refl, capped = refl + a, capped + b
        if (s + 1) % thin == 0:
            out.append(f)
    return np.array(out), refl, capped


@pytest.mark.parametrize(
    "d, cap, length, n, thin",
    [(3, 1000, 40.0, 6000, 2), (6, 1000, 40.0, 6000, 2), (6, 6, 15.0, 20000, 5)],
)
def test_billiard_simplex_marginals_are_beta_1_d_minus_1(d, cap, length, n, thin):
    """Uniform on {f >= 0, sum f = 1}: the billiard walk's f_m ~ Beta(1, d - 1), also with a
    cap of 6 reflections that rejects ~40 % of the trajectories (the rejection is exact)."""
    rng = np.random.default_rng(60 + d + cap)
    r = frame(np.ones((1, d)), [1.0], np.full(d, 1.0 / d))
    f, refl, capped = billiard_chain(r, n, rng, length=length, cap=cap, thin=thin)
    assert capped > 0.2 * n if cap < 10 else (refl > 5 * n and capped == 0)  # the cap bites
    assert np.allclose(f.sum(axis=1), 1.0, atol=1e-12) and f.min() >= -1e-14
    for m in range(d):
        assert stats.kstest(f[:, m], stats.beta(1, d - 1).cdf).pvalue > 1e-3


def test_billiard_matches_rejection_sampling_and_a_wrong_reflection_does_not():
    """The 3-dimensional polytope in R^6 of the rejection-sampling test: the billiard walk's
    marginals against rejection sampling (two-sample KS); the same walk with a wrong
    reflection (v - 1.5 (n.v)/|n|^2 n, which changes the speed) fails it, and fails the
    simplex's Beta marginals."""
    rng = np.random.default_rng(27)
    A = np.array([[1, 1, 1, 1, 1, 1], [1, -1, 0.5, 0, -0.3, 0.2], [0, 1, -1, 1, 0, -0.5]], float)
    f0 = np.array([0.2, 0.15, 0.2, 0.15, 0.2, 0.1])
    b = A @ f0
    r = frame(A, b, f0)
    x = rng.uniform(-0.7, 0.7, size=(400000, r.B.shape[1]))
    g = f0 + x @ r.B.T
    g = g[np.all(g >= 0, axis=1)][:4000]
    f, refl, _ = billiard_chain(r, 6000, rng, length=20.0, thin=2)
    assert np.abs(f @ A.T - b).max() < 1e-12 and refl > 6000
    assert min(stats.ks_2samp(f[:, m], g[:, m]).pvalue for m in range(6)) > 1e-3
    bad, _, _ = billiard_chain(r, 6000, rng, length=20.0, thin=2, reflect_sign=1.5)
    assert min(stats.ks_2samp(bad[:, m], g[:, m]).pvalue for m in range(6)) < 1e-6
    s = frame(np.ones((1, 6)), [1.0], np.full(6, 1.0 / 6))
    bad, _, _ = billiard_chain(s, 6000, rng, length=40.0, thin=2, reflect_sign=1.5)
    assert min(stats.kstest(bad[:, m], stats.beta(1, 5).cdf).pvalue for m in range(6)) < 1e-6


def test_billiard_reverses_exactly_and_keeps_balance():
    """A trajectory's end with its velocity reversed retraces it to the start (the reversal
    that makes the move exact), through several reflections; the forces stay on {A f = b}."""
    d = 6
    r = frame(np.ones((1, d)), [1.0], np.full(d, 1.0 / d))
    rng = np.random.default_rng(3)
    y0 = 0.3 * sampler.near_boundary_start(r, rng)
    z = rng.standard_normal((1, r.k))
    f, y = r.point(y0), y0.copy()
    refl, capped = sampler.billiard_kernel(
        f, y, r.Dt, z, np.array([30.0]), 1000, 2.0, *sampler.billiard_cache(r, 0)
    )
    assert refl >= 5 and capped == 0 and abs(f.sum() - 1.0) < 1e-12 and f.min() >= 0.0
    # the final velocity: replay with a recorder is not exposed; reverse by the flow's
    # symmetry instead: from the end, the reversed final velocity returns to y0
    v = _billiard_final_velocity(r, y0, z[0], 30.0)
    f2, y2 = r.point(y), y.copy()
    sampler.billiard_kernel(
        f2,
        y2,
        r.Dt,
        -v[None, :] * np.sqrt(r.k),
        np.array([30.0]),
        1000,
        2.0,
        *sampler.billiard_cache(r, 3),
    )
    assert np.allclose(y2, y0, atol=1e-9)


def test_billiard_column_cache_gives_the_same_trajectory():
    """A trajectory with a full column cache, a partial one and none: the same end point (the
    cached D n is the same column up to round-off); the cache fills with the facets met."""
    r = frame(np.ones((1, 6)), [1.0], np.full(6, 1.0 / 6))
    rng = np.random.default_rng(8)
    y0, z = 0.3 * sampler.near_boundary_start(r, rng), rng.standard_normal((3, r.k))
    ends = []
    for columns in (0, 2, 6):
        f, y, cache = r.point(y0), y0.copy(), sampler.billiard_cache(r, columns)
        refl, _ = sampler.billiard_kernel(
            f, y, r.Dt, z, np.array([20.0, 20.0, 20.0]), 1000, 2.0, *cache
        )
        ends.append(y)
        assert cache[2][0] == min(columns, np.count_nonzero(cache[0] >= 0)) and refl >= 5
    assert np.allclose(ends[0], ends[1], atol=1e-9) and np.allclose(ends[0], ends[2], atol=1e-9)
    # a request above the M facets holds M of them: bit for bit the trajectory of a cache of M
    big = sampler.billiard_cache(r, 10**6)
    assert big[1].shape == (6, 6)
    f, y = r.point(y0), y0.copy()
    sampler.billiard_kernel(f, y, r.Dt, z, np.array([20.0, 20.0, 20.0]), 1000, 2.0, *big)
    np.testing.assert_array_equal(y, ends[2])


def _billiard_final_velocity(r, y0, z, length):
    """The final velocity of the billiard trajectory from y0 with velocity z / sqrt(k) (a
    plain-numpy replay of the kernel's flow, for the reversal test)."""
    v, f, left = z / np.sqrt(r.k), r.point(y0), length
    while True:
        w = r.Dt.T @ v
        neg = w < 0
        t = np.min(-f[neg] / w[neg]) if neg.any() else np.inf
        if t >= left:
            return v
        f, left = f + t * w, left - t
        m = int(np.flatnonzero(neg)[np.argmin(-f[neg] / w[neg])])
        n = r.Dt[:, m]
        v = v - 2.0 * (n @ v) / (n @ n) * n


def _reference_sweeps(rounding, y, u, v, every):
    """Plain-numpy coordinate hit-and-run with radial moves (the kernel's definition: one
    reduction pass, then the update, per step), for the fused kernel's test."""
    f, y, k = rounding.point(y), np.array(y, float), rounding.k
    for s in range(u.shape[0]):
        for j in range(k):
            d = rounding.Dt[j]
            w = d / np.maximum(f, 2.2250738585072014e-308)
            wmax, wmin = max(w.max(), 0.0), min(w.min(), 0.0)
            lo = -1.0 / wmax if wmax > 0.0 else -1e300
            hi = -1.0 / wmin if wmin < 0.0 else 1e300
            t = lo + u[s, j] * (hi - lo)
            f, y[j] = f + t * d, y[j] + t
            if every and (j + 1) % every == 0:
                r = min(((f - rounding.centre) / rounding.centre).min(), 0.0)
                if r < 0.0:
                    sc = (-1.0 / r) * v[s, (j + 1) // every - 1] ** (1.0 / k)
                    f, y = rounding.centre + sc * (f - rounding.centre), y * sc
    return f, y


@pytest.mark.parametrize("every", [0, 2])
def test_the_fused_sweep_kernel_is_the_two_pass_definition(every):
    """sweep_kernel (update fused with the next step's reduction) gives the numbers of the
    plain two-pass definition, with and without radial moves, on the 6-simplex."""
    r = frame(np.ones((1, 6)), [1.0], np.full(6, 1.0 / 6))
    rng = np.random.default_rng(5)
    y0 = 0.5 * sampler.near_boundary_start(r, rng)
    u, v = rng.random((3, r.k)), rng.random((3, max(r.k // max(every, 1), 1)))
    f, y = r.point(y0), y0.copy()
    sampler.sweep_kernel(f, y, r.Dt, u, r.centre, v, every)
    fr, yr = _reference_sweeps(r, y0, u, v, every)
    assert np.allclose(y, yr, rtol=1e-10, atol=1e-13) and np.allclose(f, fr, rtol=1e-10, atol=1e-13)
    assert not np.allclose(y, y0)


def test_a_z5_grain_matches_the_cone_sampling_of_the_transport_package():
    """The polytope of one Z = 5 grain at t = 1 (balance plus eq. 1's t): the FNE sampler and
    the transport package's pulling triangulation give the same force marginals."""
    theta = np.array([[0.3, 1.5, 2.6, 3.9, 5.1]])
    rng = np.random.default_rng(3)
    fc = cone.sample_slice(cone.simplices(theta), rng.random((1, 4000)), rng)[0]
    c, s = np.cos(theta[0]), np.sin(theta[0])
    A = np.stack([c, s, 0.5 * (np.abs(c) + np.abs(s))])
    r = frame(A, [0, 0, 1], fc.mean(axis=0))
    f = chain(r, 8000, rng, thin=2)
    for m in range(5):
        assert stats.ks_2samp(f[:, m], fc[:, m]).pvalue > 1e-3


def test_diagnostics_of_independent_and_stuck_chains():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((4, 4000))
    d = diagnostics.summary(x)
    assert abs(d["tau_int"] - 1) < 0.2 and abs(d["rhat"] - 1) < 0.01
    assert d["mc_error"] == pytest.approx(1 / np.sqrt(16000), rel=0.2)
    ar = np.zeros((4, 4000))  # AR(1), rho = 0.9: tau = 19
    for t in range(1, 4000):
        ar[:, t] = 0.9 * ar[:, t - 1] + rng.standard_normal(4)
    assert diagnostics.tau_int(ar) == pytest.approx(19, rel=0.25)
    assert diagnostics.split_rhat(x + np.arange(4)[:, None]) > 1.5  # chains that never met


# ------------------------------------------------------------------ networks of packings
def balanced(p: Packing, seed=0) -> Packing:
    """``p`` with strictly positive forces balancing every non-rattler (an LP: f >= 0.05 <f>,
    grains' rows zero, mean force 1), as a blocked packing has."""
    from edwards.fne.network import equilibrium_matrix, network_contacts

    cid = network_contacts(p)
    grains = np.flatnonzero(~p.rattler)
    A = equilibrium_matrix(
        p.contact_i[cid], p.contact_j[cid], p.contact_angle[cid], grains, p.n_grains
    )[: 2 * grains.size]
    c = np.random.default_rng(seed).random(cid.size)
    res = optimize.linprog(
        c,
        A_eq=np.vstack([A.toarray(), np.ones(cid.size)]),
        b_eq=np.r_[np.zeros(A.shape[0]), cid.size],
        bounds=(0.05, None),
        method="highs",
    )
    assert res.status == 0, res.message
    f = p.contact_force.copy()
    f[cid] = res.x * 1e-3
    other = np.setdiff1d(np.arange(f.size), cid)
    f[other] = 0.0
    return dataclasses.replace(p, contact_force=f)


@pytest.fixture(scope="module")
def lattice():
    return balanced(make_packing(n_side=9, seed=2, spacing=0.93))


def test_the_basis_spans_the_null_space(lattice):
    net = build_network(lattice)
    B = basis.null_space(net, np.random.default_rng(0))
    A, _ = net.reduced()
    assert B.shape == (net.n_contacts, net.k) and net.k > 0
    assert np.abs(A @ B).max() < 1e-12
    assert np.abs(B.T @ B - np.eye(net.k)).max() < 1e-12
    assert np.linalg.matrix_rank(A.toarray()) == net.rank == net.n_contacts - net.k


def test_loads_of_the_dem_forces_are_the_tables(lattice):
    grains, _ = packing_tables(lattice, 1.0, check_z=False)
    op = LoadOperator.of(lattice, 1.0)
    sh = op.shape(lattice.contact_force)
    assert np.array_equal(op.grain, grains["grain"])
    for k in ("w_x", "w_y", "t"):
        np.testing.assert_allclose(sh[k], grains[k], rtol=1e-13, atol=0)
    np.testing.assert_allclose(sh["s"], grains["s"], rtol=0, atol=1e-13)


@pytest.fixture(scope="module")
def lattice_run(lattice):
    return sample_packing(lattice, 1.0, FNESettings(n_chains=3, n_sweeps=60, thin=6, seed=4))


def test_samples_balance_and_z3_grains_keep_their_lami_s(lattice, lattice_run):
    run = lattice_run
    op = LoadOperator.of(lattice, 1.0)
    dem = op.shape(lattice.contact_force)
    t = run.snapshots["w_x"] + run.snapshots["w_y"]
    with np.errstate(invalid="ignore"):  # kept rattlers without rows: t = 0
        s = (run.snapshots["w_x"] - run.snapshots["w_y"]) / t
    z3 = (run.grains["z"] == 3) & ~run.grains["rattler"]
    assert z3.any() and s.shape[0] == 3 * 5
    np.testing.assert_allclose(s[:, z3], np.broadcast_to(dem["s"][z3], s[:, z3].shape), atol=1e-9)
    assert np.ptp(t[:, z3], axis=0).max() > 0  # their load t does move
    net = build_network(lattice)
    assert net.residual(run.contact_mean) < 1e-9
    assert set(run.diagnostics) >= {"sd_s_all", "p0", "projection"}


def test_same_seed_same_samples_and_the_file_round_trips(lattice, lattice_run, tmp_path):
    again = sample_packing(lattice, 1.0, FNESettings(n_chains=3, n_sweeps=60, thin=6, seed=4))
    np.testing.assert_array_equal(again.snapshots["w_x"], lattice_run.snapshots["w_x"])
    path = tmp_path / "seed2.h5"
    write_fne(lattice_run, path, seed=2, source="p.h5", params={"a": 1})
    back = read_fne(path)
    np.testing.assert_array_equal(back.snapshots["pf_force"], lattice_run.snapshots["pf_force"])
    assert back.network == lattice_run.network and back.diagnostics == lattice_run.diagnostics
    assert back.settings == lattice_run.settings and back.settings.radial_every == 0
    prov = summary_provenance([path], code="abc")
    assert prov["code"] == "abc" and set(prov["inputs"]) == {str(path)}
    body = path.read_bytes()[h5io.USERBLOCK :]
    assert prov["inputs"][str(path)] == hashlib.sha256(body).hexdigest()
    raw = bytearray(path.read_bytes())
    raw[-100] ^= 1
    path.write_bytes(bytes(raw))
    with pytest.raises(FNEFormatError, match="seed2.h5"):
        read_fne(path)
    with pytest.raises(FNEFormatError, match="seed2.h5"):  # no digest of a corrupted input
        summary_provenance([path])


def test_passing_the_forces_to_run_sweeps_gives_the_same_numbers():
    """run_sweeps(f=point(y)) skips one (M, k) product and changes no bit of the chain."""
    d = 6
    r = frame(np.ones((1, d)), [1.0], np.full(d, 1.0 / d))
    out = []
    for pass_f in (False, True):
        rng, y = np.random.default_rng(2), np.zeros(r.k)
        f, states = r.point(y), []
        for _ in range(50):
            f, y = sampler.run_sweeps(r, y, 1, rng, f=f if pass_f else None, radial_every=2)
            states.append(f)
        out.append(np.array(states))
    np.testing.assert_array_equal(out[0], out[1])


def test_radial_moves_are_recorded_and_keep_balance(lattice, tmp_path):
    """radial_every is a setting of the file; the chains with radial moves stay balanced and
    non-negative, and differ from the plain chains (the moves happen)."""
    s = FNESettings(n_chains=2, n_sweeps=20, thin=5, seed=4, radial_every=1, move="hit_and_run")
    run = sample_packing(lattice, 1.0, s)
    write_fne(run, tmp_path / "seed1.h5", seed=1, source="p.h5")
    assert read_fne(tmp_path / "seed1.h5").settings.radial_every == 1
    net = build_network(lattice)
    assert net.residual(run.contact_mean) < 1e-9 and run.snapshots["pf_force"].min() >= -1e-12
    plain = sample_packing(lattice, 1.0, dataclasses.replace(s, radial_every=0))
    assert not np.array_equal(plain.snapshots["w_x"], run.snapshots["w_x"])
    with pytest.raises(ValueError, match="radial_every"):
        FNESettings(radial_every=-1)


def test_billiard_move_in_sample_packing(lattice, tmp_path):
    """move = billiard is a setting of the file (with its length, cap and cache); same seed,
    same chains; balanced and non-negative; different from hit-and-run; refused with radial
    moves or an unknown move."""
    s = FNESettings(
        n_chains=2,
        n_sweeps=20,
        thin=5,
        seed=4,
        move="billiard",
        billiard_length=20.0,
        billiard_cache=8,
    )
    run = sample_packing(lattice, 1.0, s)
    write_fne(run, tmp_path / "seed1.h5", seed=1, source="p.h5")
    back = read_fne(tmp_path / "seed1.h5").settings
    assert (back.move, back.billiard_length, back.billiard_cache) == ("billiard", 20.0, 8)
    net = build_network(lattice)
    assert net.residual(run.contact_mean) < 1e-9 and run.snapshots["pf_force"].min() >= -1e-12
    assert np.array_equal(sample_packing(lattice, 1.0, s).traces, run.traces)
    plain = sample_packing(lattice, 1.0, dataclasses.replace(s, move="hit_and_run"))
    assert not np.array_equal(plain.snapshots["w_x"], run.snapshots["w_x"])
    with pytest.raises(ValueError, match="radial_every"):
        dataclasses.replace(s, radial_every=2)
    with pytest.raises(ValueError, match="move"):
        FNESettings(move="gibbs")


def test_pilot_rerounding_in_sample_packing(lattice, tmp_path):
    """reround_sweeps is a setting of the file; same seed, same chains; balanced and
    non-negative; not the plain chains; the pilot must lie inside the burn-in."""
    s = FNESettings(n_chains=3, n_sweeps=40, thin=5, seed=4, reround_sweeps=10, move="hit_and_run")
    lines = []
    run = sample_packing(lattice, 1.0, s, log=lines.append)
    assert any("re-rounded by the covariance of 30 pilot sweeps" in ln for ln in lines)
    again = sample_packing(lattice, 1.0, s)
    np.testing.assert_array_equal(again.traces, run.traces)
    np.testing.assert_array_equal(again.snapshots["w_x"], run.snapshots["w_x"])
    assert run.traces.shape[:2] == (3, 40) and run.snapshots["w_x"].shape[0] == 3 * 4
    np.testing.assert_array_equal(run.snapshots["chain"], np.repeat(np.arange(3), 4))
    net = build_network(lattice)
    assert net.residual(run.contact_mean) < 1e-9 and run.snapshots["pf_force"].min() >= -1e-12
    plain = sample_packing(lattice, 1.0, dataclasses.replace(s, reround_sweeps=0))
    np.testing.assert_array_equal(plain.traces[:, :10], plain.traces[:, :10])
    assert not np.array_equal(plain.snapshots["w_x"], run.snapshots["w_x"])
    write_fne(run, tmp_path / "seed1.h5", seed=1, source="p.h5")
    assert read_fne(tmp_path / "seed1.h5").settings == s
    with pytest.raises(ValueError, match="reround_sweeps"):
        FNESettings(n_sweeps=40, burn_in=0.5, reround_sweeps=21)


def _box_grain(forces=(2e-3, 2e-3, 1e-3, 1e-3)):
    """One disc of radius 0.5 touching the four walls of a unit box (isostatic: k = 0)."""
    p = geometry_packing([[0.0, 0.0]], [0.5], [-0.4999, 0.4999, -0.4998, 0.4998])
    f = np.array([forces[int(-j) - 1] for j in p.contact_j])
    return dataclasses.replace(p, contact_force=f)


def test_an_isostatic_network_returns_the_dem_forces():
    p = _box_grain()
    lines = []
    run = sample_packing(p, 0.0, FNESettings(seed=1), log=lines.append)
    assert run.network["k"] == 0 and run.starts == ["dem"]
    assert any(
        "isostatic network (k = 0" in ln and "exactly one state, the DEM's" in ln for ln in lines
    )
    np.testing.assert_array_equal(run.contact_mean, p.contact_force)
    np.testing.assert_allclose(run.snapshots["w_x"][0], [2e-3])


def test_refusals_name_the_file_and_the_reason(lattice):
    raw = make_packing(n_side=9, seed=2, spacing=0.93)  # overlaps, not balanced
    with pytest.raises(NetworkError, match=r"p\.h5: the DEM's forces do not balance"):
        build_network(raw, source="p.h5")
    # a grain between the two x walls and the floor: nothing holds it down (3 forces, 4 rows)
    p = geometry_packing([[0.0, -0.1]], [0.5], [-0.4999, 0.4999, -0.5999, 0.6])
    p = dataclasses.replace(
        p, contact_force=np.ones(p.contact_i.size) * 1e-3, rattler=np.zeros(1, bool)
    )
    net = build_network(p, source="q.h5", tolerance=np.inf)
    with pytest.raises(NetworkError, match=r"q\.h5: floppy modes"):
        basis.null_space(net, np.random.default_rng(0))
    zero = dataclasses.replace(
        lattice,
        contact_force=np.where(
            np.arange(lattice.contact_force.size) == 0, 0.0, lattice.contact_force
        ),
    )
    with pytest.raises(NetworkError, match=r"r\.h5: .*empty"):
        build_network(zero, source="r.h5")
    from edwards.tables.loads import BoundaryLayerError

    with pytest.raises(BoundaryLayerError, match="s.h5"):
        sample_packing(lattice, 50.0, FNESettings(), source="s.h5")


# ------------------------------------------------------------------ summary, report, figure
def test_summary_uses_the_study_estimators_and_the_report_states_the_answer(lattice, lattice_run):
    from edwards.fne.ensemble import member_values, summarise
    from edwards.figures import fne as fne_figure
    from edwards.report import fne as fne_report
    from edwards.stats import fits

    run = lattice_run
    summ = summarise([run, run], [2, 3])
    keep = ~run.grains["rattler"]
    # the DEM's own loads through the same path give the tables' fits
    g, _ = packing_tables(lattice, 1.0, check_z=False)
    nr = ~g["rattler"]
    dem = member_values(
        run.grains["z"][keep],
        run.grains["dem_w_x"][None, keep],
        run.grains["dem_w_y"][None, keep],
        lattice.contact_force[None, :4],
    )
    assert dem["beta_mle_all"][0] == pytest.approx(
        fits.fit_all(g["s"][nr], g["t"][nr])["beta"]["mle"].value, rel=1e-12
    )
    n = summ["numbers"]["sd_s_all"]
    # split R-hat of a few members per chain may lie below 1 (its (n - 1) / n term)
    assert n["sd"] > 0 and 0 < n["mc_error"] < n["sd"] and 0 < n["rhat"] < 1.5
    assert summ["n_members"] == 15 and summ["freedom"]["contact_sd_over_mean"] > 0
    z = 4
    rows = [
        {
            "quantity": q,
            "label": q,
            "z": z,
            "paper": 1.0,
            "dem": {"value": summ["numbers"][f"{k}_{z}"]["mean"], "ci95": [v0, v1]},
            "theory": {"full_by_z": {"value": 10.0}},
        }
        for q, k in fne_report.FNE_KEYS.items()
        if f"{k}_{z}" in summ["numbers"]
        for v0, v1 in [
            (summ["numbers"][f"{k}_{z}"]["mean"] - 1, summ["numbers"][f"{k}_{z}"]["mean"] + 1)
        ]
    ]
    sec = fne_report.section(summ, {"rows": rows, "modes": {"full_by_z": {}}})
    assert "what fails is the single-grain closure" in sec["answer"]
    assert "k/N" in sec["answer"] and "% of ⟨t⟩" in sec["answer"]
    md = "\n".join(fne_report.render(sec))
    assert md.startswith("## Which part of Edwards' construction fails")
    df = fne_figure.frame(sec)
    assert set(df["series"]) >= {"DEM", "FNE", "full_by_z", "paper", "flat single grain (Z - 2)"}
    # every chain's members' mean recorded, in the order of the chains' starts
    assert summ["chain_starts"] == run.starts
    bc = summ["numbers"]["beta_mle_all"]["by_chain"]
    assert len(bc) == len(run.starts) and np.mean(bc) == pytest.approx(
        summ["numbers"]["beta_mle_all"]["mean"], rel=1e-12
    )
    assert [c["start"] for c in sec["starts"]["chains"]] == run.starts


def test_the_answer_by_start_names_a_chain_that_disagrees():
    """report.fne.starts: the counts of the answer from each chain's members alone, and the
    chains' largest spread against the DEM's half-width; a chain whose mean leaves the DEM's
    interval changes its counts, and the sentence says the answer depends on the start."""
    from edwards.report import fne as fne_report

    def row(q, z, by_chain):
        return {
            "quantity": q,
            "z": z,
            "dem": {"value": 1.0, "ci95": [0.9, 1.1]},
            "fne": {"value": float(np.mean(by_chain)), "mc_error": 0.001, "by_chain": by_chain},
        }

    agree = fne_report.starts(
        [row("beta", 4, [1.0, 1.02]), row("sd_s", 4, [1.0, 1.0])], ["dem", "centre"]
    )
    assert [c["beta"] for c in agree["chains"]] == [[1, 1], [1, 1]]
    assert agree["spread"]["beta"]["fraction_of_dem_halfwidth"] == pytest.approx(0.2)
    assert "every start gives the answer above" in fne_report._starts_sentence(agree)
    split = fne_report.starts(
        [row("beta", 4, [1.0, 1.3]), row("sd_s", 3, [5.0, 9.0])], ["dem", "boundary"]
    )
    assert [c["beta"] for c in split["chains"]] == [[1, 1], [0, 1]]
    assert split["chains"][0]["sd_s"] == [0, 0]  # Z = 3's s: fixed by the fabric
    assert "depends on where the chains started" in fne_report._starts_sentence(split)
    # the FNE's widening: twice its Monte Carlo error, or half its chains' range if larger
    assert fne_report.fne_widening({"mc_error": 0.01, "by_chain": [1.0, 1.01]}) == 0.02
    assert fne_report.fne_widening({"mc_error": 0.01, "by_chain": [1.0, 1.1]}) == pytest.approx(
        0.05
    )
    assert fne_report.fne_widening(None) == 0.0


def test_cost_estimate_scales_with_pressure_and_a_large_network_is_refused(lattice):
    from edwards.fne.cost import estimate

    hr = {"move": "hit_and_run", "n_sweeps": 200}
    lo, hi = estimate(17000, 1e-4, hr), estimate(17000, 1e-2, hr)
    assert 300 < lo["k"] < 450 and hi["k"] > 10 * lo["k"]
    assert hi["memory_bytes"] > 5 * lo["memory_bytes"]
    assert hi["cpu_seconds"] > 50 * lo["cpu_seconds"]
    # the billiard: its column cache in the memory, its trajectories' cost by their length
    bl = estimate(17000, 1e-4, {"move": "billiard", "n_sweeps": 200, "billiard_cache": 1024})
    assert bl["memory_bytes"] - lo["memory_bytes"] == 8 * lo["contacts"] * 1024
    half = estimate(17000, 1e-4, {"move": "billiard", "n_sweeps": 200, "billiard_length": 80})
    assert lo["cpu_seconds"] < half["cpu_seconds"] < bl["cpu_seconds"]
    with pytest.raises(NetworkError, match=r"t\.h5: .* more than the"):
        sample_packing(lattice, 1.0, FNESettings(), source="t.h5", max_memory_bytes=1.0)


def test_the_report_names_a_chains_step_by_its_move(lattice_run):
    """The summary records the move; the report counts billiard trajectories, not sweeps."""
    from edwards.fne.ensemble import summarise
    from edwards.report import fne as fne_report

    summ = summarise([lattice_run], [1])
    assert summ["settings"]["move"] == lattice_run.settings.move
    assert fne_report.step_unit({"move": "billiard"}) == "trajectories"
    assert fne_report.step_unit({"move": "hit_and_run"}) == "sweeps"
    assert fne_report.step_unit({}) == "sweeps"  # a summary from before the move


def test_the_centre_is_the_analytic_centre_and_round_trips(lattice, lattice_run, tmp_path):
    """The stored centre maximises sum ln f over the polytope: B^T (1/f_c) = 0 on the null-space
    basis, f_c > 0, in balance; its loads are the LoadOperator's of f_c; the file keeps it and a
    file written without it reads with an empty centre."""
    from edwards.fne.ensemble import summarise

    net = build_network(lattice)
    B = basis.null_space(net, np.random.default_rng(0))
    fc, info = sampler.converged_centre(sampler.Rounding.of(net.dem_force, B).centre, B)
    assert info["converged"] and info["decrement"] < 1e-12
    assert fc.min() > 0 and net.residual(fc) < 1e-9
    assert np.abs(B.T @ (1.0 / fc)).max() < 1e-9 * np.abs(1.0 / fc).max()
    # the maximiser of sum ln f: every feasible step away lowers it
    rng = np.random.default_rng(3)
    for _ in range(20):
        d = B @ rng.standard_normal(net.k)
        t = 0.1 * sampler._max_step(fc, d)
        assert np.sum(np.log(fc + t * d)) < np.sum(np.log(fc))
    op = LoadOperator.of(lattice, 1.0)
    w_x, _ = op.loads(op.full_forces(net.contact, fc))
    run = lattice_run
    assert run.centre["w_x"].shape == (1, run.grains["grain"].size)
    np.testing.assert_allclose(run.centre["w_x"][0], w_x, rtol=1e-9, atol=1e-15)
    path = tmp_path / "c.h5"
    write_fne(run, path, seed=2, source="p.h5")
    back = read_fne(path)
    for k in ("w_x", "w_y", "pf_force"):
        np.testing.assert_array_equal(back.centre[k], run.centre[k])
    old = tmp_path / "old.h5"
    write_fne(dataclasses.replace(run, centre={}), old, seed=2, source="p.h5")
    assert read_fne(old).centre == {}
    summ = summarise([run, run], [2, 3])
    assert summ["centre"]["beta_mle_all"] is not None
    assert summarise([dataclasses.replace(run, centre={})], [2])["centre"] is None
    # every member kept, ordered as the snapshots (chain, then sweep)
    assert len(summ["members"]["sd_s_all"]) == summ["n_members"] == 15
    assert np.mean(summ["members"]["sd_s_all"]) == pytest.approx(
        summ["numbers"]["sd_s_all"]["mean"], rel=1e-12
    )


def test_an_isostatic_network_has_its_dem_state_as_centre():
    p = _box_grain()
    run = sample_packing(p, 0.0, FNESettings(seed=1))
    np.testing.assert_array_equal(run.centre["w_x"], run.snapshots["w_x"])


def test_a_failed_random_completion_is_drawn_again_and_the_first_kept(lattice, monkeypatch):
    """A completion that misses a null direction (here: rows of zeros, singular) is redrawn;
    a success on the first draw is the basis the function always gave; COMPLETIONS failures
    in a row refuse the network, naming every reason."""
    net = build_network(lattice)
    first = basis.null_space(net, np.random.default_rng(0))
    real = basis.completion_rows
    calls = []

    def flaky(k, m, rng, nnz=basis.ROW_NNZ):
        calls.append(k)
        rows = real(k, m, rng, nnz)
        return rows * 0.0 if len(calls) == 1 else rows

    monkeypatch.setattr(basis, "completion_rows", flaky)
    B = basis.null_space(net, np.random.default_rng(0))
    A, _ = net.reduced()
    assert len(calls) == 2 and B.shape == first.shape and np.abs(A @ B).max() < 1e-12
    monkeypatch.setattr(basis, "completion_rows", lambda k, m, rng, nnz=4: real(k, m, rng) * 0)
    with pytest.raises(NetworkError, match=r"floppy modes: 4 random completions .*singular"):
        basis.null_space(net, np.random.default_rng(0))
    monkeypatch.setattr(basis, "completion_rows", real)
    np.testing.assert_array_equal(basis.null_space(net, np.random.default_rng(0)), first)
