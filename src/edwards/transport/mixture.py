r"""The transport equation on the packings' own mixed-coordination fabric (Z = 3, 4, 5, 6, ...).

The paper solves Edwards' single-grain ensemble for Z = 4 grains only, while the DEM's
interior non-rattlers have Z = 3..6; its two patterns (:math:`\sigma = 1/Z`,
:math:`\beta = 2Z - 4`) are stated per Z. This module takes eqs. (2)-(3) to a *mixture* of
populations, one per coordination number, each with its own fabric distribution:

.. math::

    \rho_Z(f, \theta) = G_Z(\theta)\, e^{-\lambda t(f, \theta)}
        \prod_{\gamma=1}^{Z} P_{f\theta}(f_\gamma, \theta_\gamma)^{1/2}\, \Theta(f_\gamma),
    \qquad f \in C_Z(\theta),

on the stable cone :math:`C_Z` of the fabric (:mod:`edwards.transport.cone`), with the flat
(Lebesgue) measure of the force-balance solution space as reference measure (for Z = 4 it is
the d^2 w of the paper up to a per-fabric constant that :math:`G_Z` absorbs). The exponent stays
1/2: every contact has two ends.

* **Populations.** Population Z keeps its own fabric distribution, drawn from the DEM's own
  interior non-rattler grains with Z contacts, and carries the DEM's fraction :math:`x_Z`
  (renormalised over the populations solved). :math:`G_Z` holds the fabric distribution fixed:
  every fabric of population Z has weight :math:`x_Z / F_Z`.
* **One P.** :math:`P_{f\theta}` is shared: the distribution of (f, theta) over contact ends,
  each population contributing :math:`x_Z Z` ends per grain, i.e. a contact end of a state of
  population Z weighs :math:`x_Z W / \bar Z` with :math:`\bar Z = \sum_Z x_Z Z`.
* **One multiplier.** Isotropic loading, one :math:`\lambda`. Scaling the forces of one fabric
  by c (the cone measure scales as :math:`c^{Z-2}`) gives
  :math:`\langle -\lambda t + \tfrac12\sum_\gamma f_\gamma\partial_f \ln P\rangle_Z = -(Z-2)`;
  averaged with weights :math:`x_Z`, and with :math:`\int P f\,\partial_f\ln P = -1` at the fixed
  point (P is the contact-end distribution), the **scaling identity** of the mixture is

  .. math::  \lambda \langle t\rangle = \frac{\bar Z - 4}{2} ,

  where :math:`\langle t\rangle = \sum_Z x_Z \langle t\rangle_Z`. For :math:`\bar Z = 4` (every
  Z = 4 mixture) :math:`\lambda = 0` and the force scale is free, as in
  :func:`edwards.transport.solve`; this is where the paper's ":math:`\langle\beta\rangle =
  \langle Z\rangle` if and only if :math:`\langle Z\rangle = 4`" meets the theory. The solver
  fixes the scale by the mean contact force (= 1) and solves for :math:`\lambda` at every
  iteration (:func:`_multiplier`); the identity is then a *consequence* of the fixed point,
  recorded per iteration (``history/identity``) and tested.
* **Closures** (:data:`CLOSURES`): ``full`` (eqs. 2-3), ``separable`` (eq. 4 per population,
  the arithmetic reading of :mod:`edwards.transport.solver`: the conditional mean of
  :math:`\prod P^{1/2}` over the population's (t, s) cell, weighted by the previous iterate),
  ``dem_p`` (diagnostic: the DEM's measured :math:`P_{f\theta}` inserted once, no
  self-consistency, so that a shortfall can be assigned to the form of the density or to the
  self-consistent P) and ``flat`` (diagnostic: the flat measure alone, exactly
  :math:`t \sim \mathrm{Gamma}(Z-2)` in every population).
* **Samples.** Per population, ``n_loads`` stratified samples per fabric: ``t`` from a
  Latin hypercube of Gamma(Z - 2, scale) (the flat measure's own law, so the importance
  correction is :math:`e^{t/\text{scale}}`) and a uniform point of the ``t = 1`` slice of the
  cone (:func:`edwards.transport.cone.sample_slice`); Z = 4 uses exactly the samples of
  :func:`edwards.transport.solve` (same seed stream), so a mixture of Z = 4 alone reproduces
  it to round-off (a test).
* **Small populations.** A population with fewer than :data:`MIN_FABRICS` fabrics with a
  stable state cannot be solved and is left out (recorded, with its DEM count); one with fewer
  than ``min_population`` is solved and flagged ``small_sample``. Every population's fits carry
  a bootstrap spread over its fabrics (``n_bootstrap`` resamples of the fabrics at the fixed
  point, weights kept).

Units: forces in units of the mean contact force of the mixture (mean over contact ends),
:math:`\lambda` in units of its inverse; ``t`` of a population in units of its own mean where a
fit or P_t needs it (the paper's "t has been normalized").
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy import optimize

from ..stats import fits
from .cone import lami_rays, sample_slice, simplices, stratified_gamma
from .acceleration import Anderson, CellAnderson
from .fabric import stream_rng
from .fitting import jackknife_errors, fit_estimates
from .kernels import (
    _cell_logmean,
    _cic_split,
    _conditional_logmean,
    _dlogp,
    _from_cells,
    _interp_logp,
    load_samples,
)
from .solver import (
    ACCELERATIONS,
    MIN_FABRICS,
    MIN_REDUCING_ITERATIONS,
    SEPARABLE_CELLS,
    TOLERANCE_L1,
    TOLERANCE_PARAMS,
    _grid_settings,
    _make_grid,
    _pack,
    check_iteration,
    grid_log_density,
)
from .stable_set import _rays_kernel, fold_angle
from .warm import WarmStart, cells_for, on_grid
from .warm import of_result as warm_of

#: Closures of the mixture solver (module docstring); the last two are diagnostics.
CLOSURES = ("full", "separable", "dem_p", "flat")
DIAGNOSTIC_CLOSURES = ("dem_p", "flat")
#: Coordination numbers solved by default (the DEM's interior non-rattlers have Z = 3..6; Z >= 7
#: is a fraction of a per mille and is left out, counted).
DEFAULT_POPULATIONS = (3, 4, 5, 6)
#: Estimators whose bootstrap spread over fabrics is recorded per population.
BOOTSTRAP_ESTIMATORS = (("sigma", "mle"), ("sigma", "sd"), ("beta", "mle"), ("beta", "moments"))
#: Names of the per-iteration mixture history.
HISTORY_NAMES = ("l1", "lambda", "mean_force", "identity")
#: Names of the per-iteration history of each population.
POP_HISTORY_NAMES = ("sigma", "beta_mle", "beta_moments", "mean_ess")


class Population(NamedTuple):
    """The fixed sample set of one coordination number (shapes: F fabrics, L loads, Z)."""

    z: int
    fraction: float  # x_Z, the DEM's fraction (renormalised over solved populations)
    theta: np.ndarray  # (F, Z) fabrics with a stable state, radians
    t: np.ndarray  # (F, L) hydrostatic load of every sample (units: mean force)
    phi: np.ndarray  # (F, L, Z) forces of the sample at t = 1
    s: np.ndarray  # (F, L) s of the sample (fixed along t)
    fsum: np.ndarray  # (F, L) sum of the forces at t = 1
    phib: np.ndarray  # (F, Z) folded-angle bin of every contact
    cabs: np.ndarray  # (F, Z) |cos theta|
    corr: np.ndarray  # (F, L) log(flat measure / proposal)
    cells: np.ndarray  # (F, L) separable (t, s) cell of every sample
    t_ref: float  # estimate of <t> at mean force 1: Z/2 <|cos| + |sin|>
    dropped: int  # fabrics without a stable state (or of zero cone volume)
    n_available: int  # DEM grains of this Z the fabrics were drawn from


@dataclasses.dataclass(frozen=True)
class PopulationResult:
    """One population at the fixed point: densities on the mixture's grids (``P_f`` of its
    contact ends in units of the mixture's mean force, ``P_s``, ``P_t`` with t in units of the
    population's mean), fits {estimator: value}, statuses, bootstrap spreads over fabrics
    {"<sigma|beta>_<estimator>": sd} and the per-iteration history."""

    z: int
    fraction: float
    n_fabrics: int
    n_fabrics_dropped: int
    n_available: int
    small_sample: bool
    mean_ess: float
    mean_t: float
    P_f: np.ndarray
    P_s: np.ndarray
    P_t: np.ndarray
    sigma: dict
    beta: dict
    fit_status: dict
    spread: dict
    history: dict


@dataclasses.dataclass(frozen=True)
class MixtureResult:
    """Everything one mixture solve produced (:func:`solve_mixture`; the solver's working
    object, read by consumers as a :class:`edwards.transport.result.TheoryResult`,
    :func:`edwards.transport.result.as_theory`; written by
    :func:`edwards.transport.write_theory`). ``populations``: {Z: PopulationResult};
    ``all``: the grains of every population together (``P_s``, ``P_t``, fits, statuses);
    ``excluded``: {Z: DEM grain count} of coordination numbers not solved."""

    loading: str
    mode: str
    closure: str
    converged: bool
    iterations: int
    lambda_: float
    mean_z: float
    mean_t: float
    identity_lhs: float  # lambda <t>
    identity_rhs: float  # (mean_z - 4) / 2
    n_loads: int
    seed: int
    fabric_source: str
    f_edges: np.ndarray
    phi_edges: np.ndarray
    fx_edges: np.ndarray
    s_edges: np.ndarray
    t_edges: np.ndarray
    P_ftheta: np.ndarray
    P_f: np.ndarray
    P_fx: np.ndarray
    populations: dict
    all: dict
    excluded: dict
    history: dict
    params: dict
    #: convergence measures (:func:`convergence`): J, identity gap, scaling residual
    convergence: dict | None = None
    #: the angle test that decided the force table's angle columns (:mod:`.angles`), if any
    angle_test: dict | None = None
    #: the refinement check (:func:`edwards.transport.refinement.check_mixture`), if it ran
    refinement: dict | None = None
    #: the log density the last step fed back (:class:`.warm.WarmStart`; in memory only, not
    #: written): the warm start of a refinement variant
    final_density: WarmStart | None = None
    #: Monte Carlo errors from the load samples of the ``mc_quantities`` a solve was asked
    #: for, every population (:func:`.fitting.jackknife_errors`; {"Z<z>_<kind>_<estimator>": se};
    #: in memory only)
    mc_error: dict | None = None


# ----------------------------------------------------------------------------------------------
# Samples
# ----------------------------------------------------------------------------------------------


def population_rng(seed: int, z: int, stream: str) -> np.random.Generator:
    """The generator of population ``z`` for ``stream`` ("fabric" or "loads"): Z = 4 uses
    :func:`edwards.transport.stream_rng` itself (so its fabric subsample and samples are those
    of :func:`edwards.transport.solve`), other Z an independent child of the same seed."""
    if z == 4:
        return stream_rng(seed, stream)
    key = {"fabric": 0, "loads": 1}[stream]
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(key, 1000 + z)))


def make_population(
    theta,
    z: int,
    fraction: float,
    n_loads: int,
    rng: np.random.Generator,
    grid,
    *,
    t_scale_factor: float = 1.25,
    n_available: int | None = None,
) -> Population:
    r"""The fixed sample set of one population (module docstring, "Samples").

    ``theta`` (F, z) radians; fabrics without a stable state (Z >= 5: of zero cone volume) are
    dropped and counted. ``grid``: :func:`edwards.transport.solver._make_grid`."""
    theta = np.mod(np.asarray(theta, dtype=np.float64), 2 * np.pi)
    if theta.ndim != 2 or theta.shape[1] != z or z < 3:
        raise ValueError(f"population Z = {z}: fabric must have shape (F, {z}), got {theta.shape}")
    L = int(n_loads)
    F0 = theta.shape[0]
    if z == 3:
        _, rays, valid = lami_rays(theta)
        good = valid[:, 0]
        theta = theta[good]
        ray = rays[good, 0]
    elif z == 4:
        rf, rs, nray = _rays_kernel(theta, 1e-9)
        good = nray > 0
        theta, rf, rs = theta[good], rf[good], rs[good]
    else:
        simp = simplices(theta)
        good = simp.volume.sum(axis=1) > 0
        theta = theta[good]
        simp = simp._replace(
            vertices=simp.vertices[good], volume=simp.volume[good], n_rays=simp.n_rays[good]
        )
    F = theta.shape[0]
    if F < MIN_FABRICS:
        raise ValueError(
            f"population Z = {z}: {F} fabric(s) with a stable state "
            f"({F0 - F} dropped): need >= {MIN_FABRICS}"
        )
    ac, asn = np.abs(np.cos(theta)), np.abs(np.sin(theta))
    t_ref = 0.5 * z * float(np.mean(ac + asn))
    t_scale = t_scale_factor * t_ref / (z - 2)
    if z == 4:
        t, u = load_samples(F, L, t_scale, rng)
        phi = u[..., None] * rf[:, None, 0, :] + (1.0 - u)[..., None] * rf[:, None, 1, :]
        s = u * rs[:, :1] + (1.0 - u) * rs[:, 1:2]
    else:
        t, u = stratified_gamma(F, L, z - 2.0, t_scale, rng)
        if z == 3:
            phi = np.broadcast_to(ray[:, None, :], (F, L, 3)).copy()
        else:
            phi = sample_slice(simp, u, rng)
        s = np.einsum("flz,fz->fl", phi, ac) - 1.0  # 2 w_x - 1 at t = 1
    s = np.clip(s, -1.0, 1.0)
    dphi = (np.pi / 2) / grid.nphi
    phib = np.minimum((fold_angle(theta) / dphi).astype(np.int64), grid.nphi - 1)
    n_tc, n_sc = SEPARABLE_CELLS
    tcell_max = float(np.quantile(t, 0.999))
    cells = np.minimum((t / tcell_max * n_tc).astype(np.int64), n_tc - 1) * n_sc + np.minimum(
        ((s + 1) / 2 * n_sc).astype(np.int64), n_sc - 1
    )
    return Population(
        z=int(z),
        fraction=float(fraction),
        theta=theta,
        t=np.ascontiguousarray(t),
        phi=np.ascontiguousarray(phi),
        s=np.ascontiguousarray(s),
        fsum=np.ascontiguousarray(phi.sum(axis=2)),
        phib=phib,
        cabs=np.ascontiguousarray(ac),
        corr=t / t_scale,
        cells=cells,
        t_ref=t_ref,
        dropped=F0 - F,
        n_available=int(F0 if n_available is None else n_available),
    )


# ----------------------------------------------------------------------------------------------
# Kernels (hot paths over fabrics x loads x contacts)
# ----------------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _log_pfactor(t, phi, phib, logp, slope, df):
    r"""A_ik = 1/2 sum_gamma log P(f_gamma, phi_gamma) of every state, (F, L)."""
    F, L, Z = phi.shape
    out = np.empty((F, L))
    for i in range(F):
        for k in range(L):
            acc = 0.0
            for g in range(Z):
                acc += _interp_logp(t[i, k] * phi[i, k, g], phib[i, g], logp, slope, df)
            out[i, k] = 0.5 * acc
    return out


@njit(cache=True, nogil=True)
def _score_sum(W, t, phi, phib, logp, slope, df):
    r"""sum over states of W times sum_gamma f_gamma d ln P(f_gamma)/df (f = t phi in the units
    of ``logp``): Z times the population's J (:func:`convergence`)."""
    F, L, Z = phi.shape
    acc = 0.0
    for i in range(F):
        for k in range(L):
            sg = 0.0
            for g in range(Z):
                f = t[i, k] * phi[i, k, g]
                sg += f * _dlogp(f, phib[i, g], logp, slope, df)
            acc += W[i, k] * sg
    return acc


