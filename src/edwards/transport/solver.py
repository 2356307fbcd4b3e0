r"""The fixed-point solver of the transport equation (eqs. 2-4): a short loop over named steps.

:func:`solve` = :func:`_make_grid` (bin edges, built once) -> :func:`_make_states` (stable
cones and the fixed load samples) -> :func:`_start` -> per iteration: the mode's closure of the
load factor (:func:`_load_factor`), the multiplier search (:func:`.loading.multiplier`) and the
update
(:func:`_update`) -> :func:`_result`. Observables of one iteration are an :class:`Observables`
named tuple (moments in :class:`Moments`).
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import NamedTuple

import numpy as np
from .density import _analytic_logp, smooth_log_density
from .fabric import check_fabric, stream_rng
from ..base.isotropy import is_anisotropic
from ..stats import fits
from .fitting import jackknife_errors, fit_estimates
from .acceleration import Anderson, CellAnderson
from .kernels import (
    _accumulate,
    _cell_logmean,
    _conditional_logmean,
    _conditional_mean,
    _from_cells,
    _log_pfactor,
    _log_proposal_correction,
    _score_moment,
    _weights,
    load_samples,
)
from . import modes as _modes
from .anisotropy import (
    FLOOR_FRACTION,
    RELAXATION,
    RELAXATION_MIN,
    check_attainable,
    check_relaxation,
    multiplier,
    next_relaxation,
    relax,
    sampling_floor,
)
from .stable_set import _rays_kernel, fold_angle
from . import warm as _warm

#: The modes of the registry (:mod:`.modes`): the predictions (eqs. (2)-(3), and two readings
#: of eq. (4), see :func:`_load_factor`) and the diagnostics (``flat``: the flat measure
#: alone, no iteration), as tuples in registry order.
MODES = _modes.names(populations="z4", diagnostic=False)
DIAGNOSTIC_MODES = _modes.names(populations="z4", diagnostic=True)
INITIALS = ("flat", "exponential", "gamma2")
#: Fewest fabrics (with a stable state) and load samples per fabric a solve accepts: with one
#: load per fabric the weights cannot change and the "fixed point" is the start.
MIN_FABRICS = 20
MIN_LOADS = 4
#: ``converged`` needs at least this many iterations that reduced the L1 change.
MIN_REDUCING_ITERATIONS = 3

#: Default histogram grids (documented in the package docstring) and the force table's tail
#: (:func:`.density.smooth_log_density`: the histogram's own density up to the last bin of a
#: column with ``tail_n_min`` effective samples in every bin, a log-linear tail fitted on the
#: last ``tail_width`` of data beyond; ``pool_angles``: one density for every angle, where no
#: angle dependence is modelled). Numerical choices: :mod:`edwards.transport.refinement`
#: measures how far sigma and beta move when they are refined.
GRID_DEFAULTS = dict(
    n_f=160,
    f_max=10.0,
    n_phi=9,
    n_x=80,
    x_max=10.0,
    n_s=40,
    n_t=50,
    t_max=5.0,
    tail_n_min=50.0,
    tail_width=2.0,
    pool_angles=False,
)
#: How the fixed point is iterated: ``anderson`` (:mod:`.acceleration`, at an isotropic
#: loading: ``full`` mixes the log density, ``separable`` its cell values) or ``plain``.
ACCELERATIONS = ("anderson", "plain")

#: Names of the per-iteration history (package docstring, "File layout").
HISTORY_NAMES = (
    "l1",
    "sigma",
    "beta_mle",
    "beta_moments",
    "ratio",
    "lambda_x",
    "lambda_y",
    "mean_ess",
    "mean_force",
)

#: The stopping rule of a solve unless given (``solve``, ``solve_mixture``): the L1 change of
#: the force table and the relative change of sigma and beta between iterations.
TOLERANCE_L1 = 1e-6
TOLERANCE_PARAMS = 1e-5

#: (t, s) cells of the separable closure: n_t cells up to the 0.999 quantile of t, n_s in s.
SEPARABLE_CELLS = (80, 40)


@dataclasses.dataclass(frozen=True)
class TransportResult:
    r"""Everything one solve produced (compute with :func:`solve`; the solver's working object:
    consumers read a :class:`edwards.transport.result.TheoryResult`,
    :func:`edwards.transport.result.as_theory`, :func:`edwards.transport.read_theory`).

    Densities (package docstring, "File layout"): ``P_ftheta`` (n_f, n_phi), ``P_f`` (n_f,),
    ``P_fx`` (n_x,), ``P_s`` (n_s,), ``P_t`` (n_t,) on ``f_edges``, ``phi_edges``, ``fx_edges``,
    ``s_edges``, ``t_edges``. ``sigma`` / ``beta``: dicts estimator -> value. ``lambda_x``,
    ``lambda_y``: multipliers (units 1/<f>). ``history``: dict name -> (iterations+1,) array.
    ``params``: every input parameter. ``weights``, ``t``, ``s``: the final weighted states
    (F, L) (only in memory, not written to file; ``None`` after reading a file).
    ``fit_status``: the status of every fit ("fitted", "not fitted (at bound)", ...); a value
    that is not fitted is NaN.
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
    P_fx: np.ndarray
    P_s: np.ndarray
    P_t: np.ndarray
    sigma: dict
    beta: dict
    history: dict
    params: dict
    weights: np.ndarray | None = None
    t: np.ndarray | None = None
    s: np.ndarray | None = None
    #: "<sigma|beta>_<estimator>" -> "fitted" or "not fitted (...)" (edwards.stats.fits statuses)
    fit_status: dict | None = None
    #: where the target ratio came from: ``{"ratio_source": "config"}`` or, for a loading
    #: ``ratio: from_tables``, "tables" with the DEM's ratios (:data:`.io.SOURCE_ATTRS`)
    loading_source: dict | None = None
    #: the refinement check of the numerical choices (:func:`.refinement.check`), if it ran
    refinement: dict | None = None
    #: the convergence measures (:func:`convergence`): J, identity gap, scaling residual
    convergence: dict | None = None
    #: the test for an angle dependence of the DEM's P(f | angle) that decided whether the
    #: force table has angle columns (:func:`.angles.angle_test`), if one ran
    angle_test: dict | None = None
    #: the log density the last iterate fed back (:class:`.warm.WarmStart`; in memory only,
    #: not written): the warm start of a refinement variant
    final_density: _warm.WarmStart | None = None
    #: Monte Carlo errors from the load samples of the ``mc_quantities`` a solve was asked
    #: for (:func:`.fitting.jackknife_errors`; {"<kind>_<estimator>": se}; in memory only)
    mc_error: dict | None = None


