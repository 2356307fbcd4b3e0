r"""The paper's figures: small pure plotting functions, one Axes at a time.

Style (:func:`apply_style`): seaborn ``"ticks"`` theme in the ``"paper"`` context, the
colour-blind-safe seaborn palette ``"colorblind"``, figures one PRL column wide
(:data:`COLUMN_WIDTH` = 3.4 in). As in the paper, **DEM curves are solid and theory or fit
curves dashed**; DEM error bands are one bootstrap standard error per bin
(:func:`edwards.stats.ensemble.density_histogram`).

Data functions (arrays in, tidy :class:`pandas.DataFrame` out, one row per plotted point with
columns ``panel, curve, x, y, yerr, offset``) compute exactly what a figure draws; the figure
scripts write that frame next to the figure (``<name>.csv``) so the plotted numbers can be
checked against the tables:

- :func:`force_curves` -- fig. 1: :math:`P_f(f)` and :math:`P_x(f_x)`, DEM and theory;
- :func:`shear_curves` -- fig. 3: :math:`P_s(s)`, DEM ("all") and theory;
- :func:`shear_curves_by_z` -- fig. 4: :math:`P_s(s)` for Z = 3, 4, 5 and the fits
  :math:`\sigma = 1/Z`;
- :func:`load_curves_by_z` -- fig. 5: :math:`P_t(t)` for Z = 3, 4, 5 and the fits
  :math:`\beta = 2Z - 4`;
- :func:`network_window` -- fig. 2: grains and contacts of a window of one packing.

Plot functions (``plot_*``) take such a frame (and fit values) and an Axes, and draw.

Loading. One code path serves every loading: the data functions take ``anisotropic`` (the
decision of :func:`edwards.pipeline.scene.is_anisotropic`, made by :mod:`edwards.figures.specs` from
the theories' ``ratio_target`` and the scene's ``stress_ratio``) and record it in the frame's
``attrs["anisotropic"]``, which the plot functions read. Away from isotropy fig. 1's inset
shows every force component of :func:`edwards.stats.distances.force_components` (P_x and P_y, both
against :math:`\langle f\rangle`), figs. 3 and 4 mark s = 0, fig. 4 leaves out the centred
form (an isotropic law) and labels each population by its mean and standard deviation of s,
and figs. 4 and 5 draw the loading's Z = 4 theory on the Z = 4 panel. An isotropic loading
draws the paper's figures.

Units. Forces are in units of their sample mean, :math:`f/\langle f\rangle`; the Cartesian
components :math:`f_x/\langle f_x\rangle` (the theory file stores :math:`P_x` against
:math:`f_x/\langle f\rangle`; :func:`rescale_by_mean` converts it); t in units of its mean
within the population (for the theory: over all states).

Fig. 2 window. A square of ``window_diameters`` mean diameters (scene key
``figures.window_diameters``) in the corner
(x_min, y_min) of the cell (clipped to the cell), so the discarded boundary layer along two
walls (shaded) and the walls themselves are in view. Contacts are drawn as lines between
centres (a wall contact: from the centre to the wall) with line width proportional to the
force (:data:`LINE_WIDTH_PER_MEAN_FORCE` points per mean contact force of the packing).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..stats import fits, ensemble
from ..base import paper
from ..base.atomic import atomic_path
from ..stats.distances import force_components, per_force_name, theory_component_density
from ..tables.loads import boundary_length
from ..transport import modes as _modes
from ..formats.packing import WALL_IDS
from ..base.provenance import source_file  # noqa: F401  (re-exported: rules name code inputs with it)

#: PRL single column width (inches) and the default figure height.
COLUMN_WIDTH = 3.4
FIG_HEIGHT = 2.6
#: seaborn palette (colour-blind safe).
PALETTE = "colorblind"
#: Line styles: DEM solid, theory / fits dashed.
DEM_STYLE = dict(linestyle="-", linewidth=1.2)
THEORY_STYLE = dict(linestyle="--", linewidth=1.2)
#: Modes of the theory by Z drawn in figs. 4 and 5 (the predictions of the registry; the
#: diagnostic is in the report only); styles and labels from the registry.
BY_Z_DRAWN = _modes.names(populations="mixture", diagnostic=False)
#: Coordination numbers shown in figs. 4 and 5 (the paper's populations).
Z_VALUES = paper.Z_POPULATIONS
#: Fig. 2: line width per mean contact force (pt); the window side is the scene's
#: ``figures.window_diameters``.
LINE_WIDTH_PER_MEAN_FORCE = 0.5
#: Columns of every figure data frame.
COLUMNS = ("panel", "curve", "x", "y", "yerr", "offset")


def apply_style() -> None:
    """Set the seaborn theme used by every figure (rcParams; idempotent)."""
    import seaborn as sns

    sns.set_theme(
        context="paper",
        style="ticks",
        palette=PALETTE,
        font_scale=0.9,
        rc={
            "axes.linewidth": 0.6,
            "xtick.major.width": 0.6,
            "ytick.major.width": 0.6,
            "lines.linewidth": 1.2,
            "legend.frameon": False,
            "legend.fontsize": 6.5,
            "savefig.dpi": 300,
            "pdf.fonttype": 42,
        },
    )


def colors(n: int = 6) -> list:
    """The first ``n`` colours of :data:`PALETTE` (RGB tuples)."""
    import seaborn as sns

    return list(sns.color_palette(PALETTE, n))


def new_figure(width: float = COLUMN_WIDTH, height: float = FIG_HEIGHT):
    """A styled :class:`matplotlib.figure.Figure` (no pyplot state) and its single Axes."""
    from matplotlib.figure import Figure

    apply_style()
    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.add_subplot()


# ----------------------------------------------------------------------------- data
def _frame(panel: str, curve: str, x, y, yerr=None, offset: float = 0.0) -> pd.DataFrame:
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    e = np.full_like(y, np.nan) if yerr is None else np.asarray(yerr, dtype=np.float64)
    return pd.DataFrame(
        {"panel": panel, "curve": curve, "x": x, "y": y, "yerr": e, "offset": float(offset)}
    )


def centers(edges) -> np.ndarray:
    """Bin centres of bin edges (B+1,) -> (B,)."""
    e = np.asarray(edges, dtype=np.float64)
    return 0.5 * (e[1:] + e[:-1])


def rescale_by_mean(x, density) -> tuple[np.ndarray, np.ndarray]:
    r"""Express a density on bin centres ``x`` in units of its own mean.

    With :math:`m = \sum x p / \sum p` (uniform bins), returns :math:`(x/m,\; m\,p)`:
    the same distribution of :math:`x/m`, still a density per unit of the new variable.
    """
    x = np.asarray(x, dtype=np.float64)
    p = np.asarray(density, dtype=np.float64)
    m = float(np.sum(x * p) / np.sum(p))
    return x / m, p * m


def _seeds(df: pd.DataFrame) -> np.ndarray:
    return df["seed"].to_numpy()


def _theory_curves(theories: Mapping) -> list[tuple[str, object]]:
    """(curve name, result) of every theory mode: the headline mode first
    (:func:`edwards.transport.modes.headline`), then registry order, unregistered modes
    last."""
    order = list(_modes.MODES)
    first = _modes.headline([m for m in order if m in theories])
    return [
        (f"theory {m}", theories[m])
        for m in sorted(theories, key=lambda m: (m != first, order.index(m) if m in order else 99))
    ]


def _per_mean(v: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """``v`` in units of the mean of ``unit`` (unchanged when that mean is not positive)."""
    return v / unit.mean() if unit.size and unit.mean() > 0 else v


def inset_panel(component: str, anisotropic: bool) -> str:
    r"""The fig. 1 CSV's panel name of a force component: ``"P_x"`` at isotropy (the paper's
    :math:`f_x/\langle f_x\rangle`), :func:`edwards.stats.distances.per_force_name`
    (``"P_fx"``, ``"P_fy"``: :math:`f_c/\langle f\rangle`) away from it. One name per
    normalisation."""
    return per_force_name(component) if anisotropic else f"P_{component}"


def force_curves(
    grains: pd.DataFrame,
    contacts: pd.DataFrame,
    theories: Mapping,
    *,
    n_resample: int,
    seed: int,
    anisotropic: bool = False,
) -> pd.DataFrame:
    r"""Fig. 1 data: panel ``"P_f"`` (main, :math:`f/\langle f\rangle`) and one inset panel
    ``"P_<c>"`` per force component c of the loading
    (:func:`edwards.stats.distances.force_components`), curves ``"DEM"`` and ``"theory <mode>"``
    for every mode solved; the frame's ``attrs["anisotropic"]`` is ``anisotropic``.

    Isotropic loading: ``"P_x"`` in :math:`f_x/\langle f_x\rangle` (the paper's inset; the
    theory's ``P_fx``, stored against :math:`f_x/\langle f\rangle`, rescaled by
    :func:`rescale_by_mean`). Away from isotropy: ``"P_fx"`` and ``"P_fy"`` both in
    :math:`f_c/\langle f\rangle` (the mean contact force of the main graph), so the
    loading's anisotropy shows as two widths; the theory's component densities
    :func:`edwards.stats.distances.theory_component_density`.

    DEM: unique contact rows of non-rattler interior grains
    (:func:`edwards.stats.ensemble.force_rows`), bands by resampling
    (:func:`edwards.stats.ensemble.density_histogram`). ``theories``: {mode:
    :class:`edwards.transport.TheoryResult`}.
    """
    cs = contacts.loc[ensemble.force_rows(grains, contacts)]
    seeds = cs["seed"].to_numpy()
    f = cs["force"].to_numpy(np.float64)
    comps = force_components(anisotropic)
    kw = dict(n_resample=n_resample, seed=seed)
    out = [
        _frame(
            "P_f",
            "DEM",
            *ensemble.density_histogram(_per_mean(f, f), ensemble.PF_BINS, seeds, **kw),
        )
    ]
    panel = {c: inset_panel(c, anisotropic) for c in comps}
    for c in comps:
        v = cs[f"f_{c}"].to_numpy(np.float64)
        out.append(
            _frame(
                panel[c],
                "DEM",
                *ensemble.density_histogram(
                    _per_mean(v, f if anisotropic else v), ensemble.PX_BINS, seeds, **kw
                ),
            )
        )
    for name, th in _theory_curves(theories):
        out.append(_frame("P_f", name, centers(th.f_edges), th.P_f))
        for c in comps:
            dens, edges = theory_component_density(th, c)
            xy = (centers(edges), dens)
            out.append(_frame(panel[c], name, *(xy if anisotropic else rescale_by_mean(*xy))))
    df = pd.concat(out, ignore_index=True)
    df.attrs["anisotropic"] = bool(anisotropic)
    return df


def _nonrattlers(grains: pd.DataFrame) -> pd.DataFrame:
    return grains.loc[~grains["rattler"].to_numpy(bool)]


def shear_curves(
    grains: pd.DataFrame,
    theories: Mapping,
    *,
    n_resample: int,
    seed: int,
    anisotropic: bool = False,
) -> pd.DataFrame:
    """Fig. 3 data: panel ``"P_s"``, curves ``"DEM"`` (interior non-rattlers, all Z) and
    ``"theory <mode>"`` (``P_s`` on ``s_edges``) for every mode in ``theories``; the same for
    either loading (``attrs["anisotropic"]``: the plot then marks s = 0)."""
    g = _nonrattlers(grains)
    c, p, e = ensemble.density_histogram(
        g["s"].to_numpy(), ensemble.PS_BINS, _seeds(g), n_resample=n_resample, seed=seed
    )
    df = pd.concat(
        [_frame("P_s", "DEM", c, p, e)]
        + [
            _frame("P_s", name, centers(th.s_edges), th.P_s)
            for name, th in _theory_curves(theories)
        ],
        ignore_index=True,
    )
    df.attrs["anisotropic"] = bool(anisotropic)
    return df


def _offsets(peaks: Sequence[float], gap: float = 1.15) -> list[float]:
    """Vertical offsets stacking curves of the given peak heights (first at 0)."""
    out, base = [], 0.0
    for i, h in enumerate(peaks):
        out.append(base)
        base += gap * float(h)
    return out


def by_z_theory(mixtures: Mapping, variable: str) -> dict:
    """{Z: [(curve name, x, density)]} of the theory by coordination number: for every drawn
    mode of ``mixtures`` ({mode: TheoryResult} by Z) the population's ``P_s`` (``variable``
    "s") or ``P_t`` (t in units of the population's mean) at the bin centres."""
    out = {}
    for mode in BY_Z_DRAWN:
        res = mixtures.get(mode)
        if res is None:
            continue
        edges = res.s_edges if variable == "s" else res.t_edges
        for z, pop in res.populations.items():
            y = pop.P_s if variable == "s" else pop.P_t
            out.setdefault(int(z), []).append((f"theory {mode}", centers(edges), y))
    return out


def _by_z(
    grains: pd.DataFrame,
    column: str,
    bins,
    model,
    param,
    n_resample,
    seed,
    normalise: bool,
    fine: np.ndarray,
    param2=None,
    theory=None,
    *,
    fits_drawn: bool = True,
    z4_theories: Mapping | None = None,
) -> pd.DataFrame:
    """Frames of figs. 4 and 5: per Z the DEM, the paper's form (``fit``, ``fit_sd``; left
    out unless ``fits_drawn``, the offsets staying those with it), the theory by Z
    (``theory``: :func:`by_z_theory`), then ``z4_theories`` ({mode: TheoryResult}: the
    loading's Z = 4 theory, its ``column`` density on the Z = 4 panel, at that offset)."""
    g = _nonrattlers(grains)
    theory = theory or {}
    curves = []
    for z in Z_VALUES:
        gz = g.loc[g["z"].to_numpy() == z]
        v = gz[column].to_numpy(np.float64)
        if normalise and v.size and v.mean() > 0:
            v = v / v.mean()
        c, p, e = ensemble.density_histogram(v, bins, _seeds(gz), n_resample=n_resample, seed=seed)
        fit = model(fine, param(z))
        fit2 = None if param2 is None else model(fine, param2(z))
        top = max(
            np.nanmax(p + e) if p.size else 0,
            fit.max(),
            0 if fit2 is None else fit2.max(),
            *[float(np.max(y)) for _, _, y in theory.get(z, [])],
        )
        curves.append((z, c, p, e, fit, fit2, top))
    offs = _offsets([c[-1] for c in curves])
    frames = []
    for (z, c, p, e, fit, fit2, _), off in zip(curves, offs):
        frames.append(_frame(f"Z={z}", "DEM", c, p, e, off))
        if fits_drawn:
            frames.append(_frame(f"Z={z}", "fit", fine, fit, None, off))
            if fit2 is not None:
                frames.append(_frame(f"Z={z}", "fit_sd", fine, fit2, None, off))
        for name, x, y in theory.get(z, []):
            frames.append(_frame(f"Z={z}", name, x, y, None, off))
    z4 = dict(zip(Z_VALUES, offs)).get(paper.Z_THEORY, 0.0)
    for name, th in _theory_curves(z4_theories or {}):
        frames.append(
            _frame(
                f"Z={paper.Z_THEORY}",
                name,
                centers(th.s_edges if column == "s" else th.t_edges),
                th.P_s if column == "s" else th.P_t,
                None,
                z4,
            )
        )
    return pd.concat(frames, ignore_index=True)


def shear_curves_by_z(
    grains: pd.DataFrame,
    *,
    n_resample: int,
    seed: int,
    mixtures: Mapping | None = None,
    theories: Mapping | None = None,
    anisotropic: bool = False,
) -> pd.DataFrame:
    r"""Fig. 4 data: panels ``"Z=3"``, ``"Z=4"``, ``"Z=5"``; curves ``"DEM"`` (histogram of s of
    interior non-rattlers with that Z), ``"fit"`` (:func:`edwards.stats.ensemble.ps_density` with
    the Gaussian parameter :math:`\sigma = 1/Z`) and ``"fit_sd"`` (the same form with the
    :math:`\sigma` whose standard deviation of s is 1/Z: the paper calls :math:`\sigma`
    "the standard deviation"), and ``"theory <mode>"`` for every drawn mode of the theory by
    coordination number in ``mixtures`` ({mode: TheoryResult} by Z, :func:`by_z_theory`);
    ``offset`` is the vertical shift of the panel's curves.

    Away from isotropy (``anisotropic``) the centred form (an isotropic law) is left out and
    the loading's theory (``theories`` {mode: TheoryResult}, its fabric that of the Z = 4
    grains) is drawn on the Z = 4 panel; ``attrs["anisotropic"]`` says which."""
    fine = np.linspace(-1.0, 1.0, 201)
    df = _by_z(
        grains,
        "s",
        ensemble.PS_BINS,
        ensemble.ps_density,
        paper.sigma_z,
        n_resample,
        seed,
        False,
        fine,
        param2=sigma_with_sd,
        theory=by_z_theory(mixtures or {}, "s"),
        fits_drawn=not anisotropic,
        z4_theories=theories if anisotropic else None,
    )
    df.attrs["anisotropic"] = bool(anisotropic)
    return df


def sigma_with_sd(z: float) -> float:
    r"""The Gaussian parameter of the paper's :math:`P_s` form whose standard deviation of s
    is :math:`1/Z` (the form is even, so this is the maximum-likelihood root of
    :math:`E_\sigma[s^2] = 1/Z^2`)."""
    return float(fits.sigma_mle_from_s2(1.0 / float(z) ** 2).value)


def load_curves_by_z(
    grains: pd.DataFrame,
    *,
    n_resample: int,
    seed: int,
    mixtures: Mapping | None = None,
    theories: Mapping | None = None,
    anisotropic: bool = False,
) -> pd.DataFrame:
    r"""Fig. 5 data: as :func:`shear_curves_by_z` for :math:`t/\langle t\rangle_Z` with the fits
    :func:`edwards.stats.ensemble.pt_density`, :math:`\beta = 2Z - 4` (drawn for either
    loading: not an isotropic law), and away from isotropy the loading's theory on the Z = 4
    panel."""
    fine = np.linspace(0.0, float(ensemble.PT_BINS[-1]), 201)[1:]
    df = _by_z(
        grains,
        "t",
        ensemble.PT_BINS,
        ensemble.pt_density,
        paper.beta_z,
        n_resample,
        seed,
        True,
        fine,
        theory=by_z_theory(mixtures or {}, "t"),
        z4_theories=theories if anisotropic else None,
    )
    df.attrs["anisotropic"] = bool(anisotropic)
    return df


def network_window(packing, boundary_width: float, window_diameters: float) -> dict:
    """Fig. 2 data: the grains and contacts of the corner window of one packing.

    Returns ``window`` (x0, x1, y0, y1), ``walls``, ``boundary`` (layer width in length units,
    :func:`edwards.tables.loads.boundary_length`), ``mean_force``, and frames ``grains`` (grain, x,
    y, r, rattler, interior) and ``contacts`` (i, j, x0, y0, x1, y1, force, linewidth): every grain
    whose disc meets the window and every contact with an end inside the window.
    """
    pos, r, walls = packing.positions, packing.radii, np.asarray(packing.walls, float)
    d_mean = float(np.mean(2.0 * r))
    side = float(window_diameters) * d_mean
    wx0, wy0 = walls[0], walls[2]
    win = (wx0, min(wx0 + side, walls[1]), wy0, min(wy0 + side, walls[3]))
    bl = boundary_length(r, boundary_width)
    meets = (
        (pos[:, 0] + r > win[0])
        & (pos[:, 0] - r < win[1])
        & (pos[:, 1] + r > win[2])
        & (pos[:, 1] - r < win[3])
    )
    dist = np.minimum.reduce(
        [pos[:, 0] - walls[0], walls[1] - pos[:, 0], pos[:, 1] - walls[2], walls[3] - pos[:, 1]]
    )
    idx = np.flatnonzero(meets)
    grains = pd.DataFrame(
        {
            "grain": idx,
            "x": pos[idx, 0],
            "y": pos[idx, 1],
            "r": r[idx],
            "rattler": packing.rattler[idx].astype(bool),
            "interior": dist[idx] > bl,
        }
    )
    ci, cj, f = packing.contact_i, packing.contact_j, packing.contact_force
    mean_force = float(np.mean(f)) if f.size else 1.0
    p0 = pos[ci]
    p1 = np.empty_like(p0)
    grain_j = cj >= 0
    p1[grain_j] = pos[cj[grain_j]]
    wall_pt = {
        WALL_IDS["x_min"]: (walls[0], None),
        WALL_IDS["x_max"]: (walls[1], None),
        WALL_IDS["y_min"]: (None, walls[2]),
        WALL_IDS["y_max"]: (None, walls[3]),
    }
    for wid, (wxv, wyv) in wall_pt.items():
        m = cj == wid
        p1[m, 0] = wxv if wxv is not None else p0[m, 0]
        p1[m, 1] = wyv if wyv is not None else p0[m, 1]

    def inside(p):
        return (p[:, 0] >= win[0]) & (p[:, 0] <= win[1]) & (p[:, 1] >= win[2]) & (p[:, 1] <= win[3])

    keep = inside(p0) | inside(p1)
    contacts = pd.DataFrame(
        {
            "i": ci[keep],
            "j": cj[keep],
            "x0": p0[keep, 0],
            "y0": p0[keep, 1],
            "x1": p1[keep, 0],
            "y1": p1[keep, 1],
            "force": f[keep],
            "linewidth": LINE_WIDTH_PER_MEAN_FORCE * f[keep] / mean_force,
        }
    )
    return {
        "window": win,
        "walls": tuple(walls),
        "boundary": bl,
        "mean_force": mean_force,
        "mean_diameter": d_mean,
        "grains": grains,
        "contacts": contacts,
    }


def network_frame(net: Mapping) -> pd.DataFrame:
    """Fig. 2 data as one tidy frame (``kind`` "grain" or "contact"), for the CSV."""
    g = net["grains"].assign(kind="grain")
    c = net["contacts"].assign(kind="contact")
    return pd.concat([g, c], ignore_index=True)[
        ["kind", *g.columns.drop("kind"), *c.columns.drop("kind")]
    ]


# ----------------------------------------------------------------------------- plots
def _curve(df: pd.DataFrame, panel: str, curve: str) -> pd.DataFrame:
    return df.loc[(df["panel"] == panel) & (df["curve"] == curve)]


def _dem_band(ax, c: pd.DataFrame, color, label, log: bool = False):
    x, y, e, off = (
        c["x"].to_numpy(),
        c["y"].to_numpy(),
        c["yerr"].to_numpy(),
        c["offset"].to_numpy(),
    )
    lo, hi = y - e, y + e
    if log:
        ok = y > 0
        x, y, lo, hi, off = x[ok], y[ok], np.maximum(lo[ok], y[ok] * 0.1), hi[ok], off[ok]
    ax.fill_between(x, lo + off, hi + off, color=color, alpha=0.3, linewidth=0)
    ax.plot(x, y + off, color=color, label=label, **DEM_STYLE)


def _theory_line(ax, c: pd.DataFrame, color, label, log: bool = False):
    x, y = c["x"].to_numpy(), c["y"].to_numpy() + c["offset"].to_numpy()
    if log:
        ok = y > 0
        x, y = x[ok], y[ok]
    ax.plot(x, y, color=color, label=label, **THEORY_STYLE)


def _theory_lines(
    ax,
    df: pd.DataFrame,
    panel: str,
    color,
    log: bool = False,
    labels: bool = True,
    skip: Sequence[str] = (),
) -> list:
    """Every ``theory <mode>`` curve of ``panel`` (but the modes in ``skip``), styled and
    labelled by the mode registry (:mod:`edwards.transport.modes`: ``linestyle``,
    ``label``); ``color`` one colour for all, or a callable mode -> colour. Returns the drawn
    lines (for :func:`_say_coinciding`)."""
    lines = []
    for curve in df.loc[df["panel"] == panel, "curve"].unique():
        if not curve.startswith("theory "):
            continue
        mode = curve.split(" ", 1)[1]
        if mode in skip:
            continue
        m = _modes.MODES.get(mode)
        ls, label = (m.linestyle, m.label) if m else ("--", f"theory ({mode})")
        c = _curve(df, panel, curve)
        x, y = c["x"].to_numpy(), c["y"].to_numpy() + c["offset"].to_numpy()
        if log:
            x, y = x[y > 0], y[y > 0]
        (line,) = ax.plot(
            x,
            y,
            color=color(mode) if callable(color) else color,
            label=label if labels else None,
            linestyle=ls,
            linewidth=THEORY_STYLE["linewidth"],
        )
        lines.append(line)
    return lines


def mode_color(mode: str):
    """The colour of a theory mode's curves in figs. 1 and 3: one per registered mode, after
    the DEM's (the paper's mode first, then registry order), so curves that overlap stay
    distinguishable."""
    names = list(_modes.MODES)
    first = _modes.headline(names)
    names = [first] + [m for m in names if m != first]
    pal = colors(len(names) + 1)
    return pal[1 + names.index(mode)] if mode in names else pal[1]


def drawn_points(ax) -> np.ndarray:
    """(n, 2) display coordinates of every vertex of the lines and bands of ``ax`` inside its
    limits (what an inset or a legend must not cover)."""
    pts = []
    x0, x1 = sorted(ax.get_xlim())
    y0, y1 = sorted(ax.get_ylim())
    for line in ax.get_lines():
        pts.append(np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float))
    for coll in ax.collections:
        for path in coll.get_paths():
            pts.append(np.asarray(path.vertices, float))
    if not pts:
        return np.empty((0, 2))
    p = np.concatenate(pts)
    p = p[(p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)]
    if ax.get_yscale() == "log":
        p = p[p[:, 1] > 0]
    # densify the lines between vertices (a segment may cross a box between two vertices)
    return ax.transData.transform(p)


