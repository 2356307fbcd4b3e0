r"""Memory and CPU time of one packing's force network ensemble, estimated before it starts.

The null-space dimension per non-rattler grows with pressure, measured on the project's
packings (4,000 and 17,000 grains, p = 1e-4 to 1e-2):
:math:`k/N \approx 0.022\,(p/10^{-4})^{0.54}`; contacts :math:`M \approx 2.02 N`. A sweep costs
about :data:`NS_PER_KM` ns x k M (the step's two passes over M plus the traced scalars), the
basis and the centre a few M k^2 flops; memory is three (M, k) float64 arrays
(:func:`edwards.fne.chains.memory_bytes`).
"""

from __future__ import annotations

from .chains import memory_bytes

#: CPU nanoseconds per (null-space dimension x contact) of one sweep, tracing included.
NS_PER_KM = 3.0
#: CPU nanoseconds per M k^2 of the basis, the centre and the rounding.
NS_PER_MK2 = 1.2


def null_dimension(n_grains: int, pressure: float) -> int:
    """Expected k of a packing of n_grains at pressure p (module docstring)."""
    return max(1, int(0.022 * (float(pressure) / 1e-4) ** 0.54 * 0.96 * n_grains))


def estimate(n_grains: int, pressure: float, n_chains: int, n_sweeps: int) -> dict:
    """{"k", "contacts", "memory_bytes", "cpu_seconds"} of one packing (module docstring)."""
    k = null_dimension(n_grains, pressure)
    m = int(2.02 * 0.96 * n_grains)
    sweeps = n_chains * n_sweeps * NS_PER_KM * 1e-9 * k * m
    setup = NS_PER_MK2 * 1e-9 * m * k * k * 4 + 1.0
    return {"k": k, "contacts": m, "memory_bytes": memory_bytes(m, k),
            "cpu_seconds": sweeps + setup}
