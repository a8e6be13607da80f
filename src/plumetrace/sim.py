"""The clock: the world steps, the sensors sample at their rates, the planner plans at 1 Hz.

The clock ticks at 9 Hz (the REMUS fluorometer rate). Each tick the vehicle's navigated state goes to the
planner as a protocol v1 :class:`~plumetrace.planner.messages.Nav`, each fluorometer sample (at the sensor's own
rate, at most one per tick) as a ``Chem``, and every ADCP reading (0.5 Hz) as a vehicle-frame ``FlowReading``
with the DVL velocity over ground in the navigation messages: the planner sees exactly what it would see on a
vehicle, never the simulator's truth. The vehicle flies the commanded heading, speed and altitude. The flow and
plume step at the end of every ``plume_dt_s`` interval, so a tick sees the field as it was at the interval's
start.

Mission A (a preplanned transit) drives the vehicle from the launch point to the mission's start; there the
AMP (Mission B) takes over and runs until it hands back; Mission A then drives to the rendezvous, where the run
ends. A run that blows up (non-finite state) or loses the vehicle stops with a clear status and keeps the log
of what ran.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa

from plumetrace import log as mission_log
from plumetrace.frames import direction_deg
from plumetrace.metrics import MissionMetrics, mission_metrics
from plumetrace.planner.amp import AdaptiveMissionPlanner
from plumetrace.planner.messages import Chem, Command, Declaration, FlowReading, Nav, Rejected
from plumetrace.scenario import TICK_HZ, Scenario
from plumetrace.world.scenario import World, build_world

#: Distance beyond the simulated box at which the vehicle counts as lost, m.
LOST_DISTANCE_M = 500.0
#: Mission A's arrival radius at the AMP start and at the rendezvous, m.
MISSION_A_ARRIVE_M = 10.0


@dataclass
class SimResult:
    """A finished run: the log columns, the declaration, how it ended and the paper's metrics."""

    scenario: Scenario
    seed: int
    columns: dict[str, Any]
    status: str  # "rendezvous", "duration", "blew_up", "lost"
    message: str
    declaration: Declaration | None
    handback_reason: str | None
    metrics: MissionMetrics
    wall_s: float
    sim_s: float
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def declared(self) -> bool:
        return self.declaration is not None

    def metadata(self) -> dict[str, Any]:
        area = self.scenario.mission.oparea
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "status": self.status,
            "message": self.message,
            "source": list(self.scenario.world.source),
            "oparea_corners_ne": [list(c) for c in area.corners_ne()],
            "threshold": self.scenario.mission.params.threshold,
            "handback_reason": self.handback_reason,
            "scenario_toml": self.scenario.text,
            "counters": self.counters,
        }

    def table(self) -> pa.Table:
        return mission_log.to_table(self.columns, self.metadata())


def _bearing(from_n: float, from_e: float, to_n: float, to_e: float) -> float:
    return direction_deg(to_n - from_n, to_e - from_e) % 360.0


