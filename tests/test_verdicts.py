"""edwards.report.verdicts: fit claims tested as fits against scales from the data (one test per
rule),
on synthetic populations with known answers, and the report's text of every verdict."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import special, stats as sps

from edwards.report import claims, verdicts as V
from edwards.report.model import ClaimRow
from edwards.stats import fits, populations
from helpers import sample_s, sample_t, synthetic_tables

N_PACK = 10


def _groups(n):
    return np.repeat(np.arange(N_PACK), n // N_PACK)


# ----------------------------------------------------------------------------- distances
def test_ks_distance_of_exact_quantiles_and_the_floor_of_a_sample():
    n = 1000
    x = sps.gamma(4, scale=0.25).ppf((np.arange(n) + 0.5) / n)
    ks = V.ks_distance(x, lambda v: special.gammainc(4, 4 * v))
    assert ks == pytest.approx(0.5 / n, rel=1e-6)  # the midpoints of the steps
    fl = V.noise_floor(
        V.Sample(sample_t(4, 8000, np.random.default_rng(0)), _groups(8000)),
        fits.T_BINS,
        V.FAMILIES["P_t"].normalise,
    )
    assert fl.by == "packings" and fl.n_splits == 64 and fl.correction == pytest.approx(0.5)
    assert "splits of the packings" in fl.source() and "full-sample" in fl.source()


def _rule(v):
    """The verdict the fit rule gives from the numbers a verdict reports."""
    d, th = v.distances, v.thresholds
    zero, fits_ = d["excess_ci95"][0] <= 0, d["best"] <= th["noise_upper"]
    if zero and fits_ and d["excess_ci95"][1] <= th["half_scale"]:
        return "agrees"
    if d["separation_ci95"][1] <= th["half_scale"]:
        return "close"
    return "not judged" if zero and fits_ else "disagrees"


def _lognormal_t(n, rng):
    """t off the family: a lognormal with eq. (5)'s mean 1 and variance 1/4 (beta = 4)."""
    s = np.sqrt(np.log(1.25))
    return sps.lognorm(s, scale=np.exp(-s * s / 2)).rvs(size=n, random_state=rng)


@pytest.mark.parametrize(
    "family, truth, paper, nb, want",
    [
        ("P_t", 4.0, 4.0, (2.0, 6.0), "agrees"),  # drawn from the paper's form: it fits
        ("P_s", 0.25, 0.25, (1 / 3, 1 / 5), "agrees"),
        ("P_t", 6.0, 4.0, (2.0, 6.0), "disagrees"),  # drawn from the neighbour's form: it does not
        ("P_s", 0.20, 0.25, (1 / 3, 1 / 5), "disagrees"),
        ("P_t", 4.4, 4.0, (2.0, 6.0), "close"),  # off by a small, well-resolved amount
        ("P_s", 0.26, 0.25, (1 / 3, 1 / 5), "close"),
        ("P_t", "lognormal", 4.0, (2.0, 6.0), "close"),  # a family that misfits: never "agrees"
    ],
)
def test_fit_rule_on_synthetic_populations(family, truth, paper, nb, want):
    rng = np.random.default_rng(11)
    n = 40000
    x = (
        _lognormal_t(n, rng)
        if truth == "lognormal"
        else sample_t(truth, n, rng)
        if family == "P_t"
        else sample_s(truth, n, rng)
    )
    v = V.fit_verdict(V.Sample(x, _groups(n)), family, paper, neighbour_params=nb, n_bootstrap=100)
    assert v.code == want, v.text
    d, th = v.distances, v.thresholds
    assert d["excess"] == pytest.approx(d["paper"] - d["best"])
    if truth != "lognormal":
        assert v.parameters["best"] == pytest.approx(truth, rel=0.03)
        assert d["best"] <= th["noise_upper"]  # on the family: within noise
    else:
        assert d["best"] > 2 * th["noise_upper"] and "misses the data" in v.text
    assert _rule(v) == want  # the rule, from the numbers it reports
    assert "noise floor" in v.threshold_source and "neighbouring parameters" in v.threshold_source
    assert "splits of the packings" in v.threshold_source
    # the KS distance is shown and orders the forms the same way
    assert (d["ks_paper"] >= d["ks_best"]) == (d["paper"] >= d["best"])


