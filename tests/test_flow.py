"""Flows: hand values of the uniform and time-series flows; stability and meander of the Farrell field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plumetrace.world.flow import (
    Flow,
    MeanderingFlow,
    TimeSeriesFlow,
    UniformFlow,
    components_from_direction,
    direction_of,
)

BOX = (-180.0, 180.0, -180.0, 180.0)  # m, the OpArea of MSN007r2-MSN009 with a margin


def test_uniform_flow_is_the_same_everywhere_and_always() -> None:
    flow = UniformFlow(0.05, -0.08)
    assert flow.velocity_at(1e4, -3.0) == (0.05, -0.08)
    vn, ve = flow.velocity(np.array([[0.0, 10.0, -500.0]]), 3.0)
    assert vn.shape == ve.shape == (1, 3)
    np.testing.assert_array_equal(vn, 0.05)
    np.testing.assert_array_equal(ve, -0.08)
    flow.step(2.5)
    flow.step(0.5)
    assert flow.t == 3.0
    assert flow.velocity_at(0.0, 0.0) == (0.05, -0.08)


def test_direction_convention_is_toward_compass() -> None:
    # toward east (90 deg) at 0.1 m/s: all east
    vn, ve = components_from_direction(90.0, 0.1)
    assert vn == pytest.approx(0.0, abs=1e-15)
    assert ve == pytest.approx(0.1)
    flow = UniformFlow.toward(135.0, 0.1)  # toward south-east
    un, uv = flow.velocity_at(0.0, 0.0)
    assert un == pytest.approx(-0.1 / math.sqrt(2.0))
    assert uv == pytest.approx(0.1 / math.sqrt(2.0))
    assert float(direction_of(un, uv)) == pytest.approx(135.0)
    assert float(direction_of(-1.0, -1e-9)) == pytest.approx(180.0, abs=1e-6)
    assert float(direction_of(1.0, -1.0)) == pytest.approx(315.0)


def test_time_series_flow_is_linear_between_samples_and_held_beyond() -> None:
    flow = TimeSeriesFlow([0.0, 10.0, 20.0], [0.0, 0.1, 0.1], [0.2, 0.2, 0.0])
    assert flow.velocity_at(5.0, 5.0) == (0.0, 0.2)  # t = 0
    flow.step(5.0)
    assert flow.velocity_at(-40.0, 7.0) == pytest.approx((0.05, 0.2))
    flow.step(10.0)  # t = 15
    assert flow.velocity_at(0.0, 0.0) == pytest.approx((0.1, 0.1))
    vn, ve = flow.velocity([0.0, 100.0], [0.0, -100.0])
    np.testing.assert_allclose(vn, [0.1, 0.1])
    np.testing.assert_allclose(ve, [0.1, 0.1])
    flow.step(20.0)  # t = 35, beyond the last sample
    assert flow.velocity_at(0.0, 0.0) == pytest.approx((0.1, 0.0))
    before = TimeSeriesFlow([0.0, 10.0], [1.0, 2.0], [0.0, 0.0], t0=-5.0)
    assert before.velocity_at(0.0, 0.0) == (1.0, 0.0)


def test_time_series_flow_refuses_bad_samples() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        TimeSeriesFlow([0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="equal length"):
        TimeSeriesFlow([0.0, 1.0], [0.0], [0.0, 0.0])


def test_all_flows_satisfy_the_interface() -> None:
    flows = [UniformFlow(0.1, 0.0), TimeSeriesFlow([0.0], [0.1], [0.0]), MeanderingFlow(BOX, 0, spinup_s=0.0)]
    for flow in flows:
        assert isinstance(flow, Flow)
        g = flow.grid()
        assert g.v_north.shape == g.v_east.shape and min(g.v_north.shape) >= 2
        assert g.v_north.flags.c_contiguous and g.v_north.dtype == np.float64


def test_meandering_grid_nodes_and_bilinear_between_them() -> None:
    flow = MeanderingFlow((-50.0, 50.0, 0.0, 80.0), 3, spacing=10.0)
    g = flow.grid()
    assert flow.shape == (11, 9)
    assert g.d_north == pytest.approx(10.0) and g.d_east == pytest.approx(10.0)
    # at a node: the node value; between: bilinear; outside: the nearest edge
    assert flow.velocity_at(-50.0 + 3 * 10.0, 0.0 + 4 * 10.0) == pytest.approx((g.v_north[3, 4], g.v_east[3, 4]))
    un, _ = flow.velocity_at(-50.0 + 32.5, 41.0)
    a, b = 0.25, 0.1
    hand = (
        (1 - a) * (1 - b) * g.v_north[3, 4]
        + (1 - a) * b * g.v_north[3, 5]
        + a * (1 - b) * g.v_north[4, 4]
        + a * b * g.v_north[4, 5]
    )
    assert un == pytest.approx(hand, rel=1e-12)
    assert flow.velocity_at(-500.0, 1000.0) == pytest.approx((g.v_north[0, -1], g.v_east[0, -1]))


def test_meandering_flow_is_reproducible_from_its_seed() -> None:
    a, b, c = (MeanderingFlow(BOX, s) for s in (7, 7, 8))
    for _ in range(50):
        for f in (a, b, c):
            f.step(0.7)
    np.testing.assert_array_equal(a.grid().v_north, b.grid().v_north)
    np.testing.assert_array_equal(a.grid().v_east, b.grid().v_east)
    assert not np.array_equal(a.grid().v_north, c.grid().v_north)


def test_meandering_flow_is_stable_and_keeps_its_mean_at_the_largest_dt() -> None:
    """20,000 s at dt = 1 s (the simulator's largest step): finite, bounded, mean as asked."""
    flow = MeanderingFlow(BOX, 11)
    bound = flow.mean_speed + 8.0 * flow.meander  # the interior is bounded by the boundary values
    sum_n = sum_e = 0.0
    n = 20_000
    for _ in range(n):
        flow.step(1.0)
        un, ve = flow.velocity_at(43.0, -55.0)
        sum_n += un
        sum_e += ve
    g = flow.grid()
    assert np.all(np.isfinite(g.v_north)) and np.all(np.isfinite(g.v_east))
    assert np.hypot(g.v_north, g.v_east).max() < bound
    assert flow.t == pytest.approx(20_000.0)
    mean_dir = float(direction_of(sum_n / n, sum_e / n))
    assert mean_dir == pytest.approx(135.0, abs=12.0)
    assert math.hypot(sum_n / n, sum_e / n) == pytest.approx(0.075, abs=0.02)


def test_meandering_flow_sub_steps_a_long_step_stably() -> None:
    flow = MeanderingFlow(BOX, 5, spinup_s=0.0)
    assert flow.max_substep() < 1.0  # so dt = 1 s and dt = 20 s both need sub-steps
    for _ in range(250):
        flow.step(20.0)
    speed = np.hypot(flow.grid().v_north, flow.grid().v_east)
    assert np.all(np.isfinite(speed)) and speed.max() < flow.mean_speed + 8.0 * flow.meander


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_direction_wanders_like_table_2_over_a_mission(seed: int) -> None:
    """Table 2: the flow direction spans 20-70 deg over a 20-minute run; accept 10-90 deg at one point."""
    flow = MeanderingFlow(BOX, seed)
    angles = []
    for _ in range(1200):
        flow.step(1.0)
        angles.append(math.atan2(*reversed(flow.velocity_at(43.0, -55.0))))
    span = np.degrees(np.ptp(np.unwrap(angles)))
    assert 10.0 <= span <= 90.0


def test_steady_meandering_flow_without_noise_is_the_mean_flow() -> None:
    flow = MeanderingFlow(BOX, 0, meander=0.0, mean_speed=0.1, mean_direction_deg=90.0)
    for _ in range(100):
        flow.step(1.0)
    vn, ve = flow.velocity(np.linspace(-180, 180, 7), np.linspace(180, -180, 7))
    np.testing.assert_allclose(vn, 0.0, atol=1e-15)
    np.testing.assert_allclose(ve, 0.1, rtol=1e-12)


def test_only_flows_the_same_at_every_node_mark_their_grid_uniform() -> None:
    """The plume skips the interpolation for a grid marked uniform: a meandering field must never be."""
    series = TimeSeriesFlow([0.0, 10.0], [0.0, 0.2], [0.1, -0.1])
    assert UniformFlow(0.05, -0.08).grid().uniform
    assert series.grid().uniform
    series.step(4.0)
    g = series.grid()
    assert g.uniform and np.ptp(g.v_north) == 0.0 and g.v_north[0, 0] == pytest.approx(0.08)
    meander = MeanderingFlow(BOX, 0, meander=0.0)
    assert not meander.grid().uniform
