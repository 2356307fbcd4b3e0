"""Load samples and the numba kernels of the iteration (hot paths over fabrics x loads)."""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import stats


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

#: ln 3 = ln(c_1/c_0) of the first two bin centres (:func:`.density.log_singular_start`).
_LN3 = 1.0986122886681098
#: Smallest f/df read below the first centre (an exact zero force stays finite in ln P).
_F_FLOOR = 1e-12


@njit(cache=True, nogil=True, inline="always")
def _log_start_b(p, logp):
    """b of the log-singular start of column ``p`` (:func:`.density.log_singular_start`):
    (P(c_0) - P(c_1)) / ln 3, P in units of 1/<f>; <= 0 where the first centres do not fall."""
    return (np.exp(logp[p, 0]) - np.exp(logp[p, 1])) / _LN3


@njit(cache=True, nogil=True, inline="always")
def _interp_logp(f, p, logp, slope, df):
    """ln P(f) in column ``p`` of ``logp`` (n_phi, n_f), tabulated at the bin centres
    ``c_j = (j + 1/2) df``: linear between centres from ``c_1`` on and ``slope[p]`` beyond the
    last centre (:func:`.density.smooth_log_density`). Below ``c_1``, where the first two
    centres fall (b > 0, :func:`_log_start_b`), P is the log-singular start
    ``P(c_1) + b ln(c_1/f)`` through both (:func:`.density.log_singular_start`); otherwise
    linear to ``c_0`` and flat below it (a finite P_f(0))."""
    nf = logp.shape[1]
    x = f / df - 0.5
    if x < 1.0:
        b = _log_start_b(p, logp)
        if b > 0.0:
            fe = max(f, _F_FLOOR * df)
            return np.log(np.exp(logp[p, 1]) + b * np.log(1.5 * df / fe))
        if x <= 0.0:
            return logp[p, 0]
    if x >= nf - 1:
        return logp[p, nf - 1] + slope[p] * (f - (nf - 0.5) * df)
    # unsigned indices (x > 0 here): numba then drops its negative-index arithmetic
    j = np.uint64(x)
    r = x - j
    pu = np.uint64(p)
    return (1.0 - r) * logp[pu, j] + r * logp[pu, j + np.uint64(1)]


@njit(cache=True, nogil=True)
def _dlogp(f, p, logp, slope, df):
    """The exact derivative d ln P / df of :func:`_interp_logp` at f (units 1/<f>): on the
    log-singular start ``-b / (f P(f))`` (so f d ln P/df -> 0 as f -> 0), elsewhere piecewise
    constant, the slope of the segment that holds f (0 below the first centre of a flat
    start)."""
    nf = logp.shape[1]
    x = f / df - 0.5
    if x < 1.0:
        b = _log_start_b(p, logp)
        if b > 0.0:
            fe = max(f, _F_FLOOR * df)
            return -b / (fe * (np.exp(logp[p, 1]) + b * np.log(1.5 * df / fe)))
        if x <= 0.0:
            return 0.0
    if x >= nf - 1:
        return slope[p]
    j = int(x)
    return (logp[p, j + 1] - logp[p, j]) / df


@njit(cache=True, nogil=True)
def _score_moment(W, t, u, rf, phib, logp, slope, df):
    r"""J = <(1/4) sum_gamma f_gamma d ln P(f_gamma, phi_gamma)/df> under the weights W (F, L)
    (fabric totals 1/F, so sum W = 1), f in the units of ``logp`` (the P that weighted the
    states). At a fixed point whose P is the contact-end distribution J = -1 (theory.md)."""
    F, L = t.shape
    acc = 0.0
    for i in range(F):
        for k in range(L):
            a = t[i, k] * u[i, k]
            b = t[i, k] - a
            sg = 0.0
            for g in range(4):
                f = a * rf[i, 0, g] + b * rf[i, 1, g]
                sg += f * _dlogp(f, phib[i, g], logp, slope, df)
            acc += W[i, k] * 0.25 * sg
    return acc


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


