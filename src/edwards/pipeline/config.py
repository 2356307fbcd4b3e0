"""Cross-field validation of a scene, run before any job starts.

The JSON schema (``workflow/schemas/config.schema.yaml``) checks types and fills defaults;
the checks here need more than one field or some physics. Every message names the key and
the offending value.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

from ..base.isotropy import is_anisotropic

# the DEM's own limits (edwards.dem.limits), re-exported; check_scene refuses a scene that the
# DEM would refuse by calling the DEM's own check (DemSpec.check) with the config's key paths
from ..dem.limits import (
    DIAMETER_RANGE,  # noqa: F401
    DT_MAX,  # noqa: F401
    DT_STABILITY_LIMIT,  # noqa: F401
    LADDER,
    MINIMISER_DEFAULT,  # noqa: F401
    MINIMISERS,  # noqa: F401
    PRESSURE_MAX,  # noqa: F401
    ROUNDING_UNITS,  # noqa: F401
    STRESS_RATIO_DEFAULT,
    STRESS_RATIO_RANGE,  # noqa: F401
    mean_d2,
    normal_ladder,
    precision_floor,  # noqa: F401
)
from ..dem.spec import DemSpec


#: Scene and loading names: the wildcard pattern of every path (``results/<scene>/...``).
#: No leading '.': ``.``, ``..`` and hidden names would leave ``results/`` or hide outputs.
NAME_PATTERN = r"[A-Za-z0-9_-][A-Za-z0-9_.-]*"
#: Names that are taken at the top level of ``results/`` (and of ``logs/``,
#: ``benchmarks/``) by something other than a scene: this folder's README and the
#: speed-accuracy study's own folder (rule ``tradeoff_table``).
RESERVED_NAMES = {
    "README.md": "the description of results/",
    "tradeoff": "the folder of the speed-accuracy study",
}

#: Largest seed: numpy's generator takes any non-negative integer, but seeds are stored as
#: int64 HDF5 attributes and table columns.
SEED_MAX = 2**63 - 1

#: Packing fraction used to estimate the cell side before packing (blocked packings of the
#: paper's bidisperse range reach 0.82-0.84; the estimate only decides whether the interior
#: left by the boundary layer is empty).
PACKING_FRACTION_ESTIMATE = 0.84

#: The DEM's parameters: the keywords of :func:`edwards.dem.pack` besides the seed (and its
#: progress/diagnostic switches), in the order a packing records them, each with where the
#: config holds it: ``"scene"`` (a key of the scene) or ``"dem"`` (the top-level ``dem:``
#: block shared by every scene). One spec per scene: :func:`edwards.pipeline.scene.dem_spec`.
DEM_PARAMETERS = {
    "n_grains": "scene",
    "diameter_min": "scene",
    "diameter_max": "scene",
    "pressure": "scene",
    "force_tolerance": "scene",
    "pressure_tolerance": "scene",
    "dt_max": "dem",
    "max_steps": "dem",
    "stress_ratio": "scene",
    "minimiser": "scene",
    "ladder": "scene",
}
#: Scene keys that determine a packing (besides the seed and the shared ``dem:`` settings).
DEM_KEYS = tuple(k for k, where in DEM_PARAMETERS.items() if where == "scene")


def dem_key_value(scene: Mapping, k: str):
    """The value of DEM key ``k`` of ``scene`` as packings are compared (reuse, generated
    scenes): ``ladder`` normalised (:func:`edwards.dem.limits.normal_ladder`: a list and a
    tuple of the same pressures are one ladder) and :data:`LADDER` where the scene has none;
    every other key as the scene gives it (KeyError if missing)."""
    if k == "ladder":
        return normal_ladder(scene.get("ladder", LADDER))
    return scene[k]


def dem_keys_differ(a: Mapping, b: Mapping) -> list[str]:
    """The DEM keys (:data:`DEM_KEYS`, in order) in which scenes ``a`` and ``b`` differ
    (:func:`dem_key_value`): packings of one are not packings of the other."""
    return [k for k in DEM_KEYS if dem_key_value(a, k) != dem_key_value(b, k)]


#: Largest number of values (mappings, lists and scalars, counted with repetition) of a
#: config: a YAML alias bomb would otherwise take minutes and gigabytes to validate and to
#: print in an error message; the shipped config has about 500.
CONFIG_VALUES_MAX = 100_000

#: Keys that must be integers wherever they appear in a scene (the schema's ``integer``
#: also accepts 400.0). Dotted paths below ``scenes.<name>``.
INTEGER_KEYS = (
    "n_grains",
    "theory.n_fabrics",
    "theory.n_loads",
    "theory.seed",
    "theory.max_iterations",
    "fit.n_bootstrap",
    "fit.seed",
    "fit.min_samples",
    "report.n_bootstrap",
    "report.seed",
    "figures.n_resample",
)

#: Memory of one pack job (MB): the interpreter and numba (~300 MB) plus ~20 kB per grain,
#: about twice the measured peak (180-310 MB at 17,000 grains; README, "On a cluster").
PACK_MEMORY_BASE_MB = 300
PACK_MEMORY_PER_GRAIN_MB = 1.0 / 50


class ConfigError(ValueError):
    """A configuration value that cannot be run; the message names the key and the value."""


def pack_memory_mb(n_grains: int) -> int:
    """Memory request of one pack job for ``n_grains`` grains, in MB (the rule ``pack``'s
    ``mem_mb`` and the check of ``n_grains`` against the machine)."""
    return int(PACK_MEMORY_BASE_MB + n_grains * PACK_MEMORY_PER_GRAIN_MB)


def machine_memory_mb() -> float:
    """Physical memory of this machine in MB (inf where the OS does not say)."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError, AttributeError):
        return math.inf


