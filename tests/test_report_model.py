"""edwards.report.model: the report as frozen dataclasses, its one to_json, the schema and the
documentation of fit_parameters.json checked against the dataclasses."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from conftest import ROOT, json_numbers
from edwards.formats.fits_json import schema as load_schema
from edwards.report import claims, markdown, model as M, sections
from edwards.report import verdicts as V
from helpers import fake_result


def _schema():
    return load_schema("fit_parameters")


@pytest.mark.parametrize("section", list(M.SCHEMA_SECTIONS))
def test_the_schema_names_exactly_the_fields_of_each_dataclass(section):
    """Every property of a section of fit_parameters.schema.json is a JSON key of its
    dataclass, in the same order, and no key is left out of the schema (which refuses unknown
    fields there)."""
    schema = _schema()
    assert M.schema_properties(schema, section) == list(M.json_keys(M.SCHEMA_SECTIONS[section]))
    node = schema if section == "" else schema["$defs"][section]
    assert node["additionalProperties"] is False
    assert set(node.get("required", ())) <= set(M.json_keys(M.SCHEMA_SECTIONS[section]))


def test_results_readme_lists_the_keys_generated_from_the_schema():
    text = (ROOT / "results" / "README.md").read_text()
    block = re.search(r"<!-- fit_parameters keys: generated.*?-->\n(.*?)<!-- end -->", text, re.S)
    assert block, "results/README.md has no generated key list"
    assert block.group(1) == M.schema_keys_markdown(_schema())


def test_the_model_docstring_documents_every_top_level_and_section_key():
    doc = M.__doc__
    for section in M.SCHEMA_SECTIONS:
        for key in M.schema_properties(_schema(), section):
            assert f"``{key}``" in doc, (section, key)


def test_to_json_is_where_a_non_finite_number_becomes_null():
    row = claims._row(
        "pf_zero",
        "DEM",
        "q",
        0.0,
        np.float64(0.5),
        [0.1, 0.9],
        verdict=V.Verdict(
            V.AGREES, "agrees (x)", {"d": float("nan")}, {"t": np.float32(0.25)}, "s"
        ),
    )
    j = M.to_json(
        {
            "a": float("inf"),
            "n": np.int64(3),
            "b": np.bool_(True),
            "v": np.array([1.0, np.nan]),
            "row": row,
        }
    )
    assert j["a"] is None and j["n"] == 3 and type(j["n"]) is int and j["b"] is True
    assert j["v"] == [1.0, None]
    assert list(j["row"]) == list(M.ClaimRow.json_keys())
    assert j["row"]["verdict"] == "agrees" and j["row"]["distances"] == {"d": None}
    assert j["row"]["thresholds"] == {"t": 0.25}
    assert M.ClaimRow.from_json(j["row"]).verdict.code == V.AGREES
    # the model itself keeps the numbers it was given (frozen)
    with pytest.raises(dataclasses.FrozenInstanceError):
        row.value = 1.0


def test_report_round_trips_through_its_json(dem_fits):  # noqa: F811
    theories = {"isotropic": {"separable": fake_result(mode="separable"), "full": fake_result()}}
    rep = sections.build_report(dem_fits, theories, scene="unit", scene_parameters={})
    assert isinstance(rep.dem, M.DemSection) and isinstance(rep.claims[0], M.ClaimRow)
    assert isinstance(rep.theory["isotropic"]["full"], M.TheoryEntry)
    assert math.isnan(rep.theory["isotropic"]["full"].sigma["lsq"])  # NaN kept in the model
    j = M.to_json(rep)
    assert j["theory"]["isotropic"]["full"]["sigma"]["lsq"] is None  # null in the JSON
    assert all(math.isfinite(v) for v in json_numbers(j))
    assert M.to_json(M.Report.from_json(j)) == j
    assert markdown.render_markdown(rep) == markdown.render_markdown(j)
    assert j == sections.fit_parameters(dem_fits, theories, scene="unit", scene_parameters={})


def test_a_new_claim_row_touches_only_the_claim_and_its_test(dem_fits, monkeypatch, tmp_path):  # noqa: F811
    """A claim added to claims.CLAIMS with its rows reaches the JSON (schema-checked), the
    claim verdicts, the summary and report.md with no other change."""
    monkeypatch.setitem(
        claims.CLAIMS, "z_max", ("Z <= 6 (a test claim)", "no grain has more than six contacts.")
    )
    dem_rows = claims._dem_rows

    def with_new(dem, verdicts, *rest):  # reads the model's DemSection as it is
        z_max = float(max(int(z) for z, n in dem.Z_count.items() if n))
        return dem_rows(dem, verdicts, *rest) + [
            claims._row(
                "z_max",
                "DEM",
                "largest Z",
                6.0,
                z_max,
                verdict=V.value_verdict(6.0, z_max, [z_max, z_max]),
            )
        ]

    monkeypatch.setattr(claims, "_dem_rows", with_new)
    theories = {"isotropic": {"separable": fake_result(mode="separable")}}
    rep = sections.build_report(dem_fits, theories, scene="unit", scene_parameters={})
    z_max = max(int(z) for z, n in rep.dem.Z_count.items() if n)
    assert rep.claim_verdicts["z_max"] == {"-": "agrees" if z_max == 6 else "disagrees"}
    assert "Z <= 6 (a test claim)" in rep.summary
    path = tmp_path / "fit_parameters.json"
    sections.write_json(rep, path)
    back = json.loads(path.read_text())
    assert [r for r in back["claims"] if r["claim_id"] == "z_max"][0]["value"] == z_max
    md = markdown.render(rep)
    assert "Z <= 6 (a test claim)" in md and "no grain has more than six contacts." in md


def test_earlier_version_4_files_still_pass_the_schema(dem_fits):  # noqa: F811
    """Version-4 files written before the by-Z section had ``headline``/``beta_slope``, the
    theory entries ``convergence``/``angle_test`` and the report an ``fne`` key stay
    readable; an unknown field in a section is refused."""
    from edwards.formats.fits_json import ResultsFormatError, check_schema

    j = sections.fit_parameters(
        dem_fits, {"isotropic": {"full": fake_result()}}, scene="unit", scene_parameters={}
    )
    j["theory_by_z"] = {
        "primary_mode": "full_by_z",
        "populations": {},
        "rows": [],
        "shapes": [],
        "modes": {},
        "excluded": {},
        "answer": "x",
    }
    for e in (e for b in j["theory"].values() for e in b.values()):
        del e["convergence"], e["angle_test"]
    del j["fne"]
    check_schema(j, "fit_parameters", "old.json")
    j["theory_by_z"]["extra"] = 1
    with pytest.raises(ResultsFormatError, match="theory_by_z"):
        check_schema(j, "fit_parameters", "old.json")