class Grid(NamedTuple):
    """Histogram grids: sizes, bin widths and edges (all uniform), built once per solve."""

    nf: int
    nphi: int
    nx: int
    ns: int
    nt: int
    df: float
    dphi: float
    dx: float
    dt: float
    f_edges: np.ndarray
    phi_edges: np.ndarray
    fx_edges: np.ndarray
    s_edges: np.ndarray
    t_edges: np.ndarray
    tail_n_min: float = 50.0
    tail_width: float = 2.0
    pool_angles: bool = False


class States(NamedTuple):
    """The fixed sample set: per fabric its stable cone and its (F, L) load samples."""

    theta: np.ndarray  # (F, 4) fabrics with a stable state
    rf: np.ndarray  # (F, 2, 4) ray forces at t = 1
    rs: np.ndarray  # (F, 2) ray s values
    phib: np.ndarray  # (F, 4) folded-angle bin of every contact
    cabs: np.ndarray  # (F, 4) |cos theta|
    t: np.ndarray  # (F, L) load samples: t
    u: np.ndarray  # (F, L) load samples: a / t
    corr: np.ndarray  # (F, L) log flat measure / proposal
    t_ref: float  # estimate of <t> at mean force 1
    dropped: int  # fabrics without a stable state
    key: tuple = ()  # what drew them (:func:`samples_key`): a solve reuses only a match


class Moments(NamedTuple):
    """Weighted moments of one iteration (t in units of its weighted mean)."""

    s2: float
    t1: float
    t2: float
    log_t: float
    s1: float
    overflow_f: float  # contact mass beyond f_max


class Observables(NamedTuple):
    """What :func:`_accumulate` measures in one iteration (bin masses; kernels module)."""

    hfp: np.ndarray  # (n_f, n_phi) bin masses of f/<f>
    hcic: np.ndarray  # (n_f, n_phi) the same, cloud-in-cell between bin centres
    hsq: np.ndarray  # (n_f, n_phi) sums of squared weights of hcic
    hx: np.ndarray  # (n_x,)
    hs: np.ndarray  # (n_s,)
    ht: np.ndarray  # (n_t,)
    mom: Moments
    mean_force: float  # <f> in the units of the P used to weight the states
    mean_t: float


class Iterate(NamedTuple):
    """The state of the iteration after one step."""

    W: np.ndarray  # (F, L) weights, fabric totals 1/F
    obs: Observables
    logp: np.ndarray  # (n_phi, n_f) log P used by the next step
    slope: np.ndarray  # (n_phi,)
    lam_x: float
    lam_y: float
    ratio: float  # <w_x>/<w_y> achieved
    ess: float
    sigma: float
    beta_mle: float
    beta_moments: float
    #: the separable closure's cell values that made ``W`` (:class:`.acceleration.CellAnderson`,
    #: NaN without weight), where the iteration or a warm start knows them; else None
    cells: np.ndarray | None = None


def check_iteration(n_loads, max_iterations, **positive) -> None:
    """Refuse, naming the value, fewer than :data:`MIN_LOADS` load samples per fabric, a
    negative ``max_iterations`` and any of ``positive`` (name -> value) not finite and > 0:
    the settings every solver of the transport equation shares."""
    if int(n_loads) < MIN_LOADS:
        raise ValueError(f"n_loads = {n_loads}: need >= {MIN_LOADS} load samples per fabric")
    if int(max_iterations) < 0:
        raise ValueError(f"max_iterations = {max_iterations}: need >= 0")
    for name, v in positive.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: need a finite value > 0")


