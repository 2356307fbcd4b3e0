"""dem_fits.json and fit_parameters.json: their JSON Schemas, checked by the writers and the
readers (the file's name and the field in every message), and the typed values the readers
return."""

from __future__ import annotations

import json

import pytest

from edwards.formats.fits_json import (
    ABSENT,
    DEM_FITS_VERSION,
    SCHEMA_VERSION,
    DemFits,
    Estimate,
    FitParameters,
    ResultsFormatError,
    as_json,
    json_digest,
    read_dem_fits,
    read_fit_parameters,
    schema,
    write_dem_fits,
    write_fit_parameters,
)
from edwards.stats.ensemble import dem_summary
from helpers import synthetic_tables


@pytest.fixture(scope="module")
def fits():
    g, c = synthetic_tables(n_seeds=2)
    return json.loads(json.dumps(dem_summary(g, c, n_bootstrap=10, histograms=True)))


@pytest.fixture(scope="module")
def fit_params(fits):
    from edwards.report.sections import fit_parameters

    fp = fit_parameters(
        DemFits.from_json(fits),
        {},
        scene="unit",
        scene_parameters={"x": 1},
        timings={"rules": {}, "total_s": 0.0, "files": []},
        versions={"numpy": "x"},
        git_commit="abc",
    )
    return json.loads(json.dumps(fp))


def _write_unchecked(path, obj):
    """A file with a fresh digest that skips the writer's schema check (as a foreign writer
    would): what the reader itself must refuse."""
    obj = dict(obj)
    obj.pop("digest_sha256", None)
    obj["digest_sha256"] = json_digest(obj)
    path.write_text(json.dumps(obj))


def test_a_dem_fits_file_round_trips_as_typed_values(tmp_path, fits):
    path = tmp_path / "dem_fits.json"
    write_dem_fits(path, fits)
    back = read_dem_fits(path)
    assert as_json(back.raw) == fits  # the content, without its digest
    assert back.path == str(path) and back.n_packings == 2 and back.seeds == (1, 2)
    assert back.mean_z == fits["mean_Z_nonrattler"] and dict(back.z_count) == fits["Z_count"]
    e = fits["beta"]["4"]["estimators"]["lsq_log"]
    assert back.estimate("beta", 4, "lsq_log") == Estimate(
        e["value"], tuple(e["ci95"]), e["n"], e["status"]
    )
    assert back.estimate("sigma", "all").value == fits["sigma"]["all"]["value"]
    assert back.estimate("sigma_sd", 4).value == fits["sigma_sd"]["4"]["value"]
    assert back.estimate("beta", 99) is ABSENT and not ABSENT.fitted
    assert back.populations("beta") == tuple(fits["beta"])
    assert back.entry("beta", 4)["paper"] == 4.0
    with pytest.raises(ValueError, match=r"dem_fits\.json: no estimator 'median' of 'beta'"):
        back.estimate("beta", 4, "median")
    with pytest.raises(ValueError, match="quantity 'gamma'"):
        back.estimate("gamma")
    with pytest.raises(TypeError):  # read-only
        back.raw["sigma"]["all"] = {}


