r"""Does the DEM's contact-force distribution depend on the contact angle? The test that decides
whether the theory's force table :math:`P_{f\theta}` has angle columns.

Splitting the contact ends into ``n_phi`` folded-angle columns thins every column of the force
table the iteration feeds back; where the data show no angle dependence the columns add noise
and model nothing. :func:`angle_test` is Pearson's chi-squared test of independence of the
force bin and the angle column on the DEM's contacts, each once (:func:`contacts_once`;
:func:`scipy.stats.chi2_contingency`
on the contingency table of counts): force bins of ``f_width`` in units of the mean force,
the far tail merged into one bin so that every expected count is at least
:data:`MIN_EXPECTED`. The verdict is ``"angle-dependent"`` when ``p < ALPHA``, else
``"no angle dependence"``; the theory then models the angle (``pool_angles = False``) only in
the first case or at an anisotropic loading (where the theory's own fixed point depends on
the angle, :func:`pool_angles`).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from .stable_set import fold_angle

#: Significance level of the test.
ALPHA = 0.01
#: Fewest expected counts per cell of the contingency table (the far tail is merged).
MIN_EXPECTED = 5.0
#: Verdicts.
DEPENDENT, INDEPENDENT = "angle-dependent", "no angle dependence"


def contingency(forces, angles, n_phi: int = 9, f_width: float = 0.5) -> np.ndarray:
    """Counts (n_bins, n_phi) of contact ends by force bin (width ``f_width`` in units of the
    mean force) and folded-angle column (``n_phi`` columns on [0, pi/2]); the far-tail bins
    merged from the top until every expected count is at least :data:`MIN_EXPECTED`."""
    f = np.asarray(forces, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    if f.shape != a.shape or f.ndim != 1 or f.size == 0:
        raise ValueError(
            f"angle test: forces {f.shape} and angles {a.shape} must be equal non-empty 1-D arrays"
        )
    if not (np.all(np.isfinite(f)) and np.all(f >= 0) and np.all(np.isfinite(a))):
        raise ValueError("angle test: forces must be finite and >= 0, angles finite")
    if f.mean() <= 0:
        raise ValueError("angle test: every force is zero")
    fb = np.floor(f / f.mean() / f_width).astype(np.int64)
    pb = np.minimum((fold_angle(a) / (np.pi / 2 / n_phi)).astype(np.int64), n_phi - 1)
    table = np.zeros((int(fb.max()) + 1, int(n_phi)))
    np.add.at(table, (fb, pb), 1.0)
    col = table.sum(axis=0) / table.sum()
    while table.shape[0] > 1 and table[-1].sum() * col.min() < MIN_EXPECTED:
        table = np.vstack([table[:-2], table[-2:].sum(axis=0)])
    return table


def angle_test(forces, angles, n_phi: int = 9, f_width: float = 0.5, alpha: float = ALPHA) -> dict:
    """The chi-squared test of independence of force and angle (module docstring) on contact
    ends ``forces`` (M,) (any unit) and ``angles`` (M,) radians: {``statistic``, ``dof``,
    ``p``, ``alpha``, ``verdict``, ``n_contacts``, ``n_force_bins``, ``n_phi``}. Columns
    without any contact are dropped (they carry no information)."""
    table = contingency(forces, angles, n_phi, f_width)
    table = table[:, table.sum(axis=0) > 0]
    if table.shape[0] < 2 or table.shape[1] < 2:
        stat, p, dof = 0.0, 1.0, 0
    else:
        res = stats.chi2_contingency(table, correction=False)
        stat, p, dof = float(res.statistic), float(res.pvalue), int(res.dof)
    return {
        "statistic": stat,
        "dof": dof,
        "p": p,
        "alpha": float(alpha),
        "verdict": DEPENDENT if p < alpha else INDEPENDENT,
        "n_contacts": int(np.asarray(forces).size),
        "n_force_bins": int(table.shape[0]),
        "n_phi": int(n_phi),
        "f_width": float(f_width),
    }


def pool_angles(test: dict | None, anisotropic: bool) -> bool:
    """Whether the force table pools the angle columns: only at an isotropic loading whose
    data show no angle dependence (``test`` of :func:`angle_test`; None: no data, e.g. a
    synthetic fabric -- isotropic by construction, so pooled)."""
    if anisotropic:
        return False
    return test is None or test["verdict"] == INDEPENDENT


def contacts_once(grains, contacts):
    """(forces (C,), angles (C,) radians) of the contacts of the non-rattler grains of ensemble
    tables (pandas DataFrames in the ``ensemble.h5`` format: interior grains only), each
    contact once (rows flagged ``unique``). A contact between two such grains has two ends with
    the same force and the same folded angle: counting both would double every count of the
    contingency table and the chi-squared statistic with it."""
    keep = grains.loc[~grains["rattler"].to_numpy(bool), ["seed", "grain"]]
    rows = contacts.loc[contacts["unique"].to_numpy(bool), ["seed", "grain", "force", "angle"]]
    ends = rows.merge(keep, on=["seed", "grain"], how="inner")
    return ends["force"].to_numpy(np.float64), ends["angle"].to_numpy(np.float64)


def force_table_grids(tables, anisotropic: bool, log=None) -> tuple[dict | None, dict]:
    """(the angle test of the DEM's contacts or None, the grid overrides of the solve): the one
    decision of every solve that takes the packings' data, the theory rule's and the
    sensitivity study's alike. ``tables``: (grains, contacts) of ensemble tables, or None for a
    synthetic fabric (no data: pooled at isotropy, :func:`pool_angles`). The force table pools
    its angle columns unless the data show an angle dependence or the loading is anisotropic.
    ``log``: a callable taking a printf-style message and its arguments, or None."""
    test = None if tables is None else angle_test(*contacts_once(*tables))
    pool = pool_angles(test, anisotropic)
    if log is not None:
        if test is not None:
            log(
                "angle test of P(f | angle) on %d DEM contacts: chi2 %.1f on %d dof, p = %.3g: %s",
                test["n_contacts"],
                test["statistic"],
                test["dof"],
                test["p"],
                test["verdict"],
            )
        log("force table: %s", "angle columns pooled" if pool else "angle columns modelled")
    return test, {"pool_angles": pool}