def check_size(config, limit: int = CONFIG_VALUES_MAX) -> None:
    """Refuse a config of more than ``limit`` values before it is validated (aliases are
    counted once per use, as a validator and an error message would expand them)."""
    count = 0
    stack = [config]
    while stack:
        v = stack.pop()
        count += 1
        if count > limit:
            raise ConfigError(
                f"the config holds more than {limit} values (YAML aliases "
                f"expanding?): refused before validation"
            )
        if isinstance(v, Mapping):
            stack.extend(v.values())
        elif isinstance(v, (list, tuple)):
            stack.extend(v)


def check_finite(obj, where: str = "") -> None:
    """Refuse NaN and infinities anywhere in a config (the schema's bounds let NaN through:
    every comparison with NaN is false). The message names the dotted key."""
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ConfigError(f"{where or 'config'} = {obj!r}: every number must be finite")
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            check_finite(v, f"{where}.{k}" if where else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            check_finite(v, f"{where}[{i}]")


def _get(scene: Mapping, dotted: str):
    v = scene
    for part in dotted.split("."):
        if not isinstance(v, Mapping) or part not in v:
            return None
        v = v[part]
    return v


def interior_estimate(
    n_grains: int,
    diameter_min: float,
    diameter_max: float,
    boundary_width: float,
    packing_fraction: float = PACKING_FRACTION_ESTIMATE,
) -> float:
    r"""Expected number of grains kept by a boundary layer of ``boundary_width`` mean diameters.

    The cell side is :math:`L = \sqrt{N\pi\langle d^2\rangle/(4\phi)}`; centres fill the
    square of side :math:`L - \langle d\rangle` uniformly, and a grain is kept iff its
    centre is farther than :math:`w = b\langle d\rangle` from every wall, so about
    :math:`N\,[(L - 2w)/(L - \langle d\rangle)]^2` grains remain (0 if :math:`L \le 2w`).
    """
    d_mean = 0.5 * (diameter_min + diameter_max)
    box = math.sqrt(
        n_grains * math.pi * mean_d2(diameter_min, diameter_max) / (4.0 * packing_fraction)
    )
    inner = box - 2.0 * boundary_width * d_mean
    if inner <= 0:
        return 0.0
    return n_grains * min(1.0, inner / max(box - d_mean, 1e-300)) ** 2


#: Longest scene or loading name: each is one file or folder name of its outputs (a theory
#: file ``<loading>_<mode>.h5``, a tradeoff scene ``<scene>_<knob>...``), and file systems
#: allow 255 bytes a name.
MAX_NAME_LENGTH = 100


def check_name(kind: str, name) -> None:
    """Refuse a scene or loading name that the wildcards of the output paths cannot match,
    that starts with '.' (``.``, ``..`` or hidden: paths would leave ``results/`` or be
    hidden), that is longer than :data:`MAX_NAME_LENGTH` or that is reserved
    (:data:`RESERVED_NAMES`, compared ignoring case)."""
    if not isinstance(name, str) or re.fullmatch(NAME_PATTERN, name) is None:
        raise ConfigError(
            f"{kind} name {name!r} does not match {NAME_PATTERN} (letters, "
            f"digits, '_', '.', '-', not starting with '.'): its output paths "
            f"could not be built, or would leave results/ or be hidden"
        )
    if len(name.encode()) > MAX_NAME_LENGTH:
        raise ConfigError(
            f"{kind} name {name[:40]!r}... is {len(name.encode())} characters "
            f"long, more than {MAX_NAME_LENGTH}: it is part of its output "
            f"files' names, and file systems allow 255 bytes a name; choose a "
            f"shorter name"
        )
    if kind == "scene" and name.lower() in {r.lower() for r in RESERVED_NAMES}:
        reserved = {r.lower(): why for r, why in RESERVED_NAMES.items()}[name.lower()]
        raise ConfigError(
            f"scene name {name!r} is reserved: results/{name} is {reserved}; choose another name"
        )


def check_scene(
    name: str,
    scene: Mapping,
    dem: Mapping | None = None,
    loadings: Mapping | None = None,
    *,
    memory_mb: float | None = None,
) -> None:
    """Raise :class:`ConfigError` if ``scene`` cannot be run.

    Parameters
    ----------
    name : scene name, used in messages as ``scenes.<name>.<key>``.
    scene : the scene mapping after schema validation (defaults filled).
    dem : the top-level ``dem`` mapping (``dt_max``, ``max_steps``), optional.
    loadings : the top-level ``loadings`` mapping, optional; every name in
        ``scene['loadings']`` must be a key of it.
    memory_mb : memory a pack job may use (default: this machine's, :func:`machine_memory_mb`).
    """

    def key(k):
        return f"scenes.{name}.{k}"

    check_finite(scene, f"scenes.{name}")
    _check_integers(key, scene)
    _check_memory(key, scene, memory_mb)
    _check_dem(key, scene, dem)
    _check_seeds(key, scene)
    bw = scene["boundary_width"]
    if not (bw >= 0 and math.isfinite(bw)):
        raise ConfigError(f"{key('boundary_width')} = {bw!r}: must be >= 0")
    _check_interior(key, scene)
    _check_modes(key, scene)
    _check_fne_memory(key, scene)
    _check_settings(key, scene)
    if "loadings" in scene and not list(scene["loadings"]):
        raise ConfigError(
            f"{key('loadings')}: lists no loading; list at least one key of the "
            f"top-level `loadings:` (or leave the key out: [isotropic])"
        )
    if loadings is not None:
        for lname in scene.get("loadings", []):
            if lname not in loadings:
                raise ConfigError(
                    f"{key('loadings')}: loading {lname!r} is not defined under "
                    f"`loadings:` (defined: {sorted(loadings)})"
                )


def _check_integers(key, scene: Mapping) -> None:
    """Every key of :data:`INTEGER_KEYS` present is an int (400.0 and True are not)."""
    for k in INTEGER_KEYS:
        v = _get(scene, k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
            raise ConfigError(
                f"{key(k)} = {v!r}: must be an integer (write {int(v)})"
                if isinstance(v, float) and v.is_integer()
                else f"{key(k)} = {v!r}: must be an integer"
            )


def _check_memory(key, scene: Mapping, memory_mb: float | None) -> None:
    """A pack job that fits the memory (``memory_mb``, default this machine's)."""
    n = scene["n_grains"]
    need_mb, have_mb = pack_memory_mb(n), (machine_memory_mb() if memory_mb is None else memory_mb)
    if need_mb > have_mb:
        raise ConfigError(
            f"{key('n_grains')} = {n!r}: one pack job needs about "
            f"{need_mb:.3g} MB (edwards.pipeline.config.pack_memory_mb), more than "
            f"the {have_mb:.3g} MB of this machine"
        )


def _check_fne_memory(key, scene: Mapping) -> None:
    """A scene listing the mode ``fne`` whose sampling of one packing would need more than
    ``fne.max_memory_gb`` is refused before any job (:func:`edwards.fne.cost.estimate`: the
    null-space dimension k from the measured pressure scaling, k/N ~ 0.022 (p/1e-4)^0.54,
    i.e. k ~ N (<Z> - 4) / 2; memory three (M, k) float64 arrays)."""
    if "fne" not in (scene.get("theory") or {}).get("modes", ()):
        return
    from ..fne import cost

    f = scene.get("fne") or {}
    e = cost.estimate(scene["n_grains"], scene["pressure"], f)
    limit = float(f.get("max_memory_gb", 4.0))
    need = e["memory_bytes"] / 2**30
    if need > limit:
        raise ConfigError(
            f"{key('fne.max_memory_gb')} = {limit:g}: the force network ensemble of one packing "
            f"({scene['n_grains']} grains at p = {scene['pressure']:g}) needs about {need:.2f} GB "
            f"(estimated k = {e['k']} null-space dimensions x M = {e['contacts']} contacts, "
            f"edwards.fne.cost.estimate) and {e['cpu_seconds'] / 3600:.2g} CPU-hours; use fewer "
            f"grains, a lower pressure, drop the mode fne or raise fne.max_memory_gb"
        )


def _check_dem(key, scene: Mapping, dem: Mapping | None) -> None:
    """The DEM's own check of its parameters (:meth:`edwards.dem.spec.DemSpec.check`, the
    limits of :mod:`edwards.dem.limits`) on the scene's DEM keys and the ``dem:`` block's
    (its defaults where ``dem`` is None), each message naming the config key
    (``scenes.<name>.<key>`` or ``dem.<key>``, :data:`DEM_PARAMETERS`)."""
    blocks = {"scene": scene, "dem": dem or {}}
    values = {k: blocks[where][k] for k, where in DEM_PARAMETERS.items() if k in blocks[where]}

    def dem_key(k):
        return f"dem.{k}" if DEM_PARAMETERS[k] == "dem" else key(k)

    DemSpec(**values).check(dem_key, ConfigError)


def _check_seeds(key, scene: Mapping) -> None:
    """Seeds are distinct integers in [0, :data:`SEED_MAX`]."""
    seeds = list(scene["seeds"])
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= SEED_MAX:
            raise ConfigError(
                f"{key('seeds')}: seed {s!r} is not an integer in [0, 2**63 - 1] "
                f"(seeds are stored as int64)"
            )
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        raise ConfigError(f"{key('seeds')} = {seeds!r}: duplicate seeds {dup}")


def _check_modes(key, scene: Mapping) -> None:
    """Refuse a ``theory.modes`` entry that is not a registered mode a scene may list
    (:mod:`edwards.transport.modes`, ``listable``)."""
    from ..transport import modes

    allowed = modes.names(listable=True)
    for m in (scene.get("theory") or {}).get("modes", ()):
        if m not in allowed:
            raise ConfigError(
                f"{key('theory.modes')}: mode {m!r} is not a theory mode (choose from {allowed})"
            )


def _check_settings(key, scene: Mapping) -> None:
    """The theory, fit, figures and report keys, against the limits of the code that reads
    them (:mod:`edwards.transport`'s minima and separation range, the seed range)."""
    from ..transport import MIN_FABRICS, MIN_LOADS
    from ..transport.fabric import MIN_SEPARATION_RANGE

    for k in ("theory.seed", "fit.seed", "report.seed"):
        v = _get(scene, k)
        if v is not None and not 0 <= v <= SEED_MAX:
            raise ConfigError(
                f"{key(k)} = {v!r}: seeds must lie in [0, 2**63 - 1] (numpy's "
                f"generators take them, HDF5 stores them as int64)"
            )
    th = scene.get("theory")
    if th:
        for k, least in (("n_fabrics", MIN_FABRICS), ("n_loads", MIN_LOADS), ("max_iterations", 1)):
            if k in th and th[k] < least:
                raise ConfigError(
                    f"{key('theory.' + k)} = {th[k]!r}: the solver needs at least {least}"
                )
        lo, hi = MIN_SEPARATION_RANGE
        sep = th.get("min_separation_deg")
        if sep is not None and not lo <= sep < hi:
            raise ConfigError(
                f"{key('theory.min_separation_deg')} = {sep!r}: the synthetic "
                f"fabric needs {lo:g} <= value < {hi:g} (four contacts "
                f"{hi:g} degrees apart fill the circle)"
            )
        for k in ("tolerance_l1", "tolerance_params"):
            if k in th and not th[k] > 0:
                raise ConfigError(f"{key('theory.' + k)} = {th[k]!r}: must be > 0")
        _check_mixture_modes(key, scene, th)
    fig = scene.get("figures") or {}
    if "window_diameters" in fig and not fig["window_diameters"] > 0:
        raise ConfigError(
            f"{key('figures.window_diameters')} = {fig['window_diameters']!r}: must be > 0"
        )


def _check_mixture_modes(key, scene: Mapping, th: Mapping) -> None:
    """The theory by coordination number (``*_by_z`` modes) needs the packings' fabric (its
    populations are the DEM's) and solves isotropic loadings only (one multiplier)."""
    from ..transport import modes

    mixed = [m for m in th.get("modes", ()) if m in modes.MODES and modes.by_z(m)]
    if not mixed:
        return
    if th.get("fabric", "packings") != "packings":
        raise ConfigError(
            f"{key('theory.modes')} lists {mixed}: these modes take every "
            f"coordination number of the packings, but {key('theory.fabric')} = "
            f"{th.get('fabric')!r}; use fabric: packings or drop them"
        )
    if is_anisotropic(scene.get("stress_ratio", STRESS_RATIO_DEFAULT)):
        raise ConfigError(
            f"{key('theory.modes')} lists {mixed}, which solve isotropic "
            f"loadings only, but {key('stress_ratio')} = "
            f"{scene.get('stress_ratio')!r}"
        )


def _check_interior(key, scene: Mapping) -> None:
    """Refuse a scene whose boundary layer leaves (about) fewer grains than a fit needs."""
    n, bw = scene["n_grains"], scene["boundary_width"]
    need = int(scene["fit"]["min_samples"]) if "fit" in scene else 1
    kept = interior_estimate(n, scene["diameter_min"], scene["diameter_max"], bw)
    if kept < need:
        raise ConfigError(
            f"{key('n_grains')} = {n} with {key('boundary_width')} = {bw!r}: the boundary "
            f"layer leaves about {kept:.0f} interior grains, fewer than fit.min_samples = "
            f"{need} (no population could be fitted); use more grains or a narrower "
            f"boundary_width"
        )


def check_config(
    config: Mapping, *, ratios: bool = True, memory_mb: float | None = None
) -> Mapping:
    """Check a schema-validated config before any job: names, every scene, reuse keys and
    (``ratios``) the loading ratios (:func:`check_loading_ratios`).

    Returns the mapping of the chosen scene (``config['scene']``). Raises
    :class:`ConfigError` naming the key and the value.
    """
    check_size(config)
    check_finite({k: v for k, v in config.items() if k != "scenes"})
    name = config["scene"]
    if name not in config["scenes"]:
        raise ConfigError(f"scene = {name!r} does not exist (defined: {sorted(config['scenes'])})")
    for lname in config.get("loadings", {}):
        check_name("loading", lname)
    for sname, scene in config["scenes"].items():
        check_name("scene", sname)
        check_scene(sname, scene, config.get("dem"), config.get("loadings"), memory_mb=memory_mb)
    for sname in config["scenes"]:
        check_reuse(sname, config["scenes"])
    if ratios:
        for sname, scene in config["scenes"].items():
            check_loading_ratios(sname, scene, config["loadings"])
    return config["scenes"][name]


# ----------------------------------------------------------------------------- scene reuse
def reuse_keys(base_name: str, base: Mapping, scene: Mapping) -> dict:
    """``packings_from`` / ``tables_from`` entries for ``scene`` derived from ``base``.

    Packings are reused iff every DEM key (:data:`DEM_KEYS`) is equal and the seeds are a
    subset of the base's; tables iff, in addition, seeds (in order) and ``boundary_width``
    are equal.
    """
    out = {}
    if not dem_keys_differ(scene, base) and set(scene["seeds"]) <= set(base["seeds"]):
        out["packings_from"] = base_name
        if (
            list(scene["seeds"]) == list(base["seeds"])
            and scene["boundary_width"] == base["boundary_width"]
        ):
            out["tables_from"] = base_name
    return out


def assign_reuse(
    base_name: str, base: Mapping, new: dict, others: Sequence[tuple[str, Mapping]] = ()
) -> None:
    """Set ``packings_from`` / ``tables_from`` of the derived scenes ``new`` (in place).

    Scenes are visited by decreasing number of seeds (the base first among equals); a scene
    reuses the first *owner* visited before it (the base, then ``others`` -- existing
    (name, scene) pairs that make their own packings, e.g. another study's generated scenes
    --, then a scene of ``new`` that makes its own packings) with equal DEM keys and a
    superset of its seeds (:func:`reuse_keys`), else it becomes an owner. So no scene reuses
    a scene that reuses another.
    """
    order = sorted(new, key=lambda n: (-len(new[n]["seeds"]), n))
    owners = [(base_name, base), *[(n, s) for n, s in others if not s.get("packings_from")]]
    for name in order:
        sc = new[name]
        for oname, osc in owners:
            keys = reuse_keys(oname, osc, sc)
            if keys:
                sc.update(keys)
                break
        else:
            owners.append((name, sc))


def check_reuse(name: str, scenes: Mapping) -> None:
    """Raise :class:`ConfigError` unless scene ``name``'s ``packings_from``/``tables_from``
    name an existing scene with the same DEM keys (and, for tables, the same seeds and
    boundary width), and the source does not itself reuse another scene."""
    sc = scenes[name]
    for key in ("packings_from", "tables_from"):
        src = sc.get(key)
        if src is None:
            continue
        if src not in scenes:
            raise ConfigError(
                f"scenes.{name}.{key} = {src!r}: no such scene (defined: {sorted(scenes)})"
            )
        other = scenes[src]
        if other.get("packings_from") or other.get("tables_from"):
            raise ConfigError(
                f"scenes.{name}.{key} = {src!r}: that scene reuses another "
                f"scene itself; name the original"
            )
        bad = dem_keys_differ(sc, other)
        if bad:
            raise ConfigError(
                f"scenes.{name}.{key} = {src!r}: {bad[0]} differs "
                f"({dem_key_value(sc, bad[0])!r} vs {dem_key_value(other, bad[0])!r})"
            )
        if not set(sc["seeds"]) <= set(other["seeds"]):
            raise ConfigError(
                f"scenes.{name}.{key} = {src!r}: seeds "
                f"{sorted(set(sc['seeds']) - set(other['seeds']))} are not "
                f"seeds of {src!r}"
            )
        if key == "tables_from" and (
            list(sc["seeds"]) != list(other["seeds"])
            or sc["boundary_width"] != other["boundary_width"]
        ):
            raise ConfigError(
                f"scenes.{name}.tables_from = {src!r}: seeds and "
                f"boundary_width must equal those of {src!r}"
            )


def reuse_scene(scenes: Mapping, scene: str, what: str) -> str:
    """The scene whose ``what`` ("packings" or "tables") scene ``scene`` uses: the one named
    by its ``<what>_from`` key, else ``scene`` itself."""
    if what not in ("packings", "tables"):
        raise ValueError(f"what = {what!r}: 'packings' or 'tables'")
    return scenes[scene].get(f"{what}_from") or scene


# ----------------------------------------------------------------------------- loading ratios
#: Fabrics drawn for the pre-packing test of a loading ratio (a proxy of the packings'
#: fabric; the attainable range depends on the number of load samples per fabric, hardly on
#: the number of fabrics: measured 2.09 / 2.4 / 3.0 at n_loads = 8 / 16 / 128 for both the
#: smoke packings' fabric and hard-core fabrics of 47-60 degrees).
RATIO_TEST_FABRICS = 2000
#: A ratio is refused before packing only if the proxy fails it even when moved this factor
#: towards 1 (the proxy is not the packings' fabric itself; near the edge the theory job
#: decides).
RATIO_TEST_MARGIN = 1.1


def contact_separation_deg(diameter_min: float, diameter_max: float) -> float:
    r"""Smallest angle between two contacts of one disc: a disc of the largest diameter
    touched by two of the smallest that touch each other, :math:`2\arcsin(r/(R + r))`."""
    r, big = 0.5 * diameter_min, 0.5 * diameter_max
    return math.degrees(2.0 * math.asin(r / (big + r)))


def _ratio_attainable(
    ratio: float, theory: Mapping, min_separation_deg: float, n_fabrics: int
) -> bool:
    """Whether the theory's own test (:func:`edwards.transport.solve` with no iteration)
    accepts ``ratio`` on a hard-core synthetic fabric with the scene's load samples."""
    from .. import transport

    rng = transport.stream_rng(int(theory["seed"]), "fabric")
    theta = transport.synthetic_fabric(int(n_fabrics), float(min_separation_deg), rng)
    try:
        transport.solve(
            theta,
            float(ratio),
            n_loads=int(theory["n_loads"]),
            seed=int(theory["seed"]),
            max_iterations=0,
        )
    except ValueError as exc:
        if "not attainable" in str(exc):
            return False
        raise
    return True


def check_loading_ratios(name: str, scene: Mapping, loadings: Mapping) -> None:
    """Refuse, before any packing, a loading ratio that no fabric of the scene's kind attains.

    A synthetic fabric (``theory.fabric: synthetic``) is tested exactly as the theory job will
    draw it; the packings' fabric by a hard-core proxy with the scene's smallest contact
    separation (:func:`contact_separation_deg`), with :data:`RATIO_TEST_MARGIN`. Ratio 1 is
    always attainable (solved at zero multipliers); a ``from_tables`` ratio is known only
    from the tables and is checked by the theory job.
    """
    from ..transport.anisotropy import FROM_TABLES

    th = scene["theory"]
    for lname in scene["loadings"]:
        if loadings[lname]["ratio"] == FROM_TABLES:
            continue  # measured on the DEM tables: checked by the theory job before solving
        ratio = float(loadings[lname]["ratio"])
        if not is_anisotropic(ratio):
            continue
        if th["fabric"] == "synthetic":
            ok = _ratio_attainable(ratio, th, th["min_separation_deg"], th["n_fabrics"])
            tested = ratio
        else:
            tested = ratio / RATIO_TEST_MARGIN if ratio > 1 else ratio * RATIO_TEST_MARGIN
            ok = _ratio_attainable(
                tested,
                th,
                contact_separation_deg(scene["diameter_min"], scene["diameter_max"]),
                min(th["n_fabrics"], RATIO_TEST_FABRICS),
            )
        if not ok:
            raise ConfigError(
                f"loadings.{lname}.ratio = {ratio!r} (scene {name!r}): not attainable by a "
                f"{th['fabric']} fabric with theory.n_loads = {th['n_loads']} (the solver's "
                f"test fails at ratio {tested:.3g}; more load samples per fabric widen the "
                f"range, about 2.1 / 2.4 / 3.0 at 8 / 16 / 128); refused before packing"
            )
