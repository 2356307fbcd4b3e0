r"""Anisotropic loadings of the transport solve: attainable range, multiplier, relaxation,
the sampling floor, and target ratios measured on the DEM tables.

A target :math:`R = \langle w_x\rangle/\langle w_y\rangle \ne 1` is met with multipliers of
opposite sign :math:`\lambda = \mu(1, -R)` (eq. 3; the scaling identity
:math:`\lambda\cdot\langle w\rangle = 0` holds by construction), :math:`\mu` found by root
finding at every iteration (:func:`multiplier`). Three things keep the anisotropic iteration
convergent (diagnosis with numbers in ``perf/bench_transport_aniso.md``):

* the cloud-in-cell histogram of the iteration fades a contact out over the grid's last bin
  (``kernels._accumulate``, ``fade_edge``) instead of dropping it at once: at R = 1.5 the
  force tail is heavy enough that contacts cross the edge every step, and the jump held the
  paper-size full solve on a period-2 cycle of :math:`\mu` (-0.4536 / -0.4577, L1 change
  1.5e-3 for 170 iterations);
* the log force density is relaxed, :math:`(1-\alpha)\ln P_\text{used} + \alpha\ln
  P_\text{new}` (:func:`relax`), :math:`\alpha` starting at :data:`RELAXATION` and shrunk
  (:func:`next_relaxation`) after every step that did not reduce the L1 change (a genuine
  period-2 oscillation remains e.g. at R = 0.67 on a 60 deg fabric, 2,000 x 32);
* the stop also accepts an L1 change below :data:`FLOOR_FRACTION` of the sampling error of
  :math:`P_{f\theta}` (:func:`sampling_floor`): with small samples the map is only piecewise
  smooth and ends on bounded cycles far below that error.

The isotropic solve (mu = 0) uses none of these, so its numbers are those of earlier versions.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from .kernels import _gap, _gap_limits

#: Relaxation factor alpha of the first anisotropic step (1 = none), shrunk by
#: RELAXATION_SHRINK after every step that did not reduce the L1 change, down to RELAXATION_MIN.
RELAXATION = 1.0
RELAXATION_SHRINK = 0.7
RELAXATION_MIN = 0.25


def next_relaxation(alpha: float) -> float:
    """The relaxation factor after a step that did not reduce the change."""
    return max(RELAXATION_MIN, RELAXATION_SHRINK * alpha)


def check_relaxation(relaxation: float) -> None:
    if not (np.isfinite(relaxation) and 0 < relaxation <= 1):
        raise ValueError(f"relaxation = {relaxation!r}: need 0 < relaxation <= 1")


def attainable_range(t, u, rs) -> tuple[float, float]:
    r"""The open interval of ratios :math:`\langle w_x\rangle/\langle w_y\rangle` that the load
    samples ``t``, ``u`` (F, L) of fabrics with ray s values ``rs`` (F, 2) can reach: each
    fabric's weight concentrated on its smallest (largest) sampled :math:`w_x/w_y`
    (:math:`\mu \to \pm\infty`). Returns ``(lo, hi)``; bisection on the sign of the limits of
    :math:`\langle w_x - R w_y\rangle`."""

    def reachable(R):  # R lies inside the range iff the gap changes sign over mu
        ghi, glo = _gap_limits(t, u, rs, float(R))
        return ghi > 0 > glo

    def edge(inside, outside):
        for _ in range(60):
            mid = np.sqrt(inside * outside)
            inside, outside = (mid, outside) if reachable(mid) else (inside, mid)
        return inside

    out_lo, out_hi = 1.0, 1.0
    while reachable(out_lo) and out_lo > 1e-12:
        out_lo /= 2
    while reachable(out_hi) and out_hi < 1e12:
        out_hi *= 2
    return edge(1.0, out_lo), edge(1.0, out_hi)


def check_attainable(t, u, rs, ratio: float) -> None:
    """``ValueError`` naming ``ratio`` and the attainable range if the samples cannot reach it."""
    ghi, glo = _gap_limits(t, u, rs, float(ratio))
    if not (ghi > 0 > glo):
        lo, hi = attainable_range(t, u, rs)
        raise ValueError(
            f"loading ratio = {float(ratio)!r}: not attainable with these fabrics "
            f"and load samples (attainable <w_x>/<w_y> in ({lo:.4g}, {hi:.4g}))"
        )


def multiplier(base, t, u, rs, ratio: float, mu: float) -> float:
    r"""The multiplier :math:`\mu` with :math:`\langle w_x - R w_y\rangle = 0` under
    :math:`\lambda = \mu(1, -R)` and log load factor ``base`` (F, L): bracket from the previous
    ``mu``, then ``brentq``."""
    R = float(ratio)

    def gfun(m):
        return _gap(base, t, u, rs, m, R)

    g0 = gfun(mu)
    step = max(0.05, abs(mu) * 0.2)
    lo_, hi_ = mu, mu
    if g0 > 0:  # need larger mu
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
    return optimize.brentq(gfun, lo_, hi_, xtol=1e-12, rtol=1e-10) if lo_ != hi_ else mu


def relax(logp_used, slope_used, logp_new, slope_new, alpha: float):
    """The relaxed log density (n_phi, n_f) and tail slopes (n_phi,) for the next step."""
    if alpha == 1.0:
        return logp_new, slope_new
    return (
        (1 - alpha) * logp_used + alpha * logp_new,
        (1 - alpha) * slope_used + alpha * slope_new,
    )


# ------------------------------------------------------------------ loadings from the DEM tables
#: The ``ratio`` of a loading whose target is measured on the scene's DEM tables.
FROM_TABLES = "from_tables"


def dem_load_ratio(grains) -> dict:
    r"""The DEM's :math:`\langle w_x\rangle/\langle w_y\rangle` from a grains table.

    ``grains``: a tables-format grains frame (columns ``z``, ``rattler``, ``w_x``, ``w_y``; the
    tables hold the interior grains only). Returns ``ratio`` -- the ratio of the means of
    ``w_x`` and ``w_y`` over the non-rattler grains of every Z (the population of the paper's
    :math:`P_s` figure), ``ratio_z4`` -- the same over the Z = 4 non-rattlers (NaN if there
    are none), and the two population sizes ``n``, ``n_z4``. ``ValueError`` if the population
    is empty or its mean ``w_y`` is not positive.
    """
    ratt = np.asarray(grains["rattler"], dtype=bool)
    z = np.asarray(grains["z"], dtype=np.int64)
    wx = np.asarray(grains["w_x"], dtype=np.float64)
    wy = np.asarray(grains["w_y"], dtype=np.float64)
    out = {}
    for key, m in (("", ~ratt), ("_z4", ~ratt & (z == 4))):
        n = int(m.sum())
        mx, my = (float(wx[m].mean()), float(wy[m].mean())) if n else (np.nan, np.nan)
        if not key and not (n and np.isfinite(mx) and np.isfinite(my) and my > 0 and mx > 0):
            raise ValueError(
                f"DEM tables: {n} interior non-rattler grain(s) with mean w_x = "
                f"{mx!r}, mean w_y = {my!r}: no <w_x>/<w_y> to take the loading from"
            )
        out[f"ratio{key}"] = mx / my if n and my > 0 else float("nan")
        out[f"n{key}"] = n
    return out


def read_dem_load_ratio(path) -> dict:
    """:func:`dem_load_ratio` of an ``ensemble.h5`` tables file (checked reader; errors name
    the file)."""
    from ..formats.tables import read_tables

    grains, _ = read_tables(path)
    try:
        return dem_load_ratio(grains)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


# --------------------------------------------------------------------- the sampling floor
#: An anisotropic solve also stops when the L1 change is below this fraction of the sampling
#: error of the P_ftheta bin masses (:func:`sampling_floor`).
FLOOR_FRACTION = 0.05


def sampling_floor(hcic, hsq) -> float:
    r"""The L1 scale of the sampling error of the (n_f, n_phi) bin masses ``hcic`` (sums of
    weights; ``hsq``: sums of squared weights): :math:`\sum_b \sqrt{h_{2,b}} / \sum_b h_b`,
    the sum of the bins' standard errors relative to the total mass.

    With fixed load samples the iteration is a deterministic map, but its tail estimate is
    only piecewise smooth in the weights; at small samples the anisotropic iteration ends on a
    bounded cycle (smoke scene, 256 fabrics x 16 loads, R = 1.5, full: period 3, L1 change
    2e-3 to 5e-3, sigma fixed to 4 digits) far below this error (0.135 there; 0.004-0.008 at
    20,000 x 128), so a stricter stop would measure the cycle, not the answer.
    """
    tot = float(np.sum(hcic))
    return float(np.sum(np.sqrt(hsq)) / tot) if tot > 0 else float("inf")
