r"""Several chains of the force network ensemble of one packing, with their convergence.

:func:`sample_packing` builds the network (:mod:`edwards.fne.network`), its null space
(:mod:`edwards.fne.basis`) and the rounded frame at the analytic centre
(:mod:`edwards.fne.sampler`), then runs :attr:`FNESettings.n_chains` chains from different
starts (:data:`STARTS`: the DEM's forces, the analytic centre, near-boundary points) for
``n_sweeps`` sweeps each. Burn-in rule: the first ``burn_in`` fraction of every chain is
discarded. With ``reround_sweeps`` = P > 0 every chain first runs a pilot of P sweeps in the
Dikin frame; the pooled covariance of all chains' pilot coordinates re-rounds the frame
(:func:`edwards.fne.sampler.pilot_covariance`, :meth:`edwards.fne.sampler.Rounding.rerounded`)
and each chain continues from its own pilot state (the chains stay as far apart as their
pilots left them) in the new, fixed frame. The pilot lies inside the discarded part (P <=
the burn-in sweeps), so every kept sweep is a step of an exact MCMC of the uniform measure.
After every sweep the *traced scalars* are recorded: per Z population of the interior
non-rattlers sd(s) and :math:`\beta` by moments
(:math:`\langle t\rangle^2/\mathrm{Var}\,t`, t of eq. 1), the same over all of them, P_f(0)
(:func:`edwards.stats.ensemble.pf_features`) and a random linear functional of the forces;
on the kept sweeps their integrated autocorrelation times, split-R-hat, ESS and Monte Carlo
errors (:mod:`edwards.fne.diagnostics`). Every ``thin``-th kept sweep is a *snapshot*: the loads
w_x, w_y of the kept grains and the P_f forces, which the ensemble step fits with the study's
estimators. An isostatic network (k = 0) has one state, the DEM's: it is returned as the only
snapshot and not sampled.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.linalg as sla

from ..formats.packing import Packing
from ..stats.ensemble import pf_features
from . import basis, diagnostics, sampler
from .loads import LoadOperator
from .network import NetworkError, build_network

#: Start of chain c: STARTS[c] for c < 3, near-boundary for every further chain.
STARTS = ("dem", "centre", "boundary")
#: The moves of a chain (FNESettings.move).
MOVES = ("hit_and_run", "billiard")
#: Fewest interior non-rattlers of a Z population whose scalars are traced.
MIN_TRACED = 20


@dataclasses.dataclass(frozen=True)
class FNESettings:
    """n_chains (>= 2), n_sweeps per chain, burn_in (fraction of each chain discarded, in
    [0, 1)), thin (sweeps between snapshots), seed (the numpy Generator's), radial_every
    (coordinate steps between radial moves about the analytic centre,
    :func:`edwards.fne.sampler.radial_kernel`; 0: none), reround_sweeps (pilot sweeps per
    chain after which the frame is re-rounded by the pilot's covariance, module docstring;
    0: none, the Dikin frame throughout; at most the burn-in sweeps), move (``hit_and_run``:
    coordinate sweeps; ``billiard``: one billiard trajectory per "sweep",
    :func:`edwards.fne.sampler.run_billiard`, durations uniform on [0, billiard_length], at
    most billiard_cap reflections, a column cache of billiard_cache facets shared by the
    chains; no radial moves or pilot re-rounding with it)."""

    n_chains: int = 4
    n_sweeps: int = 100
    burn_in: float = 0.5
    thin: int = 5
    seed: int = 0
    radial_every: int = 0
    reround_sweeps: int = 0
    move: str = "billiard"
    billiard_length: float = 160.0
    billiard_cap: int = 2000
    billiard_cache: int = 1024

    def __post_init__(self):
        self._check_move()
        if int(self.n_chains) < 2:
            raise ValueError(f"fne n_chains = {self.n_chains}: need >= 2 (R-hat compares chains)")
        if not 0.0 <= float(self.burn_in) < 1.0:
            raise ValueError(f"fne burn_in = {self.burn_in}: need a fraction in [0, 1)")
        if int(self.thin) < 1 or int(self.n_sweeps) < 4:
            raise ValueError(
                f"fne thin = {self.thin}, n_sweeps = {self.n_sweeps}: need "
                f"thin >= 1 and n_sweeps >= 4"
            )
        if int(self.radial_every) < 0:
            raise ValueError(
                f"fne radial_every = {self.radial_every}: need >= 0 (0: no radial move)"
            )
        if not 0 <= int(self.reround_sweeps) <= self.n_burn:
            raise ValueError(
                f"fne reround_sweeps = {self.reround_sweeps}: need 0 (none) up to "
                f"the {self.n_burn} burn-in sweeps (the pilot is burn-in)"
            )
        if int(self.n_sweeps) * (1.0 - float(self.burn_in)) < max(4, int(self.thin)):
            raise ValueError(
                f"fne n_sweeps = {self.n_sweeps}, burn_in = {self.burn_in}: fewer "
                f"than 4 kept sweeps or than one snapshot per chain"
            )

    def _check_move(self):
        if self.move not in MOVES:
            raise ValueError(f"fne move = {self.move!r}: need one of {MOVES}")
        if self.move == "billiard" and (int(self.radial_every) or int(self.reround_sweeps)):
            raise ValueError("fne move = 'billiard': radial_every and reround_sweeps must be 0")
        if not (
            float(self.billiard_length) > 0
            and int(self.billiard_cap) >= 0
            and int(self.billiard_cache) >= 0
        ):
            raise ValueError(
                f"fne billiard_length = {self.billiard_length}, billiard_cap = "
                f"{self.billiard_cap}, billiard_cache = {self.billiard_cache}: need "
                f"length > 0, cap >= 0, cache >= 0"
            )

    @property
    def n_burn(self) -> int:
        return int(np.floor(float(self.burn_in) * int(self.n_sweeps)))


def memory_bytes(n_contacts: int, k: int) -> int:
    """Peak memory of one packing's sampling, estimated: the basis, the rounded directions and
    the LU's right-hand sides, three (M, k) float64 arrays, plus 200 MB for the rest."""
    return 3 * 8 * int(n_contacts) * int(k) + 200 * 2**20


@dataclasses.dataclass
class FNERun:
    """Everything one packing's sampling returns (stored by :mod:`edwards.fne.io`)."""

    network: dict
    settings: FNESettings
    timings: dict
    trace_names: list
    traces: np.ndarray  # (chains, sweeps, quantities)
    diagnostics: dict  # name -> diagnostics.summary of the kept sweeps
    grains: dict  # grain, z, rattler (G,) and the DEM's w_x, w_y
    snapshots: dict  # w_x, w_y (S, G), pf_force (S, P), chain, sweep (S,)
    contact_mean: np.ndarray  # (M,) over kept sweeps
    contact_sd: np.ndarray  # (M,)
    starts: list = dataclasses.field(default_factory=list)
    # w_x, w_y (1, G), pf_force (1, P) at the analytic centre of the polytope (the maximiser
    # of sum ln f, another point measure on it, sampler.converged_centre; the DEM's state when
    # k = 0) and the Newton decrement (1,) it was left at; empty: not stored
    centre: dict = dataclasses.field(default_factory=dict)


class Tracer:
    """The traced scalars of a state (module docstring), from its network forces f (M,)."""

    def __init__(self, op: LoadOperator, contact: np.ndarray, rng: np.random.Generator):
        self.op, self.contact = op, contact
        nr = ~op.rattler
        zs, counts = np.unique(op.z[nr], return_counts=True)
        self.pops = [("all", nr)] + [
            (str(int(z)), nr & (op.z == z)) for z, c in zip(zs, counts) if c >= MIN_TRACED
        ]
        self.v = rng.standard_normal(contact.size)
        self.names = (
            [f"sd_s_{p}" for p, _ in self.pops]
            + [f"beta_moments_{p}" for p, _ in self.pops]
            + ["p0", "projection"]
        )

    def __call__(self, f) -> np.ndarray:
        F = self.op.full_forces(self.contact, f)
        sh = self.op.shape(F)
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._scalars(F, sh, f)

    def _scalars(self, F, sh, f) -> np.ndarray:
        one = [m.sum() < 2 for _, m in self.pops]
        sd = [np.nan if o else np.std(sh["s"][m], ddof=1) for o, (_, m) in zip(one, self.pops)]
        bm = [
            np.nan if o else np.mean(sh["t"][m]) ** 2 / np.var(sh["t"][m], ddof=1)
            for o, (_, m) in zip(one, self.pops)
        ]
        p0 = pf_features(F[self.op.pf_contact])["p0"]
        return np.array(sd + bm + [p0, float(self.v @ f) / np.sqrt(self.v.size)])


def _starts(rounding, net, settings, rng) -> tuple[list, list]:
    names = [STARTS[c] if c < len(STARTS) else "boundary" for c in range(settings.n_chains)]
    ys = [
        rounding.coordinates(net.dem_force)
        if n == "dem"
        else np.zeros(rounding.k)
        if n == "centre"
        else sampler.near_boundary_start(rounding, rng)
        for n in names
    ]
    return names, ys


def _step(rounding, y, f, settings, rng, cache):
    """(f, y) after one sweep of the chain's move (a billiard trajectory: one "sweep")."""
    if settings.move == "billiard":
        f, y, _, _ = sampler.run_billiard(
            rounding,
            y,
            1,
            rng,
            f=f,
            cache=cache,
            length=float(settings.billiard_length),
            cap=int(settings.billiard_cap),
        )
        return f, y
    return sampler.run_sweeps(rounding, y, 1, rng, f=f, radial_every=int(settings.radial_every))


def _chain(rounding, y, sweeps, settings, tracer, rng, acc, f=None, cache=None):
    """Sweeps ``sweeps`` (a range of sweep indices) of one chain from y (forces f, default
    point(y)): their traces (len, Q), the snapshots' network forces, the final (f, y) and the
    coordinates y after every sweep (len, k)."""
    trace, snaps, ys = [], [], []
    f = rounding.point(y) if f is None else f
    for s in sweeps:
        f, y = _step(rounding, y, f, settings, rng, cache)
        trace.append(tracer(f))
        ys.append(y)
        kept = s - settings.n_burn
        if kept >= 0:
            acc[0] += f
            acc[1] += f * f
            acc[2] += 1
            if (kept + 1) % int(settings.thin) == 0:
                snaps.append((s, f.copy()))
    return np.array(trace).reshape(len(sweeps), -1), snaps, (f, y), np.array(ys)


def run_chains(rounding, ys, settings, tracer, rng, acc, log=lambda msg: None, names=None):
    """Every chain from its start ys[c] (class docstring's settings; module docstring's
    pilot): traces (chains, n_sweeps, Q), snapshots [(chain, sweep, f)] and the frame the
    kept sweeps used. Without a pilot the chains run one after the other, each all its sweeps
    (the random numbers of the plain sampler); with one, every chain's pilot, then every
    chain's rest."""
    t0 = time.process_time()
    names = names or [str(c) for c in range(len(ys))]
    n, pilot = int(settings.n_sweeps), int(settings.reround_sweeps)
    parts = [range(0, n)] if pilot == 0 else [range(0, pilot), range(pilot, n)]
    states = [(None, np.asarray(y, np.float64)) for y in ys]
    cache = (
        sampler.billiard_cache(rounding, int(settings.billiard_cache))
        if settings.move == "billiard"
        else None
    )
    traces, snaps = [[] for _ in ys], []
    for i, sweeps in enumerate(parts):
        coords = []
        for c, (f, y) in enumerate(states):
            tr, sn, states[c], yc = _chain(
                rounding, y, sweeps, settings, tracer, rng, acc, f, cache
            )
            traces[c].append(tr)
            snaps += [(c, s, g) for s, g in sn]
            coords.append(yc)
            log(
                f"chain {c} ({names[c]}): sweeps {sweeps.start}..{sweeps.stop}, "
                f"{time.process_time() - t0:.1f} s"
            )
        if i + 1 < len(parts):
            rounding, Lc = rounding.rerounded(sampler.pilot_covariance(np.concatenate(coords)))
            states = [(f, sla.solve_triangular(Lc, y, lower=True)) for f, y in states]
            log(f"re-rounded by the covariance of {sum(len(x) for x in coords)} pilot sweeps")
    snaps.sort(key=lambda x: (x[0], x[1]))
    return np.array([np.concatenate(t) for t in traces]), snaps, rounding


def _network_summary(net) -> dict:
    return {
        "n_nonrattlers": net.n_grains,
        "n_contacts": net.n_contacts,
        "n_wall_contacts": net.n_wall_contacts,
        "rank": net.rank,
        "k": net.k,
        "n_rows": int(net.A.shape[0]),
        "dem_residual": net.residual(net.dem_force),
    }


def sample_packing(
    packing: Packing,
    boundary_width: float,
    settings: FNESettings,
    *,
    source: str = "<packing>",
    log=None,
    max_memory_bytes: float = float("inf"),
) -> FNERun:
    """Sample one packing's force network ensemble (module docstring); ``log(msg)`` gets
    progress lines. Refusals (:class:`edwards.fne.network.NetworkError`) name ``source``; a
    network whose :func:`memory_bytes` exceeds ``max_memory_bytes`` is refused before the
    basis is built."""
    log = log or (lambda msg: None)
    rng = np.random.default_rng(int(settings.seed))
    clock = time.process_time
    t0 = clock()
    net = build_network(packing, source=source)
    op = LoadOperator.of(packing, boundary_width, source=source)
    if not np.any(~op.rattler):
        raise NetworkError(
            f"{source}: no interior non-rattler inside the boundary layer of "
            f"{boundary_width:g} mean diameters: nothing to measure"
        )
    timings = {"matrix": clock() - t0}
    need = memory_bytes(net.n_contacts, net.k) + (
        8 * net.n_contacts * min(int(settings.billiard_cache), net.n_contacts)
        if settings.move == "billiard"
        else 0
    )
    log(
        f"network: {_network_summary(net)}; peak memory ~{need / 2**30:.2f} GB; "
        f"{settings.n_chains} chains x {settings.n_sweeps} sweeps of {net.k} steps"
    )
    if need > max_memory_bytes:
        raise NetworkError(
            f"{source}: the force network ensemble needs ~{need / 2**30:.2f} GB "
            f"(k = {net.k}, M = {net.n_contacts}), more than the "
            f"{max_memory_bytes / 2**30:.2f} GB allowed (fne.max_memory_gb)"
        )
    tracer = Tracer(op, net.contact, rng)
    if net.k == 0:
        log(
            f"isostatic network (k = 0, {net.n_contacts} contacts for {net.rank} independent "
            f"balance rows): exactly one state, the DEM's forces; no chain is run"
        )
        return _isostatic(net, op, settings, tracer, timings)
    t0 = clock()
    B = basis.null_space(net, rng)
    timings["basis"] = clock() - t0
    t0 = clock()
    rounding = sampler.Rounding.of(net.dem_force, B, source=source)
    names, ys = _starts(rounding, net, settings, rng)
    timings["start"] = clock() - t0
    log(f"basis {timings['basis']:.1f} s, centre {timings['start']:.1f} s (CPU)")
    t0 = clock()
    acc = [np.zeros(net.n_contacts), np.zeros(net.n_contacts), 0]
    traces, snaps, _ = run_chains(rounding, ys, settings, tracer, rng, acc, log, names)
    timings["sampling"] = clock() - t0
    t0 = clock()
    fc, info = sampler.converged_centre(rounding.centre, B, source=source)
    timings["centre"] = clock() - t0
    log(
        f"analytic centre: {info['iterations']} Newton steps, decrement "
        f"{info['decrement']:.2g} ({'converged' if info['converged'] else 'NOT converged'}), "
        f"{timings['centre']:.1f} s (CPU)"
    )
    run = _result(net, op, settings, tracer, timings, traces, snaps, acc, names)
    run.centre = {**_centre(net, op, fc), "decrement": np.array([info["decrement"]])}
    return run


def _centre(net, op, f) -> dict:
    """The loads (1, G) and P_f forces (1, P) of one network state f (M,)."""
    F = op.full_forces(net.contact, np.asarray(f, np.float64)[None, :])
    w_x, w_y = op.loads(F)
    return {"w_x": w_x, "w_y": w_y, "pf_force": F[:, op.pf_contact]}


def _result(net, op, settings, tracer, timings, traces, snaps, acc, names) -> FNERun:
    kept = traces[:, settings.n_burn :, :]
    diag = (
        {n: diagnostics.summary(kept[:, :, q]) for q, n in enumerate(tracer.names)}
        if traces.shape[1] > 1
        else {}
    )
    F = op.full_forces(net.contact, np.array([f for _, _, f in snaps]))
    w_x, w_y = op.loads(F)
    dem = op.loads(op.dem_force)
    mean = acc[0] / max(acc[2], 1)
    sd = np.sqrt(np.maximum(acc[1] / max(acc[2], 1) - mean**2, 0.0))
    return FNERun(
        network=_network_summary(net),
        settings=settings,
        timings=timings,
        trace_names=list(tracer.names),
        traces=traces,
        diagnostics=diag,
        grains={
            "grain": op.grain,
            "z": op.z,
            "rattler": op.rattler,
            "dem_w_x": dem[0],
            "dem_w_y": dem[1],
        },
        snapshots={
            "w_x": w_x,
            "w_y": w_y,
            "pf_force": F[:, op.pf_contact],
            "chain": np.array([c for c, _, _ in snaps], np.int64),
            "sweep": np.array([s for _, s, _ in snaps], np.int64),
        },
        contact_mean=mean,
        contact_sd=sd,
        starts=list(names),
    )


def _isostatic(net, op, settings, tracer, timings) -> FNERun:
    """k = 0: the DEM's state is the only one (no chain, zero spread)."""
    timings.update(basis=0.0, start=0.0, sampling=0.0, centre=0.0)
    tr = np.broadcast_to(tracer(net.dem_force), (1, 1, len(tracer.names))).copy()
    snaps = [(0, 0, net.dem_force.copy())]
    acc = [net.dem_force.copy(), net.dem_force**2, 1]
    run = _result(
        net,
        op,
        dataclasses.replace(settings, burn_in=0.0),
        tracer,
        timings,
        tr,
        snaps,
        acc,
        ["dem"],
    )
    run.centre = {**_centre(net, op, net.dem_force), "decrement": np.zeros(1)}
    run.diagnostics = {
        n: {
            "mean": float(v),
            "sd": 0.0,
            "tau_int": 1.0,
            "rhat": 1.0,
            "ess": float("inf"),
            "mc_error": 0.0,
        }
        for n, v in zip(tracer.names, tr[0, 0])
    }
    return run
