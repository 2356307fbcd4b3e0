r"""The figure of the study across pressure (target ``pressure``).

:func:`figure_data` turns the study's result (:func:`edwards.studies.pressure.study`, as
stored in ``results/pressure/pressure.json``) into the tidy frame of exactly what is drawn
(columns of :data:`edwards.figures.plots.COLUMNS` plus ``z``, ``source``): panels sd(s) and
beta (maximum likelihood) per Z against :math:`\langle Z\rangle - 4` -- the DEM with its
95% interval (``yerr`` the half width), the FNE's mean (``yerr`` the member sd), ``full_by_z``,
``dem_p_by_z``, the analytic centre of the same polytopes (``centre``), the DEM of another
packing protocol or size at the same pressure (``variant``) and the paper's 1/Z and 2Z - 4
(drawn at x = 0) -- the panel :math:`\langle Z\rangle - 4` against p with the fitted power
law (source ``fit``), and the network's freedom against p: the ensemble's contact force sd
over its mean (``freedom``) and the null-space dimension per non-rattler k/N
(``k_per_grain``). :func:`plot` draws that frame.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..figures import plots
from .pressure import DEFAULT_VARIANT

PANELS = (
    ("sd_s", "sd(s)"),
    ("beta", "β (mle)"),
    ("dZ", "<Z> − 4"),
    ("freedom", "the network's freedom"),
)
SOURCES = ("dem", "fne", "centre", "variant", "full_by_z", "dem_p_by_z", "paper")


def _row(panel, source, z, x, y, yerr=np.nan):
    return {
        "panel": panel,
        "curve": f"{source} Z={z}" if z is not None else source,
        "x": x,
        "y": y,
        "yerr": yerr,
        "offset": 0.0,
        "z": z,
        "source": source,
    }


def figure_data(result: Mapping) -> pd.DataFrame:
    """The plotted points (module docstring); None values become NaN."""
    out = []
    for r in result["records"]:
        q, z, x = r["quantity"], r["z"], r["dZ"]
        lo, hi = r["dem_lo"], r["dem_hi"]
        half = 0.5 * (hi - lo) if lo is not None and hi is not None else np.nan
        if r.get("variant", DEFAULT_VARIANT) != DEFAULT_VARIANT:
            out.append(_row(q, "variant", z, x, r["dem"], half))
            continue
        out.append(_row(q, "dem", z, x, r["dem"], half))
        out.append(_row(q, "fne", z, x, r["fne_mean"], r["fne_sd"]))
        out.append(_row(q, "centre", z, x, r.get("centre")))
        for m in ("full_by_z", "dem_p_by_z"):
            out.append(_row(q, m, z, x, r[m]))
    for q, z in sorted({(r["quantity"], r["z"]) for r in result["records"]}):
        paper_v = next(r["paper"] for r in result["records"] if (r["quantity"], r["z"]) == (q, z))
        out.append(_row(q, "paper", z, 0.0, paper_v))
    main = [s for s in result["pressures"] if s.get("variant", DEFAULT_VARIANT) == DEFAULT_VARIANT]
    for s in main:
        out.append(_row("dZ", "dem", None, s["pressure"], s["dZ"]))
        out.append(_row("freedom", "freedom", None, s["pressure"], s["contact_sd_over_mean"]))
        out.append(_row("freedom", "k_per_grain", None, s["pressure"], s.get("k_per_grain")))
    f = result["power_law"]
    ps = np.array([s["pressure"] for s in main], float)
    for p in np.geomspace(ps.min() / 2, ps.max() * 2, 30):
        out.append(_row("dZ", "fit", None, p, f["A"] * p ** f["a"]))
    return pd.DataFrame(out).astype({"y": float, "yerr": float})


_STYLE = {
    "dem": dict(marker="o", ls="-"),
    "fne": dict(marker="s", ls="none", mfc="white"),
    "centre": dict(marker="x", ls="none"),
    "variant": dict(marker="D", ls="none", mfc="white"),
    "full_by_z": dict(marker="none", ls="--"),
    "dem_p_by_z": dict(marker="none", ls=":"),
    "paper": dict(marker="*", ls="none", ms=9),
}


def plot(fig, data: pd.DataFrame, result: Mapping) -> None:
    """Draw :func:`figure_data` on ``fig``: three panels in a row, colour = Z, style = source."""
    axes = fig.subplots(1, len(PANELS))
    zs = sorted({int(z) for z in data["z"].dropna()})
    for ax, (panel, label) in zip(axes[:2], PANELS[:2]):
        d = data[data["panel"] == panel]
        for i, z in enumerate(zs):
            for src in SOURCES:
                g = d[(d["z"] == z) & (d["source"] == src)].sort_values("x")
                if g.empty or not np.isfinite(g["y"]).any():
                    continue
                kw = dict(_STYLE[src])
                lab = f"Z = {z}" if src == "dem" else None
                if src in ("dem", "fne", "variant"):
                    ax.errorbar(
                        g["x"],
                        g["y"],
                        yerr=g["yerr"],
                        color=f"C{i}",
                        ms=4,
                        capsize=2,
                        label=lab,
                        **kw,
                    )
                else:
                    ax.plot(g["x"], g["y"], color=f"C{i}", **kw)
        ax.set_xlabel("<Z> − 4")
        ax.set_ylabel(label)
    ax = axes[2]
    d = data[data["panel"] == "dZ"]
    pts, fit = d[d["source"] == "dem"], d[d["source"] == "fit"]
    f = result["power_law"]
    ax.plot(pts["x"], pts["y"], "o", color="k")
    ax.plot(
        fit["x"],
        fit["y"],
        "-",
        color="C3",
        label=f"a = {f['a']:.3f} [{f['a_ci'][0]:.3f}, {f['a_ci'][1]:.3f}]",
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("p")
    ax.set_ylabel("<Z> − 4")
    ax.legend(fontsize=7)
    _freedom_panel(axes[3], data[data["panel"] == "freedom"])
    axes[0].legend(fontsize=7)
    fig.suptitle(
        "DEM (filled circles, 95% intervals), FNE (open squares, ± member sd), analytic "
        "centre (×), variants: another protocol or size (open diamonds), full_by_z "
        "(dashed), dem_p_by_z (dotted), paper 1/Z and 2Z − 4 (stars at 0)",
        fontsize=8,
    )


def _freedom_panel(ax, d: pd.DataFrame) -> None:
    """The network's freedom against p: contact force sd / mean and k / N."""
    for src, style, label in (
        ("freedom", "o-", "contact force sd / mean (FNE)"),
        ("k_per_grain", "s--", "k / N (null-space dimension per non-rattler)"),
    ):
        g = d[d["source"] == src].sort_values("x")
        if np.isfinite(g["y"]).any():
            ax.plot(g["x"], g["y"], style, color="k" if src == "freedom" else "C7", label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("p")
    ax.set_ylabel("the network's freedom")
    ax.legend(fontsize=7)


def new_pressure_figure():
    """A styled figure sized for :data:`PANELS` (no pyplot state)."""
    fig, ax = plots.new_figure(width=4.0 * len(PANELS), height=3.8)
    fig.delaxes(ax)
    return fig
