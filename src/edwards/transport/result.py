"""The one theory result its consumers read: :class:`TheoryResult`, a solve of any mode as
populations of grains (:class:`PopulationResult`, keyed by coordination number Z; the Z = 4 theory
of modes ``separable`` and ``full`` is one population, a theory by Z,
:func:`edwards.transport.modes.by_z`, one per Z solved) and the fields every mode shares.

The solvers keep their working objects (:class:`edwards.transport.solver.TransportResult` of
:func:`edwards.transport.solve`, :class:`edwards.transport.mixture.MixtureResult` of
:func:`edwards.transport.mixture.solve_mixture`: the in-memory states, warm starts and Monte
Carlo errors a refinement needs); :func:`as_theory` turns either into a :class:`TheoryResult`
at the boundary, and the file module :mod:`edwards.transport.io` writes and reads every
theory file as one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

# POP_HISTORY_NAMES: the per-iteration history of one population (of a Z = 4 solve: a subset of
# its history)
from .mixture import POP_HISTORY_NAMES, MixtureResult


@dataclasses.dataclass(frozen=True)
class PopulationResult:
    """One population of grains of coordination number ``z`` at the fixed point: its share
    ``fraction`` of the solved grains (1 for the Z = 4 theory), fabrics used and dropped, mean
    per-fabric effective sample size; densities on the result's grids (``P_f`` of its contact
    ends in units of the result's mean force, ``P_s``, ``P_t`` with t in units of the
    population's mean), fits {estimator: value} with their statuses and the per-iteration
    history of :data:`POP_HISTORY_NAMES`. Only a theory by Z records ``n_available`` (DEM grains
    of that Z), ``small_sample``, ``mean_t`` (units <f>) and ``spread`` (bootstrap standard
    deviations over fabrics, {"<sigma|beta>_<estimator>": sd}); the Z = 4 theory leaves them
    None (``spread`` empty)."""

    z: int
    fraction: float
    n_fabrics: int
    n_fabrics_dropped: int
    mean_ess: float
    P_f: np.ndarray
    P_s: np.ndarray
    P_t: np.ndarray
    sigma: dict
    beta: dict
    fit_status: dict
    history: dict
    n_available: int | None = None
    small_sample: bool | None = None
    mean_t: float | None = None
    spread: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class TheoryResult:
    r"""A theory solve of any mode, as its consumers read it (the report, the figures,
    :mod:`edwards.results`; :func:`edwards.transport.read_theory`).

    Shared by every mode: ``loading``, ``mode``, ``closure`` (the registry's
    :attr:`~edwards.transport.modes.Mode.closure`), ``converged``, ``iterations``, ``n_loads``,
    ``seed``, ``fabric_source``; the grids ``f_edges``, ``phi_edges``, ``fx_edges``,
    ``s_edges``, ``t_edges``; the densities of all the solved grains together, ``P_ftheta``
    (n_f, n_phi), ``P_f``, ``P_fx`` (contact ends), ``P_s``, ``P_t`` (grains), with their fits
    ``sigma``, ``beta`` {estimator: value} and ``fit_status``; ``history`` {name: array}
    (iteration 0 = the start; the names of the file's kind); ``params``; ``populations``
    {Z: :class:`PopulationResult`}; the optional records ``convergence``, ``angle_test``,
    ``refinement``.

    Only the Z = 4 theory (one population, a target ratio <w_x>/<w_y>): ``ratio_target``,
    ``ratio_achieved``, ``lambda_x``, ``lambda_y`` (units 1/<f>), ``loading_source``. Only a
    theory by Z (one multiplier of t fixed by :math:`\lambda\langle t\rangle = (\bar Z-4)/2`):
    ``lambda_``, ``mean_z``, ``mean_t``, ``identity_lhs``, ``identity_rhs``, ``excluded``
    {Z: DEM grain count not solved}. The other kind's fields are None.
    """

    loading: str
    mode: str
    closure: str
    converged: bool
    iterations: int
    n_loads: int
    seed: int
    fabric_source: str
    f_edges: np.ndarray
    phi_edges: np.ndarray
    fx_edges: np.ndarray
    s_edges: np.ndarray
    t_edges: np.ndarray
    P_ftheta: np.ndarray
    P_f: np.ndarray
    P_fx: np.ndarray
    P_s: np.ndarray
    P_t: np.ndarray
    sigma: dict
    beta: dict
    fit_status: dict | None
    history: dict
    params: dict
    populations: Mapping[int, PopulationResult]
    ratio_target: float | None = None
    ratio_achieved: float | None = None
    lambda_x: float | None = None
    lambda_y: float | None = None
    loading_source: dict | None = None
    lambda_: float | None = None
    mean_z: float | None = None
    mean_t: float | None = None
    identity_lhs: float | None = None
    identity_rhs: float | None = None
    excluded: dict | None = None
    refinement: dict | None = None
    convergence: dict | None = None
    angle_test: dict | None = None

    @property
    def n_fabrics(self) -> int:
        """Fabrics used, summed over the populations."""
        return sum(p.n_fabrics for p in self.populations.values())

    @property
    def n_fabrics_dropped(self) -> int:
        """Fabrics without a stable state, summed over the populations."""
        return sum(p.n_fabrics_dropped for p in self.populations.values())

    @property
    def mean_ess(self) -> float:
        """The populations' mean per-fabric effective sample size weighted by their fractions
        (the one population's own for the Z = 4 theory)."""
        pops = list(self.populations.values())
        if len(pops) == 1:
            return pops[0].mean_ess
        w = np.array([p.fraction for p in pops], dtype=np.float64)
        return float(np.dot(w, [p.mean_ess for p in pops]) / w.sum())


def closure_of(mode: str) -> str:
    """The registry's closure of ``mode`` (:mod:`edwards.transport.modes`); a name the registry
    does not hold is taken as its own closure (a solve at a bare closure)."""
    from . import modes

    return modes.MODES[mode].closure if mode in modes.MODES else mode


def one_population(
    *, n_fabrics, n_fabrics_dropped, mean_ess, P_f, P_s, P_t, sigma, beta, fit_status, history
) -> PopulationResult:
    """The single population (Z = 4, fraction 1) of a Z = 4 solve from its fields (of a
    :class:`edwards.transport.solver.TransportResult` or read from its file); its history is
    the solve's of :data:`POP_HISTORY_NAMES`."""
    return PopulationResult(
        z=4,
        fraction=1.0,
        n_fabrics=n_fabrics,
        n_fabrics_dropped=n_fabrics_dropped,
        mean_ess=mean_ess,
        P_f=P_f,
        P_s=P_s,
        P_t=P_t,
        sigma=sigma,
        beta=beta,
        fit_status=fit_status or {},
        history={k: history[k] for k in POP_HISTORY_NAMES if k in history},
    )


_POP = (
    "n_fabrics",
    "n_fabrics_dropped",
    "mean_ess",
    "P_f",
    "P_s",
    "P_t",
    "sigma",
    "beta",
    "fit_status",
    "history",
)
_SHARED = (
    "loading",
    "mode",
    "converged",
    "iterations",
    "n_loads",
    "seed",
    "fabric_source",
    "f_edges",
    "phi_edges",
    "fx_edges",
    "s_edges",
    "t_edges",
    "P_ftheta",
    "P_f",
    "P_fx",
    "history",
    "params",
    "refinement",
    "convergence",
    "angle_test",
)


def as_theory(res) -> TheoryResult:
    """``res`` as a :class:`TheoryResult`: a TheoryResult itself, a solver's
    :class:`~edwards.transport.solver.TransportResult` (one population Z = 4) or a
    :class:`~edwards.transport.mixture.MixtureResult` (its populations, ``all`` the shared
    densities and fits). The arrays and dicts are shared, not copied."""
    if isinstance(res, TheoryResult):
        return res
    kw = {k: getattr(res, k) for k in _SHARED}
    if isinstance(res, MixtureResult):
        pops = {
            z: PopulationResult(
                z=p.z,
                fraction=p.fraction,
                n_fabrics=p.n_fabrics,
                n_fabrics_dropped=p.n_fabrics_dropped,
                mean_ess=p.mean_ess,
                P_f=p.P_f,
                P_s=p.P_s,
                P_t=p.P_t,
                sigma=p.sigma,
                beta=p.beta,
                fit_status=p.fit_status,
                history=p.history,
                n_available=p.n_available,
                small_sample=p.small_sample,
                mean_t=p.mean_t,
                spread=p.spread,
            )
            for z, p in res.populations.items()
        }
        return TheoryResult(
            **kw,
            closure=res.closure,
            P_s=res.all["P_s"],
            P_t=res.all["P_t"],
            sigma=res.all["sigma"],
            beta=res.all["beta"],
            fit_status=res.all["fit_status"],
            populations=pops,
            lambda_=res.lambda_,
            mean_z=res.mean_z,
            mean_t=res.mean_t,
            identity_lhs=res.identity_lhs,
            identity_rhs=res.identity_rhs,
            excluded=res.excluded,
        )
    return TheoryResult(
        **kw,
        closure=closure_of(res.mode),
        P_s=res.P_s,
        P_t=res.P_t,
        sigma=res.sigma,
        beta=res.beta,
        fit_status=res.fit_status,
        populations={4: one_population(**{k: getattr(res, k) for k in _POP})},
        ratio_target=res.ratio_target,
        ratio_achieved=res.ratio_achieved,
        lambda_x=res.lambda_x,
        lambda_y=res.lambda_y,
        loading_source=res.loading_source,
    )
