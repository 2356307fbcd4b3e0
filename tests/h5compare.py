"""Compare HDF5 files and JSON reports by content (not bytes)."""

from __future__ import annotations

import json

import h5py
import numpy as np

#: Attributes that legitimately differ between two runs of the same config.
VOLATILE = {
    "wall_seconds",
    "git_commit",
    "versions",
    "created",
    "sources",
    "source",
    "provenance",
    "seconds",
    "elapsed",
    "timing",
    "timings",
    "wall_time",
    "certificate_seconds",
    # the SHA-256 seal of a file's metadata (edwards.formats.h5io) or of a JSON result
    # (edwards.formats.fits_json): it covers the volatile entries above too
    "digest_sha256",
}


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
                if not (
                    np.shape(x) == np.shape(y)
                    and np.array_equal(x, y, equal_nan=np.asarray(x).dtype.kind == "f")
                ):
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
    x, y = np.asarray(x), np.asarray(y)
    # NaN equals NaN by content (e.g. a Monte Carlo error a refinement did not estimate)
    return np.array_equal(x, y, equal_nan=x.dtype.kind == "f" and y.dtype.kind == "f")


def json_same(x, y, ignore=VOLATILE) -> bool:
    """Equality of JSON values, skipping keys in ``ignore`` at any depth."""
    if isinstance(x, dict) and isinstance(y, dict):
        keys = (set(x) | set(y)) - set(ignore)
        return all(k in x and k in y and json_same(x[k], y[k], ignore) for k in keys)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(json_same(p, q, ignore) for p, q in zip(x, y))
    return x == y


def csv_same(a, b) -> bool:
    """Equality of two CSV files by value (numbers parsed; NaN equals NaN)."""
    import pandas as pd

    x, y = pd.read_csv(a), pd.read_csv(b)
    if list(x.columns) != list(y.columns) or x.shape != y.shape:
        return False
    for col in x.columns:
        u, v = x[col].to_numpy(), y[col].to_numpy()
        if u.dtype.kind == "f" and v.dtype.kind == "f":
            if not np.array_equal(u, v, equal_nan=True):
                return False
        elif not (u.astype(str) == v.astype(str)).all():
            return False
    return True


#: Sections of report.md that legitimately differ between runs (timings, versions, commits).
VOLATILE_SECTIONS = ("## Wall time per rule", "## Versions")


def markdown_body(path, ignore=VOLATILE) -> list[str]:
    """The lines of a report without the sections of :data:`VOLATILE_SECTIONS`, with the
    cells of table columns named in ``ignore`` (e.g. ``wall_seconds``) blanked."""
    out, skip, masked = [], False, set()
    for line in open(path, encoding="utf-8").read().splitlines():
        if line.startswith("## "):
            skip = any(line.startswith(s) for s in VOLATILE_SECTIONS)
        if skip:
            continue
        if line.startswith("|"):
            cells = line.split("|")
            if not masked and any(c.strip() in ignore for c in cells):
                masked = {k for k, c in enumerate(cells) if c.strip() in ignore}
            line = "|".join("*" if k in masked else c for k, c in enumerate(cells))
        else:
            masked = set()
        out.append(line)
    return out


def tree_differences(a, b, ignore=VOLATILE) -> list[str]:
    """Files under folders ``a`` and ``b`` (e.g. two ``results/<scene>``) that differ by
    content: the file lists, HDF5 (:func:`h5_differences`), JSON (:func:`json_same`), CSV
    (:func:`csv_same`) and Markdown (:func:`markdown_body`); PDF and PNG bytes are not
    compared (their CSV is). Hidden files (temporary names) count as differences."""
    from pathlib import Path

    a, b = Path(a), Path(b)
    fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    fb = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    diffs = [f"only in {a}: {p}" for p in fa if p not in fb]
    diffs += [f"only in {b}: {p}" for p in fb if p not in fa]
    for rel in (p for p in fa if p in fb):
        x, y = a / rel, b / rel
        if rel.suffix == ".h5":
            diffs += [f"{rel}: {d}" for d in h5_differences(x, y, ignore)]
        elif rel.suffix == ".json":
            if not json_same(json.loads(x.read_text()), json.loads(y.read_text()), ignore):
                diffs.append(f"{rel}: JSON differs")
        elif rel.suffix == ".csv":
            if not csv_same(x, y):
                diffs.append(f"{rel}: CSV differs")
        elif rel.suffix == ".md":
            if markdown_body(x) != markdown_body(y):
                diffs.append(f"{rel}: Markdown differs")
    return diffs