@njit(cache=True, nogil=True)
def _weights(base, t, lam, W):
    """Per-fabric softmax of base - lam t into W (F, L), fabric totals 1/F; returns the mean
    per-fabric effective sample size."""
    F, L = t.shape
    ess = 0.0
    for i in range(F):
        mx = -np.inf
        for k in range(L):
            v = base[i, k] - lam * t[i, k]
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
            W[i, k] /= tot
            sq += W[i, k] * W[i, k]
            W[i, k] /= F
        ess += 1.0 / sq
    return ess / F


@njit(cache=True, nogil=True)
def _force_moment(base, t, fsum, lam):
    """Mean over fabrics of the per-grain force sum y = t * fsum under softmax(base - lam t),
    and its derivative in lam, -Cov(y, t) (averaged over fabrics)."""
    F, L = t.shape
    acc = 0.0
    dacc = 0.0
    for i in range(F):
        mx = -np.inf
        for k in range(L):
            v = base[i, k] - lam * t[i, k]
            if v > mx:
                mx = v
        tot = 0.0
        num = 0.0
        num_t = 0.0
        num_yt = 0.0
        for k in range(L):
            e = np.exp(base[i, k] - lam * t[i, k] - mx)
            y = t[i, k] * fsum[i, k]
            tot += e
            num += e * y
            num_t += e * t[i, k]
            num_yt += e * y * t[i, k]
        m = num / tot
        acc += m
        dacc -= num_yt / tot - m * (num_t / tot)
    return acc / F, dacc / F


