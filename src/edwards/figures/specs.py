r"""The paper's figures as data: one :class:`FigureSpec` per figure, in :data:`SPECS`.

A specification names the inputs a figure reads (kinds of :data:`INPUT_KINDS`, each read by
its checked reader in :func:`load_inputs`), a *data* function (inputs and the scene's
validated settings -> what is drawn, the tidy frame written as ``<name>.csv`` and extra
provenance), a *plot* function (Axes, what is drawn, inputs), the title stored in the file
metadata, the caption of the HTML report and the figure height. The workflow generates one
rule per entry (``workflow/rules/figures.smk``) and runs one generic script
(``workflow/scripts/figure.py``) that calls :func:`render`.

Adding a figure: one entry in :data:`SPECS`, a plotting (and data) function in
:mod:`edwards.figures.plots`, one test.

Settings read from the scene, per figure its :attr:`FigureSpec.scene_keys`:
``figures.n_resample`` (bootstrap resamples of every DEM band), ``fit.seed`` (their seed) and
``stress_ratio`` (away from isotropy) for figs. 1 and 3-5, ``figures.window_diameters`` and
``boundary_width`` for fig. 2. The rule of a figure passes exactly these
(:func:`scene_settings`), so a change to any other scene key does not rerun it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from os import PathLike

import pandas as pd

from . import plots
from ..pipeline.scene import anisotropic_loading, stress_ratio

#: What a figure can read: the scene's ensemble tables, the theory files of the figures'
#: loading (one per Z = 4 theory mode of the scene), ``dem_fits.json``, the first packing,
#: and the theory files by coordination number (the scene's ``*_by_z`` modes; none if it
#: solves none).
INPUT_KINDS = ("tables", "theories", "fits", "packing", "mixtures")

#: The scene keys (dotted for nested blocks) read by the figures that draw DEM bands.
RESAMPLED_KEYS = ("figures.n_resample", "fit.seed", "stress_ratio")


@dataclass(frozen=True)
class FigureSpec:
    """One figure. ``data(inputs, scene) -> (drawn, frame, provenance)``;
    ``plot(ax, drawn, inputs)``; ``inputs`` a tuple of :data:`INPUT_KINDS`;
    ``anisotropic_inputs``: kinds read only when the scene's configuration is anisotropic
    (:attr:`edwards.pipeline.scene.Scene.anisotropic`; otherwise given empty);
    ``scene_keys``: the scene keys ``data`` reads (dotted for nested blocks, e.g.
    ``"figures.n_resample"``; :func:`scene_settings`)."""

    name: str
    inputs: tuple[str, ...]
    data: Callable
    plot: Callable
    title: str
    caption: str
    height: float = plots.FIG_HEIGHT
    anisotropic_inputs: tuple[str, ...] = ()
    scene_keys: tuple[str, ...] = RESAMPLED_KEYS

    def __post_init__(self):
        bad = [k for k in (*self.inputs, *self.anisotropic_inputs) if k not in INPUT_KINDS]
        if bad:
            raise ValueError(
                f"figure {self.name}: unknown input kind(s) {bad} (known: {INPUT_KINDS})"
            )


def _resampling(scene: Mapping) -> dict:
    return {"n_resample": int(scene["figures"]["n_resample"]), "seed": int(scene["fit"]["seed"])}


def _theory_provenance(inp) -> dict:
    th = inp.get("theories") or {}
    return {
        "theory_loading": next(iter(th.values())).loading if th else None,
        "theory_modes": list(th),
    }


def _anisotropic(inp, scene) -> bool:
    """The loading the figure draws is anisotropic: the one decision
    (:func:`edwards.pipeline.scene.anisotropic_loading`) of its theories' ``ratio_target`` and the
    scene's ``stress_ratio``, from the data and the configuration, never from the scene's
    name."""
    return anisotropic_loading(
        [r.ratio_target for r in (inp.get("theories") or {}).values()], stress_ratio(scene)
    )


def _loading_provenance(inp, scene) -> dict:
    """Provenance of a figure away from isotropy ({} for an isotropic loading, whose figures
    and metadata stay those of the paper)."""
    if not _anisotropic(inp, scene):
        return {}
    th = inp.get("theories") or {}
    return {
        "anisotropic": True,
        "stress_ratio": stress_ratio(scene),
        "theory_ratio_target": {m: float(r.ratio_target) for m, r in th.items()},
    }


def _fig1_data(inp, scene):
    grains, contacts = inp["tables"]
    df = plots.force_curves(
        grains,
        contacts,
        inp["theories"],
        anisotropic=_anisotropic(inp, scene),
        **_resampling(scene),
    )
    return df, df, {**_theory_provenance(inp), **_loading_provenance(inp, scene)}


def _fig2_data(inp, scene):
    packing = inp["packing"]
    net = plots.network_window(
        packing, scene["boundary_width"], scene["figures"]["window_diameters"]
    )
    return (
        net,
        plots.network_frame(net),
        {
            "packing": inp["paths"]["packing"],
            "seed": int(packing.attrs["seed"]),
            "window": [float(v) for v in net["window"]],
        },
    )


def _fig3_data(inp, scene):
    df = plots.shear_curves(
        inp["tables"][0],
        inp["theories"],
        anisotropic=_anisotropic(inp, scene),
        **_resampling(scene),
    )
    return df, df, {**_theory_provenance(inp), **_loading_provenance(inp, scene)}


def _free(inp, q):
    fits = inp["fits"]
    return {
        f"free_{q}": {
            str(z): fits.estimate(q, z).value
            for z in plots.Z_VALUES
            if str(z) in fits.populations(q)
        }
    }


def _by_z_data(curves, q):
    """Figs. 4 and 5: ``curves`` (:func:`edwards.figures.plots.shear_curves_by_z` or
    :func:`~edwards.figures.plots.load_curves_by_z`) of the tables, the theory by Z and, away from
    isotropy, the loading's theory on Z = 4; provenance of all three."""

    def data(inp, scene):
        aniso = _anisotropic(inp, scene)
        mx = inp.get("mixtures") or {}
        df = curves(
            inp["tables"][0],
            mixtures=mx,
            theories=inp.get("theories") or {},
            anisotropic=aniso,
            **_resampling(scene),
        )
        return (
            df,
            df,
            {
                **_free(inp, q),
                **({"theory_by_z_modes": list(mx)} if mx else {}),
                **(_theory_provenance(inp) if aniso else {}),
                **_loading_provenance(inp, scene),
            },
        )

    return data


