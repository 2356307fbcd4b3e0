"""Anisotropic loadings of the transport solve (edwards.transport.anisotropy): convergence, ratio
recovery, mirror symmetry, the attainable range, and the target ratio from the DEM tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from edwards import transport as tr
from h5edit import resealed

#: moderate size: a 60 deg hard-core fabric, 2,000 fabrics x 32 loads
N_FABRICS, N_LOADS = 2000, 32


def _fabric(n=N_FABRICS, seed=3):
    return tr.synthetic_fabric(n, 60.0, np.random.default_rng(seed))


@pytest.fixture(scope="module")
def fabric():
    return _fabric()


@pytest.mark.parametrize("mode", ["separable", "full"])
@pytest.mark.parametrize("ratio", [0.67, 1.2, 1.5])
def test_anisotropic_solves_converge_and_meet_the_ratio(fabric, ratio, mode):
    # 80 force bins: the anisotropic stop is a fraction of the sampling error of the force
    # table, which grows as the root of the number of bins; at 160 bins and this sample size
    # it stops a little before the two orders of magnitude asserted below
    r = tr.solve(fabric, ratio, mode=mode, n_loads=N_LOADS, max_iterations=200, grids={"n_f": 80})
    assert r.converged and r.iterations < 200
    assert r.ratio_achieved == pytest.approx(ratio, rel=1e-6)
    # multipliers of opposite sign with lambda . <w> = 0 (the scaling identity)
    assert np.sign(r.lambda_x) == -np.sign(ratio - 1) and r.lambda_y == pytest.approx(
        -ratio * r.lambda_x
    )
    assert r.params["relaxation"] == tr.RELAXATION
    # the change of P_ftheta fell by two orders of magnitude from the first step
    assert r.history["l1"][-1] < 0.01 * r.history["l1"][1]
    # the loaded direction carries more force: P_s off-centre towards the larger load
    s = 0.5 * (r.s_edges[1:] + r.s_edges[:-1])
    assert np.sign(np.sum(s * r.P_s)) == np.sign(ratio - 1)


def test_relaxation_moves_the_iteration_not_the_fixed_point(fabric):
    a = tr.solve(fabric, 1.5, mode="full", n_loads=N_LOADS, max_iterations=200, tolerance_l1=2e-5)
    b = tr.solve(
        fabric,
        1.5,
        mode="full",
        n_loads=N_LOADS,
        max_iterations=400,
        tolerance_l1=2e-5,
        relaxation=0.4,
    )
    assert a.converged and b.converged
    assert a.sigma["mle"] == pytest.approx(b.sigma["mle"], rel=2e-3)
    assert a.beta["mle"] == pytest.approx(b.beta["mle"], rel=5e-3)
    assert a.lambda_x == pytest.approx(b.lambda_x, rel=5e-3)
    np.testing.assert_allclose(a.P_f, b.P_f, atol=3e-3)


def test_mirror_symmetry_ratio_and_inverse_with_x_y_swapped():
    """Swapping x and y (theta -> pi/2 - theta) maps the loading R onto 1/R: lambda_x <->
    lambda_y, s -> -s, folded angle phi -> pi/2 - phi (equal up to the load samples, which
    are not mirrored)."""
    theta = _fabric(4000, seed=7)
    g = {"n_f": 80}  # the bin noise of P_ftheta at this sample size is what atol allows for
    a = tr.solve(theta, 1.5, mode="full", n_loads=N_LOADS, max_iterations=200, grids=g)
    b = tr.solve(
        np.pi / 2 - theta, 1 / 1.5, mode="full", n_loads=N_LOADS, max_iterations=200, grids=g
    )
    assert a.converged and b.converged
    assert a.lambda_x == pytest.approx(b.lambda_y, rel=0.03)
    assert a.lambda_y == pytest.approx(b.lambda_x, rel=0.03)
    assert a.sigma["mle"] == pytest.approx(b.sigma["mle"], rel=0.01)
    np.testing.assert_allclose(a.P_s, b.P_s[::-1], atol=0.03 * a.P_s.max())
    # 6 %, was 5 %: the force table is the data's own density now, no blend smoothing its
    # thin bins (one of 720 bins at 5.5 %)
    np.testing.assert_allclose(a.P_ftheta, b.P_ftheta[:, ::-1], atol=0.06 * a.P_ftheta.max())
    np.testing.assert_allclose(a.P_f, b.P_f, atol=0.02 * a.P_f.max())


def test_extremes_of_the_attainable_range_are_stable_and_outside_is_refused():
    theta = _fabric(500, seed=11)
    lo, hi = tr.attainable_range(*_samples(theta, 16))
    assert lo < 1 < hi
    for ratio in (1.02 * lo, 0.98 * hi):
        r = tr.solve(theta, ratio, mode="full", n_loads=16, max_iterations=60)
        assert r.ratio_achieved == pytest.approx(ratio, rel=1e-6)
        for arr in (r.P_ftheta, r.P_f, r.P_fx, r.P_s, r.P_t, *r.history.values()):
            assert np.all(np.isfinite(np.asarray(arr)[1:] if arr.ndim == 1 else arr))
    for ratio in (0.98 * lo, 1.02 * hi):
        with pytest.raises(ValueError, match=r"not attainable .*attainable <w_x>/<w_y> in"):
            tr.solve(theta, ratio, mode="full", n_loads=16, max_iterations=60)


def _samples(theta, n_loads, seed=0):
    """The solver's load samples of ``theta`` (t, u, ray s values) at its default settings."""
    from edwards.transport.solver import GRID_DEFAULTS, _make_grid, _make_states

    st = _make_states(
        tr.check_fabric(theta), n_loads, seed, 1.25, _make_grid(GRID_DEFAULTS), lambda m: None
    )
    return st.t, st.u, st.rs


