r"""The paper's figures for an anisotropic state: data and drawing that differ from the
isotropic ones (:mod:`edwards.figures`), used only when :func:`scene_anisotropic` says so.

The decision comes from the data and the configuration, never from the scene's name
(:func:`edwards.scene.is_anisotropic`, the one predicate): a scene is anisotropic when the
loading the figures compare with has a target :math:`\langle w_x\rangle/\langle w_y\rangle
\ne 1` (the theory file's ``ratio_target``) or the scene's DEM stress state has
:math:`\sigma_{xx}/\sigma_{yy} \ne 1` (scene key ``stress_ratio``); before any data exist
(which inputs a figure rule needs) the workflow asks :attr:`edwards.scene.Scene.anisotropic`.
An isotropic scene keeps today's figures exactly.

What changes away from isotropy:

- fig. 1: the inset shows :math:`P_x(f_x)` **and** :math:`P_y(f_y)`, DEM and theory, both
  in units of the mean contact force :math:`\langle f\rangle` (the unit of the main graph),
  so that the loading's anisotropy shows as two different widths
  (:func:`force_curves_xy`). The theory's :math:`P_y` is the file's own when it stores one
  (``P_y`` on ``fy_edges``), otherwise derived from its joint density
  :math:`P_{f\theta}` (:func:`theory_component_density`);
- figs. 3-5: a thin line marks :math:`s = 0` (the isotropic centre); figs. 4 and 5 draw the
  theory (its fabric is that of the Z = 4 grains) on the Z = 4 panel, and fig. 4 leaves out
  the paper's centred form :math:`\sigma = 1/Z` (an isotropic law), labelling each
  population by its mean and standard deviation of s instead.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from . import stats
from .scene import is_anisotropic, stress_ratio

#: Sub-cells per side of one (f, folded angle) cell when a force component's density is
#: derived from :math:`P_{f\theta}` (density assumed uniform within a cell).
SUBCELLS = 24


def scene_anisotropic(theories: Mapping, scene: Mapping) -> bool:
    """:func:`edwards.scene.is_anisotropic` of a figure's theories ({mode: TransportResult},
    the figure loading's ``ratio_target``) and the scene's ``stress_ratio``."""
    return is_anisotropic(*(getattr(r, "ratio_target", None) for r in theories.values()),
                          stress_ratio(scene) if isinstance(scene, Mapping) else None)


def theory_component_density(result, component: str) -> tuple[np.ndarray, np.ndarray]:
    r"""Density of the force component ``"x"`` (:math:`f|\cos\theta|`) or ``"y"``
    (:math:`f|\sin\theta|`) of a theory solution, in units of :math:`\langle f\rangle`:
    ``(density (n_x,), edges (n_x+1,))`` on the file's ``fx_edges``.

    ``x``: the file's ``P_x``. ``y``: the file's ``P_y`` if it has one, else derived from
    ``P_ftheta`` (n_f, n_phi) (density per unit f per radian of the full angle, folded bin
    mass / (4 dphi df)): each cell's mass spread uniformly over :data:`SUBCELLS` x
    :data:`SUBCELLS` points and histogrammed as :math:`f \sin\phi`. Normalised like
    ``P_x``: total weight 1, mass beyond the grid omitted.
    """
    if component == "x":
        return np.asarray(result.P_x, float), np.asarray(result.fx_edges, float)
    if component != "y":
        raise ValueError(f"component = {component!r}: need 'x' or 'y'")
    if getattr(result, "P_y", None) is not None:
        edges = getattr(result, "fy_edges", None)
        return np.asarray(result.P_y, float), np.asarray(
            result.fx_edges if edges is None else edges, float)
    return derived_component_density(result.P_ftheta, result.f_edges, result.phi_edges,
                                     result.fx_edges, np.sin)


def derived_component_density(P_ftheta, f_edges, phi_edges, edges, trig) -> tuple[np.ndarray,
                                                                                  np.ndarray]:
    r"""Density of :math:`f\,\mathrm{trig}(\phi)` from the folded joint density ``P_ftheta``
    (n_f, n_phi) on ``f_edges`` (n_f+1,), ``phi_edges`` (n_phi+1,) (radians in
    [0, pi/2]), histogrammed on ``edges``; ``trig``: ``np.cos`` (x) or ``np.sin`` (y)."""
    P = np.asarray(P_ftheta, float)
    fe, pe, e = (np.asarray(a, float) for a in (f_edges, phi_edges, edges))
    mass = 4.0 * np.outer(np.diff(fe), np.diff(pe)) * P            # folded bin masses
    u = (np.arange(SUBCELLS) + 0.5) / SUBCELLS
    f = (fe[:-1, None] + np.diff(fe)[:, None] * u[None, :]).ravel()
    phi = (pe[:-1, None] + np.diff(pe)[:, None] * u[None, :]).ravel()
    comp = f[:, None] * trig(phi)[None, :]
    w = np.repeat(np.repeat(mass, SUBCELLS, axis=0), SUBCELLS, axis=1) / SUBCELLS ** 2
    h, _ = np.histogram(comp.ravel(), bins=e, weights=w.ravel())
    return h / np.diff(e), e


def _frame(panel, curve, x, y, yerr=None, offset=0.0) -> pd.DataFrame:
    from .figures import _frame as frame

    return frame(panel, curve, x, y, yerr, offset)


def force_curves_xy(grains: pd.DataFrame, contacts: pd.DataFrame, theories: Mapping, *,
                    n_resample: int, seed: int) -> pd.DataFrame:
    r"""Fig. 1 data away from isotropy: panel ``"P_f"`` as :func:`edwards.figures.force_curves`,
    panels ``"P_x"`` and ``"P_y"`` with :math:`f_x/\langle f\rangle` and
    :math:`f_y/\langle f\rangle` (the same mean contact force as the main graph), curves
    ``"DEM"`` (unique force-bearing contact rows, band by resampling packings or rows) and
    ``"theory <mode>"`` (:func:`theory_component_density`)."""
    from .figures import _theory_curves, centers

    d = stats.distributions(grains, contacts, n_resample=n_resample, seed=seed)
    out = [_frame("P_f", "DEM", d["P_f"]["centers"], d["P_f"]["density"], d["P_f"]["stderr"])]
    cs = contacts.loc[stats.force_rows(grains, contacts)]
    f = cs["force"].to_numpy(np.float64)
    mean_f = f.mean() if f.size and f.mean() > 0 else 1.0
    for comp in ("x", "y"):
        v = cs[f"f_{comp}"].to_numpy(np.float64) / mean_f
        c, p, e = stats.density_histogram(v, stats.PX_BINS, cs["seed"].to_numpy(),
                                          n_resample=n_resample, seed=seed)
        out.append(_frame(f"P_{comp}", "DEM", c, p, e))
    for name, th in _theory_curves(theories):
        out.append(_frame("P_f", name, centers(th.f_edges), th.P_f))
        for comp in ("x", "y"):
            dens, edges = theory_component_density(th, comp)
            out.append(_frame(f"P_{comp}", name, centers(edges), dens))
    return pd.concat(out, ignore_index=True)


def theory_on_z4(df: pd.DataFrame, theories: Mapping, column: str) -> pd.DataFrame:
    r"""Append the theory's :math:`P_s` (``column`` "s") or :math:`P_t` (``"t"``, t/<t>) as
    curves ``"theory <mode>"`` of panel ``"Z=4"`` of a by-Z frame (the theory's fabric is
    that of the Z = 4 grains), at that panel's offset."""
    from .figures import _theory_curves, centers

    z4 = df.loc[df["panel"] == "Z=4", "offset"]
    off = float(z4.iloc[0]) if len(z4) else 0.0
    extra = [_frame("Z=4", name, centers(th.s_edges if column == "s" else th.t_edges),
                    th.P_s if column == "s" else th.P_t, None, off)
             for name, th in _theory_curves(theories)]
    return pd.concat([df, *extra], ignore_index=True)


