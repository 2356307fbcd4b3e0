r"""Theory files: write and read ``results/<scene>/theory/<loading>_<mode>.h5`` of every mode
(:func:`write_theory`, :func:`read_theory`), every read checked: kind, format version, required
attributes, datasets, shapes; every error names the file.

Both kinds are read into the one result type :class:`edwards.transport.result.TheoryResult`
(the populations of grains and the fields every mode shares). Which layout a file has follows
from the mode it records, by the registry's one by-Z predicate
(:func:`edwards.transport.modes.by_z`, :func:`records_by_z`): the Z = 4 theory (one population,
format version :data:`FORMAT_VERSION`, layout in the package docstring of
:mod:`edwards.transport`) or a theory by coordination number (below). :func:`write_theory`
takes a :class:`~edwards.transport.result.TheoryResult` or a solver's working result
(:func:`edwards.transport.result.as_theory`).

Layout of a theory by Z (``kind = "mixture"``, format version :data:`MIXTURE_FORMAT_VERSION`)
------------------------------------------------------------------------------------------
Every dataset is written by :func:`edwards.formats.h5io.write_dataset` (chunked, Fletcher-32,
``units`` and ``description``; densities also ``bin_edges``, the paths of their coordinates),
the metadata sealed (``digest_sha256``), and read back by the checked reader of
:mod:`edwards.formats.h5io`. ``made_from`` (JSON, what the input tables were made from,
:func:`edwards.pipeline.lineage.tables_expectation`) is checked by the theory's consumers.

Root attributes: ``kind``, ``format_version``, ``loading``, ``mode``, ``closure``,
``converged``, ``iterations``, ``lambda`` (units 1/<f>), ``mean_z`` (:math:`\bar Z`),
``mean_t`` (<t> of the mixture's grains, units <f>), ``identity_lhs`` (:math:`\lambda\langle
t\rangle`), ``identity_rhs`` (:math:`(\bar Z - 4)/2`), ``n_loads``, ``seed``,
``fabric_source``, ``made_from``, provenance (``package_version``, ``versions``,
``git_commit``, ``parameters`` JSON), ``digest_sha256``.

``grids/``        bin edges as in the Z = 4 theory files (``f_edges``, ``phi_edges``,
                  ``fx_edges``, ``s_edges``, ``t_edges``).
``densities/``    the mixture's contact ends: ``P_ftheta`` (n_f, n_phi), ``P_f`` (n_f,),
                  ``P_fx`` (n_x,); every grain of every population: ``P_s`` (n_s,), ``P_t``
                  (n_t,) (t in units of the mixture's mean t).
``fits/``         attributes ``sigma_<est>``, ``beta_<est>`` and ``<name>_status`` of every
                  grain together (population "all").
``populations/Z<k>/`` one group per coordination number solved; attributes ``z``,
                  ``fraction`` (x_Z), ``n_fabrics``, ``n_fabrics_dropped``, ``n_available``
                  (DEM grains of that Z), ``small_sample`` (bool), ``mean_ess``, ``mean_t``,
                  the fits and statuses as in ``fits/``, and ``spread_<sigma|beta>_<est>``
                  (bootstrap standard deviation over fabrics); datasets ``P_f`` (n_f,; its
                  contact ends, f in units of the mixture's <f>), ``P_s`` (n_s,), ``P_t``
                  (n_t,; t in units of the population's mean) and ``history/<name>`` for name
                  in ``sigma``, ``beta_mle``, ``beta_moments``, ``mean_ess``.
``excluded/``     attributes ``Z<k>``: DEM grain counts of coordination numbers not solved.
``history/``      per iteration (0 = the flat-measure start): ``l1``, ``lambda``,
                  ``mean_force`` (1 by construction), ``identity`` (:math:`\lambda\langle
                  t\rangle - (\bar Z - 4)/2`, 0 at a true fixed point).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .fitting import BETA_ESTIMATORS, BETA_PAPER_ESTIMATOR, SIGMA_ESTIMATORS
from .mixture import HISTORY_NAMES as MIXTURE_HISTORY_NAMES
from .result import (
    POP_HISTORY_NAMES,
    PopulationResult,
    TheoryResult,
    as_theory,
    closure_of,
    one_population,
)
from .solver import HISTORY_NAMES

#: 2: fits/ holds every estimator of edwards.stats.fits (sigma mle, lsq, sd) with a status each.
#: 3: every dataset Fletcher-32 checksummed with ``units``, ``description`` (densities also
#: ``bin_edges``, the paths of their coordinates), the metadata sealed
#: (:mod:`edwards.formats.h5io`).
#: 4: the x-component density is ``densities/P_fx`` (f_x/<f>; ``P_x`` is kept for the paper's
#: f_x/<f_x>), one name per normalisation.
FORMAT_VERSION = 4

_ARRAYS = {
    "grids": ("f_edges", "phi_edges", "fx_edges", "s_edges", "t_edges"),
    "densities": ("P_ftheta", "P_f", "P_fx", "P_s", "P_t"),
}
#: Density -> the grid whose edges it lives on (its length is that grid's minus one).
_SHAPES = {
    "P_f": ("f_edges",),
    "P_fx": ("fx_edges",),
    "P_s": ("s_edges",),
    "P_t": ("t_edges",),
    "P_ftheta": ("f_edges", "phi_edges"),
}
_SCALARS = (
    "loading",
    "mode",
    "ratio_target",
    "ratio_achieved",
    "lambda_x",
    "lambda_y",
    "converged",
    "iterations",
    "n_fabrics",
    "n_fabrics_dropped",
    "n_loads",
    "seed",
    "fabric_source",
    "mean_ess",
)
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
    "densities/P_fx": (
        "1/<f>",
        "density of f_x/<f> per unit (the contact force's x component "
        "in units of the mean contact force)",
    ),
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
    out = {
        name: {k: _scalar(v) for k, v in h5[name].attrs.items()}
        for name in ATTR_GROUPS
        if name in h5
    }
    if "refinement" in h5:
        from .refinement import from_attrs

        out["refinement"] = from_attrs({k: _scalar(v) for k, v in h5["refinement"].attrs.items()})
    return out


def _fit_names():
    return [f"sigma_{e}" for e in SIGMA_ESTIMATORS] + [f"beta_{e}" for e in BETA_ESTIMATORS]


def records_by_z(mode) -> bool:
    """Whether a theory of ``mode`` (a result's, or the ``mode`` attribute a file records) has
    the layout of a theory by Z: the registry's predicate (:func:`edwards.transport.modes.by_z`);
    False for a name the registry does not hold (a solve at a bare closure)."""
    from . import modes

    mode = mode.decode() if isinstance(mode, bytes) else str(mode)
    return mode in modes.MODES and modes.by_z(mode)


def write_theory(
    result, path, extra_params: dict | None = None, made_from: dict | None = None
) -> Path:
    """Write ``result`` (a :class:`~edwards.transport.result.TheoryResult` or a solver's
    working result, :func:`~edwards.transport.result.as_theory`) to ``path`` atomically
    (temporary file in the same folder, then ``os.replace``) in the layout of its mode
    (:func:`records_by_z`: the module docstring, or the Z = 4 one of the package docstring).
    ``extra_params`` joins the recorded parameters (e.g. the scene's theory config);
    ``made_from`` (what the input tables were made from,
    :func:`edwards.pipeline.lineage.tables_expectation`) is stored as the JSON attribute
    ``made_from`` that the theory's consumers check."""
    from ..formats import h5io
    from ..base.provenance import h5_attrs

    result, path = as_theory(result), Path(path)
    with h5io.create_file(path) as h5:
        (_write_by_z if records_by_z(result.mode) else _write_z4)(h5, result)
        write_attr_groups(h5, result)
        params = dict(result.params)
        if extra_params:
            params.update(extra_params)
        h5_attrs(h5, params, made_from)
    return path


def _write_z4(h5, result: TheoryResult) -> None:
    """The groups and attributes of a Z = 4 theory file (package docstring)."""
    from ..formats import h5io

    status = result.fit_status or {}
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
            extra = (
                {"bin_edges": json.dumps([f"grids/{e}" for e in _SHAPES[n]])}
                if n in _SHAPES
                else {}
            )
            h5io.write_dataset(gr, n, getattr(result, n), units=units, description=doc, **extra)
    fits = h5.create_group("fits")
    for q, d in (("sigma", result.sigma), ("beta", result.beta)):
        for k, v in d.items():
            fits.attrs[f"{q}_{k}"] = v
            fits.attrs[f"{q}_{k}_status"] = status.get(
                f"{q}_{k}", "fitted" if np.isfinite(v) else "not fitted"
            )
    hg = h5.create_group("history")
    for k, v in result.history.items():
        units, doc = HISTORY_DOCS.get(k, ("1", f"{k} per iteration"))
        h5io.write_dataset(hg, k, np.asarray(v, dtype=np.float64), units=units, description=doc)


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
            kw[n] = np.asarray(
                h5io.read_dataset(h5, f"{grp}/{n}", path=path, error=TheoryFormatError, kind="f"),
                dtype=np.float64,
            )
            if not np.all(np.isfinite(kw[n])):
                raise TheoryFormatError(f"{path}: '{grp}/{n}' holds non-finite values")
    for n, grids in _SHAPES.items():
        want = tuple(kw[e].size - 1 for e in grids)
        if kw[n].shape != want:
            raise TheoryFormatError(
                f"{path}: 'densities/{n}' has shape {kw[n].shape}, "
                f"expected {want} from {', '.join(grids)}"
            )
    for e in _ARRAYS["grids"]:
        if kw[e].ndim != 1 or kw[e].size < 2 or np.any(np.diff(kw[e]) <= 0):
            raise TheoryFormatError(f"{path}: 'grids/{e}' is not increasing 1-D bin edges")
    return kw


def read_theory(path) -> TheoryResult:
    """Read a theory file of any mode (:func:`write_theory`) into a
    :class:`~edwards.transport.result.TheoryResult`, in the layout of the mode it records
    (:func:`records_by_z`), through the checked reader of :mod:`edwards.formats.h5io`.

    Raises :class:`TheoryFormatError` naming the file if it is missing, not readable as HDF5
    (truncated, corrupted), of another kind or format version, or lacks an attribute, a
    dataset or a fit, or holds a density whose shape does not match its grid.
    """
    from ..formats import h5io

    with (
        h5io.reading(path, TheoryFormatError),
        h5io.open_file(path, TheoryFormatError, "theory") as h5,
    ):
        by_z = records_by_z(_scalar(h5.attrs.get("mode", "")))
        return (_read_by_z if by_z else _read_z4)(path, h5)


def _read_z4(path, h5) -> TheoryResult:
    """A Z = 4 theory file, open as ``h5``: one population."""
    from ..formats import h5io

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
    kw["history"] = {
        k: h5io.read_dataset(
            h5, f"history/{k}", path=path, error=TheoryFormatError, kind="f", ndim=1
        )
        for k in hist
    }
    try:
        kw["params"] = json.loads(h5.attrs.get("parameters", "{}"))
    except (TypeError, ValueError) as exc:
        raise TheoryFormatError(f"{path}: attribute 'parameters' is not JSON ({exc})") from exc
    kw.update(read_attr_groups(h5))
    own = {k: kw.pop(k) for k in ("n_fabrics", "n_fabrics_dropped", "mean_ess")}
    pop = one_population(
        **own, **{k: kw[k] for k in ("P_f", "P_s", "P_t", "sigma", "beta", "fit_status", "history")}
    )
    return TheoryResult(**kw, closure=closure_of(kw["mode"]), populations={4: pop})


# ----------------------------------------------------------------------------------------------
# Theory files by Z
# ----------------------------------------------------------------------------------------------

#: The ``kind`` attribute of a theory file by Z (a Z = 4 file has none).
KIND = "mixture"
#: Format version of a theory file by Z.
#: 2: every dataset checksummed with units and description, the metadata sealed, made_from.
#: 3: ``densities/P_fx`` (f_x/<f>), formerly ``P_x``: one name per normalisation.
MIXTURE_FORMAT_VERSION = 3
#: units and description of every dataset of a file by Z (name in a population group, or
#: group/name)
_BY_Z_DOCS = {
    "grids/f_edges": ("1", "bin edges of f/<f> (the mixture's mean contact force)"),
    "grids/phi_edges": ("rad", "bin edges of the folded contact angle in [0, pi/2]"),
    "grids/fx_edges": ("1", "bin edges of f_x/<f>"),
    "grids/s_edges": ("1", "bin edges of s = (w_x - w_y)/t"),
    "grids/t_edges": (
        "1",
        "bin edges of t in units of its mean (the mixture's for densities/P_t, "
        "the population's for populations/Z<k>/P_t)",
    ),
    "densities/P_ftheta": (
        "1/rad",
        "joint density of (f/<f>, theta) of the mixture's contact ends "
        "per unit f/<f> per radian of theta",
    ),
    "densities/P_f": ("1", "density of f/<f> over the mixture's contact ends"),
    "densities/P_fx": ("1", "density of f_x/<f> over the mixture's contact ends"),
    "densities/P_s": ("1", "density of s over every grain of every population"),
    "densities/P_t": ("1", "density of t/<t> over every grain of every population"),
    "P_f": ("1", "density of f/<f> over this population's contact ends"),
    "P_s": ("1", "density of s over this population's grains"),
    "P_t": ("1", "density of t/<t>_Z over this population's grains"),
    "history/l1": ("1", "L1 change of the contact-end masses of P_ftheta per iteration"),
    "history/lambda": ("1/<f>", "the multiplier per iteration"),
    "history/mean_force": (
        "<f>",
        "mean contact force of the weighted ensemble in the units of "
        "the P that weighted it (1 by construction)",
    ),
    "history/identity": ("1", "lambda <t> - (<Z> - 4)/2 per iteration (0 at a true fixed point)"),
    "history/sigma": ("1", "sigma (mle) of the population per iteration"),
    "history/beta_mle": ("1", "beta (mle) of the population per iteration"),
    "history/beta_moments": ("1", "beta (moments) of the population per iteration"),
    "history/mean_ess": ("1", "mean per-fabric effective sample size per iteration"),
}
_EDGES = {
    "P_ftheta": ["grids/f_edges", "grids/phi_edges"],
    "P_f": ["grids/f_edges"],
    "P_fx": ["grids/fx_edges"],
    "P_s": ["grids/s_edges"],
    "P_t": ["grids/t_edges"],
}
_GRIDS = ("f_edges", "phi_edges", "fx_edges", "s_edges", "t_edges")
_ROOT = (
    ("loading", str),
    ("mode", str),
    ("closure", str),
    ("converged", bool),
    ("iterations", int),
    ("lambda", float),
    ("mean_z", float),
    ("mean_t", float),
    ("identity_lhs", float),
    ("identity_rhs", float),
    ("n_loads", int),
    ("seed", int),
    ("fabric_source", str),
)
_POP = (
    ("z", int),
    ("fraction", float),
    ("n_fabrics", int),
    ("n_fabrics_dropped", int),
    ("n_available", int),
    ("small_sample", bool),
    ("mean_ess", float),
    ("mean_t", float),
)


def _write_fits(attrs, sigma, beta, status):
    for q, d in (("sigma", sigma), ("beta", beta)):
        for k, v in d.items():
            attrs[f"{q}_{k}"] = v
            attrs[f"{q}_{k}_status"] = status.get(f"{q}_{k}", "fitted")


def _write(group, name, data, doc_key):
    from ..formats import h5io

    units, doc = _BY_Z_DOCS[doc_key]
    extra = {"bin_edges": json.dumps(_EDGES[name])} if name in _EDGES else {}
    h5io.write_dataset(
        group, name, np.asarray(data, dtype=np.float64), units=units, description=doc, **extra
    )


def _write_by_z(h5, res: TheoryResult) -> None:
    """The groups and attributes of a theory file by Z (module docstring)."""
    h5.attrs["kind"] = KIND
    h5.attrs["format_version"] = MIXTURE_FORMAT_VERSION
    for k, _ in _ROOT:
        h5.attrs[k] = getattr(res, "lambda_" if k == "lambda" else k)
    g = h5.create_group("grids")
    for n in _GRIDS:
        _write(g, n, getattr(res, n), f"grids/{n}")
    d = h5.create_group("densities")
    for n in ("P_ftheta", "P_f", "P_fx"):
        _write(d, n, getattr(res, n), f"densities/{n}")
    _write(d, "P_s", res.P_s, "densities/P_s")
    _write(d, "P_t", res.P_t, "densities/P_t")
    _write_fits(h5.create_group("fits").attrs, res.sigma, res.beta, res.fit_status)
    pg = h5.create_group("populations")
    for z, p in sorted(res.populations.items()):
        gz = pg.create_group(f"Z{z}")
        for k, _ in _POP:
            gz.attrs[k] = getattr(p, k)
        _write_fits(gz.attrs, p.sigma, p.beta, p.fit_status)
        for k, v in p.spread.items():
            gz.attrs[f"spread_{k}"] = v
        for n in ("P_f", "P_s", "P_t"):
            _write(gz, n, getattr(p, n), n)
        hz = gz.create_group("history")
        for k, v in p.history.items():
            _write(hz, k, v, f"history/{k}")
    ex = h5.create_group("excluded")
    for z, n in sorted(res.excluded.items()):
        ex.attrs[f"Z{z}"] = int(n)
    hg = h5.create_group("history")
    for k, v in res.history.items():
        _write(hg, k, v, f"history/{k}")


def _get(path, attrs, name, typ, where=""):
    if name not in attrs:
        raise TheoryFormatError(
            f"{path}: attribute {where}{name!r} is missing; rerun the theory rule"
        )
    v = attrs[name]
    v = v.item() if hasattr(v, "item") else v
    v = v.decode() if isinstance(v, bytes) else v
    return typ(v)


def _dataset(path, h5, name, shape=None, finite=True):
    from ..formats import h5io

    a = np.asarray(
        h5io.read_dataset(
            h5,
            name,
            path=path,
            error=TheoryFormatError,
            kind="f",
            ndim=None if shape is None else len(shape),
            shape=shape,
        ),
        dtype=np.float64,
    )
    if finite and not np.all(np.isfinite(a)):
        raise TheoryFormatError(f"{path}: '{name}' holds non-finite values")
    return a


def _read_fits(path, attrs, where):
    missing = [n for n in _fit_names() if n not in attrs or f"{n}_status" not in attrs]
    if missing:
        raise TheoryFormatError(f"{path}: fit(s) {where}{missing} missing")
    return (
        {e: float(attrs[f"sigma_{e}"]) for e in SIGMA_ESTIMATORS},
        {e: float(attrs[f"beta_{e}"]) for e in BETA_ESTIMATORS},
        {n: str(attrs[f"{n}_status"]) for n in _fit_names()},
    )


def _read_by_z(path, h5) -> TheoryResult:
    """A theory file by Z, open as ``h5``: one population per coordination number solved."""
    from ..formats import h5io

    kind = _get(path, h5.attrs, "kind", str) if "kind" in h5.attrs else "z4"
    if kind != KIND:
        raise TheoryFormatError(
            f"{path}: records mode {h5.attrs['mode']!r} (a theory by Z) "
            f"but is a theory file of kind {kind!r}, not {KIND!r}"
        )
    h5io.format_version(
        h5, path, TheoryFormatError, MIXTURE_FORMAT_VERSION, "rerun the theory rule"
    )
    h5io.check_seal(h5, path, TheoryFormatError)
    kw = {("lambda_" if k == "lambda" else k): _get(path, h5.attrs, k, t) for k, t in _ROOT}
    for n in _GRIDS:
        kw[n] = _dataset(path, h5, f"grids/{n}", (None,))
        if kw[n].size < 2 or np.any(np.diff(kw[n]) <= 0):
            raise TheoryFormatError(f"{path}: 'grids/{n}' is not increasing 1-D bin edges")
    nf, nphi, nx = kw["f_edges"].size - 1, kw["phi_edges"].size - 1, kw["fx_edges"].size - 1
    ns, nt = kw["s_edges"].size - 1, kw["t_edges"].size - 1
    kw["P_ftheta"] = _dataset(path, h5, "densities/P_ftheta", (nf, nphi))
    kw["P_f"] = _dataset(path, h5, "densities/P_f", (nf,))
    kw["P_fx"] = _dataset(path, h5, "densities/P_fx", (nx,))
    if "fits" not in h5:
        raise TheoryFormatError(f"{path}: group 'fits' is missing")
    sig, bet, st = _read_fits(path, h5["fits"].attrs, "fits@")
    kw.update(
        P_s=_dataset(path, h5, "densities/P_s", (ns,)),
        P_t=_dataset(path, h5, "densities/P_t", (nt,)),
        sigma=sig,
        beta=bet,
        fit_status=st,
    )
    if "populations" not in h5 or not len(h5["populations"]):
        raise TheoryFormatError(f"{path}: no 'populations' group or no population in it")
    pops = {}
    for name, gz in h5["populations"].items():
        where = f"populations/{name}@"
        pk = {k: _get(path, gz.attrs, k, t, where) for k, t in _POP}
        pk["sigma"], pk["beta"], pk["fit_status"] = _read_fits(path, gz.attrs, where)
        pk["spread"] = {
            k[len("spread_") :]: float(v) for k, v in gz.attrs.items() if k.startswith("spread_")
        }
        base = f"populations/{name}"
        pk["P_f"] = _dataset(path, h5, f"{base}/P_f", (nf,))
        pk["P_s"] = _dataset(path, h5, f"{base}/P_s", (ns,))
        pk["P_t"] = _dataset(path, h5, f"{base}/P_t", (nt,))
        pk["history"] = {
            k: _dataset(path, h5, f"{base}/history/{k}", (None,), False) for k in POP_HISTORY_NAMES
        }
        if name != f"Z{pk['z']}":
            raise TheoryFormatError(f"{path}: group {name!r} holds z = {pk['z']}")
        pops[pk["z"]] = PopulationResult(**pk)
    kw["populations"] = dict(sorted(pops.items()))
    kw["excluded"] = (
        {int(k[1:]): int(v) for k, v in h5["excluded"].attrs.items()} if "excluded" in h5 else {}
    )
    # history: NaN where a quantity is undefined (the start's L1 change, an unfitted beta)
    kw["history"] = {
        k: _dataset(path, h5, f"history/{k}", (None,), False) for k in MIXTURE_HISTORY_NAMES
    }
    kw["params"] = json.loads(h5.attrs.get("parameters", "{}"))
    kw.update(read_attr_groups(h5))
    return TheoryResult(**kw)
