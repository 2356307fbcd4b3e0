"""What every output was made from, checked between stages, so that no sequence of kills,
edits and recoveries can mix configs.

Every output records the parameters that made it: a packing its ``parameters`` attribute
(:func:`packing_parameters`, written by the rule ``pack``); tables, theory files and
``dem_fits.json`` a ``made_from`` entry (:func:`tables_made_from`, :func:`tables_expectation`:
the packing parameters, ``boundary_width`` and the seeds of the packings they come from).
Every consumer compares each input with what the scene expects (built from the validated
config by the same functions) and refuses a difference with :class:`ProvenanceError`,
naming the file and the first differing key: ``grains`` its packing, ``merge`` the per-seed
tables, ``dem_fits`` and ``theory`` the ensemble, every figure, the report and the tradeoff
table all their inputs (:func:`check_inputs`, :func:`check_study`). The check does not depend on
Snakemake's own records: a file written by an orphan job of an interrupted run after the config was
edited is refused.

Every file also records which file it is (:data:`IDENTITY`: the fields of its path in
:data:`edwards.base.paths.RESULTS`, e.g. a theory file its scene, loading and mode), and every
consumer (and :func:`edwards.open_results`) refuses a file whose record names another path
than the one it was read from (:func:`check_identity`), naming both: a file copied or renamed
over another of the same kind, e.g. the isotropic theory under the name of a compressed
loading, is not read as that loading. A theory file's loading is also checked for the ratio
and the ratio's source the config gives that loading (:func:`check_loading`).
"""

from __future__ import annotations

import json
import os


class ProvenanceError(ValueError):
    """An input made with other parameters than the ones its consumer expects; the message
    names the file and the first differing key."""


#: Which file a file of each kind is: the fields of its path (:data:`edwards.base.paths.RESULTS`)
#: and where the file records each (the ``parameters`` attribute of packings and theory files,
#: the root attributes of tables, the ``scene`` field of the JSON files).
IDENTITY = {
    "packing": ("scene", "seed"),
    "tables": ("scene", "seed"),
    "ensemble": ("scene",),
    "dem_fits": ("scene",),
    "fit_parameters": ("scene",),
    "theory": ("scene", "loading", "mode"),
}


def _describe(identity: dict) -> str:
    return ", ".join(f"{k} {v!r}" for k, v in identity.items())


def check_identity(
    path, kind: str, recorded: dict, *, within_scene: bool = False, error=ProvenanceError
) -> None:
    """Refuse a file of ``kind`` whose own record (``recorded``: the fields of
    :data:`IDENTITY`) names another path than ``path``: it was copied or renamed over the file
    its path stands for. ``within_scene``: compare only the part below ``results/<scene>/``
    (:func:`edwards.open_results` reads a scene's folder wherever it was copied to)."""
    from ..base import paths

    keys = IDENTITY[kind]
    if within_scene:  # any scene: the part below results/<scene>/ is compared
        recorded = {**recorded, "scene": recorded.get("scene") or "<any>"}
    missing = [k for k in keys if recorded.get(k) in (None, "")]
    if missing:
        raise error(
            f"{path}: does not record its {' and '.join(missing)}, so it cannot be "
            f"told from another {kind} file (an older version?); delete it and rerun"
        )
    identity = {k: recorded[k] for k in keys}
    own = paths.path(kind, **identity)
    want = own.split("/", 2)[2] if within_scene else own
    got = os.path.normpath(os.fspath(path)).replace(os.sep, "/")
    if not (got == want or got.endswith("/" + want)):
        raise error(
            f"{path}: this is the {kind} file {own} ({_describe(identity)}), not the "
            f"one its path stands for: it was copied or renamed over it; delete "
            f"{path} and rerun"
        )


def loading_expectation(loadings: dict) -> dict:
    """What a theory file of each loading must record of it: {name: {"ratio": number or
    ``"from_tables"``}} (the config's ``loadings:`` entries)."""
    return {name: {"ratio": spec["ratio"]} for name, spec in dict(loadings).items()}


