"""The biaxial branch of :func:`edwards.dem.pack` (stress ratio != 1): FIRE down the pressure
ladder at the target stress ratio, FIRE + Newton polish at the target, final units.

Mirrors the isotropic stages of :mod:`.protocol` with the biaxial kernels of :mod:`.biaxial`
and the polish of :mod:`.biaxial_newton`; the isotropic stages are not used here, nor changed.
"""

from __future__ import annotations

import time

import numpy as np

from . import biaxial
from .biaxial import (BiaxParams, contact_list_rect, half_sides, neighbour_list_rect,
                      net_forces_rect, run_fire_rect, stress_targets)
from .biaxial_newton import newton_polish_rect
from .errors import PackingError
from .fire import CONVERGED, ESCAPED, NAN, OVERFLOW
from .rattlers import contact_threshold, find_rattlers

#: Largest cell aspect max(hx/hy, hy/hx) before the run is stopped: frictionless discs have a
#: small macroscopic friction, and above the stress ratio they can sustain the packing flows
#: (the cell keeps stretching) instead of blocking.
MAX_ASPECT = 4.0


def sides(run) -> tuple[float, float]:
    """The run's current wall half-sides (hx, hy) at its FIRE scale."""
    return half_sides(run.h, run.state.xi, run.q_unit * biaxial.ASPECT_UNIT)


def relax_rect(run, p: float, ratio: float, ftol: float, ptol: float) -> None:
    """Biaxial FIRE at mean stress ``p`` and sigma_xx/sigma_yy = ``ratio`` until max|F|/<f>
    <= ftol and both normal stresses are within ptol of their targets (chunks of growing
    length, progress lines between them); raises PackingError on NaN, an escaped grain or an
    exhausted step budget."""
    stage = f"p={p:g} ratio={ratio:g}"
    params = BiaxParams(1.0, p, stress_targets(p, ratio)[2], ftol, ptol, run.dt_max, run.skin,
                        biaxial.ASPECT_UNIT)
    chunk = 2000
    sxx = syy = 0.0
    ratio_now = np.inf
    while True:
        budget = run.max_steps - run.steps
        if budget <= 0:
            raise PackingError(
                f"no convergence within max_steps = {run.max_steps} FIRE steps (seed "
                f"{run.seed}, stage {stage}: sigma_xx = {sxx:.4e}, sigma_yy = {syy:.4e}, "
                f"max|F|/<f> = {ratio_now:.3e}, target {ftol:g})")
        out, sxx, syy = run_fire_rect(run.x, run.v, run.f, run.r0, run.h, run.nl, run.state,
                                      params, min(chunk, budget))
        run.state, ratio_now = out.state, out.force_ratio
        run.steps += out.steps
        if out.status == OVERFLOW:
            s = run.scale
            hx, hy = sides(run)
            run.nl = neighbour_list_rect(run.x, s * run.r0, hx, hy, run.skin,
                                         capacity=2 * run.nl.i.size)
            run.state = run.state._replace(s_ref=s)
            continue
        _raise_on_failure(run, out.status, stage)
        aspect = np.divide(*sides(run))
        if max(aspect, 1.0 / aspect) > MAX_ASPECT:
            raise PackingError(
                f"the packing flows at stress_ratio = {ratio:g} (seed {run.seed}, stage "
                f"{stage}, step {run.steps}): cell aspect hx/hy = {aspect:.3f} beyond "
                f"{MAX_ASPECT:g}, sigma_xx/sigma_yy = {sxx / syy:.4f}; frictionless discs "
                f"cannot sustain this stress ratio, use one closer to 1")
        now = time.perf_counter()
        if now - run.last_said >= run.progress_seconds:
            run.say(f"stage {stage} step {run.steps} (budget {run.max_steps}) sigma_xx = "
                    f"{sxx:.6e} sigma_yy = {syy:.6e} hx/hy = {aspect:.5f} max|F|/<f> = "
                    f"{ratio_now:.3e} (stage stops at {ftol:g}) dt = {run.state.dt:.3f}")
            run.last_said = now
        if out.status == CONVERGED:
            return


