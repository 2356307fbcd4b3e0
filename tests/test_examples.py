"""examples/read_results.py on the smoke scene: it runs, and what it prints is what the files
hold (read here independently of edwards.open_results)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow


def test_the_example_reads_the_smoke_results(smoke_workflow):
    from helpers import build_smoke

    wf = smoke_workflow
    build_smoke(wf)
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "read_results.py"), "results/smoke"],
        cwd=wf,
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ),
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    fits = json.loads((wf / "results/smoke/tables/dem_fits.json").read_text())
    assert f"scene smoke: 2 packings, {fits['n_interior_grains']} interior grains" in out
    for z in ("3", "4", "5"):
        line = re.search(
            rf"^  Z = {z} \(n = +(\d+)\)  ([\d.]+) \[[\d., ]+\]   ([\d.]+) +"
            rf"([\d.]+) \[",
            out,
            re.M,
        )
        assert int(line.group(1)) == fits["sigma"][z]["n"]
        assert float(line.group(2)) == pytest.approx(fits["sigma"][z]["value"], abs=5e-5)
        assert float(line.group(3)) == pytest.approx(1 / int(z), abs=5e-5)
        assert float(line.group(4)) == pytest.approx(fits["beta"][z]["value"], abs=5e-4)
    with h5py.File(wf / "results/smoke/theory/isotropic_separable.h5") as h5:
        edges = h5["grids/t_edges"][()]
        beta = h5["fits"].attrs["beta_lsq_log"]
        pt = h5["densities/P_t"][()]
    assert f"beta (lsq_log) = {beta:.3f}" in out
    centres = 0.5 * (edges[1:] + edges[:-1])  # the mean of t/<t> from density and bins
    mean_t = float(np.sum(centres * pt * np.diff(edges)))
    assert f"from P_t and its bins: {mean_t:.4f}" in out
    assert mean_t == pytest.approx(1.0, abs=0.02)
    fp = json.loads((wf / "results/smoke/report/fit_parameters.json").read_text())
    n_counting = sum(1 for c in fp["claims"] if c["counts"])
    counts = re.search(r"count for the summary\): (.*)$", out, re.M).group(1)
    assert sum(int(n) for n in re.findall(r"(\d+)", counts)) == n_counting
