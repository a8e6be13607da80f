"""The paper's metrics on hand-built logs with known geometry (Section V definitions)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plumetrace.metrics import mission_metrics


def straight_legs(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1 m/s north from (0, 0) until t = 80, then east until t = 130, then west."""
    north = np.where(t <= 80, t, 80.0)
    east = np.where(t <= 80, 0.0, np.where(t <= 130, t - 80, 50.0 - (t - 130)))
    return north.astype(float), east.astype(float)


def log(declared_at: float, declared: tuple[float, float], detections, behaviors):
    t = np.arange(0.0, 201.0)
    north, east = straight_legs(t)
    detect = np.isin(t, detections)
    control = np.where(t < 10, "mission_a", "amp")
    behavior = np.array(["find_plume"] * t.size, dtype=object)
    for start, name in behaviors:
        behavior[t >= start] = name
    dn = np.where(t >= declared_at, declared[0], np.nan)
    de = np.where(t >= declared_at, declared[1], np.nan)
    return t, north, east, detect, behavior, control, dn, de


def test_single_cycle_hand_values() -> None:
    t, n, e, det, beh, ctl, dn, de = log(150.0, (60.0, 0.0), [30, 45, 70], [(30, "track_in"), (31, "track_out")])
    m = mission_metrics(t, n, e, det, beh, ctl, dn, de, source=(66.0, 8.0))
    (c,) = m.cycles
    # t0: first AMP row; t1: first detection; t2: first time within 13 m of (60, 0) = north 47; t3: declaration.
    assert (c.t0, c.t1, c.t2, c.t3) == (10.0, 30.0, 47.0, 150.0)
    assert (c.T_F, c.T_T, c.T_D, c.T_total) == (20.0, 17.0, 103.0, 140.0)
    assert pytest.approx(30.0) == c.D0  # from (30, 0) at t1 to the declared (60, 0)
    assert pytest.approx(17.0) == c.D1
    assert pytest.approx(33.0 + 70.0) == c.D2  # north 47 -> 80, then east 0 -> 70
    assert pytest.approx(120.0) == c.D3
    assert c.D1_over_D0 == pytest.approx(17.0 / 30.0) and c.D1_over_D3 == pytest.approx(17.0 / 120.0)
    assert c.declared
    assert m.declared_source == (60.0, 0.0)
    assert m.error == pytest.approx((-6.0, -8.0, 10.0))


def test_two_cycles_like_msn009() -> None:
    """A cycle that returns to Find-Plume ends there, undeclared; the next starts at that return."""
    behaviors = [
        (30, "track_in"),
        (31, "track_out"),
        (40, "reacquire"),
        (100, "find_plume"),
        (120, "track_in"),
        (121, "reacquire"),
    ]
    t, n, e, det, beh, ctl, dn, de = log(180.0, (78.0, 5.0), [30, 35, 120], behaviors)
    m = mission_metrics(t, n, e, det, beh, ctl, dn, de)
    c1, c2 = m.cycles
    assert (c1.t0, c1.t1, c1.t2, c1.t3, c1.declared) == (10.0, 30.0, 66.0, 100.0, False)
    assert pytest.approx(36.0) == c1.D1 and pytest.approx(14.0 + 20.0) == c1.D2
    assert pytest.approx(math.hypot(48.0, 5.0)) == c1.D0
    # Cycle 2: detection at (80, 40); within 13 m of (78, 5) once the west leg reaches east 17 (t = 163).
    assert (c2.t0, c2.t1, c2.t2, c2.t3, c2.declared) == (100.0, 120.0, 163.0, 180.0, True)
    assert (c2.T_F, c2.T_T, c2.T_D, c2.T_total) == (20.0, 43.0, 17.0, 80.0)
    assert pytest.approx(10.0 + 33.0) == c2.D1 and pytest.approx(17.0) == c2.D2
    assert pytest.approx(math.hypot(2.0, 35.0)) == c2.D0
    assert m.error is None  # no true source given


def test_safety_interruptions_of_find_plume_do_not_start_cycles() -> None:
    behaviors = [(20, "safety"), (25, "find_plume"), (30, "track_in"), (50, "safety"), (55, "track_out")]
    t, n, e, det, beh, ctl, dn, de = log(150.0, (60.0, 0.0), [30], behaviors)
    assert len(mission_metrics(t, n, e, det, beh, ctl, dn, de).cycles) == 1


def test_undefined_quantities_are_none_not_errors() -> None:
    # Declared exactly at the first detection point, reached at once: D0 = 0, T_T = 0, D1/D0 undefined.
    t, n, e, det, beh, ctl, dn, de = log(30.0, (30.0, 0.0), [30], [(30, "track_in")])
    (c,) = mission_metrics(t, n, e, det, beh, ctl, dn, de).cycles
    assert c.D0 == 0.0 and c.T_T == 0.0 and c.D1 == 0.0 and c.D2 == 0.0
    assert c.D1_over_D0 is None and c.D1_over_D3 is None
    # No detection and no declaration: only t0.
    t, n, e, det, beh, ctl, dn, de = log(1e9, (0.0, 0.0), [], [])
    m = mission_metrics(t, n, e, det, beh, ctl, dn, de)
    (c,) = m.cycles
    assert c.t0 == 10.0 and c.t1 is None and c.T_F is None and c.D0 is None and not c.declared
    assert m.as_dict()["declared_source"] is None
