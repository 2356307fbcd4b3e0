"""The one HDF5 dataset writer and checked reader (edwards.formats.h5io) and the three file kinds
that use it: checksums, seals, links, references, format versions, and random bit flips."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pandas as pd
import pytest

from edwards.formats import h5io, tables
from edwards import transport
from edwards.tables.loads import packing_tables
from edwards.formats.packing import PackingFormatError, read_packing, write_packing
from helpers import make_packing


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


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"kind": "i"}, r"f\.h5: dataset 'x' has dtype float64, expected kind 'i'"),
        ({"shape": (4,)}, r"f\.h5: dataset 'x' has shape \(5,\), expected \(4,\)"),
        ({"ndim": 2}, r"f\.h5: dataset 'x' has shape \(5,\), expected 2 dimension"),
    ],
)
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
    for name, match in [
        ("soft", "SoftLink"),
        ("ext", "ExternalLink"),
        ("grp/flag", "SoftLink"),
        ("refs", "references"),
        ("text", "references, strings"),
        ("outside", "external file"),
        ("plain", "no Fletcher-32"),
        ("missing", "is missing"),
        ("g", "is a group"),
    ]:
        with pytest.raises(Bad, match=rf"f\.h5: .*'{name}'.*{match}|f\.h5: '{name}'.*{match}"):
            read(path, name)


@pytest.mark.parametrize(
    "value,match",
    [
        (1.7, "is not an integer"),
        ("x", "is not an integer"),
        (True, "is not an integer"),
        (np.float64(1.0), "is not an integer"),
        (3, "format_version 3 is not the supported 1"),
    ],
)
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
    tables.write_tables(
        d / "t.h5", g, c, scene="unit", seeds=[4], sources=["p.h5"], boundary_width=0.5
    )
    theta = transport.synthetic_fabric(300, 60.0, np.random.default_rng(0))
    transport.write_theory(transport.solve(theta, n_loads=8, max_iterations=3), d / "th.h5")
    return d


KINDS = {
    "packing": ("p.h5", read_packing, PackingFormatError),
    "tables": ("t.h5", tables.read_tables, tables.TablesFormatError),
    "theory": ("th.h5", transport.read_theory, transport.TheoryFormatError),
}


def test_every_dataset_of_every_kind_has_units_description_and_a_checksum(written):
    for name, _, _ in KINDS.values():
        with h5py.File(written / name, "r") as f:
            names = []
            f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
            assert names
            for n in names:
                assert f[n].fletcher32, n
                assert "units" in f[n].attrs and f[n].attrs["description"], n
    with h5py.File(written / "th.h5", "r") as f:  # coordinates beside the densities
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
            a, b, equal_nan=np.asarray(a).dtype.kind == "f"
        )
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
        except error as exc:  # only the reader's own error, naming the file
            assert str(path) in str(exc)
            outcomes["refused"] += 1
            continue
        assert _same(ref, got), f"{kind}: a flipped bit was read as different data"
        outcomes["equal"] += 1
    assert outcomes["refused"] > 20  # many bytes of a small file matter (the flips hit)


#: The datatype message HDF5 writes for every ``str`` attribute: version 1, class 9
#: (variable-length), type 1 (string), UTF-8, size 16.
VLEN_STRING = b"\x19\x01\x01\x00\x10\x00\x00\x00"
_CHILD = """
import sys
from edwards.formats import packing as packing_io, tables
from edwards import transport
readers = {"packing": (packing_io.read_packing, packing_io.PackingFormatError),
           "tables": (tables.read_tables, tables.TablesFormatError),
           "theory": (transport.read_theory, transport.TheoryFormatError)}
for arg in sys.argv[1:]:
    kind, path = arg.split("=", 1)
    reader, error = readers[kind]
    try:
        reader(path)
        print("read", path, flush=True)
    except error as exc:
        print("refused", path, "named" if path in str(exc) else "unnamed", flush=True)
"""


def test_flips_that_crash_hdf5_itself_are_refused_before_it_reads_a_byte(written, tmp_path):
    """Bit 1 of the type of a variable-length string attribute's datatype (string becomes
    the undefined type 3) ends the process with SIGSEGV inside HDF5 when the attribute is
    read (h5py 3.16, HDF5 2.0; found by random flips of a smoke tables file, 2 of 4,000).
    The whole-file digest refuses such a file, naming it, before HDF5 opens it. The reads run
    in a child process, so that a crash fails this test instead of ending the session."""
    import subprocess
    import sys

    args = []
    for kind, (name, _, _) in KINDS.items():
        data = (written / name).read_bytes()
        hits = [i for i in range(len(data)) if data.startswith(VLEN_STRING, i)]
        assert len(hits) >= 10, kind  # units and description of every dataset, ...
        for k, i in enumerate(hits[:: max(1, len(hits) // 8)]):
            b = bytearray(data)
            b[i + 1] ^= 0b10
            path = tmp_path / f"{kind}{k}.h5"
            path.write_bytes(bytes(b))
            args.append(f"{kind}={path}")
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, *args], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, f"the reader crashed ({proc.returncode}): {proc.stderr[-2000:]}"
    lines = proc.stdout.splitlines()
    assert len(lines) == len(args) and all(
        line.startswith("refused ") and line.endswith(" named") for line in lines
    ), lines


def test_the_whole_file_digest_and_its_header(written, tmp_path):
    """A file of this package starts with its digest header; a byte changed anywhere after
    it, or in the header, is refused naming the file; a file without a header (an older
    version's or another program's) is refused."""
    src = written / "t.h5"
    data = src.read_bytes()
    assert data.startswith(b"edwards-sha256 ") and data[h5io.USERBLOCK :].startswith(b"\x89HDF")
    h5io.check_file_digest(src, Bad)
    for pos, match in [
        (h5io.USERBLOCK + 100, "do not match its whole-file SHA-256"),
        (len(data) - 1, "do not match its whole-file SHA-256"),
        (3, "header of its whole-file digest is corrupted"),
        (20, "(header of its whole-file digest is corrupted|do not match)"),
        (h5io.USERBLOCK - 1, "header of its whole-file digest is corrupted"),
    ]:
        b = bytearray(data)
        b[pos] ^= 1
        path = tmp_path / "c.h5"
        path.write_bytes(bytes(b))
        with pytest.raises(Bad, match=rf"c\.h5: .*{match}"):
            h5io.check_file_digest(path, Bad)
    old = _file(tmp_path, "old.h5")  # written without the header
    with pytest.raises(Bad, match=r"old\.h5: has no whole-file digest"):
        h5io.open_file(old, Bad, "test")


def test_the_content_comparison_takes_nan_attributes_as_equal(tmp_path):
    """tests/h5compare: two files whose float attributes are NaN in the same places are equal
    by content; a NaN against a number is a difference."""
    from h5compare import h5_differences

    paths = []
    for name, v in (("a", float("nan")), ("b", float("nan")), ("c", 1.0)):
        p = tmp_path / f"{name}.h5"
        with h5py.File(p, "w") as f:
            f.create_group("g").attrs["x"] = v
        paths.append(p)
    assert h5_differences(paths[0], paths[1]) == []
    diffs = h5_differences(paths[0], paths[2])
    assert len(diffs) == 1 and diffs[0].startswith("g@x: ")
