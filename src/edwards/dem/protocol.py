"""The packing protocol: deposit, FIRE down the pressure ladder, Newton polish, final units.

:func:`pack` is the paper's DEM section as a function of a seed (README, "The DEM engine").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..provenance import __version__
from .limits import (DT_MAX, DT_STABILITY_LIMIT, MINIMISER_DEFAULT, MINIMISERS, PRESSURE_MAX,
                     STRESS_RATIO_DEFAULT, STRESS_RATIO_RANGE, precision_floor)
from ..packing_io import Packing
from .biaxial import contact_list_rect, net_forces_rect, stress_targets, stress_tensor
from .biaxial_protocol import pack_biaxial
from .certificate import stability_eigenvalues
from .deposit import deposit, draw_radii
from .errors import PackingError
from .fire import CONVERGED, ESCAPED, NAN, OVERFLOW, FireParams, FireState, run_fire
from .forces import contact_list, net_forces
from .lbfgs import LBFGS_MAX_STEP, LbfgsParams, run_lbfgs
from .neighbours import NeighbourList
from .newton import newton_polish
from .rattlers import contact_threshold, find_rattlers

#: Pressure ladder above the target (each rung used only if it exceeds 3x the target).
LADDER = (1e-2, 1e-3)
#: Loose force tolerance (fraction of <f>) and pressure tolerance on intermediate rungs.
RUNG_FORCE_TOL = 1e-2
RUNG_PRESSURE_TOL = 1e-2
#: Force tolerance at which FIRE hands over to the Newton polish at the target.
POLISH_FORCE_TOL = 1e-5
#: Initial packing fraction of the random deposition (lower for a handful of grains, where a
#: random sequential addition at 0.4 can fail to fit the last disc into the small cell).
PHI_START = 0.4
PHI_START_FEW = 0.2
#: Verlet skin as a fraction of the smallest diameter.
SKIN = 0.3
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
    """The mutable state of one packing run (FIRE arrays at radius scale s = exp(q / q_unit))."""

    x: np.ndarray          # (N, 2) centres
    r0: np.ndarray         # (N,) drawn radii
    h: float               # half box side at scale s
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
        self.nl = NeighbourList(self.x, self.r0, self.h, self.skin)
        self.params = FireParams(1.0, 0.0, 0.0, 0.0, self.dt_max, self.skin, **FIRE_TUNING)
        self.state = FireState.start(self.dt_max, self.params.alpha0)
        self.q_unit = (self.params.q_factor * math.sqrt(self.x.shape[0]) * 2.0
                       * np.mean(self.r0))

    @property
    def scale(self) -> float:
        return math.exp(self.state.q / self.q_unit)


def _check_args(n_grains, diameter_min, diameter_max, pressure, force_tolerance, dt_max,
                stress_ratio=STRESS_RATIO_DEFAULT):
    """Refuse bad arguments with the offending value, before any work."""
    lo, hi = STRESS_RATIO_RANGE
    if not (lo <= stress_ratio <= hi):
        raise ValueError(f"stress_ratio = {stress_ratio}: sigma_xx / sigma_yy must lie in "
                         f"[{lo:g}, {hi:g}] (frictionless discs flow beyond it)")
    if n_grains < 2:
        raise ValueError(f"n_grains = {n_grains}: a packing needs at least 2 grains")
    if not (0 < diameter_min <= diameter_max):
        raise ValueError(f"diameters [{diameter_min}, {diameter_max}]: need 0 < min <= max")
    if not (0 < pressure <= PRESSURE_MAX):
        raise ValueError(f"pressure = {pressure}: need 0 < pressure <= {PRESSURE_MAX}")
    if not (0 < dt_max < DT_STABILITY_LIMIT):
        raise ValueError(f"dt_max = {dt_max}: need 0 < dt_max < {DT_STABILITY_LIMIT:.4f}")
    floor = precision_floor(n_grains, pressure, diameter_min, diameter_max)
    if force_tolerance < floor:
        raise ValueError(f"force_tolerance = {force_tolerance} is below the float64 floor "
                         f"~{floor:.1e} for n_grains = {n_grains} at pressure = {pressure}")


def _relax(run: _Run, p: float, ftol: float, ptol: float) -> None:
    """FIRE at target pressure ``p`` until max|F|/<f> <= ftol and |P/p - 1| <= ptol, in
    chunks of growing length (progress lines between chunks); raises PackingError on NaN, an
    escaped grain or an exhausted step budget."""
    stage = f"p={p:g}"
    params = run.params._replace(p_target=p, force_tol=ftol, pressure_tol=ptol)
    chunk = 2000
    P, ratio = 0.0, np.inf
    while True:
        budget = run.max_steps - run.steps
        if budget <= 0:
            raise PackingError(
                f"no convergence within max_steps = {run.max_steps} FIRE steps (seed "
                f"{run.seed}, stage {stage}: P = {P:.4e}, max|F|/<f> = {ratio:.3e}, "
                f"target {ftol:g})")
        out = run_fire(run.x, run.v, run.f, run.r0, run.h, run.nl, run.state, params,
                   min(chunk, budget))
        run.state, P, ratio = out.state, out.pressure, out.force_ratio
        run.steps += out.steps
        if out.status == OVERFLOW:
            s = run.scale
            run.nl = NeighbourList(run.x, s * run.r0, run.h, run.skin,
                                   capacity=2 * run.nl.i.size)
            run.state = run.state._replace(s_ref=s)
            continue
        _raise_on_failure(run, out.status, stage)
        now = time.perf_counter()
        if now - run.last_said >= run.progress_seconds:
            run.say(f"stage {stage} step {run.steps} (budget {run.max_steps}) P = {P:.6e} "
                    f"max|F|/<f> = {ratio:.3e} (stage stops at {ftol:g}) "
                    f"dt = {run.state.dt:.3f}")
            run.last_said = now
        if out.status == CONVERGED:
            return
        chunk = min(2 * chunk, 50000)


def _raise_on_failure(run: _Run, status: int, stage: str) -> None:
    if status == NAN:
        raise PackingError(f"NaN in the FIRE state (seed {run.seed}, stage {stage}, "
                           f"step {run.steps})")
    if status == ESCAPED:
        bad = np.flatnonzero(~(np.abs(run.x) < run.h + 1.0).all(axis=1))
        raise PackingError(f"grain {int(bad[0])} left the cell (seed {run.seed}, stage "
                           f"{stage}, step {run.steps}, position {run.x[bad[0]]})")


def _polish(run: _Run, x, h, pressure, force_tolerance, pressure_tolerance):
    """One Newton polish from (x, h) in final units; the polished (x, h), or None if it failed
    or did not reach the blocked criterion inside the cell."""
    c = contact_list(x, run.r0, h)
    ratt, _ = find_rattlers(x.shape[0], c, contact_threshold(c))
    out = newton_polish(x, run.r0, h, pressure, ratt, force_tolerance, pressure_tolerance,
                        1.0, log=run.say)
    run.newton_steps += 1
    return out


def _polish_at_target(run: _Run, pressure, force_tolerance, pressure_tolerance,
                      polish_tolerance, relax=_relax):
    """FIRE at the target to ``polish_tolerance``, then the Newton polish in final units (radii
    exactly r0, lengths divided by s); if the polish fails, FIRE continues to a tighter
    tolerance and the polish is retried (after four failures at the final tolerance FIRE runs
    to the criterion alone). ``relax`` is the minimiser of this slow phase (:func:`_relax`,
    FIRE, or :func:`_relax_lbfgs`). Returns the blocked (x, h) in final units, or None."""
    ftol = max(polish_tolerance, force_tolerance)
    ptol = max(1e-3, pressure_tolerance)
    attempts = 0
    while True:
        relax(run, pressure, ftol, ptol)
        s = run.scale
        out = _polish(run, run.x / s, run.h / s, pressure, force_tolerance, pressure_tolerance)
        if out is not None:
            xn, hn = out
            fn, Pn, fmn, fmaxn = net_forces(xn, run.r0, hn, 1.0)
            run.say(f"after Newton: P = {Pn:.9e}, max|F|/<f> = {fmaxn / fmn:.3e}")
            if (fmaxn / fmn <= force_tolerance and abs(Pn / pressure - 1) <= pressure_tolerance
                    and np.all(np.abs(xn) < hn)):
                return xn, hn
        attempts += 1
        ftol = max(ftol * 0.1, force_tolerance)
        ptol = max(ptol * 0.1, pressure_tolerance)
        run.say(f"Newton polish did not reach the criterion; FIRE continues to "
                f"max|F|/<f> <= {ftol:g}")
        if ftol <= force_tolerance and ptol <= pressure_tolerance and attempts > 3:
            relax(run, pressure, force_tolerance, pressure_tolerance)
            return None


def _to_final_units(run: _Run, pressure, force_tolerance, pressure_tolerance):
    """The FIRE state with lengths rescaled by 1/s so that radii are exactly r0 (P/k is scale
    invariant in 2-D); the rounding of the rescaling can lift the residual above the tolerance
    at the float64 floor, which one more Newton polish in final units removes."""
    s = run.scale
    x, h = run.x / s, run.h / s
    fn, Pn, fmn, fmaxn = net_forces(x, run.r0, h, 1.0)
    if fmaxn / fmn > force_tolerance or abs(Pn / pressure - 1) > pressure_tolerance:
        out = _polish(run, x, h, pressure, force_tolerance, pressure_tolerance)
        if out is not None:
            x, h = out
    return x, h


def pack(n_grains: int, diameter_min: float, diameter_max: float, pressure: float, seed: int,
         *, force_tolerance: float = 1e-9, pressure_tolerance: float = 1e-6,
         dt_max: float = DT_MAX, max_steps: int = 3_000_000, newton: bool = True,
         ladder: tuple = LADDER, polish_tolerance: float = POLISH_FORCE_TOL, progress=None,
         progress_seconds: float = 5.0, certify: bool = True,
         stress_ratio: float = STRESS_RATIO_DEFAULT,
         minimiser: str = MINIMISER_DEFAULT) -> PackResult:
    """Make one blocked packing from ``seed``.

    Parameters
    ----------
    n_grains : number of discs N >= 2.
    diameter_min, diameter_max : diameters are uniform in [min, max] (lengths).
    pressure : target virial pressure P/k (dimensionless), 0 < p <= PRESSURE_MAX.
    seed : seed of the numpy Generator (PCG64) that draws diameters and the deposition.
    force_tolerance, pressure_tolerance : the blocked criterion (see :mod:`edwards.dem`).
    dt_max : largest FIRE time step, below DT_STABILITY_LIMIT (mass 1, k 1).
    max_steps : FIRE step budget over all rungs; exceeding it raises PackingError.
    newton : polish the final state with Newton iterations (default True).
    ladder : pressures above the target relaxed first (loose tolerance), if > 3x the target.
    polish_tolerance : max|F|/<f> at which FIRE hands over to the Newton polish.
    progress : callable taking one line of text, called every ``progress_seconds`` seconds.
    certify : compute the lowest Hessian eigenvalues of the non-rattler subsystem.
    stress_ratio : target sigma_xx / sigma_yy in [0.8, 1.25] at mean stress ``pressure``; 1 (the
        default) is the isotropic path, bit for bit; otherwise the cell's aspect is a further
        degree of freedom (:mod:`.biaxial`, :mod:`.biaxial_protocol`).
    minimiser : the slow phase at the target pressure, one of :data:`MINIMISERS`: "fire" (FIRE
        to ``polish_tolerance``) or "lbfgs" (FIRE to max|F|/<f> <= RUNG_FORCE_TOL, then the
        L-BFGS of :mod:`.lbfgs` on the enthalpy to ``polish_tolerance``; isotropic only), both
        followed by the Newton polish. The ladder is FIRE either way.

    Returns
    -------
    PackResult with the packing (arrays and attributes of the packing file) and eigenvalues.
    """
    t0 = time.perf_counter()
    _check_args(n_grains, diameter_min, diameter_max, pressure, force_tolerance, dt_max,
                stress_ratio)
    _check_minimiser(minimiser, stress_ratio)
    say = progress if progress is not None else (lambda line: None)
    rng = np.random.default_rng(seed)
    r0 = draw_radii(n_grains, diameter_min, diameter_max, rng)
    x, h, order = deposit(r0, PHI_START if n_grains >= 50 else PHI_START_FEW, rng)
    run = _Run(x, r0[order], h, seed, dt_max, SKIN * diameter_min, max_steps, say,
               progress_seconds)
    rungs = [p for p in ladder if p > 3 * pressure] + [pressure]
    protocol = ("FIRE2 pressure-controlled, ladder " + " -> ".join(f"{p:g}" for p in rungs)
                + (f", FIRE to {polish_tolerance:g} then Newton polish" if newton else ""))
    if stress_ratio != 1.0:
        protocol = protocol.replace("FIRE2 pressure-controlled", "FIRE2 biaxial stress-controlled "
                                    f"(sigma_xx/sigma_yy = {stress_ratio:g}, affine cell aspect)")
        x, hx, hy = pack_biaxial(run, rungs, stress_ratio, force_tolerance, pressure_tolerance,
                                 polish_tolerance, newton)
    else:
        if minimiser == "lbfgs":
            protocol = protocol.replace(f", FIRE to {polish_tolerance:g}",
                                        f", FIRE to {RUNG_FORCE_TOL:g}, L-BFGS to "
                                        f"{polish_tolerance:g}")
            if not newton:
                protocol += f", FIRE to {RUNG_FORCE_TOL:g} then L-BFGS"
        x, hx = _pack_isotropic(run, rungs, pressure, force_tolerance, pressure_tolerance,
                                polish_tolerance, newton, minimiser)
        hy = hx
    meta = dict(seed=int(seed), pressure_target=float(pressure),
                force_tolerance=float(force_tolerance),
                pressure_tolerance=float(pressure_tolerance), fire_steps=int(run.steps),
                newton_steps=int(run.newton_steps), wall_seconds=time.perf_counter() - t0,
                protocol=protocol, diameter_min=float(diameter_min),
                diameter_max=float(diameter_max), dt_max=float(dt_max),
                stress_ratio=float(stress_ratio), minimiser=minimiser,
                lbfgs_evaluations=int(run.lbfgs_evals))
    result = _record(x, run.r0, (hx, hy), meta, certify, say)
    result.fire_rebuilds = int(run.state.rebuilds)
    result.fire_restarts = int(run.state.restarts)
    return result


def _pack_isotropic(run: _Run, rungs, pressure, force_tolerance, pressure_tolerance,
                    polish_tolerance, newton, minimiser="fire"):
    """The isotropic stages: the ladder, the slow phase (``minimiser``) + Newton polish at the
    target, final units. Returns the blocked (x, h) in final units."""
    for p_rung in rungs[:-1]:
        _relax(run, p_rung, RUNG_FORCE_TOL, RUNG_PRESSURE_TOL)
    relax = _slow_phase(run, pressure, minimiser)
    final = None
    if newton:
        final = _polish_at_target(run, pressure, force_tolerance, pressure_tolerance,
                                  polish_tolerance, relax)
    else:
        relax(run, pressure, force_tolerance, pressure_tolerance)
    if final is None:
        final = _to_final_units(run, pressure, force_tolerance, pressure_tolerance)
    return final


def _final_state(x, r0, hx, hy, meta):
    """Residual forces, mean stress, mean contact force, max|F|/<f> and contacts of the final
    state; raises PackingError if it is not blocked (both normal stresses on the biaxial
    path, the pressure on the isotropic one, whose arithmetic this leaves unchanged)."""
    ratio_target = meta["stress_ratio"]
    if ratio_target == 1.0:
        fres, P, fmean, fmax = net_forces(x, r0, hx)
        errs = [P / meta["pressure_target"] - 1]
        c = contact_list(x, r0, hx)
    else:
        fres, sxx, syy, fmean, fmax = net_forces_rect(x, r0, hx, hy)
        P = 0.5 * (sxx + syy)
        txx, tyy, _ = stress_targets(meta["pressure_target"], ratio_target)
        errs = [sxx / txx - 1, syy / tyy - 1]
        c = contact_list_rect(x, r0, hx, hy)
    ratio = fmax / fmean if fmean > 0 else np.inf
    if not (ratio <= meta["force_tolerance"]
            and max(abs(e) for e in errs) <= meta["pressure_tolerance"]):
        raise PackingError(f"seed {meta['seed']}: final state not blocked after rescaling "
                           f"(P = {P:.6e}, relative stress errors {errs}, max|F|/<f> = "
                           f"{ratio:.3e})")
    return fres, P, fmean, ratio, c


def _record(x, r0, sides, meta: dict, certify: bool, say) -> PackResult:
    """Check the final state (x (N, 2), radii r0 (N,), walls at +-hx, +-hy with ``sides`` =
    (hx, hy)) against the blocked criterion, find rattlers, certify, and assemble the packing
    with its attributes (``meta`` holds the run's: seed, tolerances, steps, protocol, ...)."""
    n = x.shape[0]
    hx, hy = sides
    fres, P, fmean, ratio, c = _final_state(x, r0, hx, hy, meta)
    stress = stress_tensor(c, 4 * hx * hy)
    thr = contact_threshold(c)
    rattler, z = find_rattlers(n, c, thr)
    t_cert = time.perf_counter()
    eig = stability_eigenvalues(n, c, rattler) if certify else np.array([])
    t_cert = time.perf_counter() - t_cert
    phi = float(np.pi * np.sum(r0**2) / (4 * hx * hy))
    attrs = dict(seed=meta["seed"], n_grains=int(n), pressure_target=meta["pressure_target"],
                 pressure=float(P), packing_fraction=phi, max_force_ratio=float(ratio),
                 force_tolerance=meta["force_tolerance"],
                 pressure_tolerance=meta["pressure_tolerance"],
                 fire_steps=meta["fire_steps"], newton_steps=meta["newton_steps"],
                 wall_seconds=float(meta["wall_seconds"]), spring_constant=1.0,
                 grain_mass=1.0, protocol=meta["protocol"],
                 diameter_min=meta["diameter_min"], diameter_max=meta["diameter_max"],
                 contact_threshold=float(thr), mean_contact_force=float(fmean),
                 n_rattlers=int(rattler.sum()), dt_max=meta["dt_max"],
                 lowest_eigenvalue=float(eig[0]) if eig.size else float("nan"),
                 certificate_seconds=float(t_cert), package_version=__version__,
                 stress_ratio_target=meta["stress_ratio"], stress_xx=float(stress[0]),
                 stress_yy=float(stress[1]), stress_xy=float(stress[2]),
                 minimiser=meta["minimiser"], lbfgs_evaluations=meta["lbfgs_evaluations"])
    packing = Packing(positions=x, radii=r0.copy(), walls=np.array([-hx, hx, -hy, hy]),
                      residual_force=fres, z=z, rattler=rattler, contact_i=c.i,
                      contact_j=c.j, contact_overlap=c.overlap,
                      contact_force=c.overlap * 1.0,
                      contact_angle=np.arctan2(c.normal[:, 1], c.normal[:, 0]), attrs=attrs)
    say(f"blocked: N = {n}, P = {P:.9e}, phi = {phi:.5f}, max|F|/<f> = {ratio:.3e}, "
        f"FIRE steps = {meta['fire_steps']}, L-BFGS evaluations = "
        f"{meta['lbfgs_evaluations']}, Newton rounds = {meta['newton_steps']}, "
        f"rattlers = {rattler.sum()}, lowest eigenvalue = {attrs['lowest_eigenvalue']:.3e}, "
        f"{meta['wall_seconds']:.1f} s to blocked, {t_cert:.1f} s certificate")
    return PackResult(packing=packing, eigenvalues=eig)


# ----------------------------------------------------------------------------------------
# The slow phase by L-BFGS (edwards.dem.lbfgs): the only place the protocol runs it.
def _check_minimiser(minimiser: str, stress_ratio: float) -> None:
    """Refuse an unknown minimiser, and L-BFGS on the biaxial path (its enthalpy has no
    cell-aspect degree of freedom)."""
    if minimiser not in MINIMISERS:
        raise ValueError(f"minimiser = {minimiser!r}: must be one of {list(MINIMISERS)}")
    if minimiser == "lbfgs" and stress_ratio != 1.0:
        raise ValueError(f"minimiser = 'lbfgs' with stress_ratio = {stress_ratio}: the L-BFGS "
                         f"slow phase is isotropic only (use minimiser = 'fire')")


def _slow_phase(run: _Run, pressure: float, minimiser: str):
    """The relax function of the slow phase at the target: FIRE's :func:`_relax`, or, for
    "lbfgs", FIRE to max|F|/<f> <= RUNG_FORCE_TOL (the far-from-balance phase) and then
    :func:`_relax_lbfgs`."""
    if minimiser != "lbfgs":
        return _relax
    _relax(run, pressure, RUNG_FORCE_TOL, RUNG_PRESSURE_TOL)
    return _relax_lbfgs


def _relax_lbfgs(run: _Run, p: float, ftol: float, ptol: float) -> None:
    """L-BFGS on the enthalpy at target pressure ``p`` until max|F|/<f> <= ftol and
    |P/p - 1| <= ptol, in chunks of growing length (progress lines between chunks; each chunk
    starts with an empty history); the evaluations count against ``max_steps`` together with
    FIRE's steps. Raises PackingError as :func:`_relax` does."""
    stage = f"p={p:g} (L-BFGS)"
    params = LbfgsParams(1.0, p, ftol, ptol, run.skin,
                         max_step=LBFGS_MAX_STEP * run.skin,
                         q_factor=run.params.q_factor)
    chunk = 5000
    P, ratio = 0.0, np.inf
    while True:
        budget = run.max_steps - run.steps - run.lbfgs_evals
        if budget <= 0:
            raise PackingError(
                f"no convergence within max_steps = {run.max_steps} FIRE steps and L-BFGS "
                f"evaluations (seed {run.seed}, stage {stage}: P = {P:.4e}, max|F|/<f> = "
                f"{ratio:.3e}, target {ftol:g})")
        out = run_lbfgs(run.x, run.r0, run.h, run.nl, run.state, params, min(chunk, budget))
        run.state, P, ratio = out.state, out.pressure, out.force_ratio
        run.lbfgs_evals += out.evaluations
        if out.status == OVERFLOW:
            s = run.scale
            run.nl = NeighbourList(run.x, s * run.r0, run.h, run.skin,
                                   capacity=2 * run.nl.i.size)
            run.state = run.state._replace(s_ref=s)
            continue
        _raise_on_failure(run, out.status, stage)
        now = time.perf_counter()
        if now - run.last_said >= run.progress_seconds:
            run.say(f"stage {stage} evaluation {run.lbfgs_evals} P = {P:.6e} max|F|/<f> = "
                    f"{ratio:.3e} (stage stops at {ftol:g})")
            run.last_said = now
        if out.status == CONVERGED:
            return
        chunk = min(2 * chunk, 50000)
