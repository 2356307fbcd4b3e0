"""The accumulation kernel of the transport solver against its own body inlined by hand.

A numba helper that writes into arrays and is inlined at the IR level (``inline="always"``)
cost ``kernels._accumulate`` about ten times its own body (issue: the theory at its floor).
This benchmark catches such a call penalty: it builds, from the source of the production
kernel ``edwards.transport.kernels._accumulate``, two variants that differ from it only in how
the cloud-in-cell deposit is written --

* ``inlined``: the deposit's body pasted into the loop (the reference: no call at all);
* ``inline_helper``: the deposit as an ``inline="always"`` helper with array arguments (the
  structure before this change, kept here to show the penalty);

checks that all three give bitwise the same histograms, and times them (CPU time, best and
median of ``--repeats``) on 20,000 fabrics x 128 loads (2.56 M states, the paper scene's
size) of a synthetic hard-core fabric. It also times one whole iteration of the full fixed
point (load factor, weights, accumulation, log density) against the ~0.1 s floor for 2.56 M
states. Writes ``STEM.csv`` and ``STEM.md``.

    python perf/bench_accumulate.py                 # about a minute
    python perf/bench_accumulate.py --fabrics 5000  # smaller

Timings are CPU seconds on a shared machine: a benchmark, never a test (the kernel's numbers
are tested in ``tests/test_transport_kernels.py``).
"""

from __future__ import annotations

import argparse
import inspect
import os
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
from numba import njit

from edwards import transport as tr
from edwards.transport import kernels as K
from edwards.transport import solver as S
from edwards.transport.density import smooth_log_density

#: The deposit as the production kernel writes it (replaced in the variants).
PRODUCTION_DEPOSIT = """\
jl, jh, rl, rh = _cic_split(f / df - 0.5, nf, fade_edge)
hcic[jl, p] += rl * wq
hcic[jh, p] += rh * wq
hsq[jl, p] += (rl * wq) ** 2
hsq[jh, p] += (rh * wq) ** 2
"""
INLINED_DEPOSIT = """\
x = f / df - 0.5
if x <= 0.0:
    hcic[0, p] += wq
    hsq[0, p] += wq * wq
elif x < nf - 1:
    jc = np.uint64(x)
    r = x - jc
    hcic[jc, p] += (1.0 - r) * wq
    hcic[jc + np.uint64(1), p] += r * wq
    hsq[jc, p] += ((1.0 - r) * wq) ** 2
    hsq[jc + np.uint64(1), p] += (r * wq) ** 2
elif fade_edge and x < nf:
    r = nf - x
    hcic[nf - 1, p] += r * wq
    hsq[nf - 1, p] += (r * wq) ** 2
"""
HELPER_DEPOSIT = "_deposit_helper(hcic, hsq, f / df - 0.5, p, wq, nf, fade_edge)\n"


def _helper_source() -> str:
    body = textwrap.indent(INLINED_DEPOSIT.replace("x = f / df - 0.5\n", ""), "    ")
    return (
        '@njit(nogil=True, inline="always")\n'
        "def _deposit_helper(hcic, hsq, x, p, wq, nf, fade_edge):\n" + body
    )


def variant(name: str, deposit: str):
    """The production kernel with its deposit replaced by ``deposit`` (compiled, uncached)."""
    src = inspect.getsource(K._accumulate.py_func)
    indent = " " * 16
    old = textwrap.indent(PRODUCTION_DEPOSIT, indent)
    if old not in src:
        raise RuntimeError(
            "kernels._accumulate no longer writes its deposit as "
            "PRODUCTION_DEPOSIT: update this benchmark"
        )
    src = src.replace(old, textwrap.indent(deposit, indent)).replace(
        "def _accumulate", f"def {name}"
    )
    src = "@njit(nogil=True)\n" + src[src.index("def ") :]
    ns = {"np": np, "njit": njit}
    exec(compile(_helper_source(), "<helper>", "exec"), ns)
    exec(compile(src, f"<{name}>", "exec"), ns)
    return ns[name]


def cpu_times(fn, args, repeats: int) -> list[float]:
    fn(*args)  # compile / warm up
    out = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn(*args)
        out.append(time.process_time() - t0)
    return out


