r"""Memory and CPU time of one packing's force network ensemble, estimated before it starts.

The null-space dimension per non-rattler grows with pressure, measured on the project's
packings (4,000 and 17,000 grains, p = 1e-4 to 1e-2):
:math:`k/N \approx 0.022\,(p/10^{-4})^{0.54}`; contacts :math:`M \approx 2.02 N`. A
hit-and-run sweep costs about :data:`NS_PER_KM` ns x k M (the step's two passes over M plus the
traced scalars); a billiard trajectory of the default length about :data:`NS_PER_KM_BILLIARD`
ns x k M (measured on the eight paper packings, 31-46 CPU s for 4 x 100 trajectories with the
basis; ``perf/bench_fne_billiard_jobs.md``), in proportion to its length; the basis and the
centre a few M k^2 flops. Memory: three (M, k) float64 arrays
(:func:`edwards.fne.chains.memory_bytes`) plus the billiard's column cache, 8 M bytes a facet.
"""

from __future__ import annotations

from collections.abc import Mapping

from .chains import FNESettings, memory_bytes

#: CPU nanoseconds per (null-space dimension x contact) of one sweep, tracing included.
NS_PER_KM = 3.0
#: The same of one billiard trajectory of length :data:`BILLIARD_LENGTH_REF`.
NS_PER_KM_BILLIARD = 8.0
BILLIARD_LENGTH_REF = 160.0
#: CPU nanoseconds per M k^2 of the basis, the centre and the rounding.
NS_PER_MK2 = 1.2


def null_dimension(n_grains: int, pressure: float) -> int:
    """Expected k of a packing of n_grains at pressure p (module docstring)."""
    return max(1, int(0.022 * (float(pressure) / 1e-4) ** 0.54 * 0.96 * n_grains))


def estimate(n_grains: int, pressure: float, fne: Mapping | None = None) -> dict:
    """{"k", "contacts", "memory_bytes", "cpu_seconds"} of one packing (module docstring) with
    the settings ``fne`` (a scene's ``fne`` block or :class:`~.chains.FNESettings` fields;
    missing keys take the settings' defaults)."""
    d = FNESettings()
    f = {
        n: (fne or {}).get(n, getattr(d, n))
        for n in ("n_chains", "n_sweeps", "move", "billiard_length", "billiard_cache")
    }
    k = null_dimension(n_grains, pressure)
    m = int(2.02 * 0.96 * n_grains)
    billiard = f["move"] == "billiard"
    per = (
        NS_PER_KM_BILLIARD * float(f["billiard_length"]) / BILLIARD_LENGTH_REF
        if billiard
        else NS_PER_KM
    )
    sampling = int(f["n_chains"]) * int(f["n_sweeps"]) * per * 1e-9 * k * m
    setup = NS_PER_MK2 * 1e-9 * m * k * k * 4 + 1.0
    cache = 8 * m * min(int(f["billiard_cache"]), m) if billiard else 0
    return {
        "k": k,
        "contacts": m,
        "memory_bytes": memory_bytes(m, k) + cache,
        "cpu_seconds": sampling + setup,
    }
