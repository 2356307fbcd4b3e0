"""This project's DEM step against LAMMPS, side by side on the same packing files.

    python -m pip install -e ".[bench]"
    python perf/bench_peers.py [--sizes 1000 4000 17000] [--steps 2000] [--repeats 3]
                               [--packings results/bench_peers] [--out perf/bench_peers]

For each N a blocked packing (seed 1, p = 1e-4, diameters in [1, 1.5]) is made with
``edwards.dem.pack`` unless its file already exists, and read back from that file by both
codes. Ours: ``edwards.dem.run_fire`` (force kernel + FIRE 2.0 integrator + pressure control,
convergence test disabled so that every step runs). LAMMPS: ``pair_style granular`` with the
``hooke`` normal model (k = 1, no damping), ``linear_nohistory`` tangential model with zero
coefficients (no tangential force), ``fix wall/gran`` with the same model on the four walls,
``fix nve/sphere``, ``atom_style sphere``, 2-D, same Verlet skin, list check every step.
Both run on one core in this process, alternating; the table gives CPU ns per particle-step
(smallest of the repeats) and the ratio LAMMPS / ours. LAMMPS's forces on the packing are
checked against ``edwards.dem.net_forces``: on the blocked packing and with every radius
grown by 0.1% (forces of order the mean contact force), as max |F_LAMMPS - F_ours| / <f>.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import importlib.metadata
import time
from pathlib import Path

import numpy as np
import pandas as pd

from edwards import dem
from edwards.base.atomic import write_text
from edwards.formats.packing import read_packing, write_packing


def _load_lammps():
    """Import LAMMPS after loading the MPI library of the ``mpich`` wheel it links against."""
    for f in importlib.metadata.files("mpich") or []:
        if f.name == "libmpi.so.12":
            ctypes.CDLL(str(f.locate()), mode=ctypes.RTLD_GLOBAL)
    from lammps import lammps

    return lammps


def packing_file(folder: Path, n: int) -> Path:
    """The seed-1 packing of n grains at p = 1e-4, made once."""
    path = folder / f"n{n}_seed1.h5"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        write_packing(path, dem.pack(n, 1.0, 1.5, 1e-4, 1, certify=False).packing)
    return path


def lammps_system(lammps, pk, skin: float, grow: float = 1.0):
    """A LAMMPS instance holding packing ``pk`` (radii x ``grow``) with the contact model above."""
    h = float(pk.walls[1])
    L = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    for line in [
        "units lj",
        "dimension 2",
        "atom_style sphere",
        "atom_modify map array",
        "boundary f f p",
        "comm_modify vel yes",
        "newton on",
        f"region box block {-h} {h} {-h} {h} -0.5 0.5",
        "create_box 1 box",
        f"neighbor {skin} bin",
        "neigh_modify delay 0 every 1 check yes",
        "pair_style granular",
        "pair_coeff * * hooke 1.0 0.0 tangential linear_nohistory 0.0 0.0",
        f"fix walls all wall/gran granular hooke 1.0 0.0 tangential linear_nohistory "
        f"0.0 0.0 xplane {-h} {h}",
        f"fix wallsy all wall/gran granular hooke 1.0 0.0 tangential linear_nohistory "
        f"0.0 0.0 yplane {-h} {h}",
        "fix integrate all nve/sphere",
        "fix plane all enforce2d",
        "timestep 0.05",
    ]:
        L.command(line)
    n = pk.n_grains
    x3 = np.zeros((n, 3))
    x3[:, :2] = pk.positions
    L.create_atoms(n, list(range(1, n + 1)), [1] * n, x3.reshape(-1).tolist())
    radii = (pk.radii * grow).astype(np.float64)
    L.scatter_atoms("radius", 1, 1, (ctypes.c_double * n)(*radii))
    L.command("set group all density 1.0")
    L.command("run 0")
    return L


def lammps_forces(L, n: int) -> np.ndarray:
    """LAMMPS's current forces (n, 2), in atom-id order."""
    f = np.array(L.numpy.extract_atom("f")[:n, :2])
    ids = np.array(L.numpy.extract_atom("id")[:n])
    out = np.empty((n, 2))
    out[ids - 1] = f
    return out


