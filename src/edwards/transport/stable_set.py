r"""The stable set :math:`\Theta_S` of one fabric in ray form, the 4x4 oracle, the folded angle.

For a fixed fabric the stable loads form a 2-D cone spanned by the (at most two) three-contact
equilibria with non-negative forces (Lami: :math:`f_i \propto \sin(\theta_k - \theta_j)`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .fabric import check_fabric


@njit(cache=True, nogil=True)
def _lami_candidates(th, ac, asn, tol, cand, cs):
    """Distinct three-contact equilibria of one fabric ``th`` (4,) with forces >= 0, each
    normalised to t = 1, into ``cand`` (<= 4, 4) with their s in ``cs``; returns how many."""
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
        v[j] = np.sin(th[m] - th[k])
        v[k] = np.sin(th[j] - th[m])
        v[m] = np.sin(th[k] - th[j])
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
    return nc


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
        nc = _lami_candidates(theta[i], ac, asn, tol, cand, cs)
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
    ``w_y`` (N,); returns (N, 4). Singular fabrics (coincident or diametric contacts,
    :func:`stable_rays`) give ``nan`` rows; the
    production code uses the ray form instead.
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=np.float64))
    n = theta.shape[0]
    M = np.stack(
        [np.cos(theta), np.sin(theta), np.abs(np.cos(theta)), np.abs(np.sin(theta))], axis=1
    )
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
