"""Statistics of an experiment's rows: rates with Wilson intervals, quartiles, paired comparisons.

Rates are over the missions that ran (``status == "ok"``); failed missions are counted separately and never
enter a denominator. Times and distances are those of the final search cycle, summarised over the missions
where they are defined (T_T, T_D, T_total and D0-D3 need a declaration in the final cycle).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: The two-sided 95 % standard normal quantile.
Z95 = 1.959963984540054
METRICS = ("T_F", "T_T", "T_D", "T_total", "D0", "D1", "D2", "D3")


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion: ``k`` successes in ``n`` trials.

    With p = k / n::

        centre = (p + z^2 / (2 n)) / (1 + z^2 / n)
        half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))
        interval = [centre - half, centre + half]

    Unlike the normal (Wald) interval it stays inside [0, 1] and keeps close to its nominal coverage for small
    n and for p near 0 or 1 (Wilson 1927; Brown, Cai and DasGupta 2001). ``n = 0`` gives (nan, nan).
    """
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    lo = 0.0 if k == 0 else max(0.0, min(p, centre - half))  # exact ends where round-off could cross p
    hi = 1.0 if k == n else min(1.0, max(p, centre + half))
    return lo, hi


def mcnemar_exact_p(b: int, c: int) -> float:
    """Two-sided exact McNemar test of paired binary outcomes: ``b`` and ``c`` are the discordant pair counts
    (success only under A, success only under B); p = min(1, 2 P(X <= min(b, c))) with X ~ Binomial(b + c, 1/2)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / (1 << n)  # whole numbers: no overflow past n = 1023
    return min(1.0, 2.0 * tail)


@dataclass(frozen=True)
class Rate:
    """``k`` of ``n``, with its Wilson 95 % interval."""

    k: int
    n: int

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else math.nan

    @property
    def ci(self) -> tuple[float, float]:
        return wilson_interval(self.k, self.n)


@dataclass(frozen=True)
class Spread:
    """Quartiles of the defined values (``count`` of them); nan when there are none."""

    q1: float
    median: float
    q3: float
    count: int


def spread(values: Sequence[float | None]) -> Spread:
    """Median and quartiles (numpy's linear interpolation) of the values that are not None."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return Spread(math.nan, math.nan, math.nan, 0)
    q1, med, q3 = np.percentile(v, [25.0, 50.0, 75.0])
    return Spread(float(q1), float(med), float(q3), int(v.size))


@dataclass
class PointSummary:
    """The statistics of one experiment point (a scenario and a setting of the grid keys)."""

    scenario: str
    label: str
    values: dict[str, Any]
    varied: str | None
    n: int
    errors: int
    declared: Rate
    correct: Rate
    false: Rate
    error_m: Spread
    along_m: Spread
    """Component of (declared - true source) along the mission's mean flow direction: + is down-flow, m."""
    metrics: dict[str, Spread] = field(default_factory=dict)
    td_share: Spread = field(default_factory=lambda: Spread(math.nan, math.nan, math.nan, 0))
    paired: dict[str, Any] | None = None
    """Against the baseline (one-at-a-time design with common worlds): discordant pairs and McNemar's p."""


def summarize_rows(
    scenario: str,
    label: str,
    values: dict[str, Any],
    varied: str | None,
    rows: list[dict[str, Any]],
    frame: str = "navigated",
) -> PointSummary:
    """The statistics of the rows of one experiment point; errors in ``frame`` (``"navigated"`` or ``"true"``)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    n = len(ok)
    shares = [r["T_D"] / r["T_total"] for r in ok if r.get("T_D") is not None and r.get("T_total") not in (None, 0.0)]
    return PointSummary(
        scenario=scenario,
        label=label,
        values=values,
        varied=varied,
        n=n,
        errors=len(rows) - n,
        declared=Rate(sum(1 for r in ok if r.get("declared")), n),
        correct=Rate(sum(1 for r in ok if r.get("correct")), n),
        false=Rate(sum(1 for r in ok if r.get("false_declaration")), n),
        error_m=spread([r.get("error_nav_m" if frame == "navigated" else "error_m") for r in ok]),
        along_m=spread([along_flow_offset(r, frame) for r in ok]),
        metrics={m: spread([r.get(m) for r in ok]) for m in METRICS},
        td_share=spread(shares),
    )


def along_flow_offset(row: dict[str, Any], frame: str = "true") -> float | None:
    """How far down-flow of the true source the declaration lies, m (negative: up-flow); None if undeclared.

    The projection of (declared - source) on the unit vector of the mission's mean flow direction (toward);
    with ``frame="navigated"`` the source is first shifted by the run's frame offset (the planner's own error).
    A source on the bottom is detected at the vehicle's altitude only some distance down-flow, so a positive
    offset is expected (paper Section V)."""
    keys = ("declared_north", "declared_east", "source_north", "source_east", "flow_direction_deg")
    if any(row.get(k) is None for k in keys):
        return None
    a = math.radians(row["flow_direction_deg"])
    dn, de = row["declared_north"] - row["source_north"], row["declared_east"] - row["source_east"]
    if frame == "navigated":
        dn, de = dn - (row.get("frame_offset_north") or 0.0), de - (row.get("frame_offset_east") or 0.0)
    return float(dn * math.cos(a) + de * math.sin(a))


def paired_against(
    baseline: list[dict[str, Any]], other: list[dict[str, Any]], column: str = "correct"
) -> dict[str, Any]:
    """Paired comparison of a binary column between two points flown on the same worlds (matched by seed).

    Returns ``pairs`` (seeds where both ran), ``b`` (true only at the other point), ``c`` (true only at the
    baseline), ``diff`` = (b - c) / pairs and McNemar's exact ``p``.
    """
    base = {r["seed"]: bool(r.get(column)) for r in baseline if r.get("status") == "ok"}
    pairs = b = c = 0
    for r in other:
        if r.get("status") != "ok" or r["seed"] not in base:
            continue
        pairs += 1
        x, y = base[r["seed"]], bool(r.get(column))
        b += int(y and not x)
        c += int(x and not y)
    return {"pairs": pairs, "b": b, "c": c, "diff": (b - c) / pairs if pairs else math.nan, "p": mcnemar_exact_p(b, c)}


def paired_times(baseline: list[dict[str, Any]], other: list[dict[str, Any]], column: str) -> dict[str, Any]:
    """Paired comparison of a time (or distance) column between two strategies flown on the same worlds, matched
    by (scenario, seed) over the pairs where both values are defined.

    Returns ``pairs``, the median of the differences other - baseline (``median_diff``), ``faster`` (pairs where
    the other value is smaller), ``slower`` (larger) and the two-sided exact sign test's ``p`` (ties dropped), which
    is McNemar's binomial with the faster and slower counts as the discordant pairs.
    """
    base = {
        (r["scenario"], r["seed"]): r[column] for r in baseline if r.get("status") == "ok" and r.get(column) is not None
    }
    diffs = [
        r[column] - base[(r["scenario"], r["seed"])]
        for r in other
        if r.get("status") == "ok" and r.get(column) is not None and (r["scenario"], r["seed"]) in base
    ]
    faster = sum(1 for d in diffs if d < 0.0)
    slower = sum(1 for d in diffs if d > 0.0)
    return {
        "pairs": len(diffs),
        "median_diff": float(np.median(diffs)) if diffs else math.nan,
        "faster": faster,
        "slower": slower,
        "p": mcnemar_exact_p(faster, slower),
    }


def paired_rates(baseline: list[dict[str, Any]], other: list[dict[str, Any]], column: str) -> dict[str, Any]:
    """:func:`paired_against` matched by (scenario, seed), for strategies pooled over several scenarios."""
    return paired_against(
        [{**r, "seed": (r["scenario"], r["seed"])} for r in baseline],
        [{**r, "seed": (r["scenario"], r["seed"])} for r in other],
        column,
    )
