"""pompy (PyPI ``pompy`` 0.1.1, Farrell puff model) and plumetrace on the identical plume, side by side.

Run:  python benchmarks/compare_pompy.py [--repeats 3] [--dt 1.0] [--duration 1200] [--json FILE]

pompy needs ``numpy<=2.3.5`` (it crashes on newer NumPy), so it runs in its own virtual environment,
``benchmarks/.venv-pompy/`` (git-ignored), which this script creates on first use with
``pip install pompy==0.1.1 'numpy<=2.3.5' scipy``. Its half runs in a subprocess of that venv (this same file
with ``--pompy-worker``: the configuration goes in on stdin as JSON, the numbers come back as JSON), so the
project's own dependencies stay current. The two halves alternate, ``--repeats`` times each, pinned to one
core; the medians are printed as a Markdown table, then the ratios.

The plume (both): domain north 0-300 m x east -60-60 m (pompy's x = our north, y = our east), source at
(5, 0) on the bottom (z = 0), uniform 0.1 m/s flow toward north, Poisson release of 10 filaments/s, R0 = 0.1 m,
gamma = 2.5e-4 m^2/s (R^2 = R0^2 + gamma t), no initial puffs, no puff cap, removal only on leaving the
domain (plumetrace ``floor = 0``), time step ``--dt`` (1 s) for ``--duration`` (1200 s).

Dispersion at the same dt, the same effective diffusivity: plumetrace integrates its white-noise velocity as
``sigma_h sqrt(dt) N(0, 1)`` (relative diffusivity K = sigma_h^2 / 2, independent of dt); pompy adds
``centre_rel_diff_scale * N(0, 1)`` to the velocity and multiplies by dt, a displacement of
``scale dt N(0, 1)`` per step, i.e. K = scale^2 dt / 2, which scales with dt. With sigma_h = 0.1 m/s^0.5
(K = 0.005 m^2/s) pompy gets scale = sigma_h / sqrt(dt) (0.1 m/s at dt = 1 s), so both spread alike at this
dt; the printed lateral spreads check it. The plume is horizontal: pompy ``model_z_disp=False``, plumetrace
``kz = 0`` (pompy has no reflecting bottom, so a vertical walk would make the two plumes differ); plumetrace's
kernel still draws and applies its vertical normal, pompy draws two normals per puff instead of three.

Wind: pompy has no uniform-wind class, so its own ``WindModel`` (31 x 13 nodes, 10 m spacing) runs with the
noise off (``noise_gain=0``): a field that is exactly 0.1 m/s everywhere, sampled per puff by its
``RectBivariateSpline`` interpolators as in any pompy run, and updated every step; ``wind.update()`` is
called once before the first plume update (pompy builds its interpolators only in an update). plumetrace
uses ``UniformFlow`` (a constant velocity: its kernel does not interpolate it). A second pompy run swaps the
``WindModel`` for a constant-velocity object (its ``velocity_at_pos`` returns the same array): pompy's cheapest
possible update, with no interpolation either, the like-for-like row beside the headline.

What is timed: CPU time of the process (``time.process_time``; plumetrace with ``threads=1``, both pinned to
one core), not wall time, so that other work on a shared machine does not count:

- filament updates per second: the sum over steps of the live filaments after the step, divided by the time
  of the plume's update calls alone (pompy ``PlumeModel.update``; plumetrace ``FilamentPlume.step``: Poisson
  release and the compiled kernel with its counter-based normals); real-time factor: ``--duration`` over the
  time of the whole loop (plume update + flow/wind update). The headline is the plume growing from zero over
  ``--duration``; a second plume in a domain 105 m long (filaments leave 1000 s after release) is spun up
  untimed for 1100 s and then timed for 100 steps with about 1e4 filaments alive: the steady state. The query
  and grid measurements below are taken at two moments of the growing run (the first step after which 1,000,
  then 10,000 filaments are alive) and are not part of either time.
- point queries per second, 10,800 queries (9 Hz for 1200 s) at the same points for both: inside the plume,
  distributed as its filaments are (along the centreline from the source to the oldest filament's distance,
  across it with the dispersion's spread), at z = 0. pompy has no cell list: its point query
  ``ConcentrationValueCalculator.calc_conc_point(puff_array, x, y, z)`` sums over every puff (NumPy);
  ``PlumeModel.puff_array`` (a list of puffs turned into an array) is its per-snapshot preparation, as
  plumetrace's cell list is its own. Three ways: "one snapshot" (preparation once, then 10,800 scalar
  calls: pompy ``calc_conc_point``, plumetrace ``concentration_at``); "prepared every 9 queries" (as a 9 Hz
  sensor sees a plume stepped at 1 Hz: pompy rebuilds ``puff_array``, plumetrace rebuilds its cell list);
  "one batch" (preparation once, then all points in array calls: pompy ``calc_conc_list`` in chunks of 500
  points to bound its memory, plumetrace one ``concentration`` call). Preparation is included in each time.
- 200 x 80 grid: the concentration at the centres of a 200 x 80 grid of cells over the whole domain at
  z = 0, preparation included. pompy two ways: ``ConcentrationArrayGenerator.generate_single_array`` (its
  grid tool: each puff's kernel truncated at 3 R, a Python loop over the puffs) and
  ``ConcentrationValueCalculator.calc_conc_grid`` (exact, in chunks of 10 rows); plumetrace
  ``concentration_grid`` (cut off where a filament adds less than 1e-7 sensor units).
- Timings of one snapshot operation are repeated until 0.2 s have passed (at least once, at most 20 times)
  and their median taken; each figure in the table is then the median over ``--repeats``.

Sanity checks printed with the table: the lateral spread (standard deviation of east) of the live filaments
at the end, and the mean concentration at the query points, in sensor units (pompy's puff content is set to
plumetrace's Q times its sensor scale, so the units agree).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
POMPY_VENV = HERE / ".venv-pompy"
POMPY_REQUIREMENTS = ["pompy==0.1.1", "numpy<=2.3.5", "scipy"]
QUERY_CHUNK = 500  # points per pompy calc_conc_list call
GRID_ROW_CHUNK = 10  # rows per pompy calc_conc_grid call


def configuration(dt: float, duration: float, seed: int) -> dict[str, Any]:
    """The shared plume (see the module docstring); SI units."""
    sigma_h = 0.1  # m/s^0.5, plumetrace's default
    return {
        "domain": [0.0, 300.0, -60.0, 60.0],  # north_min, north_max, east_min, east_max (pompy x, y), m
        "source": [5.0, 0.0],  # m
        "speed": 0.1,  # m/s toward north (pompy +x)
        "release_rate": 10.0,  # 1/s
        "r0": 0.1,  # m
        "gamma": 2.5e-4,  # m^2/s
        "sigma_h": sigma_h,  # plumetrace, m/s^0.5
        "pompy_scale": sigma_h / math.sqrt(dt),  # pompy centre_rel_diff_scale, m/s: same K at this dt
        "diffusivity": sigma_h**2 / 2.0,  # m^2/s, both
        "dt": dt,  # s
        "duration": duration,  # s
        "seed": seed,
        "z": 0.0,  # m: source, queries and grid
        "snapshots": [1000, 10000],  # live filaments at which queries and the grid are timed
        # steady state: filaments leave 1000 s after release, so 1e4 stay alive; spun up, then timed
        "steady_domain": [0.0, 5.0 + 0.1 * 1000.0, -60.0, 60.0],
        "steady_spinup": 1100.0,  # s, not timed
        "steady_steps": 100,
        "n_queries": 10_800,
        "grid_shape": [200, 80],
        "wind_nodes": [31, 13],  # pompy WindModel nodes along x (north) and y (east): 10 m spacing
        # plumetrace's default 2 g/min source: Q = 2/60/10 g per filament, its default 1000 ppb per g/m^3
        "sensor_scale": 1000.0,
        "puff_content": 1000.0 * 2.0 / 60.0 / 10.0,
    }


def query_points(cfg: dict[str, Any], n_live: int) -> tuple[np.ndarray, np.ndarray]:
    """10,800 points (north, east) distributed as the filaments of a plume with ``n_live`` of them."""
    rng = np.random.default_rng(cfg["seed"] + n_live)
    m = cfg["n_queries"]
    age = rng.uniform(0.0, n_live / cfg["release_rate"], m)
    north = cfg["source"][0] + cfg["speed"] * age
    east = cfg["source"][1] + rng.standard_normal(m) * np.sqrt(2.0 * cfg["diffusivity"] * age + cfg["r0"] ** 2)
    return north, east


def grid_axes(cfg: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Centres of a 200 x 80 grid of cells over the domain (pompy's ConcentrationArrayGenerator samples there)."""
    n0, n1, e0, e1 = cfg["domain"]
    nx, ny = cfg["grid_shape"]
    dn, de = (n1 - n0) / nx, (e1 - e0) / ny
    return n0 + dn * (np.arange(nx) + 0.5), e0 + de * (np.arange(ny) + 0.5)


