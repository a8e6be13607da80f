"""Figures: the trajectory of the paper's Figs. 10-12.

Matplotlib's object-oriented API (no pyplot state, no display needed); every function returns the
:class:`~matplotlib.figure.Figure` and saves it when given a path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from plumetrace.frames import OpArea

#: Colour of each behavior on the track.
BEHAVIOR_COLOURS = {
    "move_to_field": "#7f7f7f",
    "find_plume": "#1f77b4",
    "track_in": "#d62728",
    "track_out": "#ff7f0e",
    "reacquire": "#2ca02c",
    "declare_source": "#9467bd",
    "safety": "#8c564b",
    "none": "#bcbd22",
}


def trajectory_figure(
    log: Mapping[str, Any],
    oparea: OpArea,
    *,
    source: Sequence[float] | None = None,
    title: str = "",
    frame: str = "ne",
    out: str | Path | None = None,
) -> Figure:
    """Track of a run in the style of the paper's Figs. 10-12.

    ``log`` maps column names (see :mod:`plumetrace.log`) to arrays. Drawn: the OpArea rectangle, the
    navigated track coloured by behavior, the true track (thin, when present), detections as ``x``, the
    start of Mission B and the declared source as circles, and the true ``source`` [north, east] as a star.
    ``frame`` is ``"ne"`` (East to the right, North up) or ``"planning"`` (x right, y down, as in the paper).
    """
    if frame not in ("ne", "planning"):
        raise ValueError(f"frame {frame!r} must be 'ne' or 'planning'")

    def xy(north: Any, east: Any) -> tuple[np.ndarray, np.ndarray]:
        n, e = np.asarray(north, dtype=float), np.asarray(east, dtype=float)
        if frame == "ne":
            return e, n
        px, py = np.vectorize(oparea.to_planning)(n, e) if n.size else (n, e)
        return np.asarray(px), np.asarray(py)

    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    ax = fig.subplots()
    corners = oparea.corners_ne()
    cx, cy = xy([c[0] for c in corners + corners[:1]], [c[1] for c in corners + corners[:1]])
    ax.plot(cx, cy, color="black", lw=1.2, label="OpArea")

    behavior = np.asarray(log.get("behavior", []), dtype=object)
    phase = np.asarray(log.get("phase", ["amp"] * len(log["t"])), dtype=object)
    amp = phase == "amp"
    if "true_north" in log:
        tx, ty = xy(log["true_north"], log["true_east"])
        ax.plot(tx, ty, color="0.6", lw=0.6, ls="--", label="true track")
    nx, ny = xy(log["north"], log["east"])
    ax.plot(nx[~amp], ny[~amp], color="0.75", lw=0.8, label="Mission A")
    for name, colour in BEHAVIOR_COLOURS.items():
        sel = amp & (behavior == name)
        if sel.any():
            masked_x = np.where(sel, nx, np.nan)
            ax.plot(masked_x, ny, color=colour, lw=1.4, label=name.replace("_", "-"))
    detect = np.asarray(log.get("detect", np.zeros(len(nx), bool)), dtype=bool)
    ax.plot(nx[detect], ny[detect], "x", color="#0033cc", ms=5, mew=1.5, label="detection")
    if amp.any():
        first = int(np.argmax(amp))
        ax.plot(nx[first], ny[first], "o", mfc="none", mec="black", ms=10, mew=1.6, label="start of Mission B")
    dn = np.asarray(log.get("declared_north", []), dtype=float)
    if dn.size and np.isfinite(dn).any():
        k = int(np.argmax(np.isfinite(dn)))
        dx, dy = xy([dn[k]], [np.asarray(log["declared_east"], dtype=float)[k]])
        ax.plot(dx, dy, "o", mfc="none", mec="red", ms=12, mew=2.0, label="declared source")
    if source is not None:
        sx, sy = xy([source[0]], [source[1]])
        ax.plot(sx, sy, "*", color="gold", mec="black", ms=16, label="true source")
    ax.set_aspect("equal", adjustable="datalim")
    if frame == "ne":
        ax.set_xlabel("East [m]")
        ax.set_ylabel("North [m]")
    else:
        ax.set_xlabel("x [m] (planning frame)")
        ax.set_ylabel("y [m] (planning frame)")
        ax.invert_yaxis()
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    if title:
        ax.set_title(title)
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig
