r"""The speed-accuracy figure: error against time, one curve per knob (target ``tradeoff``).

:func:`error_vs_time_data` turns the rows of ``tradeoff.csv`` into the tidy frame of exactly
what is drawn (columns of :data:`edwards.figures.plots.COLUMNS` plus ``label``, ``reference``,
``base``, ``theory``): one panel per entry of :data:`PANELS`, one curve per knob, x the wall
time in minutes on one core, y the absolute error against the knob's reference raised to the
panel's floor. :func:`plot_error_vs_time` draws that frame; the rule writes it with
:func:`edwards.figures.plots.write_outputs` (PDF, PNG with provenance metadata, CSV).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..figures import plots

#: Panels of the figure: (DEM column, theory column, y label).
PANELS = (
    ("dsigma_4", "dsigma_theory", "|Δσ| (DEM: Z = 4; theory knobs: theory σ)"),
    ("dbeta_4", "dbeta_theory", "|Δβ| (DEM: Z = 4; theory knobs: theory β)"),
    ("l1_P_f", "l1_P_f", "L1 distance of P_f"),
)


def _floor(df: pd.DataFrame, dem_col: str, th_col: str) -> float:
    """Floor of a panel: errors far below the others (e.g. force tolerance 1e-6 vs 1e-9) and
    the references' zeros are drawn on it (1e-4 of the largest error, or a third of the
    smallest non-zero one)."""
    vals = []
    for _, r in df.iterrows():
        v = r.get(th_col if r["kind"] == "theory" else dem_col)
        if v is not None and np.isfinite(v) and abs(v) > 0:
            vals.append(abs(v))
    return max(min(vals) / 3.0, 1e-4 * max(vals)) if vals else 1e-4


def error_vs_time_data(df: pd.DataFrame, base: str) -> pd.DataFrame:
    """The plotted points: per panel and knob, x = minutes (DEM knobs: total single-core time
    of the setting, reused jobs counted in full; theory knobs: the theory job alone), y =
    max(|error|, floor), ``offset`` = the panel's floor (the dotted line)."""
    frames = []
    for dem_col, th_col, ylabel in PANELS:
        floor = _floor(df, dem_col, th_col)
        for knob, g in df.groupby("knob", sort=False):
            theory = g["kind"].iloc[0] == "theory"
            x = (g["time_theory_s"] if theory else g["time_total_s"]).to_numpy(float) / 60.0
            y = np.abs(g[th_col if theory else dem_col].to_numpy(float))
            y = np.where(np.isfinite(y) & (y > floor), y, floor)
            order = np.argsort(x, kind="stable")
            frames.append(
                pd.DataFrame(
                    {
                        "panel": ylabel,
                        "curve": knob,
                        "x": x[order],
                        "y": y[order],
                        "yerr": np.nan,
                        "offset": floor,
                        "label": g["short"].astype(str).to_numpy()[order],
                        "reference": g["reference"].to_numpy(bool)[order],
                        "base": (g["scene"] == base).to_numpy()[order],
                        "theory": theory,
                    }
                )
            )
    return pd.concat(frames, ignore_index=True)


def plot_error_vs_time(fig, data: pd.DataFrame) -> None:
    """Draw :func:`error_vs_time_data` on ``fig``: one log-log panel per :data:`PANELS` entry,
    a curve per knob (theory knobs dashed), references open, the base scene a star, the floor
    dotted; one legend below."""
    axes = fig.subplots(1, len(PANELS))
    for ax, (_, _, ylabel) in zip(axes, PANELS):
        panel = data[data["panel"] == ylabel]
        for i, (knob, g) in enumerate(panel.groupby("curve", sort=False)):
            theory = bool(g["theory"].iloc[0])
            x, y = g["x"].to_numpy(), g["y"].to_numpy()
            (line,) = ax.plot(
                x,
                y,
                "--" if theory else "-",
                marker="o",
                ms=4,
                color=f"C{i}",
                label=f"{knob} (x: theory only)" if theory else knob,
            )
            ref, b = g["reference"].to_numpy(bool), g["base"].to_numpy(bool)
            ax.plot(x[ref], y[ref], "o", mfc="white", color=line.get_color(), ms=7)
            for xi, yi, lab in zip(x, y, g["label"]):
                ax.annotate(
                    str(lab), (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points"
                )
            ax.plot(
                x[b], y[b], "*", color="k", ms=11, zorder=5, label="paper scene" if i == 0 else None
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (min, one core)")
        ax.set_ylabel(ylabel)
        if len(panel):
            ax.axhline(float(panel["offset"].iloc[0]), color="0.7", lw=0.8, ls=":")
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncol=max(len(labels), 1))
    fig.suptitle(
        "Error against the most expensive setting of each knob (open: reference; "
        "dotted: floor for zero or tiny errors; star: paper scene)",
        fontsize=9,
    )


def new_tradeoff_figure():
    """A styled figure sized for :data:`PANELS` (no pyplot state)."""
    fig, ax = plots.new_figure(width=4.2 * len(PANELS), height=4.3)
    fig.delaxes(ax)
    return fig
