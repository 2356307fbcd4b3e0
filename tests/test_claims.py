"""edwards.report.claims: each claim once, the summary; edwards.stats.distances' shape distances.
The rules of the paper's claims (and of the section away from isotropy): test_verdicts,
test_report_aniso."""

import numpy as np
import pytest

from edwards.report import claims
from edwards.report import model as M
from edwards.stats import distances, fits
from edwards.report import verdicts as V

from helpers import dem_section as _dem


def test_mean_beta_is_the_fraction_weighted_average_with_propagated_interval():
    # DemSection.beta: {population: {"estimators": {estimator: {value, ci95}}, ...}}
    beta = {
        "all": {"estimators": {"mle": {"value": 9.0}}},
        "3": {"estimators": {"mle": {"value": 2.0, "ci95": [1.9, 2.1]}}},
        "4": {"estimators": {"mle": {"value": 4.0, "ci95": [3.8, 4.2]}}},
        "7": {"estimators": {"mle": {"value": None}}},
    }
    m, ci = claims.mean_beta(beta, {"3": 0.25, "4": 0.75, "7": 0.01})
    assert m == pytest.approx(0.25 * 2 + 0.75 * 4)
    se = np.hypot(0.25 * 0.2 / 3.92, 0.75 * 0.4 / 3.92)
    assert ci == pytest.approx([m - 1.96 * se, m + 1.96 * se])


def _theory(mode):
    """A theory entry of the report model (sigma and beta by estimator, no intervals)."""
    return M.TheoryEntry(
        ratio_target=1.0,
        ratio_achieved=1.0,
        mode=mode,
        fabric_source="test",
        n_fabrics=100,
        n_fabrics_dropped=0,
        n_loads=8,
        lambda_x=0.0,
        lambda_y=0.0,
        mean_ess=None,
        converged=True,
        iterations=1,
        sigma={"mle": 0.29, "lsq": 0.295, "sd": 0.25},
        beta={"mle": 3.1, "lsq_log": 3.3, "tail": 3.7},
        beta_paper_estimator="lsq_log",
        pf_features={"p0": 0.5, "tail_slope": -1.5},
        refinement=None,
        convergence=None,
        angle_test=None,
    )


def test_each_claim_counted_once_and_sigma_readings_judged_separately():
    dem = _dem(
        sd={"all": 0.27, "3": 0.333, "4": 0.252, "5": 0.201},
        form={"all": 0.30, "3": 0.437, "4": 0.282, "5": 0.214},
    )
    rows = claims.claims(dem, {"separable": _theory("separable"), "full": _theory("full")})
    cv = claims.claim_verdicts(rows)
    assert set(cv) == set(claims.CLAIMS) - {"forms"}  # no shapes given
    # without samples the fit claims are not judged; the sd reading is a number
    assert cv["sigma_by_z"] == {"sd": "agrees", "form": "not judged"}
    assert cv["beta_theory"] == {"-": "not judged"}
    assert cv["populations"] == {"-": "agrees"}
    # the theory's sd 0.25 against 1/4 with no interval: "close" only by the measured scale
    # (half the gap between the DEM's sd at Z = 4 and Z = 5, (0.252 - 0.201) / 2)
    sd = next(r for r in rows if r.claim_id == "sigma_theory" and r.reading == "sd" and r.counts)
    assert sd.verdict.thresholds["half_scale"] == pytest.approx(0.0255)
    assert sd.verdict.code == "close"
    # full-mode rows exist, are named, but do not count
    full = [r for r in rows if r.source == "theory (full)"]
    assert full and not any(r.counts for r in full)
    assert all("full" in r.quantity for r in full)
    text = claims.summary(rows)
    assert len(text) < 2000 and "standard deviation" in text
    # beyond the paper: the DEM beta of all grains against 5 is not a claim row
    assert not any(r.claim_id == "beta_theory" and r.source == "DEM" for r in rows)
    b = claims.beyond_rows(dem, {"separable": _theory("separable")})
    assert b[0]["verdicts"]["paper 5"] == "disagrees"
    assert [(r["quantity"], r["estimator"]) for r in b[1:]] == [
        ("sigma (Z = 4)", "form"),
        ("sigma (Z = 4)", "lsq"),
        ("sigma (Z = 4)", "sd"),
        ("beta (Z = 4)", "mle"),
        ("beta (Z = 4)", "moments"),
        ("beta (Z = 4)", "lsq"),
    ]
    # the theory's value beside the DEM's: sigma's reading "form" is its mle
    assert b[1]["theory"] == {"separable": 0.29} and b[4]["theory"] == {"separable": 3.1}
    assert b[6]["theory"] == {"separable": None} and b[6]["verdicts"] == {"separable": "not judged"}


