r"""The force network ensemble's numbers per coordination number, with the study's estimators.

Snapshot j of every packing (the same chain and sweep: the packings' chains are independent)
makes one *member* of the ensemble of the scene: the loads of every kept non-rattler of every
packing, pooled exactly as the DEM's tables pool them. Each member is fitted with the study's
estimators (:func:`edwards.stats.fits.fit_all`: sd(s), the form's :math:`\sigma`,
:math:`\beta` by every estimator; :func:`edwards.stats.ensemble.pf_features`: P_f(0), the
peak, the tail) per population Z of the interior non-rattlers and over all of them. The FNE's
value of a quantity is its mean over members; beside it the members' standard deviation (the
yardstick "is the DEM a typical member") and the Monte Carlo error of the mean
(:func:`edwards.fne.diagnostics.summary` over the members arranged by chain: integrated
autocorrelation, split-R-hat, ESS).

The analytic centre of every packing's polytope (the maximiser of :math:`\sum_m \ln f_m`,
another point measure on the same set of force states) is fitted the same way, as one member
(``centre``): the yardstick asks whether the test tells it from the flat measure. Every
member's value is kept (``members``) so that a consumer can measure the correlations between
populations (they share one network).

The polytope's freedom: per network contact the force's sd over the kept sweeps against its
mean (:math:`\overline{\mathrm{sd}(f)}/\bar f`), per grain the sd of t over the snapshots
against the population's :math:`\langle t\rangle_Z`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..stats import fits
from ..stats.ensemble import pf_features
from . import diagnostics
from .chains import FNERun

#: (key, fits group, estimator) of every per-Z quantity.
QUANTITIES = (
    ("sd_s", "sigma", "sd"),
    ("sigma", "sigma", "mle"),
    ("beta_lsq_log", "beta", "lsq_log"),
    ("beta_mle", "beta", "mle"),
    ("beta_moments", "beta", "moments"),
)
PF_FEATURES = ("p0", "peak", "tail_slope")
#: Fewest grains of a population per member for its numbers.
MIN_GRAINS = 20


def _pooled(runs: Sequence[FNERun], part: str = "snapshots"):
    """(z (G,), w_x (S, G), w_y (S, G), pf (S, P)) of the kept non-rattlers of every run, of
    its snapshots (``part="snapshots"``) or of its analytic centre (``"centre"``, S = 1)."""
    n = {getattr(r, part)["w_x"].shape[0] for r in runs}
    if len(n) != 1:
        raise ValueError(
            f"the packings' FNE files hold different numbers of snapshots {n}: "
            f"sample them with the same settings"
        )
    keep = [~r.grains["rattler"] for r in runs]
    z = np.concatenate([r.grains["z"][k] for r, k in zip(runs, keep)])
    wx = np.concatenate([getattr(r, part)["w_x"][:, k] for r, k in zip(runs, keep)], axis=1)
    wy = np.concatenate([getattr(r, part)["w_y"][:, k] for r, k in zip(runs, keep)], axis=1)
    pf = np.concatenate([getattr(r, part)["pf_force"] for r in runs], axis=1)
    return z, wx, wy, pf


def member_values(z, w_x, w_y, pf) -> dict[str, np.ndarray]:
    """{"<quantity>_<population>": (S,)} of every member (module docstring)."""
    t = w_x + w_y
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (w_x - w_y) / t
    pops = [("all", np.ones(z.size, bool))] + [
        (str(int(v)), z == v) for v in np.unique(z) if np.count_nonzero(z == v) >= MIN_GRAINS
    ]
    out = {}
    for name, m in pops:
        fitted = [fits.fit_all(s[j, m], t[j, m]) for j in range(t.shape[0])]
        for key, group, est in QUANTITIES:
            out[f"{key}_{name}"] = np.array([f[group][est].value for f in fitted])
    feats = [pf_features(pf[j]) for j in range(pf.shape[0])]
    for key in PF_FEATURES:
        out[f"pf_{key}"] = np.array([f[key] for f in feats])
    return out


def _by_chain(x, chain) -> np.ndarray:
    """(n_chains, n) from a series ordered by chain (equal lengths, as the sampler writes)."""
    ids = np.unique(chain)
    return np.stack([x[chain == c] for c in ids])


def freedom(runs: Sequence[FNERun]) -> dict:
    """The polytope's freedom (module docstring), overall and per Z."""
    contact = [float(np.mean(r.contact_sd) / np.mean(r.contact_mean)) for r in runs]
    z, wx, wy, _ = _pooled(runs)
    t = wx + wy
    sd_t = t.std(axis=0, ddof=1) if t.shape[0] > 1 else np.zeros(t.shape[1])
    per_z = {
        str(int(v)): float(np.mean(sd_t[z == v]) / np.mean(t[:, z == v]))
        for v in np.unique(z)
        if np.count_nonzero(z == v) >= MIN_GRAINS
    }
    return {
        "contact_sd_over_mean": float(np.mean(contact)),
        "contact_sd_over_mean_per_packing": contact,
        "grain_sd_t_over_mean_t": float(np.mean(sd_t) / np.mean(t)),
        "grain_sd_t_over_mean_t_by_z": per_z,
    }


def summarise(runs: Sequence[FNERun], seeds: Sequence[int]) -> dict:
    """The JSON-able summary of the scene's FNE: per quantity and population the members'
    mean, sd, Monte Carlo error, tau_int (snapshots), split R-hat, ESS and the mean of each
    chain's members (``by_chain``, in the order of ``chain_starts``: where chain c of every
    packing started); every member's value (``members``: name -> (S,) list, members ordered
    by chain, then sweep); the analytic centre's values (``centre``: name -> value; None
    when a packing's file does not hold its centre); the freedom; per packing the network,
    the cost by phase and the traced scalars' convergence."""
    z, wx, wy, pf = _pooled(runs)
    chain = runs[0].snapshots["chain"]
    values = member_values(z, wx, wy, pf)
    numbers = {}
    for name, x in values.items():
        if np.all(np.isfinite(x)):
            numbers[name] = (
                diagnostics.summary(_by_chain(x, chain))
                if np.unique(chain).size > 1 and x.size >= 4
                else {"mean": float(x.mean()), "sd": 0.0, "mc_error": 0.0}
            )
            # the members' mean of each chain (chains ordered as ``chain_starts``)
            numbers[name]["by_chain"] = [float(v) for v in _by_chain(x, chain).mean(axis=1)]
    centre = None
    if all(r.centre for r in runs):
        centre = {
            name: float(v[0]) if np.isfinite(v[0]) else None
            for name, v in member_values(*_pooled(runs, "centre")).items()
        }
    packings = [
        {
            "seed": int(s),
            "network": r.network,
            "seconds": r.timings,
            "starts": r.starts,
            "convergence": r.diagnostics,
        }
        for s, r in zip(seeds, runs)
    ]
    st = runs[0].settings
    return {
        "n_packings": len(runs),
        "seeds": [int(s) for s in seeds],
        "n_members": int(wx.shape[0]),
        "chain_starts": [str(v) for v in runs[0].starts],
        "settings": {
            "n_chains": st.n_chains,
            "n_sweeps": st.n_sweeps,
            "burn_in": st.burn_in,
            "thin": st.thin,
            "move": st.move,
        },
        "numbers": numbers,
        "members": {name: [float(v) for v in values[name]] for name in numbers},
        "centre": centre,
        # the largest Newton decrement a packing's centre was left at (None: no centre)
        "centre_decrement": (
            max(float(r.centre.get("decrement", [np.nan])[0]) for r in runs) if centre else None
        ),
        "freedom": freedom(runs),
        "packings": packings,
    }