def _check_params(
    mode,
    ratio,
    n_loads,
    max_iterations,
    tolerance_l1,
    tolerance_params,
    initial,
    lam_flat,
    t_scale_factor,
):
    _modes.get(mode)  # ValueError naming the registered modes
    if not (np.isfinite(ratio) and ratio > 0):
        raise ValueError(f"loading ratio = {ratio!r}: need a finite ratio > 0")
    check_iteration(
        n_loads,
        max_iterations,
        tolerance_l1=tolerance_l1,
        tolerance_params=tolerance_params,
        t_scale_factor=t_scale_factor,
    )
    if not (np.isfinite(lam_flat) and lam_flat > 0):
        raise ValueError(f"lambda_flat = {lam_flat!r}: need a finite value > 0")
    if isinstance(initial, str) and initial not in INITIALS:
        raise ValueError(f"initial = {initial!r}: choose from {INITIALS}")


def _grid_settings(grids: dict | None) -> dict:
    g = dict(GRID_DEFAULTS)
    if grids:
        unknown = set(grids) - set(g)
        if unknown:
            raise ValueError(f"unknown grid key(s) {sorted(unknown)}")
        g.update(grids)
    if int(g["n_f"]) < 2:
        raise ValueError(f"grids n_f = {g['n_f']}: need >= 2 force bins")
    return g


def _make_grid(g: dict) -> Grid:
    """Bin edges and widths of every histogram of a solve (``g``: the grid settings)."""
    nf, nphi, nx, ns, nt = (int(g[k]) for k in ("n_f", "n_phi", "n_x", "n_s", "n_t"))
    return Grid(
        nf=nf,
        nphi=nphi,
        nx=nx,
        ns=ns,
        nt=nt,
        df=g["f_max"] / nf,
        dphi=(np.pi / 2) / nphi,
        dx=g["x_max"] / g["n_x"],
        dt=g["t_max"] / g["n_t"],
        f_edges=np.linspace(0, g["f_max"], nf + 1),
        phi_edges=np.linspace(0, np.pi / 2, nphi + 1),
        fx_edges=np.linspace(0, g["x_max"], nx + 1),
        s_edges=np.linspace(-1, 1, ns + 1),
        t_edges=np.linspace(0, g["t_max"], nt + 1),
        tail_n_min=float(g["tail_n_min"]),
        tail_width=float(g["tail_width"]),
        pool_angles=bool(g["pool_angles"]),
    )


def samples_key(theta, n_loads: int, seed: int, t_scale_factor: float, n_phi: int) -> tuple:
    """What a sample set depends on: a digest of the fabric ``theta`` (F, 4) and the sampling
    settings. Two solves with equal keys draw identical :class:`States`."""
    theta = np.ascontiguousarray(theta, dtype=np.float64)
    digest = hashlib.blake2b(theta.tobytes(), digest_size=16).hexdigest()
    return (digest, theta.shape, int(n_loads), int(seed), float(t_scale_factor), int(n_phi))


def make_samples(
    theta,
    *,
    n_loads: int = 64,
    seed: int = 0,
    t_scale_factor: float = 1.25,
    grids: dict | None = None,
    log=None,
) -> States:
    """The fixed sample set of :func:`solve` (stable cones and load samples), drawn once so
    that several solves with the same fabric, ``n_loads``, ``seed``, ``t_scale_factor`` and
    ``n_phi`` (the refinement check's variants) share it: pass it as ``solve(samples=...)``.
    Same arguments, same numbers as the draw inside :func:`solve`."""
    theta = check_fabric(theta)
    grid = _make_grid(_grid_settings(grids))
    return _make_states(theta, n_loads, seed, t_scale_factor, grid, log or (lambda msg: None))


def _make_states(theta, n_loads: int, seed: int, t_scale_factor: float, grid: Grid, log) -> States:
    """Stable cones of the fabrics (dropping those without a stable state) and load samples."""
    key = samples_key(theta, n_loads, seed, t_scale_factor, grid.nphi)
    rf, rs, nray = _rays_kernel(theta, 1e-9)
    good = nray > 0
    dropped = int((~good).sum())
    if not good.any():
        raise ValueError("no fabric has a stable state (all contacts in a half plane)")
    theta, rf, rs = theta[good], np.ascontiguousarray(rf[good]), np.ascontiguousarray(rs[good])
    if theta.shape[0] < MIN_FABRICS:
        raise ValueError(
            f"{theta.shape[0]} fabric(s) with a stable state ({dropped} dropped): "
            f"need >= {MIN_FABRICS}"
        )
    if dropped:
        log(f"dropped {dropped} fabric(s) without a stable state")
    phib = np.minimum((fold_angle(theta) / grid.dphi).astype(np.int64), grid.nphi - 1)
    t_ref = 2.0 * float(np.mean(np.abs(np.cos(theta)) + np.abs(np.sin(theta))))
    t_scale = t_scale_factor * t_ref / 2.0  # Gamma(2) mean = 2 * scale
    t, u = load_samples(theta.shape[0], int(n_loads), t_scale, stream_rng(seed, "loads"))
    return States(
        theta=theta,
        rf=rf,
        rs=rs,
        phib=phib,
        cabs=np.abs(np.cos(theta)),
        t=t,
        u=u,
        corr=_log_proposal_correction(t, t_scale),
        t_ref=t_ref,
        dropped=dropped,
        key=key,
    )


