"""One entry point to a scene's results: :func:`open_results` (also ``edwards.open_results``).

``open_results("results/paper")`` (or ``open_results("paper")`` from the top of a clone)
returns a :class:`Results` whose attributes read, through the project's checked readers, the
files the workflow wrote for that scene (``results/README.md`` lists them):

* ``grains``, ``contacts``: the ensemble tables as DataFrames
  (:func:`edwards.formats.tables.read_tables`);
* ``fits``: ``dem_fits.json``; ``fit_parameters``: ``fit_parameters.json``; ``claims``: its claim
  rows as a DataFrame (one row per claim and reading);
* ``figure(name)``: the CSV of the numbers a figure plots, as a DataFrame;
* ``theory(loading, mode)``: the solution (:class:`edwards.transport.TheoryResult`), and
  ``densities(loading, mode)``: its densities with their coordinates, one DataFrame per
  density (``P_f``, ``P_fx``, ``P_s``, ``P_t``: columns ``lo``, ``hi``, ``centre`` of each bin
  and ``density``; ``P_ftheta``: ``f_lo``, ``f_hi``, ``f``, ``phi_lo``, ``phi_hi``, ``phi``,
  ``density``, one row per cell);
* ``packing(seed)``: one packing (:func:`edwards.formats.packing.read_packing`).

Listings (nothing read): ``root`` (the folder), ``scene`` (its name), ``theories`` ((loading,
mode) of every theory file), ``figures`` (names of the figures whose CSV exists), ``seeds``
(seeds of the packing files).

Every DataFrame carries its columns' units and descriptions in ``.attrs`` (``units``,
``description``: {column: text}; ``source``: the file it was read from). Units: lengths in
the configured diameters' units, forces in units of the spring constant k x length; a
density's coordinates in units of its normalisation (``f/<f>``: the mean contact force).

Every file is checked to be the one its path stands for
(:func:`edwards.pipeline.lineage.check_identity`: a packing's seed, a theory file's loading and
mode, and in ``results/<scene>`` the scene of every file; a copy of the folder elsewhere is checked
below the folder only), and a theory file's loading against the ratio the scene's report lists for
it: a file copied over another is refused, naming both. Nothing is read before it is asked for, and
each file is read once.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

#: The theory densities on one grid each (name -> name of the density in the file and of the
#: edges it lives on). ``P_fx`` is the density of f_x/<f> (the theory file's ``P_fx``), not of
#: f_x/<f_x> (the ``P_x`` panel of fig. 1's CSV at isotropy): one name per normalisation.
DENSITY_GRIDS = {
    "P_f": ("P_f", "f_edges"),
    "P_fx": ("P_fx", "fx_edges"),
    "P_s": ("P_s", "s_edges"),
    "P_t": ("P_t", "t_edges"),
}
#: (units, description) of each density's coordinate and of the density.
DENSITY_DOCS = {
    "P_f": ("<f>", "contact force f/<f>", "1/<f>", "density of f/<f>"),
    "P_fx": (
        "<f>",
        "x-component of a contact force f_x/<f> (normalised by the mean force <f>, not by <f_x>)",
        "1/<f>",
        "density of f_x/<f>",
    ),
    "P_s": ("1", "shear ratio s = (w_x - w_y)/(w_x + w_y)", "1", "density of s"),
    "P_t": ("<t>", "hydrostatic load t/<t>", "1/<t>", "density of t/<t>"),
}


def _documented(frame: pd.DataFrame, units: dict, description: dict, source=None) -> pd.DataFrame:
    """``frame`` with ``.attrs``: ``units`` and ``description`` of its columns (those known),
    and ``source`` (the file it was read from)."""
    frame.attrs["units"] = {c: units[c] for c in frame.columns if c in units}
    frame.attrs["description"] = {c: description[c] for c in frame.columns if c in description}
    if source is not None:
        frame.attrs["source"] = str(source)
    return frame


def _density_frame(name: str, b: dict, dens, extra: dict | None = None) -> pd.DataFrame:
    cu, cd, du, dd = DENSITY_DOCS[name]
    cols = {"lo": cu, "hi": cu, "centre": cu, "density": du, "z": ""}
    desc = {
        "lo": f"lower bin edge of {cd}",
        "hi": f"upper bin edge of {cd}",
        "centre": f"bin centre of {cd}",
        "density": f"{dd} (sum of density x width is 1)",
        "z": "coordination number of the population",
    }
    return _documented(pd.DataFrame({**(extra or {}), **b, "density": dens}), cols, desc)


def _bins(edges: np.ndarray) -> dict[str, np.ndarray]:
    edges = np.asarray(edges, dtype=np.float64)
    return {"lo": edges[:-1], "hi": edges[1:], "centre": 0.5 * (edges[:-1] + edges[1:])}


def theory_densities(result) -> dict[str, pd.DataFrame]:
    """The densities of a theory result (:class:`edwards.transport.result.TheoryResult`, or a
    Z = 4 solver's :class:`~edwards.transport.solver.TransportResult`; ``P_s``, ``P_t`` of all its
    grains, and for a theory by Z, :func:`edwards.transport.modes.by_z`, also ``P_f_by_z``,
    ``P_s_by_z``, ``P_t_by_z`` with a column ``z``) with their coordinates:
    ``P_f`` (f/<f>), ``P_fx`` (f_x/<f>), ``P_s`` (s), ``P_t`` (t/<t>), each a DataFrame of
    ``lo``, ``hi``, ``centre``, ``density`` (a probability density: sum of density x width is
    1), and ``P_ftheta`` (per unit f/<f> per radian of the folded contact angle), one row per
    (f, phi) cell with both bins' ``_lo``, ``_hi`` and centres ``f``, ``phi``. Units and
    descriptions of every column in each frame's ``.attrs`` (:data:`DENSITY_DOCS`)."""
    from .transport import modes

    out = {}
    for name, (stored, grid) in DENSITY_GRIDS.items():
        dens = np.asarray(getattr(result, stored), dtype=np.float64)
        b = _bins(getattr(result, grid))
        if dens.shape != b["lo"].shape:
            raise ValueError(f"{name}: {dens.shape[0]} values on {b['lo'].shape[0]} bins")
        out[name] = _density_frame(name, b, dens)
    if modes.by_z(result.mode):  # a theory by Z: one row block per population
        for name, grid in (("P_f", "f_edges"), ("P_s", "s_edges"), ("P_t", "t_edges")):
            b = _bins(getattr(result, grid))
            out[f"{name}_by_z"] = _documented(
                pd.concat(
                    [
                        _density_frame(name, b, getattr(p, name), {"z": int(z)})
                        for z, p in result.populations.items()
                    ],
                    ignore_index=True,
                ),
                *_by_z_docs(name),
            )
    f, phi = _bins(result.f_edges), _bins(result.phi_edges)
    pft = np.asarray(result.P_ftheta, dtype=np.float64)
    if pft.shape != (f["lo"].size, phi["lo"].size):
        raise ValueError(f"P_ftheta: shape {pft.shape}, grids ({f['lo'].size}, {phi['lo'].size})")
    fi, pj = np.meshgrid(np.arange(f["lo"].size), np.arange(phi["lo"].size), indexing="ij")
    fi, pj = fi.ravel(), pj.ravel()
    out["P_ftheta"] = _documented(
        pd.DataFrame(
            {
                "f_lo": f["lo"][fi],
                "f_hi": f["hi"][fi],
                "f": f["centre"][fi],
                "phi_lo": phi["lo"][pj],
                "phi_hi": phi["hi"][pj],
                "phi": phi["centre"][pj],
                "density": pft.ravel(),
            }
        ),
        *_PFTHETA_DOCS,
    )
    return out


