"""The identity gap of a synthetic mixture at converged force bins: a Monte Carlo quantity
that shrinks with the samples (docs/theory-numerics.md, "The identity gap at 1e-4").

At 320 force bins the bins' own bias in the gap (J != -1 from the binned table) is below the
Monte Carlo error of these sizes; what is left is the error of the fabrics and load samples.
Measured on Z = 4, 5, 6 mixtures (seeds 1-4): root mean square gap 6.3e-4 at 2,000 fabrics x
32 loads, 2.2e-4 at 8,000 x 128 (16 x the states; Monte Carlo alone would give 1/4), largest
|gap| 3.5e-4. A gap of 1e-4 needs of the order of 100 x the larger size, beyond a unit test.
"""

from __future__ import annotations

import numpy as np
import pytest

from edwards import transport as tr
from edwards.transport import mixture

SEPARATION = {4: 50.0, 5: 40.0, 6: 30.0}
FRACTIONS = {4: 0.43, 5: 0.26, 6: 0.05}


def _gap(seed: int, n_fabrics: int, n_loads: int, n_f: int = 320):
    rng = np.random.default_rng(seed)
    fabrics = {z: tr.synthetic_fabric(n_fabrics, SEPARATION[z], rng, z=z) for z in SEPARATION}
    r = mixture.solve_mixture(
        fabrics,
        FRACTIONS,
        closure="full",
        n_loads=n_loads,
        seed=seed,
        tolerance_l1=1e-7,
        tolerance_params=1e-6,
        n_bootstrap=0,
        grids={"n_f": n_f, "pool_angles": True},
    )
    c = r.convergence
    assert r.converged
    # the gap is the score defect minus the per-fabric scaling residual, exactly
    assert c["identity_gap"] == pytest.approx(
        r.mean_z / 2 * (c["J"] + 1) - c["scaling_residual"], abs=1e-10
    )
    return c["identity_gap"]


@pytest.mark.slow
def test_the_identity_gap_shrinks_with_the_samples_at_converged_bins():
    small = np.array([_gap(s, 2000, 32) for s in (1, 2, 3, 4)])
    large = np.array([_gap(s, 8000, 128) for s in (1, 2, 3, 4)])
    rms_small, rms_large = np.sqrt(np.mean(small**2)), np.sqrt(np.mean(large**2))
    assert rms_large < 0.5 * rms_small
    assert np.max(np.abs(large)) < 5e-4
