"""Checked readers of dem_fits.json and fit_parameters.json: the file's name in every message."""

from __future__ import annotations

import json

import pytest

from edwards.report.parameters import SCHEMA_VERSION
from edwards.formats.fits_json import (ResultsFormatError, read_dem_fits, read_fit_parameters,
                                       write_result_json)
from edwards.stats.ensemble import dem_summary
from test_stats import synthetic_tables


@pytest.fixture(scope="module")
def fits():
    g, c = synthetic_tables(n_seeds=2)
    return json.loads(json.dumps(dem_summary(g, c, n_bootstrap=10, histograms=False)))


def test_a_good_file_reads_back(tmp_path, fits):
    path = tmp_path / "dem_fits.json"
    write_result_json(path, fits)
    assert read_dem_fits(path)["sigma"]["all"]["value"] == fits["sigma"]["all"]["value"]


@pytest.mark.parametrize("text,match", [
    ("", "not valid JSON"), ('{"sigma": {', "not valid JSON"), ("[1, 2]", "expected a JSON object"),
    ("{}", "field 'format_version' is missing"),
])
def test_truncated_empty_or_foreign_dem_fits_is_refused_with_its_name(tmp_path, text, match):
    path = tmp_path / "dem_fits.json"
    path.write_text(text)
    with pytest.raises(ResultsFormatError, match=rf"dem_fits\.json: .*{match}"):
        read_dem_fits(path)


@pytest.mark.parametrize("edit,match", [
    (lambda d: d.pop("sigma"), "field 'sigma' is missing"),
    (lambda d: d["sigma"]["4"].pop("value"), r"field 'sigma\.4\.value' is missing"),
    (lambda d: d["beta"]["all"].update(value="5"), r"'beta\.all\.value' = '5' is neither"),
    (lambda d: d["pf_features"].pop("p0"), r"'pf_features\.p0' is missing"),
    (lambda d: d.update(n_packings="2"), "'n_packings'"),
])
def test_missing_or_mistyped_fields_are_named(tmp_path, fits, edit, match):
    d = json.loads(json.dumps(fits))
    edit(d)
    path = tmp_path / "dem_fits.json"
    write_result_json(path, d)          # a fresh digest: the field check is what refuses
    with pytest.raises(ResultsFormatError, match=match):
        read_dem_fits(path)


def test_missing_file_and_fit_parameters(tmp_path):
    with pytest.raises(ResultsFormatError, match=r"nope\.json: no such DEM fits file"):
        read_dem_fits(tmp_path / "nope.json")
    path = tmp_path / "fit_parameters.json"
    write_result_json(path, {"schema_version": SCHEMA_VERSION})
    with pytest.raises(ResultsFormatError, match=r"fit_parameters\.json: field 'scene' is missing"):
        read_fit_parameters(path)


@pytest.mark.parametrize("edit,match", [
    (lambda d: d.update(format_version=99), "format_version 99 is not the supported"),
    (lambda d: d.update(format_version=1.7), "'format_version' = 1.7 is not an integer"),
    (lambda d: d.update(format_version="x"), "'format_version' = 'x' is not an integer"),
    (lambda d: d["sigma"]["all"].update(value=0.25), "does not match 'digest_sha256'"),
    (lambda d: d.pop("digest_sha256"), "'digest_sha256' is missing"),
])
def test_versions_and_hand_edits_are_refused(tmp_path, fits, edit, match):
    path = tmp_path / "dem_fits.json"
    write_result_json(path, fits)
    d = json.loads(path.read_text())
    edit(d)
    path.write_text(json.dumps(d))
    with pytest.raises(ResultsFormatError, match=rf"dem_fits\.json: .*{match}"):
        read_dem_fits(path)


def test_fit_parameters_are_refused_when_edited(tmp_path):
    path = tmp_path / "fit_parameters.json"
    write_result_json(path, {"schema_version": SCHEMA_VERSION, "scene": "x"})
    d = json.loads(path.read_text())
    d["scene"] = "y"
    path.write_text(json.dumps(d))
    with pytest.raises(ResultsFormatError, match=r"fit_parameters\.json: content does not"):
        read_fit_parameters(path)
