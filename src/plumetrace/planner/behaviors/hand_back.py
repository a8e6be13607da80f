"""Hand-back to Mission A, the highest priority (Sections II and V).

The AMP relinquishes control, for good, when the vehicle is more than ``relinquish_distance`` m outside the
OpArea (once it has been inside), when a Find-Plume activation times out, or when the vehicle reaches home
after declaring.
"""

from __future__ import annotations

from plumetrace.planner.behaviors.base import Proposal
from plumetrace.planner.perception import Percept


class HandBack:
    """Latches the first reason to hand back; from then on every command has ``control = mission_a``."""

    def __init__(self, relinquish_distance: float) -> None:
        self.relinquish_distance = relinquish_distance
        self.reason: str | None = None

    def update(self, p: Percept, armed: bool, search_timed_out: bool, home_reached: bool) -> None:
        if self.reason is not None:
            return
        if armed and p.distance_outside > self.relinquish_distance:
            self.reason = f"{p.distance_outside:.1f} m outside the OpArea (more than {self.relinquish_distance:g} m)"
        elif search_timed_out:
            self.reason = "Find-Plume search timed out"
        elif home_reached:
            self.reason = "home reached"

    def propose(self, p: Percept) -> Proposal | None:
        if self.reason is None:
            return None
        return Proposal("none", None, control="mission_a", note=f"handed back to Mission A: {self.reason}")
