r"""Pressure-controlled L-BFGS on the enthalpy: the slow phase of the packing protocol.

Degrees of freedom: the centres x (N, 2) and the scale coordinate q of the common radius scale
:math:`s = e^{q/q_u}` (radii s r0, walls at +-h fixed), exactly those of :mod:`.fire`. The
function minimised is the enthalpy in final units (lengths divided by s, radii r0):

.. math:: \Phi(x, q) = \frac{U(x;\, s r_0, h) + p\,4h^2}{s^2},\qquad
          \frac{\partial\Phi}{\partial x} = -\frac{F}{s^2},\qquad
          \frac{\partial\Phi}{\partial q} = \frac{2A(P - p)}{s^2 q_u},

with :math:`U = \frac{k}{2}\sum\delta^2` (pairs and walls), F the net forces, P the virial
pressure and A = 4h²; its stationary points are force balance at P = p. The term
:math:`pA/s^2` is ~1/p times larger than U, so it is carried as the offset
:math:`p A_0 \operatorname{expm1}(-2(q - q_0)/q_u)` from the scale :math:`q_0` at the start of a
run (A_0 = A e^{-2q_0/q_u}); otherwise its rounding swamps the decrease that the line search
tests near balance.

Method: limited-memory BFGS (Nocedal & Wright, *Numerical Optimization*, 2006, alg. 7.4) in
the compact representation of Byrd, Nocedal & Schnabel (Math. Prog. 63, 129, 1994, eq. 2.17),
so that an iteration is one force evaluation and two passes over the history: pass A forms the
gradient from the forces and, in the same loop, its dot products with every stored s and y;
pass B forms the new direction from those (an m x m triangular solve in between) and moves to
the next trial point. The history is one (2N + 1, 2m) array, a row per degree of freedom, so
both passes read it contiguously. Line search: the unit step (capped to ``max_step`` per
coordinate) is accepted when the Armijo condition holds; otherwise a safeguarded quadratic
backtrack. A pair with s.y <= 0 (a contact change can make the enthalpy locally concave)
restarts the history. The Verlet list of :mod:`.neighbours` is reused and rebuilt in place as
FIRE does (:func:`edwards.dem.fire._rebuild`), when twice the largest displacement since the
build plus the growth of the largest diameter uses up the skin.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from . import fire as _fire_module
from . import forces as _forces_module
from . import neighbours as _neighbours_module
from .cell import Cell
from .fire import (
    CONVERGED,
    NAN,
    RUNNING,
    _Q,
    _SREF,
    FireState,
    _rebuild,
    _stamp_with_dependencies,
    scale_unit,
)
from .forces import _pair_force, _wall_gap, _wall_push
from .neighbours import NeighbourList

#: History length (pairs s, y) and Armijo constant of the packing protocol (perf/bench_lbfgs.md).
LBFGS_HISTORY = 5
LBFGS_ARMIJO = 1e-4
#: Store the history in float32 (half the memory traffic of the two history passes; the
#: steps taken are the stored directions, so s is exact and only y is rounded).
LBFGS_FLOAT32 = True
#: Largest move of one coordinate in one iteration, as a fraction of the Verlet skin.
LBFGS_MAX_STEP = 0.25
#: Backtracks of one line search before the history is dropped and steepest descent taken.
LBFGS_MAX_BACKTRACKS = 20
#: Relative rounding noise of the enthalpy (of U / s^2) below which a step is judged by its
#: slope instead (approximate Wolfe conditions, Hager & Zhang, SIAM J. Optim. 16, 170, 2005):
#: the decrease of phi in one step is ~|F|^2/k, the rounding noise of U ~ sqrt(M) eps <f> L,
#: so near max|F|/<f> ~ 1e-5 the Armijo test compares rounding errors (measured: noise
#: ~5e-13 of U at N = 4,000, p = 1e-4). Accepted then if d.g(alpha) <= LBFGS_WOLFE_UP |d.g(0)|.
LBFGS_NOISE = 1e-10
LBFGS_WOLFE_UP = 0.8

# positions in the kernel's counters array
_EVALS, _ITERS, _RESETS, _BACKTRACKS = range(4)


class LbfgsParams(NamedTuple):
    """Fixed settings of an L-BFGS run: spring constant k, target pressure P/k, convergence
    tolerances (max|F|/<f> and |P/p - 1|, as FIRE's), the Verlet skin (length), history length
    m, Armijo constant, largest coordinate move per iteration (length) and the barostat unit
    factor q_factor (q_u = q_factor sqrt(N) <d>, as FIRE's)."""

    k: float
    p_target: float
    force_tol: float
    pressure_tol: float
    skin: float
    history: int = LBFGS_HISTORY
    armijo: float = LBFGS_ARMIJO
    max_step: float = 0.075
    q_factor: float = 1.0
    float32: bool = LBFGS_FLOAT32


class LbfgsOutcome(NamedTuple):
    """What one L-BFGS run ended with: status code (those of :mod:`.fire`), force evaluations,
    iterations, history restarts, backtracks, P, max|F|/<f> and the new FIRE-compatible state
    (q and the list's reference scale updated; velocities are not used)."""

    status: int
    evaluations: int
    iterations: int
    resets: int
    backtracks: int
    pressure: float
    force_ratio: float
    state: FireState


def run_lbfgs(
    x: np.ndarray,
    r0: np.ndarray,
    half_box: float,
    nl: NeighbourList,
    state: FireState,
    params: LbfgsParams,
    max_evals: int,
) -> LbfgsOutcome:
    """Minimise the enthalpy (module docstring) from (x, state.q) for at most ``max_evals``
    force evaluations; x (N, 2) is updated in place, r0 (N,) are the radii at scale 1, walls at
    +-half_box, nl the Verlet list (rebuilt in place). Stops at the criterion (max|F|/<f> <=
    force_tol and |P/p - 1| <= pressure_tol), at the budget, or with NAN, ESCAPED or OVERFLOW
    (the list needs a larger capacity; x and q are then those of the last accepted point, to
    within rounding).
    The history starts empty at every call."""
    n = x.shape[0]
    m = int(params.history)
    hist = np.zeros((2 * m, 2 * n + 1), np.float32 if params.float32 else np.float64)
    vecs = np.zeros((4, 2 * n + 1))
    f = np.zeros_like(x)
    st = state.to_array()
    counters = np.zeros(4, np.int64)
    status, P, ratio = _lbfgs(x, f, r0, half_box, st, params, nl, hist, vecs, counters, max_evals)
    return LbfgsOutcome(
        int(status),
        int(counters[_EVALS]),
        int(counters[_ITERS]),
        int(counters[_RESETS]),
        int(counters[_BACKTRACKS]),
        float(P),
        float(ratio),
        FireState.from_array(st),
    )


def enthalpy(
    x: np.ndarray,
    q: float,
    r0: np.ndarray,
    half_box: float,
    pressure: float,
    q_unit: float,
    q_ref: float = 0.0,
    k: float = 1.0,
):
    r"""The enthalpy :math:`\Phi` of the module docstring and its gradient, as the kernel
    computes them (the offset form: :math:`U/s^2 + p A_0\,\mathrm{expm1}(-2(q - q_{ref})/q_u)`,
    which differs from :math:`\Phi` by the constant :math:`p A_0`).

    x : (N, 2) centres at scale s = exp(q / q_unit); r0 : (N,) radii at scale 1; walls at
    +-half_box; pressure : p (units of k). Returns (phi, gradient (2N + 1,): d phi / dx
    flattened, then d phi / dq).
    """
    s = math.exp(q / q_unit)
    area = 4.0 * half_box**2
    nl = NeighbourList.build(x, s * r0, Cell.square(half_box), 0.0)
    f = np.zeros_like(x)
    vir, _, _, f2 = _energy_forces(x, r0, s, half_box, k, nl, f)
    pa0 = pressure * area * math.exp(-2.0 * q_ref / q_unit)
    phi = 0.5 * f2 / k / s**2 + pa0 * math.expm1(-2.0 * (q - q_ref) / q_unit)
    grad = np.concatenate([-f.reshape(-1) / s**2, [(vir - 2.0 * pressure * area) / s**2 / q_unit]])
    return phi, grad


@nb.njit(cache=True, error_model="numpy")
def _energy_forces(x, r0, s, h, k, nl, f):
    """Add contact and wall forces to f (N, 2) (radii s r0, walls at +-h; pairs and wall
    candidates of the NeighbourList ``nl``).

    Returns (virial sum 2AP, sum of contact forces, number of contacts, sum of f^2 = 2kU)."""
    n = x.shape[0]
    vir = 0.0
    fsum = 0.0
    f2 = 0.0
    nc = 0
    pi = nl.i
    pj = nl.j
    wall = nl.wall
    for p in range(nl.m[0]):
        fm, d, gx, gy, dx, dy = _pair_force(x, r0, s, k, pi[p], pj[p], f)
        vir += fm * d
        fsum += fm
        f2 += fm * fm
        nc += fm > 0.0
    for w in range(wall[n]):
        i = wall[w]
        ri = s * r0[i]
        for side in range(4):
            gap = _wall_gap(x, i, h, h, side)
            if gap < ri:
                fm = _wall_push(f, i, side, k * (ri - gap))
                vir += fm * gap
                fsum += fm
                f2 += fm * fm
                nc += 1
    return vir, fsum, nc, f2


#: numba fast-math flags of the history passes: reassociation lets LLVM vectorise the dot
#: products (the sums are then taken in another, still fixed, order); no flag that assumes
#: finite values, so a NaN still stops the run.
_FAST = {"reassoc", "contract"}


@nb.njit(cache=True, fastmath=_FAST)
def _dot(a, b):
    """a . b of two (D,) vectors."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@nb.njit(cache=True, fastmath=_FAST)
def _pass_a(f, g, gold, hist, inv_s2, gq, dots):
    """Gradient g = (-F / s^2, gq) (2N + 1,) from the forces f (N, 2), which are zeroed; then
    dots[j] = hist[j] . g for the 2m history vectors. Returns (|g|^2, (g - gold) . g,
    |g - gold|^2, max_i |F_i|^2)."""
    n = f.shape[0]
    nd = g.shape[0]
    fmax2 = 0.0
    gg = 0.0
    gyg = 0.0
    yy = 0.0
    for i in range(n):
        fx = f[i, 0]
        fy = f[i, 1]
        fmax2 = max(fmax2, fx * fx + fy * fy)
        f[i, 0] = 0.0
        f[i, 1] = 0.0
        gx = -fx * inv_s2
        gy = -fy * inv_s2
        g[2 * i] = gx
        g[2 * i + 1] = gy
        ex = gx - gold[2 * i]
        ey = gy - gold[2 * i + 1]
        gg += gx * gx + gy * gy
        gyg += ex * gx + ey * gy
        yy += ex * ex + ey * ey
    g[2 * n] = gq
    ex = gq - gold[2 * n]
    gg += gq * gq
    gyg += ex * gq
    yy += ex * ex
    # the 2m dots, one pair (s_j, y_j) per sweep: g is read m times, not 2m
    m = hist.shape[0] // 2
    for j in range(m):
        sj = hist[j]
        yj = hist[m + j]
        acc_s = 0.0
        acc_y = 0.0
        for a in range(nd):
            ga = g[a]
            acc_s += sj[a] * ga
            acc_y += yj[a] * ga
        dots[j] = acc_s
        dots[m + j] = acc_y
    return gg, gyg, yy, fmax2


@nb.njit(cache=True, fastmath=_FAST)
def _pass_b(x, q_arr, g, gold, dvec, hist, ys, ds, cs, cy, gamma, write_y, x_ref):
    """y = g - gold into history vector m + ys (if write_y); the direction
    d = -gamma g - sum_j cs[j] s_j - sum_j cy[j] y_j into history vector ds (rounded to the
    history's precision) and dvec (the same numbers); the unit step x += d, q += d_q.
    Returns (d . g, max |d| over coordinates, max over grains of |x - x_ref|^2 after the
    step)."""
    n = x.shape[0]
    nd = g.shape[0]
    m = hist.shape[0] // 2
    if write_y:
        y = hist[m + ys]
        for a in range(nd):
            ga = g[a]
            y[a] = ga - gold[a]
            dvec[a] = -gamma * ga
    else:
        for a in range(nd):
            dvec[a] = -gamma * g[a]
    # one sweep per pair (s_j, y_j): d is read and written m times, not 2m
    for j in range(m):
        c1 = cs[j]
        c2 = cy[j]
        if c1 != 0.0 or c2 != 0.0:
            sj = hist[j]
            yj = hist[m + j]
            for a in range(nd):
                dvec[a] -= c1 * sj[a] + c2 * yj[a]
    # store d in the history and take the step with the stored value (s exact)
    col = hist[ds]
    dg = 0.0
    dmax = 0.0
    maxd2 = 0.0
    for i in range(n):
        a = 2 * i
        col[a] = dvec[a]
        col[a + 1] = dvec[a + 1]
        dx = np.float64(col[a])
        dy = np.float64(col[a + 1])
        dvec[a] = dx
        dvec[a + 1] = dy
        dg += dx * g[a] + dy * g[a + 1]
        dmax = max(dmax, max(abs(dx), abs(dy)))
        x[i, 0] += dx
        x[i, 1] += dy
        ex = x[i, 0] - x_ref[i, 0]
        ey = x[i, 1] - x_ref[i, 1]
        maxd2 = max(maxd2, ex * ex + ey * ey)
    a = 2 * n
    col[a] = dvec[a]
    dq = np.float64(col[a])
    dvec[a] = dq
    dg += dq * g[a]
    dmax = max(dmax, abs(dq))
    q_arr[0] += dvec[2 * n]
    return dg, dmax, maxd2


@nb.njit(cache=True)
def _shift(x, q_arr, dvec, t, x_ref):
    """x += t d, q += t d_q (a change of step length along d); returns max |x - x_ref|^2."""
    n = x.shape[0]
    maxd2 = 0.0
    for i in range(n):
        x[i, 0] += t * dvec[2 * i]
        x[i, 1] += t * dvec[2 * i + 1]
        ex = x[i, 0] - x_ref[i, 0]
        ey = x[i, 1] - x_ref[i, 1]
        maxd2 = max(maxd2, ex * ex + ey * ey)
    q_arr[0] += t * dvec[2 * n]
    return maxd2


@nb.njit(cache=True)
def compact_coefficients(order, cnt, sig, eta, SY, YY, gamma, cs, cy):
    r"""Coefficients of the L-BFGS direction :math:`d = -H g = -\gamma g - S v + \gamma Y u`
    in the compact form (Byrd, Nocedal & Schnabel 1994, eq. 2.17) with
    :math:`u = R^{-1} S^T g`, :math:`v = R^{-T}[(D + \gamma Y^TY) u - \gamma Y^T g]`.

    order (m,) : history slots oldest first, the first ``cnt`` valid; sig, eta (m,) :
    s_j . g and y_j . g by slot; SY, YY (m, m) : s_i . y_j and y_i . y_j by slot (R is the
    upper triangle of S^T Y in chronological order, D its diagonal). Writes cs[slot] = v and
    cy[slot] = -gamma u (zero for the slots not in use), so that d = -gamma g - sum cs s -
    sum cy y.
    """
    for j in range(cs.shape[0]):
        cs[j] = 0.0
        cy[j] = 0.0
    u = np.zeros(cnt)
    w = np.zeros(cnt)
    # u = R^{-1} sigma: back substitution, R[a, b] = s_a . y_b for a <= b (chronological)
    for a in range(cnt - 1, -1, -1):
        ia = order[a]
        acc = sig[ia]
        for b in range(a + 1, cnt):
            acc -= SY[ia, order[b]] * u[b]
        u[a] = acc / SY[ia, ia]
    # w = (D + gamma Y^T Y) u - gamma eta
    for a in range(cnt):
        ia = order[a]
        acc = SY[ia, ia] * u[a] - gamma * eta[ia]
        for b in range(cnt):
            acc += gamma * YY[ia, order[b]] * u[b]
        w[a] = acc
    # v = R^{-T} w: forward substitution with R^T (lower)
    for a in range(cnt):
        ia = order[a]
        acc = w[a]
        for b in range(a):
            acc -= SY[order[b], ia] * cs[order[b]]
        cs[ia] = acc / SY[ia, ia]
    for a in range(cnt):
        cy[order[a]] = -gamma * u[a]


@nb.njit(cache=True, error_model="numpy")
def _lbfgs(x, f, r0, h, st, prm, nl, hist, vecs, counters, max_evals):  # noqa: PLR0915  (numba kernel: one loop nest)
    """The L-BFGS loop of :func:`run_lbfgs`; st is the FireState array (q, s_ref, rebuilds
    used), prm an LbfgsParams, hist (2m, 2N + 1) the history (rows s_0..s_{m-1},
    y_0..y_{m-1}), vecs (4, 2N + 1) work vectors. Returns (status, P, max|F|/<f>)."""
    m = hist.shape[0] // 2
    area = 4.0 * h * h
    k = prm.k
    p = prm.p_target
    q_unit = scale_unit(r0, prm.q_factor)
    r0max = np.max(r0)
    q0 = st[_Q]
    # p A / s^2 = pA0 exp(-2 (q - q0) / q_u)
    pa0 = p * area * math.exp(-2.0 * q0 / q_unit)
    q_arr = np.empty(1)
    q_arr[0] = q0
    g = vecs[0]
    gold = vecs[1]
    dvec = vecs[2]
    dots = np.zeros(2 * m)
    sig_old = np.zeros(m)
    eta_old = np.zeros(m)
    sig = np.zeros(m)
    eta = np.zeros(m)
    SY = np.zeros((m, m))
    YY = np.zeros((m, m))
    cs = np.zeros(m)
    cy = np.zeros(m)
    scale = np.ones(m)  # actual s_j = scale[j] * stored column j
    order = np.zeros(m, np.int64)
    status = RUNNING
    x_ref = nl.x_ref

    # evaluation at the start
    s = math.exp(q_arr[0] / q_unit)
    vir, fsum, nc, f2 = _energy_forces(x, r0, s, h, k, nl, f)
    inv_s2 = 1.0 / (s * s)
    u_s2 = 0.5 * f2 / k * inv_s2
    phi = u_s2 + pa0 * math.expm1(-2.0 * (q_arr[0] - q0) / q_unit)
    gq = (vir - 2.0 * p * area) * inv_s2 / q_unit
    gg, gyg, yy, fmax2 = _pass_a(f, g, gold, hist, inv_s2, gq, dots)
    counters[_EVALS] += 1
    P = vir / (2.0 * area)
    fmean = fsum / nc if nc > 0 else 0.0
    ratio = math.sqrt(fmax2) / fmean if fmean > 0 else np.inf
    cnt = 0  # pairs in the history
    newest = m - 1  # slot of the newest pair
    gamma = 0.1 / k * s * s  # initial inverse Hessian scale: steepest descent with dt^2 ~ 0.1
    have_pair = False  # pass B writes the y of a newly accepted pair
    while True:
        if not (math.isfinite(P) and math.isfinite(phi)):
            status = NAN
            break
        if fmean > 0 and ratio <= prm.force_tol and abs(P / p - 1.0) <= prm.pressure_tol:
            status = CONVERGED
            break
        if counters[_EVALS] >= max_evals:
            break
        # -- direction (pass B) and the unit step
        for a in range(cnt):
            order[a] = (newest - cnt + 1 + a) % m
        if cnt > 0:
            compact_coefficients(order, cnt, sig, eta, SY, YY, gamma, cs, cy)
            for j in range(m):
                cs[j] *= scale[j]  # the coefficients of the stored (unscaled) columns
        else:
            for j in range(m):
                cs[j] = 0.0
                cy[j] = 0.0
        ds = (newest + 1) % m  # the slot the new direction goes into (oldest dropped)
        # the accepted point is x - alpha d after any move below (restored so, not copied:
        # a copy would be one more pass over the positions per iteration)
        dg, dmax, maxd2 = _pass_b(
            x, q_arr, g, gold, dvec, hist, newest, ds, cs, cy, gamma, have_pair, x_ref
        )
        if cnt == m:
            cnt -= 1  # the slot ds held the oldest pair
        if not dg < 0.0:
            # not a descent direction: drop the history, steepest descent
            counters[_RESETS] += 1
            cnt = 0
            for j in range(m):
                cs[j] = 0.0
                cy[j] = 0.0
            _shift(x, q_arr, dvec, -1.0, x_ref)
            dg, dmax, maxd2 = _pass_b(
                x, q_arr, g, gold, dvec, hist, newest, ds, cs, cy, gamma, False, x_ref
            )
        # swap g and gold: gold is now the gradient at the accepted point
        g, gold = gold, g
        alpha = 1.0
        if dmax > prm.max_step:
            t = prm.max_step / dmax
            maxd2 = _shift(x, q_arr, dvec, t - 1.0, x_ref)
            alpha = t
        phi_acc = phi
        u_acc = u_s2
        # -- line search: evaluate, accept on Armijo, else backtrack
        accepted = False
        for bt in range(LBFGS_MAX_BACKTRACKS + 1):
            s = math.exp(q_arr[0] / q_unit)
            if 2.0 * math.sqrt(maxd2) + 2.0 * r0max * max(s - st[_SREF], 0.0) >= prm.skin:
                status = _rebuild(x, r0, s, h, h, prm.skin, nl, st)
                if status != RUNNING:
                    break
            vir, fsum, nc, f2 = _energy_forces(x, r0, s, h, k, nl, f)
            inv_s2 = 1.0 / (s * s)
            u_s2 = 0.5 * f2 / k * inv_s2
            phi = u_s2 + pa0 * math.expm1(-2.0 * (q_arr[0] - q0) / q_unit)
            gq = (vir - 2.0 * p * area) * inv_s2 / q_unit
            gg, gyg, yy, fmax2 = _pass_a(f, g, gold, hist, inv_s2, gq, dots)
            counters[_EVALS] += 1
            if not math.isfinite(phi):
                break
            if phi <= phi_acc + prm.armijo * alpha * dg:
                accepted = True
                break
            # within the rounding noise of phi: the approximate Wolfe test on the slope
            # dphi/dalpha = d . g (Hager & Zhang 2005), from pass A's dot with column ds
            slope = dots[ds]
            noisy = phi <= phi_acc + LBFGS_NOISE * u_acc
            if noisy and slope <= -LBFGS_WOLFE_UP * dg:
                accepted = True
                break
            if bt == LBFGS_MAX_BACKTRACKS:
                break
            counters[_BACKTRACKS] += 1
            if noisy:
                # the secant zero of the slope between 0 (dg < 0) and alpha (slope > 0)
                a_new = alpha * (-dg) / (slope - dg)
            else:
                # safeguarded minimiser of the quadratic through phi_acc, dg and phi(alpha)
                curv = phi - phi_acc - alpha * dg
                a_new = -dg * alpha * alpha / (2.0 * curv) if curv > 0.0 else 0.5 * alpha
            a_new = min(max(a_new, 0.1 * alpha), 0.5 * alpha)
            maxd2 = _shift(x, q_arr, dvec, a_new - alpha, x_ref)
            alpha = a_new
        if status != RUNNING:
            _shift(x, q_arr, dvec, -alpha, x_ref)
            break
        counters[_ITERS] += 1
        if not accepted:
            # no decrease along d: back to the accepted point, with an empty history
            counters[_RESETS] += 1
            _shift(x, q_arr, dvec, -alpha, x_ref)
            phi = phi_acc
            u_s2 = u_acc
            g, gold = gold, g
            cnt = 0
            have_pair = False
            continue
        P = vir / (2.0 * area)
        fmean = fsum / nc if nc > 0 else 0.0
        ratio = math.sqrt(fmax2) / fmean if fmean > 0 else np.inf
        # -- the accepted pair (s = alpha d in slot ds, y = g - gold written by pass B next)
        # dots of the new gradient with the history, by slot: sigma_j = s_j . g, eta_j = y_j . g
        for j in range(m):
            sig[j] = scale[j] * dots[j] if j != ds else alpha * dots[j]
            eta[j] = dots[m + j]
        sy = sig[ds] - alpha * dg
        if not (sy > 1e-300 and yy > 0.0):
            counters[_RESETS] += 1
            cnt = 0
            have_pair = False
            continue
        scale[ds] = alpha
        eta[ds] = gyg
        for a in range(cnt):
            i = (ds - cnt + a) % m
            # s_i . y_new and y_i . y_new by differences of dots with the same stored vectors
            SY[i, ds] = sig[i] - sig_old[i]
            YY[i, ds] = eta[i] - eta_old[i]
            YY[ds, i] = YY[i, ds]
        SY[ds, ds] = sy
        YY[ds, ds] = yy
        sig_old[:] = sig
        eta_old[:] = eta
        cnt += 1
        newest = ds
        gamma = sy / yy
        have_pair = True
    st[_Q] = q_arr[0]
    return status, P, ratio


_stamp_with_dependencies(
    (_lbfgs, _energy_forces), (_forces_module, _neighbours_module, _fire_module)
)