def simulate(
    scenario: Scenario,
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
    observer: Callable[[float, World], None] | None = None,
    stream: list[Any] | None = None,
) -> SimResult:
    """Run one mission; ``progress(t)`` is called about every 10 simulated seconds, ``observer(t, world)`` after
    every flow and plume step (for replays: it may read the world, never change it). When ``stream`` is a list,
    every message the planner receives and every message it sends is appended to it, in order."""
    wall0 = time.perf_counter()
    mission = scenario.mission
    area = mission.oparea
    threshold = mission.params.threshold
    world: World = build_world(
        scenario.world,
        scenario.domain,
        scenario.launch,
        scenario.launch_heading_deg,
        seed,
        spinup_s=scenario.spinup_s,
        plume_dt_s=scenario.plume_dt_s,
        launch_altitude=mission.altitude,
    )
    flow, plume, vehicle, nav, fluor, adcp = (
        world.flow,
        world.plume,
        world.vehicle,
        world.navigation,
        world.fluorometer,
        world.adcp,
    )
    n_max = round(scenario.duration_s * TICK_HZ) + 1
    f64 = {k: np.full(n_max, np.nan) for k, typ in mission_log.SIM_COLUMNS.items() if pa.types.is_floating(typ)}
    phase_col: list[str] = []
    behavior_col: list[str] = []
    control_col: list[str] = []
    detect_col = np.zeros(n_max, dtype=bool)
    filaments_col = np.zeros(n_max, dtype=np.int64)

    amp: AdaptiveMissionPlanner | None = None
    phase = "transit"
    behavior, control = "none", "mission_a"
    cmd_heading, cmd_speed, cmd_altitude = vehicle.heading_deg, mission.speed, mission.altitude
    declaration: Declaration | None = None
    handback_reason: str | None = None
    ground = (0.0, 0.0)
    rejected = 0
    next_plume_t = scenario.plume_dt_s  # samples in [k dt, (k + 1) dt) see the field of time k dt
    status, message = "duration", f"duration of {scenario.duration_s:g} s reached"
    north_min, north_max, east_min, east_max = scenario.domain
    rv_n, rv_e = scenario.rendezvous_point
    st_n, st_e = mission.start
    k = 0
    for k in range(n_max):
        t = k / TICK_HZ
        try:
            while t >= next_plume_t - 1e-9:
                plume.step(scenario.plume_dt_s)
                flow.step(scenario.plume_dt_s)
                if observer is not None:
                    observer(next_plume_t, world)
                next_plume_t += scenario.plume_dt_s
        except (FloatingPointError, ValueError) as exc:
            status, message = "blew_up", f"the flow or plume blew up at t = {t:.1f} s ({exc})"
            k -= 1
            break
        cur_n, cur_e = flow.velocity_at(vehicle.north, vehicle.east)
        nav_n, nav_e = nav.step(t, vehicle.north, vehicle.east, vehicle.heading_deg, vehicle.speed)
        sensor_n, sensor_e = vehicle.sensor_position()
        chem_msg: Chem | None = None
        conc = math.nan
        if fluor.due(t):
            conc = fluor.sample(t, sensor_n, sensor_e, vehicle.altitude)
            chem_msg = Chem(t=t, value=conc)
        flow_msg: FlowReading | None = None
        if adcp.due(t):
            reading = adcp.sample(t, (cur_n, cur_e), (vehicle.v_north, vehicle.v_east))
            ground = (reading.ground_north, reading.ground_east)
            flow_msg = FlowReading(t=t, north=reading.water_north, east=reading.water_east, frame="vehicle")

        if phase == "transit" and math.hypot(nav_n - st_n, nav_e - st_e) <= MISSION_A_ARRIVE_M:
            phase, amp = "amp", AdaptiveMissionPlanner(mission)
            behavior, control = "none", "amp"
        if phase == "amp" and amp is not None:
            heading_nav = nav.compass_heading_deg(vehicle.heading_deg)
            msgs: list[Any] = [
                Nav(
                    t=t,
                    north=nav_n,
                    east=nav_e,
                    heading=heading_nav,
                    speed=vehicle.speed,
                    altitude=vehicle.altitude,
                    v_north=ground[0],
                    v_east=ground[1],
                ),
            ]
            msgs += [m for m in (chem_msg, flow_msg) if m is not None]
            for m in msgs:
                outs = amp.handle(m)
                if stream is not None:
                    stream.append(m)
                    stream.extend(outs)
                for out in outs:
                    if isinstance(out, Command):
                        cmd_heading, cmd_speed, cmd_altitude = out.heading, out.speed, out.altitude
                        behavior, control = out.behavior, out.control
                    elif isinstance(out, Declaration):
                        declaration = out
                    elif isinstance(out, Rejected):
                        rejected += 1
            if control == "mission_a":
                phase = "return"
                handback_reason = amp.hand_back.reason
        if phase == "transit":
            cmd_heading = _bearing(nav_n, nav_e, st_n, st_e)
        elif phase == "return":  # Mission A again: its own heading, speed and altitude
            cmd_heading = _bearing(nav_n, nav_e, rv_n, rv_e)
            cmd_speed, cmd_altitude = mission.speed, mission.altitude

        # log the tick
        f64["t"][k] = t
        f64["true_north"][k], f64["true_east"][k] = vehicle.north, vehicle.east
        f64["north"][k], f64["east"][k] = nav_n, nav_e
        f64["heading"][k], f64["speed"][k], f64["altitude"][k] = vehicle.heading_deg, vehicle.speed, vehicle.altitude
        f64["conc"][k] = conc
        f64["current_north"][k], f64["current_east"][k] = cur_n, cur_e
        f64["cmd_heading"][k] = cmd_heading
        if phase == "amp" and amp is not None and amp.percept is not None and amp.percept.flow is not None:
            f64["flow_north"][k], f64["flow_east"][k] = area.vector_to_ne(*amp.percept.flow)
        if declaration is not None:
            f64["declared_north"][k], f64["declared_east"][k] = declaration.north, declaration.east
        detect_col[k] = conc > threshold and area.contains(*area.to_planning(nav_n, nav_e))
        filaments_col[k] = plume.n_filaments
        phase_col.append(phase)
        behavior_col.append(behavior if phase == "amp" else "none")
        control_col.append("amp" if phase == "amp" else "mission_a")

        if phase == "return" and math.hypot(nav_n - rv_n, nav_e - rv_e) <= MISSION_A_ARRIVE_M:
            status, message = "rendezvous", f"Mission A reached the rendezvous at t = {t:.1f} s"
            break
        state = (vehicle.north, vehicle.east, cur_n, cur_e, nav_n, nav_e, 0.0 if chem_msg is None else conc)
        if not all(math.isfinite(v) for v in state):
            status, message = "blew_up", f"non-finite state at t = {t:.1f} s (vehicle, flow or navigation)"
            break
        outside = max(
            north_min - vehicle.north, vehicle.north - north_max, east_min - vehicle.east, vehicle.east - east_max
        )
        if outside > LOST_DISTANCE_M:
            status, message = "lost", f"vehicle {outside:.0f} m outside the simulated box at t = {t:.1f} s"
            break
        if progress is not None and k % 90 == 0:
            progress(t)
        vehicle.step(1.0 / TICK_HZ, cmd_heading, cmd_speed, cmd_altitude, (cur_n, cur_e))

    rows = k + 1
    columns: dict[str, Any] = {name: arr[:rows] for name, arr in f64.items()}
    columns.update(
        phase=phase_col,
        behavior=behavior_col,
        control=control_col,
        detect=detect_col[:rows],
        n_filaments=filaments_col[:rows],
    )
    metrics = mission_metrics(
        columns["t"],
        columns["north"],
        columns["east"],
        columns["detect"],
        behavior_col,
        control_col,
        columns["declared_north"],
        columns["declared_east"],
        source=scenario.world.source,
    )
    counters = {"planner_rejected": rejected, "filaments_released": plume.released_total, **nav.counters()}
    return SimResult(
        scenario=scenario,
        seed=seed,
        columns=columns,
        status=status,
        message=message,
        declaration=declaration,
        handback_reason=handback_reason,
        metrics=metrics,
        wall_s=time.perf_counter() - wall0,
        sim_s=float(columns["t"][-1]),
        counters=counters,
    )