@njit(cache=True, nogil=True)
def _accumulate(
    W, t, phi, phib, cabs, s, mf, end_w, df, nf, nphi, dx, nx, ns, dt, nt, hfp, hcic, hsq, hx, hfz
):
    """Add one population's states (weights W, fabric totals 1/F) to the shared contact-end
    histograms (each end weighing ``end_w`` W; forces in units of ``mf``) and fill its own
    P_f masses ``hfz`` (ends weighing W / Z); returns its (n_s,), (n_t,) masses and moments
    (<s^2>, <tn>, <tn^2>, <log tn>, <s>) with tn = t / <t> of the population, and <t>."""
    F, L, Z = phi.shape
    mt = 0.0
    for i in range(F):
        for k in range(L):
            mt += W[i, k] * t[i, k]
    hs = np.zeros(ns)
    ht = np.zeros(nt)
    mom = np.zeros(5)
    ds = 2.0 / ns
    for i in range(F):
        for k in range(L):
            w = W[i, k]
            wq = end_w * w
            for g in range(Z):
                f = t[i, k] * phi[i, k, g] / mf
                p = np.uint64(phib[i, g])
                j = np.uint64(f / df)
                if j < nf:
                    hfp[j, p] += wq
                    hfz[j] += w / Z
                jl, jh, rl, rh = _cic_split(f / df - 0.5, nf, False)
                hcic[jl, p] += rl * wq
                hcic[jh, p] += rh * wq
                hsq[jl, p] += (rl * wq) ** 2
                hsq[jh, p] += (rh * wq) ** 2
                jx = np.uint64(f * cabs[i, g] / dx)
                if jx < nx:
                    hx[jx] += wq
            sv = s[i, k]
            js = int((sv + 1.0) / ds)
            js = min(max(js, 0), ns - 1)
            hs[js] += w
            tn = t[i, k] / mt
            jt = np.uint64(tn / dt)
            if jt < nt:
                ht[jt] += w
            mom[0] += w * sv * sv
            mom[1] += w * tn
            mom[2] += w * tn * tn
            mom[3] += w * np.log(tn)
            mom[4] += w * sv
    return hs, ht, mom, mt


# ----------------------------------------------------------------------------------------------
# The iteration
# ----------------------------------------------------------------------------------------------


class Step(NamedTuple):
    """One iteration's weights and observables."""

    W: list  # per population (F, L) weights, fabric totals 1/F
    lam: float
    mean_force: float  # <f> of the ensemble in the units of the P that weighted it
    hfp: np.ndarray  # (n_f, n_phi) contact-end masses
    hcic: np.ndarray
    hsq: np.ndarray
    hx: np.ndarray
    pops: list  # per population (hfz, hs, ht, mom, mt, ess)
    logp: np.ndarray  # (n_phi, n_f) next log P
    slope: np.ndarray
    params: np.ndarray  # (n_pop, 3) sigma mle, beta mle, beta moments
    #: the separable closure's cell values that made W (every population's in turn, NaN
    #: without weight; :class:`.acceleration.CellAnderson`), where known; else None
    cells: np.ndarray | None = None


