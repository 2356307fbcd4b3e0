r"""The transport equation of Metzger & Donahue (PRL 2005), eqs. (2)-(4), solved numerically.

One grain with Z = 4 frictionless contacts at angles :math:`\theta_1..\theta_4` carries normal
forces :math:`f_\gamma \ge 0`; its Cartesian loads are (eq. 1)

.. math::

    w_x = \tfrac12 \sum_\gamma f_\gamma |\cos\theta_\gamma|, \qquad
    w_y = \tfrac12 \sum_\gamma f_\gamma |\sin\theta_\gamma|,
    \qquad t = w_x + w_y, \quad s = (w_x - w_y)/t .

The maximum-entropy density of single-grain states (eq. 3) and the contact-force distribution
it implies (eq. 2) form a recursion, solved here as a fixed point:

.. math::

    \rho_g(w, \theta) = G(\theta)\, e^{-\lambda_x w_x - \lambda_y w_y}
        \prod_{\gamma=1}^4 P_{f\theta}(f_\gamma, \theta_\gamma)^{1/2}\, \Theta(f_\gamma),
    \qquad
    P_{f\theta}(f, \theta) = \Big\langle \tfrac14 \sum_\gamma \delta(\theta - \theta_\gamma)
        \delta(f - f_\gamma) \Big\rangle_{\rho_g} .

Method (see ``shared/design/theory.md``)
---------------------------------------
* **Fabrics.** ``F`` angle quadruples drawn from :math:`P_{4\theta}` (the Z = 4 non-rattler
  grains of the packings, :func:`fabric_from_tables`, or a synthetic isotropic hard-core fabric,
  :func:`synthetic_fabric`). :math:`G` holds :math:`P_{4\theta}` fixed: every fabric carries
  weight ``1/F`` and the states of a fabric are normalised among themselves.
* **Stable cone (ray form).** For a fixed fabric the stable loads form a cone spanned by the (at
  most two) three-contact equilibria with non-negative forces (Lami,
  :math:`f_i \propto \sin(\theta_k-\theta_j)`), each normalised to ``t = 1``
  (:func:`stable_rays`). A state is ``a r_1 + b r_2`` with ``a, b >= 0``, ``t = a + b``,
  forces :math:`f = a f^{(1)} + b f^{(2)}` and ``s = u s_1 + (1-u) s_2`` with ``u = a/t``. The
  flat measure :math:`d^2w` is a per-fabric constant times ``da db = t dt du``; that constant is
  absorbed by :math:`G`. Singular fabrics (coincident or diametric contacts, the singular sets
  of the 4x4 solve) are handled exactly: their stable interval in ``s`` shrinks to a point.
  :func:`solve_forces_4x4` is the independent 4x4 oracle used by the tests.
* **Load samples.** For every fabric ``L`` stratified (Latin-hypercube) samples
  ``t ~ Gamma(2, scale)``, ``u ~ U(0, 1)``, drawn once and reused every iteration, so the
  iteration is a deterministic map whose convergence is measurable. The proposal's density is
  divided out in the log domain (importance weights).
* **Iteration.** Log weights :math:`\ln W = -\lambda\cdot w + \tfrac12\sum_\gamma \ln P(f_\gamma,
  \theta_\gamma) + \ln(t/q(t))`, per-fabric maximum subtracted before exponentiating,
  normalised per fabric; :math:`P_{f\theta}` is histogrammed from the weighted contacts with
  forces in units of the mean contact force (the free force scale), its far tail blended into an
  exponential fit where the histogram is thin (an empty bin would give an absorbing
  :math:`\ln P = -\infty`), and the next iteration uses its log, interpolated linearly in ``f``.
* **Start.** The flat-measure solution (no :math:`P^{1/2}` factor, :math:`\lambda_x = \lambda_y`),
  or an analytic ``exponential`` / ``gamma2`` start (used to test that the fixed point does not
  depend on the start).
* **Loading.** ``ratio == 1`` ("isotropic") solves at :math:`\lambda = 0`: the scaling identity
  :math:`\lambda_x\langle w_x\rangle + \lambda_y\langle w_y\rangle = 0` makes that the strict
  fixed point. Other ratios :math:`R = \langle w_x\rangle/\langle w_y\rangle` use
  :math:`\lambda = \mu(1, -R)` (opposite signs, the identity holds by construction) with
  :math:`\mu` found by root finding at every iteration; :math:`\lambda` is in units of the
  inverse mean contact force.
  *Caveat, measured:* with multipliers of opposite sign the factor :math:`e^{|\lambda_x| w_x}`
  is bounded only by :math:`\prod P^{1/2}`; for states carried by a near-axial diametric pair
  this makes the force tail heavier at every iteration, so the anisotropic fixed point is held
  by the finite load samples: ``history['mean_force']`` departs from 1 (the scaling identity;
  a warning is logged beyond 2 %) and the answer depends on ``n_loads``/``t_scale_factor``.
  Ratios outside what the samples can reach raise ``ValueError`` before iterating.
* **Modes.** ``full``: eqs. (2)-(3). ``separable``: eq. (4),
  :math:`\rho_g \approx \rho_w(w)\rho_\theta(\theta)\Theta_S`, where :math:`\rho_w(w) =
  e^{-\lambda\cdot w} h(w)` and :math:`h(w)` is the ensemble average of
  :math:`\prod P^{1/2}` over the states found at ``w`` (binned on a ``(t, s)`` grid) -- the load
  factor no longer sees the individual fabric except through :math:`\Theta_S`. ``flat``: the
  flat measure alone (a diagnostic with exact results: per fabric ``t ~ Gamma(2, lambda)``).
* **Convergence.** Stop when the L1 change of the :math:`P_{f\theta}` bin masses is below
  ``tolerance_l1`` and :math:`\sigma` (``mle``) and :math:`\beta` (``mle`` and ``moments``)
  change by less than ``tolerance_params`` (relative) between iterations.

Fits (weighted samples)
-----------------------
:math:`\sigma` of :math:`P_s(s) \propto \cos(\pi s/2)\, e^{-s^2/2\sigma^2}` on ``[-1, 1]``:
``mle`` (moment matching of :math:`\langle s^2\rangle`, exact maximum likelihood for this family)
and ``lsq`` (least squares of the normalised density on the ``P_s`` histogram).
:math:`\beta` of :math:`P_t(t) \propto t^{\beta-1} e^{-\beta t}` with ``t`` normalised by its
mean: ``moments`` (1/Var t), ``mle`` (Gamma shape with mean 1), ``lsq`` (normalised density on
the histogram), ``lsq_log`` (the same on log P_t, populated bins with t <= 3.5), ``tail``
(log P_t for
``t in [1.5, 3.5]`` with free amplitude). ``lsq_log`` is the estimator compared with the
paper's :math:`\beta = 5` (the paper judged its fits on semilogarithmic plots).

File layout of ``results/<scene>/theory/<loading>.h5`` (format version 1)
-------------------------------------------------------------------------
Root attributes: ``format_version``, ``loading``, ``ratio_target``, ``ratio_achieved``,
``mode``, ``fabric_source`` (text), ``n_fabrics`` (used), ``n_fabrics_dropped`` (no stable
state), ``n_loads``, ``seed``, ``converged`` (bool), ``iterations``, ``lambda_x``,
``lambda_y``, ``mean_ess`` (mean per-fabric effective sample size), ``beta_paper_estimator``,
plus provenance (``package_version``, ``versions``, ``git_commit``, ``parameters`` JSON).

``grids/``     bin edges: ``f_edges`` (n_f+1,) f/<f> on [0, f_max]; ``phi_edges`` (n_phi+1,)
               folded contact angle in [0, pi/2] (rad); ``fx_edges`` (n_x+1,) f_x/<f>;
               ``s_edges`` (n_s+1,) on [-1, 1]; ``t_edges`` (n_t+1,) t/<t> on [0, t_max].
``densities/`` ``P_ftheta`` (n_f, n_phi): joint density per unit f/<f> per radian of the full
               angle theta in [0, 2 pi) (folded bin mass / (4 dphi df)), so that its integral
               over f and theta is 1 minus the mass beyond f_max; ``P_f`` (n_f,), ``P_x``
               (n_x,), ``P_s`` (n_s,), ``P_t`` (n_t,): densities per unit of their variable,
               normalised to total weight 1 (mass beyond the grid is omitted, not folded in).
``fits/``      attributes ``sigma_<est>`` for est in ``SIGMA_ESTIMATORS`` and ``beta_<est>`` for
               est in ``BETA_ESTIMATORS``.
``history/``   1-D per-iteration datasets: ``l1``, ``sigma``, ``beta_mle``, ``beta_moments``,
               ``ratio``, ``lambda_x``, ``lambda_y``, ``mean_ess``, ``mean_force`` (the
               ensemble's mean contact force in the units of the P used to weight it; 1 at a
               true fixed point by the scaling identity) (iteration 0 = the start).

Folding: the loads depend on ``theta`` only through ``|cos theta|`` and ``|sin theta|``, so
:math:`P_{f\theta}` is estimated in the folded angle
:math:`\phi = \arctan(|\sin\theta|/|\cos\theta|)\in[0,\pi/2]`; this assumes the fabric is
statistically symmetric under reflections in the axes (true for an isotropic packing).
Forces are in units of the mean contact force <f>; ``f_x = f |cos theta|`` likewise.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from numba import njit
from scipy import optimize, special, stats

FORMAT_VERSION = 1
MODES = ("full", "separable", "flat")
INITIALS = ("flat", "exponential", "gamma2")
SIGMA_ESTIMATORS = ("mle", "lsq")
BETA_ESTIMATORS = ("moments", "mle", "lsq", "lsq_log", "tail")
#: The beta estimator compared with the paper's beta = 5.
BETA_PAPER_ESTIMATOR = "lsq_log"
SIGMA_BOUNDS = (1e-3, 1e3)
BETA_BOUNDS = (1e-2, 1e4)

#: Default histogram grids (documented in the module docstring).
GRID_DEFAULTS = dict(n_f=80, f_max=10.0, n_phi=9, n_x=80, x_max=10.0, n_s=40, n_t=50, t_max=5.0)


# ----------------------------------------------------------------------------------------------
# Fabrics
# ----------------------------------------------------------------------------------------------

def synthetic_fabric(n: int, min_separation_deg: float, rng: np.random.Generator) -> np.ndarray:
    r"""Isotropic hard-core fabric: ``n`` quadruples of contact angles, shape (n, 4), radians.

    Four angles uniform on the circle conditioned on every circular gap being at least
    :math:`d` = ``min_separation_deg``: the gaps are :math:`d + (2\pi - 4d)\,D` with
    :math:`D \sim \mathrm{Dirichlet}(1,1,1,1)` (exact for i.i.d. uniform points), rotated by a
    uniform angle. Quadruples with a gap of :math:`\ge \pi` (all contacts in one half plane, no
    stable state) are redrawn. Angles are sorted, in :math:`[0, 2\pi)`.
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n = {n} fabrics: need at least 1")
    d = np.deg2rad(float(min_separation_deg))
    if not 0.0 <= min_separation_deg < 90.0:
        raise ValueError(f"min_separation_deg = {min_separation_deg}: need 0 <= value < 90")
    out = np.empty((0, 4))
    while out.shape[0] < n:
        m = 2 * (n - out.shape[0]) + 16
        gaps = d + (2 * np.pi - 4 * d) * rng.dirichlet(np.ones(4), size=m)
        keep = gaps.max(axis=1) < np.pi - 1e-9
        gaps = gaps[keep]
        start = rng.uniform(0.0, 2 * np.pi, size=(gaps.shape[0], 1))
        ang = np.mod(start + np.cumsum(gaps, axis=1) - gaps[:, :1], 2 * np.pi)
        out = np.vstack([out, np.sort(ang, axis=1)])
    return out[:n].copy()


