r"""Shape distances between densities on the same bins: DEM against theory, setting against
setting.

A density is a pair ``(density (B,), edges (B+1,))`` on fixed bins; the DEM's come from the
tables through :func:`edwards.stats.ensemble.distributions` (bins
:data:`edwards.stats.ensemble.PF_BINS`,
``PS_BINS``, ``PT_BINS``), the theory's from a :class:`edwards.transport.TheoryResult`.

.. math::

    L_1(p, q) = \sum_b |p_b - q_b|\,\Delta_b \in [0, 2]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from . import bootstrap, fits, noise
from .l1 import l1_distance  # noqa: F401  (the distance of this module, re-exported)

#: The densities whose shapes the theory predicts, in the order of every table: f/<f>, the
#: force components f_x/<f>, f_y/<f>, s, t/<t>.
SHAPE_NAMES = ("P_f", "P_fx", "P_fy", "P_s", "P_t")
#: The order in which :func:`shape_distances` draws its bootstrap replicates: the paper's
#: four densities first, then any further component (P_fy).
DRAW_ORDER = tuple(n for n in SHAPE_NAMES if n != "P_fy")

#: Sub-cells per side of one (f, folded angle) cell when a force component's density is
#: derived from :math:`P_{f\theta}` (density assumed uniform within a cell).
SUBCELLS = 24


def rebin_density(density, edges, new_edges) -> np.ndarray:
    """A piecewise-constant density on ``edges`` (B+1,) integrated over ``new_edges`` (C+1,)
    and divided by their widths: exact where ``new_edges`` are a subset of ``edges``; mass
    outside ``edges`` is zero."""
    p, e, n = (np.asarray(a, dtype=np.float64) for a in (density, edges, new_edges))
    cdf = np.concatenate([[0.0], np.cumsum(p * np.diff(e))])
    return np.diff(np.interp(n, e, cdf)) / np.diff(n)


def dem_densities(grains, contacts) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """P_f (f/<f>), P_s and P_t (t/<t>, all non-rattlers) of DEM tables on the fixed bins of
    :mod:`edwards.stats.ensemble` (:func:`edwards.stats.ensemble.distributions`, i.e.
    :func:`edwards.stats.ensemble.density_histogram`): {name: (density (B,), edges (B+1,))}."""
    from . import ensemble as stats

    d = stats.distributions(grains, contacts, n_resample=2, seed=0)
    return {
        "P_f": (np.asarray(d["P_f"]["density"]), stats.PF_BINS),
        "P_s": (np.asarray(d["P_s"]["all"]["density"]), stats.PS_BINS),
        "P_t": (np.asarray(d["P_t"]["all"]["density"]), stats.PT_BINS),
    }


def theory_densities(result) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """P_f, P_s, P_t of a :class:`edwards.transport.TheoryResult` with their edges."""
    return {
        "P_f": (np.asarray(result.P_f), np.asarray(result.f_edges)),
        "P_s": (np.asarray(result.P_s), np.asarray(result.s_edges)),
        "P_t": (np.asarray(result.P_t), np.asarray(result.t_edges)),
    }


def density_l1(a: Mapping, b: Mapping) -> dict[str, float]:
    """L1 distance per density name of two ``{name: (density, edges)}`` mappings."""
    out = {}
    for k in a:
        (pa, ea), (pb, eb) = a[k], b[k]
        if not np.array_equal(np.asarray(ea), np.asarray(eb)):
            raise ValueError(f"density_l1: {k} is on different bins")
        out[k] = l1_distance(pa, pb, ea)
    return out


# ----------------------------------------------------------------------------- theory vs DEM
def _density_on(values: np.ndarray, weights: np.ndarray | None, edges: np.ndarray) -> np.ndarray:
    """Probability density of ``values`` on ``edges`` (mass outside the edges counts in the
    total, so a density that misses part of the samples is not renormalised)."""
    w = np.ones(values.size) if weights is None else weights
    total = float(w.sum())
    h, _ = np.histogram(values, bins=edges, weights=w)
    return fits.normalise_counts(h, total, edges) if total > 0 else np.zeros(edges.size - 1)


def _packing_counts(values: np.ndarray, code: np.ndarray, n_groups: int, edges: np.ndarray):
    """Bin counts (G, B) int64 of ``values`` on ``edges`` per group (``code`` (N,) in
    [0, G)), and each group's number of values (G,), those outside the edges included.

    A bootstrap replicate that draws group g m_g times has the histogram sum_g m_g counts[g]
    and the total sum_g m_g sizes[g]: integer sums, so :func:`_density_from_counts` gives the
    same density, bit for bit, as :func:`_density_on` with the weights m_g of every value
    (whose float sums of integers are exact)."""
    counts = np.stack(
        [np.histogram(values[code == g], bins=edges)[0] for g in range(n_groups)]
    ).astype(np.int64)
    return counts, np.bincount(code, minlength=n_groups).astype(np.int64)


def _density_from_counts(hist: np.ndarray, total: int, edges: np.ndarray) -> np.ndarray:
    """Probability density of integer bin counts (B,) out of ``total`` values on ``edges``
    (the normalisation of :func:`_density_on`)."""
    return (
        fits.normalise_counts(hist.astype(np.float64), float(total), edges)
        if total > 0
        else np.zeros(edges.size - 1)
    )


def shape_distances(
    samples: Mapping[str, tuple[np.ndarray, np.ndarray]],
    reference: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    n_bootstrap: int = 200,
    seed: int = 0,
    min_packings: int = bootstrap.MIN_PACKINGS,
) -> dict:
    r"""L1 distance between DEM samples and reference densities (the theory), with a bootstrap
    interval and the DEM's own noise floor.

    ``samples``: {name: (values (N,), groups (N,))}: DEM values already in the reference's
    units (e.g. f/<f>) and the packing (seed) of each value. ``reference``: {name: (density
    (B,), edges (B+1,))}. For each name:

    - ``l1``: :func:`l1_distance` of the DEM density on the reference's edges and the
      reference;
    - ``ci95``: percentile interval of ``l1`` over ``n_bootstrap`` replicates resampling whole
      packings (at least ``min_packings`` of them) or single values (fewer;
      :func:`edwards.stats.bootstrap.resample_packings`), drawn from
      ``numpy.random.default_rng(seed)``;
    - ``noise_floor``, ``noise_upper``: the DEM's noise floor and its upper value
      (:func:`edwards.stats.noise.noise_floor`: the mean over the splits of the packings into
      halves of the L1 between the halves, corrected to the full sample; ``None`` with one
      packing); ``noise_floor_splits``: the number of splits;
    - ``n``: number of values, ``resampled``: "packings" or "values".

    Returns {name: mapping}; JSON-able.
    """
    rng = np.random.default_rng(seed)
    out = {}
    for name, (values, groups) in samples.items():
        dens, edges = (np.asarray(a, dtype=np.float64) for a in reference[name])
        v = np.asarray(values, dtype=np.float64)
        g = np.asarray(groups)
        seeds, code = np.unique(g, return_inverse=True)
        by_packing = bootstrap.resample_packings(seeds.size, min_packings)
        l1 = l1_distance(_density_on(v, None, edges), dens, edges)
        reps = np.empty(int(n_bootstrap))
        if by_packing:
            counts, sizes = _packing_counts(v, code, seeds.size, edges)
        for b in range(int(n_bootstrap)):
            if by_packing:
                mult = np.bincount(rng.integers(0, seeds.size, seeds.size), minlength=seeds.size)
                dens_b = _density_from_counts(mult @ counts, int(mult @ sizes), edges)
            else:
                mult = np.bincount(rng.integers(0, v.size, v.size), minlength=v.size).astype(
                    np.float64
                )
                dens_b = _density_on(v, mult, edges)
            reps[b] = l1_distance(dens_b, dens, edges)
        floor = (
            noise.noise_floor(v, edges, groups=g, rng=np.random.default_rng(seed))
            if seeds.size >= 2
            else None
        )
        out[name] = {
            "l1": l1,
            "ci95": [float(np.percentile(reps, 2.5)), float(np.percentile(reps, 97.5))]
            if n_bootstrap >= 20
            else None,
            "noise_floor": None if floor is None else floor.value,
            "noise_upper": None if floor is None else floor.upper,
            "noise_floor_splits": None if floor is None else floor.n_splits,
            "n": int(v.size),
            "resampled": "packings" if by_packing else "values",
        }
    return out


def force_components(anisotropic: bool) -> tuple[str, ...]:
    """The Cartesian force components a loading is compared in: ``("x",)`` for an isotropic
    one (the paper's P_x; x and y are equivalent), ``("x", "y")`` away from isotropy (the
    loading tells them apart). The one rule of the figures and the report."""
    return ("x", "y") if anisotropic else ("x",)


def per_force_name(component: str) -> str:
    r"""The name of the density of a force component in units of the mean contact force,
    :math:`f_c/\langle f\rangle`: ``"P_fx"`` or ``"P_fy"``. ``P_x`` is kept for the paper's
    :math:`f_x/\langle f_x\rangle` (fig. 1's inset at isotropy, the DEM's ``histograms``):
    one name per normalisation."""
    if component not in ("x", "y"):
        raise ValueError(f"component = {component!r}: need 'x' or 'y'")
    return f"P_f{component}"


def component_of(name: str) -> str | None:
    """The component ("x" or "y") of a :func:`per_force_name`, None for any other name."""
    return name[3:] if name in ("P_fx", "P_fy") else None


def dem_shape_samples(
    grains, contacts, components: Sequence[str] = ("x",)
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The DEM values whose densities the theory predicts, in the theory's units, with the
    packing (seed) of each: {name: (values (N,), seeds (N,))}.

    ``P_f``: f/<f> and, per force component ``c`` of ``components``
    (:func:`force_components`), ``P_fc`` (:func:`per_force_name`): f_c/<f> (the same mean force)
    over the unique
    contact rows of non-rattler interior grains (each force-bearing contact once); ``P_s``: s
    and ``P_t``: t/<t> over the interior non-rattlers. Order: P_f, P_fx, P_s, P_t, then any
    further component (P_fy), the order in which :func:`shape_distances` draws its bootstrap
    replicates. Tables: :func:`edwards.formats.tables.read_tables`.
    """
    from .ensemble import force_rows

    rows = force_rows(grains, contacts)
    f = contacts["force"].to_numpy(np.float64)[rows]
    cseed = contacts["seed"].to_numpy()[rows]
    nr = ~grains["rattler"].to_numpy(bool)
    s = grains["s"].to_numpy(np.float64)[nr]
    t = grains["t"].to_numpy(np.float64)[nr]
    gseed = grains["seed"].to_numpy()[nr]
    mf = f.mean() if f.size else 1.0
    mt = t.mean() if t.size else 1.0
    comp = {
        per_force_name(c): (contacts[f"f_{c}"].to_numpy(np.float64)[rows] / mf, cseed)
        for c in components
    }
    return _paper_order({"P_f": (f / mf, cseed), **comp, "P_s": (s, gseed), "P_t": (t / mt, gseed)})