def drop_fits(df: pd.DataFrame) -> pd.DataFrame:
    """A by-Z frame without the paper's isotropic fit curves (``fit``, ``fit_sd``)."""
    return df.loc[~df["curve"].isin(("fit", "fit_sd"))].reset_index(drop=True)


def s_moments_label(grains: pd.DataFrame, z: int) -> str:
    """Legend text of one population in fig. 4 away from isotropy: mean and standard
    deviation of s of the interior non-rattlers with that Z."""
    g = grains.loc[~grains["rattler"].to_numpy(bool)]
    s = g.loc[g["z"].to_numpy() == z, "s"].to_numpy(np.float64)
    s = s[np.isfinite(s)]
    if s.size == 0:
        return f"DEM, Z = {z}: no grains"
    return f"DEM, Z = {z}; <s> = {s.mean():.3f}, sd = {s.std():.3f}"


# ----------------------------------------------------------------------------- plots
def plot_inset_xy(ins, df: pd.DataFrame, color_x, color_y, xmax: float = 5.0):
    r"""The inset of fig. 1 away from isotropy: :math:`P_x` and :math:`P_y` (DEM solid with
    band, theory in the style of its mode), forces in units of :math:`\langle f\rangle`."""
    from .figures import _curve, _dem_band, _theory_lines

    for comp, color in (("x", color_x), ("y", color_y)):
        _dem_band(ins, _curve(df, f"P_{comp}", "DEM"), color, f"$P_{comp}$", log=True)
        _theory_lines(ins, df, f"P_{comp}", color, log=True, labels=False)
    ins.set_yscale("log")
    ins.set_xlim(0, xmax)
    ins.set_ylim(1e-3, 3.0)
    ins.set_xlabel(r"$f_x/\langle f\rangle,\ f_y/\langle f\rangle$", fontsize=6, labelpad=1)
    ins.set_ylabel(r"$P_x,\ P_y$", fontsize=6, labelpad=1)
    ins.tick_params(labelsize=5.5, length=2, pad=1)
    ins.legend(loc="upper right", fontsize=5.5, handlelength=1.2, borderaxespad=0.2)


