"""The packing protocol: deposit, FIRE down the pressure ladder, Newton polish, final units.

One driver for every cell and loading (:mod:`.cell`): the isotropic loading freezes the cell's
aspect, the biaxial one frees it; the stages, their retries and the final check are the same.
:func:`pack` (keywords) and :func:`pack_spec` (a :class:`~.spec.DemSpec`) are the paper's DEM
section as a function of a seed (README, "The DEM engine").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..formats.packing import Packing
from ..base.provenance import __version__
from .cell import Cell, Barostat
from .certificate import stability_eigenvalues, unstable_mode
from .deposit import deposit, draw_radii
from .errors import PackingError
from .fire import (
    CONVERGED,
    ESCAPED,
    NAN,
    OVERFLOW,
    FireParams,
    FireState,
    fire_cell,
    run_fire,
    scale_unit,
)
from .forces import contact_list, net_forces, stress_tensor
from .lbfgs import LBFGS_MAX_STEP, LbfgsParams, run_lbfgs

# LADDER: the default pressure ladder above the target (DemSpec.ladder), defined in .limits
from .limits import DT_MAX, LADDER, MINIMISER_DEFAULT, STRESS_RATIO_DEFAULT
from .neighbours import NeighbourList
from .newton import newton_polish
from .rattlers import contact_threshold, find_rattlers
from .spec import DemSpec

#: Loose force tolerance (fraction of <f>) and pressure tolerance on intermediate rungs.
RUNG_FORCE_TOL = 1e-2
RUNG_PRESSURE_TOL = 1e-2
#: Force tolerance at which FIRE hands over to the Newton polish at the target.
POLISH_FORCE_TOL = 1e-5
#: Force tolerance at which L-BFGS (minimiser "lbfgs") hands the slow phase back to FIRE for
#: the last decade before the polish: there the enthalpy's decrease per step nears its rounding
#: noise, and FIRE closes 1e-4 -> 1e-5 in a few thousand steps where L-BFGS needed tens of
#: thousands of evaluations, while a Newton polish straight from 1e-4 failed more often, and a
#: failed polish costs seconds at 17,000 grains (perf/bench_lbfgs.md).
LBFGS_HANDOVER_TOL = 1e-4
#: Initial packing fraction of the random deposition (lower for a handful of grains, where a
#: random sequential addition at 0.4 can fail to fit the last disc into the small cell).
PHI_START = 0.4
PHI_START_FEW = 0.2
#: Verlet skin as a fraction of the smallest diameter.
SKIN = 0.3
#: Escapes from a force-balanced saddle (a certificate with a non-positive eigenvalue) before
#: the pack fails: each displaces the grains along the unstable mode and relaxes again.
SADDLE_ESCAPES = 3
#: FIRE 2.0 parameters and barostat inertia factor of the packing protocol (FireParams fields
#: n_delay, f_inc, f_dec, alpha0, f_alpha, q_factor; empty = the FireParams defaults).
FIRE_TUNING: dict = {}


@dataclass
class PackResult:
    """A blocked packing and how it was made; ``packing`` is ready for ``write_packing``.

    eigenvalues : the certificate (lowest Hessian eigenvalues, ascending); fire_rebuilds : how
    often FIRE rebuilt its Verlet list; fire_restarts : how many FIRE steps had power <= 0
    (both for benchmarks; not stored in the packing file).
    """

    packing: Packing
    eigenvalues: np.ndarray
    fire_rebuilds: int = 0
    fire_restarts: int = 0


@dataclass
class _Run:
    """The mutable state of one packing run (FIRE arrays at radius scale s = exp(q / q_unit);
    the walls those of ``cell0`` sheared by the FIRE state's aspect, :meth:`cell`)."""

    x: np.ndarray  # (N, 2) centres
    r0: np.ndarray  # (N,) drawn radii
    cell0: Cell  # the deposited cell (walls at log-aspect 0, scale s)
    barostat: Barostat
    seed: int
    dt_max: float
    skin: float
    max_steps: int
    say: callable
    progress_seconds: float
    v: np.ndarray = None
    f: np.ndarray = None
    nl: NeighbourList = None
    state: FireState = None
    steps: int = 0
    newton_steps: int = 0
    lbfgs_evals: int = 0
    last_said: float = field(default_factory=time.perf_counter)

    def __post_init__(self):
        self.v = np.zeros_like(self.x)
        self.f = np.zeros_like(self.x)
        self.nl = NeighbourList.build(self.x, self.r0, self.cell0, self.skin)
        self.params = self.fire_params(self.barostat, 0.0, 0.0)
        self.state = FireState.start(self.dt_max, self.params.alpha0)
        self.q_unit = scale_unit(self.r0, self.params.q_factor)

    def fire_params(self, barostat: Barostat, ftol: float, ptol: float) -> FireParams:
        return FireParams.for_barostat(barostat, ftol, ptol, self.dt_max, self.skin, **FIRE_TUNING)

    @property
    def scale(self) -> float:
        return math.exp(self.state.q / self.q_unit)

    def cell(self) -> Cell:
        """The walls of the current FIRE state (lengths at scale s)."""
        return fire_cell(self.cell0, self.state, self.params, self.r0)

    def final_units(self) -> tuple[np.ndarray, Cell]:
        """(x, cell) with lengths divided by s, so that the radii are exactly r0 (P/k is
        scale invariant in 2-D)."""
        s = self.scale
        return self.x / s, self.cell().scaled(1.0 / s)


def _grow_list(run: _Run) -> None:
    """Rebuild the Verlet list with twice its pair capacity (a kernel stopped with OVERFLOW:
    more pairs than the arrays hold), at the current scale and walls."""
    s = run.scale
    run.nl = NeighbourList.build(
        run.x, s * run.r0, run.cell(), run.skin, capacity=2 * run.nl.i.size
    )
    run.state = run.state._replace(s_ref=s)


def _relax(run: _Run, barostat: Barostat, ftol: float, ptol: float) -> None:
    """FIRE at ``barostat`` until max|F|/<f> <= ftol and its stress error <= ptol, in chunks
    of growing length (progress lines between chunks); raises PackingError on NaN, an escaped
    grain, a flowing cell or an exhausted step budget."""
    stage = f"p={barostat.pressure:g}" + (
        f" ratio={barostat.ratio:g}" if barostat.aspect_free else ""
    )
    params = run.fire_params(barostat, ftol, ptol)
    chunk = 2000
    out = None
    while True:
        budget = run.max_steps - run.steps
        if budget <= 0:
            where = (
                "no step"
                if out is None
                else (
                    f"P = {out.pressure:.4e}, "
                    + (
                        f"sigma_xx = {out.stress_xx:.4e}, sigma_yy = {out.stress_yy:.4e}, "
                        if barostat.aspect_free
                        else ""
                    )
                    + f"max|F|/<f> = {out.force_ratio:.3e}"
                )
            )
            raise PackingError(
                f"no convergence within max_steps = {run.max_steps} FIRE steps (seed "
                f"{run.seed}, stage {stage}: {where}, target {ftol:g})"
            )
        out = run_fire(
            run.x, run.v, run.f, run.r0, run.cell0, run.nl, run.state, params, min(chunk, budget)
        )
        run.state = out.state
        run.steps += out.steps
        if out.status == OVERFLOW:
            _grow_list(run)
            continue
        _raise_on_failure(run, out.status, stage)
        cell = run.cell()
        why = barostat.check_aspect(cell)
        if why is not None:
            raise PackingError(
                f"{why} (seed {run.seed}, stage {stage}, step {run.steps}, "
                f"sigma_xx/sigma_yy = {out.stress_xx / out.stress_yy:.4f})"
            )
        now = time.perf_counter()
        if now - run.last_said >= run.progress_seconds:
            shape = (
                f" sigma_xx = {out.stress_xx:.6e} sigma_yy = {out.stress_yy:.6e} hx/hy = "
                f"{cell.aspect:.5f}"
                if barostat.aspect_free
                else ""
            )
            run.say(
                f"stage {stage} step {run.steps} (budget {run.max_steps}) P = "
                f"{out.pressure:.6e} max|F|/<f> = {out.force_ratio:.3e} (stage stops at "
                f"{ftol:g}) dt = {run.state.dt:.3f}{shape}"
            )
            run.last_said = now
        if out.status == CONVERGED:
            return
        chunk = min(2 * chunk, 50000)


def _raise_on_failure(run: _Run, status: int, stage: str) -> None:
    if status == NAN:
        raise PackingError(
            f"NaN in the FIRE state (seed {run.seed}, stage {stage}, step {run.steps})"
        )
    if status == ESCAPED:
        cell = run.cell()
        bad = np.flatnonzero(
            ~((np.abs(run.x[:, 0]) < cell.hx + 1.0) & (np.abs(run.x[:, 1]) < cell.hy + 1.0))
        )
        raise PackingError(
            f"grain {int(bad[0])} left the cell (seed {run.seed}, stage "
            f"{stage}, step {run.steps}, position {run.x[bad[0]]})"
        )


def _blocked(run: _Run, x, cell: Cell, force_tolerance, pressure_tolerance) -> bool:
    """The blocked criterion in final units: force balance, the loading's stress error and
    every centre inside the walls."""
    bal = net_forces(x, run.r0, cell)
    return bool(
        bal.force_ratio <= force_tolerance
        and cell.contains(x)
        and run.barostat.stress_error(bal.stress_xx, bal.stress_yy) <= pressure_tolerance
    )


def _polish(run: _Run, x, cell: Cell, force_tolerance, pressure_tolerance):
    """One Newton polish from (x, cell) in final units; the polished (x, cell), or None if
    the system could not be solved."""
    c = contact_list(x, run.r0, cell)
    ratt, _ = find_rattlers(x.shape[0], c, contact_threshold(c))
    out = newton_polish(
        x, run.r0, cell, run.barostat, ratt, force_tolerance, pressure_tolerance, 1.0, log=run.say
    )
    run.newton_steps += 1
    return out


def _polish_at_target(
    run: _Run, force_tolerance, pressure_tolerance, polish_tolerance, relax=_relax
):
    """FIRE at the target to ``polish_tolerance``, then the Newton polish in final units (radii
    exactly r0, lengths divided by s); if the polish fails, FIRE continues to a tighter
    tolerance and the polish is retried (after four failures at the final tolerance FIRE runs
    to the criterion alone). ``relax`` is the minimiser of the slow phase before the first
    polish (:func:`_relax`, FIRE, or :func:`_relax_lbfgs`, :func:`_slow_phase`); the retries
    are FIRE's, which closes the last decade before a retry in a few thousand steps where
    L-BFGS needs tens of thousands of evaluations (perf/bench_lbfgs.md). Returns the blocked
    (x, cell) in final units, or None."""
    ftol = max(polish_tolerance, force_tolerance)
    ptol = max(1e-3, pressure_tolerance)
    attempts = 0
    while True:
        # the slow phase: FIRE (or L-BFGS) at the target down to the polish tolerance
        relax(run, run.barostat, ftol, ptol)
        out = _polish(run, *run.final_units(), force_tolerance, pressure_tolerance)
        if out is not None:
            xn, cn = out
            bal = net_forces(xn, run.r0, cn)
            run.say(f"after Newton: P = {bal.pressure:.9e}, max|F|/<f> = {bal.force_ratio:.3e}")
            if _blocked(run, xn, cn, force_tolerance, pressure_tolerance):
                return xn, cn
        attempts += 1
        relax = _relax
        ftol = max(ftol * 0.1, force_tolerance)
        ptol = max(ptol * 0.1, pressure_tolerance)
        run.say(
            f"Newton polish did not reach the criterion; FIRE continues to max|F|/<f> <= {ftol:g}"
        )
        if ftol <= force_tolerance and ptol <= pressure_tolerance and attempts > 3:
            relax(run, run.barostat, force_tolerance, pressure_tolerance)
            return None


def _to_final_units(run: _Run, force_tolerance, pressure_tolerance):
    """The FIRE state in final units (:meth:`_Run.final_units`); the rounding of the
    rescaling can lift the residual above the tolerance at the float64 floor, which one more
    Newton polish in final units removes."""
    x, cell = run.final_units()
    if not _blocked(run, x, cell, force_tolerance, pressure_tolerance):
        out = _polish(run, x, cell, force_tolerance, pressure_tolerance)
        if out is not None:
            x, cell = out
    return x, cell


def pack(
    n_grains: int,
    diameter_min: float,
    diameter_max: float,
    pressure: float,
    seed: int,
    *,
    force_tolerance: float = 1e-9,
    pressure_tolerance: float = 1e-6,
    dt_max: float = DT_MAX,
    max_steps: int = 3_000_000,
    newton: bool = True,
    polish_tolerance: float = POLISH_FORCE_TOL,
    progress=None,
    progress_seconds: float = 5.0,
    certify: bool = True,
    stress_ratio: float = STRESS_RATIO_DEFAULT,
    minimiser: str = MINIMISER_DEFAULT,
    ladder: tuple = LADDER,
) -> PackResult:
    """Make one blocked packing from ``seed``: :func:`pack_spec` of the :class:`~.spec.DemSpec`
    of the physical keywords (their meaning there), with the run switches below.

    Parameters
    ----------
    seed : seed of the numpy Generator (PCG64) that draws diameters and the deposition.
    newton : polish the final state with Newton iterations (default True).
    polish_tolerance : max|F|/<f> at which FIRE hands over to the Newton polish (default
        POLISH_FORCE_TOL).
    progress : callable taking one line of text, called every ``progress_seconds`` seconds.
    certify : compute the lowest Hessian eigenvalues of the non-rattler subsystem.

    Returns
    -------
    PackResult with the packing (arrays and attributes of the packing file) and eigenvalues.
    """
    spec = DemSpec(
        n_grains,
        diameter_min,
        diameter_max,
        pressure,
        force_tolerance,
        pressure_tolerance,
        dt_max,
        max_steps,
        stress_ratio,
        minimiser,
        ladder,
    )
    return pack_spec(
        spec,
        seed,
        newton=newton,
        polish_tolerance=polish_tolerance,
        progress=progress,
        progress_seconds=progress_seconds,
        certify=certify,
    )


def pack_spec(
    spec: DemSpec,
    seed: int,
    *,
    barostat: Barostat | None = None,
    newton: bool = True,
    polish_tolerance: float = POLISH_FORCE_TOL,
    progress=None,
    progress_seconds: float = 5.0,
    certify: bool = True,
) -> PackResult:
    """Make one blocked packing of ``spec`` (checked first) from ``seed``.

    ``barostat`` : the cell's barostat, by default ``spec.barostat()`` (its stress ratio); another
    one (a :class:`~.cell.Barostat` at the spec's pressure) for experiments. The other switches
    as in :func:`pack`. Stages: deposition into the loading's cell, FIRE down the spec's ladder
    (its rungs above 3x the target, in order; none: direct compression), FIRE
    to ``polish_tolerance`` and the Newton polish at the target (retried), final units, the
    blocked check, rattlers and the certificate; a saddle (a non-positive lowest eigenvalue)
    is left along its unstable mode and relaxed again, at most :data:`SADDLE_ESCAPES` times,
    else :class:`PackingError`.
    """
    t0 = time.perf_counter()
    spec.check()
    barostat = spec.barostat() if barostat is None else barostat
    if barostat.pressure != spec.pressure:
        raise ValueError(
            f"barostat.pressure = {barostat.pressure} is not the spec's pressure = {spec.pressure}"
        )
    say = progress if progress is not None else (lambda line: None)
    rng = np.random.default_rng(seed)
    r0 = draw_radii(spec.n_grains, spec.diameter_min, spec.diameter_max, rng)
    x, cell, order = deposit(r0, PHI_START if spec.n_grains >= 50 else PHI_START_FEW, rng)
    run = _Run(
        x,
        r0[order],
        cell,
        barostat,
        seed,
        spec.dt_max,
        SKIN * spec.diameter_min,
        spec.max_steps,
        say,
        progress_seconds,
    )
    rungs = [p for p in spec.ladder if p > 3 * spec.pressure] + [spec.pressure]
    protocol = (
        barostat.describe()
        + ", ladder "
        + " -> ".join(f"{p:g}" for p in rungs)
        + _slow_phase_text(spec.minimiser, polish_tolerance, newton)
    )
    for p_rung in rungs[:-1]:
        _relax(run, barostat.at(p_rung), RUNG_FORCE_TOL, RUNG_PRESSURE_TOL)
    relax = _slow_phase(run, spec.minimiser)
    final = None
    if newton:
        final = _polish_at_target(
            run, spec.force_tolerance, spec.pressure_tolerance, polish_tolerance, relax
        )
    else:
        relax(run, barostat, spec.force_tolerance, spec.pressure_tolerance)
    if final is None:
        final = _to_final_units(run, spec.force_tolerance, spec.pressure_tolerance)
    meta = dict(
        seed=int(seed),
        fire_steps=int(run.steps),
        newton_steps=int(run.newton_steps),
        wall_seconds=time.perf_counter() - t0,
        protocol=protocol,
        lbfgs_evaluations=int(run.lbfgs_evals),
    )
    result = _record(*final, run.r0, spec, barostat, meta, certify, say)
    for escape in range(1, SADDLE_ESCAPES + 1):
        if not (result.eigenvalues.size and result.eigenvalues[0] <= 0.0):
            break
        _leave_saddle(run, result.packing, escape)
        final = None
        if newton:
            final = _polish_at_target(
                run, spec.force_tolerance, spec.pressure_tolerance, polish_tolerance
            )
        else:
            _relax(run, barostat, spec.force_tolerance, spec.pressure_tolerance)
        if final is None:
            final = _to_final_units(run, spec.force_tolerance, spec.pressure_tolerance)
        meta.update(
            fire_steps=int(run.steps),
            newton_steps=int(run.newton_steps),
            wall_seconds=time.perf_counter() - t0,
            protocol=protocol + f", {escape} saddle escape(s)",
        )
        result = _record(*final, run.r0, spec, barostat, meta, certify, say)
    if result.eigenvalues.size and result.eigenvalues[0] <= 0.0:
        raise PackingError(
            f"seed {seed}: still a saddle after {SADDLE_ESCAPES} escapes "
            f"(lowest Hessian eigenvalue {result.eigenvalues[0]:.3e})"
        )
    result.fire_rebuilds = int(run.state.rebuilds)
    result.fire_restarts = int(run.state.restarts)
    return result


def _leave_saddle(run: _Run, packing: Packing, escape: int) -> None:
    """Move the FIRE state off a force-balanced saddle (a packing whose certificate has a
    non-positive eigenvalue): every non-rattler is displaced along the unstable mode of
    :func:`~.certificate.unstable_mode`, scaled so that the largest grain displacement is the
    mean contact overlap (k = 1: the mean contact force), at FIRE's scale s; velocities are
    zeroed. The relaxation that follows then descends away from the saddle."""
    c = contact_list(packing.positions, run.r0, Cell.from_walls(packing.walls))
    val, mode = unstable_mode(packing.positions.shape[0], c, packing.rattler)
    amp = packing.attrs["mean_contact_force"] / np.sqrt((mode**2).sum(axis=1)).max()
    run.say(
        f"saddle (lowest eigenvalue {val:.3e}): escape {escape} along its mode, largest "
        f"displacement {packing.attrs['mean_contact_force']:.3e}"
    )
    run.x += amp * run.scale * mode
    run.v[:] = 0.0


def _final_state(x, r0, cell: Cell, spec: DemSpec, barostat: Barostat, seed: int):
    """Residual forces, pressure, mean contact force, max|F|/<f> and contacts of the final
    state; raises PackingError if it is not blocked (force balance and the loading's stress
    error)."""
    bal = net_forces(x, r0, cell)
    err = barostat.stress_error(bal.stress_xx, bal.stress_yy)
    ratio = bal.force_ratio
    if not (ratio <= spec.force_tolerance and err <= spec.pressure_tolerance):
        raise PackingError(
            f"seed {seed}: final state not blocked after rescaling "
            f"(P = {bal.pressure:.6e}, sigma_xx = {bal.stress_xx:.6e}, "
            f"sigma_yy = {bal.stress_yy:.6e}, stress error {err:.3e}, "
            f"max|F|/<f> = {ratio:.3e})"
        )
    return bal.forces, bal.pressure, bal.mean_force, ratio, contact_list(x, r0, cell)


def _record(
    x, cell: Cell, r0, spec: DemSpec, barostat: Barostat, meta: dict, certify: bool, say
) -> PackResult:
    """Check the final state (x (N, 2), radii r0 (N,), walls of ``cell``) against the blocked
    criterion, find rattlers, certify, and assemble the packing with its attributes (``meta``
    holds the run's: seed, steps, protocol, wall seconds)."""
    n = x.shape[0]
    fres, P, fmean, ratio, c = _final_state(x, r0, cell, spec, barostat, meta["seed"])
    stress = stress_tensor(c, cell.area)
    thr = contact_threshold(c)
    rattler, z = find_rattlers(n, c, thr)
    t_cert = time.perf_counter()
    eig = stability_eigenvalues(n, c, rattler) if certify else np.array([])
    t_cert = time.perf_counter() - t_cert
    phi = float(np.pi * np.sum(r0**2) / cell.area)
    attrs = dict(
        seed=meta["seed"],
        n_grains=int(n),
        pressure_target=float(spec.pressure),
        pressure=float(P),
        packing_fraction=phi,
        max_force_ratio=float(ratio),
        force_tolerance=float(spec.force_tolerance),
        pressure_tolerance=float(spec.pressure_tolerance),
        fire_steps=meta["fire_steps"],
        newton_steps=meta["newton_steps"],
        wall_seconds=float(meta["wall_seconds"]),
        spring_constant=1.0,
        grain_mass=1.0,
        protocol=meta["protocol"],
        diameter_min=float(spec.diameter_min),
        diameter_max=float(spec.diameter_max),
        contact_threshold=float(thr),
        mean_contact_force=float(fmean),
        n_rattlers=int(rattler.sum()),
        dt_max=float(spec.dt_max),
        lowest_eigenvalue=float(eig[0]) if eig.size else float("nan"),
        certificate_seconds=float(t_cert),
        package_version=__version__,
        stress_ratio_target=float(barostat.ratio),
        stress_xx=float(stress[0]),
        stress_yy=float(stress[1]),
        stress_xy=float(stress[2]),
        minimiser=spec.minimiser,
        lbfgs_evaluations=meta["lbfgs_evaluations"],
    )
    packing = Packing(
        positions=x,
        radii=r0.copy(),
        walls=cell.walls,
        residual_force=fres,
        z=z,
        rattler=rattler,
        contact_i=c.i,
        contact_j=c.j,
        contact_overlap=c.overlap,
        contact_force=c.overlap * 1.0,
        contact_angle=np.arctan2(c.normal[:, 1], c.normal[:, 0]),
        attrs=attrs,
    )
    say(
        f"blocked: N = {n}, P = {P:.9e}, phi = {phi:.5f}, max|F|/<f> = {ratio:.3e}, "
        f"FIRE steps = {meta['fire_steps']}, L-BFGS evaluations = "
        f"{meta['lbfgs_evaluations']}, Newton rounds = {meta['newton_steps']}, "
        f"rattlers = {rattler.sum()}, lowest eigenvalue = {attrs['lowest_eigenvalue']:.3e}, "
        f"{meta['wall_seconds']:.1f} s to blocked, {t_cert:.1f} s certificate"
    )
    return PackResult(packing=packing, eigenvalues=eig)


# ----------------------------------------------------------------------------------------
# The slow phase by L-BFGS (edwards.dem.lbfgs): the only place the protocol runs it.


def _slow_phase_text(minimiser: str, polish_tolerance: float, newton: bool) -> str:
    """The protocol attribute's words for the stages at the target."""
    if minimiser == "lbfgs":
        return f", FIRE to {RUNG_FORCE_TOL:g}, L-BFGS to {LBFGS_HANDOVER_TOL:g}, FIRE to " + (
            f"{polish_tolerance:g} then Newton polish" if newton else "the criterion"
        )
    return f", FIRE to {polish_tolerance:g} then Newton polish" if newton else ""


def _slow_phase(run: _Run, minimiser: str):
    """The relax function of the slow phase at the target: FIRE's :func:`_relax`, or, for
    "lbfgs", FIRE to max|F|/<f> <= RUNG_FORCE_TOL (the far-from-balance phase) and then
    :func:`_relax_lbfgs_fire`."""
    if minimiser != "lbfgs":
        return _relax
    _relax(run, run.barostat, RUNG_FORCE_TOL, RUNG_PRESSURE_TOL)
    return _relax_lbfgs_fire


def _relax_lbfgs_fire(run: _Run, barostat: Barostat, ftol: float, ptol: float) -> None:
    """L-BFGS to max|F|/<f> <= max(ftol, LBFGS_HANDOVER_TOL), then FIRE to ftol."""
    _relax_lbfgs(run, barostat, max(ftol, LBFGS_HANDOVER_TOL), ptol)
    if ftol < LBFGS_HANDOVER_TOL:
        _relax(run, barostat, ftol, ptol)


def _relax_lbfgs(run: _Run, barostat: Barostat, ftol: float, ptol: float) -> None:
    """L-BFGS on the enthalpy at the isotropic ``barostat`` until max|F|/<f> <= ftol and
    |P/p - 1| <= ptol, in chunks of growing length (progress lines between chunks; each chunk
    starts with an empty history); the evaluations count against ``max_steps`` together with
    FIRE's steps. Raises PackingError as :func:`_relax` does."""
    if barostat.aspect_free:
        raise ValueError("the L-BFGS slow phase has no cell-aspect degree of freedom")
    stage = f"p={barostat.pressure:g} (L-BFGS)"
    params = LbfgsParams(
        1.0,
        barostat.pressure,
        ftol,
        ptol,
        run.skin,
        max_step=LBFGS_MAX_STEP * run.skin,
        q_factor=run.params.q_factor,
    )
    chunk = 5000
    out = None
    while True:
        budget = run.max_steps - run.steps - run.lbfgs_evals
        if budget <= 0:
            where = (
                "no step"
                if out is None
                else (f"P = {out.pressure:.4e}, max|F|/<f> = {out.force_ratio:.3e}")
            )
            raise PackingError(
                f"no convergence within max_steps = {run.max_steps} FIRE steps and L-BFGS "
                f"evaluations (seed {run.seed}, stage {stage}: {where}, target {ftol:g})"
            )
        out = run_lbfgs(run.x, run.r0, run.cell0.hx, run.nl, run.state, params, min(chunk, budget))
        run.state = out.state
        run.lbfgs_evals += out.evaluations
        if out.status == OVERFLOW:
            _grow_list(run)
            continue
        _raise_on_failure(run, out.status, stage)
        now = time.perf_counter()
        if now - run.last_said >= run.progress_seconds:
            run.say(
                f"stage {stage} evaluation {run.lbfgs_evals} P = {out.pressure:.6e} "
                f"max|F|/<f> = {out.force_ratio:.3e} (stage stops at {ftol:g})"
            )
            run.last_said = now
        if out.status == CONVERGED:
            # FIRE's velocities belong to the state before L-BFGS moved the grains
            run.v.fill(0.0)
            run.state = run.state._replace(q_dot=0.0)
            return
        chunk = min(2 * chunk, 50000)
