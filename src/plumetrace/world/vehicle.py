"""Planar kinematic model of a fin-steered REMUS-100 with its heading, speed and altitude autopilots.

Equations (North-East, psi the heading in radians clockwise from north, U the speed through water)::

    north' = U cos(psi) + current_north        east' = U sin(psi) + current_east
    psi'   = r                                  r'    = (r_cmd - r) / T_r
    r_cmd  = sat(k * wrap(psi_cmd - psi), U / R_min)
    U'     = (U_cmd - U) / T_U                  altitude' = (altitude_cmd - altitude) / T_alt

The turn-rate limit U / R_min makes the steady turning circle through the water R_min whatever the speed
(Prestero's REMUS coefficients: radius barely speed dependent). The current (set and drift) is added to the
through-water velocity. Integration is exact for the first-order lags with the commands and the current held
over a step, and the position follows the circular arc at the mean speed, so the result is stable and nearly
independent of the step; steps longer than ``max_substep_s`` are split.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plumetrace.frames import compass_deg, wrap_deg
from plumetrace.validation import check_range

_DEG = 180.0 / math.pi
_RAD = math.pi / 180.0
_TAU = 2.0 * math.pi


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the vehicle model (defaults: REMUS 100 at the paper's San Clemente trials).

    Attributes:
        min_turn_radius_m: R_min, m; the yaw-rate command is limited to speed / R_min, so a sustained hard
            turn through the water is a circle of this radius (paper: 5-10 m).
        yaw_rate_time_constant_s: T_r, s; first-order lag of the yaw rate behind its command (0 = none).
        heading_gain_per_s: k, 1/s; yaw-rate command per radian of heading error. With T_r this is a
            second-order loop with damping 1 / (2 sqrt(k T_r)); k <= 1 / (4 T_r) does not overshoot.
        speed_time_constant_s: T_U, s; first-order lag of the speed through water behind its command
            (0 = none).
        min_speed_mps, max_speed_mps: m/s; a positive speed command is clamped to this range
            (paper: 0.25-2.8).
        altitude_time_constant_s: T_alt, s; first-order lag of the altitude behind its command (0 = none).
        sensor_offset_forward_m: m; distance of the fluorometer ahead of the reference point along the heading
            (negative = behind).
        max_substep_s: s; longest internal integration step, a longer ``step`` is split into equal sub-steps.
    """

    min_turn_radius_m: float = 8.0
    yaw_rate_time_constant_s: float = 0.5
    heading_gain_per_s: float = 0.4
    speed_time_constant_s: float = 3.0
    min_speed_mps: float = 0.25
    max_speed_mps: float = 2.8
    altitude_time_constant_s: float = 5.0
    sensor_offset_forward_m: float = 0.0
    max_substep_s: float = 0.2

    def __post_init__(self) -> None:
        check_range("min_turn_radius_m", self.min_turn_radius_m, 0.0, None, lo_open=True, unit="m")
        check_range("yaw_rate_time_constant_s", self.yaw_rate_time_constant_s, 0.0, None, unit="s")
        check_range("heading_gain_per_s", self.heading_gain_per_s, 0.0, None, lo_open=True, unit="1/s")
        check_range("speed_time_constant_s", self.speed_time_constant_s, 0.0, None, unit="s")
        check_range("min_speed_mps", self.min_speed_mps, 0.0, None, lo_open=True, unit="m/s")
        check_range("max_speed_mps", self.max_speed_mps, self.min_speed_mps, None, unit="m/s")
        check_range("altitude_time_constant_s", self.altitude_time_constant_s, 0.0, None, unit="s")
        check_range("sensor_offset_forward_m", self.sensor_offset_forward_m, unit="m")
        check_range("max_substep_s", self.max_substep_s, 0.0, None, lo_open=True, unit="s")


def _decay(h: float, tau: float) -> float:
    """exp(-h / tau); 0 for an instantaneous response (tau = 0)."""
    return math.exp(-h / tau) if tau > 0.0 else 0.0


