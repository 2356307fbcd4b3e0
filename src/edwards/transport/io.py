"""Theory files: write and read ``results/<scene>/theory/<loading>.h5`` (layout in the package
docstring)."""

from __future__ import annotations

import json
from pathlib import Path

from .fitting import BETA_ESTIMATORS, BETA_PAPER_ESTIMATOR, SIGMA_ESTIMATORS
from .solver import TransportResult

FORMAT_VERSION = 1

_ARRAYS = {"grids": ("f_edges", "phi_edges", "fx_edges", "s_edges", "t_edges"),
           "densities": ("P_ftheta", "P_f", "P_x", "P_s", "P_t")}
_SCALARS = ("loading", "mode", "ratio_target", "ratio_achieved", "lambda_x", "lambda_y",
            "converged", "iterations", "n_fabrics", "n_fabrics_dropped", "n_loads", "seed",
            "fabric_source", "mean_ess")


def write_theory(result: TransportResult, path, extra_params: dict | None = None) -> Path:
    """Write ``result`` to ``path`` atomically (temporary file in the same folder, then
    ``os.replace``); layout in the module docstring. ``extra_params`` joins the recorded
    parameters (e.g. the scene's theory config)."""
    import h5py

    from ..atomic import atomic_path
    from ..provenance import h5_attrs

    path = Path(path)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        h5.attrs["format_version"] = FORMAT_VERSION
        for k in _SCALARS:
            h5.attrs[k] = getattr(result, k)
        h5.attrs["beta_paper_estimator"] = BETA_PAPER_ESTIMATOR
        for grp, names in _ARRAYS.items():
            gr = h5.create_group(grp)
            for n in names:
                gr.create_dataset(n, data=getattr(result, n))
        fits = h5.create_group("fits")
        for k, v in result.sigma.items():
            fits.attrs[f"sigma_{k}"] = v
        for k, v in result.beta.items():
            fits.attrs[f"beta_{k}"] = v
        hg = h5.create_group("history")
        for k, v in result.history.items():
            hg.create_dataset(k, data=v)
        params = dict(result.params)
        if extra_params:
            params.update(extra_params)
        h5_attrs(h5, params)
    return path


class TheoryFormatError(ValueError):
    """A theory file that is missing, truncated, corrupted or of another format version."""


def read_theory(path) -> TransportResult:
    """Read a theory file written by :func:`write_theory` into a :class:`TransportResult`.

    Raises :class:`TheoryFormatError` naming the file if it is missing, not readable as HDF5
    (truncated, corrupted) or of another format version.
    """
    import h5py

    if not Path(path).exists():
        raise TheoryFormatError(f"{path}: no such theory file")
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise TheoryFormatError(f"{path}: not a readable HDF5 file ({exc})") from exc
    with h5:
        fv = int(h5.attrs.get("format_version", -1))
        if fv != FORMAT_VERSION:
            raise TheoryFormatError(f"{path}: format_version {fv} is not the supported "
                                    f"{FORMAT_VERSION}; rerun the transport rule")
        kw = {}
        for k in _SCALARS:
            v = h5.attrs[k]
            kw[k] = v.item() if hasattr(v, "item") else v
        kw["converged"] = bool(kw["converged"])
        for grp, names in _ARRAYS.items():
            for n in names:
                kw[n] = h5[grp][n][()]
        kw["sigma"] = {e: float(h5["fits"].attrs[f"sigma_{e}"]) for e in SIGMA_ESTIMATORS}
        kw["beta"] = {e: float(h5["fits"].attrs[f"beta_{e}"]) for e in BETA_ESTIMATORS}
        kw["history"] = {k: h5["history"][k][()] for k in h5["history"]}
        kw["params"] = json.loads(h5.attrs.get("parameters", "{}"))
    return TransportResult(**kw)
