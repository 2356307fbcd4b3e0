"""Speed against accuracy of the theory by coordination number (edwards.transport.mixture).

Solves one mixture (closure ``full``) of synthetic hard-core fabrics, Z = 3, 4, 5, 6 in
about the DEM's proportions, over a ladder of fabrics per population and load samples per
fabric, and writes ``perf/bench_mixture.md``: per setting the wall time, the iterations and
each population's sigma (mle) and beta (mle, moments, lsq_log), and their differences from the
most expensive setting. Usage: ``python perf/bench_mixture.py [--quick]``.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from edwards import transport
from edwards.transport import mixture

SEP = {3: 60.0, 4: 50.0, 5: 40.0, 6: 30.0}
FRACTIONS = {3: 0.26, 4: 0.43, 5: 0.26, 6: 0.05}


def run(n_fabrics, n_loads, fabrics):
    fab = {z: f[:n_fabrics] for z, f in fabrics.items()}
    t0 = time.perf_counter()
    r = mixture.solve_mixture(fab, FRACTIONS, n_loads=n_loads, seed=1, n_bootstrap=50)
    return time.perf_counter() - t0, r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller ladders")
    ap.add_argument("--out", default=str(Path(__file__).with_suffix(".md")))
    a = ap.parse_args()
    fmax, lmax = (4000, 128) if a.quick else (16000, 256)
    rng = np.random.default_rng(8)
    fabrics = {z: transport.synthetic_fabric(fmax, SEP[z], rng, z=z) for z in FRACTIONS}
    settings = [(f, 64) for f in (1000, 2000, 4000, 8000, 16000) if f <= fmax]
    settings += [(4000, L) for L in (16, 32, 128, 256) if L <= lmax]
    settings.append((fmax, lmax))
    rows = {}
    for f, L in dict.fromkeys(settings):
        rows[(f, L)] = run(f, L, fabrics)
        print(f, L, f"{rows[(f, L)][0]:.1f} s", flush=True)
    ref = rows[(fmax, lmax)][1]
    lines = [
        f"# Theory by Z: speed against accuracy ({platform.node()}, {time.strftime('%Y-%m-%d')})",
        "",
        "`python perf/bench_mixture.py`: closure `full`, synthetic hard-core fabrics "
        f"(minimum separations {SEP} degrees), fractions {FRACTIONS}; every population "
        f"with the given fabrics; reference: {fmax} fabrics x {lmax} loads. ± is the "
        "fabric-bootstrap spread of the setting. Wall times on a shared 2-core machine.",
        "",
        "| fabrics | loads | s | it | Z | sigma mle | beta mle | beta moments | "
        "beta lsq_log | d sigma | d beta mle | d beta moments |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (f, L), (sec, r) in rows.items():
        for z, p in r.populations.items():
            q = ref.populations[z]
            lines.append(
                f"| {f} | {L} | {sec:.1f} | {r.iterations} | {z} | {p.sigma['mle']:.4f} ± "
                f"{p.spread['sigma_mle']:.4f} | {p.beta['mle']:.3f} ± {p.spread['beta_mle']:.3f}"
                f" | {p.beta['moments']:.3f} | {p.beta['lsq_log']:.3f} | "
                f"{p.sigma['mle'] - q.sigma['mle']:+.4f} | {p.beta['mle'] - q.beta['mle']:+.3f}"
                f" | {p.beta['moments'] - q.beta['moments']:+.3f} |"
            )
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("wrote", a.out)


if __name__ == "__main__":
    main()