def _by_z_docs(name: str) -> tuple[dict, dict]:
    frame = _density_frame(name, {"lo": [], "hi": [], "centre": []}, [], {"z": []})
    return frame.attrs["units"], frame.attrs["description"]


#: (units, descriptions) of the columns of ``P_ftheta``.
_PFTHETA_DOCS = (
    {
        "f_lo": "<f>",
        "f_hi": "<f>",
        "f": "<f>",
        "phi_lo": "rad",
        "phi_hi": "rad",
        "phi": "rad",
        "density": "1/(<f> rad)",
    },
    {
        "f_lo": "lower bin edge of f/<f>",
        "f_hi": "upper bin edge of f/<f>",
        "f": "bin centre of f/<f>",
        "phi_lo": "lower bin edge of the folded contact angle",
        "phi_hi": "upper bin edge of the folded contact angle",
        "phi": "bin centre of the folded contact angle in [0, pi/2]",
        "density": "joint density per unit f/<f> per radian of the folded angle",
    },
)


class Results:
    """The results of one scene under ``root`` (``results/<scene>``); see the module
    docstring.

    Attributes: ``root`` (:class:`pathlib.Path` of the folder), ``scene`` (the folder's
    name), ``theories``, ``figures``, ``seeds`` (what is built, listed without reading it);
    ``grains``, ``contacts``, ``fits``, ``fit_parameters``, ``claims`` (read when asked);
    methods ``figure(name)``, ``theory(loading, mode)``, ``densities(loading, mode)``,
    ``packing(seed)``."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(
                f"{self.root}: no such results folder (build the scene "
                f"with `snakemake --cores 2 --config scene=NAME`)"
            )
        self.scene = self.root.name

    def __repr__(self) -> str:
        return f"Results({str(self.root)!r})"

    @property
    def _within_scene(self) -> bool:
        """Whether files are checked below the scene's folder only: a folder outside a
        ``results/`` folder (a copy elsewhere) is read whatever scene its files record; in
        ``results/<scene>`` every file must record that scene."""
        return self.root.resolve().parent.name != "results"

    def _checked(self, path: Path, kind: str, recorded: dict) -> Path:
        """``path`` after :func:`edwards.pipeline.lineage.check_identity`."""
        from .pipeline import lineage

        lineage.check_identity(path, kind, recorded, within_scene=self._within_scene)
        return path

    def _file(self, kind: str, **fields) -> Path:
        """The file of ``kind`` (a template of :data:`edwards.base.paths.RESULTS`)
        in this folder."""
        from .base import paths

        prefix = "results/{scene}/"
        template = paths.RESULTS[kind]
        if not template.startswith(prefix):
            raise ValueError(f"{kind}: not a file of one scene ({template})")
        path = self.root / paths.pattern(template[len(prefix) :], **fields)
        if not path.exists():
            hint = (
                " (a scene with `tables_from:` reads another scene's tables)"
                if kind in ("ensemble", "dem_fits")
                else ""
            )
            raise FileNotFoundError(f"{path}: not built{hint}")
        return path

    # --- tables and fits
    @cached_property
    def _tables(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        from .formats.tables import COLUMN_DOCS, read_attrs, read_tables
        from .pipeline import lineage

        path = self._file("ensemble")
        self._checked(path, "ensemble", lineage.tables_identity(read_attrs(path)))
        frames = read_tables(path)
        for frame, table in zip(frames, ("grains", "contacts")):
            docs = COLUMN_DOCS[table]
            _documented(
                frame,
                {c: u for c, (u, _) in docs.items()},
                {c: d for c, (_, d) in docs.items()},
                path,
            )
        return frames

    @property
    def grains(self) -> pd.DataFrame:
        """One row per interior grain of every packing (columns: results/README.md; units
        and descriptions in ``.attrs``)."""
        return self._tables[0]

    @property
    def contacts(self) -> pd.DataFrame:
        """One row per (interior grain, counted contact) of every packing (units and
        descriptions in ``.attrs``)."""
        return self._tables[1]

    @cached_property
    def fits(self):
        """``dem_fits.json`` (σ and β per population with intervals, P_f features, Z counts) as
        a :class:`edwards.formats.fits_json.DemFits`: e.g. ``fits.estimate("beta", 4)``."""
        from .formats.fits_json import read_dem_fits

        fits = read_dem_fits(self._file("dem_fits"))
        self._checked(Path(fits.path), "dem_fits", {"scene": fits.raw.get("scene")})
        return fits

    @cached_property
    def fit_parameters(self):
        """``report/fit_parameters.json`` (the report's numbers; fields in
        :mod:`edwards.report.sections`) as a :class:`edwards.formats.fits_json.FitParameters`."""
        from .formats.fits_json import read_fit_parameters

        path = self._file("fit_parameters")
        fp = read_fit_parameters(path)
        self._checked(path, "fit_parameters", {"scene": fp.raw.get("scene")})
        return fp

    @property
    def claims(self) -> pd.DataFrame:
        """The report's claim rows (``claim``, ``source``, ``population``, ``quantity``,
        ``paper``, ``value``, ``ci95``, ``verdict``, ...), one row per claim and reading."""
        from .formats.fits_json import as_json

        return _documented(
            pd.DataFrame(as_json(self.fit_parameters.raw["claims"])),
            {},
            CLAIM_DOCS,
            self.fit_parameters.path,
        )

    # --- figures
    @property
    def figures(self) -> list[str]:
        """Names of the figures whose CSV exists (``fig1_force_distribution``, ...)."""
        return sorted(p.stem for p in (self.root / "figures").glob("fig*.csv"))

    def figure(self, name: str) -> pd.DataFrame:
        """The numbers figure ``name`` plots (its CSV; columns in results/README.md, the
        figure's title in ``.attrs["title"]``)."""
        from .figures import specs

        path = self._file("figure", name=name, ext="csv")
        frame = pd.read_csv(path)
        frame.attrs.update(source=str(path), title=getattr(specs.SPECS.get(name), "title", ""))
        return frame

    # --- theory
    @property
    def theories(self) -> list[tuple[str, str]]:
        """(loading, mode) of every theory file of the scene, sorted."""
        from .base import paths
        from .transport import modes

        out = []
        for p in sorted((self.root / "theory").glob("*.h5")):
            try:  # the file is <loading>_<mode>.h5 (edwards.base.paths.theory_stem)
                out.append(paths.split_theory_stem(p.stem, modes.names()))
            except ValueError:
                continue
        return out

    def _default_theory(self, loading, mode) -> tuple[str, str]:
        """(loading, mode) with the scene's defaults for those not given: the figure loading
        (:func:`edwards.pipeline.scene.figure_loading`) and the headline mode
        (:func:`edwards.transport.modes.headline`) of the built files, the decisions
        :class:`edwards.pipeline.scene.Scene` makes from the config."""
        from .pipeline import scene
        from .transport import modes

        have = self.theories
        if not have:
            raise FileNotFoundError(f"{self.root / 'theory'}: no theory file built")
        if loading is None:
            loading = scene.figure_loading(dict.fromkeys(lo for lo, _ in have))
        if mode is None:
            built = [m for lo, m in have if lo == loading]
            if not built:
                raise FileNotFoundError(
                    f"{self.root / 'theory'}: no file for loading {loading!r} (have: {have})"
                )
            mode = modes.headline(built)
        return loading, mode

    def theory(self, loading: str | None = None, mode: str | None = None):
        """The solution for ``loading`` (default: the figure loading, ``isotropic`` if built,
        else the first) in ``mode`` (default: the headline mode, the paper's approximation
        ``separable`` if built, else the first), a
        :class:`edwards.transport.result.TheoryResult` (:func:`edwards.transport.read_theory`;
        a theory by Z has one population per Z)."""
        from .transport import read_theory

        from .pipeline import lineage

        loading, mode = self._default_theory(loading, mode)
        path = self._file("theory", loading=loading, mode=mode)
        result = read_theory(path)
        lineage.check_theory_file(path, self._report_loadings(), within_scene=self._within_scene)
        return result

    def _report_loadings(self) -> dict | None:
        """The loadings (name -> ratio) the scene's report lists, None before the report is
        built (a theory file's loading is then checked by name only)."""
        from .pipeline import lineage

        try:
            listed = self.fit_parameters.raw.get("loadings") or None
        except FileNotFoundError:
            return None
        return lineage.loading_expectation(listed) if listed else None

    def densities(
        self, loading: str | None = None, mode: str | None = None
    ) -> dict[str, pd.DataFrame]:
        """:func:`theory_densities` of :meth:`theory` (same defaults)."""
        return theory_densities(self.theory(loading, mode))

    # --- packings
    @property
    def seeds(self) -> list[int]:
        """Seeds of the packing files in ``packings/`` (none for a scene with
        ``packings_from:``)."""
        return sorted(int(p.stem[len("seed") :]) for p in (self.root / "packings").glob("seed*.h5"))

    def packing(self, seed: int):
        """The packing of ``seed`` (:class:`edwards.formats.packing.Packing`)."""
        from .formats.packing import read_packing
        from .pipeline import lineage

        path = self._file("packing", seed=int(seed))
        packing = read_packing(path)
        lineage.check_packing(path, None, within_scene=self._within_scene)
        return packing


#: Descriptions of the columns of :attr:`Results.claims` (the report's claim rows).
CLAIM_DOCS = {
    "claim": "the paper's claim",
    "source": "where the run's value comes from (DEM or theory)",
    "population": "the grains the value is of (e.g. Z = 4)",
    "quantity": "what is compared",
    "paper": "the paper's value",
    "value": "this run's value",
    "ci95": "this run's 95% interval",
    "verdict": "agrees, close, disagrees or not judged (the rules: the report's text)",
}


def open_results(path: str | Path) -> Results:
    """The results of one scene: ``path`` is its folder (``"results/paper"``), or a scene
    name (``"paper"``) looked up as ``results/<name>`` below the working directory."""
    p = Path(path)
    if not p.is_dir() and len(p.parts) == 1 and (Path("results") / p).is_dir():
        p = Path("results") / p
    return Results(p)
