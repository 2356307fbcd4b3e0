r"""Per-grain Cartesian loads (eq. 1), the boundary layer, and the grain and contact tables.

One blocked packing (:class:`edwards.formats.packing.Packing`) becomes two column tables:

- **grains**: one row per *kept* grain (centre outside the boundary layer);
- **contacts**: one row per (kept grain, counted contact of that grain).

Conventions (the README quotes them):

Boundary layer
    The width in length units is ``boundary_width`` times the **mean diameter of that
    packing's grains** (all grains, rattlers included, ``mean(2 * radii)``). A grain is
    **kept iff its centre is strictly farther than the width from every wall**; a centre at
    exactly the width is dropped.

Counted contacts
    A contact counts iff its overlap exceeds the packing's ``contact_threshold`` (the engine's
    rule for Z). A non-rattler's rows are its counted contacts with non-rattlers and walls
    (so it has ``z`` rows); a rattler's rows are all its counted contacts.

Two rows per grain-grain contact
    A contact between grains i and j appears once as a row of i (angle from i towards j) and
    once as a row of j (angle + pi), each if that grain is kept and the row passes the
    rattler rule. Per-grain sums (w_x, w_y) use every row of the grain. ``unique`` is True on
    exactly one row of every contact that has a row in the table: on the row of the
    lower-indexed grain when both rows are present, and on the only row otherwise (contact
    with a dropped grain, with a wall, or with a rattler seen from the rattler's side).
    Contact-force statistics (P_f, P_x) count ``unique`` rows, once per contact.

Eq. (1) of the paper, for the rows :math:`\gamma` of one grain:

.. math::  w_x = \tfrac12 \sum_\gamma f_\gamma |\cos\theta_\gamma|, \qquad
           w_y = \tfrac12 \sum_\gamma f_\gamma |\sin\theta_\gamma|, \qquad
           t = w_x + w_y, \qquad s = (w_x - w_y)/t .

Units: lengths as in the packing file, forces in units of k times length (k = 1).
"""

from __future__ import annotations

import numpy as np

from ..formats.packing import Packing, PackingFormatError, check_contacts  # noqa: F401
from ..formats.tables import CONTACT_COLUMNS, GRAIN_COLUMNS


