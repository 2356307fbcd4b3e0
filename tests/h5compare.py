"""Compare HDF5 files and JSON reports by content (not bytes)."""

from __future__ import annotations

import json

import h5py
import numpy as np

#: Attributes that legitimately differ between two runs of the same config.
VOLATILE = {"wall_seconds", "git_commit", "versions", "created", "sources", "source",
            "provenance", "seconds", "elapsed", "timing", "timings", "wall_time",
            "certificate_seconds"}


def h5_differences(a, b, ignore=VOLATILE) -> list[str]:
    """Names of datasets or attributes whose content differs between HDF5 files a and b."""
    diffs = []
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        def visit(name, obj):
            if name not in fb:
                diffs.append(f"{name}: missing in {b}")
                return
            other = fb[name]
            if isinstance(obj, h5py.Dataset):
                x, y = obj[()], other[()]
                if not (np.shape(x) == np.shape(y) and np.array_equal(x, y, equal_nan=
                        np.asarray(x).dtype.kind == "f")):
                    diffs.append(f"{name}: data differ")
            for key, val in obj.attrs.items():
                if key in ignore:
                    continue
                if key not in other.attrs:
                    diffs.append(f"{name}@{key}: missing")
                elif not _same(val, other.attrs[key], ignore):
                    diffs.append(f"{name}@{key}: {val!r} != {other.attrs[key]!r}")
        visit("/", fa["/"])
        fa.visititems(visit)
    return diffs


def _same(x, y, ignore) -> bool:
    if isinstance(x, (bytes, str)) and isinstance(y, (bytes, str)):
        x = x.decode() if isinstance(x, bytes) else x
        y = y.decode() if isinstance(y, bytes) else y
        try:
            return json_same(json.loads(x), json.loads(y), ignore)
        except (ValueError, TypeError):
            return x == y
    return np.array_equal(np.asarray(x), np.asarray(y))


def json_same(x, y, ignore=VOLATILE) -> bool:
    """Equality of JSON values, skipping keys in ``ignore`` at any depth."""
    if isinstance(x, dict) and isinstance(y, dict):
        keys = (set(x) | set(y)) - set(ignore)
        return all(k in x and k in y and json_same(x[k], y[k], ignore) for k in keys)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(json_same(p, q, ignore) for p, q in zip(x, y))
    return x == y