class Vehicle:
    """True state of the vehicle, advanced by :meth:`step`.

    Attributes (read them; :meth:`step` writes them):
        north, east: position of the reference point, m.
        speed: speed through the water, m/s.
        altitude: height above the bottom, m.
        t_s: time integrated so far, s.
    Properties: ``heading_deg`` (compass, [0, 360)), ``yaw_rate_deg_s`` (clockwise positive), ``v_north``,
    ``v_east`` (velocity over ground, m/s, with the current of the last step), :meth:`sensor_position`.
    """

    __slots__ = (
        "_a_alt",
        "_a_r",
        "_a_u",
        "_cur_e",
        "_cur_n",
        "_h",
        "_int_r",
        "_mean_u",
        "_psi",
        "_r",
        "altitude",
        "east",
        "north",
        "params",
        "speed",
        "t_s",
    )

    def __init__(
        self,
        params: VehicleParams,
        north: float,
        east: float,
        heading_deg: float,
        speed: float = 0.0,
        altitude: float = 0.0,
    ) -> None:
        """Start at (``north``, ``east``) m, compass ``heading_deg``, ``speed`` m/s through the water (in
        [0, max_speed_mps]), ``altitude`` m above the bottom, with zero yaw rate."""
        check_range("north", north, unit="m")
        check_range("east", east, unit="m")
        check_range("heading_deg", heading_deg, unit="deg")
        check_range("speed", speed, 0.0, params.max_speed_mps, unit="m/s")
        check_range("altitude", altitude, 0.0, None, unit="m")
        self.params = params
        self.north = float(north)
        self.east = float(east)
        self._psi = compass_deg(heading_deg) * _RAD
        self._r = 0.0
        self.speed = float(speed)
        self.altitude = float(altitude)
        self._cur_n = 0.0
        self._cur_e = 0.0
        self.t_s = 0.0
        self._h = -1.0
        self._a_r = self._int_r = self._a_u = self._mean_u = self._a_alt = 0.0

    # --- state read-outs ---------------------------------------------------------------------------
    @property
    def heading_deg(self) -> float:
        """True compass heading, degrees in [0, 360)."""
        return compass_deg(self._psi * _DEG)

    @property
    def yaw_rate_deg_s(self) -> float:
        """Yaw rate, deg/s, clockwise (starboard turn) positive."""
        return self._r * _DEG

    @property
    def v_north(self) -> float:
        """North velocity over ground, m/s (through-water velocity plus the last step's current)."""
        return self.speed * math.cos(self._psi) + self._cur_n

    @property
    def v_east(self) -> float:
        """East velocity over ground, m/s."""
        return self.speed * math.sin(self._psi) + self._cur_e

    def sensor_position(self) -> tuple[float, float]:
        """(north, east) of the fluorometer, m: ``sensor_offset_forward_m`` ahead along the heading."""
        off = self.params.sensor_offset_forward_m
        if off == 0.0:
            return self.north, self.east
        return self.north + off * math.cos(self._psi), self.east + off * math.sin(self._psi)

    # --- dynamics ----------------------------------------------------------------------------------
    def _set_step(self, h: float) -> None:
        p = self.params
        self._h = h
        self._a_r = _decay(h, p.yaw_rate_time_constant_s)
        self._int_r = p.yaw_rate_time_constant_s * (1.0 - self._a_r)  # integral of the yaw-rate transient
        self._a_u = _decay(h, p.speed_time_constant_s)
        self._mean_u = p.speed_time_constant_s * (1.0 - self._a_u) / h  # mean of the speed transient
        self._a_alt = _decay(h, p.altitude_time_constant_s)

    def step(
        self,
        dt: float,
        heading_cmd_deg: float,
        speed_cmd: float,
        altitude_cmd: float,
        current_ne: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Advance the state by ``dt`` s.

        Args:
            dt: time step, s (> 0).
            heading_cmd_deg: commanded compass heading, deg (any value; the shorter way round is taken, a
                command exactly astern turns to starboard).
            speed_cmd: commanded speed through water, m/s; clamped to [min_speed_mps, max_speed_mps], except
                that a command <= 0 stops the propeller: the vehicle coasts to rest through the water and
                drifts with the current.
            altitude_cmd: commanded altitude above the bottom, m (negative is taken as 0).
            current_ne: (v_north, v_east) of the water at the vehicle, m/s, held over the step.
        """
        p = self.params
        n_sub = 1 if dt <= p.max_substep_s else math.ceil(dt / p.max_substep_s)
        h = dt / n_sub
        if h != self._h:
            if not h > 0.0:
                raise ValueError(f"vehicle step dt = {dt!r} s must be > 0")
            self._set_step(h)
        if speed_cmd <= 0.0:
            u_cmd = 0.0
        elif speed_cmd < p.min_speed_mps:
            u_cmd = p.min_speed_mps
        elif speed_cmd > p.max_speed_mps:
            u_cmd = p.max_speed_mps
        else:
            u_cmd = speed_cmd
        alt_cmd = altitude_cmd if altitude_cmd > 0.0 else 0.0
        cn, ce = current_ne
        k = p.heading_gain_per_s
        inv_rmin = 1.0 / p.min_turn_radius_m
        a_r, int_r, a_u, mean_u, a_alt = self._a_r, self._int_r, self._a_u, self._mean_u, self._a_alt
        psi, r, u, n, e, alt = self._psi, self._r, self.speed, self.north, self.east, self.altitude
        for _ in range(n_sub):
            u_mean = u_cmd + (u - u_cmd) * mean_u  # mean speed over the sub-step
            u = u_cmd + (u - u_cmd) * a_u
            r_max = u_mean * inv_rmin
            r_cmd = k * wrap_deg(heading_cmd_deg - psi * _DEG) * _RAD
            if r_cmd > r_max:
                r_cmd = r_max
            elif r_cmd < -r_max:
                r_cmd = -r_max
            dpsi = r_cmd * h + (r - r_cmd) * int_r
            r = r_cmd + (r - r_cmd) * a_r
            dist = u_mean * h
            half = 0.5 * dpsi
            if half > 1e-3 or half < -1e-3:
                dist *= math.sin(half) / half  # chord of the arc
            else:
                dist *= 1.0 - half * half / 6.0
            mid = psi + half
            n += dist * math.cos(mid) + cn * h
            e += dist * math.sin(mid) + ce * h
            psi = (psi + dpsi) % _TAU
            alt = alt_cmd + (alt - alt_cmd) * a_alt
        self._psi, self._r, self.speed, self.north, self.east, self.altitude = psi, r, u, n, e, alt
        self._cur_n, self._cur_e = cn, ce
        self.t_s += dt
