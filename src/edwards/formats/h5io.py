"""The one writer and the one checked reader of HDF5 datasets and files of the study.

Every dataset is written by :func:`write_dataset`: chunked, with h5py's Fletcher-32 checksum
filter (verified by HDF5 on every read of a chunk), and with the attributes ``units`` and
``description``. A file's metadata (every attribute of every object, every dataset's name,
dtype and shape) is sealed by :func:`seal` into the root attribute ``digest_sha256``
(SHA-256), which the Fletcher-32 filter does not cover.

Every read goes through :func:`open_file`, :func:`format_version`, :func:`check_seal` and
:func:`read_dataset`, which refuse, naming the file and the dataset: a missing or unreadable
file; a ``format_version`` that is not an integer (1.7, "x") or not the supported one; a soft
or external link anywhere on a dataset's path, a dataset stored in an external file, a
dataset of object or region references, variable-length or string data; an unexpected dtype
kind, number of dimensions or shape; a dataset without the checksum filter; a chunk whose
checksum fails; metadata that does not match its seal. Each error is raised as the reader's
own exception class (``error``), a :class:`ValueError`.

**The whole-file digest, checked before HDF5 reads a byte.** A file written by
:func:`create_file` starts with a 512-byte HDF5 user block (which HDF5 skips) holding
``edwards-sha256 <64 hex digits>\n`` and zeros: the SHA-256 of every byte after the user
block, written after the HDF5 file is closed. :func:`open_file` recomputes it and refuses a
file whose header or digest differs before HDF5 opens it: a corrupted object header can
crash HDF5 itself (a single flipped bit turning a variable-length string attribute into a
variable-length sequence ends the process with SIGSEGV when the attribute is read, h5py
3.16 / HDF5 2.0), so the checks above, which run inside HDF5, cannot be the first line. A
file without the header (it starts with the HDF5 signature: written by an older version of
the package or by another program) is refused like any other.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np

from ..base.atomic import atomic_path

__all__ = [
    "DIGEST_ATTR",
    "USERBLOCK",
    "write_dataset",
    "seal",
    "create_file",
    "stamp",
    "check_file_digest",
    "file_digest",
    "open_file",
    "format_version",
    "check_seal",
    "read_dataset",
    "metadata_digest",
    "reading",
]

#: Root attribute holding the SHA-256 of the file's metadata (:func:`metadata_digest`).
DIGEST_ATTR = "digest_sha256"
#: Bytes at the start of every file (an HDF5 user block) holding the whole-file digest.
USERBLOCK = 512
_MAGIC = b"edwards-sha256 "
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def write_dataset(
    group: h5py.Group, name: str, data, *, units: str, description: str, **attrs
) -> h5py.Dataset:
    """Write ``data`` (an array of at least one dimension; numbers or booleans) as dataset
    ``name`` of ``group``: chunked, Fletcher-32 checksummed, with ``units`` ("1" for a
    dimensionless number, "" for an id or a flag), ``description`` and any further ``attrs``.
    Values are stored exactly (the filter does not change them)."""
    arr = np.asarray(data)
    if arr.ndim == 0:
        raise ValueError(
            f"{group.name}/{name}: a dataset needs at least one dimension "
            f"(store a scalar as an attribute)"
        )
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{group.name}/{name}: dtype {arr.dtype} is not a number or a bool")
    # chunks: one chunk of the whole array up to ~1 MB rows (h5py's guess for larger ones);
    # an empty dataset gets a one-row chunk (a chunk dimension must be >= 1)
    chunks = tuple(max(1, s) for s in arr.shape) if arr.nbytes <= 2**20 else True
    ds = group.create_dataset(
        name,
        data=arr,
        chunks=chunks,
        fletcher32=True,
        maxshape=tuple(None if n == 0 else n for n in arr.shape) if arr.size == 0 else None,
    )
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    for k, v in attrs.items():
        ds.attrs[k] = v
    return ds


@contextlib.contextmanager
def reading(path, error: type[Exception]):
    """Turn any failure inside the block (h5py's OSError, KeyError, RuntimeError, a
    TypeError or UnicodeDecodeError of a corrupted attribute, ...) into ``error`` naming the
    file; the reader's own ``error`` passes unchanged."""
    try:
        yield
    except error:
        raise
    except Exception as exc:  # noqa: BLE001  (a corrupted file can fail anywhere in h5py)
        raise error(
            f"{path}: unreadable, truncated or corrupted ({type(exc).__name__}: {exc})"
        ) from exc


