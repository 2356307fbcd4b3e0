r"""The stable cone of a grain with Z frictionless contacts, and uniform samples inside it.

A disc with contacts at angles :math:`\theta_1..\theta_Z` carries normal forces
:math:`f_\gamma \ge 0` with :math:`\sum_\gamma f_\gamma n_\gamma = 0`. The force-balance solutions
form the null space :math:`N` (dimension :math:`Z - 2`) of the 2 x Z matrix of the contact
normals; the stable states are the cone :math:`C = N \cap \{f \ge 0\}`. Its extreme rays are the
three-contact (Lami) equilibria with non-negative forces,
:math:`f_j : f_k : f_m =
\sin(\theta_m-\theta_k) : \sin(\theta_j-\theta_m) : \sin(\theta_k-\theta_j)`.

Slicing at the grain's hydrostatic load (eq. 1)

.. math::  t = w_x + w_y = \tfrac12 \sum_\gamma f_\gamma (|\cos\theta_\gamma| + |\sin\theta_\gamma|)

gives a convex polytope :math:`P` of dimension :math:`d = Z - 3` whose vertices are the Lami rays
normalised to ``t = 1``; the flat (Lebesgue) measure of :math:`N` restricted to :math:`C` is

.. math::  \mathrm{d}^{Z-2} f = c(\theta)\; t^{Z-3}\,\mathrm{d}t\;\mathrm{d}^{d}A(P),

with a per-fabric constant :math:`c(\theta)` that the fabric normalisation :math:`G` absorbs.
Z = 3: :math:`P` is one point (the state is fixed up to ``t``; ``s`` is set by the fabric);
Z = 4: a segment between the two rays (``edwards.transport.stable_rays``; the flat measure is
``t dt du``); Z = 5: a polygon; Z = 6: a polyhedron.

Uniform samples in :math:`P` (any Z) come from a *pulling triangulation*: :math:`P` is the union
of the pyramids from its vertex centroid :math:`c_\emptyset` over its facets; the facet
:math:`f_k = 0` is the polytope of the sub-fabric without contact ``k``, triangulated the same
way from its own centroid :math:`c_{\{k\}}`, down to the edges of the four-contact sub-fabrics.
So every simplex is indexed by an ordered chain :math:`(k_1, .., k_{Z-4})` of distinct removed
contacts and has the vertices :math:`c_\emptyset, c_{\{k_1\}}, .., c_{\{k_1..k_{Z-5}\}}` and the
two rays of the sub-fabric without :math:`k_1..k_{Z-4}` (5 triangles for Z = 5, 30 tetrahedra
for Z = 6; a face that is empty or lower-dimensional gives simplices of volume 0). A simplex is
drawn with probability proportional to its volume, a point in it with uniform (Dirichlet(1))
barycentric coordinates. Volumes are measured in force space (the Euclidean metric of the slice).

Shapes: ``theta`` (F, Z) radians; forces at ``t = 1`` (F, ..., Z); every function is vectorised
over fabrics (no Python loop over grains; the loops run over the few simplices of one Z).
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
from scipy import stats

#: Relative tolerance below which a Lami force counts as zero (as :func:`stable_rays`).
RAY_TOL = 1e-9


def _loads_row(theta):
    """(|cos|, |sin|) of every contact, each (F, Z)."""
    return np.abs(np.cos(theta)), np.abs(np.sin(theta))


def lami_rays(theta, tol: float = RAY_TOL):
    r"""Every three-contact equilibrium of every fabric, normalised to ``t = 1``.

    Parameters
    ----------
    theta : (F, Z) contact angles, radians, Z >= 3.

    Returns
    -------
    triples : (T, 3) int, the contact indices of each Lami triple, T = C(Z, 3), in
        lexicographic order.
    rays : (F, T, Z) forces of each triple's equilibrium at ``t = 1`` (zero on the other
        contacts); undefined where not ``valid``.
    valid : (F, T) bool, the triple's forces are all >= 0 (within ``tol`` of its largest) and
        not all zero: the ray is an extreme ray of the stable cone.
    """
    theta = np.asarray(theta, dtype=np.float64)
    F, Z = theta.shape
    triples = np.array(list(itertools.combinations(range(Z), 3)), dtype=np.int64)
    ac, asn = _loads_row(theta)
    j, k, m = triples[:, 0], triples[:, 1], triples[:, 2]
    v = np.zeros((F, len(triples), Z))
    rows = np.arange(len(triples))
    v[:, rows, j] = np.sin(theta[:, m] - theta[:, k])
    v[:, rows, k] = np.sin(theta[:, j] - theta[:, m])
    v[:, rows, m] = np.sin(theta[:, k] - theta[:, j])
    scale = np.abs(v).max(axis=2)
    sgn = np.where(v.sum(axis=2) >= 0.0, 1.0, -1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        v = v * (sgn / np.where(scale > 0, scale, 1.0))[..., None]
    ok = (scale >= 1e-12) & (v.min(axis=2) >= -tol)
    v = np.maximum(v, 0.0)
    t = 0.5 * np.einsum("ftz,fz->ft", v, ac + asn)
    ok &= t > 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        v = v / np.where(t > 0, t, 1.0)[..., None]
    return triples, v, ok


def _face_centroid(rays, valid, triples, removed):
    """Mean of the valid rays whose triple avoids every contact in ``removed``: (F, Z) and
    (F,) bool (the face has at least one ray)."""
    keep = np.ones(len(triples), bool)
    for r in removed:
        keep &= ~np.any(triples == r, axis=1)
    w = valid[:, keep].astype(np.float64)
    n = w.sum(axis=1)
    c = np.einsum("ft,ftz->fz", w, rays[:, keep])
    with np.errstate(invalid="ignore", divide="ignore"):
        c = c / np.where(n > 0, n, 1.0)[:, None]
    return c, n > 0


def _edge(rays, valid, triples, removed):
    """The two extreme rays of the four-contact sub-fabric left after ``removed``: the most
    distant pair of its valid rays, (F, Z) each, and (F,) bool (two distinct rays exist)."""
    keep = np.flatnonzero(np.all(~np.isin(triples, list(removed)), axis=1))
    r = rays[:, keep]  # (F, 4, Z)
    ok = valid[:, keep]
    d = np.abs(r[:, :, None, :] - r[:, None, :, :]).sum(axis=3)
    d = np.where(ok[:, :, None] & ok[:, None, :], d, -1.0)
    flat = d.reshape(d.shape[0], -1).argmax(axis=1)
    a, b = np.divmod(flat, len(keep))
    idx = np.arange(r.shape[0])
    good = d.reshape(d.shape[0], -1).max(axis=1) > 1e-12
    return r[idx, a], r[idx, b], good


class Simplices(NamedTuple):
    """The pulling triangulation of every fabric's slice polytope (module docstring)."""

    vertices: np.ndarray  # (F, S, d+1, Z) forces at t = 1 of every simplex's vertices
    volume: np.ndarray  # (F, S) d-volume of every simplex (0 where degenerate)
    n_rays: np.ndarray  # (F,) valid Lami rays (0: no stable state)


