"""The packing file format, and clear errors for bad HDF5 inputs across every reader."""

from __future__ import annotations

import numpy as np
import pytest

from edwards import dem, transport
from edwards.formats import tables
from edwards.formats.packing import (
    ATTRS,
    FORMAT_VERSION,
    PackingFormatError,
    read_packing,
    write_packing,
)
from edwards.formats.h5io import write_dataset
from h5edit import resealed


@pytest.fixture(scope="module")
def packing():
    pk = dem.pack(60, 1.0, 1.5, 1e-3, 4).packing
    pk.attrs.update(versions="{}", git_commit="test", parameters="{}")
    return pk


def test_round_trip_keeps_every_array_and_attribute(tmp_path, packing):
    path = tmp_path / "p.h5"
    write_packing(path, packing)
    back = read_packing(path)
    for name in (
        "positions",
        "radii",
        "walls",
        "residual_force",
        "z",
        "rattler",
        "contact_i",
        "contact_j",
        "contact_overlap",
        "contact_force",
        "contact_angle",
    ):
        assert np.array_equal(getattr(back, name), getattr(packing, name)), name
    assert back.attrs["format_version"] == FORMAT_VERSION
    for key in ATTRS:
        assert key in back.attrs
    assert [p.name for p in tmp_path.iterdir()] == ["p.h5"]  # no temporary left


def test_interrupted_write_leaves_no_file(tmp_path, packing, monkeypatch):
    path = tmp_path / "p.h5"

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("edwards.base.atomic.os.replace", boom)
    with pytest.raises(KeyboardInterrupt):
        write_packing(path, packing)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("drop", ["positions", "contacts/force", "@seed", "@contact_threshold"])
def test_missing_field_is_named(tmp_path, packing, drop):
    path = tmp_path / "p.h5"
    write_packing(path, packing)
    with resealed(path) as f:
        if drop.startswith("@"):
            del f.attrs[drop[1:]]
        else:
            del f[drop]
    with pytest.raises(PackingFormatError, match=f"{path}.*{drop.lstrip('@')}"):
        read_packing(path)


def test_wrong_shape_is_named(tmp_path, packing):
    path = tmp_path / "p.h5"
    write_packing(path, packing)
    with resealed(path) as f:
        del f["radii"]
        write_dataset(f, "radii", np.ones(3), units="length", description="radii")
    with pytest.raises(PackingFormatError, match="'radii' has shape"):
        read_packing(path)


def _theory_file(tmp_path):
    theta = transport.synthetic_fabric(300, 60.0, np.random.default_rng(0))
    res = transport.solve(theta, n_loads=8, max_iterations=5)
    return transport.write_theory(res, tmp_path / "theory.h5")


def _tables_file(tmp_path, packing):
    from edwards.tables.loads import packing_tables

    g, c = packing_tables(packing, 0.5)
    path = tmp_path / "tables.h5"
    tables.write_tables(path, g, c, scene="t", seeds=[4], sources=["p.h5"], boundary_width=0.5)
    return path


@pytest.mark.parametrize("kind", ["packing", "tables", "theory"])
@pytest.mark.parametrize("damage", ["truncated", "garbage", "old_version", "missing"])
def test_bad_inputs_give_an_error_naming_the_file(tmp_path, packing, kind, damage):
    if kind == "packing":
        path, reader, error = tmp_path / "p.h5", read_packing, PackingFormatError
        write_packing(path, packing)
    elif kind == "tables":
        path, reader, error = (
            _tables_file(tmp_path, packing),
            tables.read_tables,
            tables.TablesFormatError,
        )
    else:
        path, reader, error = (
            _theory_file(tmp_path),
            transport.read_theory,
            transport.TheoryFormatError,
        )
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00not an HDF5 file" * 64)
    elif damage == "old_version":
        with resealed(path) as f:
            f.attrs["format_version"] = 0
    else:
        path.unlink()
    with pytest.raises(error, match=str(path)):
        reader(path)


# ---------------------------------------------------------------------- issue: every reader checked
def _written(tmp_path, packing, name="p.h5"):
    path = tmp_path / name
    write_packing(path, packing)
    return path


def test_bit_flipped_contact_ids_are_refused_by_the_reader_with_the_file_named(tmp_path, packing):
    path = _written(tmp_path, packing)
    with resealed(path) as f:
        i = f["contacts/i"][()]
        i[0] = 600 + packing.n_grains  # a flipped bit: an id beyond the grains
        f["contacts/i"][...] = i
    with pytest.raises(PackingFormatError, match=r"p\.h5: dataset 'contacts/i' holds grain ids"):
        read_packing(path)


def test_truncated_packing_is_a_format_error_naming_the_file(tmp_path, packing):
    path = _written(tmp_path, packing)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(PackingFormatError, match=r"p\.h5: "):
        read_packing(path)


def test_report_and_fig2_read_packings_through_the_checks(tmp_path, packing):
    from edwards.figures import specs
    from edwards.report import sections as report

    path = _written(tmp_path, packing)
    with resealed(path) as f:
        f.attrs["format_version"] = 99
    with pytest.raises(PackingFormatError, match=r"p\.h5: format_version 99"):
        report.read_packing_attrs([path])
    with pytest.raises(PackingFormatError, match=r"p\.h5: format_version 99"):
        specs.load_inputs({"packing": path})
    trunc = _written(tmp_path, packing, "t.h5")
    trunc.write_bytes(trunc.read_bytes()[:2000])
    with pytest.raises(PackingFormatError, match=r"t\.h5: "):
        report.read_packing_attrs([trunc])