def _value_bytes(v) -> bytes:
    if isinstance(v, str):
        return b"s" + v.encode("utf-8")
    if isinstance(v, bytes):
        return b"b" + v
    a = np.asarray(v)
    if a.dtype.kind == "O":
        return b"o" + repr(a.tolist()).encode("utf-8")
    return f"{a.dtype.str}{a.shape}".encode() + a.tobytes()


def metadata_digest(f: h5py.File) -> str:
    """SHA-256 (hex) over every object's name, kind, and (datasets) dtype and shape, and
    every attribute's name and value, in sorted order; the root's ``digest_sha256`` left out."""
    h = hashlib.sha256()
    names = ["/"]
    f.visit(lambda n: names.append("/" + n))
    for name in sorted(names):
        obj = f[name]
        h.update(name.encode() + b"\0")
        if isinstance(obj, h5py.Dataset):
            h.update(f"D{obj.dtype.str}{obj.shape}".encode())
        else:
            h.update(b"G")
        for k in sorted(obj.attrs):
            if name == "/" and k == DIGEST_ATTR:
                continue
            h.update(k.encode() + b"=" + _value_bytes(obj.attrs[k]) + b"\0")
    return h.hexdigest()


def seal(f: h5py.File) -> None:
    """Store :func:`metadata_digest` in the root attribute ``digest_sha256``; the last step of
    every writer (read back from the open file, as a reader will see it)."""
    f.flush()
    f.attrs[DIGEST_ATTR] = metadata_digest(f)


