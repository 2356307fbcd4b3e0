"""One entry point to a scene's results: :func:`open_results` (also ``edwards.open_results``).

``open_results("results/paper")`` (or ``open_results("paper")`` from the top of a clone)
returns a :class:`Results` whose attributes read, through the project's checked readers, the
files the workflow wrote for that scene (``results/README.md`` lists them):

* ``grains``, ``contacts``: the ensemble tables as DataFrames (:func:`edwards.formats.tables.read_tables`);
* ``fits``: ``dem_fits.json``; ``fit_parameters``: ``fit_parameters.json``; ``claims``: its claim
  rows as a DataFrame (one row per claim and reading);
* ``figure(name)``: the CSV of the numbers a figure plots, as a DataFrame;
* ``theory(loading, mode)``: the solution (:class:`edwards.transport.TransportResult`), and
  ``densities(loading, mode)``: its densities with their coordinates, one DataFrame per
  density (``P_f``, ``P_x``, ``P_s``, ``P_t``: columns ``lo``, ``hi``, ``centre`` of each bin
  and ``density``; ``P_ftheta``: ``f_lo``, ``f_hi``, ``f``, ``phi_lo``, ``phi_hi``, ``phi``,
  ``density``, one row per cell);
* ``packing(seed)``: one packing (:func:`edwards.formats.packing.read_packing`).

Nothing is read before it is asked for, and each file is read once.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

#: The theory densities on one grid each (name -> name of the edges in the file).
DENSITY_GRIDS = {"P_f": "f_edges", "P_x": "fx_edges", "P_s": "s_edges", "P_t": "t_edges"}


def _bins(edges: np.ndarray) -> dict[str, np.ndarray]:
    edges = np.asarray(edges, dtype=np.float64)
    return {"lo": edges[:-1], "hi": edges[1:], "centre": 0.5 * (edges[:-1] + edges[1:])}


def theory_densities(result) -> dict[str, pd.DataFrame]:
    """The densities of a :class:`edwards.transport.TransportResult` (or of a theory by Z,
    :class:`edwards.transport.mixture.MixtureResult`: ``P_s``, ``P_t`` of all its grains, and
    ``P_f_by_z``, ``P_s_by_z``, ``P_t_by_z`` with a column ``z``) with their coordinates:
    ``P_f`` (f/<f>), ``P_x`` (f_x/<f>), ``P_s`` (s), ``P_t`` (t/<t>), each a DataFrame of
    ``lo``, ``hi``, ``centre``, ``density`` (a probability density: sum of density x width is
    1), and ``P_ftheta`` (per unit f/<f> per radian of the folded contact angle), one row per
    (f, phi) cell with both bins' ``_lo``, ``_hi`` and centres ``f``, ``phi``."""
    out = {}
    for name, grid in DENSITY_GRIDS.items():
        dens = np.asarray(getattr(result, name) if hasattr(result, name)
                          else result.all[name], dtype=np.float64)
        b = _bins(getattr(result, grid))
        if dens.shape != b["lo"].shape:
            raise ValueError(f"{name}: {dens.shape[0]} values on {b['lo'].shape[0]} bins")
        out[name] = pd.DataFrame({**b, "density": dens})
    if hasattr(result, "populations"):       # a theory by Z: one row block per population
        for name, grid in (("P_f", "f_edges"), ("P_s", "s_edges"), ("P_t", "t_edges")):
            b = _bins(getattr(result, grid))
            out[f"{name}_by_z"] = pd.concat(
                [pd.DataFrame({"z": int(z), **b, "density": getattr(p, name)})
                 for z, p in result.populations.items()], ignore_index=True)
    f, phi = _bins(result.f_edges), _bins(result.phi_edges)
    pft = np.asarray(result.P_ftheta, dtype=np.float64)
    if pft.shape != (f["lo"].size, phi["lo"].size):
        raise ValueError(f"P_ftheta: shape {pft.shape}, grids ({f['lo'].size}, {phi['lo'].size})")
    fi, pj = np.meshgrid(np.arange(f["lo"].size), np.arange(phi["lo"].size), indexing="ij")
    fi, pj = fi.ravel(), pj.ravel()
    out["P_ftheta"] = pd.DataFrame({
        "f_lo": f["lo"][fi], "f_hi": f["hi"][fi], "f": f["centre"][fi],
        "phi_lo": phi["lo"][pj], "phi_hi": phi["hi"][pj], "phi": phi["centre"][pj],
        "density": pft.ravel()})
    return out


