"""The report's section "The theory by coordination number" (edwards.report.byz): the verdict
rule on synthetic populations with known answers, its text, and the section's assembly."""

import numpy as np
import pandas as pd
import pytest

from edwards.report import byz
from edwards import transport
from edwards.transport import mixture


def _section(theory_beta, dem_beta, theory_sd=(0.33, 0.25, 0.2), dem_sd=(0.33, 0.25, 0.2)):
    rows = []
    for key, th, dem, paper in (
        ("beta", theory_beta, dem_beta, lambda z: 2 * z - 4),
        ("sd_s", theory_sd, dem_sd, lambda z: 1 / z),
    ):
        for z, a, b in zip((3, 4, 5), th, dem):
            rows.append(
                {
                    "quantity": key,
                    "label": key,
                    "z": z,
                    "paper": paper(z),
                    "dem": {"value": b, "ci95": [b - 0.1 * b, b + 0.1 * b]},
                    "theory": {"full_by_z": {"value": a, "spread": 0.01}},
                }
            )
    return {"primary_mode": "full_by_z", "rows": rows, "modes": {"full_by_z": {}}}


def test_a_theory_on_the_dem_values_reproduces_the_pattern():
    sec = _section((2.0, 4.0, 6.0), (2.05, 3.9, 6.1))
    b = byz.pattern(sec, "beta", "full_by_z")
    assert b["n_within"] == b["n_judged"] == 3
    assert b["slope_theory"] == pytest.approx(2.0) and b["slope_paper"] == pytest.approx(2.0)
    txt = byz.answer(sec)
    assert "it reproduces the DEM's beta by Z" in txt
    assert "3 of 3 populations within the combined 95% half widths" in txt
    assert "Z=5: agrees (-0.100 against ±0.610)" in txt  # hypot(0.61, 1.96 x 0.01)


def test_a_theory_at_the_neighbouring_population_does_not():
    """Theory beta one population off (the flat measure's Z - 2 against the DEM's 2Z - 4)."""
    sec = _section((1.0, 2.0, 3.0), (2.0, 4.0, 6.0))
    b = byz.pattern(sec, "beta", "full_by_z")
    assert b["n_within"] == 0 and b["slope_theory"] == pytest.approx(1.0)
    txt = byz.answer(sec)
    assert "does not reproduce the DEM's beta by Z" in txt
    assert (
        "rises by 1.00 per contact in the theory (not judged with the DEM's interval) "
        "against 2.00 in the DEM (no interval)" in txt
    )
    # the sd(s) verdict is separate and unaffected; Z = 3 is fixed by the fabric, not counted
    assert "The standard deviation of s it reproduces" in txt
    assert "2 of 2 within the intervals" in txt and "fixed by the fabric, not evidence" in txt


def test_the_scale_is_half_the_nearest_neighbour_distance():
    # Z = 4 sits 1.0 from Z = 3 and 3.0 from Z = 5: its scale is 0.5; a miss of 0.6 fails
    sec = _section((2.0, 3.6, 6.0), (2.0, 3.0, 6.0))
    close = {c["z"]: c for c in byz.pattern(sec, "beta", "full_by_z")["close"]}
    assert close[4]["half_distance"] == pytest.approx(0.5) and close[4]["verdict"] == "disagrees"
    assert close[5]["half_distance"] == pytest.approx(1.5) and close[5]["verdict"] == "agrees"
    # outside the interval (0.3 from 3.0, whose 95% half width is 0.3: +-0.30 with the
    # theory's spread) but within half the neighbour distance: close
    sec = _section((2.0, 3.35, 6.0), (2.0, 3.0, 6.0))
    c4 = {c["z"]: c for c in byz.pattern(sec, "beta", "full_by_z")["close"]}[4]
    assert c4["verdict"] == "close" and c4["in_half_widths"] > 1


