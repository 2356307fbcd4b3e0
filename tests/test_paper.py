"""The paper's numbers (edwards.base.paper) and that the modules comparing with the paper take
them from there."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from edwards.figures import plots
from edwards.base import paper
from edwards.report import sections
from edwards.stats import ensemble
from edwards.studies import tradeoff
from edwards.studies.sensitivity import summary
from helpers import SCHEMA, load_config


def test_the_papers_values():
    assert paper.SIGMA == 1 / 4 and paper.BETA == 5.0
    assert paper.Z_POPULATIONS == (3, 4, 5) and paper.Z_THEORY == 4
    assert [paper.sigma_z(z) for z in paper.Z_POPULATIONS] == [1 / 3, 1 / 4, 1 / 5]
    assert [paper.beta_z(z) for z in paper.Z_POPULATIONS] == [2.0, 4.0, 6.0]
    # sigma = 1/Z at the theory's Z = 4 is the centred form's sigma = 1/4
    assert paper.sigma_z(paper.Z_THEORY) == paper.SIGMA
    assert (paper.sigma("all"), paper.sigma("3"), paper.sigma(5)) == (0.25, 1 / 3, 0.2)
    assert (paper.beta("all"), paper.beta("3"), paper.beta(5)) == (5.0, 2.0, 6.0)
    assert paper.N_GRAINS == 17000 and paper.DIAMETERS == (1.0, 1.5)
    assert paper.BOUNDARY_DIAMETERS == 4.0


def test_mean_beta_equals_mean_z_iff_mean_z_is_four():
    """The paper: averaging beta = 2Z - 4 over the grains, <beta> = <Z> iff <Z> = 4."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        w = rng.dirichlet(np.ones(3))
        z = np.array(paper.Z_POPULATIONS, float)
        mean_z = float(w @ z)
        mean_beta = float(w @ [paper.beta_z(k) for k in paper.Z_POPULATIONS])
        assert mean_beta == pytest.approx(2 * mean_z - 4)
        assert (abs(mean_beta - mean_z) < 1e-12) == (abs(mean_z - 4) < 1e-12)
    w = np.array([0.25, 0.5, 0.25])  # <Z> = 4 exactly
    assert w @ [paper.beta_z(k) for k in paper.Z_POPULATIONS] == pytest.approx(4.0)


def test_the_shipped_paper_scene_and_the_schema_defaults_are_the_papers_experiment():
    sc = load_config()["scenes"]["paper"]
    assert sc["n_grains"] == paper.N_GRAINS
    assert (sc["diameter_min"], sc["diameter_max"]) == paper.DIAMETERS
    assert sc["boundary_width"] == paper.BOUNDARY_DIAMETERS
    with open(SCHEMA) as fh:
        props = yaml.safe_load(fh)["$defs"]["scene"]["properties"]
    assert (props["diameter_min"]["default"], props["diameter_max"]["default"]) == paper.DIAMETERS
    assert props["boundary_width"]["default"] == paper.BOUNDARY_DIAMETERS


def test_comparisons_take_the_papers_numbers_from_one_module():
    assert (
        ensemble._paper("sigma", "all") == paper.SIGMA
        and ensemble._paper("beta", "all") == paper.BETA
    )
    assert ensemble._paper("sigma", "3") == 1 / 3 and ensemble._paper("beta", "5") == 6.0
    assert plots.Z_VALUES == paper.Z_POPULATIONS
    assert sections.POPULATIONS == ("all", "3", "4", "5")
    assert sections.THEORY_POPULATIONS == ("all", "4")
    assert tradeoff.Z_KEYS == ("3", "4", "5", "all")
    assert (summary.PAPER_SIGMA, summary.PAPER_BETA) == (paper.SIGMA, paper.BETA)