def covers(bbox, points: np.ndarray) -> int:
    """How many of ``points`` (display coordinates) lie inside ``bbox``."""
    if not len(points):
        return 0
    inside = (
        (points[:, 0] >= bbox.x0)
        & (points[:, 0] <= bbox.x1)
        & (points[:, 1] >= bbox.y0)
        & (points[:, 1] <= bbox.y1)
    )
    return int(inside.sum())


#: Candidate places of fig. 1's inset (axes fractions x0, y0, width, height), tried in order:
#: the upper right (as in the paper) at three sizes, then the lower left (empty when P_f
#: falls steeply) with room for its labels inside the axes.
INSET_PLACES = tuple(
    [round(0.97 - w, 2), round(0.97 - w, 2), w, w] for w in (0.42, 0.36, 0.30)
) + tuple([0.17, 0.19, w, w] for w in (0.40, 0.34, 0.28))


def add_inset(ax, draw, places=INSET_PLACES):
    """An inset of ``ax`` drawn by ``draw(inset)``, at the first of ``places`` where it, with
    its tick and axis labels, covers none of the main graph's drawn points (else where it
    covers the fewest); returns it. Call after the main graph's limits are set."""
    fig = ax.figure
    best = None
    for k, place in enumerate(places):
        ins = ax.inset_axes(place)
        draw(ins)
        fig.draw_without_rendering()  # layout, so the boxes are final
        n = covers(ins.get_tightbbox(), drawn_points(ax))
        if n == 0:
            return ins
        if best is None or n < best[0]:
            best = (n, k)
        ins.remove()
    ins = ax.inset_axes(places[best[1]])
    draw(ins)
    return ins