CLOCK = time.process_time
"""Every figure is CPU time of the process (one thread on one pinned core), not wall time."""


def timed(fn: Callable[[], object], min_time: float = 0.2, max_runs: int = 20) -> float:
    """Median CPU time (s) of ``fn`` over runs repeated until ``min_time`` has passed (1 to ``max_runs``)."""
    times: list[float] = []
    start = CLOCK()
    while not times or (CLOCK() - start < min_time and len(times) < max_runs):
        t = CLOCK()
        fn()
        times.append(CLOCK() - t)
    return statistics.median(times)


def run_loop(
    cfg: dict[str, Any],
    step_plume: Callable[[], None],
    step_flow: Callable[[], None],
    n_live: Callable[[], int],
    snapshot: Callable[[int, int], dict[str, Any]] | None,
) -> dict[str, Any]:
    """Step a plume for the duration, timing it, and measure ``snapshot`` at the configured live counts."""
    steps = round(cfg["duration"] / cfg["dt"])
    targets = list(cfg["snapshots"]) if snapshot is not None else []
    t_plume = t_loop = 0.0
    updates = 0
    snaps: dict[str, Any] = {}
    for _ in range(steps):
        t0 = CLOCK()
        step_plume()
        t1 = CLOCK()
        step_flow()
        t2 = CLOCK()
        t_plume += t1 - t0
        t_loop += t2 - t0
        n = n_live()
        updates += n
        if targets and n >= targets[0] and snapshot is not None:
            target = targets.pop(0)
            snaps[str(target)] = snapshot(target, n)
    return {
        "updates_per_s": updates / t_plume,
        "real_time_factor": cfg["duration"] / t_loop,
        "plume_s": t_plume,
        "loop_s": t_loop,
        "updates": updates,
        "live_end": n_live(),
        "snapshots": snaps,
    }