def fabric_from_tables(grains, contacts, z: int = 4) -> np.ndarray:
    """Contact angles of the non-rattler grains with ``z`` contacts: shape (F, z), radians.

    ``grains`` and ``contacts`` are pandas DataFrames in the ``ensemble.h5`` format (columns
    ``seed, grain, z, rattler`` and ``seed, grain, angle``). Rows are sorted by (seed, grain)
    and the angles of a grain by value, so the result is deterministic. A grain whose number of
    contact rows differs from ``z`` raises ``ValueError`` naming it.
    """
    for name, df, cols in (("grains", grains, ("seed", "grain", "z", "rattler")),
                           ("contacts", contacts, ("seed", "grain", "angle"))):
        missing = [c for c in cols if c not in df.columns]
        if missing:
            raise ValueError(f"{name} table lacks column(s) {missing}")
    sel = grains.loc[(grains["z"].to_numpy() == z) & ~grains["rattler"].to_numpy().astype(bool),
                     ["seed", "grain"]]
    if len(sel) == 0:
        return np.empty((0, z))
    c = contacts[["seed", "grain", "angle"]].merge(sel, on=["seed", "grain"], how="inner")
    c = c.sort_values(["seed", "grain", "angle"], kind="mergesort")
    counts = c.groupby(["seed", "grain"], sort=True).size()
    bad = counts[counts != z]
    if len(sel.drop_duplicates()) != len(counts):
        missing = len(sel.drop_duplicates()) - len(counts)
        raise ValueError(f"{missing} grain(s) with z == {z} have no contact rows")
    if len(bad):
        (seed, grain), cnt = next(iter(bad.items()))
        raise ValueError(f"grain (seed={seed}, grain={grain}) has z == {z} but {cnt} contact "
                         f"rows")
    ang = np.mod(c["angle"].to_numpy(dtype=np.float64), 2 * np.pi)
    return np.sort(ang.reshape(-1, z), axis=1)


def read_fabric(path, z: int = 4) -> np.ndarray:
    """Fabric (F, z) of an ``ensemble.h5`` file (groups ``grains``, ``contacts``), via h5py."""
    import h5py
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"fabric input {path} does not exist")
    with h5py.File(path, "r") as h5:
        for g, cols in (("grains", ("seed", "grain", "z", "rattler")),
                        ("contacts", ("seed", "grain", "angle"))):
            if g not in h5:
                raise ValueError(f"{path}: group {g!r} missing")
            for col in cols:
                if col not in h5[g]:
                    raise ValueError(f"{path}: dataset {g}/{col} missing")
        grains = pd.DataFrame({c: h5["grains"][c][()] for c in ("seed", "grain", "z",
                                                                "rattler")})
        contacts = pd.DataFrame({c: h5["contacts"][c][()] for c in ("seed", "grain", "angle")})
    return fabric_from_tables(grains, contacts, z=z)


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """Independent, reproducible generator for one purpose: ``stream`` in ("fabric", "loads").

    Built from ``numpy.random.SeedSequence(seed, spawn_key=(k,))`` so the synthetic fabric (or
    the subsample of the packings' fabric) and the load samples never share random numbers.
    """
    keys = {"fabric": 0, "loads": 1}
    if stream not in keys:
        raise ValueError(f"stream = {stream!r}: choose from {sorted(keys)}")
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(keys[stream],)))


def check_fabric(theta) -> np.ndarray:
    """Validate a fabric: float64 array (F, 4) of finite angles (radians); returned mod 2 pi."""
    theta = np.asarray(theta, dtype=np.float64)
    if theta.ndim != 2 or theta.shape[1] != 4 or theta.shape[0] < 1:
        raise ValueError(f"fabric must have shape (F >= 1, 4), got {theta.shape}")
    if not np.all(np.isfinite(theta)):
        i = int(np.argwhere(~np.isfinite(theta))[0, 0])
        raise ValueError(f"fabric row {i} has a non-finite angle: {theta[i].tolist()}")
    return np.mod(theta, 2 * np.pi)


