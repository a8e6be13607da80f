"""The paper's Table 3 (times) and Table 4 (distances) as rows, rendered as text or Markdown."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from plumetrace.metrics import Cycle, MissionMetrics

TABLE3_HEADER = (
    "Run",
    "Cycle",
    "Start (N, E) m",
    "Declared (N, E) m",
    "Error dN, dE m",
    "T_F s [t0, t1] %",
    "T_T s [t1, t2] %",
    "T_D s [t2, t3] %",
    "T_total s [t0, t3]",
)
TABLE4_HEADER = ("Run", "Cycle", "D0 m", "D1 m", "D2 m", "D3 m", "D1/D0", "D1/D3", "Declared")


def _num(v: float | None, fmt: str = ".1f") -> str:
    return "-" if v is None else format(v, fmt)


def _span(duration: float | None, a: float | None, b: float | None, total: float | None) -> str:
    if duration is None:
        return "-"
    share = "" if not total else f" {100.0 * duration / total:.1f}%"
    return f"{duration:.1f} [{_num(a)}, {_num(b)}]{share}"


def _position_at(
    t: npt.NDArray[np.float64], north: npt.NDArray[np.float64], east: npt.NDArray[np.float64], when: float
) -> str:
    i = int(np.searchsorted(t, when))
    i = min(i, t.size - 1)
    return f"({north[i]:.1f}, {east[i]:.1f})"


def table3_rows(
    m: MissionMetrics, run: str, t: npt.ArrayLike, north: npt.ArrayLike, east: npt.ArrayLike
) -> list[list[str]]:
    """One Table 3 row per search cycle."""
    tt, nn, ee = (np.asarray(a, dtype=float) for a in (t, north, east))
    rows = []
    for k, c in enumerate(m.cycles, start=1):
        declared = m.declared_source if c.declared else None
        err = m.error if c.declared else None
        rows.append([
            run, str(k), _position_at(tt, nn, ee, c.t0),
            "-" if declared is None else f"({declared[0]:.1f}, {declared[1]:.1f})",
            "-" if err is None else f"{err[0]:+.1f}, {err[1]:+.1f}",
            _span(c.T_F, c.t0, c.t1, c.T_total), _span(c.T_T, c.t1, c.t2, c.T_total),
            _span(c.T_D, c.t2, c.t3, c.T_total), _span(c.T_total, c.t0, c.t3, None),
        ])  # fmt: skip
    return rows


def table4_rows(m: MissionMetrics, run: str) -> list[list[str]]:
    """One Table 4 row per search cycle."""

    def ratio(c: Cycle) -> str:
        return "-" if c.D1_over_D3 is None else f"{100.0 * c.D1_over_D3:.1f}%"

    return [
        [
            run,
            str(k),
            _num(c.D0),
            _num(c.D1),
            _num(c.D2),
            _num(c.D3),
            _num(c.D1_over_D0, ".2f"),
            ratio(c),
            "Yes" if c.declared else "No",
        ]
        for k, c in enumerate(m.cycles, start=1)
    ]


def render_text(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns aligned with two spaces between them."""
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(line, widths, strict=True)).rstrip() for line in (header, *rows)]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def render_markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in rows]
    return "\n".join(lines)