def _states_for(theta, n_loads, seed, t_scale_factor, grid: Grid, samples, log) -> States:
    """``samples`` if they were drawn with these settings, else a fresh draw; ValueError
    naming both keys when ``samples`` were drawn with others."""
    if samples is None:
        return _make_states(theta, n_loads, seed, t_scale_factor, grid, log)
    want = samples_key(theta, n_loads, seed, t_scale_factor, grid.nphi)
    if tuple(samples.key) != want:
        raise ValueError(
            f"samples drawn with {samples.key[1:]} (fabric {samples.key[0]}) do "
            f"not match this solve's {want[1:]} (fabric {want[0]})"
        )
    return samples


def _observe(W, st: States, grid: Grid, fade_edge: bool = False) -> Observables:
    h = _accumulate(
        W,
        st.t,
        st.u,
        st.rf,
        st.rs,
        st.phib,
        st.cabs,
        grid.df,
        grid.nf,
        grid.nphi,
        grid.dx,
        grid.nx,
        grid.ns,
        grid.dt,
        grid.nt,
        fade_edge,
    )
    return Observables(*h[:6], Moments(*(float(v) for v in h[6])), float(h[7]), float(h[8]))


def _params_of(mom: Moments) -> tuple[float, float, float]:
    """sigma (mle), beta (mle) and beta (moments) from the moments of one iteration (t in
    units of its weighted mean, so ln<t> = 0); NaN where :mod:`edwards.stats.fits` does not fit."""
    return (
        fits.sigma_mle_from_s2(mom.s2).value,
        fits.beta_mle_from_c(-mom.log_t).value,
        fits.beta_moments_from(mom.t1, mom.t2).value,
    )


def _rel_change(cur: Iterate, prev: Iterate) -> float:
    """Largest relative change of sigma and beta (mle, moments); inf if one is not fitted."""
    pairs = (
        (cur.sigma, prev.sigma),
        (cur.beta_mle, prev.beta_mle),
        (cur.beta_moments, prev.beta_moments),
    )
    if not all(np.isfinite(a) and np.isfinite(b) and b != 0 for a, b in pairs):
        return float("inf")
    return max(abs(a / b - 1) for a, b in pairs)


def grid_log_density(hcic, hsq, grid: Grid):
    """:func:`.density.smooth_log_density` with the grid's tail settings and angle pooling."""
    return smooth_log_density(
        hcic, hsq, grid.df, n_min=grid.tail_n_min, tail_width=grid.tail_width, pool=grid.pool_angles
    )


def _iterate(W, st, grid, lam_x, lam_y, mwx, mwy, ess, fade_edge=False) -> Iterate:
    obs = _observe(W, st, grid, fade_edge)
    logp, slope = grid_log_density(obs.hcic, obs.hsq, grid)
    sig, bml, bmo = _params_of(obs.mom)
    return Iterate(
        W=W,
        obs=obs,
        logp=logp,
        slope=slope,
        lam_x=lam_x,
        lam_y=lam_y,
        ratio=mwx / mwy,
        ess=ess,
        sigma=sig,
        beta_mle=bml,
        beta_moments=bmo,
    )


def _start(
    st: States,
    grid: Grid,
    mode: str,
    initial: str,
    lambda_flat: float,
    warm_start: _warm.WarmStart | None = None,
) -> Iterate:
    """Iteration 0: the flat-measure solution, or one step from an analytic start, or from
    ``warm_start`` (another solve's converged log density, re-binned onto ``grid``)."""
    W = np.empty(st.t.shape)
    lam = 0.0
    cells = None
    if warm_start is not None and mode != "flat":
        logp, slope = _warm.on_grid(warm_start, grid.f_edges, grid.nphi)
        A = _log_pfactor(st.t, st.u, st.rf, st.phib, logp, slope, grid.df)
        if mode == "separable":
            cells = _warm.cells_for(warm_start, SEPARABLE_CELLS[0] * SEPARABLE_CELLS[1])
        if cells is not None:  # the separable closure's own weights of the warm start
            A = _from_cells(
                A, np.nan_to_num(cells, nan=0.0), np.isfinite(cells) * 1.0, _separable_cells(st)
            )
        mwx, mwy, ess = _weights(A + st.corr, st.t, st.u, st.rs, 0.0, 0.0, W)
    elif mode == "flat" or initial == "flat":
        lf = lambda_flat if mode == "flat" else 2.0 / st.t_ref
        mwx, mwy, ess = _weights(st.corr, st.t, st.u, st.rs, lf, lf, W)
        if mode == "flat":
            lam = lf
    else:
        logp, slope = _analytic_logp(initial, grid.nphi, grid.df, grid.nf)
        A = _log_pfactor(st.t, st.u, st.rf, st.phib, logp, slope, grid.df)
        mwx, mwy, ess = _weights(A + st.corr, st.t, st.u, st.rs, 0.0, 0.0, W)
    return _iterate(W, st, grid, lam, lam, mwx, mwy, ess)._replace(cells=cells)


def _start_name(mode: str, initial: str, warm_start) -> str:
    """How a solve starts, for its log."""
    if warm_start is not None and mode != "flat":
        return "warm, another solve's log density"
    return "flat measure" if mode == "flat" or initial == "flat" else initial