def test_section_on_a_small_mixture_and_dem_table():
    rng = np.random.default_rng(0)
    fab = {z: transport.synthetic_fabric(300, 360.0 / z / 2, rng, z=z) for z in (3, 4, 5)}
    mx = {
        m: mixture.solve_mixture(
            fab,
            {3: 0.3, 4: 0.5, 5: 0.2},
            closure=c,
            n_loads=8,
            seed=0,
            n_bootstrap=10,
            mode=m,
            loading="isotropic",
            excluded={6: 3},
        )
        for m, c in (("full_by_z", "full"), ("separable_by_z", "separable"))
    }
    n = 400
    grains = pd.DataFrame(
        {
            "seed": np.repeat([1, 2], n // 2),
            "grain": np.arange(n),
            "z": rng.choice([3, 4, 5], n),
            "rattler": np.zeros(n, bool),
            "s": rng.uniform(-0.5, 0.5, n),
            "t": rng.gamma(3.0, 1.0, n),
        }
    )
    contacts = pd.DataFrame(
        {
            "seed": np.repeat(grains["seed"], 3),
            "grain": np.repeat(grains["grain"], 3),
            "force": rng.exponential(size=3 * n),
            "unique": True,
        }
    )
    from conftest import dem_fits_of

    dem_fits = dem_fits_of({("sigma_sd", 4): (0.25, (0.24, 0.26)), ("beta", 4, "mle"): (4.0, None)})
    sec = byz.section(grains, contacts, dem_fits, mx)
    assert sec["excluded"] == {"6": 3} and sorted(sec["populations"]) == ["3", "4", "5"]
    row = next(r for r in sec["rows"] if r["quantity"] == "beta" and r["z"] == 4)
    assert row["dem"]["value"] == 4.0 and row["paper"] == 4.0
    assert row["theory"]["full_by_z"]["value"] == pytest.approx(
        mx["full_by_z"].populations[4].beta["mle"]
    )
    for r in sec["shapes"]:
        assert r["noise_floor"] > 0 and set(r["theory"]) == set(mx)
        for v in r["theory"].values():
            assert v["verdict"] in ("agrees", "close", "disagrees")
            assert v["thresholds"]["noise_floor"] == r["noise_floor"]
    md = "\n".join(byz.render(sec))
    assert "## The theory by coordination number" in md and "Not solved" in md
    assert sec["answer"] in md and "Shapes, full_by_z: P_s " in sec["answer"]
    assert byz.render({}) == []


def test_the_slope_of_beta_against_z_with_its_interval_over_packings():
    """Grains with beta = 2Z - 4 exactly, 8 packings: the slope is 2 within its interval; a
    small Z = 6 population counts as much as the others (unweighted), so a slope that a
    weighted fit would draw from the large populations alone is not what is reported."""
    from scipy import stats as sps

    rng = np.random.default_rng(4)
    rows = []
    for seed in range(1, 9):
        for z, n in ((3, 600), (4, 900), (5, 450), (6, 60)):
            b = 2.0 * z - 4.0
            rows.append(
                pd.DataFrame(
                    {
                        "seed": seed,
                        "z": z,
                        "rattler": False,
                        "t": sps.gamma(b, scale=1 / b).rvs(n, random_state=rng),
                    }
                )
            )
    g = pd.concat(rows, ignore_index=True)
    sl = byz.beta_slope(g, [3, 4, 5, 6], n_bootstrap=100)
    assert sl["by"] == "packings" and sl["ci95"][0] < 2.0 < sl["ci95"][1]
    assert sl["slope"] == pytest.approx(2.0, abs=0.15)
    assert sl["values"][6] == pytest.approx(8.0, rel=0.15)
    assert byz.slope_verdicts(sl, 1.0) == {"paper": "agrees", "theory": "disagrees"}
    # the slope over Z = 3..5 with Z = 6 drawn at beta = 4 (off the pattern): the unweighted
    # slope sees it
    g6 = g.copy()
    m = (g6.z == 6).to_numpy()
    g6.loc[m, "t"] = sps.gamma(4.0, scale=0.25).rvs(int(m.sum()), random_state=rng)
    assert byz.beta_slope(g6, [3, 4, 5, 6], n_bootstrap=20)["slope"] < 1.5


def test_s_at_z3_is_flagged_as_fixed_by_the_fabric():
    assert byz.fixed_by_fabric("sd_s", 3) and byz.fixed_by_fabric("P_s", 3)
    assert not byz.fixed_by_fabric("beta", 3) and not byz.fixed_by_fabric("sd_s", 4)
    sec = _section((2.0, 4.0, 6.0), (2.0, 4.0, 6.0), theory_sd=(0.33, 0.3, 0.25))
    sd = byz.pattern(sec, "sd_s", "full_by_z")
    assert sd["n_judged"] == 2 and sd["n_within"] == 0  # Z = 4, 5 are 20%, 25% high
    z3 = sd["close"][0]
    assert z3["fixed_by_fabric"] and not z3["counted"] and z3["verdict"] == "agrees"


def test_the_theory_slope_is_taken_over_the_populations_of_the_dem_slope():
    sec = _section((2.0, 4.0, 6.0), (2.0, 4.0, 6.0))
    sec["rows"].append(
        {
            "quantity": "beta",
            "label": "beta",
            "z": 6,
            "paper": 8.0,
            "dem": {"value": 8.0, "ci95": [7.0, 9.0]},
            "theory": {"full_by_z": {"value": 2.0, "spread": 0.01}},
        }
    )
    sec["beta_slope"] = {
        "slope": 2.0,
        "ci95": [1.9, 2.1],
        "values": {3: 2.0, 4: 4.0, 5: 6.0},
        "n_bootstrap": 10,
        "by": "packings",
    }
    txt = byz.answer(sec)
    assert "beta rises over Z = 3, 4, 5 by 2.00 per contact in the theory (agrees" in txt
    assert "against 2.00 [1.90, 2.10] in the DEM" in txt and "2 in the paper (agrees)" in txt