def _mean_z(pops) -> float:
    return float(sum(p.fraction * p.z for p in pops))


def _multiplier(bases, pops, zbar: float, lam0: float) -> float:
    r""":math:`\lambda` with mean contact force 1: :math:`\sum_Z x_Z \langle t\,\Sigma f\rangle_Z
    / \bar Z = 1`; 0 when :math:`\bar Z = 4` (the scaling identity)."""
    if abs(zbar - 4.0) < 1e-12:
        return 0.0

    def gap(lam):
        g = d = 0.0
        for b, p in zip(bases, pops):
            m, dm = _force_moment(b, p.t, p.fsum, lam)
            g += p.fraction * m
            d += p.fraction * dm
        return g / zbar - 1.0, d / zbar

    # Newton from the previous multiplier (the gap is decreasing in lam: its derivative is
    # minus a covariance of y and t), then bisection-safe brentq if Newton does not settle
    lam = lam0
    for _ in range(8):
        g, d = gap(lam)
        if abs(g) < 1e-13:
            return float(lam)
        if not (d < 0 and np.isfinite(d)):
            break
        lam = lam - g / d
    scale = 1.0 / float(np.mean([p.t_ref for p in pops]))
    lo, hi = lam0 - scale, lam0 + scale
    for _ in range(60):
        if gap(lo)[0] > 0 > gap(hi)[0]:
            return float(optimize.brentq(lambda x: gap(x)[0], lo, hi, xtol=1e-14, rtol=1e-13))
        lo, hi = lo - 2 * (hi - lo), hi + 2 * (hi - lo)
    raise ValueError(
        "mixture: no multiplier gives mean contact force 1 within the load "
        "samples; raise n_loads or t_scale_factor"
    )


def _observe(W, lam, pops, grid, zbar) -> Step:
    mf = sum(p.fraction * float(np.sum(w * p.t * p.fsum)) for w, p in zip(W, pops)) / zbar
    hfp = np.zeros((grid.nf, grid.nphi))
    hcic, hsq, hx = np.zeros_like(hfp), np.zeros_like(hfp), np.zeros(grid.nx)
    out, params = [], []
    for w, p in zip(W, pops):
        hfz = np.zeros(grid.nf)
        hs, ht, mom, mt = _accumulate(
            w,
            p.t,
            p.phi,
            p.phib,
            p.cabs,
            p.s,
            mf,
            p.fraction / zbar,
            grid.df,
            grid.nf,
            grid.nphi,
            grid.dx,
            grid.nx,
            grid.ns,
            grid.dt,
            grid.nt,
            hfp,
            hcic,
            hsq,
            hx,
            hfz,
        )
        ess = float(np.mean(1.0 / np.sum((w * w.shape[0]) ** 2, axis=1)))
        out.append((hfz, hs, ht, mom, float(mt), ess))
        params.append(
            (
                fits.sigma_mle_from_s2(mom[0]).value,
                fits.beta_mle_from_c(-mom[3]).value,
                fits.beta_moments_from(mom[1], mom[2]).value,
            )
        )
    logp, slope = grid_log_density(hcic, hsq, grid)
    return Step(
        W=W,
        lam=lam,
        mean_force=mf,
        hfp=hfp,
        hcic=hcic,
        hsq=hsq,
        hx=hx,
        pops=out,
        logp=logp,
        slope=slope,
        params=np.array(params, dtype=np.float64),
    )


def _weigh(bases, pops, lam) -> list:
    W = []
    for b, p in zip(bases, pops):
        w = np.empty(p.t.shape)
        _weights(b, p.t, lam, w)
        W.append(w)
    return W


def _bases(closure, pops, logp, slope, grid, Wprev, cacc: CellAnderson | None = None) -> list:
    """Per population the log load factor plus the proposal correction (F, L) under
    ``closure`` from the log density ``logp``, ``slope``; ``separable``: the conditional mean
    over each (t, s) cell weighted by ``Wprev`` (per population), its cell values of every
    population mixed together by ``cacc`` when given (:class:`.acceleration.CellAnderson`)."""
    ncell = SEPARABLE_CELLS[0] * SEPARABLE_CELLS[1]
    As = [_log_pfactor(p.t, p.phi, p.phib, logp, slope, grid.df) for p in pops]
    if closure == "separable" and cacc is not None:
        cv = [_cell_logmean(A, w, p.cells, ncell) for A, w, p in zip(As, Wprev, pops)]
        mixed = cacc.step(np.concatenate([c[0] for c in cv]), np.concatenate([c[1] for c in cv]))
        As = [
            _from_cells(A, mixed[i * ncell : (i + 1) * ncell], c[1], p.cells)
            for i, (A, c, p) in enumerate(zip(As, cv, pops))
        ]
    elif closure == "separable":
        As = [_conditional_logmean(A, w, p.cells, ncell) for A, w, p in zip(As, Wprev, pops)]
    return [A + p.corr for A, p in zip(As, pops)]


def _rel_change(a: np.ndarray, b: np.ndarray) -> float:
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(b != 0)):
        return float("inf")
    return float(np.max(np.abs(a / b - 1.0)))


def dem_logp(forces, angles, grid, weights=None):
    r"""log P_ftheta measured on DEM contact ends (the ``dem_p`` closure's input):
    ``forces`` (M,) in any unit (divided by their mean), ``angles`` (M,) radians; histogrammed
    cloud-in-cell on the solver's grid and smoothed by
    :func:`edwards.transport.smooth_log_density`. Returns ``(logp (n_phi, n_f), slope)``."""
    f = np.asarray(forces, dtype=np.float64)
    w = np.full(f.size, 1.0 / f.size) if weights is None else np.asarray(weights, np.float64)
    f = f / (np.sum(w * f) / np.sum(w))
    p = np.minimum((fold_angle(angles) / grid.dphi).astype(np.int64), grid.nphi - 1)
    x = f / grid.df - 0.5
    lo = np.clip(np.floor(x), 0, grid.nf - 1).astype(np.int64)
    r = np.clip(x - lo, 0.0, 1.0)
    r = np.where(x <= 0, 0.0, r)
    inside = x < grid.nf - 1
    hc, hq = np.zeros((grid.nf, grid.nphi)), np.zeros((grid.nf, grid.nphi))
    hi = np.minimum(lo + 1, grid.nf - 1)
    np.add.at(hc, (lo[inside], p[inside]), ((1 - r) * w)[inside])
    np.add.at(hc, (hi[inside], p[inside]), (r * w)[inside])
    np.add.at(hq, (lo[inside], p[inside]), (((1 - r) * w) ** 2)[inside])
    np.add.at(hq, (hi[inside], p[inside]), ((r * w) ** 2)[inside])
    return grid_log_density(hc, hq, grid)


