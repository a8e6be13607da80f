"""The strategy comparison against issue 25's targets, from a Monte Carlo run's results (or its journal).

For each strategy, over all presets and per preset: declared, false declarations (beyond the experiment's
success radius in the navigated frame, the run's own ``false_declaration``), median T_D (s, over the missions
with one), median error of the correct declarations (m, navigated frame), and against ``amp`` on the same worlds
(paired by scenario and seed): the exact McNemar p of declared and of false, and the ratios of the false counts
and of the median T_D. Then, per strategy, which targets hold overall and on ``--preset``: declared at least as
often as the AMP, median T_D at most 0.4x, false at most 0.75x, median error of the correct ones no worse.

    python validation/strategy_targets.py runs/strategies --preset MSN009

A run stopped before its end is read from its journal (``journal/*.jsonl``) when it has no ``results.parquet``;
only the worlds every strategy finished are compared, and the output says how many.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

from plumetrace.montecarlo.stats import mcnemar_exact_p

REFERENCE = "amp"


def fail(message: str) -> None:
    print(message, file=sys.stderr)
    sys.exit(2)


def load(out: Path) -> list[dict[str, Any]]:
    """The run's mission rows (status ok), from ``results.parquet`` or else the journal's parts."""
    parquet = out / "results.parquet"
    if parquet.is_file():
        import pyarrow.parquet as pq

        rows = pq.read_table(parquet).to_pylist()
    else:
        parts = sorted((out / "journal").glob("*.jsonl"))
        if not parts:
            fail(f"{out}: neither results.parquet nor journal/*.jsonl (not a Monte Carlo output directory)")
        rows = [json.loads(line) for part in parts for line in part.read_text(encoding="utf-8").splitlines() if line]
    return [r for r in rows if r.get("status") == "ok"]


def complete_worlds(rows: list[dict[str, Any]], strategies: list[str]) -> list[dict[str, Any]]:
    """The rows of the worlds (scenario, seed) that every strategy has flown."""
    flown: dict[tuple[str, int], set[str]] = {}
    for r in rows:
        flown.setdefault((r["scenario"], r["seed"]), set()).add(r["strategy"])
    full = {w for w, s in flown.items() if s >= set(strategies)}
    return [r for r in rows if (r["scenario"], r["seed"]) in full]


def median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    declared = [r for r in rows if r["declared"]]
    return {
        "n": len(rows),
        "declared": len(declared),
        "false": sum(1 for r in declared if r["false_declaration"]),
        "T_D": median([r["T_D"] for r in declared if r.get("T_D") is not None]),
        "error": median([r["error_nav_m"] for r in declared if r["correct"]]),
    }


def paired_p(rows: list[dict[str, Any]], strategy: str, column: str) -> float:
    """Exact McNemar p of ``column`` between ``strategy`` and the reference on the same worlds."""
    by = {(r["scenario"], r["seed"], r["strategy"]): bool(r[column]) for r in rows}
    b = c = 0
    for scenario, seed, s in by:
        if s != strategy or (scenario, seed, REFERENCE) not in by:
            continue
        mine, ref = by[(scenario, seed, s)], by[(scenario, seed, REFERENCE)]
        b += mine and not ref
        c += ref and not mine
    return mcnemar_exact_p(b, c)


def fmt(v: float | None, digits: int = 0) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def ratios(st: dict[str, Any], ref: dict[str, Any]) -> tuple[float | None, float | None]:
    """A strategy's false declarations and median T_D as ratios of the reference's (None where undefined)."""
    ratio_f = st["false"] / ref["false"] if ref["false"] else None
    ratio_t = st["T_D"] / ref["T_D"] if st["T_D"] is not None and ref["T_D"] else None
    return ratio_f, ratio_t


def table(rows: list[dict[str, Any]], strategies: list[str], title: str) -> tuple[list[str], dict[str, Any]]:
    ref = stats([r for r in rows if r["strategy"] == REFERENCE])
    lines = [
        f"| {title} | declared | false | median T_D, s | median error of the correct ones, m | declared vs amp, "
        "McNemar p | false vs amp, McNemar p | false / amp's | T_D / amp's |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    out = {}
    for s in strategies:
        st = stats([r for r in rows if r["strategy"] == s])
        out[s] = st
        if s == REFERENCE:
            extra = ["-", "-", "-", "-"]
        else:
            p_decl = paired_p([r for r in rows if r["strategy"] in (s, REFERENCE)], s, "declared")
            p_false = paired_p([r for r in rows if r["strategy"] in (s, REFERENCE)], s, "false_declaration")
            ratio_f, ratio_t = ratios(st, ref)
            extra = [f"{p_decl:.2g}", f"{p_false:.2g}", fmt(ratio_f, 2), fmt(ratio_t, 2)]
        lines.append(
            f"| {s} | {st['declared']}/{st['n']} | {st['false']} | {fmt(st['T_D'])} | {fmt(st['error'], 1)} | "
            + " | ".join(extra)
            + " |"
        )
    return lines, out


def verdict(s: str, st: dict[str, Any], ref: dict[str, Any]) -> str:
    checks = {
        "declared >= amp": st["declared"] >= ref["declared"],
        "T_D <= 0.4x": st["T_D"] is not None and ref["T_D"] is not None and st["T_D"] <= 0.4 * ref["T_D"],
        "false <= 0.75x": st["false"] <= 0.75 * ref["false"],
        "error <= amp's": st["error"] is not None and ref["error"] is not None and st["error"] <= ref["error"],
    }
    return ", ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in checks.items())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="a Monte Carlo output directory (plumetrace montecarlo --out)")
    ap.add_argument("--preset", default="MSN009", help="the preset the targets must also hold on")
    a = ap.parse_args()
    out = Path(a.out)
    if not out.is_dir():
        fail(f"out: {a.out!r} is not a directory")
    rows = load(out)
    strategies = sorted({r["strategy"] for r in rows}, key=lambda s: (s != REFERENCE, s))
    if REFERENCE not in strategies:
        fail(f"out: {a.out!r} has no mission of the reference strategy {REFERENCE!r}")
    rows = complete_worlds(rows, strategies)
    worlds = len({(r["scenario"], r["seed"]) for r in rows})
    presets = sorted({r["scenario"] for r in rows})
    if a.preset not in presets:
        fail(f"--preset: {a.preset!r} is not among the run's presets ({', '.join(presets)})")
    print(f"{worlds} worlds flown by every strategy ({', '.join(strategies)})\n")
    lines, overall = table(rows, strategies, "all presets")
    print("\n".join(lines) + "\n")
    per: dict[str, dict[str, Any]] = {}
    for p in presets:
        lines, per[p] = table([r for r in rows if r["scenario"] == p], strategies, p)
        print("\n".join(lines) + "\n")
    for s in strategies:
        if s == REFERENCE:
            continue
        print(f"{s}: overall {verdict(s, overall[s], overall[REFERENCE])}")
        print(f"{s}: {a.preset} {verdict(s, per[a.preset][s], per[a.preset][REFERENCE])}")


if __name__ == "__main__":
    main()
