"""Physics of the planar REMUS model: turning circle, heading response, set and drift, speed and altitude."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plumetrace.errors import ConfigError
from plumetrace.frames import wrap_deg
from plumetrace.world.vehicle import Vehicle, VehicleParams

CRUISE = 1.5  # m/s
ALT = 2.0  # m


def fit_circle(north: np.ndarray, east: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kasa) circle through the points: centre north, centre east, radius (m)."""
    a = np.column_stack([2 * north, 2 * east, np.ones_like(north)])
    b = north**2 + east**2
    (cn, ce, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(cn), float(ce), float(math.sqrt(c + cn**2 + ce**2))


def hard_turn_track(speed: float, dt: float, params: VehicleParams | None = None) -> tuple[np.ndarray, ...]:
    """Command 90 deg to starboard of the heading for 150 s; return the track after a 30 s transient."""
    v = Vehicle(params or VehicleParams(), 0.0, 0.0, 0.0, speed, ALT)
    north, east, rate = [], [], []
    for i in range(round(150.0 / dt)):
        v.step(dt, v.heading_deg + 90.0, speed, ALT)
        if i * dt > 30.0:
            north.append(v.north)
            east.append(v.east)
            rate.append(v.yaw_rate_deg_s)
    return np.array(north), np.array(east), np.array(rate)


@pytest.mark.parametrize("dt", [0.02, 1 / 9, 0.2])
def test_sustained_hard_turn_at_cruise_is_a_5_to_10_m_circle(dt: float) -> None:
    north, east, rate = hard_turn_track(CRUISE, dt)
    _, _, radius = fit_circle(north, east)
    assert 5.0 <= radius <= 10.0
    assert radius == pytest.approx(VehicleParams().min_turn_radius_m, rel=0.01)
    # a steady circle: the track stays on it and the yaw rate is the limit U / R_min
    cn, ce, _ = fit_circle(north, east)
    assert np.ptp(np.hypot(north - cn, east - ce)) < 0.05
    assert np.allclose(rate, math.degrees(CRUISE / VehicleParams().min_turn_radius_m), rtol=1e-3)


@pytest.mark.parametrize("speed", [0.5, 2.8])
def test_turning_radius_is_barely_speed_dependent(speed: float) -> None:
    north, east, _ = hard_turn_track(speed, 0.1)
    assert fit_circle(north, east)[2] == pytest.approx(VehicleParams().min_turn_radius_m, rel=0.01)


def test_yaw_rate_never_exceeds_the_turn_rate_limit() -> None:
    p = VehicleParams()
    v = Vehicle(p, 0.0, 0.0, 0.0, CRUISE, ALT)
    limit = math.degrees(CRUISE / p.min_turn_radius_m)
    for i in range(600):
        v.step(0.1, 180.0 * (i // 100), CRUISE, ALT)  # a new command every 10 s
        assert abs(v.yaw_rate_deg_s) <= limit * (1 + 1e-9)


#: Stated bound on the heading overshoot of the autopilot, deg (the loop is over-damped: k T_r = 0.2 < 1/4).
OVERSHOOT_BOUND_DEG = 0.5


@pytest.mark.parametrize("dt", [0.01, 1 / 9, 0.2])
@pytest.mark.parametrize("change_deg", [5.0, 45.0, 90.0, 170.0, -120.0])
def test_heading_converges_to_the_command_without_overshoot(dt: float, change_deg: float) -> None:
    start = 30.0
    target = start + change_deg
    v = Vehicle(VehicleParams(), 0.0, 0.0, start, CRUISE, ALT)
    worst_past = 0.0
    steps = round(40.0 / dt)
    for _ in range(steps):
        v.step(dt, target, CRUISE, ALT)
        err = wrap_deg(v.heading_deg - target)  # > 0 is past the target for a starboard turn
        worst_past = max(worst_past, math.copysign(1.0, change_deg) * err)
    assert worst_past < OVERSHOOT_BOUND_DEG
    assert abs(wrap_deg(v.heading_deg - target)) < 0.05
    assert abs(v.yaw_rate_deg_s) < 0.01


def test_heading_takes_the_shorter_way_round() -> None:
    v = Vehicle(VehicleParams(), 0.0, 0.0, 10.0, CRUISE, ALT)
    v.step(0.5, 350.0, CRUISE, ALT)
    assert v.yaw_rate_deg_s < 0.0  # turning to port, through north
    for _ in range(100):
        v.step(0.2, 350.0, CRUISE, ALT)
        assert not 20.0 < v.heading_deg < 340.0
    assert v.heading_deg == pytest.approx(350.0, abs=0.05)


def test_current_only_drift_equals_current_times_time() -> None:
    current = (0.07, -0.11)
    v = Vehicle(VehicleParams(), 12.0, -3.0, 200.0, speed=0.0, altitude=ALT)
    dt = 1 / 9
    steps = 900
    for _ in range(steps):
        v.step(dt, 90.0, 0.0, ALT, current)  # propeller off: no through-water motion, no turning
    t = steps * dt
    assert v.north == pytest.approx(12.0 + current[0] * t, abs=1e-9)
    assert v.east == pytest.approx(-3.0 + current[1] * t, abs=1e-9)
    assert v.heading_deg == pytest.approx(200.0)
    assert (v.v_north, v.v_east) == pytest.approx(current)


def test_set_and_drift_adds_to_the_through_water_velocity() -> None:
    current = (-0.05, 0.1)
    v = Vehicle(VehicleParams(), 0.0, 0.0, 0.0, CRUISE, ALT)
    for _ in range(1000):
        v.step(0.1, 0.0, CRUISE, ALT, current)
    assert v.north == pytest.approx((CRUISE + current[0]) * 100.0, abs=1e-6)
    assert v.east == pytest.approx(current[1] * 100.0, abs=1e-6)
    assert (v.v_north, v.v_east) == pytest.approx((CRUISE + current[0], current[1]))


def test_propeller_stop_coasts_to_rest_with_the_speed_lag() -> None:
    p = VehicleParams()
    v = Vehicle(p, 0.0, 0.0, 0.0, CRUISE, ALT)
    for _ in range(round(p.speed_time_constant_s / 0.05)):
        v.step(0.05, 0.0, 0.0, ALT)
    assert v.speed == pytest.approx(CRUISE * math.exp(-1.0), rel=1e-9)
    # distance coasted in one time constant: U T (1 - 1/e), exactly
    assert v.north == pytest.approx(CRUISE * p.speed_time_constant_s * (1 - math.exp(-1.0)), rel=1e-9)


@pytest.mark.parametrize(("command", "expected"), [(5.0, 2.8), (2.8, 2.8), (1.5, 1.5), (0.1, 0.25)])
def test_speed_follows_the_command_within_the_limits(command: float, expected: float) -> None:
    v = Vehicle(VehicleParams(), 0.0, 0.0, 0.0, 1.0, ALT)
    for _ in range(300):
        v.step(0.2, 0.0, command, ALT)
    assert v.speed == pytest.approx(expected, rel=1e-6)
    assert 0.25 <= v.speed <= 2.8


def test_speed_step_response_is_first_order() -> None:
    p = VehicleParams()
    v = Vehicle(p, 0.0, 0.0, 0.0, 1.0, ALT)
    for _ in range(round(p.speed_time_constant_s / 0.1)):
        v.step(0.1, 0.0, 2.0, ALT)
    assert v.speed == pytest.approx(2.0 - math.exp(-1.0), rel=1e-9)


def test_altitude_follows_the_command_and_stays_above_the_bottom() -> None:
    p = VehicleParams()
    v = Vehicle(p, 0.0, 0.0, 0.0, CRUISE, 5.0)
    for _ in range(round(p.altitude_time_constant_s / 0.1)):
        v.step(0.1, 0.0, CRUISE, 2.0)
    assert v.altitude == pytest.approx(2.0 + 3.0 * math.exp(-1.0), rel=1e-9)
    for _ in range(1000):
        v.step(0.1, 0.0, CRUISE, -3.0)
    assert 0.0 <= v.altitude < 1e-6


def test_large_steps_are_stable_and_agree_with_small_ones() -> None:
    def track(dt: float) -> tuple[float, float, float]:
        v = Vehicle(VehicleParams(), 0.0, 0.0, 0.0, 0.0, ALT)
        for i in range(round(120.0 / dt)):
            v.step(dt, 135.0 if i * dt < 60.0 else 300.0, CRUISE, ALT, (0.05, -0.03))
        return v.north, v.east, v.heading_deg

    fine = track(0.01)
    for dt in (1 / 9, 0.2, 1.0):  # 1.0 s is split into 0.2 s sub-steps
        n, e, h = track(dt)
        assert math.hypot(n - fine[0], e - fine[1]) < 0.05
        assert abs(wrap_deg(h - fine[2])) < 0.01


def test_sensor_position_is_ahead_along_the_heading() -> None:
    v = Vehicle(VehicleParams(sensor_offset_forward_m=0.8), 10.0, 20.0, 90.0, CRUISE, ALT)
    assert v.sensor_position() == pytest.approx((10.0, 20.8))
    v0 = Vehicle(VehicleParams(), 10.0, 20.0, 90.0, CRUISE, ALT)
    assert v0.sensor_position() == (10.0, 20.0)


def test_heading_is_reported_as_a_compass_heading() -> None:
    v = Vehicle(VehicleParams(), 0.0, 0.0, -10.0, CRUISE, ALT)
    assert v.heading_deg == pytest.approx(350.0)
    for _ in range(200):
        v.step(0.1, 10.0, CRUISE, ALT)
        assert 0.0 <= v.heading_deg < 360.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("min_turn_radius_m", 0.0),
        ("yaw_rate_time_constant_s", -0.1),
        ("heading_gain_per_s", 0.0),
        ("max_speed_mps", 0.1),
        ("min_speed_mps", float("nan")),
        ("max_substep_s", 0.0),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(field: str, value: float) -> None:
    with pytest.raises(ConfigError) as info:
        VehicleParams(**{field: value})
    assert info.value.key == field


def test_bad_initial_state_and_step_are_refused() -> None:
    with pytest.raises(ConfigError):
        Vehicle(VehicleParams(), 0.0, 0.0, 0.0, speed=5.0)
    v = Vehicle(VehicleParams(), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="dt"):
        v.step(0.0, 0.0, CRUISE, ALT)