@njit(cache=True, inline="always")
def _x_shares(rs, i):
    """The x shares (1 + r)/2 of fabric i's two load rays (columns of rs (F, 2))."""
    return 0.5 * (1.0 + rs[i, 0]), 0.5 * (1.0 + rs[i, 1])


@njit(cache=True, inline="always")
def _load_x(t, u, i, k, wx1, wx2):
    """w_x of load sample k of fabric i: t split between the two rays by u (eq. 1)."""
    return t[i, k] * (u[i, k] * wx1 + (1.0 - u[i, k]) * wx2)


@njit(cache=True, nogil=True)
def _weights(base, t, u, rs, lam_x, lam_y, W):
    """Per-fabric softmax of base - lam.w into W (F, L), fabric totals 1/F; returns <w_x>, <w_y>,
    mean per-fabric effective sample size."""
    F, L = t.shape
    mwx = 0.0
    mwy = 0.0
    ess = 0.0
    for i in range(F):
        wx1, wx2 = _x_shares(rs, i)
        mx = -np.inf
        for k in range(L):
            wx = _load_x(t, u, i, k, wx1, wx2)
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
            wx = _load_x(t, u, i, k, wx1, wx2)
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
        wx1, wx2 = _x_shares(rs, i)
        mx = -np.inf
        for k in range(L):
            wx = _load_x(t, u, i, k, wx1, wx2)
            g = wx - ratio * (t[i, k] - wx)
            v = base[i, k] - mu * g
            if v > mx:
                mx = v
        tot = 0.0
        num = 0.0
        for k in range(L):
            wx = _load_x(t, u, i, k, wx1, wx2)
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
        wx1, wx2 = _x_shares(rs, i)
        gmax = -np.inf
        gmin = np.inf
        for k in range(L):
            wx = _load_x(t, u, i, k, wx1, wx2)
            g = wx - ratio * (t[i, k] - wx)
            gmax = max(gmax, g)
            gmin = min(gmin, g)
        hi += gmax
        lo += gmin
    return hi / F, lo / F


@njit(cache=True, nogil=True)
def _cic_split(x, nf, fade_edge):
    """Cloud-in-cell shares of a contact at ``x`` = f/df - 1/2 (in bin-centre units) between
    the bin centres of an ``nf``-bin force table: ``(j_lo, j_hi, w_lo, w_hi)``, bins as
    unsigned integers and shares (dimensionless, summing to at most 1).

    Below the first centre the whole weight goes to bin 0; beyond the last centre it is left
    out (shares 0), or with ``fade_edge`` faded out linearly over the last half bin and the half
    bin beyond (share ``nf - x`` in bin ``nf - 1``). Scalars in and out, no array arguments: an
    array-writing helper inlined into the hot loops of :func:`_accumulate` costs numba about
    ten times its own body (``perf/bench_accumulate.md``); a caller adds ``w_lo`` and ``w_hi``
    (the latter possibly 0) to both bins."""
    if x <= 0.0:
        return np.uint64(0), np.uint64(0), 1.0, 0.0
    if x < nf - 1:
        jc = np.uint64(x)
        r = x - jc
        return jc, jc + np.uint64(1), 1.0 - r, r
    if fade_edge and x < nf:
        jn = np.uint64(nf - 1)
        return jn, jn, nf - x, 0.0
    return np.uint64(0), np.uint64(0), 0.0, 0.0


