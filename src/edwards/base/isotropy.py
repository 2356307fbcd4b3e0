"""The isotropic loading, for every stage: whether a ratio (a DEM stress ratio
:math:`\\sigma_{xx}/\\sigma_{yy}`, a theory loading's :math:`\\langle w_x\\rangle/\\langle
w_y\\rangle`) is that of the paper's isotropic state, 1, up to rounding. The DEM, the
transport equation, the configuration check, the figures and the report all decide with
:func:`is_anisotropic` (re-exported by :mod:`edwards.pipeline.scene`).
"""

from __future__ import annotations

__all__ = ["ISOTROPIC_RTOL", "is_anisotropic"]

#: A ratio counts as 1 (isotropic) within this absolute distance from 1 (rounding only).
ISOTROPIC_RTOL = 1e-12


def is_anisotropic(*ratios: float | None) -> bool:
    r"""True if any of ``ratios`` (stress ratios :math:`\sigma_{xx}/\sigma_{yy}` or load
    ratios :math:`\langle w_x\rangle/\langle w_y\rangle`; None: not known, taken as 1) is
    farther than :data:`ISOTROPIC_RTOL` from 1."""
    return any(r is not None and abs(float(r) - 1.0) > ISOTROPIC_RTOL for r in ratios)