def run_steady(
    cfg: dict[str, Any], step_plume: Callable[[], None], step_flow: Callable[[], None], n_live: Callable[[], int]
) -> dict[str, Any]:
    """Spin a plume up (untimed) to its steady state, then time ``steady_steps`` steps of it."""
    for _ in range(round(cfg["steady_spinup"] / cfg["dt"])):
        step_plume()
        step_flow()
    t_plume = 0.0
    updates = 0
    for _ in range(cfg["steady_steps"]):
        t0 = CLOCK()
        step_plume()
        t_plume += CLOCK() - t0
        step_flow()
        updates += n_live()
    return {"updates_per_s": updates / t_plume, "live": updates / cfg["steady_steps"]}


# -- plumetrace's half (this process) ----------------------------------------------------------------------


def plumetrace_plume(cfg: dict[str, Any], domain: list[float]) -> tuple[Any, Any]:
    from plumetrace.world.flow import UniformFlow
    from plumetrace.world.plume import FilamentPlume

    flow = UniformFlow(cfg["speed"], 0.0)
    plume = FilamentPlume(
        flow,
        tuple(cfg["source"]),
        tuple(domain),
        cfg["seed"],
        source_altitude=cfg["z"],
        release_rate=cfg["release_rate"],
        r0=cfg["r0"],
        gamma=cfg["gamma"],
        sigma_h=cfg["sigma_h"],
        kz=0.0,
        floor=0.0,
        sensor_scale=cfg["sensor_scale"],
        threads=1,  # one core, as pompy
    )
    return plume, flow


