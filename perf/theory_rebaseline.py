"""Every theory number of a scene before and after a change of the numerics, side by side.

Reads the theory files of two ``results/<scene>/theory`` folders (``--before``, ``--after``) and
writes one Markdown table: per file (and per population for a theory by Z) sigma (mle, sd =
sd(s)), beta for every estimator, P_f(0) (:func:`edwards.stats.fits.density_features`), the
number of iterations, J and the identity gap (where recorded) and the refinement verdict.

    python perf/theory_rebaseline.py --before OLD/results/paper/theory \\
        --after results/paper/theory --out perf/theory_rebaseline_paper.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from edwards import transport as tr
from edwards.stats import fits

KEYS = ("sigma_mle", "sigma_sd") + tuple(f"beta_{e}" for e in tr.BETA_ESTIMATORS) + ("P_f(0)",)


def _row(sigma, beta, P_f, f_edges) -> dict:
    out = {"sigma_mle": sigma["mle"], "sigma_sd": sigma["sd"]}
    out.update({f"beta_{e}": beta[e] for e in tr.BETA_ESTIMATORS})
    out["P_f(0)"] = fits.density_features(P_f, f_edges)["p0"]["value"]
    return out


def numbers(path: Path) -> dict:
    """{(file, population): {quantity: value}} of one theory file, with its convergence."""
    stem = path.stem
    r = tr.read_theory(path)
    if not tr.modes.by_z(r.mode):
        vals = _row(r.sigma, r.beta, r.P_f, r.f_edges)
        return {(stem, "Z = 4"): {**vals, **_meta(r)}}
    out = {}
    for z, p in r.populations.items():
        out[(stem, f"Z = {z}")] = {**_row(p.sigma, p.beta, p.P_f, r.f_edges), **_meta(r)}
    return out


def _meta(r) -> dict:
    conv = getattr(r, "convergence", None) or {}
    ref = getattr(r, "refinement", None)
    return {
        "iterations": r.iterations,
        "J": conv.get("J"),
        "identity_gap": conv.get("identity_gap"),
        "refinement": None
        if not ref
        else f"{'passes' if ref['passes'] else 'FAILS'} "
        f"{100 * (ref['max_relative_change'] or 0):.2f}%",
    }


def _fmt(v, digits: int = 4) -> str:
    if v is None:
        return "–"
    return v if isinstance(v, str) else f"{v:.{digits}g}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--label", default="", help="what the two folders are (the file's header)")
    a = ap.parse_args(argv)
    before, after = {}, {}
    for folder, into in ((a.before, before), (a.after, after)):
        for p in sorted(Path(folder).glob("*.h5")):
            into.update(numbers(p))
    lines = [
        "| file | population | quantity | before | after | change |",
        "|---|---|---|---|---|---|",
    ]
    for key in sorted(set(before) | set(after)):
        b, f = before.get(key, {}), after.get(key, {})
        for q in KEYS + ("iterations", "J", "identity_gap", "refinement"):
            vb, va = b.get(q), f.get(q)
            ch = (
                f"{va / vb - 1:+.2%}"
                if isinstance(va, float)
                and isinstance(vb, float)
                and vb not in (0.0,)
                and q in KEYS
                else ""
            )
            d = 6 if q in ("J", "identity_gap") else 4
            lines.append(f"| {key[0]} | {key[1]} | {q} | {_fmt(vb, d)} | {_fmt(va, d)} | {ch} |")
    Path(a.out).write_text(
        f"# Theory numbers before and after\n\n{a.label} (`python "
        f"perf/theory_rebaseline.py`).\n\n" + "\n".join(lines) + "\n"
    )
    print(Path(a.out).read_text())


if __name__ == "__main__":
    main()