def _flat_weights(st: States) -> np.ndarray:
    """(F, L) weights of the flat-measure ensemble (lambda = 2/t_ref, per-fabric normalised)."""
    W = np.empty(st.t.shape)
    lf = 2.0 / st.t_ref
    _weights(st.corr, st.t, st.u, st.rs, lf, lf, W)
    return W


def _separable_cells(st: States) -> np.ndarray:
    """(F, L) index of the (t, s) cell of every state (the separable closure's bins)."""
    n_tc, n_sc = SEPARABLE_CELLS
    tcell_max = float(np.quantile(st.t, 0.999))
    s_state = st.u * st.rs[:, :1] + (1 - st.u) * st.rs[:, 1:2]
    return np.minimum((st.t / tcell_max * n_tc).astype(np.int64), n_tc - 1) * n_sc + np.minimum(
        ((s_state + 1) / 2 * n_sc).astype(np.int64), n_sc - 1
    )


def _load_factor(
    mode: str, st: States, grid: Grid, cur: Iterate, Wprev, Wflat, cells
) -> np.ndarray:
    r"""Log load factor (F, L) of every state under the mode's closure.

    With :math:`A = \tfrac12\sum_\gamma\ln P(f_\gamma,\theta_\gamma)` of a state:

    * ``full`` (eqs. 2-3): :math:`A` of the state itself;
    * ``separable`` -- the *arithmetic* reading of eq. (4): :math:`\rho_w` is the marginal over
      fabrics of the full :math:`\rho_g`, i.e. :math:`\ln\rho_w(t, s) = \ln E[e^A | t, s]`,
      the conditional mean taken over the states of the same ``(t, s)`` cell weighted by the
      previous iterate ``Wprev`` (a plain fixed point of the unweighted mean drifts);
    * ``separable_geometric`` -- the mean-field (variational) reading:
      :math:`\ln\rho_w(t, s) = E_\mathrm{flat}[A | t, s] + \mathrm{const}`, the mean of
      :math:`A` over the cell under the flat-measure ensemble ``Wflat`` (the start).

    In both separable modes the load factor sees the fabric only through :math:`\Theta_S`
    (which states exist in a cell); cells: :data:`SEPARABLE_CELLS`.
    """
    A = _log_pfactor(st.t, st.u, st.rf, st.phib, cur.logp, cur.slope, grid.df)
    ncell = SEPARABLE_CELLS[0] * SEPARABLE_CELLS[1]
    if mode == "separable":
        A = _conditional_logmean(A, Wprev, cells, ncell)
    elif mode == "separable_geometric":
        A = _conditional_mean(A, Wflat, cells, ncell)
    return A


def _separable_accelerated(
    acc: CellAnderson, st: States, grid: Grid, cur: Iterate, cells
) -> np.ndarray:
    r"""The ``separable`` load factor (F, L) of :func:`_load_factor` with its cell values
    :math:`\ln E_{W}[e^A | t, s]` (``cells`` (F, L), :data:`SEPARABLE_CELLS`; ``W`` =
    ``cur.W``, the weights the last cell values made) mixed by ``acc``
    (:class:`.acceleration.CellAnderson`); without history, the plain closure's values."""
    A = _log_pfactor(st.t, st.u, st.rf, st.phib, cur.logp, cur.slope, grid.df)
    vals, mass = _cell_logmean(A, cur.W, cells, SEPARABLE_CELLS[0] * SEPARABLE_CELLS[1])
    return _from_cells(A, acc.step(vals, mass), mass, cells)


def _update(
    base, st: States, grid: Grid, lam_x: float, lam_y: float, fade_edge: bool = False
) -> Iterate:
    """Weights from the log load factor ``base`` and the multipliers, then their observables."""
    W = np.empty(st.t.shape)
    mwx, mwy, ess = _weights(base, st.t, st.u, st.rs, lam_x, lam_y, W)
    return _iterate(W, st, grid, lam_x, lam_y, mwx, mwy, ess, fade_edge)


def _record(hist: dict, cur: Iterate, l1: float) -> None:
    for k, v in zip(
        HISTORY_NAMES,
        (
            l1,
            cur.sigma,
            cur.beta_mle,
            cur.beta_moments,
            cur.ratio,
            cur.lam_x,
            cur.lam_y,
            cur.ess,
            cur.obs.mean_force,
        ),
    ):
        hist[k].append(v)


def _masses(obs: Observables) -> np.ndarray:
    return obs.hfp / max(obs.hfp.sum(), 1e-300)


def _fits(st: States, cur: Iterate, fit_only=None) -> tuple[dict, dict, dict]:
    """Every estimator of :mod:`edwards.stats.fits` (or the ``(kind, estimator)`` pairs of
    ``fit_only``, :func:`.fitting.fit_estimates`) on the final states, weighted by ``cur.W``:
    sigma and beta {estimator: value (NaN unless fitted)} and the statuses."""
    s_state = st.u * st.rs[:, :1] + (1 - st.u) * st.rs[:, 1:2]
    return fit_estimates(s_state, st.t, cur.W, fit_only)


