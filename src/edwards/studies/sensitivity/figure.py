"""Fig. 6 of the study: σ, sd of s and β against the minimum contact separation; see
:mod:`edwards.studies.sensitivity`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from .summary import PAPER_BETA, PAPER_SIGMA


PANELS = (
    ("sigma", "sigma_mle", r"$\sigma$ (Gaussian parameter)"),
    ("sd", "sigma_sd", r"sd of $s$"),
    ("beta", "beta_paper", r"$\beta$"),
)


def figure_frame(df: pd.DataFrame) -> pd.DataFrame:
    """The numbers fig. 6 plots, in the columns of :data:`edwards.figures.plots.COLUMNS`: per panel
    one point per solve, curve ``<closure>: hard-core`` for the synthetic fabrics (``x`` = the
    bound, deg) and ``<closure>: <fabric>`` for the others (``x`` = the RSA bound, or the DEM
    fabric's median minimum separation); ``yerr`` the bootstrap sd (NaN without); in the β
    panel also the estimators' range (curves ``...: estimators min`` / ``max``)."""
    from ...figures.plots import COLUMNS

    out = []
    for panel, col, _ in PANELS:
        for _, r in df.sort_values(["closure", "x_deg"], kind="mergesort").iterrows():
            curve = f"{r['closure']}: " + ("hard-core" if r["kind"] == "synthetic" else r["fabric"])
            out.append((panel, curve, r["x_deg"], r[col], r.get(f"boot_sd_{col}", np.nan), 0.0))
            if panel == "beta":
                out += [
                    (panel, f"{curve}: estimators {b}", r["x_deg"], r[f"beta_{b}"], np.nan, 0.0)
                    for b in ("min", "max")
                ]
    return pd.DataFrame(out, columns=list(COLUMNS))


#: Markers of the fabrics drawn as points: (marker, filled), by fabric name.
MARKERS = {"dem": ("o", True), "dem_mono_5": ("o", False), "dem_mono_10": ("s", False)}
#: Horizontal offset (deg) between the closures' points at the same abscissa (readability only;
#: the CSV keeps the true abscissae).
DODGE_DEG = 0.35


def _marker(fabric: str) -> tuple[str, bool]:
    if fabric in MARKERS:
        return MARKERS[fabric]
    return ("D", False) if fabric.startswith("dem_mono") else ("^", True)


def _legend(fig, closures: Sequence[str], cols: Mapping, fabrics: Sequence[str]) -> None:
    from matplotlib.lines import Line2D

    h = [
        Line2D([], [], color=cols[c], linestyle="--", marker=".", label=f"{c}, hard-core")
        for c in closures
    ]
    for f in fabrics:
        m, filled = _marker(f)
        h.append(
            Line2D(
                [],
                [],
                color="0.3",
                marker=m,
                mfc="0.3" if filled else "none",
                linestyle="none",
                markersize=4,
                label=f,
            )
        )
    h += [
        Line2D([], [], color="k", linestyle=":", label="paper"),
        Line2D([], [], color="0.5", linestyle="-.", label="DEM Z = 4"),
    ]
    fig.legend(handles=h, loc="outside lower center", ncol=3, fontsize=5.5)


def plot_sensitivity(axes, df: pd.DataFrame, dem_ref: Mapping, beta_estimator: str) -> None:
    """Fig. 6 on three Axes (σ, sd of s, β) from sensitivity.csv rows ``df``: one dashed curve
    per closure over the synthetic hard-core fabrics, markers for the DEM-derived and the RSA
    fabrics (bootstrap sd as error bars; the closures' points dodged by :data:`DODGE_DEG`), the
    β estimators' range as a band (bars for the points), lines at the paper's values (σ = 1/4
    in both readings, β = 5) and at the DEM Z = 4 population's; legend below the panels."""
    from ...figures.plots import THEORY_STYLE, colors

    closures = list(df["closure"].unique())
    cols = dict(zip(closures, colors(8)))
    refs = {
        "sigma": (PAPER_SIGMA, dem_ref["sigma"]),
        "sd": (PAPER_SIGMA, dem_ref["sd"]),
        "beta": (PAPER_BETA, dem_ref["beta"]),
    }
    points = df[df["kind"] != "synthetic"]
    for ax, (panel, col, ylabel) in zip(axes, PANELS):
        for k, (closure, g) in enumerate(df.groupby("closure", sort=False)):
            c = cols[closure]
            syn = g[g["kind"] == "synthetic"].sort_values("x_deg")
            ax.plot(syn["x_deg"], syn[col], color=c, marker=".", **THEORY_STYLE)
            if panel == "beta":
                ax.fill_between(
                    syn["x_deg"], syn["beta_min"], syn["beta_max"], color=c, alpha=0.15, linewidth=0
                )
            dx = (k - (len(closures) - 1) / 2) * DODGE_DEG
            for _, r in g[g["kind"] != "synthetic"].iterrows():
                m, filled = _marker(r["fabric"])
                ax.errorbar(
                    r["x_deg"] + dx,
                    r[col],
                    yerr=r.get(f"boot_sd_{col}"),
                    color=c,
                    marker=m,
                    mfc=c if filled else "none",
                    markersize=4,
                    linestyle="none",
                    capsize=1.5,
                    elinewidth=0.6,
                )
                if panel == "beta":
                    ax.vlines(
                        r["x_deg"] + dx,
                        r["beta_min"],
                        r["beta_max"],
                        color=c,
                        alpha=0.3,
                        linewidth=2.5,
                    )
        paper, dem = refs[panel]
        ax.axhline(paper, color="k", linestyle=":", linewidth=0.8)
        ax.axhline(dem, color="0.5", linestyle="-.", linewidth=0.8)
        ax.set_ylabel(ylabel)
    notes = (
        "paper's σ = 1/4 as the Gaussian parameter",
        "paper's σ = 1/4 read as the sd of s",
        f"β by {beta_estimator}; band and bars: range of all estimators",
    )
    for ax, text, y, va in zip(axes, notes, (0.03, 0.03, 0.97), ("bottom", "bottom", "top")):
        ax.text(0.02, y, text, transform=ax.transAxes, ha="left", va=va, fontsize=5.5)
    axes[-1].set_xlabel("min. contact separation (deg; DEM fabrics: median)", fontsize=7)
    _legend(axes[0].figure, closures, cols, list(dict.fromkeys(points["fabric"])))
