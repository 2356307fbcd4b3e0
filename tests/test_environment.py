"""The environment as written: requirements.lock pins exactly one version of every package
and satisfies the ranges of pyproject.toml; environment.yml installs from the lock; no rule
carries a `conda:` directive (the rules run in the environment Snakemake runs in)."""

from __future__ import annotations

import re
import tomllib

import yaml
from packaging.markers import Marker
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from conftest import ROOT

LOCK = ROOT / "requirements.lock"


def lock_pins() -> dict[str, tuple[Version, Marker | None]]:
    """{canonical name: (version, marker)} of every line of the lock; each name once."""
    pins: dict = {}
    for line in LOCK.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        req = Requirement(line)
        spec = list(req.specifier)
        assert len(spec) == 1 and spec[0].operator == "==", f"not an exact pin: {line!r}"
        name = canonicalize_name(req.name)
        assert name not in pins, f"{name} pinned twice"
        pins[name] = (Version(spec[0].version), req.marker)
    return pins


def project_requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [
        Requirement(r)
        for r in (*project["dependencies"], *project["optional-dependencies"]["test"])
    ]


def test_the_lock_satisfies_every_range_of_pyproject():
    pins = lock_pins()
    reqs = project_requirements()
    assert len(reqs) >= 10
    for req in reqs:
        name = canonicalize_name(req.name)
        assert name in pins, f"{req} is not in requirements.lock"
        version, marker = pins[name]
        assert marker is None, f"{name}: a direct dependency is locked for every platform"
        assert req.specifier.contains(version), f"lock has {name}=={version}, pyproject {req}"
        assert len(req.specifier) == 2, f"{req}: a range (lower and upper bound), not a pin"
    # every package the extras pull in is locked too (snakemake[reports] -> pygments, ...)
    assert "pygments" in pins and "pytest" in pins


def test_a_lock_that_breaks_a_range_is_caught():
    req = Requirement("numpy>=2.4,<3")
    assert not req.specifier.contains(Version("3.0.0"))
    assert not req.specifier.contains(Version("2.3.5"))
    assert req.specifier.contains(lock_pins()["numpy"][0])


def test_environment_yml_installs_the_lock_and_no_rule_asks_for_conda():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    py = [d for d in env["dependencies"] if isinstance(d, str) and d.startswith("python")]
    assert py == ["python=3.11"]
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert pip == ["-r requirements.lock", "-e ."]
    rules = sorted((ROOT / "workflow" / "rules").glob("*.smk"))
    assert rules, "no rules file found"
    for smk in rules:
        assert not re.search(r"^\s*conda:", smk.read_text(), re.M), smk.name