def _iterate(
    closure,
    pops,
    grid,
    zbar,
    cur: Step,
    hist,
    phist,
    log,
    *,
    max_iterations,
    tolerance_l1,
    tolerance_params,
    acceleration="anderson",
):
    """The fixed-point iteration: ``(converged, iterations, last step, the step whose log
    density weighted the last one)``; ``acceleration`` ``anderson`` mixes the log densities of
    the ``full`` closure and the cell values of the ``separable`` closure, which remembers the
    previous weights (:mod:`.acceleration`)."""
    acc = Anderson() if acceleration == "anderson" and closure == "full" else None
    cacc = (
        CellAnderson(start=cur.cells)
        if acceleration == "anderson" and closure == "separable"
        else None
    )
    converged, iterations, reducing, l1_prev, used = False, 0, 0, np.inf, cur
    for it in range(1, max_iterations + 1):
        iterations = it
        bases = _bases(closure, pops, cur.logp, cur.slope, grid, cur.W, cacc)
        lam = _multiplier(bases, pops, zbar, cur.lam)
        nxt = _observe(_weigh(bases, pops, lam), lam, pops, grid, zbar)
        if acc is not None:
            v = acc.step(_pack(cur.logp, cur.slope), _pack(nxt.logp, nxt.slope))
            n = nxt.logp.size
            nxt = nxt._replace(logp=v[:n].reshape(nxt.logp.shape), slope=np.minimum(v[n:], -0.1))
        if cacc is not None:
            nxt = nxt._replace(cells=cacc.values())
        m0 = cur.hfp / max(cur.hfp.sum(), 1e-300)
        m1 = nxt.hfp / max(nxt.hfp.sum(), 1e-300)
        l1 = float(np.abs(m1 - m0).sum())
        dpar = _rel_change(nxt.params, cur.params)
        _record(hist, phist, nxt, pops, l1)
        log(
            f"iteration {it}: L1={l1:.3e} dpar={dpar:.2e} lambda={lam:.5g} "
            f"identity {hist['identity'][-1]:+.2e} "
            + " ".join(
                f"Z{p.z}: sigma={q[0]:.4f} beta={q[1]:.3f}" for p, q in zip(pops, nxt.params)
            )
        )
        reducing += it > 1 and l1 < l1_prev
        l1_prev = l1
        used, cur = cur, nxt
        if l1 < tolerance_l1 and dpar < tolerance_params and reducing >= MIN_REDUCING_ITERATIONS:
            converged = True
            break
    return converged, iterations, cur, used


def _record(hist, phist, step: Step, pops, l1) -> None:
    mean_t = sum(p.fraction * q[4] for p, q in zip(pops, step.pops))
    zbar = _mean_z(pops)
    hist["l1"].append(l1)
    hist["lambda"].append(step.lam)
    hist["mean_force"].append(step.mean_force)
    hist["identity"].append(step.lam * mean_t - (zbar - 4.0) / 2.0)
    for p, q, par in zip(pops, step.pops, step.params):
        h = phist[p.z]
        h["sigma"].append(par[0])
        h["beta_mle"].append(par[1])
        h["beta_moments"].append(par[2])
        h["mean_ess"].append(q[5])


# ----------------------------------------------------------------------------------------------
# Fits and the result
# ----------------------------------------------------------------------------------------------


def _fit_all(s, t, w, fit_only=None) -> tuple[dict, dict, dict]:
    """sigma, beta {estimator: value} and statuses of weighted samples
    (:func:`.fitting.fit_estimates`: every estimator, or the pairs of ``fit_only``)."""
    return fit_estimates(s, t, w, fit_only)


def fabric_spread(s, t, W, n_bootstrap: int, rng: np.random.Generator) -> dict:
    """Standard deviation over ``n_bootstrap`` resamples of the fabrics (rows of the (F, L)
    arrays, weights kept) of every estimator in :data:`BOOTSTRAP_ESTIMATORS` (each a function
    of weighted moments, so a replicate is one product of its fabric counts with the per-fabric
    moment sums): {"<sigma|beta>_<estimator>": sd}, NaN where fewer than 2 replicates fit."""
    F = s.shape[0]
    g = np.stack(
        [
            W.sum(1),
            (W * s).sum(1),
            (W * s * s).sum(1),
            (W * t).sum(1),
            (W * t * t).sum(1),
            (W * np.log(t)).sum(1),
        ],
        axis=1,
    )  # (F, 6)
    counts = np.stack(
        [np.bincount(rng.integers(0, F, F), minlength=F) for _ in range(int(n_bootstrap))]
    ).astype(np.float64)
    m = counts @ g
    m = m[:, 1:] / m[:, :1]  # <s>, <s^2>, <t>, <t^2>, <log t>
    vals = {
        "sigma_mle": fits.sigma_mle_batch(m[:, 1])[0],
        "sigma_sd": fits.sd_batch(m[:, 0], m[:, 1])[0],
        "beta_mle": fits.beta_mle_batch(np.log(m[:, 2]) - m[:, 4])[0],
        "beta_moments": fits.beta_moments_batch(m[:, 2], m[:, 3])[0],
    }
    out = {}
    for k, v in vals.items():
        v = np.asarray(v, dtype=np.float64)
        v = v[np.isfinite(v)]
        out[k] = float(np.std(v, ddof=1)) if v.size >= 2 else float("nan")
    return out


def _population_result(
    p: Population, W, q, grid, min_population, n_bootstrap, rng, history, fit_only=None
) -> PopulationResult:
    hfz, hs, ht, mom, mt, ess = q
    sigma, beta, status = _fit_all(p.s, p.t, W, fit_only)
    spread = fabric_spread(p.s, p.t, W, n_bootstrap, rng) if n_bootstrap > 0 else {}
    return PopulationResult(
        z=p.z,
        fraction=p.fraction,
        n_fabrics=p.theta.shape[0],
        n_fabrics_dropped=p.dropped,
        n_available=p.n_available,
        small_sample=p.theta.shape[0] < min_population,
        mean_ess=ess,
        mean_t=mt,
        P_f=hfz / grid.df,
        P_s=hs / (2.0 / grid.ns),
        P_t=ht / grid.dt,
        sigma=sigma,
        beta=beta,
        fit_status=status,
        spread=spread,
        history={k: np.asarray(v, dtype=np.float64) for k, v in history.items()},
    )


def _mc_errors(pops, W, quantities, n_batches: int) -> dict | None:
    """{"Z<z>_<kind>_<estimator>": se} of every population (:func:`.fitting.jackknife_errors`);
    None if no ``quantities`` were asked for."""
    if quantities is None:
        return None
    return {
        f"Z{p.z}_{k}": v
        for p, w in zip(pops, W)
        for k, v in jackknife_errors(p.s, p.t, w, tuple(quantities), n_batches).items()
    }