def _raise_on_failure(run, status: int, stage: str) -> None:
    if status == NAN:
        raise PackingError(f"NaN in the FIRE state (seed {run.seed}, stage {stage}, "
                           f"step {run.steps})")
    if status == ESCAPED:
        hx, hy = sides(run)
        bad = np.flatnonzero(~((np.abs(run.x[:, 0]) < hx + 1.0)
                               & (np.abs(run.x[:, 1]) < hy + 1.0)))
        raise PackingError(f"grain {int(bad[0])} left the cell (seed {run.seed}, stage "
                           f"{stage}, step {run.steps}, position {run.x[bad[0]]})")


def blocked_rect(x, r0, hx, hy, txx, tyy, force_tolerance, pressure_tolerance) -> bool:
    """The blocked criterion in a biaxial cell: force balance and both normal stresses."""
    _, sxx, syy, fmean, fmax = net_forces_rect(x, r0, hx, hy, 1.0)
    return bool(fmean > 0 and fmax / fmean <= force_tolerance
                and abs(sxx / txx - 1) <= pressure_tolerance
                and abs(syy / tyy - 1) <= pressure_tolerance)


def _polish(run, x, hx, hy, txx, tyy, force_tolerance, pressure_tolerance):
    c = contact_list_rect(x, run.r0, hx, hy)
    ratt, _ = find_rattlers(x.shape[0], c, contact_threshold(c))
    out = newton_polish_rect(x, run.r0, hx, hy, txx, tyy, ratt, force_tolerance,
                             pressure_tolerance, 1.0, log=run.say)
    run.newton_steps += 1
    return out


def pack_biaxial(run, rungs, ratio, force_tolerance, pressure_tolerance, polish_tolerance,
                 newton: bool = True):
    """The biaxial stages from the deposited ``run`` (a :class:`.protocol._Run`): the ladder
    ``rungs`` (the last one the target mean stress), then FIRE to ``polish_tolerance`` and the
    Newton polish in final units (radii exactly r0), retried after tighter FIRE as on the
    isotropic path. Returns the blocked (x, hx, hy) in final units; raises PackingError if no
    blocked state is reached."""
    for p_rung in rungs[:-1]:
        relax_rect(run, p_rung, ratio, 1e-2, 1e-2)
    pressure = rungs[-1]
    txx, tyy, _ = stress_targets(pressure, ratio)
    ftol = max(polish_tolerance, force_tolerance) if newton else force_tolerance
    ptol = max(1e-3, pressure_tolerance) if newton else pressure_tolerance
    for attempt in range(5 if newton else 1):
        relax_rect(run, pressure, ratio, ftol, ptol)
        s = run.scale
        hx, hy = sides(run)
        x, hx, hy = run.x / s, hx / s, hy / s
        if blocked_rect(x, run.r0, hx, hy, txx, tyy, force_tolerance, pressure_tolerance):
            return x, hx, hy
        if newton:
            out = _polish(run, x, hx, hy, txx, tyy, force_tolerance, pressure_tolerance)
            if out is not None and np.all(np.abs(out[0]) < (out[1], out[2])) and blocked_rect(
                    out[0], run.r0, out[1], out[2], txx, tyy, force_tolerance,
                    pressure_tolerance):
                return out
            run.say(f"Newton polish did not reach the criterion; FIRE continues to "
                    f"max|F|/<f> <= {max(ftol * 0.1, force_tolerance):g}")
        ftol = max(ftol * 0.1, force_tolerance)
        ptol = max(ptol * 0.1, pressure_tolerance)
    relax_rect(run, pressure, ratio, force_tolerance, pressure_tolerance)
    s = run.scale
    hx, hy = sides(run)
    return run.x / s, hx / s, hy / s
