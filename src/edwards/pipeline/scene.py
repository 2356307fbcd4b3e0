"""A scene as one value: everything the workflow, the figures and the report decide about a
scene from its configuration, computed once (:meth:`Scene.from_config`).

The decisions (each defined here and nowhere else):

* **anisotropic** -- :func:`anisotropic_loading`, the one decision: the loading the figures
  and the report compare with the DEM is anisotropic when the scene's ``stress_ratio``, a
  packing's recorded stress ratio or a ratio target of the figure loading is not 1
  (:func:`is_anisotropic`, defined in :mod:`edwards.base.isotropy` for every stage: a ratio is
  isotropic iff it is within :data:`ISOTROPIC_RTOL` of 1, rounding only). A scene's
  configuration (:attr:`Scene.anisotropic`) asks it with the figure loading's configured ratio
  (``from_tables``, the DEM's measured ratio known only from the tables, counts as
  anisotropic); the figures (:mod:`edwards.figures.specs`) and the report
  (:mod:`edwards.report.build`, :func:`edwards.report.sections.build_report`) ask it with the
  ratio targets their theory files record.
* **stress_ratio** -- the scene's ``stress_ratio``, :data:`STRESS_RATIO_DEFAULT` (isotropic)
  when absent (:func:`stress_ratio`; the schema's default is the same number).
* **figure_loading** -- :func:`figure_loading`: the loading the figures and the report's
  verdicts compare with the DEM, ``"isotropic"`` if the scene lists it, else its first.
* **headline_mode** -- :func:`edwards.transport.modes.headline` of the scene's
  ``theory.modes``: the paper's mode if listed, else the first.
* **dem** -- the DEM's parameters (the keywords of :func:`edwards.dem.pack` besides the seed),
  one mapping from the scene's keys and the shared ``dem:`` block
  (:data:`edwards.pipeline.config.DEM_PARAMETERS`, :func:`dem_spec`).
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Mapping, Sequence

from .config import DEM_PARAMETERS, LADDER, MINIMISER_DEFAULT, STRESS_RATIO_DEFAULT, normal_ladder
from ..base.isotropy import ISOTROPIC_RTOL, is_anisotropic  # noqa: F401  (the one predicate)
from ..transport import modes as _modes

__all__ = [
    "ISOTROPIC_RTOL",
    "STRESS_RATIO_DEFAULT",
    "Scene",
    "anisotropic_loading",
    "dem_spec",
    "figure_loading",
    "is_anisotropic",
    "stress_ratio",
]


def stress_ratio(scene: Mapping) -> float:
    """The scene's target :math:`\\sigma_{xx}/\\sigma_{yy}` (:data:`STRESS_RATIO_DEFAULT` when
    the mapping has none)."""
    return float(scene.get("stress_ratio", STRESS_RATIO_DEFAULT))


def figure_loading(loadings: Sequence[str]) -> str:
    """The loading whose theory the figures (and the report's verdicts) compare with the DEM:
    ``"isotropic"`` if ``loadings`` lists it, else the first; ValueError if empty."""
    loadings = list(loadings)
    if not loadings:
        raise ValueError("the scene lists no loading")
    return "isotropic" if "isotropic" in loadings else loadings[0]


def dem_spec(scene: Mapping, dem: Mapping) -> dict:
    """The DEM's parameters of a scene, in the order of
    :data:`edwards.pipeline.config.DEM_PARAMETERS`: the scene's keys and the shared ``dem:`` block's
    (``dem``), ``stress_ratio`` defaulted by :func:`stress_ratio`, ``ladder`` only when it is not
    the default :data:`LADDER` (as a list of floats; so the mapping of every scene made before
    the key existed, the ``pack`` rule's params, is unchanged). KeyError naming a missing key."""
    spec = {}
    for k, where in DEM_PARAMETERS.items():
        src = scene if where == "scene" else dem
        if k == "stress_ratio":
            spec[k] = stress_ratio(scene)
        elif k == "minimiser":
            spec[k] = scene.get("minimiser", MINIMISER_DEFAULT)
        elif k == "ladder":
            ladder = normal_ladder(scene.get("ladder", LADDER))
            if ladder != LADDER:
                spec[k] = list(ladder) if isinstance(ladder, tuple) else ladder
        elif k not in src:
            raise KeyError(
                f"{'scene' if where == 'scene' else 'dem'} key {k!r} is missing (a DEM parameter)"
            )
        else:
            spec[k] = src[k]
    return spec


def anisotropic_loading(
    ratio_targets: Sequence = (), stress_ratio: float | None = None, packing_ratios: Sequence = ()
) -> bool:
    r"""The one anisotropy decision (module docstring): True if any of the figure loading's
    ratio targets :math:`\langle w_x\rangle/\langle w_y\rangle` (``ratio_targets``: one per
    theory mode, or the loading's configured ratio), the scene's ``stress_ratio``
    :math:`\sigma_{xx}/\sigma_{yy}` or a packing's recorded stress ratio (``packing_ratios``)
    differs from 1 (:func:`is_anisotropic`; None: not known, taken as 1). A ratio target that
    is not a number (``from_tables``, :data:`edwards.transport.anisotropy.FROM_TABLES`: the DEM's
    measured ratio) counts as anisotropic."""
    targets = list(ratio_targets)
    if any(
        r is not None and (isinstance(r, bool) or not isinstance(r, numbers.Real)) for r in targets
    ):
        return True
    return is_anisotropic(stress_ratio, *targets, *packing_ratios)


@dataclasses.dataclass(frozen=True)
class Scene:
    """One scene of a validated config (:meth:`from_config`).

    name : the scene's name (``results/<name>/...``).
    scene : the scene's mapping (as validated; not copied).
    seeds : one packing per seed.
    loadings : names of the loadings the theory is solved for.
    modes : the theory modes solved (``theory.modes``), in the scene's order.
    stress_ratio : target sigma_xx / sigma_yy of the DEM.
    anisotropic : the configuration may be anisotropic (:func:`anisotropic_loading` of the
        figure loading's configured ratio and the DEM's stress ratio; module docstring).
    headline_mode : the mode that stands for the paper's theory.
    figure_loading : the loading the figures and the verdicts compare with.
    dem : the DEM's parameters (:func:`dem_spec`; a fresh dict).
    """

    name: str
    scene: Mapping
    seeds: tuple[int, ...]
    loadings: tuple[str, ...]
    modes: tuple[str, ...]
    stress_ratio: float
    anisotropic: bool
    headline_mode: str | None
    figure_loading: str
    dem: Mapping

    @classmethod
    def from_config(cls, config: Mapping, name: str) -> "Scene":
        """The scene ``name`` of a schema-validated config (``config["scenes"][name]``, with
        the top-level ``loadings`` and ``dem``). ValueError naming the key for an unknown
        scene, loading or theory mode."""
        scenes = config["scenes"]
        if name not in scenes:
            raise ValueError(f"scene {name!r} does not exist (defined: {sorted(scenes)})")
        sc = scenes[name]
        loadings = tuple(sc["loadings"])
        defined = config.get("loadings", {})
        for lname in loadings:
            if lname not in defined:
                raise ValueError(
                    f"scenes.{name}.loadings: loading {lname!r} is not defined "
                    f"under `loadings:` (defined: {sorted(defined)})"
                )
        modes = tuple(sc["theory"]["modes"])
        for m in modes:
            try:
                _modes.get(m)
            except ValueError as exc:
                raise ValueError(f"scenes.{name}.theory.modes: {exc}") from None
        ratio = stress_ratio(sc)
        fig = figure_loading(loadings)
        aniso = anisotropic_loading([(defined.get(fig) or {}).get("ratio", 1.0)], ratio)
        return cls(
            name=name,
            scene=sc,
            seeds=tuple(sc["seeds"]),
            loadings=loadings,
            modes=modes,
            stress_ratio=ratio,
            anisotropic=aniso,
            headline_mode=_modes.headline(modes),
            figure_loading=fig,
            dem=dem_spec(sc, config.get("dem", {})),
        )
