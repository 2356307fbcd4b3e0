r"""The figure of "Which part of Edwards' construction fails" (:mod:`edwards.report.fne`):
:math:`\beta` (the headline estimator, :data:`edwards.stats.headline.HEADLINE`) and sd(s)
against Z. The DEM with its bootstrap 95%
intervals; the force network ensemble (the flat measure on the packings' own networks) with its
Monte Carlo error; every theory-by-Z mode (the flat measure inside the single-grain closure);
the paper's :math:`2Z - 4` and :math:`1/Z`; and the flat single-grain measure's :math:`Z - 2`
(the flat measure of a Z-contact grain weights its load as :math:`t^{Z-3}\,dt`, eq. 5's form
with :math:`\beta = Z - 2`).

Input: the report's ``fit_parameters.json`` (its ``fne`` section). Output: PDF, PNG, CSV of
the plotted points.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..stats.headline import headline
from . import plots

TITLE = "Which part of Edwards' construction fails: beta and sd(s) by Z"
#: The caption of the HTML report (``snakemake --report``).
CAPTION = r"""**Which part of Edwards' construction fails.** Left: :math:`\beta` (the headline
estimator, maximum likelihood) against the coordination number Z; right: the
standard deviation of :math:`s`. Blue: the DEM with its bootstrap 95% intervals. Orange: the
force network ensemble, Edwards' flat measure on the packings' own contact networks with no
single-grain closure, with its Monte Carlo error. Dash-dotted: the theory by Z (the flat
measure inside the single-grain closure; ``dem_p_by_z`` a diagnostic). Dashed: the paper's
:math:`2Z - 4` and :math:`1/Z`; dotted: the flat single-grain measure's :math:`Z - 2`. The
numbers and the convergence are in ``report.md``, section "Which part of Edwards'
construction fails"."""
PANELS = (
    ("beta", r"$\beta$ (" + headline("beta") + ")", lambda z: 2 * z - 4, "2Z - 4"),
    ("sd_s", "sd(s)", lambda z: 1.0 / z, "1/Z"),
)


def frame(sec: Mapping) -> pd.DataFrame:
    """Tidy rows (panel, series, Z, value, lo, hi) of the section's rows."""
    out = []
    for r in sec["rows"]:
        q = r["quantity"]
        if q not in ("beta", "sd_s"):
            continue
        z, d = r["z"], r["dem"]
        ci = d.get("ci95") or [None, None]
        out.append((q, "DEM", z, d.get("value"), ci[0], ci[1]))
        f = r.get("fne") or {}
        if f.get("value") is not None:
            e = f.get("mc_error") or 0.0
            out.append((q, "FNE", z, f["value"], f["value"] - e, f["value"] + e))
        for m, t in r["theory"].items():
            if t.get("value") is not None:
                out.append((q, m, z, t["value"], None, None))
        out.append((q, "paper", z, r["paper"], None, None))
        if q == "beta":
            out.append((q, "flat single grain (Z - 2)", z, z - 2.0, None, None))
    return pd.DataFrame(out, columns=["panel", "series", "z", "value", "lo", "hi"])


def plot(axes, df: pd.DataFrame) -> None:
    """Draw the two panels on ``axes`` (two Axes)."""
    import seaborn as sns

    series = [s for s in dict.fromkeys(df["series"]) if s not in ("DEM", "FNE", "paper")]
    colours = dict(zip(["DEM", "FNE", *series], sns.color_palette(plots.PALETTE, 2 + len(series))))
    for ax, (q, label, _, paper) in zip(axes, PANELS):
        d = df[df["panel"] == q]
        for name, g in d.groupby("series", sort=False):
            g = g.sort_values("z")
            if name == "DEM":
                err = np.abs(np.vstack([g["value"] - g["lo"], g["hi"] - g["value"]]).astype(float))
                ax.errorbar(
                    g["z"],
                    g["value"],
                    yerr=err,
                    fmt="o-",
                    color=colours[name],
                    capsize=2,
                    label="DEM [95%]",
                    lw=1.2,
                    ms=3,
                )
            elif name == "FNE":
                ax.errorbar(
                    g["z"],
                    g["value"],
                    yerr=(g["hi"] - g["value"]).astype(float),
                    fmt="s-",
                    color=colours[name],
                    capsize=2,
                    ms=3,
                    lw=1.2,
                    label="FNE (own networks)",
                )
            elif name == "paper":
                ax.plot(g["z"], g["value"], "k--", lw=0.9, label=f"paper {paper}")
            else:
                ax.plot(
                    g["z"],
                    g["value"],
                    ":" if "flat" in name else "-.",
                    lw=0.9,
                    color=colours[name],
                    label=name,
                    marker="." if "flat" not in name else None,
                )
        ax.set_xticks(sorted(d["z"].unique()))
        ax.set_xlabel("Z")
        ax.set_ylabel(label)
        ax.legend(fontsize=5, frameon=False)


def render(fp: Mapping, scene: str, pdf, png, csv) -> pd.DataFrame:
    """Draw the figure of ``fp["fne"]`` and write PDF, PNG and CSV atomically."""
    sec = fp.get("fne")
    if not sec:
        raise ValueError(
            f"scene {scene!r}: fit_parameters.json has no 'fne' section (list the "
            f"mode fne in theory.modes)"
        )
    df = frame(sec)
    from matplotlib.figure import Figure

    plots.apply_style()
    fig = Figure(figsize=(2 * plots.COLUMN_WIDTH, plots.FIG_HEIGHT), layout="constrained")
    plot(fig.subplots(1, 2), df)
    plots.write_outputs(
        fig,
        df,
        pdf,
        png,
        csv,
        title=TITLE,
        provenance=plots.provenance(scene, {"fne": sec.get("settings", {})}),
    )
    return df