def test_fit_rule_with_measured_neighbours_and_too_few_samples():
    rng = np.random.default_rng(5)
    n = 20000
    pop = {b: V.Sample(sample_t(b, n, rng), _groups(n)) for b in (2.0, 4.0, 6.0)}
    # the Z = 4 claim on grains that follow the Z = 5 form: scale from the measured Z = 3 and Z = 5
    v = V.fit_verdict(
        pop[6.0], "P_t", 4.0, neighbours={"Z = 3": pop[2.0], "Z = 5": pop[4.0]}, n_bootstrap=60
    )
    assert v.code == "disagrees" and "neighbouring population" in v.threshold_source
    assert V.fit_verdict(V.Sample(np.ones(5)), "P_t", 4.0).code == "not judged"


def test_density_fit_rule_for_a_theory_density():
    e = np.linspace(0, 5, 51)
    dens = fits.pt_bin_average(e, 5.0)
    v = V.density_fit_verdict(
        dens, e, "P_t", 5.0, 5.0, floor=0.01, floor_source="DEM", neighbour_params=(3.0, 7.0)
    )
    assert v.code == "agrees" and v.distances["excess"] == pytest.approx(0.0, abs=1e-12)
    v = V.density_fit_verdict(
        fits.pt_bin_average(e, 3.0),
        e,
        "P_t",
        5.0,
        3.0,
        floor=0.01,
        floor_source="DEM",
        neighbour_params=(3.0, 7.0),
    )
    assert v.code == "disagrees"
    assert (
        V.density_fit_verdict(dens, e, "P_t", 5.0, 5.0, floor=None, floor_source="").code
        == "not judged"
    )


def test_like_things_judged_alike_the_dem_and_the_theory_under_one_rule():
    """sigma = 1/4 read as the form's parameter: a DEM population whose best sigma is 0.299 and
    a theory density whose best sigma is 0.297 get the same verdict; the theory's exact
    distances borrow the resolution (interval offsets) of the DEM population."""
    rng = np.random.default_rng(3)
    n = 40000
    dem = V.Sample(sample_s(0.299, n, rng), _groups(n))
    v_dem = V.fit_verdict(dem, "P_s", 0.25, neighbour_params=(1 / 3, 1 / 5), n_bootstrap=100)
    res = V.resolution_of(V.fit_distances(dem, "P_s", 0.25, n_bootstrap=100))
    fl = V.noise_floor(dem, fits.S_BINS)
    e = np.linspace(-1, 1, 201)
    v_th = V.density_fit_verdict(
        fits.ps_bin_average(e, 0.297),
        e,
        "P_s",
        0.25,
        0.297,
        floor=fl,
        floor_source="DEM",
        resolution=res,
        resolution_source="the DEM",
        neighbour_params=(1 / 3, 1 / 5),
    )
    # 0.3: beyond midway to 1/3
    assert v_dem.code == v_th.code == "disagrees", (v_dem.text, v_th.text)
    assert v_th.distances["separation"] == pytest.approx(v_dem.distances["separation"], rel=0.1)
    assert "offsets of the DEM" in v_th.text


# ----------------------------------------------------------------------------- other rules
@pytest.mark.parametrize(
    "l1, ci, want",
    [
        (0.03, [0.02, 0.05], "agrees"),
        (0.08, [0.07, 0.09], "close"),
        (0.15, [0.14, 0.16], "disagrees"),
        (None, None, "not judged"),
    ],
)
def test_shape_rule(l1, ci, want):
    v = V.shape_verdict(l1, ci, floor=0.03, upper=0.04, scale=0.22, scale_source="Z = 4 vs 5")
    assert v.code == want
    if l1 is not None:
        assert v.thresholds == {
            "noise_floor": 0.03,
            "noise_upper": 0.04,
            "half_scale": 0.11,
            "scale": 0.22,
        }


