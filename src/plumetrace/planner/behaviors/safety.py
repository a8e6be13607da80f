"""Safety: outside the OpArea, steer back in (Section V).

It applies from the first moment the vehicle is inside the OpArea (Move-To-Field may start outside).
"""

from __future__ import annotations

from plumetrace.frames import OpArea
from plumetrace.planner.behaviors.base import Proposal, heading_to
from plumetrace.planner.perception import Percept


class Safety:
    """Steers toward the nearest point of the OpArea shrunk by ``margin`` m on every side (so the vehicle
    comes back in across the boundary rather than running along it)."""

    def __init__(self, oparea: OpArea, margin: float) -> None:
        self.oparea = oparea
        self.margin = min(margin, 0.25 * oparea.width, 0.25 * oparea.length)
        self.armed = False

    def update(self, p: Percept) -> None:
        if p.inside:
            self.armed = True

    def propose(self, p: Percept) -> Proposal | None:
        if not self.armed or p.inside:
            return None
        a, m = self.oparea, self.margin
        target = (min(max(p.x, a.x_min + m), a.x_max - m), min(max(p.y, a.y_min + m), a.y_max - m))
        return Proposal("safety", heading_to(p.x, p.y, *target))
