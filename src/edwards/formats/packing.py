"""The packing file: one blocked DEM packing in HDF5, written atomically, read with checks.

Format version 3 (``attrs['format_version'] == 3``): the file starts with its whole-file
SHA-256 (:mod:`edwards.formats.h5io`). Files of versions 1 and 2 (no whole-file digest) are
refused; their packings came from an earlier DEM and are rebuilt by the workflow. Lengths in units
where the smallest configured diameter is the configured ``diameter_min`` (1.0 in the paper); forces
in units of the spring constant times length (k = 1); the cell is centred on the origin.

Datasets
--------
``positions``        (N, 2) float64   grain centres x, y
``radii``            (N,)   float64   grain radii (diameter / 2)
``walls``            (4,)   float64   x_min, x_max, y_min, y_max of the hard walls
``residual_force``   (N, 2) float64   net force on each grain (contacts and walls)
``z``                (N,)   int32    contacts per grain: counted contacts (overlap >
                                      ``contact_threshold``), walls included; for a
                                      non-rattler only contacts with non-rattlers
``rattler``          (N,)   bool     fewer than 3 contacts after iterative removal
``contacts/i``       (M,)   int64    first grain of the contact
``contacts/j``       (M,)   int64    second grain (> i), or a wall: -1 x_min, -2 x_max,
                                      -3 y_min, -4 y_max
``contacts/overlap`` (M,)   float64   r_i + r_j - |x_i - x_j| (or r_i - distance to the wall) > 0
``contacts/force``   (M,)   float64   normal force magnitude k * overlap
``contacts/angle``   (M,)   float64   direction from the centre of i towards j (or towards
                                      the wall), radians in (-pi, pi]

Every dataset is chunked with the Fletcher-32 checksum filter and carries ``units`` and
``description`` attributes; the root attribute ``digest_sha256`` seals the metadata
(:mod:`edwards.formats.h5io`). Every overlapping pair appears once (i < j). A contact counts toward
Z only if its overlap exceeds ``contact_threshold``.

Attributes
----------
``format_version``, ``seed``, ``n_grains``, ``pressure_target``, ``pressure`` (virial, wall
contacts included), ``packing_fraction`` (grain area / cell area), ``max_force_ratio``
(max |net force| / mean contact force), ``force_tolerance``, ``pressure_tolerance``,
``fire_steps``, ``newton_steps``, ``wall_seconds``, ``spring_constant``, ``grain_mass``,
``protocol`` (text), ``diameter_min``, ``diameter_max``, ``contact_threshold``,
``mean_contact_force``, ``n_rattlers``, ``package_version``, ``versions`` (JSON),
``git_commit``, ``parameters`` (JSON); the virial stress tensor ``stress_xx``, ``stress_yy``,
``stress_xy`` (units of k, wall contacts included; ``pressure`` = (stress_xx + stress_yy) / 2)
and ``stress_ratio_target`` (the target stress_xx / stress_yy, 1 for an isotropic packing),
written by every packing run of this version and not required of older files; likewise
``minimiser`` (the slow phase's, ``fire`` or ``lbfgs``) and ``lbfgs_evaluations`` (its
L-BFGS force evaluations, 0 for FIRE). The walls
are the true ones: x_max - x_min and y_max - y_min differ in a biaxial packing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from . import h5io

#: 3: the whole-file digest; every dataset Fletcher-32 checksummed with ``units`` and
#: ``description``, the metadata sealed (:mod:`edwards.formats.h5io`). Earlier versions are refused.
FORMAT_VERSION = 3
SUPPORTED_VERSIONS = (3,)

DATASETS = ("positions", "radii", "walls", "residual_force", "z", "rattler")
CONTACT_DATASETS = ("i", "j", "overlap", "force", "angle")
#: (units, description) of every dataset; lengths in the units of the configured diameters,
#: forces in units of k x length (k = 1).
DATASET_DOCS = {
    "positions": ("length", "grain centres x, y"),
    "radii": ("length", "grain radii (diameter / 2)"),
    "walls": ("length", "x_min, x_max, y_min, y_max of the hard walls"),
    "residual_force": ("k length", "net force on each grain (contacts and walls), x, y"),
    "z": (
        "",
        "counted contacts per grain, walls included; for a non-rattler only contacts "
        "with non-rattlers",
    ),
    "rattler": ("", "fewer than 3 contacts after iterative removal"),
    "contacts/i": ("", "first grain of the contact (row of positions)"),
    "contacts/j": ("", "second grain (> i), or a wall: -1 x_min, -2 x_max, -3 y_min, -4 y_max"),
    "contacts/overlap": ("length", "r_i + r_j - |x_i - x_j| (or r_i - distance to the wall)"),
    "contacts/force": ("k length", "normal force magnitude k x overlap"),
    "contacts/angle": (
        "rad",
        "direction from the centre of i towards j (or the wall), in (-pi, pi]",
    ),
}
#: dtype kinds accepted on reading
_KINDS = {
    "positions": "f",
    "radii": "f",
    "walls": "f",
    "residual_force": "f",
    "z": "iu",
    "rattler": "b",
    "contacts/i": "iu",
    "contacts/j": "i",
    "contacts/overlap": "f",
    "contacts/force": "f",
    "contacts/angle": "f",
}
ATTRS = (
    "format_version",
    "seed",
    "n_grains",
    "pressure_target",
    "pressure",
    "packing_fraction",
    "max_force_ratio",
    "force_tolerance",
    "pressure_tolerance",
    "fire_steps",
    "wall_seconds",
    "spring_constant",
    "protocol",
    "diameter_min",
    "diameter_max",
    "contact_threshold",
    "package_version",
)

#: Wall ids used in ``contacts/j`` (the one definition: loads, tables and figures use it).
WALL_IDS = {"x_min": -1, "x_max": -2, "y_min": -3, "y_max": -4}
#: The lowest wall id.
WALL_ID_MIN = min(WALL_IDS.values())


class PackingFormatError(ValueError):
    """A packing file that is missing, truncated, corrupted or of another format version."""


@dataclass(repr=False)
class Packing:
    """A blocked packing as held in memory. Shapes as in the module docstring."""

    positions: np.ndarray
    radii: np.ndarray
    walls: np.ndarray
    residual_force: np.ndarray
    z: np.ndarray
    rattler: np.ndarray
    contact_i: np.ndarray
    contact_j: np.ndarray
    contact_overlap: np.ndarray
    contact_force: np.ndarray
    contact_angle: np.ndarray
    attrs: dict = field(default_factory=dict)

    @property
    def n_grains(self) -> int:
        return int(self.radii.shape[0])

    def __repr__(self) -> str:
        """One line: grains, contacts, rattlers and the recorded scene, seed and pressure (the
        arrays are attributes: ``positions``, ``radii``, ``contact_force``, ...)."""
        a = self.attrs
        known = {k: a[k] for k in ("scene", "seed", "pressure", "packing_fraction") if k in a}
        extra = "".join(
            f", {k}={v!r}"
            if isinstance(v, str)
            else f", {k}={float(v):.6g}"
            if k != "seed"
            else f", seed={int(v)}"
            for k, v in known.items()
        )
        return (
            f"Packing(n_grains={self.n_grains}, n_contacts={int(self.contact_i.shape[0])}, "
            f"n_rattlers={int(np.count_nonzero(self.rattler))}{extra})"
        )


def write_packing(path: str | Path, packing: Packing) -> None:
    """Write ``packing`` to ``path`` atomically (temporary file in the same folder, then rename).

    An interrupted write leaves no file at ``path``. ``packing.attrs`` must hold every name in
    :data:`ATTRS` except ``format_version``, which is set here.
    """
    with h5io.create_file(path) as f:
        for name in DATASETS:
            h5io.write_dataset(
                f,
                name,
                getattr(packing, name),
                units=DATASET_DOCS[name][0],
                description=DATASET_DOCS[name][1],
            )
        g = f.create_group("contacts")
        for name in CONTACT_DATASETS:
            units, doc = DATASET_DOCS[f"contacts/{name}"]
            h5io.write_dataset(
                g, name, getattr(packing, f"contact_{name}"), units=units, description=doc
            )
        f.attrs["format_version"] = FORMAT_VERSION
        for k, v in packing.attrs.items():
            if k not in ("format_version", h5io.DIGEST_ATTR):
                f.attrs[k] = v


def read_packing(path: str | Path) -> Packing:
    """Read a packing file, checking the format version, every documented field, the shapes
    and the contacts' grain and wall ids (:func:`check_contacts`).

    The one reader of packing files (tables, figures and the report use it). Raises
    :class:`PackingFormatError` naming the file and the first missing or bad field.
    """
    path = Path(path)
    with h5io.reading(path, PackingFormatError):
        with h5io.open_file(path, PackingFormatError, "packing") as f:
            attrs, data = _read_fields(path, f)
        _check_shapes(path, attrs, data)
        packing = Packing(attrs=attrs, **data)
        check_contacts(packing, str(path))
    return packing


def _read_fields(path: Path, f: h5py.File) -> tuple[dict, dict]:
    """Attributes and datasets of an open packing file, version and presence checked."""
    h5io.format_version(f, path, PackingFormatError, SUPPORTED_VERSIONS)
    h5io.check_seal(f, path, PackingFormatError)
    for name in ATTRS:
        if name not in f.attrs:
            raise PackingFormatError(f"{path}: attribute {name!r} is missing")
    data = {}
    for name in (*DATASETS, *(f"contacts/{c}" for c in CONTACT_DATASETS)):
        key = name.replace("contacts/", "contact_")
        data[key] = h5io.read_dataset(
            f, name, path=path, error=PackingFormatError, kind=_KINDS[name]
        )
    attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    return attrs, data


def _check_shapes(path: Path, attrs: dict, data: dict) -> None:
    n = int(attrs["n_grains"])
    shapes = {
        "positions": (n, 2),
        "radii": (n,),
        "walls": (4,),
        "residual_force": (n, 2),
        "z": (n,),
        "rattler": (n,),
    }
    for name, shape in shapes.items():
        if data[name].shape != shape:
            raise PackingFormatError(
                f"{path}: dataset {name!r} has shape {data[name].shape}, expected {shape}"
            )
    m = data["contact_i"].shape
    for name in CONTACT_DATASETS:
        if data[f"contact_{name}"].shape != m:
            raise PackingFormatError(
                f"{path}: dataset 'contacts/{name}' has shape "
                f"{data[f'contact_{name}'].shape}, expected {m}"
            )


def check_contacts(packing: Packing, source: str = "<packing>") -> None:
    """Raise :class:`PackingFormatError` naming ``source`` and the field if contacts are invalid:
    grain ids outside [0, N), a second id that is neither a larger grain id nor a wall id
    (:data:`WALL_IDS`), non-finite forces, angles or overlaps, or no ``contact_threshold``."""
    n = packing.n_grains
    i = np.asarray(packing.contact_i)
    j = np.asarray(packing.contact_j)
    if "contact_threshold" not in packing.attrs:
        raise PackingFormatError(f"{source}: attribute 'contact_threshold' is missing")
    if i.size and (i.min() < 0 or i.max() >= n):
        raise PackingFormatError(
            f"{source}: dataset 'contacts/i' holds grain ids outside "
            f"[0, {n}) (min {i.min()}, max {i.max()})"
        )
    bad = ((j >= 0) & ((j >= n) | (j <= i))) | (j < WALL_ID_MIN)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise PackingFormatError(
            f"{source}: dataset 'contacts/j' row {k} = {int(j[k])} for i = "
            f"{int(i[k])} (need i < j < {n}, or a wall id "
            f"{WALL_ID_MIN}..-1)"
        )
    for name in ("force", "angle", "overlap"):
        v = np.asarray(getattr(packing, f"contact_{name}"))
        if not np.all(np.isfinite(v)):
            raise PackingFormatError(f"{source}: dataset 'contacts/{name}' holds non-finite values")
