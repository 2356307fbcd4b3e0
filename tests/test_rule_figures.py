"""The figure and report rules through Snakemake on the smoke scene (content checks).

The smoke scene is built once per session in the shared ``smoke_workflow`` copy
(:func:`build_smoke`, also used by the end-to-end test in ``test_workflow_dag.py``).
"""

from __future__ import annotations

import base64
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from conftest import json_numbers, run_snakemake
from edwards.report import claims
from edwards.figures import specs as figure_specs
from edwards.stats import ensemble
from edwards.figures.specs import FIGURES
from edwards.formats.packing import read_packing
from edwards.formats.tables import read_tables
from edwards.transport import read_theory
from helpers import build_smoke

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def smoke(smoke_workflow):
    build_smoke(smoke_workflow)
    return smoke_workflow


def _fig(wf, name):
    return wf / "results/smoke/figures" / name


def _check_files(wf, name):
    pdf, png, csv = (_fig(wf, f"{name}.{e}") for e in ("pdf", "png", "csv"))
    assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 5000
    im = Image.open(png)
    im.verify()
    im = Image.open(png)
    assert 600 <= im.size[0] <= 760  # one PRL column (3.4 in) at 200 dpi
    meta = json.loads(im.text["Description"])
    # the scene settings the figure read, and only those (edwards.figures.specs.scene_settings)
    keys = set(figure_specs.SPECS[name].scene_keys)
    assert meta["scene"] == "smoke" and "n_grains" not in meta["scene_parameters"]
    assert {k.split(".")[0] for k in keys} == set(meta["scene_parameters"])
    assert "git_commit" in meta and "seaborn" in meta["versions"]
    assert "/" not in im.text["Title"][:1]
    return pd.read_csv(csv), meta


def _curve(df, panel, curve):
    return df[(df.panel == panel) & (df.curve == curve)]


@pytest.fixture(scope="module")
def tables(smoke):
    return read_tables(smoke / "results/smoke/tables/ensemble.h5")


MODES = ("separable", "full")  # the smoke scene's theory.modes


@pytest.fixture(scope="module")
def theory(smoke):
    """{mode: TransportResult} of the isotropic loading."""
    return {m: read_theory(smoke / f"results/smoke/theory/isotropic_{m}.h5") for m in MODES}


def test_fig1_force_distribution(smoke, tables, theory):
    df, meta = _check_files(smoke, "fig1_force_distribution")
    assert meta["theory_loading"] == "isotropic" and meta["theory_modes"] == list(MODES)
    ref = ensemble.distributions(*tables, n_resample=200, seed=0)
    for panel in ("P_f", "P_x"):
        dem = _curve(df, panel, "DEM")
        np.testing.assert_allclose(dem.x, ref[panel]["centers"])
        np.testing.assert_allclose(dem.y, ref[panel]["density"], rtol=1e-8)
        np.testing.assert_allclose(dem.yerr, ref[panel]["stderr"], rtol=1e-8)
        assert (dem.yerr > 0).any()  # resampling bands exist
    for m in MODES:  # every mode, each its own curve
        np.testing.assert_allclose(_curve(df, "P_f", f"theory {m}").y, theory[m].P_f, rtol=1e-8)
        tx = _curve(df, "P_x", f"theory {m}")
        assert np.sum(tx.x * tx.y) / np.sum(tx.y) == pytest.approx(1.0)


def test_fig2_force_network(smoke):
    df, meta = _check_files(smoke, "fig2_force_network")
    p = read_packing(smoke / "results/smoke/packings/seed1.h5")
    assert meta["seed"] == 1
    g = df[df.kind == "grain"]
    c = df[df.kind == "contact"]
    idx = g.grain.astype(int).to_numpy()
    np.testing.assert_allclose(g[["x", "y"]], p.positions[idx], rtol=1e-9)
    np.testing.assert_allclose(g.r, p.radii[idx], rtol=1e-9)
    x0, x1, y0, y1 = meta["window"]
    assert (x0, y0) == pytest.approx((p.walls[0], p.walls[2]))  # the corner: walls in view
    g_int = g.interior.astype(bool)
    assert g_int.any() and (~g_int).any()  # the boundary layer is in the window
    ratio = c.linewidth / c.force
    np.testing.assert_allclose(ratio, ratio.iloc[0], rtol=1e-8)  # width proportional to force
    ref = {(int(i), int(j)): f for i, j, f in zip(p.contact_i, p.contact_j, p.contact_force)}
    want = [ref[(int(i), int(j))] for i, j in zip(c.i, c.j)]
    np.testing.assert_allclose(c.force, want, rtol=1e-8)


def test_fig3_shear_ratio(smoke, tables, theory):
    df, _ = _check_files(smoke, "fig3_shear_ratio")
    g = tables[0][~tables[0].rattler]
    _, dens, err = ensemble.density_histogram(
        g.s.to_numpy(), ensemble.PS_BINS, g.seed.to_numpy(), n_resample=200, seed=0
    )
    np.testing.assert_allclose(_curve(df, "P_s", "DEM").y, dens, rtol=1e-8)
    np.testing.assert_allclose(_curve(df, "P_s", "DEM").yerr, err, rtol=1e-8)
    for m in MODES:
        np.testing.assert_allclose(_curve(df, "P_s", f"theory {m}").y, theory[m].P_s, rtol=1e-8)


