"""Move-To-Field: take the vehicle to the mission's start point (lowest priority, Section III)."""

from __future__ import annotations

import math

from plumetrace.planner.behaviors.base import Proposal, heading_to
from plumetrace.planner.perception import Percept


class MoveToField:
    """Heads for ``start`` (planning m) until within ``arrive_radius`` (m) or until any plume behavior has
    activated; then it is done for the rest of the mission."""

    def __init__(self, start: tuple[float, float], arrive_radius: float) -> None:
        self.start = start
        self.arrive_radius = arrive_radius
        self.done = False

    def update(self, p: Percept, plume_contact: bool) -> None:
        if not self.done and (plume_contact or math.dist((p.x, p.y), self.start) <= self.arrive_radius):
            self.done = True

    def propose(self, p: Percept) -> Proposal | None:
        if self.done:
            return None
        return Proposal("move_to_field", heading_to(p.x, p.y, *self.start))