def legend_side(curve: pd.DataFrame) -> str:
    """Legend corner of fig. 3 away from isotropy: the side opposite to the DEM's mean of s
    (``curve``: its frame rows, density ``y`` on bin centres ``x``)."""
    y = curve["y"].to_numpy(float)
    mean = float(np.sum(curve["x"].to_numpy(float) * y) / np.sum(y)) if y.sum() > 0 else 0.0
    return "upper left" if mean > 0 else "upper right"


def mark_isotropic_centre(ax) -> None:
    """A thin grey vertical line at s = 0 (the centre of every isotropic P_s)."""
    ax.axvline(0.0, color="0.6", linewidth=0.5, linestyle="-", zorder=0)


def plot_by_z(ax, df: pd.DataFrame, labels: Mapping[int, str], xlabel: str, ylabel: str,
              label_x: float, fit_label: str | None = None) -> None:
    r"""Figs. 4 and 5 away from isotropy on ``ax``: the DEM per Z (stacked, solid with band,
    legend ``labels[z]``), the frame's ``fit`` curves if any (dashed, legend ``fit_label``)
    and the theory's curves on the Z = 4 panel (style of each mode, one separate colour)."""
    from .figures import THEORY_STYLE, Z_VALUES, _curve, _dem_band, _theory_lines, colors

    c = colors(len(Z_VALUES) + 2)                 # the last (purple): the theory
    for k, z in enumerate(Z_VALUES):
        panel = f"Z={z}"
        dem, fit = _curve(df, panel, "DEM"), _curve(df, panel, "fit")
        _dem_band(ax, dem, c[k], labels.get(z, f"DEM, Z = {z}"))
        if len(fit):
            ax.plot(fit["x"], fit["y"] + fit["offset"], color=c[k], **THEORY_STYLE)
        off = float(dem["offset"].iloc[0]) if len(dem) else 0.0
        top = float(np.nanmax(dem["y"])) if len(dem) else 1.0
        ax.axhline(off, color="0.8", linewidth=0.4, zorder=0)
        ax.text(label_x, off + 0.1 * max(top, 1e-9), f"Z = {z}", color=c[k], fontsize=7)
    _theory_lines(ax, df, "Z=4", c[-1])
    if fit_label and (df["curve"] == "fit").any():
        ax.plot([], [], color="0.25", label=fit_label, **THEORY_STYLE)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), fontsize=5.5, handlelength=1.8,
              borderaxespad=0.0)
