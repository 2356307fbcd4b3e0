r"""Crystallisation diagnostics of a packing: hexatic bond order and the Z = 6 fraction.

A disordered packing of the paper's bidisperse discs has no hexagonal order; a monodisperse
one (``diameter_min == diameter_max``) crystallises, and its statistics are those of a
lattice, not of Edwards' ensemble. Two numbers flag that regime (stored as packing
attributes by the rule ``pack`` and shown in the report):

- the hexatic order of grain :math:`k` over its bonds (counted grain-grain contacts, angles
  :math:`\theta_{kl}`), :math:`\psi_{6,k} = \frac{1}{n_k}\sum_l e^{6 i \theta_{kl}}`;
  ``psi6_local`` is the mean of :math:`|\psi_{6,k}|` over non-rattler grains with at least
  one bond (1 on a triangular lattice, whatever the orientation of its domains; about 0.64
  for the paper's disordered packings, where grains have only 3-5 bonds),
  ``psi6_global`` = :math:`|\langle e^{6i\theta}\rangle|` over all bonds (long-range
  orientational order; small for a polycrystal too);
- ``z6_fraction``: the fraction of non-rattler grains with exactly 6 counted contacts
  (walls included), the triangular lattice's coordination.

:data:`PSI6_WARN` and :data:`Z6_WARN` are the documented thresholds above which a packing is
reported as crystallised (see their comments for the measured values).
"""

from __future__ import annotations

import numpy as np

#: The packing attributes written by the rule ``pack`` (and the keys of :func:`crystal_order`).
ORDER_ATTRS = ("psi6_local", "psi6_global", "z6_fraction")
#: Warn above this mean local hexatic order. Measured (blocked packings): the paper's
#: diameters [1.0, 1.5] give 0.63-0.64 (600 grains at p = 1e-3, 17,000 at 1e-4; with 3-5
#: bonds per grain |psi6| is large by chance); diameters [1.0, 1.0] and [1.0, 1.05] give
#: 0.81-0.87 (200 grains, p = 1e-3, seeds 1 and 2).
PSI6_WARN = 0.75
#: Warn above this fraction of Z = 6 non-rattlers. Measured: 0.02-0.035 for the paper's
#: diameters; 0.01-0.13 for the monodisperse packings above (a crystal with vacancies need
#: not be six-coordinated, so psi6 is the primary flag).
Z6_WARN = 0.10


def crystal_order(
    contact_i, contact_j, contact_angle, contact_overlap, threshold: float, rattler, z
) -> dict[str, float]:
    """``psi6_local``, ``psi6_global`` and ``z6_fraction`` of one packing (module docstring).

    ``contact_*`` (M,) as in the packing file (j < 0 a wall, ignored for bonds); a contact
    is a bond iff its overlap exceeds ``threshold``; ``rattler`` (N,) bool; ``z`` (N,) the
    counted contacts. Returns floats in [0, 1] (0 when no bond or no non-rattler exists).
    """
    i = np.asarray(contact_i, dtype=np.int64)
    j = np.asarray(contact_j, dtype=np.int64)
    rattler = np.asarray(rattler, dtype=bool)
    n = rattler.size
    bond = (j >= 0) & (np.asarray(contact_overlap, dtype=np.float64) > threshold)
    theta = np.asarray(contact_angle, dtype=np.float64)[bond]
    # the bond seen from j has angle theta + pi: the same phase exp(6i(theta + pi))
    ends = np.concatenate([i[bond], j[bond]])
    c, s = np.tile(np.cos(6.0 * theta), 2), np.tile(np.sin(6.0 * theta), 2)
    count = np.bincount(ends, minlength=n)
    re_, im_ = np.bincount(ends, c, minlength=n), np.bincount(ends, s, minlength=n)
    has = (count > 0) & ~rattler
    local = np.hypot(re_[has], im_[has]) / count[has]
    glob = float(np.hypot(c.sum(), s.sum()) / c.size) if c.size else 0.0
    nonr = ~rattler
    z6 = float(np.mean(np.asarray(z)[nonr] == 6)) if nonr.any() else 0.0
    return {
        "psi6_local": float(local.mean()) if local.size else 0.0,
        "psi6_global": glob,
        "z6_fraction": z6,
    }


def packing_order(packing) -> dict[str, float]:
    """:func:`crystal_order` of a :class:`edwards.formats.packing.Packing`."""
    return crystal_order(
        packing.contact_i,
        packing.contact_j,
        packing.contact_angle,
        packing.contact_overlap,
        float(packing.attrs["contact_threshold"]),
        packing.rattler,
        packing.z,
    )


def crystallised(order: dict) -> list[str]:
    """Warnings (empty if none) for a :func:`crystal_order` result above the thresholds."""
    out = []
    if order["psi6_local"] > PSI6_WARN:
        out.append(
            f"hexatic order psi6 = {order['psi6_local']:.2f} > {PSI6_WARN} "
            f"(crystallised: not a disordered packing)"
        )
    if order["z6_fraction"] > Z6_WARN:
        out.append(
            f"Z = 6 fraction = {order['z6_fraction']:.2f} > {Z6_WARN} "
            f"(triangular-lattice coordination)"
        )
    return out