def check_loading(
    path, recorded: dict, expected: dict, *, mixture: bool = False, error=ProvenanceError
) -> None:
    """Refuse a theory file whose recorded loading (``parameters.loading``: name, ratio and
    ``ratio_source``, absent for a number of the config) is not what the config says of that
    name (``expected``: :func:`loading_expectation`): another ratio, or a ratio from the tables
    where the config gives a number (or the reverse). A theory by Z (``mixture``) does not
    record the ratio's source; only its ratio is compared with a number of the config."""
    name = recorded.get("name")
    if name not in expected:
        raise error(
            f"{path}: solved for loading {name!r}, which this run does not list "
            f"(listed: {sorted(expected)}); delete it and rerun"
        )
    from ..transport.anisotropy import FROM_TABLES

    want = expected[name]["ratio"]
    source = recorded.get("ratio_source", None if mixture else "config")
    ratio = recorded.get("ratio")
    if want == FROM_TABLES:
        if source not in ("tables", None):
            raise error(
                f"{path}: loading {name!r} solved with ratio {ratio!r} from the "
                f"config, but this run measures its ratio on the tables "
                f"(ratio: from_tables); delete it and rerun"
            )
        return
    if source == "tables" or not isinstance(ratio, (int, float)) or float(ratio) != float(want):
        how = "measured on the tables" if source == "tables" else "of the config"
        raise error(
            f"{path}: loading {name!r} solved with ratio {ratio!r} ({how}), but this "
            f"run expects ratio {want!r} for it; delete it and rerun"
        )


def packing_record(spec) -> dict:
    """What the rule ``pack`` records of the DEM's parameters ``spec``
    (:func:`edwards.pipeline.scene.dem_spec`) in a packing's ``parameters`` attribute: all of them,
    ``stress_ratio`` only when anisotropic, ``minimiser`` only when not FIRE and ``ladder``
    only when not the default :data:`~edwards.dem.limits.LADDER` (a list; so the packings of
    FIRE's isotropic path down the default ladder keep the parameters they always had)."""
    from ..dem.limits import LADDER, MINIMISER_DEFAULT, normal_ladder
    from .scene import is_anisotropic

    out = {
        k: v
        for k, v in dict(spec).items()
        if (k != "stress_ratio" or is_anisotropic(v))
        and (k != "minimiser" or v != MINIMISER_DEFAULT)
        and (k != "ladder" or normal_ladder(v) != LADDER)
    }
    if "ladder" in out and isinstance(normal_ladder(out["ladder"]), tuple):
        out["ladder"] = list(normal_ladder(out["ladder"]))
    return out


def packing_parameters(scene, dem) -> dict:
    """The parameters a packing of ``scene`` must record (besides the scene name and the
    seed): :func:`packing_record` of :func:`edwards.pipeline.scene.dem_spec` (the DEM keys of the
    scene and the shared ``dem:`` settings)."""
    from .scene import dem_spec

    return packing_record(dem_spec(scene, dem))


def recorded_parameters(attrs, path, error=ProvenanceError) -> dict:
    """The ``parameters`` JSON of an HDF5 output's attributes, as a dict."""
    raw = attrs.get("parameters")
    if raw is None:
        raise error(f"{path}: attribute 'parameters' is missing: it does not say how it was made")
    try:
        out = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
    except (TypeError, ValueError) as exc:
        raise error(f"{path}: attribute 'parameters' is not JSON ({exc})") from exc
    if not isinstance(out, dict):
        raise error(f"{path}: attribute 'parameters' is not a JSON object")
    return out


def check_parameters(path, recorded, expected, *, what: str = "", error=ProvenanceError) -> None:
    """Refuse an input whose recorded parameters differ from ``expected`` at any key of
    ``expected`` (a stale file of another config, e.g. written by an orphan job of an
    interrupted run after the config was edited). ``what`` prefixes the key in messages."""
    for k, want in expected.items():
        got = recorded.get(k, "<not recorded>") if isinstance(recorded, dict) else recorded
        if isinstance(want, dict) and isinstance(got, dict):
            check_parameters(path, got, want, what=f"{what}{k}.", error=error)
            continue
        if json.dumps(got, sort_keys=True) != json.dumps(want, sort_keys=True):
            raise error(
                f"{path}: made with {what}{k} = {got!r}, but this run expects "
                f"{want!r}: it comes from another config (an orphan job of an "
                f"interrupted run?); delete it and rerun"
            )