@pytest.mark.parametrize(
    "value, ci, scale, want",
    [
        (0.26, [0.24, 0.27], 0.05, "agrees"),
        (0.27, [0.265, 0.275], 0.05, "close"),  # outside the interval, within 0.025
        (0.30, [0.29, 0.31], 0.05, "disagrees"),
        (0.27, [0.265, 0.275], None, "disagrees"),  # no scale: no "close"
        (None, None, 0.05, "not judged"),
    ],
)
def test_value_rule_no_estimator_widens_it(value, ci, scale, want):
    assert V.value_verdict(0.25, value, ci, scale=scale, scale_source="gap").code == want


def test_sign_rule():
    assert V.sign_verdict(0.4, [0.3, 0.5], +1).code == "agrees"
    assert V.sign_verdict(0.1, [-0.1, 0.3], +1).code == "disagrees"
    assert V.sign_verdict(-1.8, [-1.9, -1.7], -1).code == "agrees"
    assert V.sign_verdict(-1.8, None, -1).code == "agrees"


def test_tail_form_sees_a_curved_tail_and_passes_an_exponential():
    # one packing: the bootstrap resamples contacts, whose interval matches the Poisson
    # (Fisher) standard error of the curvature, 0.0097 at this size
    rng = np.random.default_rng(2)
    n = 100000
    g = None
    expo = V.tail_form(V.Sample(rng.exponential(1.0, n), g), n_bootstrap=200)
    v = V.tail_form_verdict(expo)
    assert v.code == "agrees", v.text
    assert expo["slope_start"] == pytest.approx(-1, abs=0.1)
    half_normal = np.abs(rng.normal(0.0, 1.0, n))
    curved = V.tail_form(V.Sample(half_normal / half_normal.mean(), _groups(n)), n_bootstrap=100)
    v = V.tail_form_verdict(curved)
    assert v.code == "disagrees" and "curves" in v.text
    # ln P = -x^2/2 in units of the mean sqrt(2/pi): curvature -(2/pi)/2, slopes steepen
    assert curved["curvature"] == pytest.approx(-1 / np.pi, rel=0.1)
    assert curved["slope_end"] < curved["slope_start"] < 0


def test_tail_curvature_is_exact_on_an_exact_log_quadratic():
    e = np.linspace(1.5, 5.0, 15)
    c = 0.5 * (e[1:] + e[:-1])
    mu = 1e6 * np.exp(-1.2 * c - 0.3 * c**2) * np.diff(e)
    k, s0, s1 = V.tail_curvature(mu, e)
    assert k == pytest.approx(-0.3, rel=1e-8)
    assert s0 == pytest.approx(-1.2 - 0.6 * c[0], rel=1e-8)
    assert s1 == pytest.approx(-1.2 - 0.6 * c[-1], rel=1e-8)


def test_like_for_like_features_on_the_theory_bins():
    rng = np.random.default_rng(4)
    n = 60000
    f = rng.exponential(1.0, n)
    e = np.linspace(0, 10, 81)
    exact = np.diff(-np.exp(-e)) / np.diff(e)  # the exponential averaged over bins
    out = V.feature_comparison(V.Sample(f, _groups(n)), exact, e, n_bootstrap=100)
    assert {k: out[k]["verdict"]["verdict"] for k in out} == {
        "p0": "agrees",
        "tail_slope": "agrees",
        "tail_curvature": "agrees",
    }
    out = V.feature_comparison(
        V.Sample(f, _groups(n)), exact * np.where(e[1:] <= 0.5, 1.25, 1), e, n_bootstrap=100
    )
    v = out["p0"]["verdict"]
    assert v["verdict"] == "disagrees" and "+2" in v["verdict_text"]  # +25%-ish stated
    assert v["thresholds"]["ci95"] == out["p0"]["dem_ci95"]