def test_a_fit_parameters_file_round_trips_as_typed_values(tmp_path, fit_params):
    path = tmp_path / "fit_parameters.json"
    write_fit_parameters(path, fit_params)
    back = read_fit_parameters(path)
    assert isinstance(back, FitParameters)
    assert as_json(back.raw) == fit_params
    assert (back.scene, back.git_commit, back.anisotropic) == ("unit", "abc", False)
    assert len(back.claims) == len(fit_params["claims"]) > 0
    for row, raw in zip(back.claims, fit_params["claims"]):
        assert (row.claim_id, row.source, row.verdict, row.value) == (
            raw["claim_id"],
            raw["source"],
            raw["verdict"],
            raw["value"],
        )
        assert row.ci95 == (None if raw["ci95"] is None else tuple(raw["ci95"]))


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d.pop("sigma"), r"field 'sigma' is missing"),
        (lambda d: d["sigma"]["4"].pop("value"), r"field 'sigma\.4\.value' is missing"),
        (
            lambda d: d["beta"]["all"].update(value="5"),
            r"field 'beta\.all\.value' = '5' is invalid",
        ),
        (
            lambda d: d["beta"]["4"]["estimators"]["tail"].update(ci95=[1.0]),
            r"field 'beta\.4\.estimators\.tail\.ci95' = \[1\.0\] is invalid",
        ),
        (lambda d: d["pf_features"].pop("p0"), r"field 'pf_features\.p0' is missing"),
        (lambda d: d.update(n_packings="2"), r"field 'n_packings' = '2' is invalid"),
        (lambda d: d["sigma"].pop("all"), r"field 'sigma\.all' is missing"),
        (lambda d: d["sigma_sd"]["3"].pop("paper"), r"field 'sigma_sd\.3\.paper' is missing"),
        (
            lambda d: d["histograms"]["P_t"]["4"].update(n=-1),
            r"field 'histograms\.P_t\.4\.n' = -1 is invalid",
        ),
        (lambda d: d.update(sigma_form={}), r"field 'sigma_form' is not a field of dem_fits"),
        (lambda d: d.update(resampled="seeds"), r"field 'resampled' = 'seeds' is invalid"),
    ],
)
def test_a_dem_fits_file_violating_the_schema_is_refused_naming_file_and_field(
    tmp_path, fits, edit, match
):
    d = json.loads(json.dumps(fits))
    edit(d)
    path = tmp_path / "dem_fits.json"
    with pytest.raises(ResultsFormatError, match=rf"dem_fits\.json: {match}"):
        write_dem_fits(path, d)  # the writer refuses it ...
    assert not path.exists()
    _write_unchecked(path, d)
    with pytest.raises(ResultsFormatError, match=rf"dem_fits\.json: {match}"):
        read_dem_fits(path)  # ... and so does the reader


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d.pop("claims"), r"field 'claims' is missing"),
        (lambda d: d["claims"][0].pop("verdict"), r"field 'claims\.0\.verdict' is missing"),
        (
            lambda d: d["claims"][1].update(value="high"),
            r"field 'claims\.1\.value' = 'high' is invalid",
        ),
        (
            lambda d: d["dem"]["beta"]["4"].update(n=2.5),
            r"field 'dem\.beta\.4\.n' = 2\.5 is invalid",
        ),
        (lambda d: d.update(tolerance=0.1), r"field 'tolerance' is not a field of fit_parameters"),
        (lambda d: d.update(anisotropic="no"), r"field 'anisotropic' = 'no' is invalid"),
    ],
)
def test_a_fit_parameters_file_violating_the_schema_is_refused(tmp_path, fit_params, edit, match):
    d = json.loads(json.dumps(fit_params))
    edit(d)
    path = tmp_path / "fit_parameters.json"
    with pytest.raises(ResultsFormatError, match=rf"fit_parameters\.json: {match}"):
        write_fit_parameters(path, d)
    _write_unchecked(path, d)
    with pytest.raises(ResultsFormatError, match=rf"fit_parameters\.json: {match}"):
        read_fit_parameters(path)


@pytest.mark.parametrize(
    "text,match",
    [
        ("", "not valid JSON"),
        ('{"sigma": {', "not valid JSON"),
        ("[1, 2]", "expected a JSON object"),
        ("{}", "field 'format_version' is missing"),
    ],
)
def test_truncated_empty_or_foreign_dem_fits_is_refused_with_its_name(tmp_path, text, match):
    path = tmp_path / "dem_fits.json"
    path.write_text(text)
    with pytest.raises(ResultsFormatError, match=rf"dem_fits\.json: .*{match}"):
        read_dem_fits(path)


def test_missing_files_are_named(tmp_path):
    with pytest.raises(ResultsFormatError, match=r"nope\.json: no such DEM fits file"):
        read_dem_fits(tmp_path / "nope.json")
    with pytest.raises(ResultsFormatError, match=r"nope\.json: no such fit parameters file"):
        read_fit_parameters(tmp_path / "nope.json")


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d.update(format_version=99), "format_version 99 is not the supported"),
        (lambda d: d.update(format_version=1.7), "'format_version' = 1.7 is not an integer"),
        (lambda d: d.update(format_version="x"), "'format_version' = 'x' is not an integer"),
        (lambda d: d["sigma"]["all"].update(value=0.25), "does not match 'digest_sha256'"),
        (lambda d: d.pop("digest_sha256"), "'digest_sha256' is missing"),
    ],
)
def test_versions_and_hand_edits_are_refused(tmp_path, fits, edit, match):
    path = tmp_path / "dem_fits.json"
    write_dem_fits(path, fits)
    d = json.loads(path.read_text())
    edit(d)
    path.write_text(json.dumps(d))
    with pytest.raises(ResultsFormatError, match=rf"dem_fits\.json: .*{match}"):
        read_dem_fits(path)


def test_fit_parameters_are_refused_when_edited_or_of_another_version(tmp_path, fit_params):
    path = tmp_path / "fit_parameters.json"
    write_fit_parameters(path, fit_params)
    d = json.loads(path.read_text())
    path.write_text(json.dumps({**d, "scene": "y"}))
    with pytest.raises(ResultsFormatError, match=r"fit_parameters\.json: content does not"):
        read_fit_parameters(path)
    _write_unchecked(path, {**d, "schema_version": SCHEMA_VERSION - 1})
    with pytest.raises(ResultsFormatError, match=r"schema_version 3 is not the supported 4"):
        read_fit_parameters(path)


def test_the_schemas_carry_the_versions_of_the_formats():
    assert schema("dem_fits")["properties"]["format_version"] == {"const": DEM_FITS_VERSION}
    assert schema("fit_parameters")["properties"]["schema_version"] == {"const": SCHEMA_VERSION}
