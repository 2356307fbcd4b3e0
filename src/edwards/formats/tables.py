"""Grain and contact tables in HDF5: per-seed files, the merged ensemble, pandas readers.

Format version 2. Files ``results/<scene>/tables/seed<seed>.h5`` (one packing) and
``results/<scene>/tables/ensemble.h5`` (all seeds of a scene) share one layout:

Groups ``grains`` and ``contacts``, one 1-D dataset per column (columns and dtypes in
:data:`GRAIN_COLUMNS` and :data:`CONTACT_COLUMNS`):

- grains: seed, grain (int64), x, y, diameter (float64), z (int64), rattler (bool),
  w_x, w_y, t, s, residual_force (float64; magnitude of the net force on the grain).
- contacts: seed, grain, other (int64; other < 0 is a wall, ids of
  :data:`edwards.formats.packing.WALL_IDS`: -1 x_min, -2 x_max, -3 y_min,
  -4 y_max), force, angle (radians in (-pi, pi], from the grain's centre), f_x, f_y
  (float64), unique (bool; see :mod:`edwards.tables.loads`).

Every column is chunked with the Fletcher-32 checksum filter and carries ``units`` and
``description`` (:data:`COLUMN_DOCS`); the root attribute ``digest_sha256`` seals the
metadata (:mod:`edwards.formats.h5io`).

Root attributes: ``format_version`` (2), ``scene``, ``seeds`` (int64 array), ``sources``
(JSON list of input file names), ``boundary_width`` (mean diameters), ``boundary_lengths``
(JSON {seed: width in length units}), and provenance (``package_version``, ``versions``,
``git_commit``, ``parameters``) from :func:`edwards.base.provenance.h5_attrs`, and ``made_from``
(JSON: the packing parameters and ``boundary_width`` the tables were made with, checked by
every consumer, :mod:`edwards.pipeline.lineage`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from . import h5io
from ..base.provenance import h5_attrs

#: 2: every column Fletcher-32 checksummed with ``units`` and ``description``, the metadata
#: sealed (:mod:`edwards.formats.h5io`).
#: Column order of the grain table (dtype per column).
GRAIN_COLUMNS = {
    "seed": np.int64,
    "grain": np.int64,
    "x": np.float64,
    "y": np.float64,
    "diameter": np.float64,
    "z": np.int64,
    "rattler": np.bool_,
    "w_x": np.float64,
    "w_y": np.float64,
    "t": np.float64,
    "s": np.float64,
    "residual_force": np.float64,
}
#: Column order of the contact table (dtype per column).
CONTACT_COLUMNS = {
    "seed": np.int64,
    "grain": np.int64,
    "other": np.int64,
    "force": np.float64,
    "angle": np.float64,
    "f_x": np.float64,
    "f_y": np.float64,
    "unique": np.bool_,
}
FORMAT_VERSION = 2
TABLES = {"grains": GRAIN_COLUMNS, "contacts": CONTACT_COLUMNS}
#: (units, description) of every column (lengths in the units of the configured diameters,
#: forces in units of k x length).
COLUMN_DOCS = {
    "grains": {
        "seed": ("", "seed of the packing"),
        "grain": ("", "grain index in the packing file"),
        "x": ("length", "centre x"),
        "y": ("length", "centre y"),
        "diameter": ("length", "diameter"),
        "z": ("", "counted contacts (walls included; for a non-rattler only non-rattlers)"),
        "rattler": ("", "rattler flag"),
        "w_x": ("k length", "Cartesian load (1/2) sum f |cos theta| over the grain's rows (eq. 1)"),
        "w_y": ("k length", "Cartesian load (1/2) sum f |sin theta| over the grain's rows (eq. 1)"),
        "t": ("k length", "hydrostatic load w_x + w_y"),
        "s": ("1", "shear ratio (w_x - w_y) / (w_x + w_y)"),
        "residual_force": ("k length", "magnitude of the net force on the grain"),
    },
    "contacts": {
        "seed": ("", "seed of the packing"),
        "grain": ("", "grain index in the packing file"),
        "other": ("", "the other grain, or a wall: -1 x_min, -2 x_max, -3 y_min, -4 y_max"),
        "force": ("k length", "normal force magnitude"),
        "angle": ("rad", "direction from the grain's centre towards the contact, (-pi, pi]"),
        "f_x": ("k length", "force x |cos(angle)|"),
        "f_y": ("k length", "force x |sin(angle)|"),
        "unique": ("", "first of the two rows of a grain-grain contact (see edwards.tables.loads)"),
    },
}
ATTRS = ("format_version", "scene", "seeds", "sources", "boundary_width")


class TablesFormatError(ValueError):
    """A tables file that is missing, of another format version, or lacks a column."""


def _source_name(p) -> str:
    p = Path(p)
    return p.name if p.is_absolute() else p.as_posix()


def write_tables(
    path: str | Path,
    grains: Mapping[str, np.ndarray],
    contacts: Mapping[str, np.ndarray],
    *,
    scene: str,
    seeds: Sequence[int],
    sources: Sequence[str | Path],
    boundary_width: float,
    boundary_lengths: Mapping | None = None,
    params: dict | None = None,
    made_from: Mapping | None = None,
) -> None:
    """Write the two tables to ``path`` atomically (temporary file in the same folder, rename).

    ``grains`` and ``contacts`` map every column name to a 1-D array (or pandas Series) of
    equal length within a table; values are cast to the documented dtypes. ``sources`` are
    stored as given when relative, by file name when absolute. ``made_from``: what the
    inputs recorded (:func:`edwards.pipeline.lineage.tables_made_from`), stored as the JSON
    attribute ``made_from`` that every consumer checks.
    """
    path = Path(path)
    with h5io.create_file(path) as f:
        for gname, data in (("grains", grains), ("contacts", contacts)):
            g = f.create_group(gname)
            n = None
            for col, dt in TABLES[gname].items():
                if col not in data:
                    raise KeyError(f"{path}: table {gname!r} lacks column {col!r}")
                arr = np.asarray(data[col], dtype=dt)
                if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
                    raise ValueError(
                        f"{path}: column {gname}/{col} has shape {arr.shape}, expected ({n},)"
                    )
                n = arr.shape[0]
                units, doc = COLUMN_DOCS[gname][col]
                h5io.write_dataset(g, col, arr, units=units, description=doc)
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["scene"] = str(scene)
        f.attrs["seeds"] = np.asarray(list(seeds), dtype=np.int64)
        f.attrs["sources"] = json.dumps([_source_name(s) for s in sources])
        f.attrs["boundary_width"] = float(boundary_width)
        f.attrs["boundary_lengths"] = json.dumps(
            {str(k): float(v) for k, v in (boundary_lengths or {}).items()}, sort_keys=True
        )
        h5_attrs(f, params, made_from)


def read_attrs(path: str | Path) -> dict:
    """Root attributes of a tables file, checked; ``seeds`` as a list of int,
    ``sources`` decoded."""
    path = Path(path)
    with h5io.reading(path, TablesFormatError), _open(path) as f:
        return _attrs(path, f)


def _open(path: Path) -> h5py.File:
    return h5io.open_file(path, TablesFormatError, "tables")


def _attrs(path: Path, f: h5py.File) -> dict:
    h5io.format_version(
        f, path, TablesFormatError, FORMAT_VERSION, "rebuild the tables with this package"
    )
    h5io.check_seal(f, path, TablesFormatError)
    for name in ATTRS:
        if name not in f.attrs:
            raise TablesFormatError(f"{path}: attribute {name!r} is missing")
    out = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    out["seeds"] = [int(s) for s in np.atleast_1d(out["seeds"])]
    try:
        out["sources"] = json.loads(out["sources"])
        out["boundary_width"] = float(out["boundary_width"])
        out["boundary_lengths"] = json.loads(out.get("boundary_lengths", "{}"))
        if "made_from" in out:
            out["made_from"] = json.loads(out["made_from"])
    except (TypeError, ValueError) as exc:
        raise TablesFormatError(
            f"{path}: attribute 'sources', 'boundary_width' or "
            f"'boundary_lengths' unreadable ({exc})"
        ) from exc
    return out


def read_tables(path: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Read a per-seed or ensemble tables file: ``(grains_df, contacts_df)``.

    Columns in the documented order and dtypes. Raises :class:`TablesFormatError` naming the
    file and the offending attribute, group or column.
    """
    path = Path(path)
    with h5io.reading(path, TablesFormatError), _open(path) as f:
        _attrs(path, f)
        frames = []
        for gname, cols in TABLES.items():
            data, n = {}, None
            for col, dt in cols.items():
                arr = h5io.read_dataset(
                    f,
                    f"{gname}/{col}",
                    path=path,
                    error=TablesFormatError,
                    kind=np.dtype(dt).kind,
                    shape=(n,),
                )
                n = arr.shape[0]
                data[col] = arr.astype(dt, copy=False)
            frames.append(pd.DataFrame(data, columns=list(cols)))
    return frames[0], frames[1]