def simplices(theta, tol: float = RAY_TOL) -> Simplices:
    """Triangulate the ``t = 1`` slice of every fabric's stable cone (``theta`` (F, Z), Z >= 4).

    Z = 4 gives one simplex per fabric, the segment between its two rays."""
    theta = np.asarray(theta, dtype=np.float64)
    F, Z = theta.shape
    if Z < 4:
        raise ValueError(f"simplices: Z = {Z}, need Z >= 4 (Z = 3 is a single ray)")
    triples, rays, valid = lami_rays(theta, tol)
    d = Z - 3
    chains = list(itertools.permutations(range(Z), Z - 4))
    verts = np.zeros((F, len(chains), d + 1, Z))
    good = np.ones((F, len(chains)), bool)
    cache = {}
    for c, chain in enumerate(chains):
        for level in range(Z - 4):
            key = frozenset(chain[:level])
            if key not in cache:
                cache[key] = _face_centroid(rays, valid, triples, key)
            verts[:, c, level], ok = cache[key]
            good[:, c] &= ok
        ea, eb, ok = _edge(rays, valid, triples, chain)
        verts[:, c, d - 1], verts[:, c, d] = ea, eb
        good[:, c] &= ok
    E = verts[:, :, 1:] - verts[:, :, :1]  # (F, S, d, Z)
    gram = np.einsum("fsaz,fsbz->fsab", E, E)
    vol = np.sqrt(np.maximum(np.linalg.det(gram), 0.0)) / math.factorial(d)
    vol = np.where(good, vol, 0.0)
    return Simplices(vertices=verts, volume=vol, n_rays=valid.sum(axis=1))


