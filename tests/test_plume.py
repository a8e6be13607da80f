"""Filament plume physics: release statistics, dispersion, vertical rise, removal, reproducibility."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from plumetrace.errors import ConfigError
from plumetrace.world.flow import MeanderingFlow, UniformFlow
from plumetrace.world.plume import FilamentPlume, spin_up

THRESHOLD = 0.20  # the paper's detection threshold, ppb (the plume's default sensor_scale: ppb per g/m^3)


def exact_concentration(plume: FilamentPlume, north: np.ndarray, east: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Brute-force sum over all filaments, no cut-off: Q / ((2 pi)^1.5 R^3) exp(-d^2 / (2 R^2)) x scale."""
    f = plume.filaments()
    amp = plume.sensor_scale * plume.mass_per_filament / (2.0 * math.pi) ** 1.5 / f.radius**3
    n, e, zz = (
        np.broadcast_to(a, np.broadcast_shapes(north.shape, east.shape, z.shape)).ravel() for a in (north, east, z)
    )
    out = np.empty(n.size)
    for lo in range(0, n.size, 256):
        sl = slice(lo, lo + 256)
        d2 = (n[sl, None] - f.north) ** 2 + (e[sl, None] - f.east) ** 2 + (zz[sl, None] - f.z) ** 2
        out[sl] = (amp * np.exp(-d2 / (2.0 * f.radius**2))).sum(axis=1)
    return out.reshape(np.broadcast_shapes(north.shape, east.shape, z.shape))


def test_release_count_is_poisson_with_the_rate() -> None:
    """Count per step ~ Poisson(rate * dt): mean and variance both rate * dt."""
    rate, dt, steps = 6.0, 0.5, 3000
    plume = FilamentPlume(UniformFlow(0.5, 0.0), (0.0, 0.0), (-1.0, 50.0, -30.0, 30.0), 1, release_rate=rate)
    counts = np.empty(steps)
    for k in range(steps):
        before = plume.released_total
        plume.step(dt)
        counts[k] = plume.released_total - before
    mean, var = counts.mean(), counts.var(ddof=1)
    # standard errors: sqrt(3 / 3000) = 0.03 for the mean, about 0.09 for the variance
    assert mean == pytest.approx(rate * dt, abs=0.15)
    assert var == pytest.approx(rate * dt, rel=0.12)
    assert plume.released_total == counts.sum()


def test_mass_per_filament_follows_the_source_strength_and_is_conserved() -> None:
    """Q = strength / rate, and the concentration integrates to Q x sensor_scale per filament."""
    flow = UniformFlow(0.1, 0.0)
    plume = FilamentPlume(
        flow, (0.0, 0.0), (-50.0, 50.0, -50.0, 50.0), 3, strength_g_per_min=1.2, release_rate=2.0,
        source_altitude=6.0, r0=0.5, sigma_h=0.05, kz=1e-4,
    )  # fmt: skip
    assert plume.mass_per_filament == pytest.approx(1.2 / 60.0 / 2.0)
    spin_up(plume, flow, 10.0, 1.0)
    f = plume.filaments()
    assert plume.n_filaments > 5 and f.z.min() > 5.0
    h = 0.1
    n = np.arange(f.north.min() - 3.0, f.north.max() + 3.0, h)
    e = np.arange(f.east.min() - 3.0, f.east.max() + 3.0, h)
    zs = np.arange(f.z.min() - 3.0, f.z.max() + 3.0, h)
    total = sum(plume.concentration_grid(n, e, zz).sum() for zz in zs) * h**3
    assert total == pytest.approx(plume.n_filaments * plume.mass_per_filament * plume.sensor_scale, rel=1e-3)


def _spread(dt: float, seed: int) -> tuple[float, float, float]:
    """Normalised variances of the filaments' displacements after 100 s of a plume stepped at dt."""
    flow = UniformFlow(0.05, 0.0)
    plume = FilamentPlume(
        flow, (0.0, 0.0), (-500.0, 500.0, -500.0, 500.0), seed, release_rate=40.0, sigma_h=0.1, kz=1e-3,
        floor=0.0,
    )  # fmt: skip
    spin_up(plume, flow, 100.0, dt)
    f = plume.filaments()
    old = f.age > 20.0
    age = f.age[old]
    var_n = np.mean(((f.north[old] - 0.05 * age) / (0.1 * np.sqrt(age))) ** 2)
    var_e = np.mean((f.east[old] / (0.1 * np.sqrt(age))) ** 2)
    var_z = np.mean(f.z[old] ** 2 / (2.0 * 1e-3 * age))  # reflection keeps z^2
    return float(var_n), float(var_e), float(var_z)


