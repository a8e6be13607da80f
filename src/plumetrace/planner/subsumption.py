"""Priority arbitration by inhibition (paper Section III, Fig. 2).

A subsumption module passes its top input when that input has any value, otherwise its left input; a
chain of them, highest priority on top, is the first proposal that is not ``None``.
"""

from __future__ import annotations

from collections.abc import Iterable

from plumetrace.planner.behaviors.base import Blocked, Proposal


def arbitrate(proposals: Iterable[Proposal | Blocked | None]) -> Proposal | Blocked | None:
    """The highest-priority proposal that has a value; ``proposals`` are ordered high to low."""
    for proposal in proposals:
        if proposal is not None:
            return proposal
    return None
