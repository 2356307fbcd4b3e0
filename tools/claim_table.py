"""Print a scene's claim table row by row, with the threshold each verdict used, from its
``report/fit_parameters.json``; with two folders, side by side (before / after).

    python tools/claim_table.py results/paper                       # one run
    python tools/claim_table.py OLD/results/paper results/paper     # before and after
    python tools/claim_table.py --changed OLD/results/paper results/paper   # changed rows only
    python tools/claim_table.py --markdown OLD/results/paper results/paper  # a closing note's table

Either argument may also be a ``fit_parameters.json`` itself.

Reads any schema version of ``fit_parameters.json`` (version 3 rows carry no thresholds: their
rule is in the verdict text). Rows are matched by (claim, source, population, reading) and
their order within that group (e.g. the DEM's tail: slope, then form); a row present on one
side only is printed with "–" on the other; the quantity printed is the later run's.
With two runs a last column ``change`` says how the verdict moved (``agrees -> close``; empty
when it did not; the "(not counted)" mark is not a change). ``--changed`` keeps the rows whose
verdict changed or that exist on one side only; ``--markdown`` prints those rows as a Markdown
table with the after run's verdict text, which states the rule and the numbers that decided
it (the explanation of the change). The summary sentences of each run follow the table.
Output: tab-separated, one row per line.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def load(folder: str) -> dict:
    p = Path(folder)
    if p.is_dir():
        p = p / "report" / "fit_parameters.json"
    return json.loads(p.read_text(encoding="utf-8"))


def _num(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, list):
        return "[" + ", ".join(_num(x) for x in v) + "]"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def threshold(row: dict) -> str:
    """The thresholds of a row (schema 4), or the rule stated in its verdict text (schema 3)."""
    th = {k: v for k, v in (row.get("thresholds") or {}).items() if v is not None}
    if th:
        return "; ".join(f"{k} {_num(v)}" for k, v in th.items()) + (
            f" ({row['threshold_source']})" if row.get("threshold_source") else ""
        )
    text = row.get("verdict_text", "")
    return text.split(" (", 1)[1].rstrip(")") if " (" in text else "–"


def keyed(rows: list[dict]) -> dict[tuple, dict]:
    """{(claim, source, population, reading, k): row}, k counting rows of the same group."""
    out, seen = {}, {}
    for r in rows:
        g = (r["claim_id"], r["source"], r.get("population"), r.get("reading"))
        seen[g] = seen.get(g, -1) + 1
        out[g + (seen[g],)] = r
    return out


def change(before: dict | None, after: dict | None) -> str:
    """How a row's verdict moved between two runs: "" (the same), "a -> b", "new" or
    "removed"."""
    if before is None or after is None:
        return "new" if before is None else "removed"
    return (
        ""
        if before["verdict"] == after["verdict"]
        else f"{before['verdict']} -> {after['verdict']}"
    )


def markdown(runs: list[dict], rows: list[dict], order: list) -> list[str]:
    """The rows whose verdict changed, as a Markdown table with the after run's verdict text."""
    out = [
        "| claim | source | population | reading | before | after | value before -> after "
        "| why (after) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k in order:
        b, a = rows[0].get(k), rows[1].get(k)
        if not change(b, a):
            continue
        r = a or b
        why = (a or {}).get("verdict_text", "–").replace("|", "\\|")
        out.append(
            f"| {r['claim']} | {r['source']} | {_num(r.get('population'))} | "
            f"{_num(r.get('reading'))} | {(b or {}).get('verdict', '–')} | "
            f"{(a or {}).get('verdict', '–')} | {_num((b or {}).get('value'))} -> "
            f"{_num((a or {}).get('value'))} | {why} |"
        )
    return out


def main(argv: list[str]) -> None:
    flags = {a for a in argv if a.startswith("--")}
    argv = [a for a in argv if not a.startswith("--")]
    if not 1 <= len(argv) <= 2 or flags - {"--changed", "--markdown"} or (flags and len(argv) != 2):
        raise SystemExit(__doc__)
    runs = [load(a) for a in argv]
    rows = [keyed(fp["claims"]) for fp in runs]
    order = list(dict.fromkeys(k for rs in rows[::-1] for k in rs))
    if "--markdown" in flags:
        print("\n".join(markdown(runs, rows, order)))
        return
    cols = ["claim", "source", "population", "reading", "quantity", "paper"]
    for i, fp in enumerate(runs):
        tag = f" [{'before' if i == 0 else 'after'}]" if len(runs) == 2 else ""
        cols += [f"value{tag}", f"ci95{tag}", f"verdict{tag}", f"threshold{tag}"]
    print("\t".join(cols + (["change"] if len(runs) == 2 else [])))
    for k in order:
        first = next(rs[k] for rs in rows[::-1] if k in rs)
        ch = change(rows[0].get(k), rows[1].get(k)) if len(runs) == 2 else None
        if "--changed" in flags and not ch:
            continue
        out = [
            first["claim"],
            first["source"],
            _num(first.get("population")),
            _num(first.get("reading")),
            first["quantity"],
            _num(first.get("paper")),
        ]
        for rs in rows:
            r = rs.get(k)
            out += (
                ["–"] * 4
                if r is None
                else [
                    _num(r.get("value")),
                    _num(r.get("ci95")),
                    r["verdict"] + ("" if r.get("counts", True) else " (not counted)"),
                    threshold(r),
                ]
            )
        print("\t".join(out + ([ch] if ch is not None else [])))
    for i, fp in enumerate(runs):
        tag = ("before" if i == 0 else "after") if len(runs) == 2 else "summary"
        print(f"\n{tag} (schema {fp['schema_version']}): {fp['summary']}")


if __name__ == "__main__":
    main(sys.argv[1:])