def plumetrace_half(cfg: dict[str, Any]) -> dict[str, Any]:
    plume, flow = plumetrace_plume(cfg, cfg["domain"])
    z = cfg["z"]
    dt = cfg["dt"]

    def snapshot(target: int, n_live: int) -> dict[str, Any]:
        qn, qe = query_points(cfg, target)
        qn_list, qe_list = qn.tolist(), qe.tolist()
        qz = np.full(qn.size, z)
        gn, ge = grid_axes(cfg)
        conc = plume.concentration_at
        values: list[float] = []

        def one_snapshot() -> None:
            plume._dirty = True  # the cell list is rebuilt at the next query, as after a step
            values[:] = [conc(a, b, z) for a, b in zip(qn_list, qe_list, strict=True)]

        def every_9() -> None:
            for i, (a, b) in enumerate(zip(qn_list, qe_list, strict=True)):
                if i % 9 == 0:
                    plume._dirty = True
                conc(a, b, z)

        def batch() -> None:
            plume._dirty = True
            plume.concentration(qn, qe, qz)

        def grid() -> None:
            plume._dirty = True
            plume.concentration_grid(gn, ge, z)

        out = {
            "n_live": n_live,
            "q_snapshot_s": timed(one_snapshot),
            "q_every9_s": timed(every_9),
            "q_batch_s": timed(batch),
            "grid_s": timed(grid),
        }
        out["mean_conc"] = float(np.mean(values))
        return out

    res = run_loop(cfg, lambda: plume.step(dt), lambda: flow.step(dt), lambda: plume.n_filaments, snapshot)
    res["spread_east_m"] = float(np.std(plume.filaments().east))
    held, held_flow = plumetrace_plume(cfg, cfg["steady_domain"])
    res["steady"] = run_steady(cfg, lambda: held.step(dt), lambda: held_flow.step(dt), lambda: held.n_filaments)
    return res


# -- pompy's half (a subprocess in benchmarks/.venv-pompy) -------------------------------------------------


def pompy_plume(cfg: dict[str, Any], domain: list[float], stub_wind: bool) -> tuple[Any, Any, Any]:
    """pompy's plume, wind and region over ``domain``."""
    from pompy import models

    rng = np.random.RandomState(cfg["seed"])
    n0, n1, e0, e1 = domain
    region = models.Rectangle(x_min=n0, x_max=n1, y_min=e0, y_max=e1)
    dt = cfg["dt"]
    z = cfg["z"]
    if stub_wind:

        class ConstantWind:
            """The only thing PlumeModel asks of a wind: its velocity at a position (here always the same)."""

            velocity = np.array([cfg["speed"], 0.0])

            def velocity_at_pos(self, x: float, y: float) -> np.ndarray:
                return self.velocity

            def update(self, dt: float) -> None:
                pass

        wind: Any = ConstantWind()
    else:
        wind = models.WindModel(
            region, cfg["wind_nodes"][0], cfg["wind_nodes"][1], u_av=cfg["speed"], v_av=0.0, noise_gain=0.0, rng=rng
        )
    wind.update(dt)  # pompy builds its wind interpolators only in an update: one before the first plume update
    plume = models.PlumeModel(
        region,
        (cfg["source"][0], cfg["source"][1], z),
        wind,
        model_z_disp=False,
        centre_rel_diff_scale=cfg["pompy_scale"],
        puff_init_rad=cfg["r0"],
        puff_spread_rate=cfg["gamma"],
        puff_release_rate=cfg["release_rate"],
        init_num_puffs=0,
        max_num_puffs=10**9,
        rng=rng,
    )
    return plume, wind, region


