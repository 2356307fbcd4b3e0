"""The one HDF5 dataset writer and checked reader (edwards.h5io) and the three file kinds that
use it: checksums, seals, links, references, format versions, and random bit flips."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pandas as pd
import pytest

from edwards import h5io, tables, transport
from edwards.loads import packing_tables
from edwards.packing_io import PackingFormatError, read_packing, write_packing
from test_loads import make_packing


class Bad(ValueError):
    pass


def _file(tmp_path, name="f.h5"):
    path = tmp_path / name
    with h5py.File(path, "w") as f:
        f.attrs["format_version"] = 1
        h5io.write_dataset(f, "x", np.arange(5.0), units="length", description="five numbers")
        g = f.create_group("g")
        h5io.write_dataset(g, "flag", np.array([True, False]), units="", description="flags")
        h5io.write_dataset(g, "empty", np.zeros((0, 2)), units="1", description="no rows")
        h5io.seal(f)
    return path


def read(path, name, **kw):
    with h5py.File(path, "r") as f:
        return h5io.read_dataset(f, name, path=path, error=Bad, **kw)


def test_datasets_are_checksummed_chunked_documented_and_exact(tmp_path):
    path = _file(tmp_path)
    with h5py.File(path, "r") as f:
        for name in ("x", "g/flag", "g/empty"):
            ds = f[name]
            assert ds.fletcher32 and ds.chunks is not None
            assert ds.attrs["units"] in ("length", "", "1") and ds.attrs["description"]
        h5io.check_seal(f, path, Bad)
    assert np.array_equal(read(path, "x", kind="f", shape=(5,)), np.arange(5.0))
    assert read(path, "g/flag", kind="b").tolist() == [True, False]
    assert read(path, "g/empty", shape=(None, 2)).shape == (0, 2)
    with pytest.raises(ValueError, match="at least one dimension"):
        with h5py.File(tmp_path / "s.h5", "w") as f:
            h5io.write_dataset(f, "s", 1.0, units="1", description="scalar")


@pytest.mark.parametrize("kw,match", [
    ({"kind": "i"}, r"f\.h5: dataset 'x' has dtype float64, expected kind 'i'"),
    ({"shape": (4,)}, r"f\.h5: dataset 'x' has shape \(5,\), expected \(4,\)"),
    ({"ndim": 2}, r"f\.h5: dataset 'x' has shape \(5,\), expected 2 dimension"),
])
def test_dtype_and_shape_are_checked(tmp_path, kw, match):
    path = _file(tmp_path)
    with pytest.raises(Bad, match=match):
        read(path, "x", **kw)


def test_links_references_strings_and_external_storage_are_refused(tmp_path):
    path = _file(tmp_path)
    other = _file(tmp_path, "other.h5")
    raw = tmp_path / "raw.bin"
    raw.write_bytes(np.arange(5.0).tobytes())
    with h5py.File(path, "a") as f:
        f["soft"] = h5py.SoftLink("/x")
        f["ext"] = h5py.ExternalLink(str(other), "/x")
        f["grp"] = h5py.SoftLink("/g")
        f.create_dataset("refs", data=np.array([f["x"].ref, f["g"].ref], dtype=h5py.ref_dtype))
        f.create_dataset("text", data=np.array([b"ab", b"cd"]))
        f.create_dataset("outside", shape=(5,), dtype="f8", external=[(str(raw), 0, 40)])
        f.create_dataset("plain", data=np.arange(5.0))
    for name, match in [("soft", "SoftLink"), ("ext", "ExternalLink"), ("grp/flag", "SoftLink"),
                        ("refs", "references"), ("text", "references, strings"),
                        ("outside", "external file"), ("plain", "no Fletcher-32"),
                        ("missing", "is missing"), ("g", "is a group")]:
        with pytest.raises(Bad, match=rf"f\.h5: .*'{name}'.*{match}|f\.h5: '{name}'.*{match}"):
            read(path, name)


@pytest.mark.parametrize("value,match", [(1.7, "is not an integer"), ("x", "is not an integer"),
                                         (True, "is not an integer"),
                                         (np.float64(1.0), "is not an integer"),
                                         (3, "format_version 3 is not the supported 1")])
def test_format_version_must_be_a_supported_integer(tmp_path, value, match):
    path = _file(tmp_path)
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = value
    with h5py.File(path, "r") as f, pytest.raises(Bad, match=rf"f\.h5: .*{match}"):
        h5io.format_version(f, path, Bad, 1)


def test_the_seal_catches_edited_attributes_and_replaced_datasets(tmp_path):
    path = _file(tmp_path)
    with h5py.File(path, "a") as f:
        f["x"].attrs["units"] = "inch"
    with h5py.File(path, "r") as f, pytest.raises(Bad, match=r"f\.h5: attributes or dataset"):
        h5io.check_seal(f, path, Bad)
    path = _file(tmp_path)
    with h5py.File(path, "a") as f:
        del f["x"]
        h5io.write_dataset(f, "x", np.arange(6.0), units="length", description="five numbers")
    with h5py.File(path, "r") as f, pytest.raises(Bad, match="do not match"):
        h5io.check_seal(f, path, Bad)
    with h5py.File(path, "a") as f:
        del f.attrs[h5io.DIGEST_ATTR]
    with h5py.File(path, "r") as f, pytest.raises(Bad, match="digest_sha256' is missing"):
        h5io.check_seal(f, path, Bad)


# ----------------------------------------------------------------------------- the file kinds
@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """One packing, tables and theory file written by this package (small)."""
    d = tmp_path_factory.mktemp("kinds")
    packing = make_packing()
    write_packing(d / "p.h5", packing)
    g, c = packing_tables(packing, 0.5)
    tables.write_tables(d / "t.h5", g, c, scene="unit", seeds=[4], sources=["p.h5"],
                        boundary_width=0.5)
    theta = transport.synthetic_fabric(300, 60.0, np.random.default_rng(0))
    transport.write_theory(transport.solve(theta, n_loads=8, max_iterations=3), d / "th.h5")
    return d


KINDS = {"packing": ("p.h5", read_packing, PackingFormatError),
         "tables": ("t.h5", tables.read_tables, tables.TablesFormatError),
         "theory": ("th.h5", transport.read_theory, transport.TheoryFormatError)}


def test_every_dataset_of_every_kind_has_units_description_and_a_checksum(written):
    for name, _, _ in KINDS.values():
        with h5py.File(written / name, "r") as f:
            names = []
            f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
            assert names
            for n in names:
                assert f[n].fletcher32, n
                assert "units" in f[n].attrs and f[n].attrs["description"], n
    with h5py.File(written / "th.h5", "r") as f:   # coordinates beside the densities
        for n in ("P_f", "P_ftheta", "P_s"):
            edges = __import__("json").loads(f[f"densities/{n}"].attrs["bin_edges"])
            assert [f[e].shape[0] - 1 for e in edges] == list(f[f"densities/{n}"].shape)


def _same(a, b) -> bool:
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, x.name), getattr(b, x.name)) for x in dataclasses.fields(a))
    if isinstance(a, pd.DataFrame):
        return a.equals(b)
    if isinstance(a, dict):
        return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(
            a, b, equal_nan=np.asarray(a).dtype.kind == "f")
    return a == b or (a != a and b != b)


@pytest.mark.parametrize("kind", list(KINDS))
def test_random_bit_flips_are_refused_naming_the_file_or_change_nothing(written, tmp_path, kind):
    name, reader, error = KINDS[kind]
    ref = reader(written / name)
    data = (written / name).read_bytes()
    rng = np.random.default_rng(25)
    path = tmp_path / name
    outcomes = {"refused": 0, "equal": 0}
    for _ in range(150):
        b = bytearray(data)
        b[int(rng.integers(len(b)))] ^= 1 << int(rng.integers(8))
        path.write_bytes(bytes(b))
        try:
            got = reader(path)
        except error as exc:             # only the reader's own error, naming the file
            assert str(path) in str(exc)
            outcomes["refused"] += 1
            continue
        assert _same(ref, got), f"{kind}: a flipped bit was read as different data"
        outcomes["equal"] += 1
    assert outcomes["refused"] > 20      # many bytes of a small file matter (the flips hit)
