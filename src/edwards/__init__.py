"""Edwards' single-grain density of states against DEM packings of frictionless discs.

A reproduction of P. T. Metzger and C. M. Donahue, "Elegance of disordered granular
packings: a validation of Edwards' hypothesis", Phys. Rev. Lett. 94, 148001 (2005).

Modules (flat, one concept each):

- :mod:`edwards.dem`        DEM engine: seeded blocked packings of discs (linear springs, FIRE).
- :mod:`edwards.packing_io` the packing HDF5 format (write atomically, read with validation).
- :mod:`edwards.loads`      per-grain Cartesian loads w_x, w_y, t, s (eq. 1) and contact tables.
- :mod:`edwards.tables`     the merged ensemble tables (HDF5) and their pandas readers.
- :mod:`edwards.stats`      histograms with resampling errors, sigma and beta fits, P_f features.
- :mod:`edwards.transport`  the transport equation (eqs. 2-4), solved per mechanical loading.
- :mod:`edwards.provenance` versions, git commit and parameters recorded in every output.
"""

__version__ = "0.1.0"