# ----------------------------------------------------------------------------- the report
def _tables(beta_of_z4=None, curved=False):
    g, c = synthetic_tables(n_per_seed=(800, 1200, 600, 8), n_seeds=6)
    rng = np.random.default_rng(9)
    if beta_of_z4 is not None:
        m = (g["z"] == 4).to_numpy()
        g.loc[m, "t"] = sample_t(beta_of_z4, int(m.sum()), rng)
    if curved:
        c["force"] = np.abs(rng.normal(0.0, 1.0, len(c)))
    return g, c


def test_report_verdicts_from_the_paper_form_and_the_neighbours_form():
    g, c = _tables()
    e = np.linspace(0.0, 4.0, 33)  # the theory's bins of t/<t>
    out = V.report_verdicts(g, c, n_bootstrap=60, references={"P_t": (np.ones(32) / 4, e)})
    assert out["significant"] == ["3", "4", "5"]
    # drawn from the paper's laws: nothing disagrees; a 95% rule lets a few by-Z claims fall
    # to "close" (here sigma at Z = 3, whose best form lies 1.4 floors from 4800 samples)
    by_z = [
        v["verdict"]
        for k, v in [*out["beta_form"].items(), *out["sigma_form"].items()]
        if k != "all"
    ]
    assert set(by_z) <= {"agrees", "close"} and by_z.count("agrees") >= 4
    # all grains: a mixture of the Z forms, not one member of the family
    assert "misses the data" in out["sigma_form"]["all"]["verdict_text"]
    assert out["dem_tail"]["verdict"]["verdict"] == "agrees"  # exponential forces
    # the shape scale: L1 between the Z = 4 and its nearest neighbour's t/<t>_Z on those bins
    t = {z: g.t[(g.z == z) & ~g.rattler].to_numpy() for z in (3, 4, 5)}
    dens = {z: np.histogram(v / v.mean(), e)[0] / (v.size * np.diff(e)) for z, v in t.items()}
    d = {z: np.sum(np.abs(dens[4] - dens[z]) * np.diff(e)) for z in (3, 5)}
    k = min(d, key=d.get)
    sc = out["shape_scale"]["P_t"]
    assert sc["scale"] == pytest.approx(d[k], rel=1e-12) and sc["scale"] > 0.1
    assert sc["neighbour"] == str(k) and "on the theory's bins" in sc["source"]
    assert set(out["shape_scale"]) == {"P_t"}
    assert V.report_verdicts(g, c, n_bootstrap=20)["shape_scale"] == {}  # no theory: none
    # Z = 4 grains drawn from the Z = 5 form: the Z = 4 fit claim fails; the others stand
    g, c = _tables(beta_of_z4=6.0, curved=True)
    out = V.report_verdicts(g, c, n_bootstrap=60)
    assert out["beta_form"]["4"]["verdict"] == "disagrees"
    assert out["beta_form"]["3"]["verdict"] == "agrees"
    assert out["dem_tail"]["verdict"]["verdict"] == "disagrees"


def test_claim_rows_carry_the_verdicts_their_thresholds_and_text():
    from edwards.report import sections as report
    from edwards.formats.fits_json import DemFits
    from edwards.stats.ensemble import dem_summary

    g, c = _tables(beta_of_z4=6.0)
    fit = DemFits.from_json(dem_summary(g, c, n_bootstrap=30, histograms=False))
    ver = V.report_verdicts(g, c, n_bootstrap=30)
    fp = report.fit_parameters(fit, {}, scene="unit", scene_parameters={}, verdicts=ver)
    rows = {
        (r["claim_id"], r["population"], r["reading"]): r
        for r in fp["claims"]
        if r["source"] == "DEM"
    }
    b4 = rows["beta_by_z", "Z = 4", None]
    assert b4["verdict"] == "disagrees" and b4["verdict_text"].startswith(
        "disagrees (E's interval excludes 0"
    )
    assert set(b4["thresholds"]) == {"noise_floor", "noise_upper", "half_scale", "scale"}
    assert "splits of the packings" in b4["threshold_source"]
    assert "Z = 4 and Z =" not in b4["threshold_source"]
    b3 = rows["beta_by_z", "Z = 3", None]
    assert b3["verdict"] == "agrees" and "fits as well as the best form" in b3["verdict_text"]
    sd = rows["sigma_by_z", "Z = 4", "sd"]
    assert sd["thresholds"]["half_scale"] is not None and "gap" in sd["threshold_source"]
    tail = [r for r in fp["claims"] if r["claim_id"] == "tail" and "form" in r["quantity"]][0]
    assert tail["verdict"] == "agrees" and "exponential over" in tail["verdict_text"]
    md = report.render_markdown(fp)
    for r in (b4, b3, sd, tail):  # the report shows every verdict with its threshold
        assert r["verdict_text"].split(" (", 1)[1].rstrip(")")[:60] in md
    assert "half scale" in md and "noise floor" in md
    # summary: the paper's reading first, both readings stated; the fit claim fails
    s = fp["summary"]
    assert "beta = 2Z - 4 per population" in s.split("do not reproduce")[1]
    i = s.index("sigma = 1/Z per population")
    assert s.index("the paper's reading", i) < s.index("standard deviation of s", i)