def test_dispersion_does_not_depend_on_the_time_step() -> None:
    """sigma * sqrt(dt) * N: the spread after a given age is the same at dt = 0.1 s and dt = 1 s.

    With pompy's sigma * dt * N the variance at dt = 0.1 s would be ten times smaller.
    """
    fine = _spread(0.1, 1)
    coarse = _spread(1.0, 2)
    # about 3200 filaments: each normalised variance is 1 with a standard error of about 0.025
    for a, b in zip(fine, coarse, strict=True):
        assert a == pytest.approx(1.0, abs=0.1)
        assert b == pytest.approx(1.0, abs=0.1)
        assert a / b == pytest.approx(1.0, abs=0.12)


def test_plume_is_only_down_flow_of_the_source() -> None:
    """Uniform flow toward east: nothing up-flow (west) of the source beyond a metre, exact sum included."""
    flow = UniformFlow.toward(90.0, 0.075)
    plume = FilamentPlume(flow, (0.0, 0.0), (-100.0, 100.0, -100.0, 200.0), 5)
    spin_up(plume, flow, 1500.0, 1.0)
    n, e, z = np.meshgrid(np.linspace(-40, 40, 41), np.linspace(-60, -3, 39), [0.1, 1.0, 2.0], indexing="ij")
    up = plume.concentration(n, e, z)
    assert up.max() < 1e-6
    assert exact_concentration(plume, n, e, z).max() < 1e-6
    down = plume.concentration_grid(np.linspace(-10, 10, 81), np.linspace(5, 100, 96), 0.5)
    assert down.max() > THRESHOLD
    assert plume.filaments().east.min() > -1.5


def _detection_fraction(altitudes: list[float], distances: np.ndarray, seed: int) -> np.ndarray:
    """Fraction of snapshots with a reading above threshold across the plume (+-8 m), per altitude and
    down-flow distance, for a 2 g/min bottom source in a uniform 0.075 m/s current (defaults otherwise)."""
    flow = UniformFlow(0.075, 0.0)  # toward north
    plume = FilamentPlume(flow, (0.0, 0.0), (-20.0, 400.0, -60.0, 60.0), seed)
    spin_up(plume, flow, 420.0 / 0.075, 2.0)
    lateral = np.linspace(-8.0, 8.0, 33)
    nn, ee, zz = np.meshgrid(distances, lateral, altitudes, indexing="ij")
    hits = np.zeros((distances.size, len(altitudes)))
    snapshots = 300
    for _ in range(snapshots):
        spin_up(plume, flow, 2.0, 2.0)
        hits += (plume.concentration(nn, ee, zz) > THRESHOLD).any(axis=1)
    return (hits / snapshots).T


def test_sensor_above_a_bottom_source_first_sees_dye_down_flow() -> None:
    """Bottom source, 0.075 m/s: at 2 m altitude no detection within 2.5 m and hardly any at 5 m, onset
    5-15 m down-flow (the RMS height sqrt(2 kz x / U) is 0.6 m at 10 m), then dye in nearly every snapshot out
    to 350 m: the mean concentration there, Q / (pi sigma_y sigma_z U) at 2 m (about 4 ppb), is twenty times
    the 0.20 ppb threshold; at 0.3 m dye is seen right at the source."""
    distances = np.array([2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 100.0, 150.0, 200.0, 350.0])
    low, high = _detection_fraction([0.3, 2.0], distances, 21)
    onset = distances[np.argmax(high >= 0.02)]
    assert high[0] == 0.0 and high[1] < 0.05
    assert 5.0 <= onset <= 15.0
    assert np.all(high[distances >= 20.0] > 0.9)
    assert low[0] > 0.5


def test_filaments_leaving_the_domain_are_removed() -> None:
    flow = UniformFlow(0.1, 0.0)
    domain = (-10.0, 40.0, -10.0, 10.0)
    plume = FilamentPlume(flow, (0.0, 0.0), domain, 6, release_rate=5.0)
    spin_up(plume, flow, 1000.0, 1.0)
    f = plume.filaments()
    assert np.all((f.north >= -10.0) & (f.north <= 40.0) & (f.east >= -10.0) & (f.east <= 10.0))
    # 40 m at 0.1 m/s: filaments live about 400 s, so about 2000 of the 5000 released are alive
    assert 360.0 < f.age.max() < 460.0
    assert plume.n_filaments == pytest.approx(5.0 * 400.0, rel=0.1)
    assert plume.released_total == pytest.approx(5000, rel=0.1)