#: Height (inches) of figs. 4 and 5 at the paper's column width: the legend of the paper's
#: comparison above the axes and that of the theory by Z below them, both at 7 pt.
BY_Z_HEIGHT = 4.2

SPECS: dict[str, FigureSpec] = {
    s.name: s
    for s in (
        FigureSpec(
            "fig1_force_distribution",
            ("tables", "theories"),
            _fig1_data,
            lambda ax, d, inp: plots.plot_force_distribution(ax, d),
            "Fig. 1: contact force distribution P_f(f), inset P_x(f_x)",
            r"""**Fig. 1** (paper's Fig. 1). Distribution of contact force magnitudes
:math:`P_f(f)`, :math:`f` in units of the mean contact force, on a semilogarithmic axis
(main graph), and of the Cartesian component :math:`P_x(f_x)`,
:math:`f_x/\langle f_x\rangle` (inset). Solid: DEM (each force-bearing contact of the interior
non-rattler grains counted once; the band is one
bootstrap standard error per bin). Theory, the numerical solution of the transport equation
for the isotropic loading (or the scene's first loading) with the packings' Z = 4 fabric:
dashed, the paper's theory (the separable approximation, eq. 4); dotted, the full fixed point
of eqs. (2)-(3); dash-dotted, eq. (4) with the geometric closure (where the scene solves
it). The axes show every plotted point (the theory to its largest force); a theory curve
hidden under another says so in the legend. """
            r"""Away from isotropy (loading ratio or stress ratio not 1) the inset shows
:math:`P_x(f_x)` and :math:`P_y(f_y)`, both against the mean contact force
:math:`\langle f\rangle`, so the loading's anisotropy shows as two widths.""",
            height=3.0,
        ),
        FigureSpec(
            "fig2_force_network",
            ("packing",),
            _fig2_data,
            lambda ax, d, inp: plots.plot_force_network(ax, d),
            "Fig. 2: portion of a DEM packing, line width proportional to contact force",
            r"""**Fig. 2** (paper's Fig. 2). A corner of one DEM packing (the scene's first seed): a
window of up to ``figures.window_diameters`` mean diameters at the corner (x_min, y_min) of
the cell. Grains are drawn as discs (rattlers white), each contact as a line between centres
(to the wall for a wall contact) whose width is proportional to its force. The shaded band,
bounded by the dashed line, is the boundary layer (``boundary_width`` mean diameters along
each wall) whose grains are discarded from the statistics; the thick black lines are the
hard walls.""",
            height=plots.COLUMN_WIDTH,
            scene_keys=("boundary_width", "figures.window_diameters"),
        ),
        FigureSpec(
            "fig3_shear_ratio",
            ("tables", "theories"),
            _fig3_data,
            lambda ax, d, inp: plots.plot_shear_ratio(ax, d),
            "Fig. 3: distribution of the shear ratio P_s(s)",
            r"""**Fig. 3** (paper's Fig. 3). Distribution :math:`P_s(s)` of
:math:`s = (w_x - w_y)/t`, the shear borne by single grains. Solid: DEM (interior
non-rattler grains, all Z; band = one bootstrap standard error). Theory (transport
equation, isotropic loading): dashed, the paper's separable approximation (eq. 4); dotted, the
full fixed point (eqs. 2-3); where the
two coincide the legend says so. The paper
fits both with :math:`P_s(s) = \cos(\pi s/2)\, e^{-s^2/2\sigma^2}`,
:math:`\sigma = 1/4`; this run's fitted values are in ``report.md``. Away from isotropy the
theory is that of the scene's loading, P_s is off-centre and a thin grey line marks
:math:`s = 0`.""",
        ),
        FigureSpec(
            "fig4_shear_ratio_by_Z",
            ("tables", "fits", "mixtures"),
            _by_z_data(plots.shear_curves_by_z, "sigma"),
            lambda ax, d, inp: plots.plot_shear_ratio_by_z(
                ax, d, inp["fits"].estimates("sigma"), inp["tables"][0]
            ),
            "Fig. 4: P_s(s) by coordination number Z with sigma = 1/Z",
            r"""**Fig. 4** (paper's Fig. 4). :math:`P_s(s)` of the DEM segregated by coordination
number :math:`Z = 3, 4, 5` (shifted vertically for clarity, by the amount written beside each
curve's label; thin grey lines mark each curve's zero). Solid: DEM with bootstrap band. The
paper's one-parameter form :math:`P_s(s) \propto \cos(\pi s/2)\, e^{-s^2/2\sigma^2}`
(normalised) in its two readings: dashed, in the population's colour, the Gaussian parameter
:math:`\sigma = 1/Z`; dotted black, drawn over every other curve, the form whose standard
deviation of :math:`s` is :math:`1/Z` (the paper calls :math:`\sigma` "the standard
deviation"). The
legend gives the free (maximum-likelihood) :math:`\sigma` of each population with its
bootstrap 95% interval. Away from isotropy the centred form is not drawn (it is an isotropic
law); the legend gives each population's mean and standard deviation of :math:`s`, a grey
line marks :math:`s = 0`, and the theory of the scene's loading (its fabric is that of the
Z = 4 grains) is drawn on the Z = 4 curve. Where the scene solves the theory by coordination
number (modes ``*_by_z``; beyond the paper, in the legend below the axes), each population's
:math:`P_s` of that theory is drawn in the population's colour: dash-dot with open circles,
eq. (4) per population; dash-dot-dot with open triangles, the full fixed point
(Edwards' measure on the packings' own mixed-Z fabric, one shared :math:`P_{f\theta}`). The two
nearly coincide; for :math:`Z = 3` both lie on the DEM curve, since the shear of a three-contact
grain is fixed by its contact angles (Lami) and the theory's fabric is the DEM's.""",
            height=BY_Z_HEIGHT,
            anisotropic_inputs=("theories",),
        ),
        FigureSpec(
            "fig5_hydrostatic_load_by_Z",
            ("tables", "fits", "mixtures"),
            _by_z_data(plots.load_curves_by_z, "beta"),
            lambda ax, d, inp: plots.plot_hydrostatic_load_by_z(
                ax, d, inp["fits"].estimates("beta")
            ),
            "Fig. 5: P_t(t) by coordination number Z with beta = 2Z - 4",
            r"""**Fig. 5** (paper's Fig. 5). Distribution :math:`P_t(t)` of the hydrostatic load
:math:`t = w_x + w_y` (in units of its mean within each population) of the DEM grains
segregated by :math:`Z = 3, 4, 5` (shifted vertically, by the amount written beside each
curve's label). Solid: DEM with bootstrap band. Dashed: :math:`P_t(t) \propto t^{\beta-1}
e^{-\beta t}` with :math:`\beta = 2Z - 4` (normalised). The legend gives the free
(maximum-likelihood) :math:`\beta` with its bootstrap 95% interval. Away from isotropy the
theory of the scene's loading is also drawn on the Z = 4 curve. Where the scene solves the
theory by coordination number (beyond the paper, in the legend below the axes), each
population's :math:`P_t` of that theory is drawn in its colour (dash-dot with open circles:
eq. (4) per population; dash-dot-dot with open triangles: the full fixed point).""",
            height=BY_Z_HEIGHT,
            anisotropic_inputs=("theories",),
        ),
    )
}