#: Two curves closer than this fraction of the axis span everywhere (in decades on a log
#: axis) cannot be told apart at the figures' line widths (about 1.5 pt on a 2-inch axis).
COINCIDE_FRACTION = 0.01

_LINESTYLE_NAMES = {"--": "dashed", ":": "dotted", "-.": "dash-dotted", "-": "solid"}


def coinciding(ax, a, b) -> bool:
    """Whether lines ``a`` and ``b`` of ``ax`` (limits set) are within
    :data:`COINCIDE_FRACTION` of the y span of each other wherever both are drawn (y in
    decades on a log axis)."""
    xa, ya = np.asarray(a.get_xdata(), float), np.asarray(a.get_ydata(), float)
    xb, yb = np.asarray(b.get_xdata(), float), np.asarray(b.get_ydata(), float)
    lo, hi = max(xa.min(), xb.min()), min(xa.max(), xb.max())
    x0, x1 = ax.get_xlim()
    lo, hi = max(lo, x0), min(hi, x1)
    if lo >= hi:
        return False
    grid = np.linspace(lo, hi, 400)
    y0, y1 = ax.get_ylim()
    if ax.get_yscale() == "log":
        fa, fb = (np.interp(grid, x, np.log10(y)) for x, y in ((xa, ya), (xb, yb)))
        span = np.log10(y1) - np.log10(y0)
    else:
        fa, fb = np.interp(grid, xa, ya), np.interp(grid, xb, yb)
        span = y1 - y0
    return bool(np.max(np.abs(fa - fb)) <= COINCIDE_FRACTION * span)