def test_the_summary_never_picks_the_better_reading():
    row = dict(
        claim="x",
        sentence="",
        source="DEM",
        population="all",
        quantity="q",
        headline=None,
        paper=0.25,
        value=0.3,
        ci95=None,
        estimates={},
        range=None,
        n=None,
        distances={},
        thresholds={},
        threshold_source="",
        counts=True,
    )
    rows = [
        dict(
            row,
            claim_id="sigma_by_z",
            reading="form",
            verdict="disagrees",
            verdict_text="disagrees (x)",
        ),
        dict(row, claim_id="sigma_by_z", reading="sd", verdict="agrees", verdict_text="agrees (x)"),
    ]
    s = claims.summary([ClaimRow.from_json(r) for r in rows])
    assert "0 reproduce" in s and "1 does not reproduce" in s
    assert s.index("paper's reading): disagrees") < s.index("standard deviation of s: agrees")


def test_claim_table_tool_prints_each_row_with_its_threshold_before_and_after(tmp_path, capsys):
    import importlib.util
    import json

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location("claim_table", ROOT / "tools/claim_table.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    row = dict(
        claim_id="tail",
        claim="an exponential tail",
        source="DEM",
        population=None,
        reading=None,
        paper=0.0,
        ci95=[-1.9, -1.7],
        counts=True,
    )
    old = {
        "schema_version": 3,
        "summary": "old.",
        "claims": [
            dict(
                row,
                quantity="tail slope",
                value=-1.8,
                verdict="agrees",
                verdict_text="agrees (95% interval below 0)",
            )
        ],
    }
    new = {
        "schema_version": 4,
        "summary": "new.",
        "claims": [
            dict(
                row,
                quantity="tail slope",
                value=-1.8,
                verdict="agrees",
                verdict_text="agrees (x)",
                thresholds={"ci95": [-1.9, -1.7]},
                threshold_source="95% bootstrap interval",
            ),
            dict(
                row,
                quantity="form of the tail",
                value=-0.3,
                verdict="disagrees",
                verdict_text="disagrees (x)",
                thresholds={"ci95": [-0.4, -0.2]},
                threshold_source="95% bootstrap interval of the curvature",
            ),
        ],
    }
    for name, fp in (("a", old), ("b", new)):
        (tmp_path / name / "report").mkdir(parents=True)
        (tmp_path / name / "report" / "fit_parameters.json").write_text(json.dumps(fp))
    tool.main([str(tmp_path / "a"), str(tmp_path / "b")])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split("\t")[-5:-1] == [
        "value [after]",
        "ci95 [after]",
        "verdict [after]",
        "threshold [after]",
    ]
    slope, form = lines[1].split("\t"), lines[2].split("\t")
    assert slope[8:10] == ["agrees", "95% interval below 0"]  # schema 3: the rule in the text
    assert slope[13] == "ci95 [-1.9, -1.7] (95% bootstrap interval)"
    assert form[6:10] == ["–"] * 4 and form[12] == "disagrees"  # new row: after only
    assert "before (schema 3): old." in lines[-3] and "after (schema 4): new." in lines[-1]
    assert lines[0].endswith("\tchange") and slope[-1] == "" and form[-1] == "new"
    # only the changed rows, and the closing note's Markdown table with the reason
    new["claims"][0].update(verdict="close", verdict_text="close (E's interval excludes 0)")
    (tmp_path / "b" / "report" / "fit_parameters.json").write_text(json.dumps(new))
    tool.main(["--changed", str(tmp_path / "a"), str(tmp_path / "b")])
    changed = [ln for ln in capsys.readouterr().out.splitlines()[1:] if "\t" in ln]
    assert [ln.split("\t")[-1] for ln in changed] == ["agrees -> close", "new"]
    tool.main(["--markdown", str(tmp_path / "a"), str(tmp_path / "b")])
    md = capsys.readouterr().out.splitlines()
    assert md[2].startswith("| an exponential tail | DEM | – | – | agrees | close | -1.8 -> -1.8")
    assert md[2].endswith("close (E's interval excludes 0) |") and len(md) == 4