def tables_made_from(packing: dict, boundary_width: float) -> dict:
    """The ``made_from`` attribute of a tables file: the packing parameters
    (:func:`packing_parameters`) and the boundary width."""
    return {"packing": dict(packing), "boundary_width": boundary_width}


def tables_expectation(scene, dem) -> dict:
    """What a scene's ensemble tables must hold: ``made_from`` (:func:`tables_made_from`) and
    the seeds in order."""
    return {
        "made_from": tables_made_from(packing_parameters(scene, dem), scene["boundary_width"]),
        "seeds": list(scene["seeds"]),
    }


def check_tables(path, expected: dict, error=ProvenanceError, *, kind: str = "ensemble") -> None:
    """Refuse a tables file (``kind`` ``"ensemble"`` or a per-seed ``"tables"``) not made as
    ``expected`` (:func:`tables_expectation`; ``seeds`` optional): its identity
    (:func:`check_identity`: scene, and the seed of a per-seed file), its ``made_from``
    attribute and its ``seeds``."""
    from ..formats.tables import read_attrs

    attrs = read_attrs(path)
    check_identity(path, kind, tables_identity(attrs), error=error)
    if "made_from" not in attrs:
        raise error(
            f"{path}: attribute 'made_from' is missing: it does not say what it was "
            f"made from (an older version?); delete it and rerun"
        )
    check_parameters(path, attrs["made_from"], expected["made_from"], error=error)
    if "seeds" in expected and list(attrs["seeds"]) != list(expected["seeds"]):
        raise error(
            f"{path}: holds seeds {attrs['seeds']}, but this run expects "
            f"{list(expected['seeds'])}: it comes from another config; delete it and "
            f"rerun"
        )


def tables_identity(attrs) -> dict:
    """The identity (:data:`IDENTITY`) a tables file records: its scene, and its seed when it
    holds one."""
    seeds = [int(x) for x in attrs.get("seeds", [])]
    return {"scene": attrs.get("scene"), "seed": seeds[0] if len(seeds) == 1 else None}


def check_fits(path, fits, expected: dict, error=ProvenanceError) -> None:
    """Refuse a ``dem_fits.json`` (:class:`edwards.formats.fits_json.DemFits`) that is
    another scene's (:func:`check_identity`) or whose ``made_from`` differs from ``expected``
    (:func:`tables_expectation`)."""
    from ..formats.fits_json import as_json

    check_identity(path, "dem_fits", {"scene": fits.raw.get("scene")}, error=error)
    if fits.made_from is None:
        raise error(
            f"{path}: field 'made_from' is missing: it does not say what it was made "
            f"from; delete it and rerun"
        )
    check_parameters(path, as_json(fits.made_from), expected, error=error)


def theory_identity(path, error=ProvenanceError) -> tuple[dict, dict, bool]:
    """(identity, recorded loading, is a theory by Z) of a theory file: its
    ``parameters.scene``, its ``loading`` and ``mode`` (root attributes, the solve's own), and
    ``parameters.loading`` (name, ratio, ``ratio_source``)."""
    from ..formats import h5io
    from ..transport import TheoryFormatError

    with (
        h5io.reading(path, TheoryFormatError),
        h5io.open_file(path, TheoryFormatError, "theory") as h5,
    ):
        made = recorded_parameters(h5.attrs, path, error)
        name, mode, kind = (h5.attrs.get(k) for k in ("loading", "mode", "kind"))
    loading = made.get("loading") if isinstance(made.get("loading"), dict) else {}
    name = str(name) if name else loading.get("name")  # "" or absent: not named by the solve
    if loading.get("name", name) != name:
        raise error(
            f"{path}: solved for loading {name!r} but records the parameters of "
            f"loading {loading.get('name')!r}; delete it and rerun"
        )
    identity = {
        "scene": made.get("scene"),
        "loading": name,
        "mode": None if mode is None else str(mode),
    }
    return identity, loading, kind is not None


