"""The force density used inside the iteration: the histogram's own where the data are, a tail
model beyond them; analytic starts."""

from __future__ import annotations

import numpy as np


#: Effective samples (:math:`h^2/h_2`) a bin needs, with twice as many in the tail from it on,
#: to be pure data in a force-table column (:func:`data_weight`); beyond, ln P is the tail
#: model, with a continuous hand-over across the thin bins between.
TAIL_N_MIN = 50.0
#: Width (in units of the mean force) of the stretch of data before the data's end on which the
#: tail model is fitted.
TAIL_WIDTH = 2.0
#: Cloud-in-cell averages of :math:`\ln(\Delta f/f)` over the deposit kernels of bins 0 and 1
#: (bin 0: weight 1 on [0, 1/2] and 3/2 - u on [1/2, 3/2]; bin 1: the triangle of half-width 1
#: about u = 3/2; u = f/Delta f): :func:`log_singular_start`.
CIC_LOG_MEAN = (0.9572083558083218, -0.36446864629337156)
#: ln 3 = ln(c_1/c_0), the log ratio of the first two bin centres.
LN3 = float(np.log(3.0))


def data_weight(neff, n_min: float = TAIL_N_MIN) -> np.ndarray:
    r"""Weight (n_f,) of the histogram in each bin's ln P, in [0, 1]: 1 inside the data, 0
    beyond, continuous in the sample weights (a hard data end would make the iteration's map
    jump and hold it on a cycle). With :math:`N_j` the effective samples in bins
    :math:`\ge j` and :math:`n_j` those of bin j,
    :math:`\omega_j = \mathrm{clip}(N_j/n_\min - 1, 0, 1)\,\mathrm{clip}(n_j/n_\min, 0, 1)`:
    every bin with at least ``n_min`` samples and at least ``2 n_min`` in the tail from it on
    is pure data."""
    neff = np.asarray(neff, dtype=np.float64)
    tail = np.cumsum(neff[::-1])[::-1]
    return np.clip(tail / n_min - 1.0, 0.0, 1.0) * np.clip(neff / n_min, 0.0, 1.0)


def data_end(neff, n_min: float = TAIL_N_MIN) -> int:
    """Index of the last bin that is pure data (:func:`data_weight` = 1 there and in every bin
    before it); -1 when the first bin is not."""
    thin = np.flatnonzero(data_weight(neff, n_min) < 1.0)
    return int(thin[0]) - 1 if thin.size else int(np.asarray(neff).size) - 1


def _tail_line(logp, neff, omega, centres, tail_width, min_slope):
    r"""(intercept, slope) of the tail model: the least-squares line of ln P on the data bins,
    weighted by n_eff, the data weight and a triangular window of ``tail_width`` ending at the
    data's effective end :math:`c_0 + (\sum_j \omega_j - 1)\Delta f` (all continuous in the
    sample weights); the slope at most ``min_slope``. None without two bins of data."""
    if np.count_nonzero(omega > 0) < 2:
        return None
    df = centres[1] - centres[0]
    c_end = centres[0] + (omega.sum() - 1.0) * df
    w = neff * omega * np.clip(1.0 - (c_end - centres) / tail_width, 0.0, 1.0)
    w[omega <= 0] = 0.0
    if np.count_nonzero(w) < 2:
        return None
    x, y = centres[w > 0], logp[w > 0]
    w = w[w > 0]
    xm, ym = np.sum(w * x) / np.sum(w), np.sum(w * y) / np.sum(w)
    m = np.sum(w * (x - xm) * (y - ym)) / max(np.sum(w * (x - xm) ** 2), 1e-300)
    if m > min_slope:  # keep the tail normalisable: refit the intercept at the bound
        m = min_slope
    return ym - m * xm, float(m)


def log_singular_start(lp, omega) -> np.ndarray:
    r"""ln P at the first two bin centres as the point values of a log-singular start,
    :math:`P(f) = a + b \ln(\Delta f/f)` on :math:`[0, c_1]` (:math:`c_j = (j + 1/2)\Delta f`).

    ``lp`` (n_f,) ln P of a column at the bin centres as the histogram gives it: the
    cloud-in-cell kernel averages :math:`\hat p_j` of P, not its point values. Where the
    data fall towards larger f (:math:`\hat p_0 > \hat p_1`), (a, b) solve
    :math:`\hat p_j = a + b\, m_j` (j = 0, 1) with :math:`m_j` the kernels' averages of
    :math:`\ln(\Delta f/f)` (:data:`CIC_LOG_MEAN`), and ln P at :math:`c_0, c_1` becomes
    the model's point values, blended in by the smaller data weight of the two bins
    (``omega`` (n_f,), :func:`data_weight`). The kernels then read P below :math:`c_1` as
    the same curve through the two point values, :math:`P(c_1) + b\ln(c_1/f)` with
    :math:`b = (P(c_0) - P(c_1))/\ln 3` (``kernels._interp_logp``): a P_f with an
    integrable log singularity at f -> 0 (the theory by Z: Z = 3 grains with nearly
    collinear contacts, ``docs/theory-numerics.md``), with :math:`f\,\partial_f \ln P \to 0`.
    Where the data rise or are flat (b <= 0), ``lp`` is unchanged and the kernels read it flat
    below :math:`c_0`. Continuous in the data (b = 0 is the identity). Returns a copy."""
    out = np.array(lp, dtype=np.float64)
    if out.size < 2:
        return out
    p0, p1 = np.exp(out[0]), np.exp(out[1])
    b = (p0 - p1) / (CIC_LOG_MEAN[0] - CIC_LOG_MEAN[1])
    if not b > 0:
        return out
    a = p0 - b * CIC_LOG_MEAN[0]
    point = np.log(np.maximum([a + b * np.log(2.0), a - b * np.log(1.5)], 1e-300))
    w = float(np.clip(min(omega[0], omega[1]), 0.0, 1.0))
    out[:2] = out[:2] + w * (point - out[:2])
    return out


