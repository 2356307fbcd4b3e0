r"""Uniform samples of the force polytope :math:`\{f \ge 0,\ A f = b\}` by coordinate
hit-and-run in a rounded null-space basis.

With a point :math:`f_c` of the polytope and an orthonormal null-space basis B (M, k),
:math:`f = f_c + B x`. The *analytic centre* maximises :math:`\phi(x) = \sum_m \ln f_m`
(damped Newton, gradient :math:`B^\top f^{-1}`, Hessian :math:`H = B^\top \mathrm{diag}(f^{-2})
B`); its Dikin ellipsoid :math:`\{x: x^\top H x \le 1\}` lies inside the polytope, so the
rounded directions :math:`D = B L^{-\top}` (:math:`H = L L^\top`) make it round. One step picks
a coordinate j of :math:`y = L^\top x`, the chord :math:`f + t D_j \ge 0`, i.e.

.. math::  t \in [t_-, t_+], \quad t_- = \max_{D_{mj} > 0} -f_m/D_{mj}, \quad
           t_+ = \min_{D_{mj} < 0} -f_m/D_{mj},

and a uniform t on it. Each step leaves the uniform (Lebesgue) measure of the polytope
invariant in any linear coordinates; a *sweep* is k steps, one per coordinate in order.

*Radial move* (optional, every ``radial_every`` coordinate steps): in polar coordinates
about the centre, :math:`y = r u` with :math:`|u| = 1`, the uniform measure has density
:math:`\propto r^{k-1}` on :math:`[0, R(u)]`, R(u) where the ray :math:`f_c + s (f - f_c)`,
s >= 0, leaves the polytope (convex, f_c interior). The move keeps u and redraws r exactly
from that conditional, :math:`r = R\,U^{1/k}`: an exact Gibbs update of the uniform measure
(one O(M) chord, :math:`s_+ = -1/\min_m ((f_m - f_{c,m})/f_{c,m})`). Hit-and-run alone moves
the radial coordinate slowly in high dimension, and the spread-like scalars (sd(s), beta,
P_f(0)) follow it.

*Re-rounding from a pilot* (optional; as in CHRR, Haraldsdottir et al. 2017, and
Cousins-Vempala): the Dikin ellipsoid is only guaranteed to lie within a factor ~m (m
constraints) of the polytope, so its frame can be poorly rounded. After a pilot of P sweeps of
every chain, :func:`pilot_covariance` pools the covariance C (k, k) of the pilot's coordinates
y over all chains and sweeps, shrunk toward its diagonal (:data:`PILOT_SHRINK`; full rank when
there are fewer pilot samples than k), and :meth:`Rounding.rerounded` continues with the
directions :math:`D' = D\,L_C` (:math:`C = L_C L_C^\top`, coordinates :math:`y' = L_C^{-1} y`).
The frame is then fixed: every step of the kept chain is an exact hit-and-run step of the
uniform measure in *some* linear frame, so the kept chain is an exact (time-homogeneous) MCMC
of it; the pilot's states depend on the frame's choice only through the start of the kept
chain, i.e. the pilot is burn-in (its sweeps must lie inside the discarded part).

*Billiard walk* (:func:`billiard_kernel`, :func:`run_billiard`; the chains' ``move`` billiard):
reflective Hamiltonian Monte Carlo of the uniform measure in the rounded frame (straight lines,
specular reflections off the facets, a fresh Gaussian velocity per trajectory); exact; with its
column cache (:func:`billiard_cache`) it mixes 3 times faster per CPU second than coordinate
hit-and-run on a paper packing (docs/fne.md).

The numba kernel :func:`sweep_kernel` runs sweeps in place; the uniforms come from a seeded
``numpy.random.Generator`` (same seed, same chain, for the same BLAS thread count: the
chains amplify the round-off of the frame's matrix products).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import scipy.linalg as sla

from .network import NetworkError

#: Newton iterations of the analytic centre (at most), and its stopping Newton decrement.
CENTRE_ITERATIONS = 40
CENTRE_DECREMENT = 1e-8
#: Full Hessians computed before the centre's Newton steps reuse the last one.
CENTRE_HESSIANS = 4
#: The converged analytic centre (:func:`converged_centre`, the FNE's point measure of
#: comparison): full Newton steps, at most this many, to this Newton decrement.
CONVERGED_ITERATIONS = 100
CONVERGED_DECREMENT = 1e-12
#: Fraction of the chord to the boundary at which the near-boundary start sits.
NEAR_BOUNDARY = 0.99
#: Weight of the diagonal in the shrunk pilot covariance, (1 - w) C + w diag(C).
PILOT_SHRINK = 0.1


@numba.njit(cache=True, nogil=True, fastmath=True)
def _chord_reciprocals(f, d):  # pragma: no cover - compiled
    """(max_m d_m / f_m, min_m d_m / f_m), both 0 when no d_m has that sign (f_m floored at
    the smallest normal double: a force that round-off left at 0 or below bounds the chord)."""
    wmax = 0.0
    wmin = 0.0
    for m in range(f.size):
        w = d[m] / max(f[m], 2.2250738585072014e-308)
        wmax = max(wmax, w)
        wmin = min(wmin, w)
    return wmax, wmin


@numba.njit(cache=True, nogil=True, fastmath=True)
def _ray_reciprocal(f, fc):  # pragma: no cover - compiled
    """min_m (f_m - fc_m) / fc_m (0 when f >= fc everywhere): the ray fc + s (f - fc) leaves
    {f >= 0} at s = -1 / that value."""
    w = 0.0
    for m in range(f.size):
        w = min(w, (f[m] - fc[m]) / fc[m])
    return w


@numba.njit(cache=True, nogil=True)
def radial_kernel(f, y, fc, u):  # pragma: no cover - compiled
    r"""In place: the radial move about the centre fc (M,) (module docstring); f (M,) the
    state, y (k,) its rounded coordinates (y = 0 at fc), u a uniform on [0, 1). The new point
    is :math:`f_c + s (f - f_c)` with :math:`s = s_+ U^{1/k}`; y is scaled by s."""
    w = _ray_reciprocal(f, fc)
    if w >= 0.0:  # at the centre (or an unbounded ray): nothing to move
        return
    s = (-1.0 / w) * u ** (1.0 / y.size)
    for m in range(f.size):
        f[m] = fc[m] + s * (f[m] - fc[m])
    for j in range(y.size):
        y[j] *= s


@numba.njit(cache=True, nogil=True, fastmath={"nnan", "ninf", "nsz", "reassoc", "arcp"})
def _step_and_chord(f, dprev, t, d):  # pragma: no cover - compiled
    """In place f += t dprev, then :func:`_chord_reciprocals` (f, d) of the updated f, in one
    pass over f (no contraction to fused multiply-adds: the same numbers as the two passes)."""
    wmax = 0.0
    wmin = 0.0
    for m in range(f.size):
        fm = f[m] + t * dprev[m]
        f[m] = fm
        w = d[m] / max(fm, 2.2250738585072014e-308)
        wmax = max(wmax, w)
        wmin = min(wmin, w)
    return wmax, wmin


@numba.njit(cache=True, nogil=True)
def sweep_kernel(f, y, Dt, u, fc, v, every):  # pragma: no cover - compiled
    r"""In place: ``u.shape[0]`` sweeps of coordinate hit-and-run; f (M,), y (k,), Dt (k, M)
    the rounded directions (row j = column j of D), u (S, k) uniforms on [0, 1). With
    ``every`` > 0, a radial move about fc (M,) after every ``every``-th step of a sweep, its
    uniforms v (S, k // every); ``every`` = 0: none (v unused).

    The chord of f + t d >= 0 is :math:`t \in [-1/w_+, -1/w_-]` with
    :math:`w_\pm` the largest and smallest :math:`d_m / f_m` (one reduction per step). Step
    j's update of f is fused with step j + 1's reduction (:func:`_step_and_chord`): one pass
    over f per step, the numbers of an update pass followed by a reduction pass."""
    k, M = Dt.shape
    for s in range(u.shape[0]):
        t = 0.0  # pending update f += t * Dt[prev]
        prev = 0
        for j in range(k):
            d = Dt[j]
            wmax, wmin = _step_and_chord(f, Dt[prev], t, d)
            lo = -1.0 / wmax if wmax > 0.0 else -1e300
            hi = -1.0 / wmin if wmin < 0.0 else 1e300
            t = lo + u[s, j] * (hi - lo)
            y[j] += t
            prev = j
            if every > 0 and (j + 1) % every == 0:
                for m in range(M):
                    f[m] += t * d[m]
                t = 0.0
                radial_kernel(f, y, fc, v[s, (j + 1) // every - 1])
        d = Dt[prev]
        for m in range(M):
            f[m] += t * d[m]


def _hessian(B, f):
    r"""(k, k) :math:`B^\top \mathrm{diag}(f^{-2}) B`."""
    Bs = B / f[:, None]
    return Bs.T @ Bs


def _max_step(f, d):
    """Largest t > 0 with f + t d >= 0 (inf if d >= 0)."""
    neg = d < 0
    return float(np.min(-f[neg] / d[neg])) if neg.any() else np.inf


def _positive_start(f0, source: str) -> np.ndarray:
    """A float64 copy of the centre's start f0, refused unless strictly positive."""
    f = np.array(f0, np.float64)
    if not np.all(f > 0):
        raise NetworkError(
            f"{source}: the start of the analytic centre is not strictly "
            f"positive (min f = {f.min():.3g}): empty interior"
        )
    return f


def analytic_centre(f0, B, *, source: str = "<packing>"):
    r"""(f_c, L): the analytic centre of :math:`\{f_0 + B x \ge 0\}` and the Cholesky factor of
    its Hessian (damped Newton from the strictly positive f0; the Hessian recomputed in the
    first :data:`CENTRE_HESSIANS` iterations, then reused)."""
    f = _positive_start(f0, source)
    L = None
    for it in range(CENTRE_ITERATIONS):
        g = B.T @ (1.0 / f)
        if it < CENTRE_HESSIANS or L is None:
            L = sla.cho_factor(_hessian(B, f), lower=True)
        dx = sla.cho_solve(L, g)
        dec = float(g @ dx)
        d = B @ dx
        step = min(1.0, 0.9 * _max_step(f, d))
        f = f + step * d
        if dec < CENTRE_DECREMENT and step == 1.0:
            break
    return f, np.tril(sla.cho_factor(_hessian(B, f), lower=True)[0])


def converged_centre(f0, B, *, source: str = "<packing>") -> tuple[np.ndarray, dict]:
    r"""(f_c (M,), info): the analytic centre of :math:`\{f_0 + B x \ge 0\}`, the maximiser
    of :math:`\sum_m \ln f_m` over the polytope, to a Newton decrement
    :math:`g^\top H^{-1} g` below :data:`CONVERGED_DECREMENT` (g = :math:`B^\top f^{-1}`,
    H = :math:`B^\top \mathrm{diag}(f^{-2}) B`, a full Hessian every step; damped as in
    :func:`analytic_centre`, whose reused Hessian leaves a frame centre that need not be
    converged: any interior point rounds the frame, but a point measure needs its own point).
    ``info``: ``iterations``, ``decrement`` (the last), ``converged``. Costs M k^2 per step."""
    f = _positive_start(f0, source)
    dec, it = np.inf, 0
    for it in range(1, CONVERGED_ITERATIONS + 1):
        g = B.T @ (1.0 / f)
        dx = sla.cho_solve(sla.cho_factor(_hessian(B, f), lower=True), g)
        dec = float(g @ dx)
        if dec < CONVERGED_DECREMENT:
            break
        d = B @ dx
        f = f + min(1.0, 0.9 * _max_step(f, d)) * d
    return f, {"iterations": it, "decrement": dec, "converged": bool(dec < CONVERGED_DECREMENT)}


def rounded_directions(B, L) -> np.ndarray:
    r"""(k, M) C-contiguous :math:`D^\top = (B L^{-\top})^\top = L^{-1} B^\top`."""
    return np.ascontiguousarray(sla.solve_triangular(L, B.T, lower=True))


@dataclasses.dataclass(frozen=True)
class Rounding:
    """The rounded frame of a polytope: centre f_c (M,), orthonormal basis B (M, k), L (k, k)
    with coordinates y = L^T B^T (f - f_c) (the Cholesky factor of the centre's Hessian; after
    :meth:`rerounded` a general invertible matrix) and the directions Dt = L^{-1} B^T."""

    centre: np.ndarray
    B: np.ndarray
    L: np.ndarray
    Dt: np.ndarray

    @classmethod
    def of(cls, f0, B, *, source: str = "<packing>") -> "Rounding":
        """The frame at the analytic centre of {f0 + B x >= 0}."""
        fc, L = analytic_centre(f0, B, source=source)
        return cls(fc, B, L, rounded_directions(B, L))

    @property
    def k(self) -> int:
        return int(self.Dt.shape[0])

    def coordinates(self, f) -> np.ndarray:
        """y (k,) of a point f of the polytope: :math:`y = L^\top B^\top (f - f_c)`."""
        return self.L.T @ (self.B.T @ (np.asarray(f, np.float64) - self.centre))

    def point(self, y) -> np.ndarray:
        """f = f_c + D y (resynchronises f with y, removing the drift of the steps)."""
        return self.centre + self.Dt.T @ np.asarray(y, np.float64)

    def rerounded(self, C) -> tuple["Rounding", np.ndarray]:
        r"""(the frame with directions :math:`D' = D L_C`, L_C (k, k)) for a symmetric positive
        definite C (k, k) in this frame's coordinates, :math:`C = L_C L_C^\top` (Cholesky).
        The same centre and basis; a point's new coordinates are :math:`L_C^{-1} y`
        (:meth:`coordinates` of the new frame: its L is :math:`L L_C^{-\top}`, no longer
        triangular)."""
        Lc = np.linalg.cholesky(np.asarray(C, np.float64))
        L = self.L @ sla.solve_triangular(Lc, np.eye(self.k), lower=True).T
        return Rounding(self.centre, self.B, L, np.ascontiguousarray(Lc.T @ self.Dt)), Lc


def pilot_covariance(ys, shrink: float = PILOT_SHRINK) -> np.ndarray:
    r"""(k, k) pooled covariance of pilot coordinates ys (n, k) (all chains' sweeps stacked;
    about one mean, so chains that have not met yet widen C in the direction that separates
    them), shrunk toward its diagonal: :math:`(1 - w) C + w\,\mathrm{diag}(C)`, w = ``shrink``
    in (0, 1]; diagonal entries floored at 1e-12 of their mean (a coordinate the pilot never
    moved)."""
    ys = np.atleast_2d(np.asarray(ys, np.float64))
    if ys.shape[0] < 2 or not 0.0 < float(shrink) <= 1.0:
        raise ValueError(
            f"pilot covariance of {ys.shape[0]} samples, shrink = {shrink}: need "
            f">= 2 samples and shrink in (0, 1]"
        )
    C = np.atleast_2d(np.cov(ys, rowvar=False))
    i = np.diag_indices_from(C)
    C[i] = np.maximum(C[i], 1e-12 * max(float(np.mean(C[i])), 1e-300))
    return (1.0 - float(shrink)) * C + float(shrink) * np.diag(C[i])


def near_boundary_start(rounding: Rounding, rng: np.random.Generator) -> np.ndarray:
    """y of a point :data:`NEAR_BOUNDARY` of the way from the centre to the boundary along a
    random direction of the rounded frame."""
    k = rounding.Dt.shape[0]
    v = rng.standard_normal(k)
    d = rounding.Dt.T @ v
    return NEAR_BOUNDARY * _max_step(rounding.centre, d) * v


def run_sweeps(
    rounding: Rounding,
    y,
    n: int,
    rng: np.random.Generator,
    *,
    resync: bool = True,
    radial_every: int = 0,
    f=None,
):
    """(f, y) after n sweeps from y (copied); f resynchronised from y at the end. ``f``: the
    state's forces if the caller has them as :meth:`Rounding.point` of y (copied; saves that
    (M, k) product, the same numbers). With ``radial_every`` > 0 a radial move (module
    docstring) follows every ``radial_every``-th coordinate step; its uniforms are drawn after
    the steps' (radial_every = 0 draws exactly the random numbers of the plain sampler)."""
    y = np.array(y, np.float64)
    f = rounding.point(y) if f is None else np.array(f, np.float64)
    every = int(radial_every)
    if every < 0:
        raise ValueError(f"radial_every = {radial_every}: need >= 0 (0: no radial move)")
    if n:
        u = rng.random((n, y.size))
        nr = y.size // every if every else 0
        v = rng.random((n, nr)) if nr else np.zeros((n, 1))
        sweep_kernel(f, y, rounding.Dt, u, rounding.centre, v, every if nr else 0)
    return (rounding.point(y) if resync else f), y


@numba.njit(cache=True, nogil=True, fastmath=True)
def _hit(f, w):  # pragma: no cover - compiled
    """(t, m): the first time t > 0 at which f + t w leaves {f >= 0} and the facet m it
    crosses (inf, -1 when w >= 0); f floored at the smallest normal double as in
    :func:`_chord_reciprocals`."""
    best = 0.0
    arg = -1
    for m in range(f.size):
        r = w[m] / max(f[m], 2.2250738585072014e-308)
        if r < best:
            best = r
            arg = m
    return (-1.0 / best, arg) if arg >= 0 else (np.inf, -1)


@numba.njit(cache=True, nogil=True, fastmath=True)
def _axpy_rows(w, Dt, c):  # pragma: no cover - compiled
    """In place w += Dt.T @ c (w (M,), Dt (k, M), c (k,)), streaming Dt row by row."""
    k, M = Dt.shape
    for j in range(k):
        cj = c[j]
        if cj != 0.0:
            d = Dt[j]
            for m in range(M):
                w[m] += cj * d[m]


@numba.njit(cache=True, nogil=True)
def billiard_kernel(  # noqa: PLR0915  (numba kernel: one loop nest)
    f, y, Dt, z, lengths, cap, reflect_sign, slot, cols, used
):  # pragma: no cover - compiled
    r"""In place: ``lengths.size`` trajectories of the reflective (billiard) walk of the
    uniform measure in the rounded frame; f (M,), y (k,), Dt (k, M) as :func:`sweep_kernel`,
    z (S, k) standard normals (velocity of trajectory s: :math:`v = z_s / \sqrt{k}`, speed
    ~1), lengths (S,) the durations T_s (so about the distances, in the frame's units), cap
    the most reflections per trajectory. Returns (reflections, capped) counts.

    A trajectory moves y + t v in straight lines and reflects specularly off the facet
    :math:`f_m = 0` it meets (normal :math:`n = D^\top e_m` = column m of Dt in y-space):
    :math:`v \leftarrow v - 2 (n\cdot v)/|n|^2\, n`, with :math:`n\cdot v = w_m`, w = D v the
    M-space velocity, updated by one pass over Dt (:math:`w \leftarrow w - \alpha D n`).
    The flow preserves the speed and the volume, and reversing the final velocity retraces it,
    so with a fresh Gaussian velocity each trajectory is an exact MCMC step of the uniform
    measure (Chevallier, Pion and Cazals 2018). A trajectory that would need more than ``cap``
    reflections is rejected (the start kept): the set {at most cap reflections} is invariant
    under that reversal, so the rejection keeps detailed balance. ``reflect_sign`` is 2 for
    the specular reflection (any other value: a deliberately wrong reflection, for tests).

    Column cache of :math:`D n_m = D D^\top e_m` (the same numbers up to round-off): slot
    (M,) int64, the row of cols (C, M) holding facet m's column (-1: none), used (1,) int64
    the rows filled; the first C facets met are cached, and a reflection off a cached facet
    costs O(M) instead of a pass over Dt. C = 0: no cache."""
    k, M = Dt.shape
    scale = 1.0 / np.sqrt(k)
    f0 = np.empty(M)
    y0 = np.empty(k)
    w = np.empty(M)
    v = np.empty(k)
    n = np.empty(k)
    refl, capped = 0, 0
    for s in range(lengths.size):
        f0[:] = f
        y0[:] = y
        for j in range(k):
            v[j] = z[s, j] * scale
        w[:] = 0.0
        _axpy_rows(w, Dt, v)
        left = lengths[s]
        hits = 0
        while True:
            t, m = _hit(f, w)
            step = min(t, left)
            for i in range(M):
                f[i] += step * w[i]
            for j in range(k):
                y[j] += step * v[j]
            left -= step
            if left <= 0.0:
                break
            hits += 1
            if hits > cap:
                break
            nn = 0.0
            for j in range(k):
                n[j] = Dt[j, m]
                nn += n[j] * n[j]
            a = reflect_sign * w[m] / nn
            for j in range(k):
                v[j] -= a * n[j]
            i = slot[m]
            if i < 0 and used[0] < cols.shape[0]:
                i = used[0]
                used[0] += 1
                slot[m] = i
                cols[i, :] = 0.0
                _axpy_rows(cols[i], Dt, n)
            if i >= 0:
                col = cols[i]
                for q in range(M):
                    w[q] -= a * col[q]
            else:
                for j in range(k):
                    n[j] *= -a
                _axpy_rows(w, Dt, n)
            f[m] = max(f[m], 0.0)
        if hits > cap:
            f[:] = f0
            y[:] = y0
            capped += 1
        else:
            refl += hits
    return refl, capped


def billiard_cache(rounding: Rounding, columns: int) -> tuple:
    """An empty column cache of :func:`billiard_kernel` for ``columns`` facets (8 M bytes
    each) of this frame (shared by every chain in it), at most the M facets there are (a
    larger request holds every facet met, the same trajectories as a cache of M)."""
    M = rounding.Dt.shape[1]
    n = min(int(columns), M)
    return (np.full(M, -1, np.int64), np.empty((n, M)), np.zeros(1, np.int64))


def run_billiard(
    rounding: Rounding,
    y,
    n: int,
    rng: np.random.Generator,
    *,
    length: float,
    cap: int,
    f=None,
    reflect_sign: float = 2.0,
    cache=None,
):
    """(f, y, reflections, capped) after n billiard trajectories (:func:`billiard_kernel`)
    from y (copied), durations uniform on [0, ``length``]; f resynchronised from y at the end
    (``f``: the state's forces if the caller has them, copied); ``cache``: a
    :func:`billiard_cache` of this frame (default none). The velocities' normals are drawn
    before the durations' uniforms."""
    y = np.array(y, np.float64)
    f = rounding.point(y) if f is None else np.array(f, np.float64)
    if not (float(length) > 0.0 and int(cap) >= 0):
        raise ValueError(f"billiard length = {length}, cap = {cap}: need length > 0, cap >= 0")
    refl = capped = 0
    if n:
        z = rng.standard_normal((n, y.size))
        lengths = float(length) * rng.random(n)
        cache = billiard_cache(rounding, 0) if cache is None else cache
        refl, capped = billiard_kernel(
            f, y, rounding.Dt, z, lengths, int(cap), float(reflect_sign), *cache
        )
    return rounding.point(y), y, int(refl), int(capped)