def pompy_half(cfg: dict[str, Any], stub_wind: bool) -> dict[str, Any]:
    from pompy import processors

    plume, wind, region = pompy_plume(cfg, cfg["domain"], stub_wind)
    dt = cfg["dt"]
    z = cfg["z"]
    calc = processors.ConcentrationValueCalculator(cfg["puff_content"])
    generator = processors.ConcentrationArrayGenerator(
        region, z, cfg["grid_shape"][0], cfg["grid_shape"][1], cfg["puff_content"]
    )

    def snapshot(target: int, n_live: int) -> dict[str, Any]:
        qx, qy = query_points(cfg, target)
        qx_list, qy_list = qx.tolist(), qy.tolist()
        gx, gy = np.meshgrid(*grid_axes(cfg), indexing="ij")
        values: list[float] = []

        def one_snapshot() -> None:
            pa = plume.puff_array
            values[:] = [float(calc.calc_conc_point(pa, a, b, z)) for a, b in zip(qx_list, qy_list, strict=True)]

        def every_9() -> None:
            pa = None
            for i, (a, b) in enumerate(zip(qx_list, qy_list, strict=True)):
                if i % 9 == 0:
                    pa = plume.puff_array
                calc.calc_conc_point(pa, a, b, z)

        def batch() -> None:
            pa = plume.puff_array
            for i in range(0, qx.size, QUERY_CHUNK):
                calc.calc_conc_list(pa, qx[i : i + QUERY_CHUNK], qy[i : i + QUERY_CHUNK], z)

        def grid_generator() -> None:
            generator.generate_single_array(plume.puff_array)

        def grid_exact() -> None:
            pa = plume.puff_array
            for i in range(0, gx.shape[0], GRID_ROW_CHUNK):
                calc.calc_conc_grid(pa, gx[i : i + GRID_ROW_CHUNK], gy[i : i + GRID_ROW_CHUNK], z)

        out = {
            "n_live": n_live,
            "q_snapshot_s": timed(one_snapshot),
            "q_every9_s": timed(every_9),
            "q_batch_s": timed(batch),
            "grid_s": timed(grid_generator),
            "grid_exact_s": timed(grid_exact),
        }
        out["mean_conc"] = float(np.mean(values))
        return out

    res = run_loop(
        cfg,
        lambda: plume.update(dt),
        lambda: wind.update(dt),
        lambda: len(plume.puffs),
        None if stub_wind else snapshot,
    )
    res["spread_east_m"] = float(np.std(plume.puff_array[:, 1]))
    held, held_wind, _ = pompy_plume(cfg, cfg["steady_domain"], stub_wind)
    res["steady"] = run_steady(cfg, lambda: held.update(dt), lambda: held_wind.update(dt), lambda: len(held.puffs))
    return res


def pompy_worker() -> None:
    """Entry point inside the pompy venv: configuration on stdin, results on stdout (JSON)."""
    from importlib.metadata import version

    cfg = json.load(sys.stdin)
    out = {
        "numpy": np.__version__,
        "pompy": version("pompy"),
        "windmodel": pompy_half(cfg, stub_wind=False),
        "stub": pompy_half(cfg, stub_wind=True),
    }
    json.dump(out, sys.stdout)


