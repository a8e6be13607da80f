"""The calibrated ocean: concentration units, detection range, flow-span statistic, navigation-frame offset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plumetrace.compare import Outcome, comparison_rows, group_shifts
from plumetrace.errors import ConfigError
from plumetrace.scenario import load_scenario
from plumetrace.sim import simulate
from plumetrace.world.flow import UniformFlow
from plumetrace.world.navigation import LBLNavigation, LBLParams
from plumetrace.world.observables import cross_plume_passes, direction_span_deg, mean_direction_span_deg
from plumetrace.world.plume import FilamentPlume, spin_up
from plumetrace.world.scenario import build_world

THRESHOLD = 0.20  # ppb


def test_concentration_is_in_ppb_of_the_dye_pumped_in_grams_per_minute() -> None:
    """Still water, no dispersion: after one 0.5 s step every filament sits at the source with radius
    R^2 = R0^2 + gamma * 0.5 s; each holds Q = 2 g/min / 60 / (20 per s) = 1/600 g, so the centre reads
    n * 1000 ppb per g/m^3 * Q / ((2 pi)^1.5 R^3)."""
    plume = FilamentPlume(
        UniformFlow(0.0, 0.0), (0.0, 0.0), (-10.0, 10.0, -10.0, 10.0), 3,
        strength_g_per_min=2.0, release_rate=20.0, sigma_h=0.0, kz=0.0, source_altitude=1.0,
    )  # fmt: skip
    plume.step(0.5)
    n = plume.n_filaments
    assert n >= 1
    r = math.sqrt(0.1**2 + 2.5e-4 * 0.5)
    q_g = 2.0 / 60.0 / 20.0
    expected_ppb = n * 1000.0 * q_g / ((2.0 * math.pi) ** 1.5 * r**3)
    assert plume.mass_per_filament == pytest.approx(q_g)
    assert plume.concentration_at(0.0, 0.0, 1.0) == pytest.approx(expected_ppb, rel=1e-9)
    # a 1 g/min source reads half: the rate sets the dye per filament, not the number of filaments
    half = FilamentPlume(
        UniformFlow(0.0, 0.0), (0.0, 0.0), (-10.0, 10.0, -10.0, 10.0), 3,
        strength_g_per_min=1.0, release_rate=20.0, sigma_h=0.0, kz=0.0, source_altitude=1.0,
    )  # fmt: skip
    half.step(0.5)
    assert half.concentration_at(0.0, 0.0, 1.0) == pytest.approx(expected_ppb / 2.0, rel=1e-9)


def _passes(strength: float, speed: float, distances: list[float], passes: int, seed: int) -> np.ndarray:
    flow = UniformFlow.toward(0.0, speed)
    reach = max(distances) + 80.0
    plume = FilamentPlume(
        flow, (0.0, 0.0), (-20.0, reach, -80.0, 80.0), seed, strength_g_per_min=strength, kz=0.0205 * speed
    )
    spin_up(plume, flow, reach / speed, 1.0)
    hits = cross_plume_passes(
        plume, flow, np.random.default_rng(seed), 0.0, distances, passes=passes, threshold=THRESHOLD
    )
    return hits.mean(axis=0)


def test_detection_range_falls_with_distance_beyond_the_onset() -> None:
    """A weak 0.02 g/min source at 0.075 m/s: a lone filament's peak, 1000 Q / ((2 pi)^1.5 R^3) ppb, falls to
    the threshold at R = 0.47 m, i.e. at age 840 s or 63 m down-flow; overlapping filaments carry detections a
    little farther, and nothing is left at 320 m. Nothing reaches 2 m within 2.5 m of the bottom source."""
    distances = [2.5, 40.0, 80.0, 160.0, 320.0]
    p = _passes(0.02, 0.075, distances, 6, 4)
    peak = int(np.argmax(p))
    assert p[0] == 0.0
    assert distances[peak] == 40.0 and np.all(np.diff(p[peak:]) <= 0.0), p
    assert p[-1] == 0.0
    assert p[1] >= 0.5  # 40 m is inside a lone filament's 63 m: most passes there detect


def test_the_calibrated_plume_is_seen_where_the_paper_first_detected_it() -> None:
    """Table 4: 1 g/min first detected 84-112 m down-flow (MSN010r2 at 0.065 m/s), 2 g/min at 164 m (MSN007r2,
    0.1 m/s): every pass across the uniform-current plume there detects."""
    assert np.all(_passes(1.0, 0.065, [84.0, 112.0], 3, 1) == 1.0)
    assert np.all(_passes(2.0, 0.1, [164.0], 3, 2) == 1.0)


def test_flow_span_of_a_uniformly_turning_current() -> None:
    """A current turning at 0.1 deg/s through north, sampled at 0.5 Hz: each trailing 100 s mean points at the
    window's middle (a symmetric arc), so the span from t = 100 s to 600 s is 0.1 x 500 = 50 deg."""
    t = np.arange(0.0, 600.0 + 1e-9, 2.0)
    direction = 330.0 + 0.1 * t  # through 360 at t = 300 s
    vn = 0.05 * np.cos(np.radians(direction))
    ve = 0.05 * np.sin(np.radians(direction))
    # the first full window is (0, 100]: samples 2..100 s, mid-point 51 s; the last 501..600 s
    expected = 0.1 * ((600.0 + 502.0) / 2.0 - (2.0 + 100.0) / 2.0)
    assert mean_direction_span_deg(t, vn, ve, 100.0) == pytest.approx(expected, abs=1e-6)
    assert expected == pytest.approx(50.0)
    assert direction_span_deg(
        [0.04, 0.04], [-0.04 * math.tan(math.radians(2.0)), 0.04 * math.tan(math.radians(1.0))]
    ) == (pytest.approx(3.0))  # 358 -> 1 deg, as MSN010r3's 358-361
    with pytest.raises(ValueError, match="shorter than"):
        mean_direction_span_deg(t[:10], vn[:10], ve[:10], 100.0)


