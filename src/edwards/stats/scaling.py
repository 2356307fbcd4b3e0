r"""The finite-pressure reference of the isostatic claim: near jamming the interior mean
coordination number of frictionless discs approaches the isostatic value 4 as a power of the
pressure,

.. math::  \langle Z\rangle - 4 = A\,p^{a}

(O'Hern et al., PRE 68, 011306 (2003): :math:`a \approx 1/2`). The pressure study
(:mod:`edwards.studies.pressure`) fits A and a to packings at several pressures, with bootstrap
replicates over packings; :func:`reference` turns that fit into the value of
:math:`\langle Z\rangle` expected at one pressure, with its interval. The paper's claim
":math:`\langle Z\rangle = 4`" holds at :math:`p \to 0`; at a finite pressure the report judges
the DEM's :math:`\langle Z\rangle` against this reference (:mod:`edwards.report.claims`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..base.numbers import finite

#: The isostatic coordination number of frictionless discs (2-D: Z_c = 2 d).
Z_ISOSTATIC = 4.0


def excess(pressure, amplitude: float, exponent: float):
    r""":math:`A p^a` (``pressure`` in units of the contact stiffness; scalar or array)."""
    return float(amplitude) * np.asarray(pressure, np.float64) ** float(exponent)


def reference(power_law: Mapping, pressure: float, *, level: float = 0.95) -> dict | None:
    r"""The expected interior :math:`\langle Z\rangle = 4 + A p^a` at ``pressure`` from a
    power-law fit ``power_law`` (keys ``A``, ``a`` and ``replicates``, a list of bootstrap
    ``[A, a]`` pairs: :func:`edwards.studies.pressure.fit_power_law`): {``value``, ``ci``
    (percentile interval of the replicates at ``level``), ``A``, ``a``, ``a_ci``,
    ``pressure``}; None when the fit or its replicates are missing or not finite."""
    amp, a = finite(power_law.get("A")), finite(power_law.get("a"))
    reps = np.asarray(power_law.get("replicates") or [], np.float64).reshape(-1, 2)
    reps = reps[np.all(np.isfinite(reps), axis=1)]
    p = finite(pressure)
    if amp is None or a is None or reps.shape[0] < 2 or p is None or p <= 0:
        return None
    z = Z_ISOSTATIC + reps[:, 0] * p ** reps[:, 1]
    q = 100.0 * np.array([(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    lo, hi = (float(v) for v in np.percentile(z, q))
    return {
        "value": float(Z_ISOSTATIC + excess(p, amp, a)),
        "ci": [lo, hi],
        "A": amp,
        "a": a,
        "a_ci": list(power_law.get("a_ci") or [None, None]),
        "pressure": p,
    }