class BoundaryLayerError(ValueError):
    """The boundary layer leaves no grain of the packing."""


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Map angles (radians, any shape) into (-pi, pi]."""
    a = np.mod(np.asarray(angle, dtype=np.float64) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(a == -np.pi, np.pi, a)


def boundary_length(radii: np.ndarray, boundary_width: float) -> float:
    """Width of the boundary layer in length units: ``boundary_width`` x mean diameter.

    ``radii`` (N,) are the grain radii; the mean diameter is ``mean(2 * radii)`` over all grains.
    """
    return float(boundary_width) * float(np.mean(2.0 * np.asarray(radii, dtype=np.float64)))


def interior_mask(positions: np.ndarray, walls: np.ndarray, width: float) -> np.ndarray:
    r"""Grains kept outside the boundary layer: (N,) bool.

    ``positions`` (N, 2), ``walls`` = (x_min, x_max, y_min, y_max), ``width`` a length. A grain
    is kept iff :math:`\min(x - x_\min, x_\max - x, y - y_\min, y_\max - y) > w` (strict: a
    centre at exactly the width is dropped).
    """
    p = np.asarray(positions, dtype=np.float64)
    x0, x1, y0, y1 = (float(v) for v in walls)
    dist = np.minimum.reduce([p[:, 0] - x0, x1 - p[:, 0], p[:, 1] - y0, y1 - p[:, 1]])
    return dist > width


def cartesian_loads(
    grain: np.ndarray, force: np.ndarray, angle: np.ndarray, n_grains: int
) -> tuple[np.ndarray, np.ndarray]:
    r"""Eq. (1): :math:`w_x, w_y` of every grain from its contact rows; two (n_grains,) arrays.

    ``grain`` (M,) int row owner, ``force`` (M,) magnitudes, ``angle`` (M,) radians from the
    owner's centre. A grain without rows gets zero loads.
    """
    f = np.asarray(force, dtype=np.float64)
    a = np.asarray(angle, dtype=np.float64)
    w_x = 0.5 * np.bincount(grain, weights=f * np.abs(np.cos(a)), minlength=n_grains)
    w_y = 0.5 * np.bincount(grain, weights=f * np.abs(np.sin(a)), minlength=n_grains)
    return w_x, w_y


def shape_variables(w_x: np.ndarray, w_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r""":math:`t = w_x + w_y` and :math:`s = (w_x - w_y)/t`; s is NaN where t = 0 (no load)."""
    w_x = np.asarray(w_x, dtype=np.float64)
    w_y = np.asarray(w_y, dtype=np.float64)
    t = w_x + w_y
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(t > 0, (w_x - w_y) / np.where(t > 0, t, 1.0), np.nan)
    return t, s


def contact_rows(packing: Packing) -> dict[str, np.ndarray]:
    """Both-sided rows of the counted contacts, rattler rule applied, not yet cut to kept grains.

    Returns a dict of (R,) arrays: ``grain``, ``other``, ``force``, ``angle`` (from the
    grain's centre, in (-pi, pi]), ``contact`` (index into the packing's contact list) and
    ``first`` (True on the row of the contact's grain i).
    """
    thr = float(packing.attrs["contact_threshold"])
    counted = np.asarray(packing.contact_overlap) > thr
    cid = np.flatnonzero(counted)
    i = np.asarray(packing.contact_i, dtype=np.int64)[cid]
    j = np.asarray(packing.contact_j, dtype=np.int64)[cid]
    f = np.asarray(packing.contact_force, dtype=np.float64)[cid]
    a = np.asarray(packing.contact_angle, dtype=np.float64)[cid]
    gg = j >= 0
    grain = np.concatenate([i, j[gg]])
    other = np.concatenate([j, i[gg]])
    rows = {
        "grain": grain,
        "other": other,
        "force": np.concatenate([f, f[gg]]),
        "angle": np.concatenate([wrap_angle(a), wrap_angle(a[gg] + np.pi)]),
        "contact": np.concatenate([cid, cid[gg]]),
        "first": np.concatenate([np.ones(i.size, bool), np.zeros(int(gg.sum()), bool)]),
    }
    rattler = np.asarray(packing.rattler, dtype=bool)
    other_rattler = (other >= 0) & rattler[np.maximum(other, 0)]
    keep = rattler[grain] | ~other_rattler
    return {k: v[keep] for k, v in rows.items()}


def kept_rows(
    packing: Packing, boundary_width: float, *, source: str = "<packing>"
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """The tables' grains and rows: (kept (N,) bool, rows of the kept grains sorted by grain
    then angle (:func:`contact_rows`), unique (R,) bool), the module's conventions; the one
    place the tables and the force network ensemble (:mod:`edwards.fne`) take them from.
    Raises :class:`BoundaryLayerError` (naming the cell size and the width) if no grain is kept.
    """
    width = boundary_length(packing.radii, boundary_width)
    kept = interior_mask(packing.positions, packing.walls, width)
    if not kept.any():
        x0, x1, y0, y1 = (float(v) for v in packing.walls)
        raise BoundaryLayerError(
            f"{source}: a boundary layer of {boundary_width:g} mean diameters (width "
            f"{width:.6g}) leaves no grains in the {x1 - x0:.6g} x {y1 - y0:.6g} cell; "
            f"lower boundary_width or use more grains"
        )
    rows = contact_rows(packing)
    sel = kept[rows["grain"]]
    rows = {k: v[sel] for k, v in rows.items()}
    order = np.lexsort((rows["angle"], rows["grain"]))
    rows = {k: v[order] for k, v in rows.items()}
    n_rows = np.bincount(rows["contact"], minlength=packing.contact_i.size)
    unique = (n_rows[rows["contact"]] == 1) | rows["first"]
    return kept, rows, unique


def packing_tables(
    packing: Packing, boundary_width: float, *, source: str = "<packing>", check_z: bool = True
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Grain and contact tables of one packing, as dicts of 1-D arrays (columns, dtypes above).

    Parameters
    ----------
    packing : the blocked packing.
    boundary_width : layer width in mean diameters of this packing's grains (>= 0).
    source : the file name, used in error messages.
    check_z : if True, require every kept grain's number of rows to equal its stored ``z``
        (the engine's count) and raise ``PackingFormatError`` naming the grain otherwise.

    Rows of the contact table are sorted by grain, then angle. Raises
    :class:`BoundaryLayerError` (naming the cell size and the width) if no grain is kept.
    """
    check_contacts(packing, source)
    n = packing.n_grains
    seed = int(packing.attrs.get("seed", -1))
    kept, rows, unique = kept_rows(packing, boundary_width, source=source)
    z = np.asarray(packing.z, dtype=np.int64)
    if check_z:
        count = np.bincount(rows["grain"], minlength=n)
        bad = np.flatnonzero(kept & (count != z))
        if bad.size:
            g = int(bad[0])
            raise PackingFormatError(
                f"{source}: dataset 'z' says grain {g} has {int(z[g])} contacts but "
                f"{int(count[g])} contacts have overlap > contact_threshold "
                f"(rattler={bool(packing.rattler[g])}); {bad.size} grains disagree"
            )

    w_x, w_y = cartesian_loads(rows["grain"], rows["force"], rows["angle"], n)
    t, s = shape_variables(w_x, w_y)
    idx = np.flatnonzero(kept)
    pos = np.asarray(packing.positions, dtype=np.float64)
    grains = {
        "seed": np.full(idx.size, seed, np.int64),
        "grain": idx.astype(np.int64),
        "x": pos[idx, 0],
        "y": pos[idx, 1],
        "diameter": 2.0 * np.asarray(packing.radii, dtype=np.float64)[idx],
        "z": z[idx],
        "rattler": np.asarray(packing.rattler, dtype=bool)[idx],
        "w_x": w_x[idx],
        "w_y": w_y[idx],
        "t": t[idx],
        "s": s[idx],
        "residual_force": np.hypot(*np.asarray(packing.residual_force, np.float64)[idx].T),
    }
    a = rows["angle"]
    contacts = {
        "seed": np.full(a.size, seed, np.int64),
        "grain": rows["grain"],
        "other": rows["other"],
        "force": rows["force"],
        "angle": a,
        "f_x": rows["force"] * np.abs(np.cos(a)),
        "f_y": rows["force"] * np.abs(np.sin(a)),
        "unique": unique,
    }
    grains = {k: np.asarray(grains[k], dtype=dt) for k, dt in GRAIN_COLUMNS.items()}
    contacts = {k: np.asarray(contacts[k], dtype=dt) for k, dt in CONTACT_COLUMNS.items()}
    return grains, contacts
