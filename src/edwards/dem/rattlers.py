"""Rattlers: grains with fewer than 3 counted contacts (walls count), removed iteratively."""

from __future__ import annotations

import numpy as np

from .forces import Contacts

#: A contact counts toward Z only if overlap > CONTACT_THRESHOLD * mean overlap.
CONTACT_THRESHOLD = 1e-8


def contact_threshold(c: Contacts) -> float:
    """Absolute overlap (length) above which a contact of ``c`` counts (0 if there is none)."""
    return CONTACT_THRESHOLD * c.overlap.mean() if c.overlap.size else 0.0


def find_rattlers(n: int, c: Contacts, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Iteratively flag grains with fewer than 3 counted contacts (walls count).

    Returns (rattler (N,) bool, z (N,) int32): z counts contacts with overlap > threshold; for
    non-rattlers only those with non-rattlers (walls included).
    """
    counted = c.overlap > threshold
    ci, cj = c.i[counted], c.j[counted]
    pair = cj >= 0
    rattler = np.zeros(n, bool)
    while True:
        alive = ~rattler[ci] & np.where(pair, ~rattler[np.maximum(cj, 0)], True)
        z = np.bincount(ci[alive], minlength=n) + np.bincount(cj[alive & pair], minlength=n)
        new = (z < 3) & ~rattler
        if not new.any():
            break
        rattler |= new
    z_all = np.bincount(ci, minlength=n) + np.bincount(cj[pair], minlength=n)
    z = np.where(rattler, z_all, z)
    return rattler, z.astype(np.int32)
