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
    if m > min_slope:   # keep the tail normalisable: refit the intercept at the bound
        m = min_slope
    return ym - m * xm, float(m)


def column_log_density(h, h2, df: float, n_min: float = TAIL_N_MIN,
                       tail_width: float = TAIL_WIDTH, min_slope: float = -0.1):
    r"""ln P at the ``n_f`` bin centres of one force-table column and its tail slope.

    ``h`` (n_f,) cloud-in-cell masses of f/<f>, ``h2`` their sums of squared weights. Inside
    the data (:func:`data_weight` = 1) ln P is the histogram's own,
    :math:`\ln(h_j / (\sum h\, \Delta f))`, untouched by any model; beyond them it is the tail
    model :math:`c + m f` (:func:`_tail_line`), with a continuous hand-over
    :math:`\omega \ln p + (1 - \omega)(c + m f)` across the thin bins between. A column
    without two bins of data is None. Returns ``(logp (n_f,), slope)`` or None."""
    h = np.asarray(h, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        neff = np.where(h2 > 0, h ** 2 / np.where(h2 > 0, h2, 1.0), 0.0)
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
    return np.where(omega > 0, omega * lp_data + (1.0 - omega) * model, model), line[1]


def smooth_log_density(hist, hist_sq, df: float, n_min: float = TAIL_N_MIN,
                       tail_width: float = TAIL_WIDTH, min_slope: float = -0.1,
                       pool: bool = False):
    r"""The log force density the iteration feeds back, per folded-angle column: (n_phi, n_f).

    ``hist`` (n_f, n_phi) weighted cloud-in-cell bin masses, ``hist_sq`` the sums of squared
    weights. Each column (with ``pool``: the columns summed, one density for every angle) is
    :func:`column_log_density`: the histogram's own density where the data are (no model
    blended in), a log-linear tail beyond them, handed over continuously; a column without data takes the pooled one,
    and without any data the exponential :math:`\ln P = -f`. Between bin centres the kernels
    interpolate ln P linearly (``kernels._interp_logp``; flat below the first centre), so :math:`\partial_f \ln P` is exact and piecewise constant
    (``kernels._dlogp``). Returns ``(logp (n_phi, n_f), slope (n_phi,))``; the slope continues
    ``logp`` beyond the grid.
    """
    hist = np.asarray(hist, dtype=np.float64)
    hist_sq = np.asarray(hist_sq, dtype=np.float64)
    nf, nphi = hist.shape
    centres = (np.arange(nf) + 0.5) * df
    pooled = column_log_density(hist.sum(axis=1), hist_sq.sum(axis=1), df, n_min, tail_width,
                                min_slope)
    if pooled is None:
        pooled = (-centres, -1.0)
    logp, slope = np.empty((nphi, nf)), np.empty(nphi)
    for p in range(nphi):
        col = pooled if pool else column_log_density(hist[:, p], hist_sq[:, p], df, n_min,
                                                     tail_width, min_slope)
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