def check_theory_file(
    path, loadings: dict, *, within_scene: bool = False, error=ProvenanceError
) -> None:
    """Refuse a theory file that is not the one its path stands for
    (:func:`check_identity`: scene, loading, mode) or whose loading's ratio or ratio source is
    not the config's (:func:`check_loading`; ``loadings``: :func:`loading_expectation`, None
    to skip)."""
    identity, loading, mixture = theory_identity(path, error)
    check_identity(path, "theory", identity, within_scene=within_scene, error=error)
    if loadings is not None:
        check_loading(path, loading, loadings, mixture=mixture, error=error)


def check_theory(
    path,
    expected_theory: dict,
    expected_tables: dict,
    *,
    tables_required: bool,
    loadings: dict | None = None,
    error=ProvenanceError,
) -> None:
    """Refuse a theory file (already read by :func:`edwards.transport.read_theory`) that is
    not the one its path stands for or not of its loading (:func:`check_theory_file`,
    ``loadings``: :func:`loading_expectation`), whose recorded ``parameters.theory`` differ
    from the scene's ``theory`` settings, or whose ``made_from`` (present when it was solved
    from the tables; required when ``tables_required``, the packings' fabric) differs from
    ``expected_tables``."""
    from ..formats import h5io
    from ..transport import TheoryFormatError

    check_theory_file(path, loadings, error=error)
    with (
        h5io.reading(path, TheoryFormatError),
        h5io.open_file(path, TheoryFormatError, "theory") as h5,
    ):
        made = recorded_parameters(h5.attrs, path, error)
        made_from = h5.attrs.get("made_from")
        made_from = json.loads(made_from) if made_from is not None else None
    # every theory setting but ``modes`` (a theory job records its own mode only)
    check_parameters(
        path,
        made.get("theory", {}),
        {k: v for k, v in dict(expected_theory).items() if k != "modes"},
        what="theory.",
        error=error,
    )
    if made_from is None and tables_required:
        raise error(
            f"{path}: attribute 'made_from' is missing: it does not say which "
            f"tables it was solved from; delete it and rerun"
        )
    if made_from is not None:
        check_parameters(path, made_from, expected_tables, error=error)


def check_packing(
    path, expected: dict | None, error=ProvenanceError, *, within_scene: bool = False
) -> dict:
    """Refuse a packing file that is not the one its path stands for (:func:`check_identity`:
    the scene and seed of its ``parameters``) or whose recorded ``parameters`` differ from
    ``expected`` (:func:`packing_parameters`; None: the identity only). Returns the recorded
    parameters."""
    from ..formats.packing import PackingFormatError
    from ..formats import h5io

    with (
        h5io.reading(path, PackingFormatError),
        h5io.open_file(path, PackingFormatError, "packing") as h5,
    ):
        made = recorded_parameters(h5.attrs, path, error)
    check_identity(path, "packing", made, within_scene=within_scene, error=error)
    if expected is not None:
        check_parameters(path, made, expected, error=error)
    return made


#: The input kinds of theory files (a theory by Z, ``mixtures``, included).
THEORY_KINDS = ("theories", "theory", "mixtures")


def check_inputs(inputs, expect: dict) -> None:
    """Check every input of a figure or the report against what the scene expects.

    ``inputs``: {kind: path or list of paths} with kinds ``tables`` / ``ensemble``, ``fits``,
    ``theories`` / ``theory`` / ``mixtures`` (:data:`THEORY_KINDS`), ``packing`` /
    ``packings`` (other kinds are ignored);
    ``expect``: :func:`scene_expectation`.
    """
    from ..formats.fits_json import read_dem_fits

    def paths(v):
        return [v] if isinstance(v, (str, os.PathLike)) else list(v)

    for kind, value in inputs.items():
        for p in paths(value):
            if kind in ("tables", "ensemble"):
                check_tables(p, expect["tables"])
            elif kind == "fits":
                check_fits(p, read_dem_fits(p), expect["tables"])
            elif kind in THEORY_KINDS:
                check_theory(
                    p,
                    expect["theory"],
                    expect["tables"],
                    tables_required=expect["theory"]["fabric"] == "packings",
                    loadings=expect["loadings"],
                )
            elif kind in ("packing", "packings"):
                check_packing(
                    p,
                    expect["packing"]
                    if "packing" in expect
                    else expect["tables"]["made_from"]["packing"],
                )


