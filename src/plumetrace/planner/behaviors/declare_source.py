"""Declare-Source: estimate the source from the last-detection points, then Go-To-Goal (Section IV-D).

At every cycle with at least three points: take the most recent min(M, n), sort them by up-flow position
along the current flow direction (most up-flow first), and when the bounding box of the three most up-flow
has a diagonal R <= epsilon, declare its centre. Once declared, drive to the declared point until within the
arrival radius, then home.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from plumetrace.planner.behaviors.base import Proposal, heading_to
from plumetrace.planner.perception import Percept


def estimate_source(
    points: Sequence[tuple[float, float]], flow: tuple[float, float], m_points: int, epsilon: float
) -> tuple[float, float] | None:
    """The paper's source estimate from last-detection ``points`` (planning m, oldest first), or ``None``.

    ``flow`` is the current mean flow vector (any scale); ties in up-flow position keep the older point first.
    """
    if len(points) < 3:
        return None
    recent = list(points[-min(m_points, len(points)) :])
    fx, fy = flow
    recent.sort(key=lambda q: q[0] * fx + q[1] * fy)  # smallest down-flow coordinate = most up-flow
    top = recent[:3]
    x_min, x_max = min(q[0] for q in top), max(q[0] for q in top)
    y_min, y_max = min(q[1] for q in top), max(q[1] for q in top)
    if math.hypot(x_max - x_min, y_max - y_min) > epsilon:
        return None
    return 0.5 * (x_min + x_max), 0.5 * (y_min + y_max)


class DeclareSource:
    """The estimator and Go-To-Goal; ``home`` planning m, ``arrive_radius`` m."""

    def __init__(self, m_points: int, epsilon: float, home: tuple[float, float], arrive_radius: float) -> None:
        self.m_points = m_points
        self.epsilon = epsilon
        self.home = home
        self.arrive_radius = arrive_radius
        self.declared: tuple[float, float] | None = None
        self.declared_now = False
        self.heading_home = False
        self.home_reached = False

    def update(self, p: Percept, points: Sequence[tuple[float, float]]) -> None:
        self.declared_now = False
        if self.declared is None and p.flow is not None:
            self.declared = estimate_source(points, p.flow, self.m_points, self.epsilon)
            self.declared_now = self.declared is not None
        if self.declared is None:
            return
        if not self.heading_home and math.dist((p.x, p.y), self.declared) <= self.arrive_radius:
            self.heading_home = True
        if self.heading_home and math.dist((p.x, p.y), self.home) <= self.arrive_radius:
            self.home_reached = True

    @property
    def target(self) -> tuple[float, float] | None:
        if self.declared is None:
            return None
        return self.home if self.heading_home else self.declared

    def propose(self, p: Percept) -> Proposal | None:
        target = self.target
        if target is None:
            return None
        return Proposal("declare_source", heading_to(p.x, p.y, *target))