@pytest.mark.parametrize(
    "name,column", [("fig4_shear_ratio_by_Z", "s"), ("fig5_hydrostatic_load_by_Z", "t")]
)
def test_fig4_fig5_by_Z(smoke, tables, name, column):
    df, meta = _check_files(smoke, name)
    fits = json.loads((smoke / "results/smoke/tables/dem_fits.json").read_text())
    key = "free_sigma" if column == "s" else "free_beta"
    q = "sigma" if column == "s" else "beta"
    assert meta[key] == {z: fits[q][z]["value"] for z in ("3", "4", "5")}
    g = tables[0][~tables[0].rattler]
    last_top = -np.inf
    for z in (3, 4, 5):
        gz = g[g.z == z]
        v = gz[column].to_numpy()
        v = v / v.mean() if column == "t" else v
        bins = ensemble.PS_BINS if column == "s" else ensemble.PT_BINS
        _, dens, _ = ensemble.density_histogram(v, bins, gz.seed.to_numpy(), n_resample=200, seed=0)
        dem, fit = _curve(df, f"Z={z}", "DEM"), _curve(df, f"Z={z}", "fit")
        np.testing.assert_allclose(dem.y, dens, rtol=1e-8)
        model = (
            ensemble.ps_density(fit.x, 1.0 / z)
            if column == "s"
            else ensemble.pt_density(fit.x, 2.0 * z - 4.0)
        )
        np.testing.assert_allclose(fit.y, model, rtol=1e-8)
        if column == "s":  # the second reading of sigma: the form whose sd of s is 1/Z
            sd = _curve(df, f"Z={z}", "fit_sd")
            from edwards.figures.plots import sigma_with_sd

            np.testing.assert_allclose(sd.y, ensemble.ps_density(sd.x, sigma_with_sd(z)), rtol=1e-8)
        off = dem.offset.iloc[0]
        assert off >= last_top - 1e-9  # shifted vertically, no overlap
        last_top = max((dem.y + dem.offset).max(), (fit.y + fit.offset).max())


def test_report_rule(smoke):
    rep = smoke / "results/smoke/report"
    fp = json.loads((rep / "fit_parameters.json").read_text())
    fits = json.loads((smoke / "results/smoke/tables/dem_fits.json").read_text())
    assert fp["scene"] == "smoke" and fp["schema_version"] == 4
    assert fp["anisotropic"] is False and fp["anisotropy"] is None  # figures: isotropic
    assert all(math.isfinite(v) for v in json_numbers(fp))
    dem = fp["dem"]
    assert dem["n_packings"] == 2 and dem["n_interior_grains"] == fits["n_interior_grains"]
    assert dem["Z_fraction"] == fits["Z_fraction"]
    assert dem["mean_Z_nonrattler"] == fits["mean_Z_nonrattler"]
    for q in ("sigma", "beta"):
        for k in ("all", "3", "4", "5"):
            e = dem[q][k]
            assert e["value"] == fits[q][k]["value"] and e["n"] == fits[q][k]["n"]
            assert math.isfinite(e["value"]) and e["ci95"][0] <= e["value"] <= e["ci95"][1]
    assert set(fp["theory"]) == {"isotropic", "compressed_x"}
    for loading, by_mode in fp["theory"].items():
        assert set(by_mode) == set(MODES)
        for mode, th in by_mode.items():
            r = read_theory(smoke / f"results/smoke/theory/{loading}_{mode}.h5")
            assert th["mode"] == mode == r.mode
            assert th["converged"] == r.converged and th["iterations"] == r.iterations
            assert th["beta"]["lsq_log"] == pytest.approx(r.beta["lsq_log"])
            assert set(th["beta"]) == {"moments", "mle", "lsq", "lsq_log", "tail"}
    # one verdict per claim and reading; the paper's theory is the separable mode
    assert fp["paper_mode"] == "separable"
    assert set(fp["claim_verdicts"]) >= {
        "sigma_dem",
        "sigma_by_z",
        "beta_theory",
        "beta_by_z",
        "mean_beta",
        "populations",
        "pf_zero",
        "tail",
        "forms",
    }
    assert set(fp["claim_verdicts"]["sigma_by_z"]) == {"form", "sd"}
    # every judged row names the thresholds it used and where they came from
    # (edwards.report.verdicts)
    for r in fp["claims"]:
        if r["verdict"] in ("agrees", "close", "disagrees"):
            assert r["thresholds"] and r["threshold_source"], r["quantity"]
    assert set(fp["verdicts"]["beta_form"]) == set(fp["verdicts"]["significant"])
    # the refinement check of every solve is in its theory file and in the report
    for by_mode in fp["theory"].values():
        for th in by_mode.values():
            ref = th["refinement"]
            assert set(ref["settings"]) == {
                "half_f_bins",
                "tail_n_min_x4",
                "tail_width_x2",
                "loads_x2",
            }
            assert ref["passes"] == (ref["max_relative_change"] < ref["tolerance"])
    for mode in MODES:  # shape distances theory vs DEM
        assert set(fp["shapes"][mode]) == {"P_f", "P_fx", "P_s", "P_t"}
        for d in fp["shapes"][mode].values():
            assert d["ci95"][0] <= d["ci95"][1] and d["noise_floor"] > 0
    # exactly the upstream jobs, whichever other benchmark files exist (the figures' do)
    assert set(fp["timings"]["rules"]) == {
        "pack",
        "grains",
        "merge",
        "dem_fits",
        "theory",
        "fne",
        "fne_summary",
    }
    # crystallisation diagnostics: stored by the pack rule, shown in the report
    for pk in fp["dem"]["packings"]:
        attrs = read_packing(smoke / f"results/smoke/packings/seed{pk['seed']}.h5").attrs
        assert pk["psi6_local"] == pytest.approx(attrs["psi6_local"])
        assert 0.5 < pk["psi6_local"] < 0.75 and pk["crystal_warnings"] == []
    assert fp["timings"]["rules"]["pack"]["jobs"] == 2
    md = (rep / "report.md").read_text()
    assert "| claim | source |" in md
    assert fp["summary"] in md and "## Beyond the paper" in md
    for s in (
        "## Sample sizes",
        "## Scene parameters",
        "## Protocol",
        "## Versions",
        "## Wall time per rule",
        "lsq_log",
        "psi6_local",
        "Refinement check",
    ):
        assert s in md
    assert "/tmp" not in md and "/tmp" not in json.dumps(fp)