def _say_coinciding(ax, lines) -> None:
    """Append to the label of each theory line that coincides with an earlier one (drawn
    under it) which curve it hides: every drawn curve is visible or said to coincide."""
    for k, line in enumerate(lines):
        for earlier in lines[:k]:
            if coinciding(ax, earlier, line):
                style = _LINESTYLE_NAMES.get(earlier.get_linestyle(), "other")
                line.set_label(f"{line.get_label()},\n  coincides with the {style} curve")
                break


def log_ylim(ax, floor_pad: float = 0.3) -> tuple[float, float]:
    """Log-axis limits covering every line and band of ``ax`` inside its x limits: the
    bottom ``floor_pad`` decades below the decade under the smallest drawn value (so the
    lowest labelled decade is off the corner), the top 0.3 decades above the largest (at
    least 2). Sets and returns them."""
    x0, x1 = ax.get_xlim()
    vals = []
    for line in ax.get_lines():
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        vals.append(y[(x >= x0) & (x <= x1) & (y > 0)])
    for coll in ax.collections:  # fill_between bands
        for path in coll.get_paths():
            v = path.vertices
            vals.append(v[(v[:, 0] >= x0) & (v[:, 0] <= x1) & (v[:, 1] > 0), 1])
    v = np.concatenate([a for a in vals if a.size]) if any(a.size for a in vals) else np.ones(1)
    bottom = 10.0 ** (np.floor(np.log10(v.min())) - floor_pad)
    top = max(2.0, 10.0 ** (np.log10(v.max()) + 0.3))
    ax.set_ylim(bottom, top)
    return bottom, top