@njit(cache=True, nogil=True)
def _accumulate(W, t, u, rf, rs, phib, cabs, df, nf, nphi, dx, nx, ns, dt, nt, fade_edge):
    """Weighted histograms and moments of one iteration.

    Returns ``hfp`` (n_f, n_phi) bin masses of f/<f>, ``hcic`` the same deposited
    cloud-in-cell between bin centres (used inside the iteration), ``hsq`` its sums of squared
    weights (a contact beyond the last bin centre is left out of ``hcic``: at once, or with
    ``fade_edge`` linearly over the last half bin and the half bin beyond, so that ``hcic`` is
    continuous in the weights and in <f>; a jump there holds anisotropic iterations on a
    cycle), ``hx`` (n_x,), ``hs`` (n_s,), ``ht`` (n_t,) bin masses,
    ``mom`` = (<s^2>, <t/<t>>, <(t/<t>)^2>, <log(t/<t>)>, <s>, mass beyond f_max), <f>, <t>.
    """
    F, L = t.shape
    mf = 0.0
    mt = 0.0
    for i in range(F):
        for k in range(L):
            mf += (
                W[i, k]
                * 0.25
                * (rf[i, 0, 0] + rf[i, 0, 1] + rf[i, 0, 2] + rf[i, 0, 3])
                * t[i, k]
                * u[i, k]
            )
            mf += (
                W[i, k]
                * 0.25
                * (rf[i, 1, 0] + rf[i, 1, 1] + rf[i, 1, 2] + rf[i, 1, 3])
                * t[i, k]
                * (1.0 - u[i, k])
            )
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
                # bins as unsigned integers (all indices here are >= 0): numba then drops its
                # negative-index arithmetic from this scatter loop
                p = np.uint64(phib[i, g])
                j = np.uint64(f / df)
                if j < nf:
                    hfp[j, p] += wq
                else:
                    mom[5] += wq
                # cloud-in-cell deposit between bin centres: continuous in <f>
                jl, jh, rl, rh = _cic_split(f / df - 0.5, nf, fade_edge)
                hcic[jl, p] += rl * wq
                hcic[jh, p] += rh * wq
                hsq[jl, p] += (rl * wq) ** 2
                hsq[jh, p] += (rh * wq) ** 2
                jx = np.uint64(f * cabs[i, g] / dx)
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
            jt = np.uint64(tn / dt)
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
    """log of the Wprev-weighted mean of exp(A) within each (t, s) cell, mapped back: (F, L)
    (:func:`_cell_logmean`, then :func:`_from_cells`; states of a cell without weight keep
    their own A)."""
    vals, mass = _cell_logmean(A, Wprev, cell, ncell)
    return _from_cells(A, vals, mass, cell)


@njit(cache=True, nogil=True)
def _cell_logmean(A, Wprev, cell, ncell):
    """Per (t, s) cell: the log of the Wprev-weighted mean of exp(A) (``vals`` (ncell,)) and
    the cell's Wprev mass (``mass`` (ncell,)); a cell without weight (or whose mean
    underflows) has mass 0 and value 0. :func:`_conditional_logmean` is this followed by
    :func:`_from_cells`; the separable closure's accelerated iteration mixes ``vals`` between
    the two (:mod:`.acceleration`)."""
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
    vals = np.zeros(ncell)
    mass = np.zeros(ncell)
    for c in range(ncell):
        if den[c] > 0.0 and num[c] > 0.0:
            vals[c] = mx[c] + np.log(num[c] / den[c])
            mass[c] = den[c]
    return vals, mass


@njit(cache=True, nogil=True)
def _from_cells(A, vals, mass, cell):
    """(F, L): every state's cell value ``vals[cell]``; states of a cell without mass keep
    their own A (as :func:`_conditional_logmean`)."""
    F, L = A.shape
    out = np.empty((F, L))
    for i in range(F):
        for k in range(L):
            c = cell[i, k]
            out[i, k] = vals[c] if mass[c] > 0.0 else A[i, k]
    return out


@njit(cache=True, nogil=True)
def _conditional_mean(A, Wref, cell, ncell):
    """The ``Wref``-weighted mean of A within each (t, s) cell, mapped back: (F, L) (states of
    a cell without weight keep their own A)."""
    F, L = A.shape
    num = np.zeros(ncell)
    den = np.zeros(ncell)
    for i in range(F):
        for k in range(L):
            c = cell[i, k]
            num[c] += Wref[i, k] * A[i, k]
            den[c] += Wref[i, k]
    out = np.empty((F, L))
    for i in range(F):
        for k in range(L):
            c = cell[i, k]
            out[i, k] = num[c] / den[c] if den[c] > 0.0 else A[i, k]
    return out
