"""The report away from isotropy (edwards.report.sections' section "Away from isotropy",
edwards.report.claims' not-applicable rows): known moments of s are reported as they are, an
isotropic ensemble keeps the paper's claims, the ratio check's 1% boundary, the packings'
stress."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from edwards.report import claims, sections
from edwards.stats import populations
from edwards.report import verdicts as V
from edwards.report.model import DemSection, TheoryEntry, to_json
from edwards.pipeline.scene import anisotropic_loading
from edwards.formats.fits_json import DemFits, as_json, read_fit_parameters
from edwards.stats.ensemble import dem_summary
from helpers import fake_result
from helpers import synthetic_tables

#: Mean and standard deviation of s per Z of the anisotropic synthetic ensemble.
MOMENTS = {3: (0.12, 0.30), 4: (0.10, 0.24), 5: (0.07, 0.19), 6: (0.05, 0.15)}


def shifted_tables(n_seeds=6, seed=0):
    """Synthetic tables (sigma = 1/Z, beta = 2Z - 4 laws of test_stats) whose s of every Z
    population is replaced by a bounded sample with exactly the mean and standard deviation
    of :data:`MOMENTS` (pooled over packings; each packing's own moments vary)."""
    g, c = synthetic_tables(n_seeds=n_seeds, seed=seed)
    rng = np.random.default_rng(seed + 1)
    for z, (m, v) in MOMENTS.items():
        rows = (g.z == z) & ~g.rattler
        x = rng.uniform(-1, 1, int(rows.sum()))
        g.loc[rows, "s"] = m + v * (x - x.mean()) / x.std()
    return g, c


def theory(ratio, mean_s=0.10, sd=0.24, mode="separable", achieved=None):
    """A stand-in TransportResult whose P_s is uniform on [mean_s - 0.2, mean_s + 0.2] (bin
    aligned, so its mean is exactly ``mean_s``) and whose sd of s is ``sd``."""
    r = fake_result("dem", ratio, mode=mode)
    e = np.linspace(-1, 1, 41)
    c = 0.5 * (e[1:] + e[:-1])
    p = np.where(np.abs(c - mean_s) < 0.2, 1.0, 0.0)
    r.P_s, r.s_edges = p / np.sum(p * np.diff(e)), e
    r.sigma = {**r.sigma, "sd": sd}
    r.ratio_achieved = ratio if achieved is None else achieved
    r.loading_source = {"ratio_source": "tables", "ratio_dem": ratio}
    return r


def _fits(g, c):
    return DemFits.from_json(dem_summary(g, c, n_bootstrap=40, histograms=False))


def _fp(g, c, theories, *, scene=None, stress=(), fits=None):
    fits = fits or _fits(g, c)
    moments = populations.dem_moments(g, n_bootstrap=100, seed=1)
    return sections.fit_parameters(
        fits,
        {"dem": theories},
        scene="unit",
        scene_parameters=scene or {},
        figure_loading="dem",
        anisotropy_inputs={"moments": moments, "stress": list(stress)},
    )


@pytest.fixture(scope="module")
def aniso_tables():
    return shifted_tables()


def test_known_moments_of_s_are_reported_with_their_numbers(aniso_tables, tmp_path):
    g, c = aniso_tables
    nr = g[~g.rattler]
    ratio = float((nr.t * (1 + nr.s)).sum() / (nr.t * (1 - nr.s)).sum())
    th = {"separable": theory(ratio), "full": theory(ratio, mean_s=0.30, mode="full")}
    fp = _fp(g, c, th, scene={"stress_ratio": 1.5})
    assert fp["anisotropic"] is True and fp["schema_version"] == sections.SCHEMA_VERSION
    a = fp["anisotropy"]
    rows = {(r["key"], r["population"]): r for r in a["moments"]}
    for z, (m, v) in MOMENTS.items():
        if z == 6:
            continue
        mean, sd = rows[("mean_s", f"Z = {z}")]["dem"], rows[("sd_s", f"Z = {z}")]["dem"]
        assert mean["value"] == pytest.approx(m, abs=1e-12)
        assert sd["value"] == pytest.approx(v, abs=1e-12)
        assert mean["ci95"][0] < m < mean["ci95"][1] and sd["ci95"][0] < v < sd["ci95"][1]
        assert mean["n"] == int(((g.z == z) & ~g.rattler).sum())
    w = nr.groupby("z").size()
    all_mean = sum(MOMENTS[z][0] * w[z] for z in MOMENTS) / w.sum()
    assert rows[("mean_s", "all")]["dem"]["value"] == pytest.approx(all_mean, abs=1e-12)
    # the theory: its mean of s from P_s, judged against the DEM's Z = 4 interval
    z4 = rows[("mean_s", "Z = 4")]
    assert z4["theory"]["separable"] == pytest.approx(0.10, abs=1e-12)
    assert z4["verdicts"] == {"separable": "agrees", "full": "disagrees"}
    assert rows[("sd_s", "Z = 4")]["verdicts"]["separable"] == "agrees"
    assert rows[("mean_s", "Z = 3")]["theory"] == {}  # DEM only
    assert rows[("beta_mle", "Z = 4")]["dem"]["value"] == fp["dem"]["beta"]["4"]["value"]
    # the ratio: the DEM's <w_x>/<w_y> from the tables, the theory's achieved one equal to it
    assert a["ratio"]["dem"]["value"] == pytest.approx(ratio, rel=1e-12)
    assert a["ratio"]["theory"]["separable"]["passes"] is True
    assert a["theory"]["separable"]["recorded"] == {"ratio_source": "tables", "ratio_dem": ratio}
    # the isotropic claims are shown but not judged, and do not count
    iso = [r for r in fp["claims"] if r["claim_id"] in claims.ISOTROPIC_CLAIMS]
    assert iso and all(r["verdict"] == "not applicable" and not r["counts"] for r in iso)
    assert not set(fp["claim_verdicts"]) & set(claims.ISOTROPIC_CLAIMS)
    assert {"beta_by_z", "populations", "pf_zero", "tail"} <= set(fp["claim_verdicts"])
    assert "Not applicable to an anisotropic loading" in fp["summary"]
    md = sections.render_markdown(fp)
    assert "## Away from isotropy" in md and a["summary"] in md
    assert "| mean of s | Z = 4 | 0.1 [" in md
    assert json.loads(json.dumps(fp, allow_nan=False)) == fp
    sections.write_json(fp, tmp_path / "fit_parameters.json")
    assert as_json(read_fit_parameters(tmp_path / "fit_parameters.json").raw["anisotropy"]) == a


def test_an_isotropic_ensemble_keeps_the_paper_claims():
    g, c = synthetic_tables(n_seeds=6)
    fits = _fits(g, c)
    th = {
        "separable": fake_result("isotropic", 1.0, mode="separable"),
        "full": fake_result("isotropic", 1.0),
    }
    fp = sections.fit_parameters(
        fits, {"isotropic": th}, scene="unit", scene_parameters={"stress_ratio": 1.0}
    )
    assert fp["anisotropic"] is False and fp["anisotropy"] is None
    # the claims read the model's sections (here read back from the JSON) as they are
    today = claims.claims(
        DemSection.from_mapping(fp["dem"]),
        {m: TheoryEntry.from_mapping(e) for m, e in fp["theory"]["isotropic"].items()},
        paper_mode="separable",
    )
    assert fp["claims"] == [to_json(r) for r in today]
    assert not any(r["verdict"] == "not applicable" for r in fp["claims"])
    assert set(fp["claim_verdicts"]) >= set(claims.ISOTROPIC_CLAIMS)
    md = sections.render_markdown(fp)
    assert "Away from isotropy" not in md and "not applicable" not in md.lower()
    # the same ensemble is anisotropic as soon as the packings' stress ratio is not 1
    assert anisotropic_loading([1.0], 1.0, [1.5])
    assert not anisotropic_loading([1.0, 1.0], None, [None, 1.0])


@pytest.mark.parametrize(
    "achieved, passes", [(1.0099, True), (1.0101, False), (0.9901, True), (0.9899, False)]
)
def test_ratio_check_at_the_one_percent_boundary(achieved, passes):
    out = sections.ratio_check(1.0, achieved)
    assert out["passes"] is passes
    assert out["relative_difference"] == pytest.approx(achieved - 1.0, abs=1e-15)
    assert sections.ratio_check(None, achieved) == {"relative_difference": None, "passes": None}


def test_ratio_check_through_the_report(aniso_tables):
    g, c = aniso_tables
    fits = _fits(g, c)
    dem = populations.dem_moments(g)["ratio"]["value"]
    for factor, passes in ((1.009, True), (1.011, False)):
        th = {"separable": theory(dem, achieved=dem * factor)}
        a = _fp(g, c, th, fits=fits)["anisotropy"]
        assert a["ratio"]["theory"]["separable"]["passes"] is passes
        assert ("passes" if passes else "FAILS") in a["summary"]


def test_dem_moments_resample_packings_or_grains():
    g, _ = shifted_tables(n_seeds=2)
    m = populations.dem_moments(g, n_bootstrap=200, seed=0)
    e = m["mean_s"]["4"]
    assert e["ci95"][0] < e["value"] < e["ci95"][1]
    # grains resampled: the interval is about 2 x 1.96 sd / sqrt(n)
    assert e["ci95"][1] - e["ci95"][0] == pytest.approx(2 * 1.96 * 0.24 / np.sqrt(e["n"]), rel=0.25)
    assert populations.dem_moments(g, n_bootstrap=200, seed=0) == m  # same seed
    assert m["mean_s"]["4"]["value"] == pytest.approx(0.10, abs=1e-12)


def test_packing_stress_reads_the_packing_attributes(tmp_path):
    from edwards.formats import h5io
    from edwards.formats.packing import PackingFormatError

    with h5io.create_file(tmp_path / "a.h5") as h5:
        h5.attrs.update(
            seed=1, stress_xx=1.5e-4, stress_yy=1.0e-4, stress_xy=1e-9, stress_ratio_target=1.5
        )
    with h5io.create_file(tmp_path / "b.h5") as h5:
        h5.attrs.update(
            seed=2, stress_xx=3.0e-4, stress_yy=2.0e-4, stress_xy=0.0, stress_ratio_target=1.5
        )
    with h5io.create_file(tmp_path / "c.h5") as h5:  # no stress recorded
        h5.attrs["seed"] = 3
    a, b, c = sections.packing_stress([tmp_path / f"{k}.h5" for k in "abc"])
    assert a["ratio"] == pytest.approx(1.5) and a["sigma_xy"] == 1e-9
    assert b["ratio"] == pytest.approx(1.5) and b["stress_ratio"] == 1.5
    assert c == {
        "seed": 3,
        "sigma_xx": None,
        "sigma_yy": None,
        "sigma_xy": None,
        "ratio": None,
        "stress_ratio": None,
    }
    st = sections._stress([a, b], None)
    assert st["target"] == 1.5 and st["recorded"] and st["max_relative_deviation"] < 1e-12
    assert not sections._stress([a, c], 1.5)["recorded"]
    with h5py.File(tmp_path / "e.h5", "w") as h5:  # without the whole-file digest
        h5.attrs.update(seed=5, stress_xx=1.5e-4, stress_yy=1.0e-4)
    with pytest.raises(PackingFormatError, match=r"e\.h5: has no whole-file digest"):
        sections.packing_stress([tmp_path / "e.h5"])
    with h5io.create_file(tmp_path / "d.h5") as h5:
        h5.attrs.update(seed=4, stress_xx=1.5e-4, stress_yy=1.0e-4)
    assert sections.packing_stress([tmp_path / "d.h5"])[0]["ratio"] == pytest.approx(1.5)
    data = bytearray((tmp_path / "d.h5").read_bytes())
    data[-1] ^= 1
    (tmp_path / "d.h5").write_bytes(bytes(data))
    with pytest.raises(PackingFormatError, match=r"d\.h5: its bytes do not match"):
        sections.packing_stress([tmp_path / "d.h5"])


# ----------------------------------------------------------------------------- verdicts
def _moment_row(a, key, pop="Z = 4"):
    return next(r for r in a["moments"] if r["key"] == key and r["population"] == pop)


def test_moment_verdicts_use_the_dem_interval_and_half_the_gap_to_the_neighbouring_z(aniso_tables):
    """The theory at the DEM's own value agrees; at the neighbouring Z population's value it
    disagrees; the scale is the measured gap between Z = 4 and its nearest neighbour
    (MOMENTS: mean of s 0.12, 0.10, 0.07 at Z = 3, 4, 5 -> gap 0.02; sd 0.30, 0.24, 0.19 ->
    gap 0.05), and the thresholds are printed beside the verdicts."""
    g, c = aniso_tables
    nr = g[~g.rattler]
    ratio = float((nr.t * (1 + nr.s)).sum() / (nr.t * (1 - nr.s)).sum())
    fits = _fits(g, c)
    th = {
        "separable": theory(ratio, mean_s=0.10, sd=0.24),
        "full": theory(ratio, mean_s=0.07, sd=0.19, mode="full"),
    }  # Z = 5's values
    fp = _fp(g, c, th, fits=fits)
    a = fp["anisotropy"]
    m, s = _moment_row(a, "mean_s"), _moment_row(a, "sd_s")
    assert m["thresholds"]["scale"] == pytest.approx(0.02, abs=1e-12)
    assert m["thresholds"]["half_scale"] == pytest.approx(0.01, abs=1e-12)
    assert s["thresholds"]["scale"] == pytest.approx(0.05, abs=1e-12)
    assert m["thresholds"]["ci95"] == m["dem"]["ci95"]
    assert "Z = 4 and Z = 3" in m["scale_source"] and "Z = 4 and Z = 5" in s["scale_source"]
    assert m["verdicts"] == {"separable": "agrees", "full": "disagrees"}
    assert s["verdicts"] == {"separable": "agrees", "full": "disagrees"}
    assert "theory's value inside the 95% interval" in m["verdict_texts"]["separable"]
    assert "beyond half the scale 0.01" in m["verdict_texts"]["full"]
    # "all" is judged against the same scale (the theory's Z = 4)
    assert _moment_row(a, "mean_s", "all")["thresholds"]["scale"] == m["thresholds"]["scale"]
    assert _moment_row(a, "mean_s", "Z = 3")["thresholds"] == {}  # DEM only
    # between the interval and half the gap: close (0.10 + 0.008, outside the interval)
    lo, hi = m["dem"]["ci95"]
    assert hi < 0.108
    near = theory(ratio)
    near.s_edges = near.s_edges + 0.008  # its mean of s: 0.108 exactly
    close = _fp(g, c, {"separable": near}, fits=fits)["anisotropy"]
    assert _moment_row(close, "mean_s")["theory"]["separable"] == pytest.approx(0.108)
    assert _moment_row(close, "mean_s")["verdicts"]["separable"] == "close"
    # the primary estimator: beta's lsq_log rows are shown and never counted
    assert not _moment_row(a, "beta_lsq_log")["primary"] and _moment_row(a, "beta_mle")["primary"]
    counted = sum(1 for r in a["moments"] if r["primary"] and "separable" in r["verdicts"])
    assert counted == 6 and a["shapes"] == []  # mean, sd, beta mle on "all" and Z = 4
    assert "of 6 like-for-like comparisons" in a["summary"]
    md = sections.render_markdown(fp)
    assert "close: ±0.01 (half the gap between the DEM's mean of s at Z = 4 and Z = 3)" in md
    assert "close: ±0.025 (half the gap between the DEM's standard deviation of s" in md
    assert "beta (lsq_log) (shown, not counted)" in md
    assert "threshold ±1%" in md and sections.RATIO_SOURCE in md
    assert a["ratio"]["thresholds"] == {"relative_difference": sections.RATIO_TOLERANCE}


def _density(x, edges):
    return np.histogram(x, edges)[0] / (x.size * np.diff(edges))


def test_shape_verdicts_use_the_noise_floor_and_half_the_distance_to_the_neighbouring_z(
    aniso_tables,
):
    """A theory density equal to the DEM's agrees (L1 0); one equal to the Z = 3
    population's P_t (beta = 2) disagrees: its L1 from the DEM is above half the L1 between
    the DEM's Z = 4 and nearest neighbouring population, which shape_scales measures on the
    theory's bins (checked against a direct histogram)."""
    from edwards.stats.distances import dem_shape_samples, shape_distances

    g, c = aniso_tables
    nr = g[~g.rattler]
    ratio = float((nr.t * (1 + nr.s)).sum() / (nr.t * (1 - nr.s)).sum())
    samples = {k: v for k, v in dem_shape_samples(g, c).items() if k == "P_t"}
    e = np.linspace(0, 4, 41)
    t3 = nr.t[nr.z == 3].to_numpy()
    refs = {
        "same": {"P_t": (_density(samples["P_t"][0], e), e)},
        "z3": {"P_t": (_density(t3 / t3.mean(), e), e)},
    }
    shapes = {m: shape_distances(samples, r, n_bootstrap=40) for m, r in refs.items()}
    scales = {m: V.shape_scales(g, c, r) for m, r in refs.items()}
    assert scales["same"] == scales["z3"]  # the DEM's, on the same bins
    # the scale: L1 between the DEM's Z = 4 and Z = 3 or 5 populations of t/<t>_Z on e
    tz = {z: nr.t[nr.z == z].to_numpy() for z in (3, 4, 5)}
    d = {
        z: np.sum(
            np.abs(_density(tz[4] / tz[4].mean(), e) - _density(tz[z] / tz[z].mean(), e))
            * np.diff(e)
        )
        for z in (3, 5)
    }
    k = min(d, key=d.get)
    assert scales["same"]["P_t"]["scale"] == pytest.approx(d[k], rel=1e-12)
    assert scales["same"]["P_t"]["neighbour"] == str(k)
    th = {m: theory(ratio, mode=m) for m in refs}
    moments = populations.dem_moments(g, n_bootstrap=50, seed=1)
    fp = sections.fit_parameters(
        _fits(g, c),
        {"dem": th},
        scene="unit",
        scene_parameters={},
        figure_loading="dem",
        shapes=shapes,
        anisotropy_inputs={"moments": moments, "stress": []},
        verdicts={"shape_scale": scales["same"]},
    )
    rows = {r["mode"]: r for r in fp["anisotropy"]["shapes"]}
    same, z3 = rows["same"], rows["z3"]
    assert same["l1"] == pytest.approx(0.0, abs=1e-12) and same["verdict"] == "agrees"
    assert z3["thresholds"]["half_scale"] == pytest.approx(d[k] / 2, rel=1e-12)
    assert z3["l1"] > z3["thresholds"]["half_scale"] and z3["verdict"] == "disagrees"
    assert z3["thresholds"]["noise_floor"] == z3["noise_floor"]
    assert f"Z = 4 and Z = {k} populations" in z3["threshold_source"]
    assert f"{z3['thresholds']['half_scale']:.3g}" in z3["verdict_text"]
    md = sections.render_markdown(fp)
    assert (
        f"| P_t | z3 | {z3['l1']:.4g} [" in md
        and f"| {z3['noise_floor']:.3g} | {z3['thresholds']['half_scale']:.3g} | "
        f"Z = 4 vs Z = {k} | disagrees |"
        in md
    )