def x_extent(df: pd.DataFrame, panels, minimum: float = 5.0) -> float:
    """The x limit that shows every positive point of ``panels``: the largest such x rounded
    up to an integer, at least ``minimum``."""
    sel = df[df["panel"].isin(list(panels)) & (df["y"] > 0)]
    return float(max(minimum, np.ceil(sel["x"].max()))) if len(sel) else float(minimum)


def legend_above(ax, **kw):
    """The legend above the axes (outside the data), left-aligned, one entry per row."""
    return ax.legend(
        loc="lower left", bbox_to_anchor=(0.0, 1.01), borderaxespad=0.0, handlelength=2.2, **kw
    )


def mark_isotropic_centre(ax) -> None:
    """A thin grey vertical line at s = 0 (the centre of every isotropic P_s)."""
    ax.axvline(0.0, color="0.6", linewidth=0.5, linestyle="-", zorder=0)


def _plot_inset(ins, df: pd.DataFrame) -> None:
    r"""The inset of fig. 1: the frame's force-component panels (``P_x``; away from
    isotropy ``P_fx`` and ``P_fy``, :func:`force_curves`), DEM solid with band, theory in its
    mode's line style; one component: coloured as the main graph (theory by mode); two: one
    colour per component, with a legend."""
    aniso = bool(df.attrs.get("anisotropic"))
    panel = {c: inset_panel(c, aniso) for c in ("x", "y")}
    comps = [c for c in ("x", "y") if (df["panel"] == panel[c]).any()]
    several = len(comps) > 1
    colour = {"x": colors(1)[0], "y": colors(3)[2]}
    for c in comps:
        _dem_band(
            ins, _curve(df, panel[c], "DEM"), colour[c], f"$P_{c}$" if several else None, log=True
        )
        _theory_lines(
            ins, df, panel[c], colour[c] if several else mode_color, log=True, labels=False
        )
    ins.set_yscale("log")
    ins.set_xlim(0, x_extent(df, [panel[c] for c in comps]))
    log_ylim(ins)  # every plotted point
    _inset_ticks(ins)
    unit = r"\langle f\rangle" if df.attrs.get("anisotropic") else r"\langle f_x\rangle"
    ins.set_xlabel(r",\ ".join(rf"$f_{c}/{unit}$" for c in comps), fontsize=6, labelpad=1)
    ins.set_ylabel(r"$P_x,\ P_y$" if several else r"$P_x(f_x)$", fontsize=6, labelpad=1)
    if several:
        ins.legend(loc="upper right", fontsize=5.5, handlelength=1.2, borderaxespad=0.2)