def problem(n_fabrics: int, n_loads: int, seed: int):
    theta = tr.synthetic_fabric(n_fabrics, 60.0, tr.stream_rng(seed, "fabric"))
    grid = S._make_grid(S._grid_settings(None))
    st = S._make_states(theta, n_loads, seed, 1.25, grid, lambda m: None)
    return grid, st, S._flat_weights(st)


def iteration_phases(grid, st, W, repeats: int) -> dict[str, float]:
    """Best CPU seconds of each phase of one iteration of the full fixed point."""
    obs = S._observe(W, st, grid)
    logp, slope = smooth_log_density(obs.hcic, obs.hsq, grid.df)
    A = K._log_pfactor(st.t, st.u, st.rf, st.phib, logp, slope, grid.df)
    Wn = np.empty_like(W)
    phases = {
        "load factor (_log_pfactor)": (
            K._log_pfactor,
            (st.t, st.u, st.rf, st.phib, logp, slope, grid.df),
        ),
        "weights (_weights)": (K._weights, (A + st.corr, st.t, st.u, st.rs, 0.0, 0.0, Wn)),
        "accumulate (_accumulate)": (S._observe, (W, st, grid)),
        "log density (smooth_log_density)": (smooth_log_density, (obs.hcic, obs.hsq, grid.df)),
    }
    return {k: min(cpu_times(fn, a, repeats)) for k, (fn, a) in phases.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("bench_accumulate")))
    ap.add_argument("--fabrics", type=int, default=20000)
    ap.add_argument("--loads", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    grid, st, W = problem(a.fabrics, a.loads, a.seed)
    n_states = st.t.size
    rows = []
    ref = None
    for name, fn in (
        ("production", K._accumulate),
        ("inlined", variant("inlined", INLINED_DEPOSIT)),
        ("inline_helper", variant("inline_helper", HELPER_DEPOSIT)),
    ):
        args = (
            W,
            st.t,
            st.u,
            st.rf,
            st.rs,
            st.phib,
            st.cabs,
            grid.df,
            grid.nf,
            grid.nphi,
            grid.dx,
            grid.nx,
            grid.ns,
            grid.dt,
            grid.nt,
            False,
        )
        out = fn(*args)
        ref = out if ref is None else ref
        same = all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(out, ref))
        ts = cpu_times(fn, args, a.repeats)
        rows.append(
            dict(
                kernel=name,
                bitwise_equal_to_production=same,
                cpu_best_s=min(ts),
                cpu_median_s=float(np.median(ts)),
                ns_per_contact=1e9 * min(ts) / (4 * n_states),
            )
        )
        print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    df["vs_inlined"] = df.cpu_best_s / float(df.loc[df.kernel == "inlined", "cpu_best_s"].iloc[0])
    phases = iteration_phases(grid, st, W, max(3, a.repeats // 2))
    ph = pd.DataFrame({"phase": list(phases), "cpu_best_s": list(phases.values())})
    total = float(ph.cpu_best_s.sum())
    ph.loc[len(ph)] = ["one iteration (sum)", total]
    ph["per_M_states_s"] = ph.cpu_best_s / (n_states / 1e6)
    df.to_csv(a.out + ".csv", index=False)
    with open(a.out + ".md", "w") as fh:
        fh.write(
            f"# The accumulation kernel against its inlined body\n\n"
            f"`python perf/bench_accumulate.py --fabrics {a.fabrics} --loads {a.loads}`: "
            f"{a.fabrics} synthetic 60 deg fabrics x {a.loads} loads = {n_states / 1e6:.2f} "
            f"M states, flat-measure weights; CPU seconds, best of {a.repeats}; machine "
            f"load at the end {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores. "
            f"`vs_inlined` > 1.5 means the production kernel pays a call penalty.\n\n"
        )
        fh.write(df.to_markdown(index=False, floatfmt=".4g"))
        fh.write(
            f"\n\n## One iteration of the full fixed point, by phase\n\nThe floor measured "
            f"while planning is about 0.1 s per iteration for 2.56 M states on a quiet "
            f"core; this run: {total:.3f} s.\n\n"
        )
        fh.write(ph.to_markdown(index=False, floatfmt=".4g"))
        fh.write("\n")
    print(open(a.out + ".md").read())


if __name__ == "__main__":
    main()
