"""The DEM engine's error type."""


class PackingError(RuntimeError):
    """A packing run that failed: NaN, a grain leaving the cell, or no convergence."""
