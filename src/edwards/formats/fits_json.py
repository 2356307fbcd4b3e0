"""The JSON results between stages: ``dem_fits.json`` (the DEM's fits, read by the figures,
the report and the studies) and ``fit_parameters.json`` (the report's numbers, read by
:func:`edwards.open_results`), each with a JSON Schema in ``schemas/`` beside this module.

**Writers** (:func:`write_dem_fits`, :func:`write_fit_parameters`) check the object against
its schema, refusing with :class:`ResultsFormatError` naming the file and the field, then
write it atomically with its ``digest_sha256`` (:func:`json_digest`).

**Readers** (:func:`read_dem_fits` -> :class:`DemFits`, :func:`read_fit_parameters` ->
:class:`FitParameters`) refuse, naming the file and the field: a missing, truncated or
non-JSON file, a top-level value that is not an object, a version that is not the supported
integer, content that does not match its digest (edited after writing), and anything its
schema refuses (a missing or mistyped field, an unknown field). They return typed values:
every field a consumer reads is an attribute, and one estimate of a fit is an
:class:`Estimate` (``DemFits.estimate("beta", 4, "lsq_log")``), so no consumer walks the JSON
with ``.get(...) or {}``. The whole validated object stays available as ``raw`` (read-only).

HDF5 files have their own readers (:func:`edwards.formats.packing.read_packing`,
:func:`edwards.formats.tables.read_tables`, :func:`edwards.transport.read_theory`).
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

#: ``format_version`` of ``dem_fits.json`` (2: every estimator of edwards.stats.fits per
#: population, sigma_sd); its writer, :func:`edwards.stats.ensemble.dem_summary`, imports it.
DEM_FITS_VERSION = 2
#: Version of the ``fit_parameters.json`` format (the contract between the writer,
#: :func:`edwards.report.model.to_json` of :func:`edwards.report.build.build`, and the readers; the
#: writer imports it).
SCHEMA_VERSION = 4
#: The schema file of each JSON result, in ``schemas/`` beside this module.
SCHEMA_FILES = {"dem_fits": "dem_fits.schema.json", "fit_parameters": "fit_parameters.schema.json"}
#: Field of every JSON result holding the SHA-256 of the rest (:func:`json_digest`).
DIGEST_FIELD = "digest_sha256"
#: The quantities of ``dem_fits.json`` that hold one entry per population.
QUANTITIES = ("sigma", "sigma_sd", "beta")


class ResultsFormatError(ValueError):
    """A JSON result file that is missing, truncated or not of its schema; names file and
    field."""


# ----------------------------------------------------------------------------- schemas
@functools.cache
def _validators() -> dict:
    import jsonschema
    from referencing import Registry, Resource

    here = Path(__file__).with_name("schemas")
    schemas = {
        k: json.loads((here / f).read_text(encoding="utf-8")) for k, f in SCHEMA_FILES.items()
    }
    registry = Registry().with_resources(
        [(SCHEMA_FILES[k], Resource.from_contents(s)) for k, s in schemas.items()]
    )
    out = {}
    for kind, schema in schemas.items():
        jsonschema.Draft202012Validator.check_schema(schema)
        out[kind] = jsonschema.Draft202012Validator(schema, registry=registry)
    return out


def schema(kind: str) -> dict:
    """The JSON Schema of ``kind`` ("dem_fits" or "fit_parameters") as a dict."""
    return dict(_validators()[kind].schema)


def _field(error) -> str:
    """The dotted name of the field a schema error is about (the missing or unknown one for
    ``required`` and ``additionalProperties``)."""
    where = [str(p) for p in error.absolute_path]
    m = re.match(r"'([^']+)' is a required property", error.message)
    if error.validator == "required" and m:
        where.append(m[1])
    m = re.search(r"\('([^']+)'", error.message)
    if error.validator == "additionalProperties" and m:
        where.append(m[1])
    return ".".join(where) or "(top level)"


def check_schema(obj: Mapping, kind: str, path: str | Path) -> None:
    """Refuse ``obj`` (the content of the file ``path``) unless it is valid against the schema
    of ``kind``: :class:`ResultsFormatError` naming the file and the first invalid field (in
    the order of the fields' names, so the same file gives the same message)."""
    errors = sorted(
        _validators()[kind].iter_errors(obj),
        key=lambda e: ([str(p) for p in e.absolute_path], e.message),
    )
    if not errors:
        return
    e = errors[0]
    name = _field(e)
    if e.validator == "required":
        raise ResultsFormatError(f"{path}: field '{name}' is missing")
    if e.validator == "additionalProperties":
        raise ResultsFormatError(
            f"{path}: field '{name}' is not a field of {kind} (schema {SCHEMA_FILES[kind]})"
        )
    raise ResultsFormatError(
        f"{path}: field '{name}' = {e.instance!r:.60} is invalid: {e.message:.200}"
    )


# ----------------------------------------------------------------------------- files
def json_digest(obj: Mapping) -> str:
    """SHA-256 (hex) of ``obj`` without its :data:`DIGEST_FIELD`, as canonical JSON (sorted
    keys, no spaces)."""
    import hashlib

    body = {k: v for k, v in obj.items() if k != DIGEST_FIELD}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _write(path: str | Path, obj: Mapping, kind: str) -> Path:
    """Check ``obj`` as a reader will parse it (keys as strings, no NaN) against the schema of
    ``kind``, then write it atomically with its digest."""
    from ..base.atomic import write_json

    try:
        parsed = json.loads(json.dumps(dict(obj), allow_nan=False))
    except ValueError as exc:
        raise ResultsFormatError(f"{path}: not writable as JSON ({exc})") from exc
    parsed.pop(DIGEST_FIELD, None)
    check_schema(parsed, kind, path)
    parsed[DIGEST_FIELD] = json_digest(parsed)
    return write_json(path, parsed)


def write_dem_fits(path: str | Path, obj: Mapping) -> Path:
    """Write ``dem_fits.json`` (:func:`edwards.stats.ensemble.dem_summary` and the rule's
    provenance) after checking it against its schema."""
    return _write(path, obj, "dem_fits")


def write_fit_parameters(path: str | Path, obj: Mapping) -> Path:
    """Write ``fit_parameters.json`` (:func:`edwards.report.sections.fit_parameters`) after
    checking it against its schema."""
    return _write(path, obj, "fit_parameters")


def _check_digest(path: Path, obj: Mapping) -> None:
    if DIGEST_FIELD not in obj:
        raise ResultsFormatError(
            f"{path}: field '{DIGEST_FIELD}' is missing (not written by "
            f"this package, or by an older version); rebuild it"
        )
    if obj[DIGEST_FIELD] != json_digest(obj):
        raise ResultsFormatError(
            f"{path}: content does not match '{DIGEST_FIELD}' (edited or "
            f"corrupted after writing); rebuild it"
        )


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
        raise ResultsFormatError(f"{path}: not valid JSON, truncated or corrupted ({exc})") from exc
    if not isinstance(obj, dict):
        raise ResultsFormatError(f"{path}: expected a JSON object, found {type(obj).__name__}")
    return obj


def _frozen(obj: Any) -> Any:
    """A read-only deep copy of parsed JSON (mappings as MappingProxyType, lists as tuples)."""
    if isinstance(obj, Mapping):
        return MappingProxyType({k: _frozen(v) for k, v in obj.items()})
    if isinstance(obj, list):
        return tuple(_frozen(v) for v in obj)
    return obj


def as_json(obj: Any) -> Any:
    """A plain copy (dicts and lists) of a read-only value of a reader, e.g. to write it again."""
    if isinstance(obj, Mapping):
        return {k: as_json(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [as_json(v) for v in obj]
    return obj


def _interval(ci) -> tuple[float, float] | None:
    return None if ci is None else (float(ci[0]), float(ci[1]))


# ----------------------------------------------------------------------------- dem_fits.json
class Estimate(NamedTuple):
    """One estimate of ``dem_fits.json``: ``value`` (None unless fitted), its bootstrap 95%
    interval ``ci95`` (low, high) or None, ``n`` (grains; None for a population the file does
    not hold) and ``status`` ("fitted", "not fitted (n = ...)", or "absent")."""

    value: float | None
    ci95: tuple[float, float] | None
    n: int | None
    status: str

    @classmethod
    def from_json(cls, entry: Mapping) -> Estimate:
        v = entry["value"]
        return cls(
            None if v is None else float(v),
            _interval(entry["ci95"]),
            int(entry["n"]),
            str(entry["status"]),
        )

    @property
    def fitted(self) -> bool:
        return self.value is not None

    def as_json(self) -> dict:
        """``{"value", "ci95", "n"}`` as the file writes them (the interval as a list)."""
        return {
            "value": self.value,
            "ci95": None if self.ci95 is None else list(self.ci95),
            "n": self.n,
        }


#: The estimate of a population the file does not hold.
ABSENT = Estimate(None, None, None, "absent")


@dataclass(frozen=True)
class DemFits:
    """``dem_fits.json``, checked against its schema (fields: ``dem_fits.schema.json``;
    README, "Fits"). Counts and Z populations are attributes; every fit is read with
    :meth:`estimate`; ``raw`` is the whole file (read-only), e.g. ``raw["histograms"]``."""

    path: str
    n_packings: int
    seeds: tuple[int, ...]
    resampled: str
    n_bootstrap: int
    min_samples: int
    n_interior_grains: int
    n_rattlers: int
    rattler_fraction: float | None
    n_nonrattlers: int
    mean_z: float | None
    z_count: Mapping[str, int]
    z_fraction: Mapping[str, float]
    pf_features: Mapping[str, Any]
    boundary_width: float | None
    made_from: Mapping[str, Any] | None
    git_commit: str | None
    raw: Mapping[str, Any]

    @classmethod
    def from_json(cls, obj: Mapping, path: str | Path = "<dem_fits in memory>") -> DemFits:
        """The typed view of a parsed ``dem_fits.json`` (or of
        :func:`edwards.stats.ensemble.dem_summary`), checked against the schema."""
        obj = json.loads(json.dumps(dict(obj), allow_nan=False))
        obj.pop(DIGEST_FIELD, None)
        check_schema(obj, "dem_fits", path)
        raw = _frozen(obj)
        provenance = obj.get("provenance")
        return cls(
            path=str(path),
            n_packings=obj["n_packings"],
            seeds=tuple(obj["seeds"]),
            resampled=obj["resampled"],
            n_bootstrap=obj["n_bootstrap"],
            min_samples=obj["min_samples"],
            n_interior_grains=obj["n_interior_grains"],
            n_rattlers=obj["n_rattlers"],
            rattler_fraction=obj["rattler_fraction"],
            n_nonrattlers=obj["n_nonrattlers"],
            mean_z=obj["mean_Z_nonrattler"],
            z_count=raw["Z_count"],
            z_fraction=raw["Z_fraction"],
            pf_features=raw["pf_features"],
            boundary_width=obj.get("boundary_width"),
            made_from=raw.get("made_from"),
            git_commit=provenance["git_commit"] if provenance else None,
            raw=raw,
        )

    def populations(self, quantity: str = "sigma") -> tuple[str, ...]:
        """The population keys of ``quantity`` ("all" and str(Z)), in the file's order."""
        return tuple(self.raw[_quantity(quantity)])

    def entry(self, quantity: str, population: str | int = "all") -> Mapping[str, Any]:
        """The whole entry of one population (read-only), e.g. its ``paper`` value and
        ``lsq``; KeyError naming the file if the file has no such population."""
        entries = self.raw[_quantity(quantity)]
        key = str(population)
        if key not in entries:
            raise KeyError(f"{self.path}: no population '{key}' in '{quantity}'")
        return entries[key]

    def estimate(
        self, quantity: str, population: str | int = "all", estimator: str | None = None
    ) -> Estimate:
        """One estimate: ``quantity`` "sigma" (the Gaussian parameter of the paper's form),
        "sigma_sd" (the standard deviation of s) or "beta"; ``population`` "all" or a Z;
        ``estimator`` None for the headline (maximum likelihood) or a name of
        :mod:`edwards.stats.fits` (ValueError naming the file if the file has none such).
        :data:`ABSENT` for a population the file does not hold."""
        entries = self.raw[_quantity(quantity)]
        e = entries.get(str(population))
        if e is None:
            return ABSENT
        if estimator is not None and quantity != "sigma_sd":
            if estimator not in e["estimators"]:
                raise ValueError(
                    f"{self.path}: no estimator '{estimator}' of '{quantity}' "
                    f"(has {sorted(e['estimators'])})"
                )
            e = e["estimators"][estimator]
        return Estimate.from_json(e)

    def estimates(self, quantity: str, estimator: str | None = None) -> dict[str, Estimate]:
        """{population: :meth:`estimate`} of every population of ``quantity``."""
        return {k: self.estimate(quantity, k, estimator) for k in self.populations(quantity)}


def _quantity(quantity: str) -> str:
    if quantity not in QUANTITIES:
        raise ValueError(f"dem_fits quantity '{quantity}' is none of {QUANTITIES}")
    return quantity


def read_dem_fits(path: str | Path) -> DemFits:
    """``dem_fits.json`` as a :class:`DemFits`: the version, the digest, then the schema."""
    path = Path(path)
    obj = read_json_object(path, "DEM fits")
    _check_version(path, obj, "format_version", DEM_FITS_VERSION, "rerun the dem_fits rule")
    _check_digest(path, obj)
    return DemFits.from_json(obj, path)


# ----------------------------------------------------------------------------- fit_parameters
class ClaimRow(NamedTuple):
    """One row of the report's claims (one claim in one reading, for one source): see
    the docstring of :mod:`edwards.report.sections`, key ``claims``."""

    claim_id: str
    claim: str
    source: str
    quantity: str
    paper: float | str | None
    value: float | None
    ci95: tuple[float, float] | None
    verdict: str
    verdict_text: str
    counts: bool
    population: str | None = None
    reading: str | None = None
    n: int | None = None
    thresholds: Mapping[str, Any] | None = None
    threshold_source: str | None = None
    sentence: str | None = None
    headline: str | None = None

    @classmethod
    def from_json(cls, row: Mapping) -> ClaimRow:
        fields = {k: row[k] for k in cls._fields if k in row}
        fields["ci95"] = _interval(row["ci95"])
        return cls(**fields)


@dataclass(frozen=True)
class FitParameters:
    """``fit_parameters.json``, checked against its schema (fields: the docstring of
    :mod:`edwards.report.model` and ``fit_parameters.schema.json``); ``raw`` is the whole
    file (read-only)."""

    path: str
    scene: str
    scene_parameters: Mapping[str, Any]
    figure_loading: str | None
    paper_mode: str | None
    anisotropic: bool
    claims: tuple[ClaimRow, ...]
    summary: str
    dem: Mapping[str, Any]
    theory: Mapping[str, Mapping[str, Any]]
    git_commit: str | None
    raw: Mapping[str, Any]

    @classmethod
    def from_json(
        cls, obj: Mapping, path: str | Path = "<fit_parameters in memory>"
    ) -> FitParameters:
        obj = json.loads(json.dumps(dict(obj), allow_nan=False))
        obj.pop(DIGEST_FIELD, None)
        check_schema(obj, "fit_parameters", path)
        raw = _frozen(obj)
        return cls(
            path=str(path),
            scene=obj["scene"],
            scene_parameters=raw["scene_parameters"],
            figure_loading=obj["figure_loading"],
            paper_mode=obj["paper_mode"],
            anisotropic=obj["anisotropic"],
            claims=tuple(ClaimRow.from_json(r) for r in obj["claims"]),
            summary=obj["summary"],
            dem=raw["dem"],
            theory=raw["theory"],
            git_commit=obj["provenance"]["git_commit"],
            raw=raw,
        )


def read_fit_parameters(path: str | Path) -> FitParameters:
    """``fit_parameters.json`` as a :class:`FitParameters`: the version, the digest, then the
    schema."""
    path = Path(path)
    obj = read_json_object(path, "fit parameters")
    _check_version(path, obj, "schema_version", SCHEMA_VERSION, "rebuild the report")
    _check_digest(path, obj)
    return FitParameters.from_json(obj, path)
