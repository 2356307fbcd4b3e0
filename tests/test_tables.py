"""Per-seed and ensemble tables files: round trip, merge, refusals."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from edwards.formats.tables import CONTACT_COLUMNS, GRAIN_COLUMNS
from edwards.tables.loads import packing_tables
from edwards.formats.tables import (
    TablesFormatError,
    merge_tables,
    read_attrs,
    read_tables,
    write_tables,
)
from helpers import make_packing
from h5edit import resealed


def _write_seed(path, seed, width=2.0):
    g, c = packing_tables(make_packing(n_side=14, seed=seed), width)
    write_tables(
        path,
        g,
        c,
        scene="unit",
        seeds=[seed],
        sources=[f"packings/seed{seed}.h5"],
        boundary_width=width,
        boundary_lengths={seed: 2.4},
        params={"seed": seed},
    )
    return g, c


def test_round_trip_keeps_columns_dtypes_and_values(tmp_path):
    path = tmp_path / "seed3.h5"
    g, c = _write_seed(path, 3)
    gd, cd = read_tables(path)
    assert list(gd.columns) == list(GRAIN_COLUMNS) and list(cd.columns) == list(CONTACT_COLUMNS)
    for df, ref, cols in ((gd, g, GRAIN_COLUMNS), (cd, c, CONTACT_COLUMNS)):
        for col, dt in cols.items():
            assert df[col].dtype == np.dtype(dt), col
            np.testing.assert_array_equal(df[col].to_numpy(), ref[col])
    a = read_attrs(path)
    assert a["format_version"] == 2 and a["scene"] == "unit" and a["seeds"] == [3]
    assert a["sources"] == ["packings/seed3.h5"] and a["boundary_width"] == 2.0
    assert a["boundary_lengths"] == {"3": 2.4}
    assert "git_commit" in a and "versions" in a and '"seed": 3' in a["parameters"]
    with h5py.File(path) as f:  # one 1-D dataset per column
        assert all(f["grains"][k].ndim == 1 for k in GRAIN_COLUMNS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seed3.h5"]  # no temporary left


def test_absolute_sources_are_stored_by_name(tmp_path):
    g, c = packing_tables(make_packing(n_side=10), 1.0)
    write_tables(
        tmp_path / "t.h5",
        g,
        c,
        scene="unit",
        seeds=[1],
        sources=[tmp_path / "seed1.h5"],
        boundary_width=1.0,
    )
    assert read_attrs(tmp_path / "t.h5")["sources"] == ["seed1.h5"]


def test_merge_concatenates_seeds_and_records_sources(tmp_path):
    parts = [_write_seed(tmp_path / f"seed{s}.h5", s) for s in (1, 2)]
    out = tmp_path / "ensemble.h5"
    a = merge_tables([tmp_path / "seed1.h5", tmp_path / "seed2.h5"], out, scene="unit")
    assert a["seeds"] == [1, 2]
    assert a["sources"] == ["seed1.h5", "seed2.h5"]
    g, c = read_tables(out)
    assert len(g) == sum(len(p[0]["grain"]) for p in parts)
    assert len(c) == sum(len(p[1]["grain"]) for p in parts)
    assert g.groupby("seed").size().to_dict() == {
        1: len(parts[0][0]["grain"]),
        2: len(parts[1][0]["grain"]),
    }
    np.testing.assert_array_equal(g.loc[g.seed == 2, "w_x"].to_numpy(), parts[1][0]["w_x"])


def test_merge_refuses_repeated_seeds_and_mixed_widths(tmp_path):
    _write_seed(tmp_path / "a.h5", 1)
    _write_seed(tmp_path / "b.h5", 1)
    _write_seed(tmp_path / "c.h5", 2, width=3.0)
    with pytest.raises(TablesFormatError, match=r"b\.h5: seeds \[1\] already merged"):
        merge_tables([tmp_path / "a.h5", tmp_path / "b.h5"], tmp_path / "e.h5", scene="unit")
    with pytest.raises(TablesFormatError, match=r"c\.h5: boundary_width 3\.0 differs"):
        merge_tables([tmp_path / "a.h5", tmp_path / "c.h5"], tmp_path / "e.h5", scene="unit")
    assert not (tmp_path / "e.h5").exists()


def test_reader_refuses_other_versions_and_missing_columns(tmp_path):
    path = tmp_path / "seed1.h5"
    _write_seed(path, 1)
    with resealed(path) as f:
        f.attrs["format_version"] = 1
    with pytest.raises(TablesFormatError, match=r"seed1\.h5: format_version 1"):
        read_tables(path)
    _write_seed(path, 1)
    with resealed(path) as f:
        del f["grains/s"]
    with pytest.raises(TablesFormatError, match=r"seed1\.h5: dataset 'grains/s' is missing"):
        read_tables(path)
    _write_seed(path, 1)
    with resealed(path) as f:
        del f.attrs["seeds"]
    with pytest.raises(TablesFormatError, match=r"seed1\.h5: attribute 'seeds' is missing"):
        read_tables(path)
    with pytest.raises(TablesFormatError, match="no such tables file"):
        read_tables(tmp_path / "nope.h5")
