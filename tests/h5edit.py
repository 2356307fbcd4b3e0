"""Edit a written HDF5 file in a test and seal and stamp it again (edwards.formats.h5io.seal,
.stamp), so that the reader's own check of the edited field, not the seal or the whole-file digest,
is what the test sees."""

from __future__ import annotations

import contextlib

import h5py

from edwards.formats.h5io import seal, stamp


@contextlib.contextmanager
def resealed(path):
    """``h5py.File(path, "a")`` whose metadata are sealed again on leaving the block, and
    whose whole-file digest is written again once it is closed."""
    with h5py.File(path, "a") as f:
        yield f
        seal(f)
    stamp(path)