def plot_force_distribution(ax, df: pd.DataFrame, xmax: float | None = None):
    r"""Fig. 1 on ``ax``: semilogarithmic :math:`P_f(f)`, inset :math:`P_x(f_x)` (and
    :math:`P_y(f_y)` away from isotropy: :func:`_plot_inset`); returns the inset. Both axes
    show every plotted point (:func:`x_extent`, :func:`log_ylim`; ``xmax`` overrides the x
    limit of the main graph); the legend sits above the axes; a theory curve hidden under
    another says so (:func:`_say_coinciding`)."""
    c = colors(2)
    _dem_band(ax, _curve(df, "P_f", "DEM"), c[0], "DEM", log=True)
    lines = _theory_lines(ax, df, "P_f", mode_color, log=True)
    ax.set_yscale("log")
    ax.set_xlim(0, xmax if xmax is not None else x_extent(df, ["P_f"]))
    log_ylim(ax)
    _say_coinciding(ax, lines)
    ax.set_xlabel(r"$f/\langle f\rangle$")
    ax.set_ylabel(r"$P_f(f)$")
    legend_above(ax)
    return add_inset(ax, lambda ins: _plot_inset(ins, df))


def _inset_ticks(ins) -> None:
    """Few, small tick labels on an inset: three x ticks, every other decade on y."""
    from matplotlib.ticker import LogLocator, MaxNLocator, NullFormatter

    ins.xaxis.set_major_locator(MaxNLocator(nbins=3, integer=True))
    ins.yaxis.set_major_locator(LogLocator(base=100.0, numticks=6))
    ins.yaxis.set_minor_locator(LogLocator(base=10.0, subs=(1.0,), numticks=12))
    ins.yaxis.set_minor_formatter(NullFormatter())
    ins.tick_params(labelsize=5.5, length=2, pad=1)


def plot_shear_ratio(ax, df: pd.DataFrame):
    r"""Fig. 3 on ``ax``: :math:`P_s(s)`, DEM solid with band, theory in its mode's style;
    the legend above the axes; a theory curve hidden under another says so."""
    c = colors(2)
    _dem_band(ax, _curve(df, "P_s", "DEM"), c[0], "DEM")
    lines = _theory_lines(ax, df, "P_s", mode_color)
    if df.attrs.get("anisotropic"):
        mark_isotropic_centre(ax)
    ax.set_xlim(-1, 1)
    ax.set_xticks([-1.0, -0.5, 0.0, 0.5, 1.0])  # labels that do not run together
    ax.set_ylim(bottom=0)
    _say_coinciding(ax, lines)
    ax.set_xlabel(r"$s = (w_x - w_y)/t$")
    ax.set_ylabel(r"$P_s(s)$")
    legend_above(ax)


def _fit_label(entry, symbol: str) -> str:
    """The legend's free fit: ``entry`` an :class:`edwards.formats.fits_json.Estimate` or None."""
    if entry is None or entry.value is None:
        return f"free {symbol}: not fitted"
    ci = entry.ci95
    txt = f"free {symbol} = {entry.value:.3f}"
    if ci:
        txt += f" [{ci[0]:.3f}, {ci[1]:.3f}]"
    return txt


def s_moments_label(grains: pd.DataFrame, z: int) -> str:
    """Legend text of one population in fig. 4 away from isotropy: mean and standard
    deviation of s of the interior non-rattlers with that Z."""
    g = _nonrattlers(grains)
    s = g.loc[g["z"].to_numpy() == z, "s"].to_numpy(np.float64)
    s = s[np.isfinite(s)]
    if s.size == 0:
        return f"DEM, Z = {z}: no grains"
    return f"DEM, Z = {z}; <s> = {s.mean():.3f}, sd = {s.std():.3f}"


#: Figs. 4 and 5 at the paper's column width: legend and label font size (pt, at least 7 to be
#: read in print), and the marker that tells each theory-by-Z mode apart beyond its dash
#: pattern (open markers every few points, so the line stays visible under them).
BY_Z_FONT = 7.0
BY_Z_MARKERS = {"separable_by_z": "o", "full_by_z": "^"}
#: Short legend texts of the theory by Z (the registry's labels name the mode at length).
BY_Z_LEGEND = {"separable_by_z": "eq. (4) per population", "full_by_z": "full fixed point"}