def pompy_python() -> Path:
    """The pompy venv's interpreter, creating the venv and installing pompy on first use."""
    python = POMPY_VENV / "bin" / "python"
    check = [str(python), "-c", "import pompy, numpy, scipy"]
    if python.exists() and subprocess.run(check, capture_output=True).returncode == 0:
        return python
    print(f"creating {POMPY_VENV} with {' '.join(POMPY_REQUIREMENTS)} (first use) ...", file=sys.stderr)
    subprocess.run([sys.executable, "-m", "venv", "--clear", str(POMPY_VENV)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", *POMPY_REQUIREMENTS], check=True)
    subprocess.run(check, check=True)
    return python


def run_pompy(python: Path, cfg: dict[str, Any]) -> dict[str, Any]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run(
        [str(python), str(Path(__file__).resolve()), "--pompy-worker"],
        input=json.dumps(cfg),
        capture_output=True,
        text=True,
        env=env,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"pompy worker failed:\n{proc.stderr}")
    result: dict[str, Any] = json.loads(proc.stdout)
    return result


# -- the table ---------------------------------------------------------------------------------------------


def median_of(runs: list[dict[str, Any]], *keys: str) -> float:
    vals = []
    for r in runs:
        v: Any = r
        for k in keys:
            v = v[k]
        vals.append(float(v))
    return statistics.median(vals)


def report(cfg: dict[str, Any], ours: list[dict[str, Any]], theirs: list[dict[str, Any]]) -> str:
    """The comparison as a Markdown table (medians over the repeats) plus the sanity checks."""
    pw = [t["windmodel"] for t in theirs]
    ps = [t["stub"] for t in theirs]
    m = cfg["n_queries"]
    rows: list[tuple[str, str, str, str]] = []

    def rate_row(label: str, p: float, o: float, fmt: str = "{:,.3g}") -> None:
        rows.append((label, fmt.format(p), fmt.format(o), f"{o / p:,.0f}x"))

    def time_row(label: str, p: float, o: float) -> None:
        rows.append((label, f"{1e3 * p:,.3g}", f"{1e3 * o:,.3g}", f"{p / o:,.0f}x"))

    o_upd = median_of(ours, "updates_per_s")
    rate_row("filament (puff) updates/s, growing plume (headline)", median_of(pw, "updates_per_s"), o_upd)
    rate_row("filament updates/s, growing plume, pompy with a constant wind", median_of(ps, "updates_per_s"), o_upd)
    o_held = median_of(ours, "steady", "updates_per_s")
    held = f"steady state, about {median_of(ours, 'steady', 'live'):,.0f} live"
    rate_row(f"filament updates/s, {held}", median_of(pw, "steady", "updates_per_s"), o_held)
    p_held = median_of(ps, "steady", "updates_per_s")
    rate_row(f"filament updates/s, {held}, pompy with a constant wind", p_held, o_held)
    rows.append(
        (
            f"live filaments at {cfg['duration']:g} s",
            f"{median_of(pw, 'live_end'):,.0f}",
            f"{median_of(ours, 'live_end'):,.0f}",
            "",
        )
    )
    rate_row("real-time factor (plume + flow step)", median_of(pw, "real_time_factor"),
             median_of(ours, "real_time_factor"), "{:,.1f}")  # fmt: skip
    rate_row("real-time factor, pompy with a constant wind", median_of(ps, "real_time_factor"),
             median_of(ours, "real_time_factor"), "{:,.1f}")  # fmt: skip
    for target in cfg["snapshots"]:
        key = str(target)
        n_p = median_of(pw, "snapshots", key, "n_live")
        n_o = median_of(ours, "snapshots", key, "n_live")
        at = f"{target:,} live (pompy {n_p:,.0f}, plumetrace {n_o:,.0f})"
        for label, k in (
            ("one snapshot", "q_snapshot_s"),
            ("prepared every 9 queries", "q_every9_s"),
            ("one batch", "q_batch_s"),
        ):
            rate_row(
                f"point queries/s, {at}, {label}",
                m / median_of(pw, "snapshots", key, k),
                m / median_of(ours, "snapshots", key, k),
            )
        g = cfg["grid_shape"]
        o_grid = median_of(ours, "snapshots", key, "grid_s")
        time_row(f"{g[0]} x {g[1]} grid, ms, {target:,} live (pompy ConcentrationArrayGenerator)",
                 median_of(pw, "snapshots", key, "grid_s"), o_grid)  # fmt: skip
        time_row(f"{g[0]} x {g[1]} grid, ms, {target:,} live (pompy calc_conc_grid, exact)",
                 median_of(pw, "snapshots", key, "grid_exact_s"), o_grid)  # fmt: skip
    lines = ["| | pompy 0.1.1 | plumetrace | plumetrace / pompy |", "|---|---:|---:|---:|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines.append("")
    lines.append(
        f"sanity: lateral spread std(east) at {cfg['duration']:g} s: pompy {median_of(pw, 'spread_east_m'):.3f} m, "
        f"plumetrace {median_of(ours, 'spread_east_m'):.3f} m (expected "
        f"{math.sqrt(cfg['diffusivity'] * cfg['duration']):.3f} m for K = "
        f"{cfg['diffusivity']:g} m^2/s and ages uniform over the run)"
    )
    for target in cfg["snapshots"]:
        key = str(target)
        lines.append(
            f"sanity: mean concentration at the {m:,} query points, {target:,} live: "
            f"pompy {median_of(pw, 'snapshots', key, 'mean_conc'):.4g}, "
            f"plumetrace {median_of(ours, 'snapshots', key, 'mean_conc'):.4g} sensor units"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="alternating repeats of each half (median printed)")
    parser.add_argument("--dt", type=float, default=1.0, help="time step of both, s (default 1)")
    parser.add_argument("--duration", type=float, default=1200.0, help="simulated time, s (default 1200)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cpu", type=int, default=None, help="core to pin both halves to (default: the last)")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's raw numbers here")
    parser.add_argument("--pompy-worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.pompy_worker:
        pompy_worker()
        return

    from bench_plume import machine_description

    cpus = sorted(os.sched_getaffinity(0))
    cpu = cpus[-1] if args.cpu is None else args.cpu
    os.sched_setaffinity(0, {cpu})  # inherited by the pompy subprocess
    cfg = configuration(args.dt, args.duration, args.seed)
    python = pompy_python()
    print(f"pompy vs plumetrace, the identical plume, one core (CPU {cpu})")
    print(f"  {machine_description()}")
    print(
        f"  plume: domain {cfg['domain']} m (north/x, east/y), source {cfg['source']} m at z = 0, uniform "
        f"{cfg['speed']} m/s toward north, {cfg['release_rate']:g} filaments/s, R0 = {cfg['r0']} m, gamma = "
        f"{cfg['gamma']} m^2/s, dt = {cfg['dt']:g} s for {cfg['duration']:g} s"
    )
    print(
        f"  dispersion at the same dt: plumetrace sigma_h = {cfg['sigma_h']} m/s^0.5 (sigma_h sqrt(dt) N), pompy "
        f"centre_rel_diff_scale = {cfg['pompy_scale']:.4g} m/s (scale dt N): both K = {cfg['diffusivity']:g} "
        f"m^2/s at dt = {cfg['dt']:g} s only (pompy's K scales with dt); horizontal plume (kz = 0, model_z_disp "
        f"False)"
    )
    print(
        f"  pompy wind: its WindModel {cfg['wind_nodes'][0]} x {cfg['wind_nodes'][1]} nodes with noise_gain = 0 "
        f"(uniform {cfg['speed']} m/s), one update before the first plume update; plumetrace: UniformFlow"
    )
    ours: list[dict[str, Any]] = []
    theirs: list[dict[str, Any]] = []
    versions: dict[str, str] = {}
    for r in range(args.repeats):
        t = time.perf_counter()
        ours.append(plumetrace_half(cfg))
        print(f"  repeat {r + 1}/{args.repeats}: plumetrace {time.perf_counter() - t:.1f} s", end="", flush=True)
        t = time.perf_counter()
        res = run_pompy(python, cfg)
        versions = {"pompy": res.pop("pompy"), "numpy": res.pop("numpy")}
        theirs.append(res)
        print(f", pompy {time.perf_counter() - t:.1f} s", flush=True)
    print(f"  pompy {versions['pompy']} ran with NumPy {versions['numpy']}; median of {args.repeats} repeats\n")
    print(report(cfg, ours, theirs))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"config": cfg, "plumetrace": ours, "pompy": theirs}, indent=1))


if __name__ == "__main__":
    main()