def test_frame_offset_shifts_the_navigated_frame_and_only_that() -> None:
    """With every error off, the navigated position is the truth plus the offset, at the start and after every
    fix; with the default errors it averages the offset over a mission."""
    perfect = LBLParams.perfect()
    shifted = LBLParams(**{**perfect.__dict__, "frame_offset_north_m": -28.0, "frame_offset_east_m": 5.0})
    nav = LBLNavigation(shifted, np.random.default_rng(0), 10.0, 20.0)
    assert (nav.north, nav.east) == (-18.0, 25.0)
    errs = []
    noisy = LBLNavigation(
        LBLParams(frame_offset_north_m=-28.0, frame_offset_east_m=5.0), np.random.default_rng(1), 10.0, 20.0
    )
    for k in range(1, 9 * 600):
        t = k / 9.0
        n, e = 10.0 + 1.5 * t * 0.6, 20.0 - 1.5 * t * 0.8
        assert nav.step(t, n, e, 0.0, 1.5) == pytest.approx((n - 28.0, e + 5.0), abs=1e-9)
        nn, ne = noisy.step(t, n, e, 0.0, 1.5)
        errs.append((nn - n, ne - e))
    assert nav.fixes_used > 150
    mean = np.mean(errs, axis=0)
    assert mean == pytest.approx((-28.0, 5.0), abs=1.5)
    with pytest.raises(ConfigError, match="frame_offset_north_m"):
        LBLParams(frame_offset_north_m=2000.0)


