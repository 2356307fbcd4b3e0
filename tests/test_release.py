"""Cite and reuse: one version everywhere (package, pyproject.toml, CITATION.cff, CHANGELOG),
the MIT license of pyproject.toml in LICENSE, the paper as the citation's reference, and the
version recorded in every output of the smoke scene."""

from __future__ import annotations

import json
import re
import tomllib

import h5py
import pytest
import yaml
from PIL import Image

import edwards
from conftest import ROOT
from edwards.figures.specs import FIGURES


def test_one_version_and_license_everywhere():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert project["version"] == edwards.__version__ == cff["version"]
    assert cff["preferred-citation"]["version"] == edwards.__version__
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert re.findall(r"^## (\S+)", changelog, re.M)[0] == edwards.__version__
    assert project["license"] == {"text": "MIT"} and cff["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n")
    assert "Permission is hereby granted, free of charge" in (ROOT / "LICENSE").read_text()


def test_the_citation_names_the_paper():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    (paper,) = cff["references"]
    assert paper["doi"] == "10.1103/PhysRevLett.94.148001"
    assert [a["family-names"] for a in paper["authors"]] == ["Metzger", "Donahue"]
    assert (paper["journal"], paper["volume"], paper["start"], paper["year"]) == (
        "Physical Review Letters",
        94,
        148001,
        2005,
    )


@pytest.mark.slow
def test_every_output_of_the_smoke_scene_records_the_version(smoke_workflow):
    from helpers import build_smoke

    wf = smoke_workflow
    build_smoke(wf)
    v = edwards.__version__
    res = wf / "results/smoke"
    h5s = [*res.glob("packings/*.h5"), *res.glob("tables/*.h5"), *res.glob("theory/*.h5")]
    assert len(h5s) >= 9
    for path in h5s:
        with h5py.File(path, "r") as h5:
            assert json.loads(h5.attrs["versions"])["edwards"] == v, path
    fits = json.loads((res / "tables/dem_fits.json").read_text())
    assert fits["provenance"]["versions"]["edwards"] == v
    fp = json.loads((res / "report/fit_parameters.json").read_text())
    assert fp["provenance"]["versions"]["edwards"] == v
    for name in FIGURES:
        meta = json.loads(Image.open(res / f"figures/{name}.png").text["Description"])
        assert meta["versions"]["edwards"] == v, name


def _text_fields(obj, where=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _text_fields(v, f"{where}.{k}" if where else k)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _text_fields(v, f"{where}[{i}]")
    elif isinstance(obj, str):
        yield where, obj


def test_the_citation_exports_clean_bibtex():
    """What a converter copies into BibTeX (titles, names, journal) holds none of BibTeX's
    special characters (an unescaped & breaks the entry); the preferred citation has what a
    @software entry needs. (The converter itself, cffconvert, is run when it is installed.)"""
    import shutil
    import subprocess

    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    for where, text in _text_fields(
        {k: cff[k] for k in ("title", "authors", "references", "preferred-citation")}
    ):
        if where.endswith(("doi", "url")):
            continue
        assert not re.search(r"[&%$#_{}~^\\]", text), f"{where}: {text!r}"
    pref = cff["preferred-citation"]
    assert pref["title"] == cff["title"] and pref["authors"] and pref["year"] == 2026
    assert pref["version"] == edwards.__version__
    if shutil.which("cffconvert"):
        bib = subprocess.run(
            ["cffconvert", "-f", "bibtex", "-i", str(ROOT / "CITATION.cff")],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        assert "Metzger and Donahue" in bib and " & " not in bib


def test_every_changelog_version_is_dated_with_its_commit():
    changelog = (ROOT / "CHANGELOG.md").read_text()
    heads = re.findall(r"^## (\S+)(.*)$", changelog, re.M)
    assert heads
    for version, rest in heads:
        assert re.match(r" — \d{4}-\d{2}-\d{2} \(.*\b[0-9a-f]{7}\b.*\)$", rest), (version, rest)