def merge_tables(
    paths: Sequence[str | Path],
    out: str | Path,
    *,
    scene: str,
    params: dict | None = None,
    made_from: Mapping | None = None,
) -> dict:
    """Concatenate per-seed tables files into the ensemble file ``out``; return its attributes.

    Every input must be of this format version with the same ``boundary_width``; seeds must not
    repeat. Rows keep their per-seed order, seeds in the order of ``paths``.
    """
    if not paths:
        raise ValueError(f"{out}: no tables files to merge")
    grains, contacts, seeds, lengths, width = [], [], [], {}, None
    for p in paths:
        g, c = read_tables(p)
        a = read_attrs(p)
        if width is None:
            width = a["boundary_width"]
        elif a["boundary_width"] != width:
            raise TablesFormatError(
                f"{p}: boundary_width {a['boundary_width']} differs from {width} of {paths[0]}"
            )
        dup = sorted(set(a["seeds"]) & set(seeds))
        if dup:
            raise TablesFormatError(f"{p}: seeds {dup} already merged from another file")
        seeds += a["seeds"]
        lengths.update(a["boundary_lengths"])
        grains.append(g)
        contacts.append(c)
    g = pd.concat(grains, ignore_index=True)
    c = pd.concat(contacts, ignore_index=True)
    write_tables(
        out,
        g,
        c,
        scene=scene,
        seeds=seeds,
        sources=list(paths),
        boundary_width=width,
        boundary_lengths=lengths,
        params=params,
        made_from=made_from,
    )
    return read_attrs(out)
