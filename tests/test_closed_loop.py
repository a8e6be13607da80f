"""Closed loop: the AMP flies a kinematic vehicle through a synthetic intermittent plume to a declaration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import make_mission
from plumetrace.planner import AdaptiveMissionPlanner, Chem, Command, Declaration, FlowReading, Nav

SOURCE = (-60.0, 5.0)  # N-E m; the flow runs toward north (+x), so the source sits up-flow in the OpArea
CURRENT = (0.08, 0.0)  # m/s


def synthetic_plume(north: float, east: float, rng: np.random.Generator) -> float:
    """Binary-intermittent cone: inside a wedge 3-150 m down-flow of the source, dye 35% of the time."""
    d = north - SOURCE[0]
    c = east - SOURCE[1]
    inside = 3.0 < d < 150.0 and abs(c) < 3.0 + 0.15 * d
    return 1.0 if inside and rng.random() < 0.35 else 0.0


def fly(seed: int, t_end: float = 3000.0) -> tuple[list, list[tuple[float, float]]]:
    rng = np.random.default_rng(seed)
    mission = make_mission(start=(70.0, -30.0), home=(0.0, 0.0))
    amp = AdaptiveMissionPlanner(mission)
    north, east, heading = 90.0, -40.0, 180.0
    speed, turn_rate = 1.5, math.degrees(1.5 / 8.0)  # 8 m turning radius
    heading_cmd, out, track = heading, [], []
    dt = 1.0 / 9.0
    for k in range(int(t_end / dt)):
        t = k * dt
        msgs: list = [
            Nav(t=t, north=north, east=east, heading=heading % 360.0),
            Chem(t=t, value=synthetic_plume(north, east, rng)),
        ]
        if k % 18 == 0:
            noise = rng.normal(0.0, 0.02, 2)
            msgs.append(FlowReading(t=t, north=CURRENT[0] + noise[0], east=CURRENT[1] + noise[1]))
        for m in msgs:
            for o in amp.handle(m):
                out.append(o)
                if isinstance(o, Command):
                    heading_cmd = o.heading
        if out and isinstance(out[-1], Command) and out[-1].control == "mission_a":
            break
        err = (heading_cmd - heading + 180.0) % 360.0 - 180.0
        heading += max(-turn_rate * dt, min(turn_rate * dt, 2.0 * err * dt))  # P autopilot, 2 /s
        h = math.radians(heading)
        north += (speed * math.cos(h) + CURRENT[0]) * dt
        east += (speed * math.sin(h) + CURRENT[1]) * dt
        track.append((north, east))
    return out, track


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_declares_near_the_source_and_goes_home(seed: int) -> None:
    out, _ = fly(seed)
    declarations = [o for o in out if isinstance(o, Declaration)]
    assert len(declarations) == 1
    d = declarations[0]
    assert math.hypot(d.north - SOURCE[0], d.east - SOURCE[1]) < 8.0
    # Dye is only ever seen 3 m or more down-flow, so the declared point lies down-flow of the source.
    assert d.north > SOURCE[0] + 2.0
    commands = [o for o in out if isinstance(o, Command)]
    behaviors = {c.behavior for c in commands}
    assert {"move_to_field", "find_plume", "track_in", "track_out", "reacquire", "declare_source"} <= behaviors
    assert commands[-1].control == "mission_a" and "home reached" in (commands[-1].note or "")
