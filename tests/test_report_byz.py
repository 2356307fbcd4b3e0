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
    for key, th, dem, paper in (("beta", theory_beta, dem_beta, lambda z: 2 * z - 4),
                                ("sd_s", theory_sd, dem_sd, lambda z: 1 / z)):
        for z, a, b in zip((3, 4, 5), th, dem):
            rows.append({"quantity": key, "label": key, "z": z, "paper": paper(z),
                         "dem": {"value": b, "ci95": None},
                         "theory": {"full_by_z": {"value": a, "spread": 0.01}}})
    return {"primary_mode": "full_by_z", "rows": rows, "modes": {"full_by_z": {}}}


def test_a_theory_on_the_dem_values_reproduces_the_pattern():
    sec = _section((2.0, 4.0, 6.0), (2.05, 3.9, 6.1))
    b = byz.pattern(sec, "beta", "full_by_z")
    assert b["n_within"] == b["n_judged"] == 3
    assert b["slope_theory"] == pytest.approx(2.0) and b["slope_paper"] == pytest.approx(2.0)
    txt = byz.answer(sec)
    assert "it reproduces the DEM's beta by Z" in txt
    assert "half-distances Z=3: 0.93, Z=4: 0.93, Z=5: 1.10" in txt


def test_a_theory_at_the_neighbouring_population_does_not():
    """Theory beta one population off (the flat measure's Z - 2 against the DEM's 2Z - 4)."""
    sec = _section((1.0, 2.0, 3.0), (2.0, 4.0, 6.0))
    b = byz.pattern(sec, "beta", "full_by_z")
    assert b["n_within"] == 0 and b["slope_theory"] == pytest.approx(1.0)
    txt = byz.answer(sec)
    assert "does not reproduce the DEM's beta by Z" in txt
    assert "rises by 1.00 per contact in the theory against 2.00 in the DEM" in txt
    # the sd(s) verdict is separate and unaffected
    assert "the standard deviation of s it reproduces" in txt


def test_the_scale_is_half_the_nearest_neighbour_distance():
    # Z = 4 sits 1.0 from Z = 3 and 3.0 from Z = 5: its scale is 0.5; a miss of 0.6 fails
    sec = _section((2.0, 3.6, 6.0), (2.0, 3.0, 6.0))
    close = {c["z"]: c for c in byz.pattern(sec, "beta", "full_by_z")["close"]}
    assert close[4]["half_distance"] == pytest.approx(0.5) and not close[4]["within"]
    assert close[5]["half_distance"] == pytest.approx(1.5) and close[5]["within"]


def test_section_on_a_small_mixture_and_dem_table():
    rng = np.random.default_rng(0)
    fab = {z: transport.synthetic_fabric(300, 360.0 / z / 2, rng, z=z) for z in (3, 4, 5)}
    mx = {m: mixture.solve_mixture(fab, {3: 0.3, 4: 0.5, 5: 0.2}, closure=c, n_loads=8,
                                   seed=0, n_bootstrap=10, mode=m, loading="isotropic",
                                   excluded={6: 3})
          for m, c in (("full_by_z", "full"), ("separable_by_z", "separable"))}
    n = 400
    grains = pd.DataFrame({"seed": np.repeat([1, 2], n // 2), "grain": np.arange(n),
                           "z": rng.choice([3, 4, 5], n), "rattler": np.zeros(n, bool),
                           "s": rng.uniform(-0.5, 0.5, n), "t": rng.gamma(3.0, 1.0, n)})
    contacts = pd.DataFrame({"seed": np.repeat(grains["seed"], 3),
                             "grain": np.repeat(grains["grain"], 3),
                             "force": rng.exponential(size=3 * n), "unique": True})
    from conftest import dem_fits_of

    dem_fits = dem_fits_of({("sigma_sd", 4): (0.25, (0.24, 0.26)),
                            ("beta", 4, "lsq_log"): (4.0, None)})
    sec = byz.section(grains, contacts, dem_fits, mx)
    assert sec["excluded"] == {"6": 3} and sorted(sec["populations"]) == ["3", "4", "5"]
    row = next(r for r in sec["rows"] if r["quantity"] == "beta" and r["z"] == 4)
    assert row["dem"]["value"] == 4.0 and row["paper"] == 4.0
    assert row["theory"]["full_by_z"]["value"] == pytest.approx(
        mx["full_by_z"].populations[4].beta["lsq_log"])
    for r in sec["shapes"]:
        assert r["noise_floor"] > 0 and set(r["theory"]) == set(mx)
        for v in r["theory"].values():
            assert v["verdict"] in ("agrees", "close", "disagrees")
            assert v["thresholds"]["noise_floor"] == r["noise_floor"]
    md = "\n".join(byz.render(sec))
    assert "## The theory by coordination number" in md and "Not solved" in md
    assert sec["answer"] in md and "Shapes, full_by_z: P_s " in sec["answer"]
    assert byz.render({}) == []
