"""edwards.stats.scaling: the finite-pressure reference of <Z> from a fit <Z> - 4 = A p^a with
bootstrap replicates; the report's <Z> row judged against it (edwards.report.claims) when the
pressure study has run from the scene, and against 4 (saying so) when it has not."""

import json

import numpy as np
import pytest

from edwards.report import claims, sections
from edwards.stats import scaling
from edwards.studies import pressure

from helpers import dem_section as _dem


def _law(amp=6.5, a=0.55, n=400, spread=0.02, seed=1):
    rng = np.random.default_rng(seed)
    reps = np.column_stack(
        [amp * (1 + spread * rng.standard_normal(n)), a + spread * rng.standard_normal(n)]
    )
    return {"A": amp, "a": a, "a_ci": [a - 0.04, a + 0.04], "replicates": reps.tolist()}


def test_the_reference_is_four_plus_the_power_law_with_the_replicates_interval():
    law = _law()
    ref = scaling.reference(law, 1e-4)
    assert ref["value"] == pytest.approx(4 + 6.5 * 1e-4**0.55, rel=1e-14)
    z = 4 + np.array(law["replicates"])[:, 0] * 1e-4 ** np.array(law["replicates"])[:, 1]
    assert ref["ci"] == pytest.approx(list(np.percentile(z, [2.5, 97.5])), rel=1e-14)
    assert ref["ci"][0] < ref["value"] < ref["ci"][1]
    # p -> 0: the reference tends to the isostatic 4
    assert scaling.reference(law, 1e-12)["value"] == pytest.approx(4.0, abs=1e-5)


@pytest.mark.parametrize("broken", [{"replicates": []}, {"A": float("nan")}, {"a": None}])
def test_no_reference_without_a_finite_fit_and_replicates(broken):
    assert scaling.reference({**_law(), **broken}, 1e-4) is None
    assert scaling.reference(_law(), 0.0) is None


def test_the_study_fit_keeps_replicates_that_recover_the_law():
    rng = np.random.default_rng(3)
    p = [1e-5, 1e-4, 1e-3, 1e-2]
    mz = [list(4 + 0.45 * q**0.5 + 0.002 * rng.standard_normal(6)) for q in p]
    fit = pressure.fit_power_law(p, mz, n_bootstrap=300, seed=0)
    assert len(fit["replicates"]) == fit["n_bootstrap"] > 250
    ref = scaling.reference(fit, 1e-3)
    assert ref["ci"][0] <= 4 + 0.45 * 1e-3**0.5 <= ref["ci"][1]


def _row(rows):
    return next(r for r in rows if r.claim_id == "mean_beta" and "non-rattlers" in r.quantity)


def test_the_report_row_says_when_there_is_no_finite_pressure_reference():
    dem = _dem(sd={"all": 0.27}, form={"all": 0.30})
    row = _row(claims.claims(dem, {}))
    assert row.paper == 4.0 and "pressure study has not run" in row.quantity
    assert row.verdict.code == "disagrees"  # 4 outside [4.03, 4.05]


def test_the_report_row_judges_the_dem_against_the_reference():
    dem = _dem(sd={"all": 0.27}, form={"all": 0.30})  # <Z> 4.04 [4.03, 4.05]
    ref = {
        "value": 4.039,
        "ci": [4.035, 4.043],
        "a": 0.55,
        "a_ci": [0.53, 0.59],
        "pressure": 1e-4,
        "pressures": "1e-05, 0.0001",
    }
    row = _row(claims.claims(dem, {}, z_reference=ref))
    assert row.paper == 4.039 and row.verdict.code == "agrees"
    assert "a = 0.550 [0.530, 0.590]" in row.quantity and "p = 0.0001" in row.quantity
    far = _row(claims.claims(dem, {}, z_reference={**ref, "value": 4.2, "ci": [4.18, 4.22]}))
    assert far.verdict.code == "disagrees"
    # within half the reference's own interval width: close (the threshold is printed)
    near = _row(claims.claims(dem, {}, z_reference={**ref, "value": 4.06, "ci": [4.02, 4.10]}))
    assert near.verdict.code == "close" and near.verdict.thresholds["half_scale"] == pytest.approx(
        0.04
    )


def test_the_study_is_read_only_for_its_base_scene(tmp_path):
    path = tmp_path / "pressure.json"
    assert sections.read_pressure_study(path, "paper") is None
    path.write_text(
        json.dumps(
            {
                "base": "paper",
                "power_law": _law(),
                "pressures": [{"pressure": 1e-4}, {"pressure": 1e-3}],
            }
        )
    )
    assert sections.read_pressure_study(path, "smoke") is None
    study = sections.read_pressure_study(path, "paper")
    ref = sections.z_reference(study, {"pressure": 1e-4})
    assert ref["pressures"] == "0.0001, 0.001" and ref["value"] > 4
    assert sections.z_reference(None, {"pressure": 1e-4}) is None
    # the pressures the fit used, not a variant's (a study's rows at a repeated pressure)
    study["pressures"].append({"pressure": 1e-3, "variant": "quench"})
    study["power_law"] = {**study["power_law"], "pressures": [1e-4, 1e-3]}
    assert sections.z_reference(study, {"pressure": 1e-4})["pressures"] == "0.0001, 0.001"
