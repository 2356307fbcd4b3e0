"""Edit a written HDF5 file in a test and seal it again (edwards.h5io.seal), so that the
reader's own check of the edited field, not the seal, is what the test sees."""

from __future__ import annotations

import contextlib

import h5py

from edwards.h5io import seal


@contextlib.contextmanager
def resealed(path):
    """``h5py.File(path, "a")`` whose metadata are sealed again on leaving the block."""
    with h5py.File(path, "a") as f:
        yield f
        seal(f)
