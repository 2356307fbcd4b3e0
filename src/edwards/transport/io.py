"""Theory files: write and read ``results/<scene>/theory/<loading>_<mode>.h5`` (layout in the
package docstring), every read checked: format version, required attributes, datasets, shapes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .fitting import BETA_ESTIMATORS, BETA_PAPER_ESTIMATOR, SIGMA_ESTIMATORS
from .solver import HISTORY_NAMES, TransportResult

#: 2: fits/ holds every estimator of edwards.stats.fits (sigma mle, lsq, sd) with a status each.
#: 3: every dataset Fletcher-32 checksummed with ``units``, ``description`` (densities also
#: ``bin_edges``, the paths of their coordinates), the metadata sealed
#: (:mod:`edwards.formats.h5io`).
#: 4: the x-component density is ``densities/P_fx`` (f_x/<f>; ``P_x`` is kept for the paper's
#: f_x/<f_x>), one name per normalisation.
FORMAT_VERSION = 4

_ARRAYS = {"grids": ("f_edges", "phi_edges", "fx_edges", "s_edges", "t_edges"),
           "densities": ("P_ftheta", "P_f", "P_fx", "P_s", "P_t")}
#: Density -> the grid whose edges it lives on (its length is that grid's minus one).
_SHAPES = {"P_f": ("f_edges",), "P_fx": ("fx_edges",), "P_s": ("s_edges",), "P_t": ("t_edges",),
           "P_ftheta": ("f_edges", "phi_edges")}
_SCALARS = ("loading", "mode", "ratio_target", "ratio_achieved", "lambda_x", "lambda_y",
            "converged", "iterations", "n_fabrics", "n_fabrics_dropped", "n_loads", "seed",
            "fabric_source", "mean_ess")
#: Root attributes of a solve whose target ratio was measured on the DEM tables (absent when it
#: is a number of the config, so that such files keep their content): the source ("tables"),
#: the DEM's <w_x>/<w_y> over the interior non-rattler grains (all Z) and over its Z = 4 ones,
#: and the two population sizes.
SOURCE_ATTRS = ("ratio_source", "ratio_dem", "ratio_dem_z4", "n_dem_grains", "n_dem_grains_z4")
#: (units, description) of the datasets; forces in units of the mean contact force <f>.
DATASET_DOCS = {
    "grids/f_edges": ("<f>", "bin edges of f/<f>"),
    "grids/phi_edges": ("rad", "bin edges of the folded contact angle in [0, pi/2]"),
    "grids/fx_edges": ("<f>", "bin edges of f_x/<f>"),
    "grids/s_edges": ("1", "bin edges of the shear ratio s in [-1, 1]"),
    "grids/t_edges": ("<t>", "bin edges of t/<t>"),
    "densities/P_ftheta": ("1/(<f> rad)", "joint density of f/<f> and the full angle theta"),
    "densities/P_f": ("1/<f>", "contact-force density per unit f/<f>"),
    "densities/P_fx": ("1/<f>", "density of f_x/<f> per unit (the contact force's x component "
                                "in units of the mean contact force)"),
    "densities/P_s": ("1", "density of the shear ratio s"),
    "densities/P_t": ("1/<t>", "density of the hydrostatic load t/<t>"),
}
#: (units, description) of the per-iteration history (iteration 0 = the start).
HISTORY_DOCS = {
    "l1": ("1", "L1 change of P_ftheta's masses per iteration (NaN at the start)"),
    "sigma": ("1", "sigma (mle) of P_s per iteration"),
    "beta_mle": ("1", "beta (mle) of P_t per iteration"),
    "beta_moments": ("1", "beta (moments) of P_t per iteration"),
    "ratio": ("1", "achieved <w_x>/<w_y> per iteration"),
    "lambda_x": ("1/<f>", "Lagrange multiplier of w_x per iteration"),
    "lambda_y": ("1/<f>", "Lagrange multiplier of w_y per iteration"),
    "mean_ess": ("1", "mean per-fabric effective sample size per iteration"),
    "mean_force": ("<f>", "the ensemble's mean contact force per iteration"),
}


class TheoryFormatError(ValueError):
    """A theory file that is missing, truncated, corrupted or of another format version."""


#: Optional groups of flat scalar attributes written from a result's dict of the same name:
#: the convergence measures (``solver.convergence``) and the angle test (:mod:`.angles`).
ATTR_GROUPS = ("convergence", "angle_test")


def write_attr_groups(h5, result) -> None:
    """Write each dict of :data:`ATTR_GROUPS` that ``result`` holds (not None) as a group of
    scalar attributes, and its refinement record (``refinement/``, :mod:`.refinement`)."""
    for name in ATTR_GROUPS:
        d = getattr(result, name, None)
        if d is not None:
            g = h5.create_group(name)
            for k, v in d.items():
                g.attrs[k] = v
    if getattr(result, "refinement", None) is not None:
        from .refinement import flat_attrs

        rg = h5.create_group("refinement")
        for k, v in flat_attrs(result.refinement).items():
            rg.attrs[k] = v


def read_attr_groups(h5) -> dict:
    """The groups of :func:`write_attr_groups` found in an open file: {name: dict}."""
    out = {name: {k: _scalar(v) for k, v in h5[name].attrs.items()}
           for name in ATTR_GROUPS if name in h5}
    if "refinement" in h5:
        from .refinement import from_attrs

        out["refinement"] = from_attrs({k: _scalar(v) for k, v in h5["refinement"].attrs.items()})
    return out


def _fit_names():
    return [f"sigma_{e}" for e in SIGMA_ESTIMATORS] + [f"beta_{e}" for e in BETA_ESTIMATORS]


def write_theory(result: TransportResult, path, extra_params: dict | None = None,
                 made_from: dict | None = None) -> Path:
    """Write ``result`` to ``path`` atomically (temporary file in the same folder, then
    ``os.replace``); layout in the package docstring. ``extra_params`` joins the recorded
    parameters (e.g. the scene's theory config); ``made_from`` (what the input tables were
    made from, :func:`edwards.pipeline.lineage.tables_expectation`) is stored as the JSON attribute
    ``made_from`` that the theory's consumers check."""
    from ..formats import h5io
    from ..base.provenance import h5_attrs

    path = Path(path)
    status = result.fit_status or {}
    with h5io.create_file(path) as h5:
        h5.attrs["format_version"] = FORMAT_VERSION
        for k in _SCALARS:
            h5.attrs[k] = getattr(result, k)
        h5.attrs["beta_paper_estimator"] = BETA_PAPER_ESTIMATOR
        src = result.loading_source or {"ratio_source": "config"}
        if src["ratio_source"] != "config":
            for k in SOURCE_ATTRS:
                h5.attrs[k] = src[k]
        for grp, names in _ARRAYS.items():
            gr = h5.create_group(grp)
            for n in names:
                units, doc = DATASET_DOCS[f"{grp}/{n}"]
                extra = ({"bin_edges": json.dumps([f"grids/{e}" for e in _SHAPES[n]])}
                         if n in _SHAPES else {})
                h5io.write_dataset(gr, n, getattr(result, n), units=units, description=doc,
                                   **extra)
        fits = h5.create_group("fits")
        for q, d in (("sigma", result.sigma), ("beta", result.beta)):
            for k, v in d.items():
                fits.attrs[f"{q}_{k}"] = v
                fits.attrs[f"{q}_{k}_status"] = status.get(f"{q}_{k}", "fitted"
                                                           if np.isfinite(v) else "not fitted")
        hg = h5.create_group("history")
        for k, v in result.history.items():
            units, doc = HISTORY_DOCS.get(k, ("1", f"{k} per iteration"))
            h5io.write_dataset(hg, k, np.asarray(v, dtype=np.float64), units=units,
                               description=doc)
        write_attr_groups(h5, result)
        params = dict(result.params)
        if extra_params:
            params.update(extra_params)
        h5_attrs(h5, params, made_from)
    return path