def test_theory_vs_population_per_z():
    g, c = _tables()
    pops = populations.dem_samples(g, c)["P_t"]
    e = np.linspace(0, 5, 51)
    # the exact form of each population's law against that population, and the Z = 5 law
    # against the Z = 4 population (the neighbour)
    v4 = V.theory_vs_population(fits.pt_bin_average(e, 4.0), e, "P_t", pops, "4")
    v5 = V.theory_vs_population(fits.pt_bin_average(e, 6.0), e, "P_t", pops, "4")
    assert v4.code == "agrees", v4.text
    assert v5.code == "disagrees" and "Z = 4 and Z = 5" in v5.threshold_source
    assert v5.distances["l1"] > v5.thresholds["half_scale"] > v4.distances["l1"]


def test_a_value_without_an_interval_is_never_outside_the_no_interval():
    v = V.value_verdict(0.25, 0.27, None, scale=0.01, scale_source="gap")
    assert v.code == "disagrees" and "no interval" in v.text and "outside the no" not in v.text
    assert "outside the 95% interval [0.26, 0.28]" in V.value_verdict(0.25, 0.27, [0.26, 0.28]).text


def test_a_theory_on_the_paper_forms_agrees_at_the_resolution_of_the_dem():
    """The theory's fit claims in report_verdicts: exact distances, intervals borrowed from the
    DEM's Z = 4 population, the floor of that population; a theory on the paper's forms
    (sigma = 1/4, beta = 5) agrees, one at sigma = 0.3 does not."""
    from types import SimpleNamespace

    g, c = _tables()
    es, et, ef = np.linspace(-1, 1, 81), np.linspace(0, 5, 51), np.linspace(0, 6, 49)

    def theory(sigma):
        return SimpleNamespace(
            P_s=fits.ps_bin_average(es, sigma),
            s_edges=es,
            sigma={"mle": sigma},
            P_t=fits.pt_bin_average(et, 5.0),
            t_edges=et,
            beta={"mle": 5.0},
            P_f=np.exp(-0.5 * (ef[1:] + ef[:-1])),
            f_edges=ef,
        )

    out = V.report_verdicts(g, c, {"on": theory(0.25), "off": theory(0.3)}, n_bootstrap=40)
    on, off = out["theory"]["on"], out["theory"]["off"]
    assert on["sigma_form"]["verdict"] == on["beta_form"]["verdict"] == "agrees"
    assert off["sigma_form"]["verdict"] == "disagrees"
    lo, hi = on["sigma_form"]["distances"]["excess_ci95"]
    assert (
        lo < 0 < hi and "offsets of the DEM's Z = 4 population" in on["sigma_form"]["verdict_text"]
    )
    assert on["sigma_form"]["thresholds"]["noise_floor"] == pytest.approx(
        out["noise_floor"]["P_s"]["4"]
    )