def _result(
    cur: Iterate,
    st: States,
    grid: Grid,
    *,
    converged,
    iterations,
    hist,
    params,
    ratio,
    n_loads,
    seed,
    loading,
    fabric_source,
    mode,
    keep_states,
    used=None,
    fit_only=None,
    mc=None,
) -> TransportResult:
    """The observables of the last iterate as densities, with their fits."""
    obs = cur.obs
    P_s = obs.hs / (2.0 / grid.ns)
    P_t = obs.ht / grid.dt
    sigma, beta, status = _fits(st, cur, fit_only)
    s_state = st.u * st.rs[:, :1] + (1 - st.u) * st.rs[:, 1:2]
    return TransportResult(
        loading=loading,
        mode=mode,
        ratio_target=float(ratio),
        ratio_achieved=float(cur.ratio),
        lambda_x=float(cur.lam_x),
        lambda_y=float(cur.lam_y),
        converged=bool(converged),
        iterations=int(iterations),
        n_fabrics=st.theta.shape[0],
        n_fabrics_dropped=st.dropped,
        n_loads=int(n_loads),
        seed=int(seed),
        fabric_source=fabric_source,
        mean_ess=float(cur.ess),
        f_edges=grid.f_edges,
        phi_edges=grid.phi_edges,
        fx_edges=grid.fx_edges,
        s_edges=grid.s_edges,
        t_edges=grid.t_edges,
        P_ftheta=obs.hfp / (4 * grid.dphi * grid.df),
        P_f=obs.hfp.sum(axis=1) / grid.df,
        P_fx=obs.hx / grid.dx,
        P_s=P_s,
        P_t=P_t,
        sigma=sigma,
        beta=beta,
        history={k: np.asarray(v, dtype=np.float64) for k, v in hist.items()},
        params=params,
        weights=cur.W if keep_states else None,
        t=st.t if keep_states else None,
        s=s_state if keep_states else None,
        fit_status=status,
        convergence=convergence(st, cur, used, grid),
        final_density=_warm.of_result(grid.f_edges, cur.logp, cur.slope, cur.cells),
        mc_error=None if mc is None else jackknife_errors(s_state, st.t, cur.W, mc[0], mc[1]),
    )


def _log_start(log, name: str, cur: Iterate) -> None:
    log(
        f"start ({name}): sigma={cur.sigma:.4f} beta_mle={cur.beta_mle:.4f} "
        f"beta_moments={cur.beta_moments:.4f} ratio={cur.ratio:.4f}"
    )


def _l1_stop(cur: Iterate, ratio: float, tolerance_l1: float) -> float:
    """The L1 change that stops the iteration: ``tolerance_l1``; for an anisotropic loading
    at least :data:`.loading.FLOOR_FRACTION` of the sampling error of P_ftheta."""
    if not is_anisotropic(ratio):
        return tolerance_l1
    return max(tolerance_l1, FLOOR_FRACTION * sampling_floor(cur.obs.hcic, cur.obs.hsq))


def _pack(logp, slope) -> np.ndarray:
    return np.concatenate([logp.ravel(), slope])


def _accelerated(acc: Anderson, prev: Iterate, cur: Iterate) -> Iterate:
    """``cur`` with its log density replaced by the Anderson iterate from ``prev`` (the point)
    and ``cur`` (its map value); tail slopes kept normalisable."""
    v = acc.step(_pack(prev.logp, prev.slope), _pack(cur.logp, cur.slope))
    n = cur.logp.size
    return cur._replace(logp=v[:n].reshape(cur.logp.shape), slope=np.minimum(v[n:], -0.1))


def _iterate_to_fixed_point(
    st: States,
    grid: Grid,
    mode: str,
    ratio: float,
    cur: Iterate,
    hist: dict,
    log,
    *,
    max_iterations: int,
    tolerance_l1: float,
    tolerance_params: float,
    alpha: float,
    acceleration: str,
):
    """The iteration from the start ``cur``: (converged, iterations, last iterate, the iterate
    whose log density weighted the last one's states). At an anisotropic ``ratio``
    (:func:`edwards.base.isotropy.is_anisotropic`) the multiplier is solved every step and the
    log density relaxed by ``alpha``, shrunk whenever a step did not reduce the L1 change
    (:mod:`.loading`); the L1 and parameter changes are divided by ``alpha`` (the map's own
    residual). ``acceleration`` ``anderson`` (isotropic only, :mod:`.acceleration`) mixes the
    log densities of ``full`` and the cell values of ``separable``
    (:func:`_separable_accelerated`); ``separable_geometric`` iterates plainly."""
    cells = _separable_cells(st) if mode.startswith("separable") else None
    Wflat = _flat_weights(st) if mode == "separable_geometric" else None
    aniso = is_anisotropic(ratio)
    acc = Anderson() if acceleration == "anderson" and mode == "full" and not aniso else None
    cacc = (
        CellAnderson(start=cur.cells)
        if acceleration == "anderson" and mode == "separable" and not aniso
        else None
    )
    converged, iterations, mu, prev, used = mode == "flat", 0, 0.0, cur, None
    reducing, l1_prev, raw_prev = 0, np.inf, np.inf
    for it in range(1, max_iterations + 1 if mode != "flat" else 1):
        iterations = it
        if cacc is not None:
            base = _separable_accelerated(cacc, st, grid, prev, cells) + st.corr
        else:
            base = _load_factor(mode, st, grid, prev, prev.W, Wflat, cells) + st.corr
        if aniso:
            mu = multiplier(base, st.t, st.u, st.rs, ratio, mu)
        lam = (mu, -ratio * mu) if aniso else (prev.lam_x, prev.lam_y)
        cur = _update(base, st, grid, *lam, fade_edge=aniso)
        cur = cur._replace(
            **dict(zip(("logp", "slope"), relax(prev.logp, prev.slope, cur.logp, cur.slope, alpha)))
        )
        if acc is not None:
            cur = _accelerated(acc, prev, cur)
        if cacc is not None:
            cur = cur._replace(cells=cacc.values())
        raw = float(np.abs(_masses(cur.obs) - _masses(prev.obs)).sum())
        l1, dpar = raw / alpha, _rel_change(cur, prev) / alpha
        _record(hist, cur, l1)
        _log_step(log, it, l1, dpar, cur)
        used, prev = prev, cur
        if aniso and it > 1 and raw >= raw_prev and alpha > RELAXATION_MIN:
            alpha = next_relaxation(alpha)
            log(f"iteration {it}: the change did not shrink; relaxation now {alpha:.3g}")
        raw_prev = raw
        reducing += it > 1 and l1 < l1_prev
        l1_prev = l1
        if (
            l1 < _l1_stop(cur, ratio, tolerance_l1)
            and dpar < tolerance_params
            and reducing >= MIN_REDUCING_ITERATIONS
        ):
            converged = True
            if l1 >= tolerance_l1:
                log(
                    f"converged at the sampling floor: L1 change {l1:.3e} < {FLOOR_FRACTION:g} "
                    f"x the sampling error {sampling_floor(cur.obs.hcic, cur.obs.hsq):.3e}"
                )
            break
    return converged, iterations, cur, used


