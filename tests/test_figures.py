"""edwards.figures.plots: the plotted numbers, the styling conventions and the saved files."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from edwards.figures import plots
from edwards.stats import ensemble
from edwards.tables.loads import boundary_length
from helpers import make_packing
from helpers import synthetic_tables


def fake_theory():
    """A stand-in for a TransportResult: exponential P_f, P_x of f_x = f/2 (mean 1/2)."""
    fe = np.linspace(0, 10, 81)
    fc = plots.centers(fe)
    return SimpleNamespace(
        f_edges=fe,
        P_f=np.exp(-fc),
        fx_edges=fe,
        P_fx=2 * np.exp(-2 * fc),
        s_edges=np.linspace(-1, 1, 41),
        P_s=ensemble.ps_density(plots.centers(np.linspace(-1, 1, 41)), 0.25),
        loading="isotropic",
    )


def test_rescale_by_mean_gives_unit_mean_and_keeps_the_normalisation():
    x = plots.centers(np.linspace(0, 20, 401))
    p = 2 * np.exp(-2 * x)  # mean 1/2
    u, q = plots.rescale_by_mean(x, p)
    du = np.diff(u)[0]
    assert np.sum(u * q) * du == pytest.approx(1.0, rel=1e-3)
    assert np.sum(q) * du == pytest.approx(np.sum(p) * np.diff(x)[0], rel=1e-12)
    np.testing.assert_allclose(q[u < 5], np.exp(-u[u < 5]), rtol=2e-2)


def test_force_curves_are_the_stats_histograms_and_the_theory():
    g, c = synthetic_tables(n_seeds=2)
    th = fake_theory()
    df = plots.force_curves(g, c, {"separable": th, "full": th}, n_resample=20, seed=0)
    ref = ensemble.distributions(g, c, n_resample=20)
    for panel in ("P_f", "P_x"):
        dem = df[(df.panel == panel) & (df.curve == "DEM")]
        np.testing.assert_allclose(dem.y, ref[panel]["density"])
        np.testing.assert_allclose(dem.yerr, ref[panel]["stderr"])
    assert set(df.curve) == {"DEM", "theory separable", "theory full"}
    tf = df[(df.panel == "P_f") & (df.curve == "theory full")]
    np.testing.assert_allclose(tf.y, th.P_f)
    tx = df[(df.panel == "P_x") & (df.curve == "theory separable")]
    # P_x of the theory is re-expressed in units of <f_x>: exp(-u) up to the binning
    assert np.sum(tx.x * tx.y) / np.sum(tx.y) == pytest.approx(1.0, rel=1e-9)
    assert list(df.columns) == list(plots.COLUMNS)


@pytest.mark.parametrize("which", ["s", "t"])
def test_by_z_curves_are_histograms_with_the_paper_fits_and_stacked(which):
    g, _ = synthetic_tables(n_seeds=2)
    fn = plots.shear_curves_by_z if which == "s" else plots.load_curves_by_z
    df = fn(g, n_resample=20, seed=0)
    offsets = []
    for z in plots.Z_VALUES:
        gz = g[(g.z == z) & ~g.rattler]
        v = gz[which].to_numpy()
        if which == "t":
            v = v / v.mean()
        bins = ensemble.PS_BINS if which == "s" else ensemble.PT_BINS
        _, dens, _ = ensemble.density_histogram(v, bins, gz.seed.to_numpy(), n_resample=20)
        dem = df[(df.panel == f"Z={z}") & (df.curve == "DEM")]
        fit = df[(df.panel == f"Z={z}") & (df.curve == "fit")]
        np.testing.assert_allclose(dem.y, dens)
        model = (
            ensemble.ps_density(fit.x, 1.0 / z)
            if which == "s"
            else ensemble.pt_density(fit.x, 2.0 * z - 4.0)
        )
        np.testing.assert_allclose(fit.y, model)
        assert dem.offset.nunique() == 1 and (fit.offset == dem.offset.iloc[0]).all()
        if which == "s":
            # the second reading: the form whose standard deviation of s is exactly 1/Z
            sd = df[(df.panel == f"Z={z}") & (df.curve == "fit_sd")]
            x, y = sd.x.to_numpy(), sd.y.to_numpy()
            w = np.full(x.size, x[1] - x[0])
            w[[0, -1]] /= 2  # trapezoid on the fine grid
            m0, m2 = np.sum(w * y), np.sum(w * x**2 * y)
            assert np.sqrt(m2 / m0) == pytest.approx(1.0 / z, rel=2e-3)
            assert plots.sigma_with_sd(z) > 1.0 / z  # the Gaussian parameter is larger
        offsets.append(dem.offset.iloc[0])
    assert offsets[0] == 0 and np.all(np.diff(offsets) > 0)
    # stacked without overlap: each baseline is above the previous curve's peak
    for k in range(1, 3):
        prev = df[df.panel == f"Z={plots.Z_VALUES[k - 1]}"]
        assert offsets[k] >= (prev.y + prev.offset).max() - 1e-12


def test_network_window_is_a_corner_touching_the_boundary_layer():
    p = make_packing(n_side=40, seed=3)
    net = plots.network_window(p, 4.0, window_diameters=15.0)
    x0, x1, y0, y1 = net["window"]
    assert (x0, y0) == (p.walls[0], p.walls[2])
    d = np.mean(2 * p.radii)
    assert x1 - x0 == pytest.approx(15 * d) and y1 - y0 == pytest.approx(15 * d)
    assert net["boundary"] == pytest.approx(boundary_length(p.radii, 4.0))
    g, c = net["grains"], net["contacts"]
    np.testing.assert_allclose(g[["x", "y"]], p.positions[g.grain])
    assert g.interior.any() and (~g.interior).any()  # the window holds both kinds
    np.testing.assert_allclose(
        c.linewidth / c.force, plots.LINE_WIDTH_PER_MEAN_FORCE / p.contact_force.mean()
    )
    grain_grain = c.j >= 0
    np.testing.assert_allclose(c.loc[grain_grain, ["x1", "y1"]], p.positions[c.j[grain_grain]])
    # a window larger than the cell is clipped to it
    whole = plots.network_window(p, 4.0, window_diameters=1e3)
    assert whole["window"] == tuple(p.walls)
    assert len(whole["grains"]) == p.n_grains


@pytest.mark.slow  # draws and lays out whole figures (seconds)
def test_plots_follow_the_conventions_and_save_with_metadata(tmp_path):
    g, c = synthetic_tables(n_seeds=2)
    th = fake_theory()
    fig, ax = plots.new_figure()
    assert fig.get_size_inches()[0] == pytest.approx(plots.COLUMN_WIDTH)
    both = {"separable": th, "full": th}
    ins = plots.plot_force_distribution(ax, plots.force_curves(g, c, both, n_resample=10, seed=0))
    assert ax.get_yscale() == "log" and ins.get_yscale() == "log"
    styles = {ln.get_label().split(",\n")[0]: ln.get_linestyle() for ln in ax.get_lines()}
    # the paper's theory (separable, eq. 4) dashed, the full fixed point dotted
    assert styles["DEM"] == "-"
    assert styles["theory (the paper's approximation, eq. 4)"] == "--"
    assert styles["theory (full fixed point, eqs. 2-3)"] == ":"
    # the two modes are the same theory here: the dotted curve says it hides under the dashed
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert "theory (full fixed point, eqs. 2-3),\n  coincides with the dashed curve" in labels
    assert "P_f" in ax.get_ylabel() and "P_x" in ins.get_ylabel()
    prov = plots.provenance("unit", {"n_grains": 1})
    plots.write_outputs(
        fig,
        plots.force_curves(g, c, both, n_resample=10, seed=0),
        tmp_path / "a.pdf",
        tmp_path / "a.png",
        tmp_path / "a.csv",
        title="test figure",
        provenance=prov,
    )
    assert (tmp_path / "a.pdf").read_bytes()[:5] == b"%PDF-"
    im = Image.open(tmp_path / "a.png")
    assert im.size[0] == pytest.approx(plots.COLUMN_WIDTH * 200, abs=2)
    meta = json.loads(im.text["Description"])
    assert meta["scene"] == "unit" and "git_commit" in meta and "matplotlib" in meta["versions"]
    fig2, ax2 = plots.new_figure(height=plots.COLUMN_WIDTH)
    plots.plot_force_network(ax2, plots.network_window(make_packing(20), 4.0, 30.0))
    assert len(ax2.collections) == 2 and ax2.get_aspect() == 1.0
    assert any("boundary" in (p.get_label() or "") for p in ax2.patches)


# ----------------------------------------------------------------------------- anisotropic
def _joint(nf=40, nphi=9, tilt=0.0):
    """A folded joint density P_ftheta on (f, phi): exponential in f, weight 1 + tilt cos 2phi
    in the angle (tilt > 0: more force along x); per unit f per radian of the full angle."""
    fe, pe = np.linspace(0, 8, nf + 1), np.linspace(0, np.pi / 2, nphi + 1)
    fc, pc = plots.centers(fe), plots.centers(pe)
    P = np.outer(np.exp(-fc), 1 + tilt * np.cos(2 * pc))
    mass = 4 * np.outer(np.diff(fe), np.diff(pe)) * P
    return P / mass.sum(), fe, pe


def test_component_density_from_the_joint_density_matches_sampling_and_mirrors():
    from edwards.stats import distances as fa

    P, fe, pe = _joint(tilt=0.5)
    edges = np.linspace(0, 6, 49)
    dx, _ = fa.derived_component_density(P, fe, pe, edges, np.cos)
    dy, _ = fa.derived_component_density(P, fe, pe, edges, np.sin)
    # reference: samples uniform within each cell, cells drawn by their mass
    rng = np.random.default_rng(2)
    mass = (4 * np.outer(np.diff(fe), np.diff(pe)) * P).ravel()
    cell = rng.choice(mass.size, 400_000, p=mass / mass.sum())
    i, j = np.unravel_index(cell, P.shape)
    f = fe[i] + np.diff(fe)[i] * rng.random(cell.size)
    phi = pe[j] + np.diff(pe)[j] * rng.random(cell.size)
    for dens, comp in ((dx, f * np.cos(phi)), (dy, f * np.sin(phi))):
        ref = np.histogram(comp, edges)[0] / (comp.size * np.diff(edges))
        assert np.sum(np.abs(dens - ref) * np.diff(edges)) < 0.02
    # more force along x: <f_x> > <f_y>; the mass inside the edges is kept (no renormalising)
    c = plots.centers(edges)
    assert np.sum(c * dx) > 1.2 * np.sum(c * dy)
    assert np.sum(dx * np.diff(edges)) <= 1.0 + 1e-12
    # an angle-symmetric density (no tilt) gives P_x = P_y exactly (mirror phi -> pi/2 - phi)
    P0, fe0, pe0 = _joint(tilt=0.0)
    np.testing.assert_allclose(
        fa.derived_component_density(P0, fe0, pe0, edges, np.cos)[0],
        fa.derived_component_density(P0, fe0, pe0, edges, np.sin)[0],
        rtol=1e-9,
        atol=1e-12,
    )


def test_anisotropy_comes_from_the_ratios_not_the_name():
    from edwards.figures.specs import _anisotropic

    iso = SimpleNamespace(ratio_target=1.0)
    assert not _anisotropic({"theories": {"separable": iso}}, {"stress_ratio": 1.0})
    assert not _anisotropic({"theories": {"separable": iso}}, {})
    assert _anisotropic({"theories": {"separable": SimpleNamespace(ratio_target=1.2)}}, {})
    assert _anisotropic({"theories": {"separable": iso}}, {"stress_ratio": 1.5})
    assert _anisotropic({}, {"stress_ratio": 1.5})  # figs. 4, 5 of an isotropic theory


def _aniso_theory(ratio=1.4):
    th = fake_theory()
    P, fe, pe = _joint(nf=80, tilt=0.4)
    fe = np.linspace(0, 10, 81)
    return SimpleNamespace(
        **{
            **vars(th),
            "P_ftheta": P,
            "f_edges": fe,
            "phi_edges": pe,
            "P_f": np.exp(-plots.centers(fe)),
            "t_edges": np.linspace(0, 4, 41),
            "P_t": ensemble.pt_density(plots.centers(np.linspace(0, 4, 41)), 5.0),
            "ratio_target": ratio,
            "loading": "dem",
        }
    )


@pytest.mark.slow  # draws and lays out whole figures (seconds)
def test_anisotropic_figure_data_shows_both_components_and_the_theory_by_z():
    from edwards.stats import distances as fa
    from edwards.figures import specs

    g, c = synthetic_tables(n_seeds=2)
    c["f_y"] = np.sqrt(c["force"] ** 2 - c["f_x"] ** 2)
    th = {"separable": _aniso_theory()}
    scene = {"figures": {"n_resample": 10}, "fit": {"seed": 0}, "stress_ratio": 1.5}
    df, _, prov = specs._fig1_data({"tables": (g, c), "theories": th}, scene)
    assert prov["anisotropic"] and set(df.panel) == {"P_f", "P_fx", "P_fy"}
    rows = ensemble.force_rows(g, c)
    mean_f = c.loc[rows, "force"].mean()
    for comp in ("x", "y"):
        dem = df[(df.panel == f"P_f{comp}") & (df.curve == "DEM")]
        _, ref, _ = ensemble.density_histogram(
            c.loc[rows, f"f_{comp}"] / mean_f,
            ensemble.PX_BINS,
            c.loc[rows, "seed"].to_numpy(),
            n_resample=10,
        )
        np.testing.assert_allclose(dem.y, ref)
    ty = df[(df.panel == "P_fy") & (df.curve == "theory separable")]
    np.testing.assert_allclose(ty.y, fa.theory_component_density(th["separable"], "y")[0])
    tx = df[(df.panel == "P_fx") & (df.curve == "theory separable")]
    np.testing.assert_allclose(tx.y, th["separable"].P_fx)  # f_x/<f>, not rescaled
    from conftest import dem_fits_of

    inp = {"tables": (g, c), "theories": th, "fits": dem_fits_of()}
    fig4, fig5 = (
        specs.SPECS[n].data for n in ("fig4_shear_ratio_by_Z", "fig5_hydrostatic_load_by_Z")
    )
    d4, _, _ = fig4(inp, scene)
    assert not d4.curve.isin(["fit", "fit_sd"]).any()  # no isotropic law drawn
    t4 = d4[d4.curve == "theory separable"]
    assert set(t4.panel) == {"Z=4"}
    assert (t4.offset == d4[(d4.panel == "Z=4") & (d4.curve == "DEM")].offset.iloc[0]).all()
    d5, _, _ = fig5(inp, scene)
    assert {"fit", "theory separable"} <= set(d5.curve)
    # the same inputs at ratio 1 and stress ratio 1 give the isotropic figures exactly
    iso = {"separable": _aniso_theory(1.0)}
    scene1 = {**scene, "stress_ratio": 1.0}
    d1, _, prov1 = specs._fig1_data({"tables": (g, c), "theories": iso}, scene1)
    assert "anisotropic" not in prov1
    assert d1.equals(plots.force_curves(g, c, iso, n_resample=10, seed=0))
    d4i, _, _ = fig4({**inp, "theories": iso}, scene1)
    assert d4i.equals(plots.shear_curves_by_z(g, n_resample=10, seed=0))
    for name in ("fig1_force_distribution", "fig4_shear_ratio_by_Z", "fig5_hydrostatic_load_by_Z"):
        fig, ax = plots.new_figure()
        spec = specs.SPECS[name]
        drawn = spec.data(inp, scene)[0]
        spec.plot(ax, drawn, inp)


def test_one_figure_path_serves_both_loadings():
    """The same data and plot functions draw an isotropic and an anisotropic loading of the
    same tables and theory; only what the loading decides differs (content, not bytes): the
    force components and their unit in fig. 1, the centred form of fig. 4, the loading's
    Z = 4 theory in figs. 4 and 5, the legends and the s = 0 mark."""
    import pandas as pd

    g, c = synthetic_tables(n_seeds=2)
    c["f_y"] = np.sqrt(c["force"] ** 2 - c["f_x"] ** 2)
    th = {"separable": _aniso_theory()}
    kw = dict(n_resample=10, seed=0)
    iso, an = (plots.force_curves(g, c, th, anisotropic=a, **kw) for a in (False, True))
    assert not iso.attrs["anisotropic"] and an.attrs["anisotropic"]

    def part(df, keep):
        return df.loc[keep(df)].reset_index(drop=True)

    # the main graph P_f is the same; the inset: f_x/<f_x> against f_x/<f>, and P_y only away
    pd.testing.assert_frame_equal(
        part(iso, lambda d: d.panel == "P_f"), part(an, lambda d: d.panel == "P_f")
    )
    assert set(iso.panel) == {"P_f", "P_x"} and set(an.panel) == {"P_f", "P_fx", "P_fy"}
    rows = ensemble.force_rows(g, c)
    fx, f, seeds = c.loc[rows, "f_x"], c.loc[rows, "force"], c.loc[rows, "seed"].to_numpy()
    for df, unit, panel in ((iso, fx.mean(), "P_x"), (an, f.mean(), "P_fx")):
        dem = df[(df.panel == panel) & (df.curve == "DEM")]
        _, ref, _ = ensemble.density_histogram(fx / unit, ensemble.PX_BINS, seeds, **kw)
        np.testing.assert_allclose(dem.y, ref, rtol=1e-12)
    ti = iso[(iso.panel == "P_x") & (iso.curve == "theory separable")]
    ta = an[(an.panel == "P_fx") & (an.curve == "theory separable")]
    assert np.sum(ti.x * ti.y) / np.sum(ti.y) == pytest.approx(1.0, rel=1e-12)  # unit mean
    np.testing.assert_allclose(ta.y, th["separable"].P_fx)  # as stored
    # fig. 4: the paper's centred form only isotropic, the loading's theory on Z = 4 only
    # away; the DEM curves and their stacking are the same
    s_iso, s_an = (
        plots.shear_curves_by_z(g, theories=th, anisotropic=a, **kw) for a in (False, True)
    )
    assert {"fit", "fit_sd"} <= set(s_iso.curve) and "theory separable" not in set(s_iso.curve)
    assert not s_an.curve.isin(["fit", "fit_sd"]).any()
    t4 = s_an[s_an.curve == "theory separable"]
    assert set(t4.panel) == {"Z=4"}
    np.testing.assert_allclose(t4.y, th["separable"].P_s)
    pd.testing.assert_frame_equal(
        part(s_iso, lambda d: d.curve == "DEM"), part(s_an, lambda d: d.curve == "DEM")
    )
    # fig. 5: beta = 2Z - 4 for both; away from isotropy the theory is added, nothing else
    l_iso, l_an = (
        plots.load_curves_by_z(g, theories=th, anisotropic=a, **kw) for a in (False, True)
    )
    pd.testing.assert_frame_equal(l_iso, part(l_an, lambda d: d.curve != "theory separable"))
    # the drawing: one plot function per figure for both frames
    from edwards.formats.fits_json import Estimate

    fits = {str(z): Estimate(v, None, 100, "fitted") for z, v in ((3, 0.3), (4, 0.25), (5, 0.2))}
    legends = {}
    for name, df in (("iso", s_iso), ("an", s_an)):
        fig, ax = plots.new_figure()
        plots.plot_shear_ratio_by_z(ax, df, fits, g)
        legends[name] = [t.get_text() for t in ax.get_legend().get_texts()]
        vertical = [
            ln
            for ln in ax.get_lines()
            if len(ln.get_xdata()) == 2 and np.all(np.asarray(ln.get_xdata(), float) == 0.0)
        ]
        assert bool(vertical) is (name == "an")  # the s = 0 mark
    assert any("free $\\sigma$ = 0.250" in t for t in legends["iso"])
    assert any("<s> =" in t for t in legends["an"]) and not any("free" in t for t in legends["an"])
    assert any(t == plots._modes.MODES["separable"].label for t in legends["an"])
    for df, n in ((iso, 1), (an, 2)):
        fig, ax = plots.new_figure()
        ins = plots.plot_force_distribution(ax, df)
        assert len(ins.get_lines()) == n * 2  # DEM and theory per component
        assert ("langle f\\rangle" in ins.get_xlabel()) is (n == 2)
        assert (ins.get_legend() is not None) is (n == 2)
    with pytest.raises(ValueError, match="grains table"):
        plots.plot_shear_ratio_by_z(plots.new_figure()[1], s_an, fits)


# ----------------------------------------------------------------------------- legibility
def _drawn(ax):
    """Data coordinates (n, 2) of every vertex of the lines and bands of ``ax`` with y > 0
    on a log axis (what is plotted), limits not applied."""
    pts = [np.column_stack([ln.get_xdata(), ln.get_ydata()]).astype(float) for ln in ax.get_lines()]
    pts += [np.asarray(p.vertices, float) for c in ax.collections for p in c.get_paths()]
    p = np.concatenate([q for q in pts if len(q)])
    return p[p[:, 1] > 0] if ax.get_yscale() == "log" else p


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _tick_label_boxes(ax):
    boxes = []
    for lab in [*ax.get_xticklabels(), *ax.get_yticklabels()]:
        if lab.get_visible() and lab.get_text():
            boxes.append(lab.get_window_extent())
    return boxes


def _fig1(theories):
    g, c = synthetic_tables(n_seeds=2)
    fig, ax = plots.new_figure()
    df = plots.force_curves(g, c, theories, n_resample=10, seed=0)
    ins = plots.plot_force_distribution(ax, df)
    fig.draw_without_rendering()
    return fig, ax, ins, df


@pytest.mark.slow  # draws and lays out whole figures (seconds)
def test_fig1_shows_every_point_with_legend_and_inset_off_the_data():
    th = fake_theory()  # P_f = exp(-f) on [0, 10]: down to 5e-5
    fig, ax, ins, df = _fig1({"separable": th})
    for a in (ax, ins):  # no plotted point cut by an axis
        p = _drawn(a)
        (x0, x1), (y0, y1) = a.get_xlim(), a.get_ylim()
        assert p[:, 0].min() >= x0 and p[:, 0].max() <= x1
        assert p[:, 1].min() >= y0 and p[:, 1].max() <= y1
    assert ax.get_xlim()[1] >= 10 and ax.get_ylim()[0] < np.exp(-9.95)
    pts = plots.drawn_points(ax)
    legend = ax.get_legend().get_window_extent()
    assert plots.covers(legend, pts) == 0
    assert legend.y0 >= ax.get_window_extent().y1 - 1  # above the axes
    assert plots.covers(ins.get_tightbbox(), pts) == 0  # inset with its labels
    boxes = _tick_label_boxes(ins)  # inset labels apart
    assert len(boxes) >= 4
    assert not any(_overlap(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])


@pytest.mark.slow  # draws and lays out whole figures (seconds)
def test_a_theory_curve_is_visible_or_said_to_coincide():
    th = fake_theory()
    other = SimpleNamespace(
        **{**vars(th), "P_f": np.exp(-1.3 * plots.centers(th.f_edges)), "P_s": th.P_s * 0.6}
    )
    _, ax, _, _ = _fig1({"separable": th, "full": other})
    labels = [ln.get_label() for ln in ax.get_lines() if ln.get_label().startswith("theory")]
    assert len(labels) == 2 and not any("coincides" in lab for lab in labels)
    colours = {ln.get_label(): ln.get_color() for ln in ax.get_lines()}
    assert len({colours[lab] for lab in labels}) == 2  # and told apart by colour
    g, _ = synthetic_tables(n_seeds=2)
    for theories, said in (
        ({"separable": th, "full": th}, True),
        ({"separable": th, "full": other}, False),
    ):
        fig, ax = plots.new_figure()
        plots.plot_shear_ratio(ax, plots.shear_curves(g, theories, n_resample=10, seed=0))
        said_now = any("coincides with the dashed curve" in ln.get_label() for ln in ax.get_lines())
        assert said_now is said


def test_fig3_ticks_apart_and_legend_above():
    g, _ = synthetic_tables(n_seeds=2)
    fig, ax = plots.new_figure()
    plots.plot_shear_ratio(
        ax, plots.shear_curves(g, {"separable": fake_theory()}, n_resample=10, seed=0)
    )
    fig.draw_without_rendering()
    boxes = [lab.get_window_extent() for lab in ax.get_xticklabels() if lab.get_text()]
    assert len(boxes) >= 3 and not any(_overlap(a, b) for a, b in zip(boxes, boxes[1:]))
    legend = ax.get_legend().get_window_extent()
    assert plots.covers(legend, plots.drawn_points(ax)) == 0
    assert legend.y0 >= ax.get_window_extent().y1 - 1


def test_fig2_has_units_on_both_axes_and_its_legend_off_the_network():
    fig, ax = plots.new_figure(height=plots.COLUMN_WIDTH)
    plots.plot_force_network(ax, plots.network_window(make_packing(20), 4.0, 30.0))
    fig.draw_without_rendering()
    assert "units of" in ax.get_xlabel() and "units of" in ax.get_ylabel()
    assert ax.get_legend().get_window_extent().y0 >= ax.get_window_extent().y1 - 1


@pytest.mark.parametrize("which", ["s", "t"])
def test_figs_4_and_5_are_legible_at_the_column_width(which):
    """Legends at >= 7 pt; the theory by Z told apart by markers, not dash pattern alone, in a
    legend of its own below the axes titled as beyond the paper; the sd reading of the fit
    drawn over every other curve (it lay hidden under them at Z = 4 and 5); every curve's
    shift written beside its label; the paper's form named normalised."""
    from edwards.formats.fits_json import Estimate
    from edwards.figures import specs

    g, _ = synthetic_tables(n_seeds=2)
    fn = plots.shear_curves_by_z if which == "s" else plots.load_curves_by_z
    df = fn(g, n_resample=10, seed=0)
    fit = df[df.curve == "fit"]
    df = pd.concat(
        [df, fit.assign(curve="theory separable_by_z"), fit.assign(curve="theory full_by_z")],
        ignore_index=True,
    )
    fits = {str(z): Estimate(0.3, (0.2, 0.4), 100, "fitted") for z in plots.Z_VALUES}
    fig, ax = plots.new_figure(height=specs.BY_Z_HEIGHT)
    if which == "s":
        plots.plot_shear_ratio_by_z(ax, df, fits, g)
    else:
        plots.plot_hydrostatic_load_by_z(ax, df, fits)
    fig.canvas.draw()
    (below,) = fig.legends
    for legend in (ax.get_legend(), below):
        assert min(t.get_fontsize() for t in legend.get_texts()) >= 7
    assert "beyond the paper" in below.get_title().get_text()
    assert below.get_window_extent().y1 <= ax.get_window_extent().y0  # below the axes
    assert ax.get_legend().get_window_extent().y0 >= ax.get_window_extent().y1 - 1
    drawn = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
    markers = {ln.get_marker() for ln in drawn if ln.get_marker() not in ("None", None, "")}
    assert markers == {plots.BY_Z_MARKERS["separable_by_z"], plots.BY_Z_MARKERS["full_by_z"]}
    if which == "s":
        sd = [ln for ln in drawn if ln.get_linestyle() == ":"]
        assert len(sd) == len(plots.Z_VALUES)
        assert min(ln.get_zorder() for ln in sd) > max(
            ln.get_zorder() for ln in drawn if ln not in sd
        )
    texts = [t.get_text() for t in ax.texts]
    offs = sorted(df.loc[df.curve == "DEM", "offset"].unique())
    for z, off in zip(plots.Z_VALUES, offs):
        assert any(t.startswith(f"Z = {z}") and (off == 0 or f"+{off:.2f}" in t) for t in texts), (
            texts
        )
    assert any("normalised" in t.get_text() for t in ax.get_legend().get_texts())


def test_one_name_per_normalisation_of_the_force_components():
    """P_x is the paper's f_x/<f_x> (fig. 1's inset at isotropy); P_fx, P_fy are f_c/<f>
    (theory files, shape distances, fig. 1's CSV away from isotropy); no other name."""
    from edwards.figures.plots import inset_panel
    from edwards.stats.distances import component_of, per_force_name

    assert inset_panel("x", False) == "P_x"
    assert [inset_panel(c, True) for c in ("x", "y")] == ["P_fx", "P_fy"]
    assert [component_of(per_force_name(c)) for c in ("x", "y")] == ["x", "y"]
    assert component_of("P_x") is None and component_of("P_f") is None
    with pytest.raises(ValueError, match="'z'"):
        per_force_name("z")