def _scalar(v):
    v = v.item() if hasattr(v, "item") else v
    return v.decode() if isinstance(v, bytes) else v


def _need(path, h5, name):
    if name not in h5:
        raise TheoryFormatError(f"{path}: {name!r} is missing; rerun the theory rule")
    return h5[name]


def _read_arrays(path, h5) -> dict:
    from ..formats import h5io

    kw = {}
    for grp, names in _ARRAYS.items():
        for n in names:
            kw[n] = np.asarray(h5io.read_dataset(h5, f"{grp}/{n}", path=path,
                                                 error=TheoryFormatError, kind="f"),
                               dtype=np.float64)
            if not np.all(np.isfinite(kw[n])):
                raise TheoryFormatError(f"{path}: '{grp}/{n}' holds non-finite values")
    for n, grids in _SHAPES.items():
        want = tuple(kw[e].size - 1 for e in grids)
        if kw[n].shape != want:
            raise TheoryFormatError(f"{path}: 'densities/{n}' has shape {kw[n].shape}, "
                                    f"expected {want} from {', '.join(grids)}")
    for e in _ARRAYS["grids"]:
        if kw[e].ndim != 1 or kw[e].size < 2 or np.any(np.diff(kw[e]) <= 0):
            raise TheoryFormatError(f"{path}: 'grids/{e}' is not increasing 1-D bin edges")
    return kw


