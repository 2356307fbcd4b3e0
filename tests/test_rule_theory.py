"""Rule `theory` on the smoke scene, from a fixture ensemble.h5 (synthetic Z = 4 fabric)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from conftest import run_snakemake
from edwards import transport as tr

pytestmark = pytest.mark.slow


def write_fixture_ensemble(path, n_z4=2500, seed=5):
    """An ensemble.h5 in the tables format: Z = 4 grains (60 deg hard-core fabric), plus Z = 3
    grains and Z = 4 rattlers that the fabric must leave out."""
    rng = np.random.default_rng(seed)
    fab4 = tr.synthetic_fabric(n_z4, 60.0, rng)
    fab3 = tr.synthetic_fabric(300, 60.0, rng)[:, :3]
    rat = tr.synthetic_fabric(200, 60.0, rng)
    angs = list(fab4) + list(fab3) + list(rat)
    z = np.array([4] * n_z4 + [3] * 300 + [4] * 200)
    rattler = np.array([False] * (n_z4 + 300) + [True] * 200)
    n = len(angs)
    seeds = np.where(np.arange(n) % 2 == 0, 1, 2).astype(np.int64)
    grain = np.arange(n, dtype=np.int64)
    grains = {"seed": seeds, "grain": grain, "x": rng.uniform(size=n), "y": rng.uniform(size=n),
              "diameter": rng.uniform(1, 1.5, size=n), "z": z.astype(np.int64),
              "rattler": rattler, "w_x": np.ones(n), "w_y": np.ones(n), "t": 2 * np.ones(n),
              "s": np.zeros(n), "residual_force": np.zeros(n)}
    cs, cg, ca = [], [], []
    for i, a in enumerate(angs):
        for v in a:
            cs.append(seeds[i]), cg.append(i), ca.append(np.angle(np.exp(1j * v)))
    m = len(ca)
    ca = np.asarray(ca)
    contacts = {"seed": np.asarray(cs, np.int64), "grain": np.asarray(cg, np.int64),
                "other": rng.integers(0, n, size=m), "force": rng.exponential(size=m),
                "angle": ca, "f_x": np.cos(ca), "f_y": np.sin(ca), "unique": np.ones(m, bool)}
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as h5:
        for gname, cols in (("grains", grains), ("contacts", contacts)):
            g = h5.create_group(gname)
            for k, v in cols.items():
                g.create_dataset(k, data=v)
    return fab4


def test_rule_theory_smoke(workflow_dir):
    fab = write_fixture_ensemble(workflow_dir / "results/smoke/tables/ensemble.h5")
    # the reader keeps only the Z = 4 non-rattlers, sorted by (seed, grain): seed 1 (even) first
    np.testing.assert_allclose(tr.read_fabric(workflow_dir / "results/smoke/tables/ensemble.h5"),
                               np.concatenate([fab[0::2], fab[1::2]]), atol=1e-12)
    targets = ["results/smoke/theory/isotropic.h5", "results/smoke/theory/compressed_x.h5"]
    # targets first: --config and --allowed-rules take several values
    run_snakemake(workflow_dir, *targets, "--allowed-rules", "theory", "--config",
                  "scene=smoke")
    for name, ratio in (("isotropic", 1.0), ("compressed_x", 1.5)):
        path = workflow_dir / f"results/smoke/theory/{name}.h5"
        r = tr.read_theory(path)
        assert r.loading == name and r.ratio_target == ratio and r.mode == "full"
        assert r.converged and r.iterations < 60
        assert r.n_fabrics == 2000 and r.n_loads == 16
        assert "packings" in r.fabric_source and "2000 of 2500" in r.fabric_source
        assert r.ratio_achieved == pytest.approx(ratio, rel=1e-6 if ratio != 1 else 0.03)
        for P, e in ((r.P_f, r.f_edges), (r.P_x, r.fx_edges), (r.P_s, r.s_edges),
                     (r.P_t, r.t_edges)):
            assert np.all(np.isfinite(P)) and np.all(P >= 0)
            mass = np.sum(P * np.diff(e))
            assert 0.99 < mass <= 1 + 1e-9
        assert np.sum(r.P_ftheta) * np.diff(r.f_edges)[0] * 4 * np.diff(r.phi_edges)[0] \
            == pytest.approx(np.sum(r.P_f * np.diff(r.f_edges)))
        assert set(r.beta) == set(tr.BETA_ESTIMATORS) and set(r.sigma) == {"mle", "lsq"}
        with h5py.File(path, "r") as h5:
            assert h5.attrs["format_version"] == tr.FORMAT_VERSION
            assert "git_commit" in h5.attrs and "versions" in h5.attrs
        assert r.params["theory"]["n_fabrics"] == 2000 and r.params["scene"] == "smoke"
        log = (workflow_dir / f"logs/smoke/theory/{name}.log").read_text()
        assert "converged=True" in log
        assert (workflow_dir / f"benchmarks/smoke/theory/{name}.tsv").exists()
    iso = tr.read_theory(workflow_dir / "results/smoke/theory/isotropic.h5")
    assert 0.2 < iso.sigma["mle"] < 0.32 and iso.lambda_x == 0.0
    # no temporary files left beside the outputs
    assert sorted(p.name for p in (workflow_dir / "results/smoke/theory").iterdir()) == \
        ["compressed_x.h5", "isotropic.h5"]