def test_shape_distance_zero_for_the_reference_itself_and_floor_from_splits():
    rng = np.random.default_rng(1)
    edges = np.linspace(0, 6, 49)
    v = rng.exponential(1.0, 40_000)
    g = np.repeat(np.arange(8), 5_000)
    ref = np.histogram(v, edges)[0] / (v.size * np.diff(edges))
    d = distances.shape_distances({"P_f": (v, g)}, {"P_f": (ref, edges)}, n_bootstrap=50)["P_f"]
    assert d["l1"] == pytest.approx(0.0, abs=1e-12)
    assert d["resampled"] == "packings" and d["noise_floor_splits"] == 35
    # the full-sample noise of independent draws: floor of order sqrt(bins / n)
    assert 0.005 < d["noise_floor"] < d["noise_upper"] < 0.1
    assert d["ci95"][0] >= 0 and d["ci95"][1] < 0.1
    # a different distribution: far away, far above the floor
    ref2 = np.histogram(rng.exponential(2.0, 40_000), edges)[0] / (40_000 * np.diff(edges))
    d2 = distances.shape_distances({"P_f": (v, g)}, {"P_f": (ref2, edges)}, n_bootstrap=50)
    assert d2["P_f"]["l1"] > 0.3 > d2["P_f"]["noise_floor"]
    far, same = (
        V.shape_verdict(x["l1"], x["ci95"], x["noise_floor"], 0.2, "test") for x in (d2["P_f"], d)
    )
    assert far.code == "disagrees" and same.code == "agrees"


@pytest.mark.parametrize(
    "edges", [np.linspace(0, 4, 33), np.geomspace(0.05, 6, 20)], ids=["uniform", "non-uniform"]
)
def test_bootstrap_over_packings_from_counts_equals_the_weighted_raw_histogram(edges):
    # the bootstrap's replicates are combined from per-packing bin counts; the reference is
    # the histogram of every value weighted by its packing's multiplicity (the raw path)
    rng = np.random.default_rng(3)
    sizes = [900, 1500, 1200, 700, 1100, 1300]
    g = np.repeat(np.arange(10, 16), sizes)  # seeds 10..15, unequal packings
    v = rng.exponential(1.0, g.size)  # some values beyond the last edge
    v[:5] = edges[-1]  # the closed right edge of numpy
    seeds, code = np.unique(g, return_inverse=True)
    counts, n = distances._packing_counts(v, code, seeds.size, edges)
    assert n.tolist() == sizes and counts.sum() < g.size
    for _ in range(20):
        mult = np.bincount(rng.integers(0, seeds.size, seeds.size), minlength=seeds.size)
        fast = distances._density_from_counts(mult @ counts, int(mult @ n), edges)
        raw = distances._density_on(v, mult[code].astype(np.float64), edges)
        assert np.array_equal(fast, raw)


def test_density_features_exact_on_an_exponential():
    edges = np.linspace(0, 8, 65)
    c = 0.5 * (edges[1:] + edges[:-1])
    f = fits.density_features(2.0 * np.exp(-2.0 * c), edges)
    # the maximum-likelihood tail on bin centres: mean excess h/2 + h/(e^(2h) - 1), h = 1/8
    # (the grid's end at 8 truncates a mass e^-13 of the tail: a few parts in 1e5)
    h = 0.125
    assert f["tail_slope"]["value"] == pytest.approx(-1 / (h / 2 + h / np.expm1(2 * h)), rel=1e-4)
    assert f["p0"]["value"] == pytest.approx(2.0, rel=0.01)