def _all_population(pops, W, grid, fit_only=None) -> dict:
    """The grains of every population together (weights x_Z W): P_s, P_t (t in units of the
    mixture's mean t) and fits (every estimator, or with ``fit_only`` (the per-population
    pairs a caller asked for) none: all NaN, not requested)."""
    s = np.concatenate([p.s.ravel() for p in pops])
    t = np.concatenate([p.t.ravel() for p in pops])
    w = np.concatenate([p.fraction * wi.ravel() for p, wi in zip(pops, W)])
    sigma, beta, status = _fit_all(s, t, w, None if fit_only is None else ())
    mt = float(np.sum(w * t) / np.sum(w))
    return {
        "P_s": fits.density(s, grid.s_edges, w),
        "P_t": fits.density(t / mt, grid.t_edges, w),
        "sigma": sigma,
        "beta": beta,
        "fit_status": status,
    }


# ----------------------------------------------------------------------------------------------
# Entry point
# ----------------------------------------------------------------------------------------------


def _check(
    closure,
    fabrics,
    fractions,
    n_loads,
    max_iterations,
    tolerance_l1,
    tolerance_params,
    lambda_flat,
    dem_p,
):
    if closure not in CLOSURES:
        raise ValueError(f"closure = {closure!r}: choose from {CLOSURES}")
    if not fabrics:
        raise ValueError("mixture: no population to solve")
    if set(fabrics) != set(fractions):
        raise ValueError(
            f"mixture: fabrics for Z = {sorted(fabrics)} but fractions for Z = {sorted(fractions)}"
        )
    for z, x in fractions.items():
        if int(z) < 3:
            raise ValueError(
                f"mixture: population Z = {z}: need Z >= 3 (a grain with fewer "
                f"contacts is a rattler)"
            )
        if not (np.isfinite(x) and x > 0):
            raise ValueError(f"mixture: fraction of Z = {z} is {x!r}: need a finite value > 0")
    check_iteration(
        n_loads,
        max_iterations,
        tolerance_l1=tolerance_l1,
        tolerance_params=tolerance_params,
        lambda_flat=lambda_flat,
    )
    if closure == "dem_p" and dem_p is None:
        raise ValueError("closure 'dem_p' needs the DEM's contact forces and angles (dem_p=)")


def mixture_key(
    fabrics: dict, fractions: dict, n_loads: int, seed: int, t_scale_factor: float, n_phi: int
) -> tuple:
    """What the populations' sample sets depend on (a digest of every fabric and fraction and
    the sampling settings): equal keys, identical samples."""
    import hashlib

    h = hashlib.blake2b(digest_size=16)
    for z in sorted(fabrics):
        h.update(np.ascontiguousarray(fabrics[z], dtype=np.float64).tobytes())
        h.update(np.float64(fractions[z]).tobytes())
    return (h.hexdigest(), int(n_loads), int(seed), float(t_scale_factor), int(n_phi))


def make_populations(
    fabrics: dict,
    fractions: dict,
    *,
    n_loads: int = 64,
    seed: int = 0,
    t_scale_factor: float = 1.25,
    grids: dict | None = None,
    n_available: dict | None = None,
) -> tuple:
    """The sample sets of every population of a mixture solve, drawn once so that solves
    with the same fabrics, fractions and sampling settings (the refinement check's variants)
    share them: ``(key, [Population])`` for ``solve_mixture(samples=...)``."""
    fabrics = {int(z): v for z, v in fabrics.items()}
    fractions = {int(z): float(v) for z, v in fractions.items()}
    grid = _make_grid(_grid_settings(grids))
    return (
        mixture_key(fabrics, fractions, n_loads, seed, t_scale_factor, grid.nphi),
        _draw_populations(fabrics, fractions, n_loads, seed, t_scale_factor, grid, n_available),
    )


def _draw_populations(fabrics, fractions, n_loads, seed, t_scale_factor, grid, n_available):
    total = sum(fractions.values())
    return [
        make_population(
            fabrics[z],
            z,
            fractions[z] / total,
            n_loads,
            population_rng(seed, z, "loads"),
            grid,
            t_scale_factor=t_scale_factor,
            n_available=(n_available or {}).get(z),
        )
        for z in sorted(fabrics)
    ]


def _populations_for(
    samples, fabrics, fractions, n_loads, seed, t_scale_factor, grid, n_available
) -> list:
    """``samples`` (:func:`make_populations`) if drawn with these settings, else a fresh draw;
    ValueError naming both keys otherwise."""
    if samples is None:
        return _draw_populations(
            fabrics, fractions, n_loads, seed, t_scale_factor, grid, n_available
        )
    want = mixture_key(fabrics, fractions, n_loads, seed, t_scale_factor, grid.nphi)
    if tuple(samples[0]) != want:
        raise ValueError(
            f"mixture samples drawn with {samples[0][1:]} (fabrics "
            f"{samples[0][0]}) do not match this solve's {want[1:]} (fabrics "
            f"{want[0]})"
        )
    return samples[1]