@contextlib.contextmanager
def create_file(path: str | Path):
    """Write an HDF5 file atomically (:func:`edwards.base.atomic.atomic_path`): yield it open for
    writing (with the user block of the whole-file digest); on leaving the block without an
    exception it is sealed (:func:`seal`), closed, stamped (:func:`stamp`) and renamed to
    ``path``. The one way the study creates HDF5 files."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", userblock_size=USERBLOCK) as f:
            yield f
            seal(f)
        stamp(tmp)


def _sha256_after_userblock(fh) -> str:
    fh.seek(USERBLOCK)
    return hashlib.file_digest(fh, "sha256").hexdigest()


def stamp(path: str | Path) -> None:
    """Write the whole-file digest into the user block of the closed file ``path`` (written
    with a user block of :data:`USERBLOCK` bytes, as :func:`create_file` does): the SHA-256
    of every byte after it."""
    with open(path, "r+b") as fh:
        head = (_MAGIC + _sha256_after_userblock(fh).encode() + b"\n").ljust(USERBLOCK, b"\0")
        fh.seek(0)
        fh.write(head)


def check_file_digest(path: str | Path, error: type[Exception]) -> None:
    """Refuse ``path`` (``error`` naming it) unless its bytes match the digest in its header,
    before HDF5 reads it."""
    with open(path, "rb") as fh:
        head = fh.read(USERBLOCK)
        if head.startswith(_HDF5_SIGNATURE):
            raise error(
                f"{path}: has no whole-file digest (written by an older version or "
                f"another program); regenerate it with this version of the package"
            )
        hexd = head[len(_MAGIC) : len(_MAGIC) + 64]
        tail = head[len(_MAGIC) + 64 :]
        if (
            len(head) < USERBLOCK
            or not head.startswith(_MAGIC)
            or any(c not in b"0123456789abcdef" for c in hexd)
            or tail != b"\n" + b"\0" * (len(tail) - 1)
        ):
            raise error(
                f"{path}: the header of its whole-file digest is corrupted (or it is "
                f"not a file of this package)"
            )
        if _sha256_after_userblock(fh) != hexd.decode():
            raise error(
                f"{path}: its bytes do not match its whole-file SHA-256 digest "
                f"(corrupted or edited after writing)"
            )


def file_digest(path: str | Path, error: type[Exception]) -> str:
    """The whole-file SHA-256 (64 hex digits) of ``path``, after :func:`check_file_digest`
    (a consumer records it as the lineage of its inputs)."""
    check_file_digest(path, error)
    with open(path, "rb") as fh:
        return fh.read(len(_MAGIC) + 64)[len(_MAGIC) :].decode()


def open_file(path: str | Path, error: type[Exception], what: str) -> h5py.File:
    """Open ``path`` read-only after :func:`check_file_digest`; ``error`` names the file if it
    is missing, corrupted or not HDF5."""
    path = Path(path)
    if not path.exists():
        raise error(f"{path}: no such {what} file")
    try:
        check_file_digest(path, error)
    except OSError as exc:
        raise error(f"{path}: unreadable ({exc})") from exc
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise error(f"{path}: not a readable HDF5 file, truncated or corrupted ({exc})") from exc


def format_version(
    f: h5py.File,
    path,
    error: type[Exception],
    supported: int | Sequence[int],
    hint: str = "regenerate it with this version of the package",
) -> int:
    """The root ``format_version``: an integer (not a float, a string or a bool) among
    ``supported``, else ``error`` naming the file and the value."""
    if "format_version" not in f.attrs:
        raise error(f"{path}: attribute 'format_version' is missing")
    v = f.attrs["format_version"]
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise error(f"{path}: attribute 'format_version' = {v!r:.40} is not an integer")
    v = int(v)
    ok = (supported,) if isinstance(supported, int) else tuple(supported)
    if v not in ok:
        raise error(
            f"{path}: format_version {v} is not the supported {' or '.join(map(str, ok))}; {hint}"
        )
    return v


def check_seal(f: h5py.File, path, error: type[Exception]) -> None:
    """Refuse a file whose metadata do not match its ``digest_sha256`` (or that has none)."""
    try:
        stored = f.attrs.get(DIGEST_ATTR)
        actual = metadata_digest(f)
    except (OSError, KeyError, ValueError, RuntimeError) as exc:
        raise error(f"{path}: metadata unreadable, truncated or corrupted ({exc})") from exc
    if stored is None:
        raise error(f"{path}: attribute {DIGEST_ATTR!r} is missing (written without a seal)")
    if isinstance(stored, bytes):
        stored = stored.decode()
    if stored != actual:
        raise error(
            f"{path}: attributes or dataset headers do not match {DIGEST_ATTR!r} "
            f"(corrupted or edited after writing)"
        )


def _hard_path(f: h5py.File, name: str, path, error) -> h5py.HLObject:
    """The object at ``name``, refusing a soft or external link at any level."""
    obj = f
    for part in name.strip("/").split("/"):
        try:
            link = obj.get(part, getlink=True)
        except (OSError, KeyError, ValueError, RuntimeError) as exc:
            raise error(f"{path}: dataset {name!r} unreadable ({exc})") from exc
        if link is None:
            raise error(f"{path}: dataset {name!r} is missing")
        if not isinstance(link, h5py.HardLink):
            raise error(
                f"{path}: {name!r} is reached through a {type(link).__name__}, "
                f"not stored in the file"
            )
        try:
            obj = obj[part]
        except (OSError, KeyError, ValueError, RuntimeError) as exc:
            raise error(f"{path}: dataset {name!r} unreadable ({exc})") from exc
    return obj


def read_dataset(
    f: h5py.File,
    name: str,
    *,
    path,
    error: type[Exception],
    kind: str | None = None,
    ndim: int | None = None,
    shape: tuple | None = None,
) -> np.ndarray:
    """Read dataset ``name`` with every check of the module docstring.

    ``kind``: accepted numpy dtype kinds (e.g. "f", "iu", "b"); ``ndim``, ``shape``: expected
    (``None`` entries of ``shape`` match any length); the Fletcher-32 filter is required.
    """
    ds = _hard_path(f, name, path, error)
    if not isinstance(ds, h5py.Dataset):
        raise error(f"{path}: {name!r} is a group, expected a dataset")
    dt = ds.dtype
    if (
        h5py.check_dtype(ref=dt) is not None
        or h5py.check_dtype(vlen=dt) is not None
        or dt.kind not in "biuf"
    ):
        raise error(
            f"{path}: dataset {name!r} has dtype {dt} (references, strings or "
            f"compound data are not accepted)"
        )
    if kind is not None and dt.kind not in kind:
        raise error(f"{path}: dataset {name!r} has dtype {dt}, expected kind {kind!r}")
    if ndim is not None and ds.ndim != ndim:
        raise error(f"{path}: dataset {name!r} has shape {ds.shape}, expected {ndim} dimension(s)")
    if shape is not None and (
        len(shape) != ds.ndim or any(s is not None and s != t for s, t in zip(shape, ds.shape))
    ):
        raise error(
            f"{path}: dataset {name!r} has shape {ds.shape}, expected "
            f"{tuple('any' if s is None else s for s in shape)}"
        )
    if ds.external:
        raise error(f"{path}: dataset {name!r} is stored in external file(s) {ds.external}")
    if not ds.fletcher32:
        raise error(
            f"{path}: dataset {name!r} has no Fletcher-32 checksum (written by "
            f"another program or version)"
        )
    try:
        return ds[()]
    except (OSError, ValueError, RuntimeError) as exc:
        raise error(
            f"{path}: dataset {name!r} failed its checksum or cannot be read, corrupted ({exc})"
        ) from exc