def read_theory(path) -> TransportResult:
    """Read a theory file written by :func:`write_theory` into a :class:`TransportResult`.

    Raises :class:`TheoryFormatError` naming the file if it is missing, not readable as HDF5
    (truncated, corrupted), of another format version, or lacks an attribute, a dataset or a
    fit, or holds a density whose shape does not match its grid.
    """
    from ..formats import h5io

    with h5io.reading(path, TheoryFormatError), \
            h5io.open_file(path, TheoryFormatError, "theory") as h5:
        h5io.format_version(h5, path, TheoryFormatError, FORMAT_VERSION, "rerun the theory rule")
        h5io.check_seal(h5, path, TheoryFormatError)
        kw = {}
        for k in _SCALARS:
            if k not in h5.attrs:
                raise TheoryFormatError(f"{path}: attribute {k!r} is missing")
            v = h5.attrs[k]
            kw[k] = v.item() if hasattr(v, "item") else v
        kw["converged"] = bool(kw["converged"])
        kw["loading_source"] = {"ratio_source": "config"}
        if "ratio_source" in h5.attrs:
            lost = [k for k in SOURCE_ATTRS if k not in h5.attrs]
            if lost:
                raise TheoryFormatError(f"{path}: loading-source attribute(s) {lost} missing")
            kw["loading_source"] = {k: _scalar(h5.attrs[k]) for k in SOURCE_ATTRS}
        kw.update(_read_arrays(path, h5))
        fa = _need(path, h5, "fits").attrs
        for name in _fit_names():
            if name not in fa or f"{name}_status" not in fa:
                raise TheoryFormatError(f"{path}: fit 'fits@{name}' (or its status) is missing")
        kw["sigma"] = {e: float(fa[f"sigma_{e}"]) for e in SIGMA_ESTIMATORS}
        kw["beta"] = {e: float(fa[f"beta_{e}"]) for e in BETA_ESTIMATORS}
        kw["fit_status"] = {n: str(fa[f"{n}_status"]) for n in _fit_names()}
        hist = _need(path, h5, "history")
        missing = [k for k in HISTORY_NAMES if k not in hist]
        if missing:
            raise TheoryFormatError(f"{path}: history dataset(s) {missing} missing")
        kw["history"] = {k: h5io.read_dataset(h5, f"history/{k}", path=path,
                                              error=TheoryFormatError, kind="f", ndim=1)
                         for k in hist}
        try:
            kw["params"] = json.loads(h5.attrs.get("parameters", "{}"))
        except (TypeError, ValueError) as exc:
            raise TheoryFormatError(f"{path}: attribute 'parameters' is not JSON ({exc})") \
                from exc
        kw.update(read_attr_groups(h5))
    return TransportResult(**kw)