def solve_mixture(
    fabrics: dict,
    fractions: dict,
    *,
    closure: str = "full",
    n_loads: int = 64,
    seed: int = 0,
    max_iterations: int = 200,
    tolerance_l1: float = TOLERANCE_L1,
    tolerance_params: float = TOLERANCE_PARAMS,
    t_scale_factor: float = 1.25,
    lambda_flat: float = 1.0,
    dem_p: tuple | None = None,
    n_available: dict | None = None,
    excluded: dict | None = None,
    min_population: int = 1000,
    n_bootstrap: int = 100,
    loading: str = "",
    mode: str = "",
    fabric_source: str = "",
    grids: dict | None = None,
    acceleration: str = "anderson",
    samples: tuple | None = None,
    warm_start: WarmStart | None = None,
    fit_only=None,
    mc_quantities=None,
    mc_groups: int = 8,
    log=None,
) -> MixtureResult:
    r"""Solve the transport equation for a mixture of coordination numbers (module docstring).

    Parameters
    ----------
    fabrics : {Z: (F_Z, Z) contact angles, radians}, one entry per population.
    fractions : {Z: x_Z}, the DEM's fractions (renormalised to sum 1 here).
    closure : one of :data:`CLOSURES`.
    n_loads, seed : load samples per fabric and their seed (:func:`population_rng`).
    dem_p : ``(forces (M,), angles (M,))`` of the DEM's contact ends, for ``dem_p``.
    n_available : {Z: DEM grain count}, recorded; ``excluded``: {Z: count} not solved.
    min_population : fewer fabrics flag a population ``small_sample``.
    n_bootstrap : resamples of the fabrics for the fits' spread (0: none).
    grids : overrides of :data:`edwards.transport.solver.GRID_DEFAULTS`; ``log``: callable(str).
    acceleration : :data:`edwards.transport.solver.ACCELERATIONS` (``anderson`` acts on the
        ``full`` and ``separable`` closures).
    samples : :func:`make_populations` drawn with the same fabrics, fractions and settings
        (reused, the same numbers as a fresh draw), or None.
    warm_start : start the fixed-point iteration from this log density (:class:`.warm.WarmStart`,
        e.g. another solve's ``final_density``, re-binned onto this grid) instead of the flat
        measure; the same fixed point. Not used by ``flat`` and ``dem_p``; not recorded.
    fit_only : fit only these ``(kind, estimator)`` pairs per population (the others and
        ``all``'s fits NaN, not requested; :func:`.fitting.fit_estimates`); None: every one.
    mc_quantities, mc_groups : ``(kind, estimator)`` pairs whose Monte Carlo error is
        estimated per population by a jackknife over load groups
        (:func:`.fitting.jackknife_errors`), or None.
    """
    if acceleration not in ACCELERATIONS:
        raise ValueError(f"acceleration = {acceleration!r}: choose from {ACCELERATIONS}")
    fabrics = {int(z): v for z, v in fabrics.items()}
    fractions = {int(z): float(v) for z, v in fractions.items()}
    _check(
        closure,
        fabrics,
        fractions,
        n_loads,
        max_iterations,
        tolerance_l1,
        tolerance_params,
        lambda_flat,
        dem_p,
    )
    log = log or (lambda msg: None)
    g = _grid_settings(grids)
    grid = _make_grid(g)
    pops = _populations_for(
        samples, fabrics, fractions, n_loads, seed, t_scale_factor, grid, n_available
    )
    zbar = _mean_z(pops)
    params = dict(
        closure=closure,
        n_loads=int(n_loads),
        seed=int(seed),
        max_iterations=int(max_iterations),
        tolerance_l1=float(tolerance_l1),
        tolerance_params=float(tolerance_params),
        t_scale_factor=float(t_scale_factor),
        lambda_flat=float(lambda_flat),
        min_population=int(min_population),
        n_bootstrap=int(n_bootstrap),
        grids=g,
        acceleration=acceleration,
        populations=_population_params(pops, fabrics),
    )
    _log_populations(log, closure, pops, zbar)
    hist = {k: [] for k in HISTORY_NAMES}
    phist = {p.z: {k: [] for k in POP_HISTORY_NAMES} for p in pops}
    converged, iterations, cur, used = _solve_closure(
        closure,
        pops,
        grid,
        zbar,
        hist,
        phist,
        log,
        lambda_flat=lambda_flat,
        dem_p=dem_p,
        max_iterations=int(max_iterations),
        tolerance_l1=float(tolerance_l1),
        tolerance_params=float(tolerance_params),
        acceleration=acceleration,
        warm_start=warm_start,
    )
    presults = _population_results(
        pops, cur, grid, min_population, n_bootstrap, seed, phist, fit_only
    )
    mean_t = sum(p.fraction * q[4] for p, q in zip(pops, cur.pops))
    return MixtureResult(
        loading=loading,
        mode=mode,
        closure=closure,
        converged=bool(converged),
        iterations=int(iterations),
        lambda_=float(cur.lam),
        mean_z=zbar,
        mean_t=float(mean_t),
        identity_lhs=float(cur.lam * mean_t),
        identity_rhs=(zbar - 4.0) / 2.0,
        n_loads=int(n_loads),
        seed=int(seed),
        fabric_source=fabric_source,
        f_edges=grid.f_edges,
        phi_edges=grid.phi_edges,
        fx_edges=grid.fx_edges,
        s_edges=grid.s_edges,
        t_edges=grid.t_edges,
        P_ftheta=cur.hfp / (4 * grid.dphi * grid.df),
        P_f=cur.hfp.sum(axis=1) / grid.df,
        P_fx=cur.hx / grid.dx,
        populations=presults,
        all=_all_population(pops, cur.W, grid, fit_only),
        excluded={int(k): int(v) for k, v in (excluded or {}).items()},
        history={k: np.asarray(v, dtype=np.float64) for k, v in hist.items()},
        params=params,
        convergence=convergence(pops, cur, used, grid, zbar),
        final_density=warm_of(grid.f_edges, cur.logp, cur.slope, cur.cells),
        mc_error=_mc_errors(pops, cur.W, mc_quantities, mc_groups),
    )


def _population_results(
    pops, cur, grid, min_population, n_bootstrap, seed, phist, fit_only
) -> dict:
    """{Z: :class:`PopulationResult`} of the last step ``cur`` (the fabric bootstrap's generator
    a child of ``seed``)."""
    brng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(2,)))
    return {
        p.z: _population_result(
            p, w, q, grid, int(min_population), int(n_bootstrap), brng, phist[p.z], fit_only
        )
        for p, w, q in zip(pops, cur.W, cur.pops)
    }


def _population_params(pops, fabrics) -> dict:
    """{"<z>": {fraction, n_fabrics (solved), n_input}} of the solve's ``params``."""
    return {
        str(p.z): {
            "fraction": p.fraction,
            "n_fabrics": p.theta.shape[0],
            "n_input": int(fabrics[p.z].shape[0]),
        }
        for p in pops
    }


def _log_populations(log, closure, pops, zbar) -> None:
    log(
        f"mixture {closure}: "
        + ", ".join(
            f"Z={p.z}: x={p.fraction:.4f} F={p.theta.shape[0]} (dropped {p.dropped})" for p in pops
        )
        + f"; mean Z = {zbar:.5f}, identity lambda <t> = {(zbar - 4) / 2:+.5f}"
    )


def _solve_closure(
    closure,
    pops,
    grid,
    zbar,
    hist,
    phist,
    log,
    *,
    lambda_flat,
    dem_p,
    max_iterations,
    tolerance_l1,
    tolerance_params,
    acceleration="anderson",
    warm_start=None,
):
    """The weights of every population under ``closure``: ``(converged, iterations, cur)``
    with ``cur`` the last observation (:func:`_observe`); ``hist``/``phist`` filled. ``flat``:
    the flat measure at ``lambda_flat``, no iteration; ``dem_p``: one step from the flat start
    with the DEM's measured p; otherwise the fixed-point iteration (:func:`_iterate`)."""
    if closure == "flat":
        cur = _observe([_flat(p, lambda_flat) for p in pops], lambda_flat, pops, grid, zbar)
        _record(hist, phist, cur, pops, np.nan)
        return True, 0, cur, None
    if warm_start is not None and closure != "dem_p":
        start = _warm_step(warm_start, pops, grid, zbar, closure)
    else:
        start = _observe([_flat(p, (p.z - 2) / p.t_ref) for p in pops], 0.0, pops, grid, zbar)
    _record(hist, phist, start, pops, np.nan)
    if closure == "dem_p":
        logp, slope = dem_logp(*dem_p, grid)
        bases = _bases("full", pops, logp, slope, grid, None)
        lam = _multiplier(bases, pops, zbar, 0.0)
        cur = _observe(_weigh(bases, pops, lam), lam, pops, grid, zbar)
        _record(hist, phist, cur, pops, np.nan)
        return True, 1, cur, (logp, slope)
    converged, iterations, cur, used = _iterate(
        closure,
        pops,
        grid,
        zbar,
        start,
        hist,
        phist,
        log,
        max_iterations=max_iterations,
        tolerance_l1=tolerance_l1,
        tolerance_params=tolerance_params,
        acceleration=acceleration,
    )
    if not converged:
        log(f"NOT CONVERGED after {iterations} iterations (L1={hist['l1'][-1]:.3e})")
    return converged, iterations, cur, (used.logp, used.slope)