#: The figure names, in order: the one list the workflow and the tests use.
FIGURES = tuple(SPECS)


def short_name(name: str) -> str:
    """A figure's target by number (``fig4_shear_ratio_by_Z`` -> ``fig4``): ``snakemake
    fig4`` builds it for the scene of ``--config``."""
    return name.split("_", 1)[0]


def scene_settings(name: str, scene: Mapping) -> dict:
    """The part of a validated scene mapping that figure ``name`` reads (its
    :attr:`FigureSpec.scene_keys`), nested as in the scene; a key the scene lacks (e.g. an
    unvalidated ``stress_ratio``) is left out. Raises KeyError naming a missing block."""
    out: dict = {}
    for dotted in SPECS[name].scene_keys:
        *blocks, key = dotted.split(".")
        src, dst = scene, out
        for b in blocks:
            src, dst = src[b], dst.setdefault(b, {})
        if key in src:
            dst[key] = src[key]
    return out


def load_inputs(paths: Mapping[str, str]) -> dict:
    """Read each input through its checked reader: ``tables`` -> (grains, contacts) frames
    (:func:`edwards.formats.tables.read_tables`), ``theories`` (a list of paths) -> {mode:
    TheoryResult} (:func:`edwards.transport.read_theory`), ``fits`` -> DemFits
    (:func:`edwards.formats.fits_json.read_dem_fits`), ``packing`` -> Packing
    (:func:`edwards.formats.packing.read_packing`, contact ids checked), ``mixtures`` (a list of
    paths, possibly empty) -> {mode: TheoryResult} by Z
    (:func:`edwards.transport.read_theory`, the one reader of every mode's file; results
    :class:`edwards.transport.result.TheoryResult`). ``paths`` is kept under
    ``"paths"``."""
    from ..formats.packing import read_packing
    from ..formats.fits_json import read_dem_fits
    from ..formats.tables import read_tables
    from ..transport import read_theory

    def read_theories(ps):
        results = [read_theory(p) for p in ([ps] if isinstance(ps, (str, PathLike)) else ps)]
        return {r.mode: r for r in results}

    readers = {
        "tables": read_tables,
        "theories": read_theories,
        "fits": read_dem_fits,
        "packing": read_packing,
        "mixtures": read_theories,
    }
    out = {
        "paths": {
            k: (str(v) if isinstance(v, (str, PathLike)) else [str(x) for x in v])
            for k, v in paths.items()
        }
    }
    for kind, path in paths.items():
        out[kind] = readers[kind](path)
    return out


def render(
    name: str, paths: Mapping[str, str], scene_name: str, scene: Mapping, pdf, png, csv
) -> pd.DataFrame:
    """Read the inputs of figure ``name``, draw it and write PDF, PNG (provenance in the
    metadata, with the scene settings the figure read: :func:`scene_settings`) and CSV (the
    plotted frame) atomically; return the frame."""
    spec = SPECS[name]
    missing = [k for k in spec.inputs if k not in paths]
    if missing:
        raise ValueError(f"figure {name}: input(s) {missing} not given")
    inp = load_inputs({k: paths[k] for k in (*spec.inputs, *spec.anisotropic_inputs) if k in paths})
    drawn, frame, extra = spec.data(inp, scene_settings(name, scene))
    fig, ax = plots.new_figure(height=spec.height)
    spec.plot(ax, drawn, inp)
    plots.write_outputs(
        fig,
        frame,
        pdf,
        png,
        csv,
        title=spec.title,
        provenance=plots.provenance(scene_name, scene_settings(name, scene), **extra),
    )
    return frame