def stratified_gamma(F: int, L: int, shape: float, scale: float, rng: np.random.Generator):
    """(F, L) Latin-hypercube samples of Gamma(shape, scale) per fabric, and the (F, L)
    stratified uniforms of a second coordinate (independent permutations)."""
    base = np.broadcast_to(np.arange(L, dtype=np.float64), (F, L))
    p1 = rng.permuted(base, axis=1)
    p2 = rng.permuted(base, axis=1)
    q1 = np.clip((p1 + rng.uniform(size=(F, L))) / L, 1e-12, 1 - 1e-12)
    q2 = (p2 + rng.uniform(size=(F, L))) / L
    return np.ascontiguousarray(stats.gamma.ppf(q1, a=shape, scale=scale)), q2


def sample_slice(simp: Simplices, u, rng: np.random.Generator):
    r"""Points uniform (Lebesgue) in every fabric's ``t = 1`` slice: (F, L, Z).

    ``u`` (F, L) stratified uniforms choose the simplex (inverse of the cumulative volume, so
    the simplices are sampled in proportion to their volume, stratified); the barycentric
    coordinates within it are Dirichlet(1, .., 1) from ``rng``. Fabrics of zero total volume
    must be dropped before (their rows are filled with the first simplex's centroid)."""
    F, S, k, Z = simp.vertices.shape
    L = u.shape[1]
    cum = np.cumsum(simp.volume, axis=1)
    tot = np.where(cum[:, -1] > 0, cum[:, -1], 1.0)
    target = u * tot[:, None]
    idx = np.minimum((cum[:, None, :] <= target[:, :, None]).sum(axis=2), S - 1)  # (F, L)
    g = rng.exponential(size=(F, L, k))
    bary = g / g.sum(axis=2, keepdims=True)
    V = simp.vertices[np.arange(F)[:, None], idx]  # (F, L, k, Z)
    return np.einsum("flk,flkz->flz", bary, V)


def in_cone(theta, f, tol: float = 1e-7) -> np.ndarray:
    r"""Whether each force vector lies in its fabric's stable cone: (F,) bool.

    ``theta`` (F, Z), ``f`` (F, Z). Tests force balance (relative to :math:`\sum f`), every
    :math:`f_\gamma \ge 0`, and (Z >= 4) that ``f / t`` lies in one simplex of the pulling
    triangulation (barycentric coordinates >= -tol), an independent check that the simplices
    cover the polytope."""
    theta = np.asarray(theta, dtype=np.float64)
    f = np.asarray(f, dtype=np.float64)
    F, Z = theta.shape
    tot = f.sum(axis=1)
    bal = np.hypot((f * np.cos(theta)).sum(1), (f * np.sin(theta)).sum(1)) <= tol * tot
    ok = bal & (f.min(axis=1) >= -tol * tot)
    if Z < 4:
        return ok
    ac, asn = _loads_row(theta)
    x = f / (0.5 * (f * (ac + asn)).sum(axis=1))[:, None]
    simp = simplices(theta)
    v0 = simp.vertices[:, :, 0]  # (F, S, Z)
    E = simp.vertices[:, :, 1:] - v0[:, :, None]  # (F, S, d, Z)
    rhs = x[:, None, :] - v0  # (F, S, Z)
    # least squares for the barycentric coordinates (E^T lam = rhs), then the residual
    gram = np.einsum("fsaz,fsbz->fsab", E, E)
    b = np.einsum("fsaz,fsz->fsa", E, rhs)
    usable = simp.volume > 1e-14
    gram = np.where(usable[..., None, None], gram, np.eye(Z - 3))
    lam = np.linalg.solve(gram, b[..., None])[..., 0]
    resid = np.abs(np.einsum("fsa,fsaz->fsz", lam, E) - rhs).max(axis=2)
    bary_ok = (lam.min(axis=2) >= -tol) & (lam.sum(axis=2) <= 1 + tol) & (resid <= 1e-6)
    return ok & np.any(bary_ok & usable, axis=1)
