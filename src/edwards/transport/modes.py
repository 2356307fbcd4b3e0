"""The registry of theory modes: one entry per way of solving eqs. (2)-(4).

A :class:`Mode` says what the solver computes (``closure``), how the figures draw it
(``linestyle``) and the report and the legends name it (``label``), whether it is the
paper's theory (``paper``: the headline mode of a scene and of its verdicts), whether it is a
diagnostic rather than a prediction (``diagnostic``: never drawn as the theory, never counted
in a verdict, never a sensitivity closure), whether a scene may list it in ``theory.modes``
(``listable``: every mode but the flat measure, an exact test of the solver) and which grains it
describes (``populations``).

Every decision about a mode goes through :data:`MODES`: the solver's accepted modes
(:data:`edwards.transport.MODES` and :data:`edwards.transport.DIAGNOSTIC_MODES` are
:func:`names`), the config check of ``theory.modes``, the theory rule's wildcard, the
figures' line styles and legends, the report's mode names and the headline rule
(:func:`headline`). The order of :data:`MODES` is the order of registration.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

#: What :attr:`Mode.closure` may be (the load factor the solver computes, ``solver._load_factor``).
CLOSURES = ("full", "separable", "separable_geometric", "flat", "dem_p", "network")
#: What :attr:`Mode.populations` may be: the Z = 4 grains, every Z population of the transport
#: equation, or (``network``) every grain of the packings' own contact networks, sampled by
#: :mod:`edwards.fne` per packing (no transport solve, no loading, no theory file).
POPULATIONS = ("z4", "mixture", "network")


@dataclasses.dataclass(frozen=True)
class Mode:
    """One theory mode.

    name : the mode's name (file names ``<loading>_<name>.h5``, config ``theory.modes``).
    label : legend and report text.
    linestyle : matplotlib line style of its curves (a name, or a dash tuple such as
        ``(0, (1, 3))``).
    closure : what the solver computes, one of :data:`CLOSURES`.
    paper : the paper's theory (the headline mode; at most one registered mode).
    diagnostic : not a prediction (the flat measure; the DEM's P inserted once).
    populations : ``"z4"``: the theory of the Z = 4 grains only (:func:`edwards.transport.solve`);
        ``"mixture"``: of every Z population (:func:`edwards.transport.mixture.solve_mixture`);
        ``"network"``: the force network ensemble of every packing (:mod:`edwards.fne`).
    listable : a scene may list it in ``theory.modes`` (one job and file per loading).
    """

    name: str
    label: str
    linestyle: str | tuple
    closure: str
    paper: bool = False
    diagnostic: bool = False
    populations: str = "z4"
    listable: bool = True

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Mode.name = {self.name!r}: need a non-empty string")
        if self.closure not in CLOSURES:
            raise ValueError(
                f"mode {self.name!r}: closure = {self.closure!r}: choose from {CLOSURES}"
            )
        if self.populations not in POPULATIONS:
            raise ValueError(
                f"mode {self.name!r}: populations = {self.populations!r}: choose from {POPULATIONS}"
            )
        if self.paper and self.diagnostic:
            raise ValueError(f"mode {self.name!r}: the paper's theory cannot be a diagnostic")


#: name -> :class:`Mode`, in the order of registration.
MODES: dict[str, Mode] = {}


def register(mode: Mode) -> Mode:
    """Add ``mode`` to :data:`MODES` and return it; ValueError on a duplicate name, a name
    ending with ``_<another mode>`` (or that another ends with) or a second ``paper`` mode."""
    if not isinstance(mode, Mode):
        raise TypeError(f"register({mode!r}): need a Mode")
    if mode.name in MODES:
        raise ValueError(f"mode {mode.name!r} is already registered")
    # a theory stem <loading>_<mode> must split one way (edwards.base.paths.split_theory_stem)
    clash = [m for m in MODES if mode.name.endswith("_" + m) or m.endswith("_" + mode.name)]
    if clash:
        raise ValueError(
            f"mode {mode.name!r}: a mode name may not end with '_<another mode>' "
            f"(theory files are <loading>_<mode>.h5): clashes with {clash}"
        )
    if mode.paper and any(m.paper for m in MODES.values()):
        raise ValueError(
            f"mode {mode.name!r}: the paper's mode is already "
            f"{next(m.name for m in MODES.values() if m.paper)!r}"
        )
    MODES[mode.name] = mode
    return mode


def get(name: str) -> Mode:
    """The registered mode ``name``; ValueError naming the choices otherwise."""
    try:
        return MODES[name]
    except (KeyError, TypeError):
        raise ValueError(f"mode = {name!r}: choose from {tuple(MODES)}") from None


def names(
    *, populations: str | None = None, diagnostic: bool | None = None, listable: bool | None = None
) -> tuple[str, ...]:
    """Names of the registered modes in registry order, optionally only those with the given
    ``populations``, ``diagnostic`` and/or ``listable`` flag (None: either)."""
    if populations is not None and populations not in POPULATIONS:
        raise ValueError(f"populations = {populations!r}: choose from {POPULATIONS}")
    return tuple(
        m.name
        for m in MODES.values()
        if (populations is None or m.populations == populations)
        and (diagnostic is None or m.diagnostic == diagnostic)
        and (listable is None or m.listable == listable)
    )


def by_z(name: str) -> bool:
    """Whether mode ``name`` is a theory by coordination number: its ``populations`` are
    ``"mixture"`` (every Z population of the packings,
    :func:`edwards.transport.mixture.solve_mixture`; its file has the layout by Z of
    :mod:`edwards.transport.io`). The one by-Z predicate: the config check, the theory job, the
    workflow's file lists, the theory file's writer and reader
    (:func:`edwards.transport.io.records_by_z`, from the mode a file records), the report and
    :mod:`edwards.results` ask it. ValueError naming the choices for an unknown
    mode."""
    return get(name).populations == "mixture"


def headline(modes: Sequence[str]) -> str | None:
    """The headline mode of a list of modes (a scene's ``theory.modes``, the modes solved at
    a loading): the paper's mode if listed, else the first, else None."""
    modes = list(modes)
    for m in modes:
        if m in MODES and MODES[m].paper:
            return m
    return modes[0] if modes else None


register(Mode("full", "theory (full fixed point, eqs. 2-3)", ":", "full"))
register(
    Mode("separable", "theory (the paper's approximation, eq. 4)", "--", "separable", paper=True)
)
register(
    Mode("separable_geometric", "theory (eq. 4, geometric closure)", "-.", "separable_geometric")
)
register(Mode("flat", "flat measure", (0, (1, 3)), "flat", diagnostic=True, listable=False))
# the theory by coordination number (edwards.transport.mixture); in figs. 4 and 5 the paper's
# own fits are dashed and dotted, hence dash-dot and dash-dot-dot
register(
    Mode(
        "separable_by_z",
        "theory by Z, eq. (4) per population",
        "-.",
        "separable",
        populations="mixture",
    )
)
register(
    Mode(
        "full_by_z",
        "theory by Z, full fixed point",
        (0, (4, 1, 1, 1, 1, 1)),
        "full",
        populations="mixture",
    )
)
register(
    Mode(
        "dem_p_by_z",
        "theory by Z, the DEM's P inserted once",
        (0, (1, 2)),
        "dem_p",
        diagnostic=True,
        populations="mixture",
    )
)
# Edwards' flat measure on the packings' own contact networks, no single-grain closure
# (edwards.fne; one job per packing and a merge, not a transport solve)
register(
    Mode(
        "fne",
        "force network ensemble (the packings' own networks)",
        (0, (3, 1)),
        "network",
        populations="network",
    )
)


def transport_names(**kw) -> tuple[str, ...]:
    """:func:`names` of the modes the transport solver runs (``populations`` z4 or mixture)."""
    return tuple(m for m in names(**kw) if MODES[m].populations != "network")
