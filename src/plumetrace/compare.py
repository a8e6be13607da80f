"""``plumetrace compare-paper``: the seven in-water runs simulated over many seeds, beside the paper's values.

For each preset the final search cycle of every simulated mission gives T_F, T_T, T_D, the T_D share of
T_total and D1/D0; the table shows their medians and ranges over the seeds and the declaration rate, beside
the paper's Table 3/4 values for the cycle that declared.
"""

from __future__ import annotations

import math
import os
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from plumetrace.paper import PAPER_RUNS
from plumetrace.scenario import load_scenario
from plumetrace.sim import simulate


@dataclass(frozen=True)
class Outcome:
    """What one simulated mission contributes: final-cycle figures (``None`` where undefined)."""

    preset: str
    seed: int
    declared: bool
    error_m: float | None
    cycles: int
    T_F: float | None
    T_T: float | None
    T_D: float | None
    T_D_share: float | None
    D1_over_D0: float | None


def run_one(job: tuple[str, int]) -> Outcome:
    """Simulate preset ``job[0]`` with seed ``job[1]``."""
    preset, seed = job
    r = simulate(load_scenario(preset), seed)
    c = r.metrics.cycles[-1]
    share = None if c.T_D is None or not c.T_total else c.T_D / c.T_total
    return Outcome(
        preset,
        seed,
        r.declared,
        None if r.metrics.error is None else r.metrics.error[2],
        len(r.metrics.cycles),
        c.T_F,
        c.T_T,
        c.T_D,
        share,
        c.D1_over_D0,
    )


def run_all(
    presets: Sequence[str], seeds: int, workers: int | None = None, progress: Callable[[int], None] | None = None
) -> list[Outcome]:
    """Every (preset, seed) pair, on ``workers`` processes (default: all cores), in a fixed order."""
    jobs = [(p, s) for p in presets for s in range(seeds)]
    out: list[Outcome] = []
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
        for outcome in pool.map(run_one, jobs):
            out.append(outcome)
            if progress is not None:
                progress(len(out))
    return out


def _stat(values: Sequence[float | None], fmt: str) -> str:
    vals = [v for v in values if v is not None]
    if not vals:
        return "-"
    return f"{format(statistics.median(vals), fmt)} [{format(min(vals), fmt)}, {format(max(vals), fmt)}]"


def comparison_rows(outcomes: Sequence[Outcome]) -> list[list[str]]:
    """Two rows per preset: the simulation (median [min, max]) and the paper."""
    rows: list[list[str]] = []
    for preset in dict.fromkeys(o.preset for o in outcomes):
        runs = [o for o in outcomes if o.preset == preset]
        declared = [o for o in runs if o.declared]
        rows.append([
            preset, f"sim ({len(runs)} seeds)", _stat([o.T_F for o in declared], ".0f"),
            _stat([o.T_T for o in declared], ".0f"), _stat([o.T_D for o in declared], ".0f"),
            _stat([None if o.T_D_share is None else 100 * o.T_D_share for o in declared], ".0f"),
            _stat([o.D1_over_D0 for o in declared], ".2f"), f"{len(declared)}/{len(runs)}",
            _stat([o.error_m for o in declared], ".0f"),
        ])  # fmt: skip
        paper = PAPER_RUNS.get(preset)
        if paper is not None:
            f = paper.final
            ratio = f.D1_over_D0
            cycles = f"yes ({len(paper.cycles)} cycle{'s' if len(paper.cycles) > 1 else ''})"
            rows.append([
                "", "paper", f"{f.T_F:.0f}", f"{f.T_T:.0f}", f"{f.T_D:.0f}", f"{100 * f.T_D_share:.0f}",
                "-" if ratio is None else f"{ratio:.2f}", cycles, f"{math.hypot(*paper.error):.0f}",
            ])  # fmt: skip
    return rows


COMPARISON_HEADER = ("Run", "", "T_F s", "T_T s", "T_D s", "T_D share %", "D1/D0", "declared", "error m")