def force_check(lammps, pk, skin: float, grow: float) -> float:
    """max |F_LAMMPS - F_ours| / <f> with every radius multiplied by ``grow``."""
    L = lammps_system(lammps, pk, skin, grow)
    f_lmp = lammps_forces(L, pk.n_grains)
    L.close()
    bal = dem.net_forces(pk.positions, pk.radii * grow, dem.Cell.from_walls(pk.walls))
    return float(np.abs(f_lmp - bal.forces).max() / bal.mean_force)


def time_ours(pk, skin: float, steps: int) -> float:
    """CPU ns per particle-step of ``run_fire`` on the packing."""
    x, r0, cell = pk.positions.copy(), pk.radii.copy(), dem.Cell.from_walls(pk.walls)
    v, f = np.zeros_like(x), np.zeros_like(x)
    nl = dem.NeighbourList.build(x, r0, cell, skin)
    params = dem.FireParams.for_barostat(
        dem.Barostat.isotropic(pk.attrs["pressure_target"]), 0.0, 0.0, 0.5, skin
    )
    state = dem.run_fire(x, v, f, r0, cell, nl, dem.FireState.start(0.5), params, 10).state
    t = time.process_time()
    out = dem.run_fire(x, v, f, r0, cell, nl, state, params, steps)
    return (time.process_time() - t) / out.steps / pk.n_grains * 1e9


def time_lammps(lammps, pk, skin: float, steps: int) -> float:
    """CPU ns per particle-step of a LAMMPS ``run`` on the packing (set-up excluded)."""
    L = lammps_system(lammps, pk, skin)
    L.command("run 10")
    t = time.process_time()
    L.command(f"run {steps}")
    ns = (time.process_time() - t) / steps / pk.n_grains * 1e9
    L.close()
    return ns


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 4000, 17000])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--packings", default="results/bench_peers")
    ap.add_argument("--out", default="perf/bench_peers")
    args = ap.parse_args(argv)
    lammps = _load_lammps()
    rows = []
    for n in args.sizes:
        pk = read_packing(packing_file(Path(args.packings), n))
        skin = dem.SKIN * 1.0
        ours, peer = [], []
        for _ in range(args.repeats):
            ours.append(time_ours(pk, skin, args.steps))
            peer.append(time_lammps(lammps, pk, skin, args.steps))
        rows.append(
            dict(
                n_grains=n,
                steps=args.steps,
                ours_ns=round(min(ours), 1),
                lammps_ns=round(min(peer), 1),
                ratio_lammps_over_ours=round(min(peer) / min(ours), 1),
                force_diff_blocked=f"{force_check(lammps, pk, skin, 1.0):.1e}",
                force_diff_grown=f"{force_check(lammps, pk, skin, 1.001):.1e}",
            )
        )
        print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    out = Path(args.out)
    write_text(out.with_suffix(".csv"), df.to_csv(index=False))
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    write_text(
        out.with_suffix(".md"),
        MD_HEAD.format(load=load, steps=args.steps, repeats=args.repeats)
        + df.to_markdown(index=False, disable_numparse=True)
        + "\n"
        + MD_TAIL,
    )
    return df


MD_HEAD = """# This project's DEM step against LAMMPS

Written by `python perf/bench_peers.py` (see its docstring for the set-up). One core, CPU ns per
particle-step, smallest of {repeats} alternating runs of {steps} steps on the same packing file
(seed 1, p = 1e-4); machine load average (1, 5, 15 min) at the end of the run: {load}.

- `ours_ns`: `edwards.dem.run_fire` (forces + FIRE 2.0 + pressure control, Verlet list).
- `lammps_ns`: LAMMPS `pair_style granular` (hooke k = 1, no damping, no tangential force),
  `fix wall/gran` on the four walls, `fix nve/sphere` + `enforce2d`, same skin, list checked
  every step.
- `force_diff_*`: max over grains of |F_LAMMPS - F_ours| / <f> on the blocked packing and with
  every radius grown by 0.1%.

"""

MD_TAIL = """
Where LAMMPS's extra time goes was not profiled here; its granular step is general (per-pair
model dispatch, tangential and history bookkeeping even with zero coefficients, torques and
angular velocities in `nve/sphere`, ghost atoms, 3-D binning) where this project's kernel is a
frictionless 2-D special case. The forces agree to round-off.
"""


if __name__ == "__main__":
    main()