def convergence(st: States, cur: Iterate, used: Iterate | None, grid: Grid) -> dict:
    r"""The convergence measures of a solve (theory.md, the scaling identity):

    * ``J`` = :math:`\langle \tfrac14\sum_\gamma f_\gamma\,\partial_f\ln P(f_\gamma)\rangle`
      with the exact derivative of the P that weighted the final states (``used``), -1 at a
      fixed point whose P is the states' own contact-end distribution (NaN without a P: the
      flat measure);
    * ``identity_gap`` = :math:`\lambda_x\langle w_x\rangle + \lambda_y\langle w_y\rangle`,
      0 at the strict fixed point (exactly 0 at an isotropic loading, where lambda = 0);
    * ``scaling_residual`` = :math:`2J - \lambda\cdot\langle w\rangle + 2`: the per-fabric
      scaling identity, 0 for any P up to the Monte Carlo error of the load samples.

    ``mean_force`` is <f> in the units of that P (1 at the fixed point)."""
    s_state = st.u * st.rs[:, :1] + (1 - st.u) * st.rs[:, 1:2]
    wx = float(np.sum(cur.W * st.t * (1 + s_state) / 2))
    wy = float(np.sum(cur.W * st.t * (1 - s_state) / 2))
    gap = cur.lam_x * wx + cur.lam_y * wy
    J = (
        float(_score_moment(cur.W, st.t, st.u, st.rf, st.phib, used.logp, used.slope, grid.df))
        if used is not None
        else float("nan")
    )
    return {
        "J": J,
        "identity_gap": float(gap),
        "scaling_residual": 2 * J - gap + 2,
        "mean_force": float(cur.obs.mean_force),
    }


def _log_step(log, it, l1, dpar, cur: Iterate) -> None:
    log(
        f"iteration {it}: L1={l1:.3e} dpar={dpar:.2e} sigma={cur.sigma:.4f} "
        f"beta_mle={cur.beta_mle:.4f} beta_moments={cur.beta_moments:.4f} "
        f"ratio={cur.ratio:.4f} lambda=({cur.lam_x:.4g}, {cur.lam_y:.4g}) ess={cur.ess:.1f}"
    )


def _log_end(log, mode, converged, iterations, hist) -> None:
    if not converged:
        log(f"NOT CONVERGED after {iterations} iterations (L1={hist['l1'][-1]:.3e})")
    mf = hist["mean_force"][-1]
    if mode != "flat" and abs(mf - 1.0) > 0.02:
        log(
            f"WARNING: scaling identity off by {mf - 1.0:+.3f} (mean force {mf:.4f}, 1 at a "
            f"true fixed point): the load samples truncate the ensemble (typical of strongly "
            f"anisotropic loadings); results depend on n_loads and t_scale_factor"
        )


