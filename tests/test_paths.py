"""The table of path templates (edwards.base.paths): filling, refusals, and that the job list and
the library build their paths from it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from edwards.base import paths
from edwards.studies import sensitivity
from edwards.pipeline import jobs

ROOT = Path(__file__).resolve().parents[1]


def test_pattern_fills_some_fields_and_path_all():
    assert paths.fields(paths.RESULTS["theory"]) == ("scene", "loading", "mode")
    assert (
        paths.pattern(paths.RESULTS["figure"], name="fig1", ext="pdf")
        == "results/{scene}/figures/fig1.pdf"
    )
    assert (
        paths.path("theory", scene="smoke", loading="isotropic", mode="separable")
        == "results/smoke/theory/isotropic_separable.h5"
    )
    assert paths.path("tradeoff_csv") == "results/tradeoff/tradeoff.csv"
    assert paths.log("pack", "seed{seed}") == "logs/{scene}/pack/seed{seed}.log"
    assert paths.benchmark("merge", "ensemble", "paper") == "benchmarks/paper/merge/ensemble.tsv"
    with pytest.raises(ValueError, match=r"give \['seed'\]"):
        paths.path("packing", scene="smoke")
    with pytest.raises(ValueError, match="no field"):
        paths.pattern(paths.RESULTS["ensemble"], seed=1)
    with pytest.raises(ValueError, match="'packings'.*choose from"):
        paths.path("packings", scene="smoke", seed=1)


def test_every_result_lives_under_results_and_every_scene_file_under_its_scene():
    for kind, t in paths.RESULTS.items():
        assert t.startswith("results/"), kind
        if not kind.startswith(("tradeoff", "pressure")):
            assert t.startswith("results/{scene}/"), kind
    # distinct kinds, distinct files
    assert len(set(paths.RESULTS.values())) == len(paths.RESULTS)


def test_the_job_list_and_the_library_use_the_templates():
    assert jobs.benchmark_path(("paper", "theory", "isotropic_full")) == paths.benchmark(
        "theory", "isotropic_full", "paper"
    )
    files = sensitivity.solve_files("smoke", ["dem", {"name": "hardcore_60"}], ["full"])
    assert files == [
        paths.path("sensitivity_solve", scene="smoke", fabric=f, closure="full")
        for f in ("dem", "hardcore_60")
    ]


def test_theory_stems_are_built_and_parsed_in_one_place():
    """paths.theory_stem and its inverse split_theory_stem: the file, the job list and the
    results' listing agree; loadings and modes with "_" split at the longest mode that fits."""
    from edwards.transport import modes

    names = modes.names()
    for loading in ("isotropic", "compressed_x", "a_b_c"):
        for mode in names:
            stem = paths.theory_stem(loading, mode)
            assert paths.split_theory_stem(stem, names) == (loading, mode)
            assert (
                paths.path("theory", scene="s", loading=loading, mode=mode)
                == f"results/s/theory/{stem}.h5"
            )
    # "separable_by_z" also ends with "_z" and "by_z": the registered mode wins, whole
    assert paths.split_theory_stem("iso_separable_by_z", ["z", "by_z", "separable_by_z"]) == (
        "iso",
        "separable_by_z",
    )
    for bad in ("isotropic", "_separable", "isotropic_unknown"):
        with pytest.raises(ValueError, match=repr(bad)):
            paths.split_theory_stem(bad, names)
    # the job list builds the stems the rules log and benchmark under
    cfg = {
        "a": {"seeds": [3], "theory": {"modes": ["separable", "full_by_z", "fne"]}},
        "b": {
            "seeds": [3],
            "packings_from": "a",
            "tables_from": "a",
            "theory": {"modes": ["full"]},
        },
    }
    got = jobs.scene_jobs("a", cfg, ["iso_x"])
    assert got == [
        ("a", "pack", "seed3"),
        ("a", "grains", "seed3"),
        ("a", "merge", "ensemble"),
        ("a", "dem_fits", "dem_fits"),
        ("a", "theory", "iso_x_separable"),
        ("a", "theory", "iso_x_full_by_z"),
        ("a", "fne", "seed3"),
        ("a", "fne_summary", "summary"),
    ]
    for _, rule, stem in got:
        if rule != "theory":
            assert paths.STEMS[rule].format(seed=3) == stem
    assert [j[0] for j in jobs.scene_jobs("b", cfg, ["iso"])][:3] == ["a", "a", "a"]
    assert jobs.scene_jobs("b", cfg, ["iso"])[-1] == ("b", "theory", "iso_full")


def test_no_rules_file_spells_a_path_of_its_own():
    literal = re.compile(r"""["'](results|logs|benchmarks)/""")
    rules = sorted((ROOT / "workflow" / "rules").glob("*.smk"))
    assert rules, "no rules file found: the loop below would pass vacuously"
    for smk in rules:
        code = [ln for ln in smk.read_text().splitlines() if not ln.lstrip().startswith("#")]
        bad = [ln.strip() for ln in code if literal.search(ln)]
        assert bad == [], (smk.name, bad)


def test_the_rules_code_of_a_stage_is_every_module_of_its_folder():
    """figures, report and the sensitivity digest or list every module of their folder (the
    report's by-Z section included, which a hand-written list once left out)."""
    from edwards.base.provenance import package_files

    src = Path(__file__).resolve().parents[1] / "src" / "edwards"
    for folder in ("figures", "report", "studies/sensitivity"):
        got = {Path(p).resolve() for p in package_files(folder)}
        assert got == set((src / folder).rglob("*.py")), folder
    assert any(p.endswith("report/byz.py") for p in package_files("report"))
    assert sensitivity.source_files() == package_files("studies/sensitivity")
    with pytest.raises(ValueError, match="'nowhere' is not a folder of the package"):
        package_files("nowhere")