class Results:
    """The results of one scene under ``root`` (``results/<scene>``); see the module
    docstring. ``scene`` is the folder's name."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f"{self.root}: no such results folder (build the scene "
                                    f"with `snakemake --cores 2 --config scene=NAME`)")
        self.scene = self.root.name

    def __repr__(self) -> str:
        return f"Results({str(self.root)!r})"

    def _file(self, kind: str, **fields) -> Path:
        """The file of ``kind`` (a template of :data:`edwards.base.paths.RESULTS`) in this folder."""
        from .base import paths

        prefix = "results/{scene}/"
        template = paths.RESULTS[kind]
        if not template.startswith(prefix):
            raise ValueError(f"{kind}: not a file of one scene ({template})")
        path = self.root / paths.pattern(template[len(prefix):], **fields)
        if not path.exists():
            hint = (" (a scene with `tables_from:` reads another scene's tables)"
                    if kind in ("ensemble", "dem_fits") else "")
            raise FileNotFoundError(f"{path}: not built{hint}")
        return path

    # --- tables and fits
    @cached_property
    def _tables(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        from .formats.tables import read_tables

        return read_tables(self._file("ensemble"))

    @property
    def grains(self) -> pd.DataFrame:
        """One row per interior grain of every packing (columns: results/README.md)."""
        return self._tables[0]

    @property
    def contacts(self) -> pd.DataFrame:
        """One row per (interior grain, counted contact) of every packing."""
        return self._tables[1]

    @cached_property
    def fits(self):
        """``dem_fits.json`` (σ and β per population with intervals, P_f features, Z counts) as
        a :class:`edwards.formats.fits_json.DemFits`: e.g. ``fits.estimate("beta", 4)``."""
        from .formats.fits_json import read_dem_fits

        return read_dem_fits(self._file("dem_fits"))

    @cached_property
    def fit_parameters(self):
        """``report/fit_parameters.json`` (the report's numbers; fields in
        :mod:`edwards.report.parameters`) as a :class:`edwards.formats.fits_json.FitParameters`."""
        from .formats.fits_json import read_fit_parameters

        return read_fit_parameters(self._file("fit_parameters"))

    @property
    def claims(self) -> pd.DataFrame:
        """The report's claim rows (``claim``, ``source``, ``population``, ``quantity``,
        ``paper``, ``value``, ``ci95``, ``verdict``, ...), one row per claim and reading."""
        from .formats.fits_json import as_json

        return pd.DataFrame(as_json(self.fit_parameters.raw["claims"]))

    # --- figures
    @property
    def figures(self) -> list[str]:
        """Names of the figures whose CSV exists (``fig1_force_distribution``, ...)."""
        return sorted(p.stem for p in (self.root / "figures").glob("fig*.csv"))

    def figure(self, name: str) -> pd.DataFrame:
        """The numbers figure ``name`` plots (its CSV; columns in results/README.md)."""
        return pd.read_csv(self._file("figure", name=name, ext="csv"))

    # --- theory
    @property
    def theories(self) -> list[tuple[str, str]]:
        """(loading, mode) of every theory file of the scene, sorted."""
        from .transport import modes

        out = []
        for p in sorted((self.root / "theory").glob("*.h5")):
            # the file is <loading>_<mode>.h5 and modes contain "_": the longest mode that fits
            mode = max((m for m in modes.names() if p.stem.endswith("_" + m)), key=len,
                       default=None)
            if mode is not None:
                out.append((p.stem[: -len(mode) - 1], mode))
        return out

    def _default_theory(self, loading, mode) -> tuple[str, str]:
        have = self.theories
        if not have:
            raise FileNotFoundError(f"{self.root / 'theory'}: no theory file built")
        if loading is None:
            loadings = [l for l, _ in have]
            loading = "isotropic" if "isotropic" in loadings else loadings[0]
        if mode is None:
            modes = [m for l, m in have if l == loading]
            if not modes:
                raise FileNotFoundError(f"{self.root / 'theory'}: no file for loading "
                                        f"{loading!r} (have: {have})")
            mode = "separable" if "separable" in modes else modes[0]
        return loading, mode

    def theory(self, loading: str | None = None, mode: str | None = None):
        """The solution for ``loading`` (default ``isotropic``, else the first built) in
        ``mode`` (default ``separable``, the paper's approximation, else the first built); a
        theory by Z (``*_by_z``) is read with :func:`edwards.transport.mixture_io.read_mixture`."""
        from .transport import modes, read_theory
        from .transport.mixture_io import read_mixture

        loading, mode = self._default_theory(loading, mode)
        path = self._file("theory", loading=loading, mode=mode)
        mixture = mode in modes.MODES and modes.get(mode).populations == "mixture"
        return read_mixture(path) if mixture else read_theory(path)

    def densities(self, loading: str | None = None, mode: str | None = None
                  ) -> dict[str, pd.DataFrame]:
        """:func:`theory_densities` of :meth:`theory` (same defaults)."""
        return theory_densities(self.theory(loading, mode))

    # --- packings
    @property
    def seeds(self) -> list[int]:
        """Seeds of the packing files in ``packings/`` (none for a scene with
        ``packings_from:``)."""
        return sorted(int(p.stem[len("seed"):]) for p in (self.root / "packings").glob("seed*.h5"))

    def packing(self, seed: int):
        """The packing of ``seed`` (:class:`edwards.formats.packing.Packing`)."""
        from .formats.packing import read_packing

        return read_packing(self._file("packing", seed=int(seed)))


def open_results(path: str | Path) -> Results:
    """The results of one scene: ``path`` is its folder (``"results/paper"``), or a scene
    name (``"paper"``) looked up as ``results/<name>`` below the working directory."""
    p = Path(path)
    if not p.is_dir() and len(p.parts) == 1 and (Path("results") / p).is_dir():
        p = Path("results") / p
    return Results(p)
