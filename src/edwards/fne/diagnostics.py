r"""Convergence diagnostics of several Markov chains of one scalar (numpy only).

- integrated autocorrelation time (in samples), Sokal's self-consistent window
  (:math:`W \ge c\,\tau`, c = :data:`WINDOW_C`) on the chains' mean autocorrelation:

  .. math::  \tau_\mathrm{int} = 1 + 2 \sum_{t=1}^{W} \rho(t);

- split-:math:`\hat R` (Gelman et al., *Bayesian Data Analysis*, 3rd ed., eq. 11.4): each chain
  split in halves, :math:`\hat R = \sqrt{\hat V / W}` with
  :math:`\hat V = \tfrac{n-1}{n} W + B/n`;
- effective sample size :math:`n_\mathrm{eff} = m\,n / \tau_\mathrm{int}` and the Monte Carlo
  error of the mean, the larger of :math:`\mathrm{sd}/\sqrt{n_\mathrm{eff}}` and the scatter
  of the m chain means, :math:`\mathrm{sd}(\bar x_c)/\sqrt m` (chains from different starts that
  have not met yet, :math:`\hat R > 1`, widen the error instead of hiding behind a short
  within-chain :math:`\tau`).

Shapes: ``x`` (m chains, n samples).
"""

from __future__ import annotations

import numpy as np

#: Sokal's window constant.
WINDOW_C = 5.0


def autocorrelation(x) -> np.ndarray:
    """Mean over chains of the normalised autocorrelation (n,) of each chain (FFT)."""
    x = np.atleast_2d(np.asarray(x, np.float64))
    n = x.shape[1]
    y = x - x.mean(axis=1, keepdims=True)
    fy = np.fft.rfft(y, n=2 * n, axis=1)
    ac = np.fft.irfft(fy * np.conj(fy), axis=1)[:, :n]
    var = ac[:, :1]
    ok = var[:, 0] > 0
    if not ok.any():
        return np.r_[1.0, np.zeros(n - 1)]
    return (ac[ok] / var[ok]).mean(axis=0)


def tau_int(x) -> float:
    """Integrated autocorrelation time in samples (>= 1; a constant series has 1)."""
    rho = autocorrelation(x)
    tau = 1.0 + 2.0 * np.cumsum(rho[1:])
    for w in range(1, tau.size + 1):
        if w >= WINDOW_C * tau[w - 1]:
            return float(max(tau[w - 1], 1.0))
    return float(max(tau[-1], 1.0)) if tau.size else 1.0


def split_rhat(x) -> float:
    """Split-R-hat of (m, n) chains (n >= 4); 1.0 when every half is constant and equal."""
    x = np.atleast_2d(np.asarray(x, np.float64))
    h = x.shape[1] // 2
    halves = np.concatenate([x[:, :h], x[:, x.shape[1] - h :]], axis=0)
    n = halves.shape[1]
    w = halves.var(axis=1, ddof=1).mean()
    b = n * halves.mean(axis=1).var(ddof=1)
    if w <= 0:
        return 1.0 if b <= 0 else float("inf")
    return float(np.sqrt(((n - 1) / n * w + b / n) / w))


def summary(x) -> dict:
    """mean, sd (over every sample), tau_int (samples), split R-hat, ESS and the Monte Carlo
    error of the mean of (m, n) chains."""
    x = np.atleast_2d(np.asarray(x, np.float64))
    tau = tau_int(x)
    ess = x.size / tau
    sd = float(x.std(ddof=1)) if x.size > 1 else 0.0
    between = float(x.mean(axis=1).std(ddof=1) / np.sqrt(x.shape[0])) if x.shape[0] > 1 else 0.0
    return {
        "mean": float(x.mean()),
        "sd": sd,
        "tau_int": tau,
        "rhat": split_rhat(x),
        "ess": float(ess),
        "mc_error": float(max(sd / np.sqrt(ess), between)),
    }
