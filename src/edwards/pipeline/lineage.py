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
table all their inputs (:func:`check_inputs`, :func:`check_study`). The check does not depend on Snakemake's own records: a file
written by an orphan job of an interrupted run after the config was edited is refused.
"""

from __future__ import annotations

import json
import os


class ProvenanceError(ValueError):
    """An input made with other parameters than the ones its consumer expects; the message
    names the file and the first differing key."""


def packing_record(spec) -> dict:
    """What the rule ``pack`` records of the DEM's parameters ``spec``
    (:func:`edwards.pipeline.scene.dem_spec`) in a packing's ``parameters`` attribute: all of them,
    ``stress_ratio`` only when anisotropic and ``minimiser`` only when not FIRE (so the
    packings of FIRE's isotropic path keep the parameters they always had)."""
    from ..dem.limits import MINIMISER_DEFAULT
    from .scene import is_anisotropic

    return {k: v for k, v in dict(spec).items()
            if (k != "stress_ratio" or is_anisotropic(v))
            and (k != "minimiser" or v != MINIMISER_DEFAULT)}


def packing_parameters(scene, dem) -> dict:
    """The parameters a packing of ``scene`` must record (besides the scene name and the
    seed): :func:`packing_record` of :func:`edwards.pipeline.scene.dem_spec` (the DEM keys of the scene
    and the shared ``dem:`` settings)."""
    from .scene import dem_spec

    return packing_record(dem_spec(scene, dem))


def recorded_parameters(attrs, path, error=ProvenanceError) -> dict:
    """The ``parameters`` JSON of an HDF5 output's attributes, as a dict."""
    raw = attrs.get("parameters")
    if raw is None:
        raise error(f"{path}: attribute 'parameters' is missing: it does not say how it was "
                    f"made")
    try:
        out = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
    except (TypeError, ValueError) as exc:
        raise error(f"{path}: attribute 'parameters' is not JSON ({exc})") from exc
    if not isinstance(out, dict):
        raise error(f"{path}: attribute 'parameters' is not a JSON object")
    return out


def check_parameters(path, recorded, expected, *, what: str = "",
                     error=ProvenanceError) -> None:
    """Refuse an input whose recorded parameters differ from ``expected`` at any key of
    ``expected`` (a stale file of another config, e.g. written by an orphan job of an
    interrupted run after the config was edited). ``what`` prefixes the key in messages."""
    for k, want in expected.items():
        got = recorded.get(k, "<not recorded>") if isinstance(recorded, dict) else recorded
        if isinstance(want, dict) and isinstance(got, dict):
            check_parameters(path, got, want, what=f"{what}{k}.", error=error)
            continue
        if json.dumps(got, sort_keys=True) != json.dumps(want, sort_keys=True):
            raise error(f"{path}: made with {what}{k} = {got!r}, but this run expects "
                        f"{want!r}: it comes from another config (an orphan job of an "
                        f"interrupted run?); delete it and rerun")


def tables_made_from(packing: dict, boundary_width: float) -> dict:
    """The ``made_from`` attribute of a tables file: the packing parameters
    (:func:`packing_parameters`) and the boundary width."""
    return {"packing": dict(packing), "boundary_width": boundary_width}


def tables_expectation(scene, dem) -> dict:
    """What a scene's ensemble tables must hold: ``made_from`` (:func:`tables_made_from`) and
    the seeds in order."""
    return {"made_from": tables_made_from(packing_parameters(scene, dem),
                                          scene["boundary_width"]),
            "seeds": list(scene["seeds"])}


def check_tables(path, expected: dict, error=ProvenanceError) -> None:
    """Refuse a tables file (per-seed or ensemble) not made as ``expected``
    (:func:`tables_expectation`; ``seeds`` optional): its ``made_from`` attribute and its
    ``seeds``."""
    from ..formats.tables import read_attrs

    attrs = read_attrs(path)
    if "made_from" not in attrs:
        raise error(f"{path}: attribute 'made_from' is missing: it does not say what it was "
                    f"made from (an older version?); delete it and rerun")
    check_parameters(path, attrs["made_from"], expected["made_from"], error=error)
    if "seeds" in expected and list(attrs["seeds"]) != list(expected["seeds"]):
        raise error(f"{path}: holds seeds {attrs['seeds']}, but this run expects "
                    f"{list(expected['seeds'])}: it comes from another config; delete it and "
                    f"rerun")


def check_fits(path, fits, expected: dict, error=ProvenanceError) -> None:
    """Refuse a ``dem_fits.json`` (:class:`edwards.formats.fits_json.DemFits`) whose
    ``made_from`` differs from ``expected`` (:func:`tables_expectation`)."""
    from ..formats.fits_json import as_json

    if fits.made_from is None:
        raise error(f"{path}: field 'made_from' is missing: it does not say what it was made "
                    f"from; delete it and rerun")
    check_parameters(path, as_json(fits.made_from), expected, error=error)


def check_theory(path, expected_theory: dict, expected_tables: dict, *,
                 tables_required: bool, error=ProvenanceError) -> None:
    """Refuse a theory file (already read by :func:`edwards.transport.read_theory`) whose
    recorded ``parameters.theory`` differ from the scene's ``theory`` settings, or whose
    ``made_from`` (present when it was solved from the tables; required when
    ``tables_required``, the packings' fabric) differs from ``expected_tables``."""
    from ..formats import h5io
    from ..transport import TheoryFormatError

    with h5io.reading(path, TheoryFormatError), \
            h5io.open_file(path, TheoryFormatError, "theory") as h5:
        made = recorded_parameters(h5.attrs, path, error)
        made_from = h5.attrs.get("made_from")
        made_from = json.loads(made_from) if made_from is not None else None
    # every theory setting but ``modes`` (a theory job records its own mode only)
    check_parameters(path, made.get("theory", {}),
                     {k: v for k, v in dict(expected_theory).items() if k != "modes"},
                     what="theory.", error=error)
    if made_from is None and tables_required:
        raise error(f"{path}: attribute 'made_from' is missing: it does not say which "
                    f"tables it was solved from; delete it and rerun")
    if made_from is not None:
        check_parameters(path, made_from, expected_tables, error=error)


def check_packing(path, expected: dict, error=ProvenanceError) -> None:
    """Refuse a packing file whose recorded ``parameters`` differ from ``expected``
    (:func:`packing_parameters`)."""
    from ..formats.packing import PackingFormatError
    from ..formats import h5io

    with h5io.reading(path, PackingFormatError), \
            h5io.open_file(path, PackingFormatError, "packing") as h5:
        made = recorded_parameters(h5.attrs, path, error)
    check_parameters(path, made, expected, error=error)


def check_inputs(inputs, expect: dict) -> None:
    """Check every input of a figure or the report against what the scene expects.

    ``inputs``: {kind: path or list of paths} with kinds ``tables`` / ``ensemble``, ``fits``,
    ``theories`` / ``theory``, ``packing`` / ``packings`` (other kinds are ignored);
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
            elif kind in ("theories", "theory"):
                check_theory(p, expect["theory"], expect["tables"],
                             tables_required=expect["theory"]["fabric"] == "packings")
            elif kind in ("packing", "packings"):
                check_packing(p, expect["packing"] if "packing" in expect
                              else expect["tables"]["made_from"]["packing"])


#: The input files of a row of the tradeoff study (:func:`edwards.studies.tradeoff.study_table`):
#: kind of :func:`check_inputs` -> the row's key holding the path (None where it has none).
STUDY_INPUTS = {"theory": "theory", "fits": "fits", "ensemble": "ensemble"}


def check_study(rows, expect: dict) -> None:
    """Check the inputs of every row of the tradeoff study (:data:`STUDY_INPUTS`) against
    what the row's scene expects: ``expect[row["scene"]]`` (:func:`expectation` of the kinds
    of :data:`STUDY_INPUTS`); a scene without an expectation is an error of the caller
    (KeyError)."""
    for r in rows:
        check_inputs({kind: r[key] for kind, key in STUDY_INPUTS.items() if r.get(key)},
                     expect[r["scene"]])


def expectation(kinds, scene, dem) -> dict:
    """:func:`scene_expectation` restricted to what inputs of ``kinds`` (as in
    :func:`check_inputs`) need: ``packing`` for packings only, ``tables`` for tables and
    fits, ``theory`` (and ``tables``) for theory files; so that a setting a figure does not
    read does not change its expectation."""
    full = scene_expectation(scene, dem)
    out = {}
    if set(kinds) & {"packing", "packings"}:
        out["packing"] = full["tables"]["made_from"]["packing"]
    if set(kinds) & {"tables", "ensemble", "fits", "theories", "theory"}:
        out["tables"] = full["tables"]
    if set(kinds) & {"theories", "theory"}:
        out["theory"] = full["theory"]
    return out


def scene_expectation(scene, dem) -> dict:
    """What the inputs of a scene's figures and report must record: ``tables``
    (:func:`tables_expectation`) and ``theory`` (the scene's theory settings)."""
    return {"tables": tables_expectation(scene, dem), "theory": dict(scene["theory"])}


def read_checked_packing(path, seed: int, expected: dict):
    """(packing, recorded parameters) of the packing file ``path`` of seed ``seed``, refused
    (naming the file) when its ``seed`` attribute differs or its recorded parameters differ
    from ``expected`` (:func:`packing_parameters`): the check of every rule reading a packing."""
    from ..formats.packing import PackingFormatError, read_packing

    packing = read_packing(path)
    if int(packing.attrs["seed"]) != int(seed):
        raise PackingFormatError(f"{path}: attribute 'seed' = {packing.attrs['seed']} but the "
                                 f"file name says seed {seed}")
    # made by this config (a packing of an edited config, e.g. renamed over the new one by an
    # orphan job of an interrupted run, is refused naming the file and the key)
    made = recorded_parameters(packing.attrs, path)
    check_parameters(path, made, expected)
    return packing, made
