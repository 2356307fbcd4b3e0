"""Checked readers of the JSON results: ``dem_fits.json`` and ``fit_parameters.json``.

Every consumer (figures, report, speed-accuracy table) reads these files through
:func:`read_dem_fits` and :func:`read_fit_parameters`, which refuse a missing, truncated or
non-JSON file, a top-level value that is not an object, a version that is not the supported
integer, content that does not match its ``digest_sha256`` (written by
:func:`write_result_json`), and a missing or mistyped required field, with :class:`ResultsFormatError` naming the file and the field. HDF5 files have their
own readers (:func:`edwards.formats.packing.read_packing`, :func:`edwards.formats.tables.read_tables`,
:func:`edwards.transport.read_theory`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

#: Required fields of ``dem_fits.json`` (written by :func:`edwards.stats.ensemble.dem_summary` and the
#: rule ``dem_fits``) and their JSON types.
DEM_FITS_FIELDS = {"n_packings": int, "seeds": list, "n_interior_grains": int,
                   "n_rattlers": int, "n_nonrattlers": int, "mean_Z_nonrattler": (int, float),
                   "Z_count": dict, "Z_fraction": dict, "sigma": dict, "beta": dict,
                   "pf_features": dict}
#: Required fields of each entry of ``sigma`` / ``beta``.
FIT_ENTRY_FIELDS = ("value", "ci95", "n", "status")
#: Required fields of ``pf_features``.
PF_FIELDS = ("p0", "peak", "tail_slope", "p0_positive", "n_contacts")
#: Version of the ``fit_parameters.json`` format (the contract between the writer,
#: :func:`edwards.report.parameters.fit_parameters`, and the readers; the writer imports it from here).
SCHEMA_VERSION = 4
#: dem_fits.json format version (2: every estimator of edwards.stats.fits per population, sigma_sd).
DEM_FITS_VERSION = 2
#: Required fields of ``fit_parameters.json`` (schema in :mod:`edwards.report.parameters`).
FIT_PARAMETERS_FIELDS = {"schema_version": int, "scene": str, "scene_parameters": dict,
                         "dem": dict, "theory": dict, "claims": list, "anisotropic": bool,
                         "timings": dict, "provenance": dict}


#: Field of every JSON result holding the SHA-256 of the rest (:func:`json_digest`).
DIGEST_FIELD = "digest_sha256"


class ResultsFormatError(ValueError):
    """A JSON result file that is missing, truncated or lacks a field; names file and field."""


def json_digest(obj: Mapping) -> str:
    """SHA-256 (hex) of ``obj`` without its :data:`DIGEST_FIELD`, as canonical JSON (sorted
    keys, no spaces)."""
    import hashlib

    body = {k: v for k, v in obj.items() if k != DIGEST_FIELD}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def write_result_json(path: str | Path, obj: Mapping) -> Path:
    """Write ``obj`` atomically as JSON with its digest (:data:`DIGEST_FIELD`), computed on the
    object as a reader will parse it (keys as strings)."""
    from ..base.atomic import write_json

    parsed = json.loads(json.dumps(dict(obj), allow_nan=False))
    parsed.pop(DIGEST_FIELD, None)
    parsed[DIGEST_FIELD] = json_digest(parsed)
    return write_json(path, parsed)


def _check_digest(path: Path, obj: Mapping) -> None:
    if DIGEST_FIELD not in obj:
        raise ResultsFormatError(f"{path}: field '{DIGEST_FIELD}' is missing (not written by "
                                 f"this package, or by an older version); rebuild it")
    if obj[DIGEST_FIELD] != json_digest(obj):
        raise ResultsFormatError(f"{path}: content does not match '{DIGEST_FIELD}' (edited or "
                                 f"corrupted after writing); rebuild it")


def _check_version(path: Path, obj: Mapping, field: str, supported: int, hint: str) -> None:
    v = obj.get(field)
    if v is None:
        raise ResultsFormatError(f"{path}: field '{field}' is missing")
    if isinstance(v, bool) or not isinstance(v, int):
        raise ResultsFormatError(f"{path}: field '{field}' = {v!r:.40} is not an integer")
    if v != supported:
        raise ResultsFormatError(f"{path}: {field} {v} is not the supported {supported}; {hint}")


def read_json_object(path: str | Path, what: str) -> dict:
    """The JSON object in ``path`` (``what`` names the file kind in messages)."""
    path = Path(path)
    if not path.exists():
        raise ResultsFormatError(f"{path}: no such {what} file")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsFormatError(f"{path}: not valid JSON, truncated or corrupted ({exc})") \
            from exc
    if not isinstance(obj, dict):
        raise ResultsFormatError(f"{path}: expected a JSON object, found "
                                 f"{type(obj).__name__}")
    return obj


def _require(path: Path, obj: Mapping, fields: Mapping, where: str = "") -> None:
    for name, kind in fields.items():
        if name not in obj:
            raise ResultsFormatError(f"{path}: field '{where}{name}' is missing")
        v = obj[name]
        if kind is not None and (not isinstance(v, kind) or isinstance(v, bool)
                                 and kind is not bool):
            raise ResultsFormatError(f"{path}: field '{where}{name}' = {v!r:.60} is not "
                                     f"of the expected type")


def read_dem_fits(path: str | Path) -> dict:
    """``dem_fits.json`` checked: the fields of :data:`DEM_FITS_FIELDS`, every ``sigma`` and
    ``beta`` entry with :data:`FIT_ENTRY_FIELDS` (``value`` a number or null) and the P_f
    features of :data:`PF_FIELDS`."""
    path = Path(path)
    obj = read_json_object(path, "DEM fits")
    _check_version(path, obj, "format_version", DEM_FITS_VERSION, "rerun the dem_fits rule")
    _check_digest(path, obj)
    _require(path, obj, DEM_FITS_FIELDS)
    for q in ("sigma", "beta"):
        if "all" not in obj[q]:
            raise ResultsFormatError(f"{path}: field '{q}.all' is missing")
        for key, entry in obj[q].items():
            if not isinstance(entry, dict):
                raise ResultsFormatError(f"{path}: field '{q}.{key}' is not an object")
            _require(path, entry, dict.fromkeys(FIT_ENTRY_FIELDS), f"{q}.{key}.")
            v = entry["value"]
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ResultsFormatError(f"{path}: field '{q}.{key}.value' = {v!r:.60} is "
                                         f"neither a number nor null")
    _require(path, obj["pf_features"], dict.fromkeys(PF_FIELDS), "pf_features.")
    return obj


def read_fit_parameters(path: str | Path) -> dict:
    """``fit_parameters.json`` checked: :data:`FIT_PARAMETERS_FIELDS` and
    :data:`SCHEMA_VERSION`."""
    path = Path(path)
    obj = read_json_object(path, "fit parameters")
    _check_version(path, obj, "schema_version", SCHEMA_VERSION, "rebuild the report")
    _check_digest(path, obj)
    _require(path, obj, FIT_PARAMETERS_FIELDS)
    return obj