def test_frame_offset_jitter_is_one_draw_per_run_that_leaves_the_other_draws_alone() -> None:
    """A 13 m jitter moves the whole navigated track by one constant per run (the fixes and the dead
    reckoning see the same random numbers as without it), and over runs it has a 13 m standard deviation."""
    base = LBLParams(frame_offset_north_m=-20.0)
    jittered = LBLParams(frame_offset_north_m=-20.0, frame_offset_jitter_m=13.0)
    a = LBLNavigation(base, np.random.default_rng(7), 0.0, 0.0)
    b = LBLNavigation(jittered, np.random.default_rng(7), 0.0, 0.0)
    shift = (b.frame_offset[0] - a.frame_offset[0], b.frame_offset[1] - a.frame_offset[1])
    for k in range(1, 9 * 120):
        t = k / 9.0
        na, ea = a.step(t, 1.5 * t, 0.0, 0.0, 1.5)
        nb, eb = b.step(t, 1.5 * t, 0.0, 0.0, 1.5)
        assert (nb - na, eb - ea) == pytest.approx(shift, abs=1e-9)
    draws = np.array([LBLNavigation(jittered, np.random.default_rng(s), 0.0, 0.0).frame_offset for s in range(400)])
    assert draws.mean(axis=0) == pytest.approx((-20.0, 0.0), abs=2.0)
    assert draws.std(axis=0) == pytest.approx((13.0, 13.0), rel=0.12)


def test_group_shift_is_the_mean_error_of_the_groups_declared_missions() -> None:
    """Two MSN010 missions err by (-30, -20) and (-20, -30) m: the group's shift is (-25, -25) and each lies
    hypot(5, 5) = 7.1 m from it; the paper's MSN010r2 lies hypot(-33.9 + 28.43, -32.2 + 28.57) = 6.6 m from its
    group's mean."""

    def outcome(preset: str, seed: int, err: tuple[float, float] | None) -> Outcome:
        return Outcome(
            preset, seed, err is not None, None if err is None else math.hypot(*err), err, 30.0, 1,
            100.0, 50.0, 200.0, 0.57, 1.2,
        )  # fmt: skip

    outcomes = [
        outcome("MSN010r2", 0, (-30.0, -20.0)),
        outcome("MSN010r2", 1, None),
        outcome("MSN010r3", 0, (-20.0, -30.0)),
    ]
    assert group_shifts(outcomes) == {"MSN010r1-MSN010r3": (-25.0, -25.0)}
    rows = comparison_rows(outcomes)
    assert rows[0][0] == "MSN010r2" and rows[0][8] == "1/2"
    assert rows[0][9] == "36 [36, 36]" and rows[0][10] == "7 [7, 7]"
    assert rows[1][10] == "7"  # the paper's, 6.6 m


def test_spin_up_lets_the_plume_span_the_oparea_at_the_start() -> None:
    """MSN008r2, the slowest current of the first group (0.045 m/s): after the preset's spin-up the plume
    reaches past the OpArea's down-flow end (199 m from the source along the mean flow)."""
    sc = load_scenario("MSN008r2")
    a = math.radians(sc.world.flow_options["mean_direction_deg"])
    src = sc.world.source
    reach = max((c[0] - src[0]) * math.cos(a) + (c[1] - src[1]) * math.sin(a) for c in sc.mission.oparea.corners_ne())
    w = build_world(sc.world, sc.domain, sc.launch, 0.0, 0, spinup_s=sc.spinup_s)
    f = w.plume.filaments()
    along = (f.north - src[0]) * math.cos(a) + (f.east - src[1]) * math.sin(a)
    assert reach == pytest.approx(199.0, abs=1.0)
    assert np.percentile(along, 99) > reach


def test_warm_start_from_the_scenario_gives_the_planner_its_flow_average_at_the_hand_over() -> None:
    """The presets set ``warm_start = true``: the planner has heard the ADCP during Mission A, so its flow
    estimate exists at the first Mission B tick; started at the hand-over it has none there (the first ADCP
    reading comes up to 2 s later)."""
    sc = load_scenario("MSN010r1").replace(duration_s=90.0)
    assert sc.warm_start
    for warm in (True, False):
        r = simulate(sc.replace(warm_start=warm), 0)
        phase = np.asarray(r.columns["phase"])
        first = int(np.argmax(phase == "amp"))
        assert first > 0
        assert bool(np.isfinite(r.columns["flow_north"][first])) is warm