def test_filaments_fading_below_the_floor_are_removed() -> None:
    flow = UniformFlow(0.05, 0.0)
    plume = FilamentPlume(flow, (0.0, 0.0), (-1e3, 1e3, -1e3, 1e3), 7, release_rate=20.0, floor=0.1, gamma=1e-3, r0=0.1)
    amp = plume.sensor_scale * plume.mass_per_filament / (2.0 * math.pi) ** 1.5
    age_max = ((amp / plume.floor) ** (2.0 / 3.0) - plume.r0**2) / plume.gamma  # peak(age_max) = floor
    spin_up(plume, flow, 2.0 * age_max, 1.0)
    f = plume.filaments()
    assert f.peak.min() >= plume.floor
    assert age_max - 1.0 <= f.age.max() <= age_max
    assert plume.n_filaments == pytest.approx(plume.release_rate * age_max, rel=0.15)


def test_reflecting_surface_keeps_filaments_in_the_water() -> None:
    flow = UniformFlow(0.05, 0.0)
    plume = FilamentPlume(flow, (0.0, 0.0), (-1e3, 1e3, -1e3, 1e3), 8, kz=0.05, water_depth=3.0)
    spin_up(plume, flow, 600.0, 1.0)
    z = plume.filaments().z
    assert z.min() >= 0.0 and z.max() <= 3.0
    assert np.mean(z > 1.5) == pytest.approx(0.5, abs=0.1)  # well mixed after 600 s


def test_same_seed_same_plume_different_seed_different_plume() -> None:
    def run(flow_seed: int, plume_seed: int) -> FilamentPlume:
        box = (-180.0, 180.0, -180.0, 180.0)
        flow = MeanderingFlow(box, flow_seed)
        plume = FilamentPlume(flow, (43.0, -55.0), box, np.random.default_rng(plume_seed))
        spin_up(plume, flow, 300.0, 0.5)
        return plume

    a, b, c = run(1, 2), run(1, 2), run(1, 3)
    fa, fb, fc = a.filaments(), b.filaments(), c.filaments()
    assert a.released_total == b.released_total and a.n_filaments == b.n_filaments > 100
    for x, y in zip(fa, fb, strict=True):
        np.testing.assert_array_equal(x, y)
    pts = (fa.north[:50], fa.east[:50], fa.z[:50])
    np.testing.assert_array_equal(a.concentration(*pts), b.concentration(*pts))
    assert fa.north.shape != fc.north.shape or not np.array_equal(fa.north, fc.north)


def test_query_api_scalars_arrays_grid_and_snapshot() -> None:
    flow = UniformFlow(0.075, 0.0)
    plume = FilamentPlume(flow, (0.0, 0.0), (-20.0, 200.0, -50.0, 50.0), 9)
    assert plume.n_filaments == 0 and plume.concentration(1.0, 0.0, 0.0) == 0.0
    spin_up(plume, flow, 600.0, 1.0)
    c = plume.concentration(20.0, 0.5, 0.2)
    assert isinstance(c, float)
    arr = plume.concentration(np.array([[20.0, 30.0]]), 0.5, [0.2, 0.3])
    assert arr.shape == (1, 2) and arr[0, 0] == c
    grid = plume.concentration_grid(np.linspace(-20, 200, 200), np.linspace(-50, 50, 80), 2.0)
    assert grid.shape == (200, 80) and np.all(grid >= 0.0)
    assert math.isnan(plume.concentration(math.nan, 0.0, 0.0))
    f = plume.filaments()
    np.testing.assert_allclose(f.radius, np.sqrt(plume.r0**2 + plume.gamma * f.age))
    assert plume.t == pytest.approx(600.0)
    # binned sum against the brute-force, uncut sum on the live plume: within n * cutoff_level
    n, e, z = np.meshgrid(np.linspace(0, 50, 26), np.linspace(-5, 5, 11), [0.2, 1.0, 2.0], indexing="ij")
    assert np.abs(plume.concentration(n, e, z) - exact_concentration(plume, n, e, z)).max() <= (
        plume.n_filaments * plume.cutoff_level
    )