# ----------------------------------------------------------------------------------------------
# Geometry of one fabric: the stable cone
# ----------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _rays_kernel(theta, tol):
    F = theta.shape[0]
    rf = np.zeros((F, 2, 4))
    rs = np.zeros((F, 2))
    nray = np.zeros(F, np.int64)
    cand = np.zeros((4, 4))
    cs = np.zeros(4)
    ac = np.zeros(4)
    asn = np.zeros(4)
    for i in range(F):
        for g in range(4):
            ac[g] = abs(np.cos(theta[i, g]))
            asn[g] = abs(np.sin(theta[i, g]))
        nc = 0
        for drop in range(4):
            j = -1
            k = -1
            m = -1
            for g in range(4):
                if g == drop:
                    continue
                if j < 0:
                    j = g
                elif k < 0:
                    k = g
                else:
                    m = g
            v = np.zeros(4)
            v[j] = np.sin(theta[i, m] - theta[i, k])
            v[k] = np.sin(theta[i, j] - theta[i, m])
            v[m] = np.sin(theta[i, k] - theta[i, j])
            scale = max(abs(v[j]), max(abs(v[k]), abs(v[m])))
            if scale < 1e-12:
                continue
            tot = v[j] + v[k] + v[m]
            sgn = 1.0 if tot >= 0.0 else -1.0
            ok = True
            for g in range(4):
                v[g] = sgn * v[g] / scale
                if v[g] < -tol:
                    ok = False
                if v[g] < 0.0:
                    v[g] = 0.0
            if not ok:
                continue
            t = 0.0
            for g in range(4):
                t += 0.5 * v[g] * (ac[g] + asn[g])
            if t <= 0.0:
                continue
            wx = 0.0
            for g in range(4):
                v[g] /= t
                wx += 0.5 * v[g] * ac[g]
            dup = False
            for c in range(nc):
                d = 0.0
                for g in range(4):
                    d += abs(cand[c, g] - v[g])
                if d < 1e-9:
                    dup = True
            if dup:
                continue
            for g in range(4):
                cand[nc, g] = v[g]
            cs[nc] = 2.0 * wx - 1.0
            nc += 1
        nray[i] = nc
        if nc == 0:
            continue
        # the two extreme rays: the most distant pair of candidates (all lie on the cone's edges)
        b0 = 0
        b1 = 0
        best = -1.0
        for c0 in range(nc):
            for c1 in range(c0, nc):
                d = 0.0
                for g in range(4):
                    d += abs(cand[c0, g] - cand[c1, g])
                if d > best:
                    best = d
                    b0 = c0
                    b1 = c1
        if cs[b1] > cs[b0]:
            b0, b1 = b1, b0
        for g in range(4):
            rf[i, 0, g] = cand[b0, g]
            rf[i, 1, g] = cand[b1, g]
        rs[i, 0] = min(1.0, max(-1.0, cs[b0]))
        rs[i, 1] = min(1.0, max(-1.0, cs[b1]))
    return rf, rs, nray


def stable_rays(theta, tol: float = 1e-9):
    r"""The two extreme rays of each fabric's stable cone (ray form of :math:`\Theta_S`).

    Parameters
    ----------
    theta : (F, 4) contact angles, radians.
    tol : relative tolerance below which a Lami force counts as zero.

    Returns
    -------
    forces : (F, 2, 4) contact forces of ray 1 and ray 2, each normalised to ``t = 1``
        (Lami's theorem on three contacts, :math:`f_i \propto \sin(\theta_k - \theta_j)`).
    s : (F, 2) the rays' ``s``, ray 1 the larger (``s_1 >= s_2``); the stable states of the
        fabric have ``s`` in ``[s_2, s_1]``.
    n_rays : (F,) int, distinct three-contact equilibria found: 0 = no stable state (contacts in
        one half plane), 1 = the cone is a single ray (both rays equal).
    """
    theta = check_fabric(theta)
    return _rays_kernel(theta, float(tol))


