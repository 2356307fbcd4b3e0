"""Rule-level test of `pack`: the smoke scene's packings through Snakemake, checked by content."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_snakemake
from edwards.formats.packing import ATTRS, read_packing

pytestmark = pytest.mark.slow


def test_pack_rule_writes_blocked_smoke_packings(smoke_workflow):
    targets = [f"results/smoke/packings/seed{k}.h5" for k in (1, 2)]
    run_snakemake(smoke_workflow, *targets, "--config", "scene=smoke")
    packs = [read_packing(smoke_workflow / t) for t in targets]
    for seed, pk in zip((1, 2), packs):
        a = pk.attrs
        for name in ATTRS:
            assert name in a
        assert a["seed"] == seed and a["n_grains"] == 600
        assert a["max_force_ratio"] <= a["force_tolerance"] == 1e-9
        assert abs(a["pressure"] / a["pressure_target"] - 1) <= 1e-6
        assert a["lowest_eigenvalue"] > 0
        assert np.all(2 * pk.radii >= 1.0) and np.all(2 * pk.radii <= 1.5)
        assert a["git_commit"] and "numba" in a["versions"]
        log = (smoke_workflow / f"logs/smoke/pack/seed{seed}.log").read_text()
        assert "blocked:" in log and "wrote" in log
        assert (smoke_workflow / f"benchmarks/smoke/pack/seed{seed}.tsv").exists()
    assert not np.array_equal(packs[0].positions, packs[1].positions)
    # no temporary files left behind
    assert not list((smoke_workflow / "results/smoke/packings").glob(".*"))
