"""Fabrics for the transport equation: the contact angles of Z = 4 grains, shape (F, 4), radians.

Two sources: the Z = 4 non-rattler grains of the packings (:func:`fabric_from_tables`,
:func:`read_fabric`) and a synthetic isotropic hard-core fabric (:func:`synthetic_fabric`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


#: Accepted ``min_separation_deg`` of :func:`synthetic_fabric` for four contacts, [low, high):
#: four contacts 90 degrees apart fill the circle (no room left to draw); z contacts: 360/z.
MIN_SEPARATION_RANGE = (0.0, 90.0)


def synthetic_fabric(
    n: int, min_separation_deg: float, rng: np.random.Generator, z: int = 4
) -> np.ndarray:
    r"""Isotropic hard-core fabric: ``n`` z-tuples of contact angles, shape (n, z), radians.

    ``z`` angles uniform on the circle conditioned on every circular gap being at least
    :math:`d` = ``min_separation_deg``: the gaps are :math:`d + (2\pi - z d)\,D` with
    :math:`D \sim \mathrm{Dirichlet}(1,..,1)` (exact for i.i.d. uniform points), rotated by a
    uniform angle. Tuples with a gap of :math:`\ge \pi` (all contacts in one half plane, no
    stable state) are redrawn. Angles are sorted, in :math:`[0, 2\pi)`. ``z = 4`` (the
    default) draws exactly the random numbers it always drew.
    """
    n, z = int(n), int(z)
    if n < 1:
        raise ValueError(f"n = {n} fabrics: need at least 1")
    if z < 3:
        raise ValueError(f"z = {z} contacts: need at least 3 for a stable state")
    d = np.deg2rad(float(min_separation_deg))
    lo, hi = MIN_SEPARATION_RANGE[0], MIN_SEPARATION_RANGE[1] * 4.0 / z
    if not lo <= min_separation_deg < hi:
        raise ValueError(
            f"min_separation_deg = {min_separation_deg}: need {lo:g} <= value < {hi:g} for z = {z}"
        )
    out = np.empty((0, z))
    while out.shape[0] < n:
        m = 2 * (n - out.shape[0]) + 16
        gaps = d + (2 * np.pi - z * d) * rng.dirichlet(np.ones(z), size=m)
        keep = gaps.max(axis=1) < np.pi - 1e-9
        gaps = gaps[keep]
        start = rng.uniform(0.0, 2 * np.pi, size=(gaps.shape[0], 1))
        ang = np.mod(start + np.cumsum(gaps, axis=1) - gaps[:, :1], 2 * np.pi)
        out = np.vstack([out, np.sort(ang, axis=1)])
    return out[:n].copy()


def fabric_from_tables(grains, contacts, z: int = 4) -> np.ndarray:
    """Contact angles of the non-rattler grains with ``z`` contacts: shape (F, z), radians.

    ``grains`` and ``contacts`` are pandas DataFrames in the ``ensemble.h5`` format (columns
    ``seed, grain, z, rattler`` and ``seed, grain, angle``). Rows are sorted by (seed, grain)
    and the angles of a grain by value, so the result is deterministic. A grain whose number of
    contact rows differs from ``z`` raises ``ValueError`` naming it.
    """
    for name, df, cols in (
        ("grains", grains, ("seed", "grain", "z", "rattler")),
        ("contacts", contacts, ("seed", "grain", "angle")),
    ):
        missing = [c for c in cols if c not in df.columns]
        if missing:
            raise ValueError(f"{name} table lacks column(s) {missing}")
    sel = grains.loc[
        (grains["z"].to_numpy() == z) & ~grains["rattler"].to_numpy().astype(bool),
        ["seed", "grain"],
    ]
    if len(sel) == 0:
        return np.empty((0, z))
    c = contacts[["seed", "grain", "angle"]].merge(sel, on=["seed", "grain"], how="inner")
    c = c.sort_values(["seed", "grain", "angle"], kind="mergesort")
    counts = c.groupby(["seed", "grain"], sort=True).size()
    bad = counts[counts != z]
    if len(sel.drop_duplicates()) != len(counts):
        missing = len(sel.drop_duplicates()) - len(counts)
        raise ValueError(f"{missing} grain(s) with z == {z} have no contact rows")
    if len(bad):
        (seed, grain), cnt = next(iter(bad.items()))
        raise ValueError(f"grain (seed={seed}, grain={grain}) has z == {z} but {cnt} contact rows")
    ang = np.mod(c["angle"].to_numpy(dtype=np.float64), 2 * np.pi)
    return np.sort(ang.reshape(-1, z), axis=1)


def read_fabric(path, z: int = 4) -> np.ndarray:
    """Fabric (F, z) of an ``ensemble.h5`` tables file, read through the checked reader
    :func:`edwards.formats.tables.read_tables` (format version, columns, shapes, dtypes); every
    error
    names the file."""
    from ..formats.tables import read_tables

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"fabric input {path} does not exist")
    grains, contacts = read_tables(path)
    try:
        return fabric_from_tables(grains, contacts, z=z)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """Independent, reproducible generator for one purpose: ``stream`` in ("fabric", "loads").

    Built from ``numpy.random.SeedSequence(seed, spawn_key=(k,))`` so the synthetic fabric (or
    the subsample of the packings' fabric) and the load samples never share random numbers.
    """
    keys = {"fabric": 0, "loads": 1}
    if stream not in keys:
        raise ValueError(f"stream = {stream!r}: choose from {sorted(keys)}")
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(keys[stream],)))


def check_fabric(theta) -> np.ndarray:
    """Validate a fabric: float64 array (F, 4) of finite angles (radians); returned mod 2 pi."""
    theta = np.asarray(theta, dtype=np.float64)
    if theta.ndim != 2 or theta.shape[1] != 4 or theta.shape[0] < 1:
        raise ValueError(f"fabric must have shape (F >= 1, 4), got {theta.shape}")
    if not np.all(np.isfinite(theta)):
        i = int(np.argwhere(~np.isfinite(theta))[0, 0])
        raise ValueError(f"fabric row {i} has a non-finite angle: {theta[i].tolist()}")
    return np.mod(theta, 2 * np.pi)
