"""edwards.stats.headline: the declared headline estimators and the robustness rule that picks
one, on estimates with known spreads, orders and refinement changes."""

import pytest

from edwards.stats import headline as H

ZS = ("3", "4", "5")


def _est(values, rel):
    return {z: (v, [v * (1 - rel), v * (1 + rel)]) for z, v in zip(ZS, values)}


def test_inversions_count_pairs_out_of_the_majority_order():
    assert H.inversions([2.0, 4.0, 6.6, 6.1]) == 1
    assert H.inversions([6.0, 4.0, 2.0]) == 0 and H.inversions([1.0, None, 2.0]) == 0
    assert H.relative_spread(4.0, [3.8, 4.4]) == pytest.approx(0.075)


def test_the_rule_prefers_monotone_stable_estimators_then_the_smallest_spread():
    est = {
        "a": _est((2.1, 4.0, 5.9), 0.05),  # monotone, 5% spread
        "b": _est((2.0, 6.6, 6.1), 0.02),  # the narrowest, but not monotone in Z
        "c": _est((2.0, 4.1, 6.0), 0.03),  # monotone, 3%, unstable under refinement
        "d": _est((2.2, 4.3, 6.5), 0.08),
    }  # monotone, stable, wider
    rob = H.robustness(est, ZS, {"a": 0.004, "c": 0.02, "b": None})
    assert rob["b"]["inversions"] == 1 and rob["a"]["spread"] == pytest.approx(0.05)
    assert H.most_robust(rob, tolerance=0.01) == "a"  # d is narrower than nothing measured
    assert H.most_robust(rob, tolerance=0.05) == "c"  # c's 2% change now passes
    # without any recorded refinement, the smallest spread among the monotone ones
    assert H.most_robust(H.robustness(est, ZS)) == "c"
    # monotonicity over every fitted Z, the spread over the significant ones only
    est["a"]["6"] = (5.0, [0.0, 10.0])
    rob = H.robustness(est, (*ZS, "6"), spread_zs=ZS)
    assert rob["a"]["inversions"] == 1 and rob["a"]["spread"] == pytest.approx(0.05)
    assert H.HEADLINE == {"sigma": "mle", "beta": "mle"} and H.headline("beta") == "mle"
    with pytest.raises(ValueError, match="'gamma'"):
        H.headline("gamma")