def _paper_order(d: dict) -> dict:
    """P_f, P_fx, P_s, P_t first (those present), then the rest in their order."""
    first = [k for k in DRAW_ORDER if k in d]
    return {k: d[k] for k in first + [k for k in d if k not in first]}


def theory_shape_densities(
    result, components: Sequence[str] = ("x",)
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """P_f (f/<f>), per force component ``c`` of ``components`` P_fc (f_c/<f>,
    :func:`theory_component_density`), P_s, P_t (t/<t>) of a
    :class:`edwards.transport.TheoryResult`: {name: (density (B,), edges (B+1,))}."""
    return _paper_order(
        {
            **{per_force_name(c): theory_component_density(result, c) for c in components},
            **theory_densities(result),
        }
    )


def theory_component_density(result, component: str) -> tuple[np.ndarray, np.ndarray]:
    r"""Density of the force component ``"x"`` (:math:`f|\cos\theta|`) or ``"y"``
    (:math:`f|\sin\theta|`) of a theory solution, in units of :math:`\langle f\rangle`:
    ``(density (n_x,), edges (n_x+1,))`` on the file's ``fx_edges``.

    ``x``: the file's ``P_fx``. ``y``: the file's ``P_fy`` if it has one, else derived from
    ``P_ftheta`` (n_f, n_phi) (density per unit f per radian of the full angle, folded bin
    mass / (4 dphi df)): each cell's mass spread uniformly over :data:`SUBCELLS` x
    :data:`SUBCELLS` points and histogrammed as :math:`f \sin\phi`. Normalised like
    ``P_fx``: total weight 1, mass beyond the grid omitted.
    """
    if component == "x":
        return np.asarray(result.P_fx, float), np.asarray(result.fx_edges, float)
    if component != "y":
        raise ValueError(f"component = {component!r}: need 'x' or 'y'")
    if getattr(result, "P_fy", None) is not None:
        edges = getattr(result, "fy_edges", None)
        return np.asarray(result.P_fy, float), np.asarray(
            result.fx_edges if edges is None else edges, float
        )
    return derived_component_density(
        result.P_ftheta, result.f_edges, result.phi_edges, result.fx_edges, np.sin
    )


def derived_component_density(
    P_ftheta, f_edges, phi_edges, edges, trig
) -> tuple[np.ndarray, np.ndarray]:
    r"""Density of :math:`f\,\mathrm{trig}(\phi)` from the folded joint density ``P_ftheta``
    (n_f, n_phi) on ``f_edges`` (n_f+1,), ``phi_edges`` (n_phi+1,) (radians in
    [0, pi/2]), histogrammed on ``edges``; ``trig``: ``np.cos`` (x) or ``np.sin`` (y)."""
    P = np.asarray(P_ftheta, float)
    fe, pe, e = (np.asarray(a, float) for a in (f_edges, phi_edges, edges))
    mass = 4.0 * np.outer(np.diff(fe), np.diff(pe)) * P  # folded bin masses
    u = (np.arange(SUBCELLS) + 0.5) / SUBCELLS
    f = (fe[:-1, None] + np.diff(fe)[:, None] * u[None, :]).ravel()
    phi = (pe[:-1, None] + np.diff(pe)[:, None] * u[None, :]).ravel()
    comp = f[:, None] * trig(phi)[None, :]
    w = np.repeat(np.repeat(mass, SUBCELLS, axis=0), SUBCELLS, axis=1) / SUBCELLS**2
    h, _ = np.histogram(comp.ravel(), bins=e, weights=w.ravel())
    return h / np.diff(e), e
