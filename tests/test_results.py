"""edwards.open_results: the theory's densities with their coordinates, file names to
(loading, mode), defaults, and clear errors for what is not built."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import edwards
from edwards.results import Results, theory_densities


def _fake_theory():
    f = np.linspace(0.0, 4.0, 5)  # 4 bins of width 1
    phi = np.linspace(0.0, np.pi / 2, 3)  # 2 bins
    s = np.linspace(-1.0, 1.0, 3)
    pf = np.array([0.4, 0.3, 0.2, 0.1])
    return SimpleNamespace(
        mode="full",
        f_edges=f,
        fx_edges=f,
        phi_edges=phi,
        s_edges=s,
        t_edges=f,
        P_f=pf,
        P_fx=pf,
        P_s=np.array([0.5, 0.5]),
        P_t=pf,
        P_ftheta=np.outer(pf, [2 / np.pi, 2 / np.pi]),
    )  # per radian on [0, pi/2]


def test_theory_densities_carry_their_bins():
    d = theory_densities(_fake_theory())
    assert set(d) == {"P_f", "P_fx", "P_s", "P_t", "P_ftheta"}
    pf = d["P_f"]
    assert list(pf.columns) == ["lo", "hi", "centre", "density"]
    assert pf["centre"].tolist() == [0.5, 1.5, 2.5, 3.5]
    assert float(((pf.hi - pf.lo) * pf.density).sum()) == pytest.approx(1.0)
    assert float(((d["P_s"].hi - d["P_s"].lo) * d["P_s"].density).sum()) == pytest.approx(1.0)
    cells = d["P_ftheta"]
    assert len(cells) == 8 and cells["phi"].nunique() == 2
    mass = ((cells.f_hi - cells.f_lo) * (cells.phi_hi - cells.phi_lo) * cells.density).sum()
    assert mass == pytest.approx(1.0)
    # row order: f major, phi minor, as the (n_f, n_phi) array
    assert cells["density"].tolist() == pytest.approx(_fake_theory().P_ftheta.ravel().tolist())


def test_a_density_off_its_grid_is_refused():
    bad = _fake_theory()
    bad.P_s = np.array([1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="P_s: 3 values on 2 bins"):
        theory_densities(bad)


def test_file_names_give_loading_and_mode(tmp_path):
    root = tmp_path / "results" / "demo"
    (root / "theory").mkdir(parents=True)
    for name in (
        "isotropic_full",
        "isotropic_separable",
        "compressed_x_separable_geometric",
        "notes",
    ):
        (root / "theory" / f"{name}.h5").write_bytes(b"")
    res = Results(root)
    assert res.scene == "demo"
    assert res.theories == [
        ("compressed_x", "separable_geometric"),
        ("isotropic", "full"),
        ("isotropic", "separable"),
    ]
    assert res._default_theory(None, None) == ("isotropic", "separable")
    assert res._default_theory("compressed_x", None) == ("compressed_x", "separable_geometric")


def test_what_is_not_built_is_named(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="no such results folder"):
        edwards.open_results(tmp_path / "nowhere")
    (tmp_path / "results" / "demo").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    res = edwards.open_results("demo")  # a scene name: results/<name>
    assert res.root.as_posix() == "results/demo"
    with pytest.raises(
        FileNotFoundError,
        match=r"results/demo/tables/ensemble.h5: not built "
        r"\(a scene with `tables_from:`",
    ):
        res.grains
    with pytest.raises(FileNotFoundError, match="no theory file built"):
        res.theory()
    with pytest.raises(FileNotFoundError, match="fig1_force_distribution.csv: not built"):
        res.figure("fig1_force_distribution")
    assert res.seeds == [] and res.figures == []


def test_a_theory_by_z_is_read_with_its_populations(tmp_path):
    import numpy as np

    from edwards import open_results, transport
    from edwards.transport import mixture

    rng = np.random.default_rng(0)
    fab = {z: transport.synthetic_fabric(100, 360.0 / z / 2, rng, z=z) for z in (3, 4, 5)}
    res = mixture.solve_mixture(
        fab,
        {3: 0.3, 4: 0.5, 5: 0.2},
        n_loads=8,
        seed=0,
        n_bootstrap=0,
        mode="full_by_z",
        loading="isotropic",
    )
    (tmp_path / "theory").mkdir()
    transport.write_theory(res, tmp_path / "theory" / "isotropic_full_by_z.h5")
    r = open_results(tmp_path)
    assert r.theories == [("isotropic", "full_by_z")]
    th = r.theory("isotropic", "full_by_z")  # the one result type, one population per Z
    assert isinstance(th, transport.TheoryResult) and sorted(th.populations) == [3, 4, 5]
    d = r.densities("isotropic", "full_by_z")
    assert sorted(d["P_t_by_z"]["z"].unique()) == [3, 4, 5]
    for z, p in res.populations.items():
        block = d["P_t_by_z"].loc[d["P_t_by_z"]["z"] == z]
        np.testing.assert_array_equal(block["density"], p.P_t)
        assert float((block["density"] * (block["hi"] - block["lo"])).sum()) <= 1 + 1e-12
    np.testing.assert_array_equal(d["P_s"]["density"], res.all["P_s"])