def solve_forces_4x4(theta, w_x, w_y) -> np.ndarray:
    r"""Contact forces from the 4x4 linear solve :math:`M f = (0, 0, 2w_x, 2w_y)` (oracle).

    Rows of :math:`M`: :math:`\cos\theta_\gamma`, :math:`\sin\theta_\gamma`,
    :math:`|\cos\theta_\gamma|`, :math:`|\sin\theta_\gamma|`. ``theta`` (N, 4) radians, ``w_x``,
    ``w_y`` (N,); returns (N, 4). Singular fabrics (see the design note) give ``nan`` rows; the
    production code uses the ray form instead.
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=np.float64))
    n = theta.shape[0]
    M = np.stack([np.cos(theta), np.sin(theta), np.abs(np.cos(theta)), np.abs(np.sin(theta))],
                 axis=1)
    rhs = np.zeros((n, 4))
    rhs[:, 2] = 2 * np.broadcast_to(np.asarray(w_x, dtype=np.float64), (n,))
    rhs[:, 3] = 2 * np.broadcast_to(np.asarray(w_y, dtype=np.float64), (n,))
    out = np.full((n, 4), np.nan)
    cond = np.linalg.cond(M)
    good = np.isfinite(cond) & (cond < 1e12)
    if good.any():
        out[good] = np.linalg.solve(M[good], rhs[good][..., None])[..., 0]
    return out


def fold_angle(theta) -> np.ndarray:
    r"""Folded angle :math:`\phi = \operatorname{atan2}(|\sin\theta|, |\cos\theta|)\in[0,\pi/2]`."""
    theta = np.asarray(theta, dtype=np.float64)
    return np.arctan2(np.abs(np.sin(theta)), np.abs(np.cos(theta)))


# ----------------------------------------------------------------------------------------------
# Load samples
# ----------------------------------------------------------------------------------------------

def load_samples(n_fabrics: int, n_loads: int, t_scale: float, rng: np.random.Generator):
    r"""Stratified load samples for every fabric: ``t`` and ``u``, each (F, L).

    Latin hypercube per fabric: ``t = Q((pi_k + U)/L)`` with ``Q`` the quantile function of
    :math:`\mathrm{Gamma}(2, \text{scale} = t_\text{scale})` and ``u = (pi'_k + U')/L``, with
    independent random permutations ``pi, pi'`` and uniforms ``U, U'``. The proposal density
    in ``(a, b) = (u t, (1-u) t)`` is :math:`q = t e^{-t/t_s}/t_s^2 / t`, so the flat-measure
    importance weight is :math:`\propto e^{t/t_s}` (:func:`_log_proposal_correction`).
    """
    F, L = int(n_fabrics), int(n_loads)
    base = np.broadcast_to(np.arange(L, dtype=np.float64), (F, L))
    p1 = rng.permuted(base, axis=1)
    p2 = rng.permuted(base, axis=1)
    q1 = (p1 + rng.uniform(size=(F, L))) / L
    q2 = (p2 + rng.uniform(size=(F, L))) / L
    q1 = np.clip(q1, 1e-12, 1 - 1e-12)
    t = stats.gamma.ppf(q1, a=2.0, scale=t_scale)
    return np.ascontiguousarray(t), np.ascontiguousarray(q2)


def _log_proposal_correction(t, t_scale):
    """log of (flat measure da db) / (proposal density), up to a constant: t / t_scale."""
    return t / t_scale


# ----------------------------------------------------------------------------------------------
# Numba kernels (hot paths)
# ----------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True, inline="always")
def _interp_logp(f, p, logp, slope, df):
    nf = logp.shape[1]
    x = f / df - 0.5
    if x <= 0.0:
        return logp[p, 0]
    if x >= nf - 1:
        return logp[p, nf - 1] + slope[p] * (f - (nf - 0.5) * df)
    j = int(x)
    r = x - j
    return (1.0 - r) * logp[p, j] + r * logp[p, j + 1]


@njit(cache=True, nogil=True)
def _log_pfactor(t, u, rf, phib, logp, slope, df):
    r"""A_ik = 1/2 sum_gamma log P(f_gamma, phi_gamma) for every state; (F, L)."""
    F, L = t.shape
    out = np.empty((F, L))
    for i in range(F):
        for k in range(L):
            a = t[i, k] * u[i, k]
            b = t[i, k] - a
            acc = 0.0
            for g in range(4):
                f = a * rf[i, 0, g] + b * rf[i, 1, g]
                acc += _interp_logp(f, phib[i, g], logp, slope, df)
            out[i, k] = 0.5 * acc
    return out


@njit(cache=True, nogil=True)
def _weights(base, t, u, rs, lam_x, lam_y, W):
    """Per-fabric softmax of base - lam.w into W (F, L), fabric totals 1/F; returns <w_x>, <w_y>,
    mean per-fabric effective sample size."""
    F, L = t.shape
    mwx = 0.0
    mwy = 0.0
    ess = 0.0
    for i in range(F):
        wx1 = 0.5 * (1.0 + rs[i, 0])
        wx2 = 0.5 * (1.0 + rs[i, 1])
        mx = -np.inf
        for k in range(L):
            wx = t[i, k] * (u[i, k] * wx1 + (1.0 - u[i, k]) * wx2)
            wy = t[i, k] - wx
            v = base[i, k] - lam_x * wx - lam_y * wy
            W[i, k] = v
            if v > mx:
                mx = v
        tot = 0.0
        for k in range(L):
            e = np.exp(W[i, k] - mx)
            W[i, k] = e
            tot += e
        sq = 0.0
        for k in range(L):
            W[i, k] = W[i, k] / tot
            sq += W[i, k] * W[i, k]
            wx = t[i, k] * (u[i, k] * wx1 + (1.0 - u[i, k]) * wx2)
            mwx += W[i, k] * wx
            mwy += W[i, k] * (t[i, k] - wx)
            W[i, k] /= F
        ess += 1.0 / sq
    return mwx / F, mwy / F, ess / F


@njit(cache=True, nogil=True)
def _gap(base, t, u, rs, mu, ratio):
    """<w_x - R w_y> under per-fabric softmax of base - mu (w_x - R w_y); decreasing in mu."""
    F, L = t.shape
    acc = 0.0
    for i in range(F):
        wx1 = 0.5 * (1.0 + rs[i, 0])
        wx2 = 0.5 * (1.0 + rs[i, 1])
        mx = -np.inf
        for k in range(L):
            wx = t[i, k] * (u[i, k] * wx1 + (1.0 - u[i, k]) * wx2)
            g = wx - ratio * (t[i, k] - wx)
            v = base[i, k] - mu * g
            if v > mx:
                mx = v
        tot = 0.0
        num = 0.0
        for k in range(L):
            wx = t[i, k] * (u[i, k] * wx1 + (1.0 - u[i, k]) * wx2)
            g = wx - ratio * (t[i, k] - wx)
            e = np.exp(base[i, k] - mu * g - mx)
            tot += e
            num += e * g
        acc += num / tot
    return acc / F


@njit(cache=True, nogil=True)
def _gap_limits(t, u, rs, ratio):
    """<w_x - R w_y> in the limits mu -> -inf (each fabric's max) and mu -> +inf (min)."""
    F, L = t.shape
    hi = 0.0
    lo = 0.0
    for i in range(F):
        wx1 = 0.5 * (1.0 + rs[i, 0])
        wx2 = 0.5 * (1.0 + rs[i, 1])
        gmax = -np.inf
        gmin = np.inf
        for k in range(L):
            wx = t[i, k] * (u[i, k] * wx1 + (1.0 - u[i, k]) * wx2)
            g = wx - ratio * (t[i, k] - wx)
            gmax = max(gmax, g)
            gmin = min(gmin, g)
        hi += gmax
        lo += gmin
    return hi / F, lo / F


@njit(cache=True, nogil=True)
def _accumulate(W, t, u, rf, rs, phib, cabs, df, nf, nphi, dx, nx, ns, dt, nt):
    """Weighted histograms and moments of one iteration.

    Returns ``hfp`` (n_f, n_phi) bin masses of f/<f>, ``hcic`` the same deposited
    cloud-in-cell between bin centres (used inside the iteration, continuous in <f>), ``hsq``
    its sums of squared weights, ``hx`` (n_x,), ``hs`` (n_s,), ``ht`` (n_t,) bin masses,
    ``mom`` = (<s^2>, <t/<t>>, <(t/<t>)^2>, <log(t/<t>)>, <s>, mass beyond f_max), <f>, <t>.
    """
    F, L = t.shape
    mf = 0.0
    mt = 0.0
    for i in range(F):
        for k in range(L):
            mf += W[i, k] * 0.25 * (rf[i, 0, 0] + rf[i, 0, 1] + rf[i, 0, 2] + rf[i, 0, 3]) \
                * t[i, k] * u[i, k]
            mf += W[i, k] * 0.25 * (rf[i, 1, 0] + rf[i, 1, 1] + rf[i, 1, 2] + rf[i, 1, 3]) \
                * t[i, k] * (1.0 - u[i, k])
            mt += W[i, k] * t[i, k]
    hfp = np.zeros((nf, nphi))
    hcic = np.zeros((nf, nphi))
    hsq = np.zeros((nf, nphi))
    hx = np.zeros(nx)
    hs = np.zeros(ns)
    ht = np.zeros(nt)
    mom = np.zeros(6)  # <s^2>, <tn>, <tn^2>, <log tn>, <s>, overflow f
    ds = 2.0 / ns
    for i in range(F):
        for k in range(L):
            w = W[i, k]
            a = t[i, k] * u[i, k] / mf
            b = t[i, k] * (1.0 - u[i, k]) / mf
            wq = 0.25 * w
            for g in range(4):
                f = a * rf[i, 0, g] + b * rf[i, 1, g]
                p = phib[i, g]
                j = int(f / df)
                if j < nf:
                    hfp[j, p] += wq
                else:
                    mom[5] += wq
                # cloud-in-cell deposit between bin centres: continuous in <f>
                x = f / df - 0.5
                if x <= 0.0:
                    hcic[0, p] += wq
                    hsq[0, p] += wq * wq
                elif x < nf - 1:
                    jc = int(x)
                    r = x - jc
                    hcic[jc, p] += (1.0 - r) * wq
                    hcic[jc + 1, p] += r * wq
                    hsq[jc, p] += ((1.0 - r) * wq) ** 2
                    hsq[jc + 1, p] += (r * wq) ** 2
                jx = int(f * cabs[i, g] / dx)
                if jx < nx:
                    hx[jx] += wq
            s = u[i, k] * rs[i, 0] + (1.0 - u[i, k]) * rs[i, 1]
            js = int((s + 1.0) / ds)
            if js >= ns:
                js = ns - 1
            if js < 0:
                js = 0
            hs[js] += w
            tn = t[i, k] / mt
            jt = int(tn / dt)
            if jt < nt:
                ht[jt] += w
            mom[0] += w * s * s
            mom[1] += w * tn
            mom[2] += w * tn * tn
            mom[3] += w * np.log(tn)
            mom[4] += w * s
    return hfp, hcic, hsq, hx, hs, ht, mom, mf, mt


@njit(cache=True, nogil=True)
def _conditional_logmean(A, Wprev, cell, ncell):
    """log of the Wprev-weighted mean of exp(A) within each (t, s) cell, mapped back: (F, L)."""
    F, L = A.shape
    mx = np.full(ncell, -np.inf)
    for i in range(F):
        for k in range(L):
            c = cell[i, k]
            if A[i, k] > mx[c]:
                mx[c] = A[i, k]
    num = np.zeros(ncell)
    den = np.zeros(ncell)
    for i in range(F):
        for k in range(L):
            c = cell[i, k]
            num[c] += Wprev[i, k] * np.exp(A[i, k] - mx[c])
            den[c] += Wprev[i, k]
    out = np.empty((F, L))
    for i in range(F):
        for k in range(L):
            c = cell[i, k]
            if den[c] > 0.0 and num[c] > 0.0:
                out[i, k] = mx[c] + np.log(num[c] / den[c])
            else:
                out[i, k] = A[i, k]
    return out


# ----------------------------------------------------------------------------------------------
# The force density used inside the iteration: tail smoothing in the log domain
# ----------------------------------------------------------------------------------------------

def smooth_log_density(hist, hist_sq, df: float, n_blend: float = 10.0, f_fit_min: float = 1.0,
                       min_slope: float = -0.1):
    r"""Log force density per folded-angle column with an exponential far tail: (n_phi, n_f).

    ``hist`` (n_f, n_phi) weighted bin masses, ``hist_sq`` the sums of squared weights (so
    :math:`n_\mathrm{eff} = h^2/h_2` per bin). Per column: :math:`p_j` = density of
    :math:`f/\langle f\rangle`; a weighted (by :math:`n_\mathrm{eff}`) least-squares line
    :math:`\ln p = c + m f` on the populated bins with :math:`f \ge` ``f_fit_min``
    (:math:`m \le` ``min_slope``); then
    :math:`p \leftarrow (n_\mathrm{eff} p + n_b e^{c + m f})/(n_\mathrm{eff} + n_b)`, continuous in
    the weights, so empty bins take the fit and never give :math:`-\infty`. Returns
    ``(logp (n_phi, n_f), slope (n_phi,))``; the slope continues ``logp`` beyond the grid.
    """
    hist = np.asarray(hist, dtype=np.float64)
    nf, nphi = hist.shape
    centres = (np.arange(nf) + 0.5) * df
    with np.errstate(divide="ignore", invalid="ignore"):
        neff = np.where(hist_sq > 0, hist ** 2 / np.where(hist_sq > 0, hist_sq, 1.0), 0.0)
    colmass = hist.sum(axis=0)
    tot = colmass.sum()
    logp = np.empty((nphi, nf))
    slope = np.empty(nphi)

    def _fit(h, ne):
        m = ne > 0
        sel = m & (centres >= f_fit_min)
        if sel.sum() < 2:
            sel = m
        if sel.sum() < 2:
            return None
        y = np.log(h[sel] / h.sum() / df)
        x = centres[sel]
        wts = ne[sel]
        X = np.stack([np.ones_like(x), x], axis=1) * np.sqrt(wts)[:, None]
        coef, *_ = np.linalg.lstsq(X, y * np.sqrt(wts), rcond=None)
        c, mslope = coef
        if mslope > min_slope:  # keep the tail normalisable: refit the intercept
            mslope = min_slope
            c = np.sum(wts * (y - mslope * x)) / np.sum(wts)
        return c, mslope

    pooled = _fit(hist.sum(axis=1), neff.sum(axis=1)) if tot > 0 else None
    if pooled is None:
        pooled = (0.0, -1.0)
    for p in range(nphi):
        h = hist[:, p]
        fit = _fit(h, neff[:, p]) if colmass[p] > 0 else None
        if fit is None:
            fit = pooled
        c, m = fit
        dens = h / colmass[p] / df if colmass[p] > 0 else np.zeros(nf)
        model = np.exp(np.clip(c + m * centres, -700, 700))
        blended = (neff[:, p] * dens + n_blend * model) / (neff[:, p] + n_blend)
        logp[p] = np.log(np.maximum(blended, 1e-300))
        slope[p] = m
    return logp, slope


def _analytic_logp(kind: str, nphi: int, df: float, nf: int):
    centres = (np.arange(nf) + 0.5) * df
    if kind == "exponential":
        row, sl = -centres, -1.0
    elif kind == "gamma2":
        row, sl = np.log(4 * centres) - 2 * centres, -2.0
    else:
        raise ValueError(f"initial = {kind!r}: analytic starts are 'exponential', 'gamma2'")
    return np.tile(row, (nphi, 1)), np.full(nphi, sl)


# ----------------------------------------------------------------------------------------------
# Fits (weighted samples)
# ----------------------------------------------------------------------------------------------

def _wnorm(x, weights):
    x = np.asarray(x, dtype=np.float64).ravel()
    w = np.ones_like(x) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if w.shape != x.shape:
        raise ValueError(f"weights shape {w.shape} differs from samples shape {x.shape}")
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite and non-negative")
    keep = np.isfinite(x) & (w > 0)
    x, w = x[keep], w[keep]
    if w.sum() <= 0:
        raise ValueError("no samples with positive weight")
    return x, w / w.sum()


def ps_density(s, sigma):
    r"""Normalised :math:`P_s(s) = \cos(\pi s/2) e^{-s^2/2\sigma^2}/Z(\sigma)` on [-1, 1]."""
    z = _ps_moments(sigma)[0]
    s = np.asarray(s, dtype=np.float64)
    return np.where(np.abs(s) <= 1, np.cos(np.pi * s / 2) * np.exp(-s ** 2 / (2 * sigma ** 2)),
                    0.0) / z


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _ps_moments(sigma):
    """Z(sigma) and E_sigma[s^2] of the P_s family (Gauss-Legendre on [-1, 1])."""
    g = np.cos(np.pi * _GL_X / 2) * np.exp(-_GL_X ** 2 / (2 * sigma ** 2))
    z = np.sum(_GL_W * g)
    return z, np.sum(_GL_W * g * _GL_X ** 2) / z


def _sigma_from_s2(s2):
    lo, hi = SIGMA_BOUNDS
    f = lambda ls: _ps_moments(np.exp(ls))[1] - s2  # noqa: E731
    if f(np.log(lo)) >= 0:
        return lo
    if f(np.log(hi)) <= 0:
        return hi
    return float(np.exp(optimize.brentq(f, np.log(lo), np.log(hi), xtol=1e-12)))


def fit_sigma(s, weights=None, estimator: str = "mle", bins: int = 40) -> float:
    r"""σ of :math:`P_s(s) \propto \cos(\pi s/2)\exp(-s^2/2\sigma^2)` from weighted samples.

    ``s`` (N,) in [-1, 1] (``s = ±1`` allowed), ``weights`` (N,) >= 0 or None. ``mle``: solves
    :math:`E_\sigma[s^2] = \langle s^2\rangle_w` (the exact MLE of this exponential family);
    ``lsq``: ``scipy.optimize.curve_fit`` of the normalised density to the weighted histogram on
    ``bins`` bins. Clamped to ``SIGMA_BOUNDS`` (the upper bound means P_s is not narrower than
    :math:`\cos(\pi s/2)`).
    """
    s, w = _wnorm(s, weights)
    if np.any(np.abs(s) > 1 + 1e-9):
        raise ValueError(f"s outside [-1, 1]: max |s| = {np.abs(s).max()}")
    s = np.clip(s, -1, 1)
    s2 = float(np.sum(w * s * s))
    sig0 = _sigma_from_s2(s2)
    if estimator == "mle":
        return sig0
    if estimator != "lsq":
        raise ValueError(f"sigma estimator {estimator!r}: choose from {SIGMA_ESTIMATORS}")
    h, e = np.histogram(s, bins=bins, range=(-1, 1), weights=w, density=True)
    return sigma_from_histogram(h, e, sig0)


def sigma_from_histogram(h, edges, sigma0: float = 0.25) -> float:
    """``lsq`` σ from a P_s density histogram ``h`` (n,) on ``edges`` (n+1,) (curve_fit)."""
    c = 0.5 * (edges[1:] + edges[:-1])
    lo, hi = SIGMA_BOUNDS
    sigma0 = float(np.clip(sigma0, 2 * lo, hi / 2))
    try:
        popt, _ = optimize.curve_fit(lambda x, ls: ps_density(x, np.exp(ls)), c, h,
                                     p0=[np.log(sigma0)], bounds=(np.log(lo), np.log(hi)))
        return float(np.exp(popt[0]))
    except (RuntimeError, ValueError):
        return sigma0


def _gamma_logpdf(t, beta):
    return beta * np.log(beta) - special.gammaln(beta) + (beta - 1) * np.log(t) - beta * t


def fit_beta(t, weights=None, estimator: str = "mle", bins: int = 50, t_max: float = 5.0,
             tail=(1.5, 3.5)) -> float:
    r"""β of :math:`P_t(t) \propto t^{\beta-1}e^{-\beta t}` from weighted samples of ``t``.

    ``t`` (N,) > 0 is first normalised by its weighted mean. Estimators (``BETA_ESTIMATORS``):
    ``moments`` :math:`1/\mathrm{Var}\,t`; ``mle`` the Gamma shape with mean 1,
    :math:`\ln\beta - \psi(\beta) = -\langle\ln t\rangle`; ``lsq``, ``lsq_log``, ``tail`` see
    :func:`beta_from_histogram` (histogram of ``bins`` bins on [0, ``t_max``]).
    """
    t, w = _wnorm(t, weights)
    if np.any(t < 0):
        raise ValueError(f"t must be >= 0, min t = {t.min()}")
    tn = t / np.sum(w * t)
    if estimator == "moments":
        var = float(np.sum(w * (tn - 1) ** 2))
        return float(np.clip(1 / var, *BETA_BOUNDS)) if var > 0 else BETA_BOUNDS[1]
    if estimator == "mle":
        pos = tn > 0
        return beta_mle_from_moment(float(np.sum(w[pos] * np.log(tn[pos])) / np.sum(w[pos])))
    if estimator not in BETA_ESTIMATORS:
        raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")
    h, e = np.histogram(tn, bins=bins, range=(0, t_max), weights=w)
    h = h / np.diff(e)  # density per unit t (mass beyond t_max omitted)
    return beta_from_histogram(h, e, estimator, tail=tail)


def beta_mle_from_moment(mean_log_t: float) -> float:
    r"""Gamma-shape MLE with mean 1: root of :math:`\ln\beta - \psi(\beta) = -\langle\ln t\rangle`."""
    target = -mean_log_t
    lo, hi = BETA_BOUNDS
    if not np.isfinite(target) or target <= 0:
        return hi
    f = lambda lb: np.log(np.exp(lb)) - special.digamma(np.exp(lb)) - target  # noqa: E731
    if f(np.log(hi)) > 0:
        return hi
    if f(np.log(lo)) < 0:
        return lo
    return float(np.exp(optimize.brentq(f, np.log(lo), np.log(hi), xtol=1e-12)))


def beta_from_histogram(h, edges, estimator: str, beta0: float = 4.0, tail=(1.5, 3.5)) -> float:
    r"""β from a density histogram of normalised ``t`` (``h`` (n,), ``edges`` (n+1,)).

    ``lsq``: curve_fit of :math:`\beta^\beta t^{\beta-1}e^{-\beta t}/\Gamma(\beta)`, averaged
    over each bin (Gamma CDF differences, so wide bins near t = 0 are not biased), to ``h``;
    ``lsq_log``: the same on :math:`\ln h` over the populated bins with centres
    :math:`t \le` ``tail[1]`` (a fixed range, so the estimate does not drift as larger samples
    populate thinner tail bins); ``tail``: least squares of
    :math:`c + (\beta-1)\ln t - \beta t` to :math:`\ln h` for bin centres in ``tail`` (free
    amplitude). Fewer than 3 usable bins returns ``nan``.
    """
    h = np.asarray(h, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    c = 0.5 * (edges[1:] + edges[:-1])
    pos = (h > 0) & (c > 0)

    def binned(idx, lb):  # the model averaged over each bin (exact for any bin width)
        b = np.exp(lb)
        cdf = special.gammainc(b, b * edges)
        return np.maximum((cdf[1:] - cdf[:-1]) / np.diff(edges), 1e-300)[idx]
    lo, hi = np.log(BETA_BOUNDS[0]), np.log(BETA_BOUNDS[1])
    p0 = np.log(np.clip(beta0, 1.1 * BETA_BOUNDS[0], 0.9 * BETA_BOUNDS[1]))
    try:
        if estimator == "lsq":
            if pos.sum() < 3:
                return float("nan")
            idx = np.flatnonzero(c > 0)
            popt, _ = optimize.curve_fit(lambda x, lb: binned(idx, lb), c[idx], h[idx],
                                         p0=[p0], bounds=(lo, hi))
            return float(np.exp(popt[0]))
        if estimator == "lsq_log":
            sel = pos & (c <= tail[1])
            if sel.sum() < 3:
                return float("nan")
            idx = np.flatnonzero(sel)
            popt, _ = optimize.curve_fit(lambda x, lb: np.log(binned(idx, lb)), c[idx],
                                         np.log(h[idx]), p0=[p0], bounds=(lo, hi))
            return float(np.exp(popt[0]))
        if estimator == "tail":
            sel = pos & (c >= tail[0]) & (c <= tail[1])
            if sel.sum() < 3:
                return float("nan")
            x, y = c[sel], np.log(h[sel])
            # linear in (c, beta): y = c + (beta - 1) log x - beta x
            A = np.stack([np.ones_like(x), np.log(x) - x], axis=1)
            coef, *_ = np.linalg.lstsq(A, y + np.log(x), rcond=None)
            return float(np.clip(coef[1], *BETA_BOUNDS))
    except (RuntimeError, ValueError):
        return float("nan")
    raise ValueError(f"beta estimator {estimator!r}: choose from {BETA_ESTIMATORS}")


# ----------------------------------------------------------------------------------------------
# The solver
# ----------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class TransportResult:
    r"""Everything one solve produced (compute with :func:`solve`, read with :func:`read_theory`).

    Densities (module docstring, "File layout"): ``P_ftheta`` (n_f, n_phi), ``P_f`` (n_f,),
    ``P_x`` (n_x,), ``P_s`` (n_s,), ``P_t`` (n_t,) on ``f_edges``, ``phi_edges``, ``fx_edges``,
    ``s_edges``, ``t_edges``. ``sigma`` / ``beta``: dicts estimator -> value. ``lambda_x``,
    ``lambda_y``: multipliers (units 1/<f>). ``history``: dict name -> (iterations+1,) array.
    ``params``: every input parameter. ``weights``, ``t``, ``s``: the final weighted states
    (F, L) (only in memory, not written to file; ``None`` after :func:`read_theory`).
    """

    loading: str
    mode: str
    ratio_target: float
    ratio_achieved: float
    lambda_x: float
    lambda_y: float
    converged: bool
    iterations: int
    n_fabrics: int
    n_fabrics_dropped: int
    n_loads: int
    seed: int
    fabric_source: str
    mean_ess: float
    f_edges: np.ndarray
    phi_edges: np.ndarray
    fx_edges: np.ndarray
    s_edges: np.ndarray
    t_edges: np.ndarray
    P_ftheta: np.ndarray
    P_f: np.ndarray
    P_x: np.ndarray
    P_s: np.ndarray
    P_t: np.ndarray
    sigma: dict
    beta: dict
    history: dict
    params: dict
    weights: np.ndarray | None = None
    t: np.ndarray | None = None
    s: np.ndarray | None = None


def _check_params(mode, ratio, n_loads, max_iterations, tolerance_l1, tolerance_params, initial,
                  lam_flat, t_scale_factor):
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r}: choose from {MODES}")
    if not (np.isfinite(ratio) and ratio > 0):
        raise ValueError(f"loading ratio = {ratio!r}: need a finite ratio > 0")
    if int(n_loads) < 1:
        raise ValueError(f"n_loads = {n_loads}: need >= 1")
    if int(max_iterations) < 0:
        raise ValueError(f"max_iterations = {max_iterations}: need >= 0")
    for name, v in (("tolerance_l1", tolerance_l1), ("tolerance_params", tolerance_params),
                    ("t_scale_factor", t_scale_factor)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: need a finite value > 0")
    if not (np.isfinite(lam_flat) and lam_flat > 0):
        raise ValueError(f"lambda_flat = {lam_flat!r}: need a finite value > 0")
    if isinstance(initial, str) and initial not in INITIALS:
        raise ValueError(f"initial = {initial!r}: choose from {INITIALS}")


def solve(theta, ratio: float = 1.0, *, mode: str = "full", n_loads: int = 64, seed: int = 0,
          max_iterations: int = 200, tolerance_l1: float = 1e-4, tolerance_params: float = 1e-3,
          initial: str = "flat", lambda_flat: float = 1.0, t_scale_factor: float = 1.25,
          loading: str = "", fabric_source: str = "", grids: dict | None = None,
          keep_states: bool = False, log=None) -> TransportResult:
    r"""Solve the transport equation (eqs. 2-3, or eq. 4 with ``mode='separable'``).

    Parameters
    ----------
    theta : (F, 4) fabric, radians (fabrics without a stable state are dropped and counted).
    ratio : target :math:`\langle w_x\rangle/\langle w_y\rangle`; 1 solves at
        :math:`\lambda = 0`, otherwise :math:`\lambda = \mu(1, -R)` with :math:`\mu` solved.
    mode : ``full`` | ``separable`` | ``flat`` (flat measure
        :math:`e^{-\lambda_f t}`, ``lambda_flat`` in units of 1/t; no iteration).
    n_loads : load samples per fabric ``L``; ``seed``: seeds the samples
        (``stream_rng(seed, "loads")``).
    max_iterations, tolerance_l1, tolerance_params : convergence (module docstring).
    initial : start: ``flat`` (flat measure), ``exponential`` or ``gamma2`` (mean 1).
    t_scale_factor : proposal mean of ``t`` relative to the estimate
        :math:`2\langle|\cos\theta|+|\sin\theta|\rangle` of <t> at mean force 1.
    grids : overrides of ``GRID_DEFAULTS``. ``keep_states``: keep the final (F, L) weights,
        ``t`` and ``s`` in the result. ``log``: callable(str) for progress lines.
    """
    _check_params(mode, ratio, n_loads, max_iterations, tolerance_l1, tolerance_params, initial,
                  lambda_flat, t_scale_factor)
    theta = check_fabric(theta)
    g = dict(GRID_DEFAULTS)
    if grids:
        unknown = set(grids) - set(g)
        if unknown:
            raise ValueError(f"unknown grid key(s) {sorted(unknown)}")
        g.update(grids)
    log = log or (lambda msg: None)
    params = dict(mode=mode, ratio=float(ratio), n_loads=int(n_loads), seed=int(seed),
                  max_iterations=int(max_iterations), tolerance_l1=float(tolerance_l1),
                  tolerance_params=float(tolerance_params), initial=initial,
                  lambda_flat=float(lambda_flat), t_scale_factor=float(t_scale_factor),
                  n_fabrics_input=int(theta.shape[0]), grids=g)

    rf, rs, nray = _rays_kernel(theta, 1e-9)
    good = nray > 0
    dropped = int((~good).sum())
    if not good.any():
        raise ValueError("no fabric has a stable state (all contacts in a half plane)")
    theta, rf, rs = theta[good], np.ascontiguousarray(rf[good]), np.ascontiguousarray(rs[good])
    F, L = theta.shape[0], int(n_loads)
    if dropped:
        log(f"dropped {dropped} fabric(s) without a stable state")

    nf, nphi = int(g["n_f"]), int(g["n_phi"])
    df = g["f_max"] / nf
    dphi = (np.pi / 2) / nphi
    phib = np.minimum((fold_angle(theta) / dphi).astype(np.int64), nphi - 1)
    cabs = np.abs(np.cos(theta))
    dx = g["x_max"] / g["n_x"]
    dt_ = g["t_max"] / g["n_t"]
    ns = int(g["n_s"])

    t_ref = 2.0 * float(np.mean(np.abs(np.cos(theta)) + np.abs(np.sin(theta))))
    t_scale = t_scale_factor * t_ref / 2.0  # Gamma(2) mean = 2 * scale
    t, u = load_samples(F, L, t_scale, stream_rng(seed, "loads"))
    corr = _log_proposal_correction(t, t_scale)
    W = np.empty((F, L))

    def observe(W):
        return _accumulate(W, t, u, rf, rs, phib, cabs, df, nf, nphi, dx, int(g["n_x"]), ns,
                           dt_, int(g["n_t"]))

    def moments_params(mom):
        sig = _sigma_from_s2(mom[0])
        var = mom[2] - mom[1] ** 2
        bmom = float(np.clip(1 / var, *BETA_BOUNDS)) if var > 0 else BETA_BOUNDS[1]
        return sig, beta_mle_from_moment(mom[3]), bmom

    hist_names = ("l1", "sigma", "beta_mle", "beta_moments", "ratio", "lambda_x", "lambda_y",
                  "mean_ess", "mean_force")
    hist = {k: [] for k in hist_names}

    # ---- start ------------------------------------------------------------------------------
    lam_x = lam_y = 0.0
    if mode == "flat" or initial == "flat":
        lf = lambda_flat if mode == "flat" else 2.0 / t_ref
        mwx, mwy, ess = _weights(corr, t, u, rs, lf, lf, W)
        if mode == "flat":
            lam_x = lam_y = lf
        obs = observe(W)
        logp, slope = smooth_log_density(obs[1], obs[2], df)
    else:
        logp, slope = _analytic_logp(initial, nphi, df, nf)
        A = _log_pfactor(t, u, rf, phib, logp, slope, df)
        mwx, mwy, ess = _weights(A + corr, t, u, rs, 0.0, 0.0, W)
        obs = observe(W)
        logp, slope = smooth_log_density(obs[1], obs[2], df)
    p_old = obs[0] / max(obs[0].sum(), 1e-300)
    sig, bml, bmo = moments_params(obs[6])
    for k, v in zip(hist_names, (np.nan, sig, bml, bmo, mwx / mwy, lam_x, lam_y, ess, obs[7])):
        hist[k].append(v)
    log(f"start ({'flat measure' if mode == 'flat' or initial == 'flat' else initial}): "
        f"sigma={sig:.4f} beta_mle={bml:.4f} beta_moments={bmo:.4f} ratio={mwx / mwy:.4f}")

    converged = mode == "flat"
    iterations = 0
    mu = 0.0
    if mode != "flat" and ratio != 1.0:
        ghi, glo = _gap_limits(t, u, rs, float(ratio))
        if not (ghi > 0 > glo):
            raise ValueError(f"loading ratio = {ratio}: not attainable with these fabrics and "
                             f"load samples (attainable range excludes it)")
    if mode == "separable":
        tcell_max = float(np.quantile(t, 0.999))
        n_tc, n_sc = 80, 40
        s_state = u * rs[:, :1] + (1 - u) * rs[:, 1:2]
        cell = (np.minimum((t / tcell_max * n_tc).astype(np.int64), n_tc - 1) * n_sc
                + np.minimum(((s_state + 1) / 2 * n_sc).astype(np.int64), n_sc - 1))
    Wprev = W.copy()
    for it in range(1, int(max_iterations) + 1 if mode != "flat" else 1):
        iterations = it
        A = _log_pfactor(t, u, rf, phib, logp, slope, df)
        if mode == "separable":
            A = _conditional_logmean(A, Wprev, cell, n_tc * n_sc)
        base = A + corr
        if ratio != 1.0:
            R = float(ratio)
            gfun = lambda m: _gap(base, t, u, rs, m, R)  # noqa: E731
            g0 = gfun(mu)
            step = max(0.05, abs(mu) * 0.2)
            lo_, hi_ = mu, mu
            if g0 > 0:   # need larger mu
                hi_ = mu + step
                while gfun(hi_) > 0:
                    lo_, hi_ = hi_, hi_ + (step := step * 2)
                    if step > 1e8:
                        raise RuntimeError(f"ratio = {ratio}: multiplier search diverged")
            else:
                lo_ = mu - step
                while gfun(lo_) < 0:
                    hi_, lo_ = lo_, lo_ - (step := step * 2)
                    if step > 1e8:
                        raise RuntimeError(f"ratio = {ratio}: multiplier search diverged")
            mu = optimize.brentq(gfun, lo_, hi_, xtol=1e-12, rtol=1e-10) if lo_ != hi_ else mu
            lam_x, lam_y = mu, -R * mu
        mwx, mwy, ess = _weights(base, t, u, rs, lam_x, lam_y, W)
        obs = observe(W)
        hfp, hcic, hsq = obs[0], obs[1], obs[2]
        p_new = hfp / max(hfp.sum(), 1e-300)
        l1 = float(np.abs(p_new - p_old).sum())
        p_old = p_new
        sig_n, bml_n, bmo_n = moments_params(obs[6])
        dpar = max(abs(sig_n / sig - 1), abs(bml_n / bml - 1), abs(bmo_n / bmo - 1))
        sig, bml, bmo = sig_n, bml_n, bmo_n
        for k, v in zip(hist_names, (l1, sig, bml, bmo, mwx / mwy, lam_x, lam_y, ess, obs[7])):
            hist[k].append(v)
        log(f"iteration {it}: L1={l1:.3e} dpar={dpar:.2e} sigma={sig:.4f} beta_mle={bml:.4f} "
            f"beta_moments={bmo:.4f} ratio={mwx / mwy:.4f} lambda=({lam_x:.4g}, {lam_y:.4g}) "
            f"ess={ess:.1f}")
        logp, slope = smooth_log_density(hcic, hsq, df)
        Wprev = W.copy() if mode == "separable" else Wprev
        if l1 < tolerance_l1 and dpar < tolerance_params:
            converged = True
            break
    if not converged:
        log(f"NOT CONVERGED after {iterations} iterations (L1={hist['l1'][-1]:.3e})")
    if mode != "flat" and abs(hist["mean_force"][-1] - 1.0) > 0.02:
        log(f"WARNING: scaling identity off by {hist['mean_force'][-1] - 1.0:+.3f} (mean force "
            f"{hist['mean_force'][-1]:.4f}, 1 at a true fixed point): the load samples truncate "
            f"the ensemble (typical of strongly anisotropic loadings); results depend on n_loads "
            f"and t_scale_factor")

    # ---- observables --------------------------------------------------------------------------
    hfp, hcic, hsq, hx, hs, ht, mom, mf, mt = obs
    f_edges = np.linspace(0, g["f_max"], nf + 1)
    phi_edges = np.linspace(0, np.pi / 2, nphi + 1)
    fx_edges = np.linspace(0, g["x_max"], int(g["n_x"]) + 1)
    s_edges = np.linspace(-1, 1, ns + 1)
    t_edges = np.linspace(0, g["t_max"], int(g["n_t"]) + 1)
    P_ftheta = hfp / (4 * dphi * df)
    P_f = hfp.sum(axis=1) / df
    P_x = hx / dx
    P_s = hs / (2.0 / ns)
    P_t = ht / dt_
    s_state = u * rs[:, :1] + (1 - u) * rs[:, 1:2]
    sigma = {"mle": _sigma_from_s2(mom[0]),
             "lsq": sigma_from_histogram(P_s, s_edges, _sigma_from_s2(mom[0]))}
    beta = {"moments": bmo, "mle": bml}
    for est in ("lsq", "lsq_log", "tail"):
        beta[est] = beta_from_histogram(P_t, t_edges, est, beta0=bml)
    return TransportResult(
        loading=loading, mode=mode, ratio_target=float(ratio), ratio_achieved=float(mwx / mwy),
        lambda_x=float(lam_x), lambda_y=float(lam_y), converged=bool(converged),
        iterations=int(iterations), n_fabrics=F, n_fabrics_dropped=dropped, n_loads=L,
        seed=int(seed), fabric_source=fabric_source, mean_ess=float(ess), f_edges=f_edges,
        phi_edges=phi_edges, fx_edges=fx_edges, s_edges=s_edges, t_edges=t_edges,
        P_ftheta=P_ftheta, P_f=P_f, P_x=P_x, P_s=P_s, P_t=P_t, sigma=sigma, beta=beta,
        history={k: np.asarray(v, dtype=np.float64) for k, v in hist.items()}, params=params,
        weights=W if keep_states else None, t=t if keep_states else None,
        s=s_state if keep_states else None)


# ----------------------------------------------------------------------------------------------
# File I/O
# ----------------------------------------------------------------------------------------------

_ARRAYS = {"grids": ("f_edges", "phi_edges", "fx_edges", "s_edges", "t_edges"),
           "densities": ("P_ftheta", "P_f", "P_x", "P_s", "P_t")}
_SCALARS = ("loading", "mode", "ratio_target", "ratio_achieved", "lambda_x", "lambda_y",
            "converged", "iterations", "n_fabrics", "n_fabrics_dropped", "n_loads", "seed",
            "fabric_source", "mean_ess")


def write_theory(result: TransportResult, path, extra_params: dict | None = None) -> Path:
    """Write ``result`` to ``path`` atomically (temporary file in the same folder, then
    ``os.replace``); layout in the module docstring. ``extra_params`` joins the recorded
    parameters (e.g. the scene's theory config)."""
    import h5py

    from .atomic import atomic_path
    from .provenance import h5_attrs

    path = Path(path)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        h5.attrs["format_version"] = FORMAT_VERSION
        for k in _SCALARS:
            h5.attrs[k] = getattr(result, k)
        h5.attrs["beta_paper_estimator"] = BETA_PAPER_ESTIMATOR
        for grp, names in _ARRAYS.items():
            gr = h5.create_group(grp)
            for n in names:
                gr.create_dataset(n, data=getattr(result, n))
        fits = h5.create_group("fits")
        for k, v in result.sigma.items():
            fits.attrs[f"sigma_{k}"] = v
        for k, v in result.beta.items():
            fits.attrs[f"beta_{k}"] = v
        hg = h5.create_group("history")
        for k, v in result.history.items():
            hg.create_dataset(k, data=v)
        params = dict(result.params)
        if extra_params:
            params.update(extra_params)
        h5_attrs(h5, params)
    return path


class TheoryFormatError(ValueError):
    """A theory file that is missing, truncated, corrupted or of another format version."""


def read_theory(path) -> TransportResult:
    """Read a theory file written by :func:`write_theory` into a :class:`TransportResult`.

    Raises :class:`TheoryFormatError` naming the file if it is missing, not readable as HDF5
    (truncated, corrupted) or of another format version.
    """
    import h5py

    if not Path(path).exists():
        raise TheoryFormatError(f"{path}: no such theory file")
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise TheoryFormatError(f"{path}: not a readable HDF5 file ({exc})") from exc
    with h5:
        fv = int(h5.attrs.get("format_version", -1))
        if fv != FORMAT_VERSION:
            raise TheoryFormatError(f"{path}: format_version {fv} is not the supported "
                                    f"{FORMAT_VERSION}; rerun the transport rule")
        kw = {}
        for k in _SCALARS:
            v = h5.attrs[k]
            kw[k] = v.item() if hasattr(v, "item") else v
        kw["converged"] = bool(kw["converged"])
        for grp, names in _ARRAYS.items():
            for n in names:
                kw[n] = h5[grp][n][()]
        kw["sigma"] = {e: float(h5["fits"].attrs[f"sigma_{e}"]) for e in SIGMA_ESTIMATORS}
        kw["beta"] = {e: float(h5["fits"].attrs[f"beta_{e}"]) for e in BETA_ESTIMATORS}
        kw["history"] = {k: h5["history"][k][()] for k in h5["history"]}
        kw["params"] = json.loads(h5.attrs.get("parameters", "{}"))
    return TransportResult(**kw)