def _by_z_theory_style(mode: str, color) -> dict:
    """Line and marker of a theory-by-Z curve in figs. 4 and 5: the registry's dash pattern
    and an open marker of its own (:data:`BY_Z_MARKERS`)."""
    return dict(
        color=color,
        linestyle=_modes.MODES[mode].linestyle,
        linewidth=0.9,
        marker=BY_Z_MARKERS.get(mode, "s"),
        markersize=3.0,
        markevery=(1, 4),
        markerfacecolor="none",
        markeredgewidth=0.6,
        zorder=3.5,
    )


def plot_by_z(
    ax,
    df: pd.DataFrame,
    labels: Mapping[int, str],
    xlabel: str,
    ylabel: str,
    label_x: float,
    fit_label: str | None = None,
) -> None:
    r"""Figs. 4 and 5 on ``ax``, for either loading: per Z (stacked; each curve's zero a thin
    grey line, its shift written beside its ``Z = ..`` label) the DEM solid with band (legend
    ``labels[z]``), the paper's form dashed (``fit``) and its sd reading (``fit_sd``) dotted
    in black on top of everything (it lies on the other curves at Z = 4 and 5), the theory by
    coordination number in the population's colour with its mode's dash pattern and marker;
    then the loading's Z = 4 theory on the Z = 4 panel (away from isotropy; one separate
    colour, style and legend of its mode). Two legends at :data:`BY_Z_FONT` pt: above the
    axes the paper's comparison (``fit_label``: the legend of the paper's form), below them
    the theory by Z, titled as beyond the paper."""
    c = colors(len(Z_VALUES) + 2)  # the last: the Z = 4 theory of the loading
    for k, z in enumerate(Z_VALUES):
        panel = f"Z={z}"
        dem, fit, sd = (_curve(df, panel, n) for n in ("DEM", "fit", "fit_sd"))
        _dem_band(ax, dem, c[k], labels.get(z, f"DEM, Z = {z}"))
        if len(fit):
            ax.plot(
                fit["x"],
                fit["y"] + fit["offset"],
                color=c[k],
                linestyle="--",
                linewidth=1.0,
                zorder=4,
            )
        if len(sd):
            ax.plot(
                sd["x"],
                sd["y"] + sd["offset"],
                color="black",
                linestyle=":",
                linewidth=1.0,
                zorder=5,
            )
        for mode in BY_Z_DRAWN:
            th = _curve(df, panel, f"theory {mode}")
            if len(th):
                ax.plot(th["x"], th["y"] + th["offset"], **_by_z_theory_style(mode, c[k]))
        off = float(dem["offset"].iloc[0]) if len(dem) else 0.0
        ref = fit if len(fit) else dem  # the label sits above the paper's form
        top = float(np.nanmax(ref["y"])) if len(ref) else 1.0
        ax.axhline(off, color="0.8", linewidth=0.4, zorder=0)
        shift = f" (+{off:.2f})" if off else ""
        ax.text(
            label_x, off + 0.3 * max(top, 1e-9), f"Z = {z}{shift}", color=c[k], fontsize=BY_Z_FONT
        )
    _theory_lines(ax, df, f"Z={paper.Z_THEORY}", c[-1], skip=BY_Z_DRAWN)
    if fit_label and (df["curve"] == "fit").any():
        ax.plot([], [], color="0.25", label=fit_label, linestyle="--", linewidth=1.0)
    if (df["curve"] == "fit_sd").any():
        ax.plot(
            [],
            [],
            color="black",
            linestyle=":",
            linewidth=1.0,
            label="fit: standard deviation of s = 1/Z (dotted)",
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0)
    paper_legend = ax.legend(
        loc="lower left",
        bbox_to_anchor=(0.0, 1.01),
        fontsize=BY_Z_FONT,
        handlelength=2.6,
        borderaxespad=0.0,
    )
    beyond = [
        ax.plot([], [], **{**_by_z_theory_style(mode, "0.25"), "markevery": None})[0]
        for mode in BY_Z_DRAWN
        if (df["curve"] == f"theory {mode}").any()
    ]
    if beyond:
        names = [
            BY_Z_LEGEND.get(m, _modes.MODES[m].label)
            for m in BY_Z_DRAWN
            if (df["curve"] == f"theory {m}").any()
        ]
        ax.figure.legend(
            beyond,
            names,
            loc="outside lower left",
            ncols=2,
            fontsize=BY_Z_FONT,
            title_fontsize=BY_Z_FONT,
            handlelength=2.6,
            alignment="left",
            title="beyond the paper: the theory by Z (in each population's colour)",
        )
    assert ax.get_legend() is paper_legend


def _fit_labels(fits: Mapping, symbol: str) -> dict[int, str]:
    return {z: f"DEM, Z = {z}; {_fit_label(fits.get(str(z)), symbol)}" for z in Z_VALUES}


def plot_shear_ratio_by_z(
    ax, df: pd.DataFrame, sigma_fits: Mapping, grains: pd.DataFrame | None = None
):
    r"""Fig. 4 on ``ax``: :math:`P_s(s)` per Z, shifted, with :math:`\sigma = 1/Z` dashed and
    the legend's free :math:`\sigma` (``sigma_fits``: {population: Estimate},
    :meth:`edwards.formats.fits_json.DemFits.estimates` of ``"sigma"``). Away from
    isotropy (the frame's ``attrs``, :func:`shear_curves_by_z`) the legend gives each
    population's mean and standard deviation of s instead (``grains``: the grains table) and
    a grey line marks s = 0."""
    aniso = bool(df.attrs.get("anisotropic"))
    if aniso and grains is None:
        raise ValueError(
            "fig. 4 away from isotropy: the grains table is needed for the legend's moments of s"
        )
    labels = (
        {z: s_moments_label(grains, z) for z in Z_VALUES}
        if aniso
        else _fit_labels(sigma_fits, r"$\sigma$")
    )
    plot_by_z(
        ax,
        df,
        labels,
        r"$s$",
        r"$P_s(s)$ + shift",
        -0.95,
        r"fit $\propto\cos(\pi s/2)e^{-s^2/2\sigma^2}$ (normalised), $\sigma = 1/Z$ "
        r"(dashed)",
    )
    if aniso:
        mark_isotropic_centre(ax)
    ax.set_xlim(-1, 1)
    ax.set_xticks([-1.0, -0.5, 0.0, 0.5, 1.0])