def test_bad_relaxation_is_refused():
    with pytest.raises(ValueError, match="relaxation = 0"):
        tr.solve(_fabric(100), 1.5, n_loads=8, relaxation=0.0)


# ------------------------------------------------------------------ the ratio from the tables


def _grains(wx, wy, z, rattler):
    n = len(wx)
    return pd.DataFrame(
        {
            "w_x": wx,
            "w_y": wy,
            "z": np.asarray(z, np.int64),
            "rattler": np.asarray(rattler, bool),
            "seed": np.ones(n, np.int64),
        }
    )


def test_dem_load_ratio_is_the_ratio_of_means_over_non_rattlers():
    rng = np.random.default_rng(0)
    n = 1000
    z = rng.integers(3, 7, size=n)
    ratt = rng.uniform(size=n) < 0.1
    wx, wy = rng.exponential(1.5, size=n), rng.exponential(1.0, size=n)
    wx[ratt] = 100.0  # rattlers must not count
    d = tr.dem_load_ratio(_grains(wx, wy, z, ratt))
    keep = ~ratt
    assert d["ratio"] == pytest.approx(wx[keep].mean() / wy[keep].mean(), rel=1e-12)
    k4 = keep & (z == 4)
    assert d["ratio_z4"] == pytest.approx(wx[k4].mean() / wy[k4].mean(), rel=1e-12)
    assert d["n"] == keep.sum() and d["n_z4"] == k4.sum()
    # ratio of means, not mean of ratios
    two = tr.dem_load_ratio(_grains([1.0, 3.0], [1.0, 1.0], [4, 4], [False, False]))
    assert two["ratio"] == 2.0


def test_dem_load_ratio_refuses_an_empty_population():
    with pytest.raises(ValueError, match="0 interior non-rattler"):
        tr.dem_load_ratio(_grains([1.0], [1.0], [4], [True]))
    with pytest.raises(ValueError, match="mean w_y = 0.0"):
        tr.dem_load_ratio(_grains([1.0], [0.0], [4], [False]))


def test_loading_source_is_written_for_tables_and_absent_for_config(tmp_path):
    import dataclasses

    import h5py

    r = tr.solve(_fabric(300), 1.2, n_loads=8, max_iterations=5)
    tr.write_theory(r, tmp_path / "config.h5")
    with h5py.File(tmp_path / "config.h5") as h5:
        assert not set(tr.SOURCE_ATTRS) & set(h5.attrs)
    assert tr.read_theory(tmp_path / "config.h5").loading_source == {"ratio_source": "config"}
    src = {
        "ratio_source": "tables",
        "ratio_dem": 1.2,
        "ratio_dem_z4": 1.3,
        "n_dem_grains": 50,
        "n_dem_grains_z4": 20,
    }
    tr.write_theory(dataclasses.replace(r, loading_source=src), tmp_path / "tables.h5")
    assert tr.read_theory(tmp_path / "tables.h5").loading_source == src
    with resealed(tmp_path / "tables.h5") as h5:
        del h5.attrs["ratio_dem"]
    with pytest.raises(tr.TheoryFormatError, match="ratio_dem"):
        tr.read_theory(tmp_path / "tables.h5")


def test_schema_takes_a_number_or_from_tables():
    from pathlib import Path

    from snakemake.utils import validate

    schema = str(Path(__file__).parents[1] / "workflow/schemas/config.schema.yaml")
    base = {"scene": "x", "scenes": {"x": {"n_grains": 600, "seeds": [1]}}}
    for ratio in (1.5, "from_tables"):
        validate({**base, "loadings": {"a": {"ratio": ratio}}}, schema=schema)
    for ratio in ("1.5", "tables", 0, -1.0):
        with pytest.raises(Exception):
            validate({**base, "loadings": {"a": {"ratio": ratio}}}, schema=schema)


@pytest.mark.parametrize("fade", [False, True])
def test_cloud_in_cell_edge_is_continuous_when_faded(fade):
    """A contact at f/<f> = 4 crossing the last bin centre (x = f/df - 1/2 = n_f - 1): without
    the fade its deposit vanishes at once (the jump that held anisotropic solves on a cycle);
    with it the deposit is continuous and goes to zero at the grid's end."""
    from edwards.transport.kernels import _accumulate

    W, t, u = np.ones((1, 1)), np.ones((1, 1)), np.full((1, 1), 0.5)
    rf = np.zeros((1, 2, 4))
    rf[0, :, 0] = 1.0  # one loaded contact: f / <f> = 4
    rs, phib, cabs = np.zeros((1, 2)), np.zeros((1, 4), np.int64), np.ones((1, 4))
    nf = 4

    def deposit(x):  # the contact's hcic mass when it sits at x = f/df - 1/2
        df = 4.0 / (x + 0.5)
        h = _accumulate(W, t, u, rf, rs, phib, cabs, df, nf, 1, 1.0, 4, 4, 1.0, 4, fade)
        return h[1][:, 0].sum() - 0.75  # the three unloaded contacts sit in bin 0 (0.25 each)

    below, above = deposit(nf - 1 - 1e-9), deposit(nf - 1 + 1e-9)
    assert below == pytest.approx(0.25)
    assert above == pytest.approx(0.25 if fade else 0.0)
    assert deposit(nf - 0.5) == pytest.approx(0.125 if fade else 0.0)
    assert deposit(nf + 0.1) == pytest.approx(0.0)
