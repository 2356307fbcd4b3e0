r"""The paper's figures for an anisotropic state: data and drawing that differ from the
isotropic ones (:mod:`edwards.figures.plots`), used only when :func:`scene_anisotropic` says so.

The decision comes from the data and the configuration, never from the scene's name
(:func:`edwards.pipeline.scene.is_anisotropic`, the one predicate): a scene is anisotropic when the
loading the figures compare with has a target :math:`\langle w_x\rangle/\langle w_y\rangle
\ne 1` (the theory file's ``ratio_target``) or the scene's DEM stress state has
:math:`\sigma_{xx}/\sigma_{yy} \ne 1` (scene key ``stress_ratio``); before any data exist
(which inputs a figure rule needs) the workflow asks :attr:`edwards.pipeline.scene.Scene.anisotropic`.
An isotropic scene keeps today's figures exactly.

Layering: this module builds on :mod:`edwards.figures.plots` (which never imports it); the helpers
the figures' own plots call away from isotropy (:func:`~edwards.figures.plots.plot_inset_xy`,
:func:`~edwards.figures.plots.legend_side`, :func:`~edwards.figures.plots.mark_isotropic_centre`) live
there, and the theory's force-component densities in :mod:`edwards.stats.distances` (shared with
the report, which draws nothing). Both are re-exported here.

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

from ..stats import ensemble
from ..stats.distances import (SUBCELLS, derived_component_density,  # noqa: F401  (re-exported)
                        theory_component_density)
from .plots import (THEORY_STYLE, Z_VALUES, _curve, _dem_band, _theory_curves,
                      _theory_lines, centers, colors)
from .plots import _frame as frame
from .plots import legend_side, mark_isotropic_centre, plot_inset_xy  # noqa: F401
from ..pipeline.scene import is_anisotropic, stress_ratio



def scene_anisotropic(theories: Mapping, scene: Mapping) -> bool:
    """:func:`edwards.pipeline.scene.is_anisotropic` of a figure's theories ({mode: TransportResult},
    the figure loading's ``ratio_target``) and the scene's ``stress_ratio``."""
    return is_anisotropic(*(getattr(r, "ratio_target", None) for r in theories.values()),
                          stress_ratio(scene) if isinstance(scene, Mapping) else None)


def _frame(panel, curve, x, y, yerr=None, offset=0.0) -> pd.DataFrame:
    return frame(panel, curve, x, y, yerr, offset)


def force_curves_xy(grains: pd.DataFrame, contacts: pd.DataFrame, theories: Mapping, *,
                    n_resample: int, seed: int) -> pd.DataFrame:
    r"""Fig. 1 data away from isotropy: panel ``"P_f"`` as :func:`edwards.figures.plots.force_curves`,
    panels ``"P_x"`` and ``"P_y"`` with :math:`f_x/\langle f\rangle` and
    :math:`f_y/\langle f\rangle` (the same mean contact force as the main graph), curves
    ``"DEM"`` (unique force-bearing contact rows, band by resampling packings or rows) and
    ``"theory <mode>"`` (:func:`theory_component_density`)."""

    d = ensemble.distributions(grains, contacts, n_resample=n_resample, seed=seed)
    out = [_frame("P_f", "DEM", d["P_f"]["centers"], d["P_f"]["density"], d["P_f"]["stderr"])]
    cs = contacts.loc[ensemble.force_rows(grains, contacts)]
    f = cs["force"].to_numpy(np.float64)
    mean_f = f.mean() if f.size and f.mean() > 0 else 1.0
    for comp in ("x", "y"):
        v = cs[f"f_{comp}"].to_numpy(np.float64) / mean_f
        c, p, e = ensemble.density_histogram(v, ensemble.PX_BINS, cs["seed"].to_numpy(),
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
def plot_by_z(ax, df: pd.DataFrame, labels: Mapping[int, str], xlabel: str, ylabel: str,
              label_x: float, fit_label: str | None = None) -> None:
    r"""Figs. 4 and 5 away from isotropy on ``ax``: the DEM per Z (stacked, solid with band,
    legend ``labels[z]``), the frame's ``fit`` curves if any (dashed, legend ``fit_label``)
    and the theory's curves on the Z = 4 panel (style of each mode, one separate colour)."""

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