def test_bad_parameters_are_refused_with_their_name() -> None:
    flow = UniformFlow(0.1, 0.0)
    with pytest.raises(ConfigError, match=r"source\.north"):
        FilamentPlume(flow, (500.0, 0.0), (-10.0, 10.0, -10.0, 10.0), 0)
    with pytest.raises(ConfigError, match="release_rate"):
        FilamentPlume(flow, (0.0, 0.0), (-10.0, 10.0, -10.0, 10.0), 0, release_rate=0.0)
    with pytest.raises(ValueError, match="dt"):
        FilamentPlume(flow, (0.0, 0.0), (-10.0, 10.0, -10.0, 10.0), 0).step(-1.0)


_THREADS_SCRIPT = """
import hashlib, json, numpy as np
from plumetrace.world import flow as flow_module, plume as plume_module
from plumetrace.world.flow import MeanderingFlow
from plumetrace.world.plume import FilamentPlume, spin_up
# every kernel that has a parallel twin runs it whenever more than one thread is allowed
plume_module.PARALLEL_MIN_FILAMENTS = plume_module.PARALLEL_MIN_POINTS = flow_module.PARALLEL_MIN_NODES = 0
out = {}
for threads in (1, 2, 4):
    box = (-150.0, 150.0, -150.0, 150.0)
    flow = MeanderingFlow(box, 4, spinup_s=300.0)
    plume = FilamentPlume(flow, (60.0, -60.0), box, 5, release_rate=20.0, threads=threads)
    spin_up(plume, flow, 700.0, 1.0)
    f = plume.filaments()
    grid = plume.concentration_grid(np.linspace(-150, 150, 61), np.linspace(-150, 150, 61), 0.5)
    scalar = [plume.concentration_at(n, e, z) for n, e, z in zip(f.north[::97], f.east[::97], f.z[::97])]
    h = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in (*f, grid, np.array(scalar))))
    out[threads] = [plume.n_filaments, h.hexdigest()]
print(json.dumps(out))
"""


def test_the_plume_is_the_same_on_any_number_of_threads() -> None:
    """1 thread (the serial kernels), 2 and 4 (the parallel ones, at any size; 4 on any machine: NUMBA_NUM_THREADS
    is set for the subprocess) give the same filaments and the same concentrations, bit for bit."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "4"}
    run = subprocess.run([sys.executable, "-c", _THREADS_SCRIPT], env=env, capture_output=True, text=True, check=True)
    out = json.loads(run.stdout)
    assert set(out) == {"1", "2", "4"}
    assert out["1"][0] > 10_000  # enough filaments that every thread gets some
    assert out["1"] == out["2"] == out["4"]


def test_point_queries_from_windows_equal_the_full_cell_lists(monkeypatch: pytest.MonkeyPatch) -> None:
    """A large plume answers point queries from a window around the vehicle (the filaments the step flagged,
    or a scan after a jump): bit for bit what the cell list of every filament gives."""
    from plumetrace.world import _cells
    from plumetrace.world import plume as plume_module

    monkeypatch.setattr(plume_module, "WINDOW_MIN_FILAMENTS", 0)
    monkeypatch.setattr(plume_module, "COMPACT_FRACTION", 0.0)  # the slots close up after every step
    box = (-200.0, 200.0, -200.0, 200.0)
    flow = MeanderingFlow(box, 8, spinup_s=300.0)
    plume = FilamentPlume(flow, (60.0, -60.0), box, 9, release_rate=5.0, kz=0.01)
    spin_up(plume, flow, 900.0, 1.0)
    modes, got, points = [], [], []
    for s in range(80):
        for q in range(9):  # a vehicle crossing the plume at 1.5 m/s, 0.5 m off the bottom; a jump at s = 40
            t = s + q / 9.0
            north, east = (40.0 - 1.5 * t * 0.6, -40.0 + 1.5 * t * 0.8) if s < 40 else (-10.0, 30.0 + 0.3 * t)
            got.append(plume.concentration_at(north, east, 0.5))
            points.append((north, east))
            if q == 0:
                modes.append(plume._mode)
        p = np.array(points[-9:])
        np.testing.assert_array_equal(got[-9:], plume.concentration(p[:, 0], p[:, 1], np.full(9, 0.5)))
        plume.step(1.0)
        flow.step(1.0)
    assert modes.count(_cells.FLAGGED) >= 70 and _cells.SCAN in modes  # the step's window, and a scan after a jump
    assert np.count_nonzero(np.array(got) > 0.2) > 20  # the track crosses the plume
