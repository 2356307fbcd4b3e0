"""The force density used inside the iteration: tail smoothing in the log domain, analytic starts."""

from __future__ import annotations

import numpy as np


def smooth_log_density(hist, hist_sq, df: float, n_blend: float = 10.0, f_fit_min: float = 1.0,
                       min_slope: float = -0.1):
    r"""Log force density per folded-angle column with an exponential far tail: (n_phi, n_f).

    ``hist`` (n_f, n_phi) weighted bin masses, ``hist_sq`` the sums of squared weights (so
    :math:`n_\mathrm{eff} = h^2/h_2` per bin). Per column: :math:`p_j` = density of
    :math:`f/\langle f\rangle`; a weighted (by :math:`n_\mathrm{eff}`) least-squares line
    :math:`\ln p = c + m f` on the populated bins with :math:`f \ge` ``f_fit_min``
    (:math:`m \le` ``min_slope``); then
    :math:`p \leftarrow (n_\mathrm{eff} p + n_b e^{c + m f})/(n_\mathrm{eff} + n_b)`, continuous in
    the weights, so empty bins take the fit and never give :math:`-\infty`. Returns
    ``(logp (n_phi, n_f), slope (n_phi,))``; the slope continues ``logp`` beyond the grid.
    """
    hist = np.asarray(hist, dtype=np.float64)
    nf, nphi = hist.shape
    centres = (np.arange(nf) + 0.5) * df
    with np.errstate(divide="ignore", invalid="ignore"):
        neff = np.where(hist_sq > 0, hist ** 2 / np.where(hist_sq > 0, hist_sq, 1.0), 0.0)
    colmass = hist.sum(axis=0)
    tot = colmass.sum()
    logp = np.empty((nphi, nf))
    slope = np.empty(nphi)

    def _fit(h, ne):
        m = ne > 0
        sel = m & (centres >= f_fit_min)
        if sel.sum() < 2:
            sel = m
        if sel.sum() < 2:
            return None
        y = np.log(h[sel] / h.sum() / df)
        x = centres[sel]
        wts = ne[sel]
        X = np.stack([np.ones_like(x), x], axis=1) * np.sqrt(wts)[:, None]
        coef, *_ = np.linalg.lstsq(X, y * np.sqrt(wts), rcond=None)
        c, mslope = coef
        if mslope > min_slope:  # keep the tail normalisable: refit the intercept
            mslope = min_slope
            c = np.sum(wts * (y - mslope * x)) / np.sum(wts)
        return c, mslope

    pooled = _fit(hist.sum(axis=1), neff.sum(axis=1)) if tot > 0 else None
    if pooled is None:
        pooled = (0.0, -1.0)
    for p in range(nphi):
        h = hist[:, p]
        fit = _fit(h, neff[:, p]) if colmass[p] > 0 else None
        if fit is None:
            fit = pooled
        c, m = fit
        dens = h / colmass[p] / df if colmass[p] > 0 else np.zeros(nf)
        model = np.exp(np.clip(c + m * centres, -700, 700))
        blended = (neff[:, p] * dens + n_blend * model) / (neff[:, p] + n_blend)
        logp[p] = np.log(np.maximum(blended, 1e-300))
        slope[p] = m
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