def solve(
    theta,
    ratio: float = 1.0,
    *,
    mode: str = "full",
    n_loads: int = 64,
    seed: int = 0,
    max_iterations: int = 200,
    tolerance_l1: float = TOLERANCE_L1,
    tolerance_params: float = TOLERANCE_PARAMS,
    initial: str = "flat",
    lambda_flat: float = 1.0,
    t_scale_factor: float = 1.25,
    loading: str = "",
    fabric_source: str = "",
    grids: dict | None = None,
    keep_states: bool = False,
    relaxation: float = RELAXATION,
    samples: States | None = None,
    acceleration: str = "anderson",
    warm_start: _warm.WarmStart | None = None,
    fit_only=None,
    mc_quantities=None,
    mc_groups: int = 8,
    log=None,
) -> TransportResult:
    r"""Solve the transport equation: eqs. 2-3 (``mode='full'``) or eq. 4 (``separable``,
    ``separable_geometric``; the two readings of its closure, :func:`_load_factor`).

    Parameters
    ----------
    theta : (F, 4) fabric, radians (fabrics without a stable state are dropped and counted).
    ratio : target :math:`\langle w_x\rangle/\langle w_y\rangle`; 1 solves at
        :math:`\lambda = 0`, otherwise :math:`\lambda = \mu(1, -R)` with :math:`\mu` solved.
    mode : one of :data:`MODES`, or ``flat`` (flat measure :math:`e^{-\lambda_f t}`,
        ``lambda_flat`` in units of 1/t; no iteration).
    n_loads : load samples per fabric ``L``; ``seed``: seeds the samples
        (``stream_rng(seed, "loads")``).
    max_iterations, tolerance_l1, tolerance_params : convergence (package docstring).
    initial : start: ``flat`` (flat measure), ``exponential`` or ``gamma2`` (mean 1).
    t_scale_factor : proposal mean of ``t`` relative to the estimate
        :math:`2\langle|\cos\theta|+|\sin\theta|\rangle` of <t> at mean force 1.
    relaxation : relaxation factor of the anisotropic iteration (:mod:`.loading`; unused,
        and not recorded, at ratio 1).
    grids : overrides of ``GRID_DEFAULTS``. ``keep_states``: keep the final (F, L) weights,
        ``t`` and ``s`` in the result. ``log``: callable(str) for progress lines.
    samples : the sample set of :func:`make_samples` drawn with the same fabric and settings
        (reused, not redrawn; the same numbers as a fresh draw), or None.
    acceleration : one of :data:`ACCELERATIONS` (``anderson`` acts on ``full`` and
        ``separable`` at an isotropic loading; ``separable_geometric`` and anisotropic
        loadings iterate plainly).
    warm_start : start from this log density (:class:`.warm.WarmStart`, e.g. another solve's
        ``final_density``; re-binned onto this solve's force grid) instead of ``initial``. The
        fixed point is the same; it is not recorded in ``params``.
    fit_only : fit only these ``(kind, estimator)`` pairs of the final states (e.g. the
        refinement check's quantities; the others NaN, status ``not fitted (not
        requested)``), or every estimator (None). Not recorded in ``params``.
    mc_quantities, mc_groups : ``(kind, estimator)`` pairs whose Monte Carlo error is
        estimated by a jackknife over load groups (:func:`.fitting.jackknife_errors`;
        ``mc_error``), or None.
    """
    if acceleration not in ACCELERATIONS:
        raise ValueError(f"acceleration = {acceleration!r}: choose from {ACCELERATIONS}")
    _check_params(
        mode,
        ratio,
        n_loads,
        max_iterations,
        tolerance_l1,
        tolerance_params,
        initial,
        lambda_flat,
        t_scale_factor,
    )
    # what is solved is the mode's closure (edwards.transport.modes), not its name: a mode
    # registered on an existing closure is solved as that closure
    closure = _modes.get(mode).closure
    theta = check_fabric(theta)
    g = _grid_settings(grids)
    log = log or (lambda msg: None)
    params = dict(
        mode=mode,
        ratio=float(ratio),
        n_loads=int(n_loads),
        seed=int(seed),
        max_iterations=int(max_iterations),
        tolerance_l1=float(tolerance_l1),
        tolerance_params=float(tolerance_params),
        initial=initial,
        lambda_flat=float(lambda_flat),
        t_scale_factor=float(t_scale_factor),
        n_fabrics_input=int(theta.shape[0]),
        grids=g,
        acceleration=acceleration,
    )
    if is_anisotropic(ratio):
        check_relaxation(relaxation)
        params["relaxation"] = float(relaxation)
    grid = _make_grid(g)
    st = _states_for(theta, n_loads, seed, t_scale_factor, grid, samples, log)
    cur = _start(st, grid, closure, initial, lambda_flat, warm_start)
    hist = {k: [] for k in HISTORY_NAMES}
    _record(hist, cur, np.nan)
    _log_start(log, _start_name(closure, initial, warm_start), cur)
    if closure != "flat" and is_anisotropic(ratio):
        check_attainable(st.t, st.u, st.rs, ratio)
    converged, iterations, cur, used = _iterate_to_fixed_point(
        st,
        grid,
        closure,
        float(ratio),
        cur,
        hist,
        log,
        max_iterations=int(max_iterations),
        tolerance_l1=tolerance_l1,
        tolerance_params=tolerance_params,
        alpha=float(relaxation) if is_anisotropic(ratio) else 1.0,
        acceleration=acceleration,
    )
    _log_end(log, closure, converged, iterations, hist)
    return _result(
        cur,
        st,
        grid,
        converged=converged,
        iterations=iterations,
        hist=hist,
        params=params,
        ratio=ratio,
        n_loads=n_loads,
        seed=seed,
        loading=loading,
        fabric_source=fabric_source,
        mode=mode,
        keep_states=keep_states,
        used=used,
        fit_only=fit_only,
        mc=None if mc_quantities is None else (tuple(mc_quantities), int(mc_groups)),
    )
