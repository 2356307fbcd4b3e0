r"""Stress-controlled FIRE 2.0 (Bitzek et al. 2006; Guénolé et al. 2020) in any cell and barostat.

Degrees of freedom: the positions x (N, 2) (mass 1); the scale coordinate q of the common
radius scale :math:`s = \exp(q / q_u)`, :math:`q_u` = ``q_factor`` :math:`\sqrt{N}\langle
d\rangle` (:func:`scale_unit`; radii s r0), driven by the generalised force
:math:`2A(p - P)/q_u`; and, when the loading frees the cell's aspect
(:class:`~.cell.Barostat`), the aspect coordinate :math:`\xi = \eta\, u\, q_u` (length; u =
``aspect_unit``) of the log-aspect :math:`\eta` (walls at :math:`\pm h_{x0} e^{\eta/2}`,
:math:`\pm h_{y0} e^{-\eta/2}`, the grains strained affinely with them), driven by
:math:`F_\eta / (u q_u)` (:mod:`.cell`). On a frozen aspect :math:`\xi` and its velocity stay
exactly 0 and the cell is :math:`(h_{x0}, h_{y0})` at every step. Forces are those of
:mod:`edwards.dem.forces`; the Verlet list of :mod:`edwards.dem.neighbours` is rebuilt in place
when twice the largest displacement plus the growth of the largest diameter uses up the skin.

The integrator's state between calls is a :class:`FireState`; the numba kernel sees it as a
float array (:meth:`FireState.to_array` / :meth:`FireState.from_array`; the positions of its
fields, defined here once, are those of ``FireState._fields``).
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numba as nb
import numpy as np

from . import forces as _forces_module
from . import neighbours as _neighbours_module
from .cell import ASPECT_UNIT, Cell, Barostat
from .forces import _add_forces, _forces
from .neighbours import NeighbourList, _neighbour_list

#: FIRE 2.0 parameters (Guénolé et al. 2020, table 1).
FIRE_N_DELAY = 20
FIRE_F_INC = 1.1
FIRE_F_DEC = 0.5
FIRE_ALPHA0 = 0.25
FIRE_F_ALPHA = 0.99
FIRE_N_NEG_MAX = 20000

#: Status codes of a FIRE run.
RUNNING, CONVERGED, NAN, ESCAPED, OVERFLOW = 0, 1, 2, 3, 4


class FireState(NamedTuple):
    """FIRE integrator state carried between runs (all floats for the kernel's array).

    q, q_dot : scale coordinate (length) and its velocity; s_ref : radius scale at the last
    neighbour-list build; dt, alpha : FIRE time step and mixing; n_pos, n_neg : steps since the
    power last changed sign; steps, rebuilds : totals so far; xi, xi_dot : the cell's aspect
    coordinate xi = eta u q_u (length; walls at x = +-hx0 exp(eta/2), y = +-hy0 exp(-eta/2))
    and its velocity (both stay 0 on a frozen aspect); restarts : total steps with power <= 0.
    """

    q: float = 0.0
    q_dot: float = 0.0
    s_ref: float = 1.0
    dt: float = 0.05
    alpha: float = FIRE_ALPHA0
    n_pos: float = 0.0
    n_neg: float = 0.0
    steps: float = 0.0
    rebuilds: float = 0.0
    xi: float = 0.0
    xi_dot: float = 0.0
    restarts: float = 0.0

    @classmethod
    def start(cls, dt_max: float, alpha0: float = FIRE_ALPHA0) -> "FireState":
        """A fresh state: scale 1 at rest, time step 0.1 dt_max, mixing alpha0."""
        return cls(dt=0.1 * dt_max, alpha=alpha0)

    def to_array(self) -> np.ndarray:
        return np.array(self, dtype=np.float64)

    @classmethod
    def from_array(cls, a: np.ndarray) -> "FireState":
        return cls(*(float(v) for v in a))


# positions of the FireState fields in the kernel's state array (numba compile-time constants)
_Q, _VQ, _SREF, _DT, _ALPHA, _NPOS, _NNEG, _STEPS, _REBUILDS, _XI, _VXI, _RESTARTS = (
    FireState._fields.index(k)
    for k in (
        "q",
        "q_dot",
        "s_ref",
        "dt",
        "alpha",
        "n_pos",
        "n_neg",
        "steps",
        "rebuilds",
        "xi",
        "xi_dot",
        "restarts",
    )
)


class FireParams(NamedTuple):
    """Fixed settings of a FIRE run: spring constant k, target mean stress p (P/k),
    convergence tolerances (max|F|/<f>; the loading's stress error, :meth:`.Barostat.
    stress_error`), largest time step and the Verlet skin (length); the FIRE 2.0 parameters
    (defaults: the module constants) and the barostat's inertia factor q_factor (q_u =
    q_factor sqrt(N) <d>); the loading's target stress difference D = t_xx - t_yy, whether
    the aspect is free and the aspect coordinate's unit (in units of q_u). Build from a
    loading with :meth:`for_barostat`."""

    k: float
    p_target: float
    force_tol: float
    pressure_tol: float
    dt_max: float
    skin: float
    n_delay: int = FIRE_N_DELAY
    f_inc: float = FIRE_F_INC
    f_dec: float = FIRE_F_DEC
    alpha0: float = FIRE_ALPHA0
    f_alpha: float = FIRE_F_ALPHA
    q_factor: float = 1.0
    d_target: float = 0.0
    aspect_free: bool = False
    aspect_unit: float = ASPECT_UNIT

    @classmethod
    def for_barostat(
        cls,
        barostat: Barostat,
        force_tol: float,
        pressure_tol: float,
        dt_max: float,
        skin: float,
        k: float = 1.0,
        **tuning,
    ) -> "FireParams":
        """The settings of a run at ``barostat``; ``tuning``: FIRE 2.0 fields and q_factor."""
        return cls(
            k,
            barostat.pressure,
            force_tol,
            pressure_tol,
            dt_max,
            skin,
            **tuning,
            d_target=barostat.difference,
            aspect_free=barostat.aspect_free,
        )


class FireOutcome(NamedTuple):
    """What one FIRE run ended with: status code, steps taken, P, max|F|/<f>, new state and
    the normal stresses sigma_xx, sigma_yy (P is their mean; NaN on a frozen aspect, where the
    kernel sums the virial's trace alone)."""

    status: int
    steps: int
    pressure: float
    force_ratio: float
    state: FireState
    stress_xx: float
    stress_yy: float


@nb.njit(cache=True)
def scale_unit(r0, q_factor):
    """q_u = q_factor sqrt(N) <d> (length) of radii r0 (N,): the unit of FIRE's scale
    coordinate (s = exp(q / q_u))."""
    return q_factor * math.sqrt(r0.shape[0]) * 2.0 * np.mean(r0)


def fire_cell(cell0: Cell, state: FireState, params: FireParams, r0: np.ndarray) -> Cell:
    """The walls of a FIRE state (lengths at its radius scale): ``cell0`` sheared by the
    state's log-aspect eta = xi / (aspect_unit q_u)."""
    if state.xi == 0.0:
        return cell0
    return cell0.sheared(state.xi / (params.aspect_unit * scale_unit(r0, params.q_factor)))


def run_fire(
    x: np.ndarray,
    v: np.ndarray,
    f: np.ndarray,
    r0: np.ndarray,
    cell0: Cell,
    nl: NeighbourList,
    state: FireState,
    params: FireParams,
    max_steps: int,
) -> FireOutcome:
    """Run stress-controlled FIRE for at most ``max_steps`` steps from ``state``.

    x, v, f : (N, 2) positions, velocities and forces, updated in place; r0 : (N,) radii at
    scale 1; ``cell0`` the walls at log-aspect 0 (the state's walls: :func:`fire_cell`); nl :
    the Verlet list (rebuilt in place). Stops at convergence (max|F|/<f> <= force_tol and the
    loading's stress error <= pressure_tol), at the step budget, or with an error status (NAN,
    ESCAPED, OVERFLOW: the list needs a larger capacity).
    """
    st = state.to_array()
    status, steps, P, ratio, sxx, syy = _fire(
        x, v, f, r0, cell0.hx, cell0.hy, st, params, nl, max_steps
    )
    return FireOutcome(
        int(status),
        int(steps),
        float(P),
        float(ratio),
        FireState.from_array(st),
        float(sxx),
        float(syy),
    )


@nb.njit(cache=True)
def _norms(f, v, fq, vq):
    """Pass A: power F.v, |F|^2, |v|^2 (scale included) and max |F_i| (grains only)."""
    power = fq * vq
    fn2 = fq * fq
    vn2 = vq * vq
    fmax2 = 0.0
    for i in range(f.shape[0]):
        fx = f[i, 0]
        fy = f[i, 1]
        a = fx * fx + fy * fy
        fmax2 = max(fmax2, a)
        fn2 += a
        power += fx * v[i, 0] + fy * v[i, 1]
        vn2 += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
    return power, fn2, vn2, math.sqrt(fmax2)


@nb.njit(cache=True)
def _adapt(st, power, dt_max, n_delay, f_inc, f_dec, alpha0, f_alpha):
    """FIRE time-step and mixing update in st from the sign of the power.

    Returns 0 if the power is positive, 1 if not (the caller then freezes the system), -1 if
    the power has not been positive for more than FIRE_N_NEG_MAX steps (stop).
    """
    if power > 0.0:
        st[_NPOS] += 1
        st[_NNEG] = 0
        if int(st[_NPOS]) > n_delay:
            st[_DT] = min(st[_DT] * f_inc, dt_max)
            st[_ALPHA] *= f_alpha
        return 0
    st[_NPOS] = 0
    st[_NNEG] += 1
    st[_RESTARTS] += 1
    if int(st[_NNEG]) > FIRE_N_NEG_MAX:
        return -1
    if st[_DT] * f_dec >= 0.02 * dt_max:
        st[_DT] *= f_dec
    st[_ALPHA] = alpha0
    return 1


@nb.njit(cache=True, inline="always")
def _mixing(st, power, fn2, vn2):
    """Coefficients of one FIRE update v <- a1 v + b2 F (time step dt from st).

    Semi-implicit Euler v' = v + dt F with FIRE mixing v'' = (1 - a) v' + a |v'| F/|F|;
    |v'|^2 = |v|^2 + 2 dt F.v + dt^2 |F|^2 from the norms pass, so one pass does it all.
    Returns (dt, a1, b2).
    """
    dt = st[_DT]
    alpha = st[_ALPHA]
    mix = power > 0.0 and fn2 > 0.0
    a1 = 1.0 - alpha if mix else 1.0
    vp2 = max(vn2 + 2.0 * dt * power + dt * dt * fn2, 0.0)
    a2 = alpha * math.sqrt(vp2 / fn2) if mix else 0.0
    return dt, a1, a1 * dt + a2


@nb.njit(cache=True)
def _freeze(x, v, st, xi_unit):
    """Step back half a time step and stop every degree of freedom (power <= 0); the cell's
    aspect steps back with the grains strained affinely (nothing to do on a frozen aspect)."""
    dt = st[_DT]
    for i in range(x.shape[0]):
        x[i, 0] -= 0.5 * dt * v[i, 0]
        x[i, 1] -= 0.5 * dt * v[i, 1]
        v[i, 0] = 0.0
        v[i, 1] = 0.0
    st[_Q] -= 0.5 * dt * st[_VQ]
    st[_VQ] = 0.0
    if st[_VXI] != 0.0:
        dxi = -0.5 * dt * st[_VXI]
        st[_XI] += dxi
        ax = math.exp(0.5 * dxi / xi_unit)
        ay = math.exp(-0.5 * dxi / xi_unit)
        for i in range(x.shape[0]):
            x[i, 0] *= ax
            x[i, 1] *= ay
        st[_VXI] = 0.0


@nb.njit(cache=True)
def _move(x, v, f, x_ref, a1, b2, dt, ax, ay):
    """Pass B: v <- a1 v + b2 F, x <- (x + dt v) * (ax, ay), F <- 0; returns max |x - x_ref|^2.

    (ax, ay) is the affine strain of the cell's aspect in this step: exactly (1, 1) on a
    frozen aspect (the product by 1 rounds nothing)."""
    maxd2 = 0.0
    for i in range(x.shape[0]):
        vx = a1 * v[i, 0] + b2 * f[i, 0]
        vy = a1 * v[i, 1] + b2 * f[i, 1]
        v[i, 0] = vx
        v[i, 1] = vy
        x[i, 0] = (x[i, 0] + dt * vx) * ax
        x[i, 1] = (x[i, 1] + dt * vy) * ay
        f[i, 0] = 0.0
        f[i, 1] = 0.0
        dx = x[i, 0] - x_ref[i, 0]
        dy = x[i, 1] - x_ref[i, 1]
        maxd2 = max(maxd2, dx * dx + dy * dy)
    return maxd2


@nb.njit(cache=True)
def _rebuild(x, r0, s, hx, hy, skin, nl, st):
    """Rebuild the Verlet list at scale s, walls at +-hx, +-hy; returns RUNNING, ESCAPED, NAN
    or OVERFLOW."""
    status = _escaped(x, hx, hy)
    if status != RUNNING:
        return status
    return _accept_list(_neighbour_list(x, s * r0, hx, hy, skin, nl.i, nl.j, nl.wall), x, nl, st, s)


@nb.njit(cache=True, inline="always")
def _escaped(x, hx, hy):
    """ESCAPED (or NAN if not finite) if a centre is beyond a wall at +-hx, +-hy by more than
    one length unit, else RUNNING."""
    for i in range(x.shape[0]):
        if not (abs(x[i, 0]) < hx + 1.0 and abs(x[i, 1]) < hy + 1.0):
            return ESCAPED if math.isfinite(x[i, 0] + x[i, 1]) else NAN
    return RUNNING


@nb.njit(cache=True, inline="always")
def _accept_list(m, x, nl, st, s):
    """Book a rebuilt list of m pairs (OVERFLOW if m < 0): positions and scale at the build."""
    if m < 0:
        return OVERFLOW
    nl.m[0] = m
    x_ref = nl.x_ref
    for i in range(x.shape[0]):
        x_ref[i, 0] = x[i, 0]
        x_ref[i, 1] = x[i, 1]
    st[_SREF] = s
    st[_REBUILDS] += 1
    return RUNNING


@nb.njit(cache=True, inline="always")
def _sides(hx0, hy0, xi, xi_unit):
    """Walls (hx, hy) at aspect coordinate xi: exactly (hx0, hy0) at xi = 0."""
    eta = xi / xi_unit
    return hx0 * math.exp(0.5 * eta), hy0 * math.exp(-0.5 * eta)


@nb.njit(cache=True, error_model="numpy")
def _fire(x, v, f, r0, hx0, hy0, st, prm, nl, max_steps):  # noqa: PLR0915  (numba kernel: one loop nest)
    """The FIRE loop of :func:`run_fire`; st is the FireState array, prm a FireParams, nl a
    NeighbourList, walls at +-hx0, +-hy0 at log-aspect 0.

    Returns (status, steps taken, P, max|F| / <f>, sigma_xx, sigma_yy).
    """
    area = 4.0 * hx0 * hy0
    q_unit = scale_unit(r0, prm.q_factor)
    xi_unit = q_unit * prm.aspect_unit
    r0max = np.max(r0)
    txx = prm.p_target + 0.5 * prm.d_target
    tyy = prm.p_target - 0.5 * prm.d_target
    s = math.exp(st[_Q] / q_unit)
    hx, hy = _sides(hx0, hy0, st[_XI], xi_unit)
    free = prm.aspect_free
    trace, sxx, fsum, nc, fmax = _forces(x, r0, s, hx, hy, prm.k, nl, f, free)
    P = trace / (2.0 * area)
    status = RUNNING
    steps = 0
    ratio = np.inf
    for step in range(max_steps + 1):
        P = trace / (2.0 * area)
        syy = trace - sxx
        fq = 2.0 * area * (prm.p_target - P) / q_unit
        fe = 0.5 * (sxx - syy - area * prm.d_target) / xi_unit if free else 0.0
        power, fn2, vn2, fmax = _norms(f, v, fq, st[_VQ])
        power += fe * st[_VXI]
        fn2 += fe * fe
        vn2 += st[_VXI] * st[_VXI]
        fmean = fsum / nc if nc > 0 else 0.0
        ratio = fmax / fmean if fmean > 0 else np.inf
        if not (math.isfinite(P) and math.isfinite(fmax) and math.isfinite(fe)):
            status = NAN
            break
        if free:
            err = max(abs(sxx / (area * txx) - 1.0), abs(syy / (area * tyy) - 1.0))
        else:
            err = abs(P / prm.p_target - 1.0)
        if fmean > 0 and ratio <= prm.force_tol and err <= prm.pressure_tol:
            status = CONVERGED
            break
        if step == max_steps:
            break
        frozen = _adapt(
            st, power, prm.dt_max, prm.n_delay, prm.f_inc, prm.f_dec, prm.alpha0, prm.f_alpha
        )
        if frozen < 0:
            break
        if frozen > 0:
            _freeze(x, v, st, xi_unit)
            vn2 = 0.0
            power = 0.0
        dt, a1, b2 = _mixing(st, power, fn2, vn2)
        st[_VQ] = a1 * st[_VQ] + b2 * fq
        st[_VXI] = a1 * st[_VXI] + b2 * fe
        dxi = dt * st[_VXI]
        st[_XI] += dxi
        maxd2 = _move(
            x,
            v,
            f,
            nl.x_ref,
            a1,
            b2,
            dt,
            math.exp(0.5 * dxi / xi_unit),
            math.exp(-0.5 * dxi / xi_unit),
        )
        st[_Q] += dt * st[_VQ]
        s = math.exp(st[_Q] / q_unit)
        hx, hy = _sides(hx0, hy0, st[_XI], xi_unit)
        steps += 1
        # Verlet list still valid while 2 max displacement + 2 r0max (s - s_ref) < skin
        if 2.0 * math.sqrt(maxd2) + 2.0 * r0max * max(s - st[_SREF], 0.0) >= prm.skin:
            status = _rebuild(x, r0, s, hx, hy, prm.skin, nl, st)
            if status != RUNNING:
                break
        trace, sxx, fsum, nc = _add_forces(x, r0, s, hx, hy, prm.k, nl, f, free)
    st[_STEPS] += steps
    return status, steps, P, ratio, sxx / area, (trace - sxx) / area


def _stamp_with_dependencies(kernels, modules) -> None:
    """Make the on-disk cache of ``kernels`` stale when ``modules`` change, not only this file.

    numba checks only the source file that defines a cached kernel (numba documentation,
    "Cache invalidation"), but the FIRE kernels link the force and neighbour-list kernels of
    other modules into their machine code: without this, editing forces.py would keep running
    the old force kernel inside :func:`_fire`.
    """
    extra = tuple((os.stat(m.__file__).st_mtime, os.stat(m.__file__).st_size) for m in modules)
    for kernel in kernels:
        cache_file = getattr(getattr(kernel, "_cache", None), "_cache_file", None)
        if cache_file is not None:
            cache_file._source_stamp = (cache_file._source_stamp, extra)


_stamp_with_dependencies((_fire, _rebuild), (_forces_module, _neighbours_module))