def plot_hydrostatic_load_by_z(ax, df: pd.DataFrame, beta_fits: Mapping):
    r"""Fig. 5 on ``ax``: :math:`P_t(t)` per Z, shifted, with :math:`\beta = 2Z - 4` dashed
    (for either loading) and the legend's free :math:`\beta` (``beta_fits``: {population:
    Estimate}, :meth:`edwards.formats.fits_json.DemFits.estimates` of ``"beta"``)."""
    plot_by_z(
        ax,
        df,
        _fit_labels(beta_fits, r"$\beta$"),
        r"$t/\langle t\rangle_Z$",
        r"$P_t(t)$ + shift",
        2.6,
        r"fit $\propto t^{\beta-1}e^{-\beta t}$ (normalised), $\beta = 2Z-4$ (dashed)",
    )
    ax.set_xlim(0, float(ensemble.PT_BINS[-1]))


def plot_force_network(ax, net: Mapping):
    """Fig. 2 on ``ax``: grains as discs, contacts as lines of width ∝ force, boundary shaded."""
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.patches import Rectangle

    c = colors(4)
    x0, x1, y0, y1 = net["window"]
    wx0, wx1, wy0, wy1 = net["walls"]
    bl = net["boundary"]
    # drawn over the grains (translucent) so the discarded layer stays visible
    shade = dict(facecolor=c[1], alpha=0.35, edgecolor="none", zorder=2.5)
    # the discarded layer: within bl of any wall (drawn over the whole cell, clipped by limits)
    ax.add_patch(
        Rectangle(
            (wx0, wy0),
            bl,
            wy1 - wy0,
            **shade,
            label="discarded boundary layer "
            f"({net['boundary'] / net['mean_diameter']:g} mean diameters)",
        )
    )
    ax.add_patch(Rectangle((wx1 - bl, wy0), bl, wy1 - wy0, **shade))
    ax.add_patch(Rectangle((wx0 + bl, wy0), wx1 - wx0 - 2 * bl, bl, **shade))
    ax.add_patch(Rectangle((wx0 + bl, wy1 - bl), wx1 - wx0 - 2 * bl, bl, **shade))
    ax.add_patch(
        Rectangle(
            (wx0 + bl, wy0 + bl),
            wx1 - wx0 - 2 * bl,
            wy1 - wy0 - 2 * bl,
            facecolor="none",
            edgecolor=c[1],
            linestyle="--",
            linewidth=0.8,
            zorder=2.6,
        )
    )
    g = net["grains"]
    face = np.where(
        g["rattler"].to_numpy(bool)[:, None],
        np.array([[1.0, 1.0, 1.0, 1.0]]),
        np.array([[0.85, 0.85, 0.85, 1.0]]),
    )
    ax.add_collection(
        EllipseCollection(
            2 * g["r"].to_numpy(),
            2 * g["r"].to_numpy(),
            np.zeros(len(g)),
            units="xy",
            offsets=g[["x", "y"]].to_numpy(),
            offset_transform=ax.transData,
            facecolors=face,
            edgecolors="0.45",
            linewidths=0.3,
            zorder=1,
        )
    )
    ct = net["contacts"]
    segs = np.stack([ct[["x0", "y0"]].to_numpy(), ct[["x1", "y1"]].to_numpy()], axis=1)
    ax.add_collection(
        LineCollection(
            segs, linewidths=ct["linewidth"].to_numpy(), colors="k", capstyle="round", zorder=2
        )
    )
    # the legend's sample at the mean force's width x 2 (the collection's first is arbitrary)
    ax.plot(
        [],
        [],
        color="k",
        linewidth=2 * LINE_WIDTH_PER_MEAN_FORCE,
        label="contact, line width ∝ force",
    )
    for xa, xb, ya, yb in (
        (wx0, wx0, wy0, wy1),
        (wx1, wx1, wy0, wy1),
        (wx0, wx1, wy0, wy0),
        (wx0, wx1, wy1, wy1),
    ):
        ax.plot([xa, xb], [ya, yb], color="k", linewidth=1.5, zorder=3)
    pad = 0.02 * (x1 - x0)
    ax.set_xlim(x0 - pad, x1)
    ax.set_ylim(y0 - pad, y1)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ (units of the smallest diameter)")
    ax.set_ylabel(r"$y$ (units of the smallest diameter)")
    legend_above(ax, fontsize=5.5)


# ----------------------------------------------------------------------------- output
def provenance(scene: str, scene_params: Mapping, **extra) -> dict:
    """What a figure records about how it was made: scene, its parameters, versions, commit."""
    from ..base.provenance import git_commit, versions

    return {
        "scene": scene,
        "scene_parameters": dict(scene_params),
        "versions": versions(),
        "git_commit": git_commit(),
        **extra,
    }


def save_figure(fig, pdf: str | Path, png: str | Path, *, title: str, provenance: Mapping) -> None:
    """Save ``fig`` as PDF and PNG with provenance in the file metadata.

    PDF: ``Title``, ``Subject`` (JSON of ``provenance``), ``Keywords``, ``Creator``. PNG: the same
    as text chunks ``Title``, ``Description`` and ``Software``.
    """
    info = json.dumps(provenance, sort_keys=True, default=str)
    creator = f"edwards {provenance.get('versions', {}).get('edwards', '')}".strip()
    with atomic_path(pdf) as tmp:
        fig.savefig(
            tmp,
            format="pdf",
            metadata={
                "Title": title,
                "Subject": info,
                "Creator": creator,
                "Keywords": "Metzger Donahue 2005; Edwards",
            },
        )
    with atomic_path(png) as tmp:
        fig.savefig(
            tmp,
            format="png",
            dpi=200,
            metadata={"Title": title, "Description": info, "Software": creator},
        )


def write_outputs(
    fig, data: pd.DataFrame, pdf, png, csv, *, title: str, provenance: Mapping
) -> None:
    """Save the figure (:func:`save_figure`) and its plotted data as CSV (``csv``)."""
    save_figure(fig, pdf, png, title=title, provenance=provenance)
    with atomic_path(csv) as tmp:
        data.to_csv(tmp, index=False, float_format="%.10g")