def column_log_density(
    h,
    h2,
    df: float,
    n_min: float = TAIL_N_MIN,
    tail_width: float = TAIL_WIDTH,
    min_slope: float = -0.1,
):
    r"""ln P at the ``n_f`` bin centres of one force-table column and its tail slope.

    ``h`` (n_f,) cloud-in-cell masses of f/<f>, ``h2`` their sums of squared weights. Inside
    the data (:func:`data_weight` = 1) ln P is the histogram's own,
    :math:`\ln(h_j / (\sum h\, \Delta f))`, untouched by any model; beyond them it is the tail
    model :math:`c + m f` (:func:`_tail_line`), with a continuous hand-over
    :math:`\omega \ln p + (1 - \omega)(c + m f)` across the thin bins between. At the first
    two centres a density that falls from f = 0 gives the point values of a log-singular
    start instead of the kernel averages (:func:`log_singular_start`). A column
    without two bins of data is None. Returns ``(logp (n_f,), slope)`` or None."""
    h = np.asarray(h, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        neff = np.where(h2 > 0, h**2 / np.where(h2 > 0, h2, 1.0), 0.0)
    omega = data_weight(neff, n_min)
    if h.sum() <= 0:
        return None
    centres = (np.arange(h.size) + 0.5) * df
    with np.errstate(divide="ignore"):
        lp_data = np.where(h > 0, np.log(np.where(h > 0, h, 1.0) / (h.sum() * df)), 0.0)
    line = _tail_line(lp_data, neff, omega, centres, tail_width, min_slope)
    if line is None:
        return None
    model = line[0] + line[1] * centres
    lp = np.where(omega > 0, omega * lp_data + (1.0 - omega) * model, model)
    return log_singular_start(lp, omega), line[1]


def smooth_log_density(
    hist,
    hist_sq,
    df: float,
    n_min: float = TAIL_N_MIN,
    tail_width: float = TAIL_WIDTH,
    min_slope: float = -0.1,
    pool: bool = False,
):
    r"""The log force density the iteration feeds back, per folded-angle column: (n_phi, n_f).

    ``hist`` (n_f, n_phi) weighted cloud-in-cell bin masses, ``hist_sq`` the sums of squared
    weights. Each column (with ``pool``: the columns summed, one density for every angle) is
    :func:`column_log_density`: the histogram's own density where the data are (no model
    blended in), a log-linear tail beyond them, handed over continuously; a column without data
    takes the pooled one,
    and without any data the exponential :math:`\ln P = -f`. Between bin centres the kernels
    interpolate ln P linearly from the second centre on; below it, P is the log-singular curve
    of :func:`log_singular_start` where the first two centres fall, else ln P is linear to the
    first centre and flat below it (``kernels._interp_logp``). :math:`\partial_f \ln P` is
    exact (``kernels._dlogp``). Returns ``(logp (n_phi, n_f), slope (n_phi,))``; the slope continues
    ``logp`` beyond the grid.
    """
    hist = np.asarray(hist, dtype=np.float64)
    hist_sq = np.asarray(hist_sq, dtype=np.float64)
    nf, nphi = hist.shape
    centres = (np.arange(nf) + 0.5) * df
    pooled = column_log_density(
        hist.sum(axis=1), hist_sq.sum(axis=1), df, n_min, tail_width, min_slope
    )
    if pooled is None:
        pooled = (-centres, -1.0)
    logp, slope = np.empty((nphi, nf)), np.empty(nphi)
    for p in range(nphi):
        col = (
            pooled
            if pool
            else column_log_density(hist[:, p], hist_sq[:, p], df, n_min, tail_width, min_slope)
        )
        logp[p], slope[p] = col if col is not None else pooled
    return logp, slope


def _analytic_logp(kind: str, nphi: int, df: float, nf: int):
    centres = (np.arange(nf) + 0.5) * df
    if kind == "exponential":
        row, sl = -centres, -1.0
    elif kind == "gamma2":
        row, sl = np.log(4 * centres) - 2 * centres, -2.0
    else:
        raise ValueError(f"initial = {kind!r}: analytic starts are 'exponential', 'gamma2'")
    return np.tile(row, (nphi, 1)), np.full(nphi, sl)