def test_snakemake_report_html_has_every_figure(smoke, tmp_path):
    out = smoke / "smoke_report.html"
    run_snakemake(smoke, "--report", out.name, "--config", "scene=smoke")
    html = out.read_text(errors="replace")
    assert len(html) > 100_000  # figures embedded (self-contained)
    results = json.loads(re.search(r"var results = (\{.*?\});\n", html, re.S).group(1))
    # one entry per figure (its PNG), the summary page and the fit parameters; no PDF, no md
    names = sorted(Path(p).name for p in results)
    assert names == sorted(
        [*(f"{n}.png" for n in FIGURES), "fig_fne.png", "summary.html", "fit_parameters.json"]
    )
    assert "boundary layer" in html  # a caption made it in
    # the summary page inside it carries the summary and every claim row of the report
    page = next(v for k, v in results.items() if k.endswith("summary.html"))
    assert page["data_uri"].startswith("data:text/html")
    text = base64.b64decode(page["data_uri"].split(",", 1)[1]).decode()
    fp = json.loads((smoke / "results/smoke/report/fit_parameters.json").read_text())
    assert fp["summary"].replace("<", "&lt;").replace(">", "&gt;") in text
    assert text.count("<tr>") >= len(fp["claims"]) + 1


def test_biaxial_smoke_figures_and_report(smoke_workflow):
    """The anisotropic scene end to end: P_x and P_y in fig. 1, the theory on Z = 4 in
    figs. 4 and 5, the isotropic claims not applicable, the ratio check passing."""
    wf = smoke_workflow
    run_snakemake(wf, "--config", "scene=biaxial_smoke")
    fig = wf / "results/biaxial_smoke/figures"
    f1 = pd.read_csv(fig / "fig1_force_distribution.csv")
    assert {"P_f", "P_fx", "P_fy"} == set(f1.panel)
    assert {"DEM", "theory separable", "theory full"} <= set(f1[f1.panel == "P_fy"].curve)
    f4 = pd.read_csv(fig / "fig4_shear_ratio_by_Z.csv")
    assert not f4.curve.isin(["fit", "fit_sd"]).any()
    assert set(f4[f4.curve.str.startswith("theory")].panel) == {"Z=4"}
    meta = json.loads(Image.open(fig / "fig3_shear_ratio.png").text["Description"])
    assert meta["anisotropic"] and meta["theory_loading"] == "dem"
    fp = json.loads((wf / "results/biaxial_smoke/report/fit_parameters.json").read_text())
    assert fp["anisotropic"] is True and fp["figure_loading"] == "dem"
    a = fp["anisotropy"]
    for mode, check in a["ratio"]["theory"].items():
        assert check["passes"] is True, (mode, check)
        assert a["theory"][mode]["recorded"]["ratio_source"] == "tables"
        assert check["target"] == pytest.approx(a["ratio"]["dem"]["value"], rel=1e-9)
    assert a["stress"]["recorded"] and a["stress"]["target"] == 1.1
    assert a["stress"]["max_relative_deviation"] < 1e-5
    na = [r for r in fp["claims"] if r["verdict"] == "not applicable"]
    assert {r["claim_id"] for r in na} == set(claims.ISOTROPIC_CLAIMS)
    assert "## Away from isotropy" in (wf / "results/biaxial_smoke/report/report.md").read_text()