def _warm_step(warm_start: WarmStart, pops, grid, zbar: float, closure: str = "full") -> Step:
    """The start of the iteration from another solve's log density (re-binned onto ``grid``):
    every population weighted by it under the full load factor, at the multiplier that gives
    mean contact force 1; for ``separable`` with the warm start's cell values
    (:func:`.warm.cells_for`), under those (the separable closure's own weights)."""
    logp, slope = on_grid(warm_start, grid.f_edges, grid.nphi)
    bases = _bases("full", pops, logp, slope, grid, None)
    ncell = SEPARABLE_CELLS[0] * SEPARABLE_CELLS[1]
    cells = cells_for(warm_start, len(pops) * ncell) if closure == "separable" else None
    if cells is not None:
        v, m = np.nan_to_num(cells, nan=0.0), np.isfinite(cells) * 1.0
        bases = [
            _from_cells(
                b - p.corr, v[i * ncell : (i + 1) * ncell], m[i * ncell : (i + 1) * ncell], p.cells
            )
            + p.corr
            for i, (b, p) in enumerate(zip(bases, pops))
        ]
    lam = _multiplier(bases, pops, zbar, 0.0)
    return _observe(_weigh(bases, pops, lam), lam, pops, grid, zbar)._replace(cells=cells)


def convergence(pops, cur: Step, used, grid, zbar: float) -> dict:
    r"""The convergence measures of a mixture solve (module docstring, the scaling identity):
    ``J`` = :math:`\sum_Z x_Z\langle\sum_\gamma f_\gamma\partial_f\ln P\rangle_Z/\bar Z`
    with the exact derivative of the P that weighted the final states (``used`` = (logp,
    slope); NaN without one), -1 at a fixed point whose P is the contact-end distribution;
    ``identity_gap`` = :math:`\lambda\langle t\rangle - (\bar Z - 4)/2` (0 at the fixed
    point); ``scaling_residual`` = :math:`\bar Z J/2 - \lambda\langle t\rangle + \bar Z - 2`,
    the per-fabric scaling identity (0 for any P up to the Monte Carlo error), so that
    ``identity_gap`` = :math:`(\bar Z/2)(J + 1)` - ``scaling_residual``."""
    mean_t = sum(p.fraction * q[4] for p, q in zip(pops, cur.pops))
    lt = cur.lam * mean_t
    if used is None:
        J = float("nan")
    else:
        J = (
            sum(
                p.fraction * _score_sum(w, p.t, p.phi, p.phib, used[0], used[1], grid.df)
                for p, w in zip(pops, cur.W)
            )
            / zbar
        )
    return {
        "J": float(J),
        "identity_gap": float(lt - (zbar - 4.0) / 2.0),
        "scaling_residual": float(zbar * J / 2 - lt + zbar - 2.0),
        "mean_force": float(cur.mean_force),
    }


def _flat(p: Population, lam: float) -> np.ndarray:
    """Flat-measure weights of one population at multiplier ``lam`` (per-fabric normalised)."""
    w = np.empty(p.t.shape)
    _weights(p.corr, p.t, lam, w)
    return w


# ----------------------------------------------------------------------------------------------
# Inputs from the DEM tables
# ----------------------------------------------------------------------------------------------


class MixtureInputs(NamedTuple):
    """What a mixture solve takes from the DEM tables (:func:`inputs_from_tables`)."""

    fabrics: dict  # {Z: (F_Z, Z) angles}, a seeded subsample of at most n_fabrics
    fractions: dict  # {Z: x_Z} among the interior non-rattlers of the solved Z
    n_available: dict  # {Z: DEM grains}
    excluded: dict  # {Z: DEM grains} of Z not solved (not listed, or too few grains)
    dem_forces: np.ndarray  # (M,) contact-end forces of the solved populations' grains
    dem_angles: np.ndarray  # (M,) their angles, radians
    description: str


def inputs_from_tables(
    grains, contacts, populations, n_fabrics: int, seed: int, source: str = "tables"
) -> MixtureInputs:
    """The populations' fabrics, fractions and contact ends from ``ensemble.h5`` tables
    (pandas DataFrames in its format; interior grains only).

    Every listed Z with at least :data:`MIN_FABRICS` interior non-rattler grains is solved:
    its fabric is a seeded subsample (without replacement, :func:`population_rng`) of at most
    ``n_fabrics`` of them, and its fraction is its share of the non-rattlers of the solved Z.
    Other Z (not listed, or too few grains) are ``excluded`` with their counts. The contact
    ends (``dem_p``) are every contact row of a solved population's grains."""
    from .fabric import fabric_from_tables

    ratt = grains["rattler"].to_numpy(bool)
    z_all = grains["z"].to_numpy(np.int64)
    zs, counts = np.unique(z_all[~ratt], return_counts=True)
    count = {int(z): int(c) for z, c in zip(zs, counts)}
    wanted = sorted(int(z) for z in populations)
    solved = [z for z in wanted if count.get(z, 0) >= MIN_FABRICS]
    if not solved:
        raise ValueError(
            f"{source}: no population of Z in {wanted} has >= {MIN_FABRICS} "
            f"interior non-rattler grains (counts {count})"
        )
    excluded = {z: c for z, c in count.items() if z not in solved}
    fabrics = {}
    for z in solved:
        th = fabric_from_tables(grains, contacts, z=z)
        n = min(int(n_fabrics), th.shape[0])
        idx = np.sort(population_rng(seed, z, "fabric").choice(th.shape[0], size=n, replace=False))
        fabrics[z] = th[idx]
    tot = sum(count[z] for z in solved)
    keep = grains.loc[~ratt & np.isin(z_all, solved), ["seed", "grain"]]
    ends = contacts[["seed", "grain", "force", "angle"]].merge(
        keep, on=["seed", "grain"], how="inner"
    )
    desc = (
        f"packings: {source}, populations "
        + ", ".join(f"Z={z}: {fabrics[z].shape[0]} of {count[z]}" for z in solved)
        + (f"; excluded {excluded}" if excluded else "")
    )
    return MixtureInputs(
        fabrics=fabrics,
        fractions={z: count[z] / tot for z in solved},
        n_available={z: count[z] for z in solved},
        excluded=excluded,
        dem_forces=ends["force"].to_numpy(np.float64),
        dem_angles=ends["angle"].to_numpy(np.float64),
        description=desc,
    )
