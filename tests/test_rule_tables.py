"""Rules `grains`, `merge` and `dem_fits` through Snakemake on the smoke scene.

Hand-built packings (valid per edwards.formats.packing) stand in for the DEM, so only these three
rules run (``--allowed-rules``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import run_snakemake
from edwards.tables.loads import packing_tables
from edwards.formats.packing import write_packing
from edwards.formats.tables import read_attrs, read_tables
from helpers import make_packing
from h5edit import resealed

pytestmark = pytest.mark.slow

RULES = ("--allowed-rules", "grains", "merge", "dem_fits")
TARGETS = ("results/smoke/tables/ensemble.h5", "results/smoke/tables/dem_fits.json")


def _packings(wf, seeds=(1, 2)):
    """Fixture packings that record the smoke scene's packing parameters (what `grains`
    expects of a packing of this config)."""
    import json

    from helpers import smoke_made_from

    made = smoke_made_from()["packing"]
    out = {}
    for s in seeds:
        p = make_packing(n_side=24, seed=s)
        p.attrs["parameters"] = json.dumps({"scene": "smoke", "seed": s, **made})
        write_packing(wf / f"results/smoke/packings/seed{s}.h5", p)
        out[s] = p
    return out


def test_grains_merge_and_fits_on_the_smoke_scene(workflow_dir):
    wf = workflow_dir
    packs = _packings(wf)
    run_snakemake(wf, *TARGETS, *RULES)
    g, c = read_tables(wf / "results/smoke/tables/ensemble.h5")
    a = read_attrs(wf / "results/smoke/tables/ensemble.h5")
    assert a["scene"] == "smoke" and a["seeds"] == [1, 2] and a["boundary_width"] == 4.0
    assert a["sources"] == ["results/smoke/tables/seed1.h5", "results/smoke/tables/seed2.h5"]
    # the per-seed rows are exactly the library's tables of each packing (width 4 diameters)
    for s, p in packs.items():
        ref_g, ref_c = packing_tables(p, 4.0)
        np.testing.assert_array_equal(g.loc[g.seed == s, "grain"], ref_g["grain"])
        np.testing.assert_allclose(g.loc[g.seed == s, "s"], ref_g["s"])
        assert (c.seed == s).sum() == len(ref_c["grain"])
        d = 4.0 * np.mean(2 * p.radii)
        half = p.walls[1]
        gs = g[g.seed == s]
        assert np.all(np.maximum(np.abs(gs.x), np.abs(gs.y)) < half - d)
        assert 0 < len(gs) < p.n_grains
        s_attrs = read_attrs(wf / f"results/smoke/tables/seed{s}.h5")
        assert s_attrs["sources"] == [f"results/smoke/packings/seed{s}.h5"]
        assert s_attrs["boundary_lengths"][str(s)] == pytest.approx(d)
    fits = json.loads((wf / "results/smoke/tables/dem_fits.json").read_text())
    assert fits["n_packings"] == 2 and fits["scene"] == "smoke"
    assert fits["n_interior_grains"] == len(g)
    assert fits["Z_count"] == {
        str(k): int(v) for k, v in g[~g.rattler].z.value_counts().sort_index().items()
    }
    assert fits["n_bootstrap"] == 200
    for q in ("sigma", "beta"):
        for key in ("all", "3", "4", "5"):
            e = fits[q][key]
            n = e["n"]
            if n < 20:
                assert e["status"] == f"not fitted (n = {n})" and e["value"] is None
            else:
                assert e["status"].startswith("fitted") or e["value"] is None
    assert fits["sigma"]["all"]["status"] == "fitted" and 0 < fits["sigma"]["all"]["value"] < 1
    for rule in ("grains", "merge", "dem_fits"):
        assert list((wf / "logs/smoke" / rule).glob("*.log")), rule
        assert list((wf / "benchmarks/smoke" / rule).glob("*.tsv")), rule
    # the whole file is valid strict JSON (no NaN)
    json.loads(
        (wf / "results/smoke/tables/dem_fits.json").read_text(),
        parse_constant=lambda x: pytest.fail(f"non-JSON constant {x}"),
    )


def test_bad_packing_file_fails_the_rule_naming_file_and_field(workflow_dir):
    wf = workflow_dir
    _packings(wf)
    with resealed(wf / "results/smoke/packings/seed2.h5") as f:
        del f["contacts/angle"]
    proc = run_snakemake(wf, "results/smoke/tables/seed2.h5", *RULES, check=False)
    assert proc.returncode != 0
    log = (wf / "logs/smoke/grains/seed2.log").read_text()
    assert "results/smoke/packings/seed2.h5: dataset 'contacts/angle' is missing" in log
    assert not (wf / "results/smoke/tables/seed2.h5").exists()