#: The input files of a row of the tradeoff study (:func:`edwards.studies.tradeoff.study_table`):
#: kind of :func:`check_inputs` -> the row's key holding the path (None where it has none).
STUDY_INPUTS = {"theory": "theory", "fits": "fits", "ensemble": "ensemble"}


def check_study(rows, expect: dict) -> None:
    """Check the inputs of every row of the tradeoff study (:data:`STUDY_INPUTS`) against
    what the row's scene expects: ``expect[row["scene"]]`` (:func:`expectation` of the kinds
    of :data:`STUDY_INPUTS`); a scene without an expectation is an error of the caller
    (KeyError)."""
    for r in rows:
        check_inputs(
            {kind: r[key] for kind, key in STUDY_INPUTS.items() if r.get(key)}, expect[r["scene"]]
        )


def expectation(kinds, scene, dem, loadings=None) -> dict:
    """:func:`scene_expectation` restricted to what inputs of ``kinds`` (as in
    :func:`check_inputs`) need: ``packing`` for packings only, ``tables`` for tables and
    fits, ``theory`` and ``loadings`` (and ``tables``) for theory files; so that a setting a
    figure does not read does not change its expectation. ``loadings``: the config's
    ``loadings:``, or only those whose theory files the consumer reads (needed for theory
    files; a loading left out is refused if one of its files is read)."""
    full = scene_expectation(scene, dem, loadings)
    out = {}
    if set(kinds) & {"packing", "packings"}:
        out["packing"] = full["tables"]["made_from"]["packing"]
    if set(kinds) & {"tables", "ensemble", "fits", *THEORY_KINDS}:
        out["tables"] = full["tables"]
    if set(kinds) & set(THEORY_KINDS):
        if loadings is None:
            raise ValueError("an expectation of theory files needs the config's loadings")
        out["theory"], out["loadings"] = full["theory"], full["loadings"]
    return out


def scene_expectation(scene, dem, loadings=None) -> dict:
    """What the inputs of a scene's figures and report must record: ``tables``
    (:func:`tables_expectation`), ``theory`` (the scene's theory settings) and ``loadings``
    (:func:`loading_expectation` of the scene's loadings that ``loadings``, the config's
    ``loadings`` or a part of it, defines; absent when not given)."""
    out = {"tables": tables_expectation(scene, dem), "theory": dict(scene["theory"])}
    if loadings is not None:
        names = [n for n in scene.get("loadings", list(loadings)) if n in loadings]
        out["loadings"] = loading_expectation({n: loadings[n] for n in names})
    return out


def read_checked_packing(path, seed: int, expected: dict):
    """(packing, recorded parameters) of the packing file ``path`` of seed ``seed``, refused
    (naming the file) when its ``seed`` attribute differs from the file name's, when it is not
    the file its path stands for, or when its recorded parameters differ from ``expected``
    (:func:`check_packing`): the check of every rule reading a packing."""
    from ..formats.packing import PackingFormatError, read_packing

    packing = read_packing(path)
    if int(packing.attrs["seed"]) != int(seed):
        raise PackingFormatError(
            f"{path}: attribute 'seed' = {packing.attrs['seed']} but the file name says seed {seed}"
        )
    # the packing its path stands for (scene and seed), made by this config (a packing of an
    # edited config, e.g. renamed over the new one by an orphan job of an interrupted run, is
    # refused naming the file and the key)
    made = check_packing(path, expected)
    return packing, made
