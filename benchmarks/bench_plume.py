"""Benchmark of the filament plume engine (one core): updates/s, point queries, grid evaluation, a mission.

Run:  python benchmarks/bench_plume.py [--repeats 5]

Prints the machine (CPU model, Python, NumPy, numba) and the configuration, then the median of ``--repeats``
repeats of:

- compile: first import of the kernels with an empty numba cache (compile + write), then with the cache;
- filament updates per second: the update kernel alone (its normals included) and a whole
  ``FilamentPlume.step`` (Poisson release and kernel), at about 1e4 and 1e5
  live filaments (steady plumes releasing n / 1000 filaments per second into a 100 m long domain);
- point queries per second: 10,800 scalar ``concentration_at`` calls (9 Hz for 1200 s) at points inside the
  plume, with 1,000 and 10,000 live filaments, with the cell list already built and with it rebuilt once
  per 9 queries (as when the plume steps at 1 Hz);
- the 200 x 80 ``concentration_grid`` over the domain at 2 m altitude;
- a mission: the default meandering flow and plume (2 g/min source), spun up for 4000 s, then 1200 s with
  flow and plume stepped at dt and a 9 Hz point query along a lawnmower track: wall time and real-time
  factor for the world's part of a simulation.

Plume configuration for the first three (issue 6's shared set-up): domain 300 m x 120 m, source at (5, 0),
uniform 0.1 m/s flow toward north, 10 filaments/s, the library's default R0, gamma, sigma_h, kz, dt = 1 s,
and floor = 0 so that no filament is removed before it leaves the domain (the live counts are then exact).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numba
import numpy as np

from plumetrace.world import _kernels
from plumetrace.world.flow import MeanderingFlow, UniformFlow
from plumetrace.world.plume import FilamentPlume, spin_up

DOMAIN = (0.0, 300.0, -60.0, 60.0)
SOURCE = (5.0, 0.0)
SPEED = 0.1
RATE = 10.0


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_description() -> str:
    """One line naming the machine and the versions that matter for speed."""
    return (
        f"machine: {cpu_model()}, {os.cpu_count()} logical CPUs; Python {platform.python_version()}, "
        f"NumPy {np.__version__}, numba {numba.__version__}"
    )


ISSUE_NORMAL_NS = 9.5
"""NumPy's bulk standard normal on this machine when issue 14 was written (ns): a yardstick for its speed now."""


def normal_ns() -> float:
    """NumPy's bulk ``standard_normal`` now, ns per normal (median of 9 draws of 3e6)."""
    rng = np.random.default_rng(0)
    out = np.empty(3_000_000)
    times = []
    for _ in range(9):
        t = time.perf_counter()
        rng.standard_normal(out=out)
        times.append(time.perf_counter() - t)
    return statistics.median(times) / out.size * 1e9


class MachineWatch:
    """What else the machine did while a benchmark ran, from ``/proc/stat`` (Linux) and the load average.

    Started at construction; :meth:`report` says how much of the machine's CPU time the hypervisor withheld
    (steal: a virtual machine's CPUs lent to other guests) and how much other processes used, beside the load
    averages before and after. Both shares are of all logical CPUs' time over the interval. "Other processes"
    are those whose CPU time this process does not collect as its children's: a benchmark's own process-pool
    workers (started through a fork server) count there too.
    """

    def __init__(self) -> None:
        self.load = os.getloadavg()
        self.stat = _proc_stat()
        self.own = _own_cpu_s()

    def report(self) -> str:
        load = os.getloadavg()
        text = f"load average {self.load[0]:.2f} before, {load[0]:.2f} after"
        stat = _proc_stat()
        if self.stat is None or stat is None:
            return text
        total = stat[0] - self.stat[0]
        if total <= 0:
            return text
        steal = (stat[2] - self.stat[2]) / total
        others = max(0.0, (stat[1] - self.stat[1]) * _TICK_S - (_own_cpu_s() - self.own)) / (total * _TICK_S)
        return f"{text}; steal {100 * steal:.0f} % and other processes {100 * others:.0f} % of the CPUs' time"


_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 0.01


def _proc_stat() -> tuple[int, int, int] | None:
    """(all, busy, stolen) clock ticks of all CPUs since boot, or None where /proc/stat is missing."""
    try:
        with open("/proc/stat") as fh:
            v = [int(x) for x in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = v
    return sum(v), user + nice + system + irq + softirq, steal


def _own_cpu_s() -> float:
    """CPU seconds of this process and its finished children."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def compile_times() -> tuple[float, float]:
    code = "import time; t = time.perf_counter(); import plumetrace.world.plume; print(time.perf_counter() - t)"
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold, warm = (
            float(
                subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
            )
            for _ in range(2)
        )
    return cold, warm


def plume_with(n_target: int) -> tuple[FilamentPlume, UniformFlow]:
    """The shared set-up, run until about ``n_target`` filaments are alive (n_target / RATE seconds)."""
    flow = UniformFlow(SPEED, 0.0)
    plume = FilamentPlume(flow, SOURCE, DOMAIN, 12345, release_rate=RATE, floor=0.0)
    spin_up(plume, flow, n_target / RATE, 1.0)
    return plume, flow


def steady_plume(n_live: int, seed: int = 12345, threads: int = 0) -> tuple[FilamentPlume, UniformFlow]:
    """A plume in steady state with about ``n_live`` filaments: n_live / 1000 per second, 1000 s to the edge
    (``threads``: the plume's option)."""
    flow = UniformFlow(SPEED, 0.0)
    domain = (0.0, SOURCE[0] + SPEED * 1000.0, -60.0, 60.0)
    plume = FilamentPlume(flow, SOURCE, domain, seed, release_rate=n_live / 1000.0, floor=0.0, threads=threads)
    spin_up(plume, flow, 1100.0, 1.0)
    return plume, flow


def bench_update_kernel(n_live: int, repeats: int) -> float:
    plume, flow = steady_plume(n_live)
    n = plume.n_filaments
    fields = [getattr(plume, k)[:n].copy() for k in ("_north", "_east", "_z", "_age", "_id")]
    g = flow.grid()
    p = plume._params.copy()  # as the last step set them, with a short dt and no removal
    p[_kernels.P_DT], p[_kernels.P_AGE_MAX] = 1e-3, math.inf
    p[[_kernels.P_NORTH_MIN, _kernels.P_NORTH_MAX, _kernels.P_EAST_MIN, _kernels.P_EAST_MAX]] = -1e9, 1e9, -1e9, 1e9
    steps = max(1, int(2e6 // n))
    flag = np.zeros(n, dtype=np.uint8)

    def run() -> None:
        north, east, z, age, ids = (f.copy() for f in fields)
        for s in range(steps):
            _kernels.update_filaments(n, north, east, z, age, ids, flag, s, p, g.v_north, g.v_east)

    run()
    return steps * n / median_time(run, repeats)


def bench_plume_step(n_live: int, repeats: int) -> tuple[float, int]:
    plume, _ = steady_plume(n_live)
    steps = max(5, int(2e6 // max(plume.n_filaments, 1)))
    counts: list[int] = []

    def run() -> None:
        for _ in range(steps):
            counts.append(plume.n_filaments)
            plume.step(1.0)

    run()
    counts.clear()
    t = median_time(run, repeats)
    return sum(counts) / repeats / t, plume.n_filaments


def query_points(plume: FilamentPlume, m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points inside the plume: random filaments' positions plus a metre of jitter."""
    rng = np.random.default_rng(seed)
    f = plume.filaments()
    k = rng.integers(0, f.north.size, m)
    return (
        f.north[k] + rng.normal(0, 1.0, m),
        f.east[k] + rng.normal(0, 1.0, m),
        np.clip(f.z[k] + rng.normal(0, 0.5, m), 0, None),
    )


def bench_queries(n_live: int, repeats: int) -> tuple[float, float, float, int]:
    plume, _ = plume_with(n_live)
    qn, qe, qz = (a.tolist() for a in query_points(plume, 10_800, 1))
    qa = [np.asarray(a) for a in (qn, qe, qz)]
    conc = plume.concentration_at
    conc(qn[0], qe[0], qz[0])

    def scalar() -> None:
        for i in range(10_800):
            conc(qn[i], qe[i], qz[i])

    def rebuilt() -> None:
        for i in range(10_800):
            if i % 9 == 0:
                plume._dirty = True  # as after a step: the cell list is rebuilt at the next query
            conc(qn[i], qe[i], qz[i])

    def vector() -> None:
        plume.concentration(*qa)

    return (
        10_800 / median_time(scalar, repeats),
        10_800 / median_time(rebuilt, repeats),
        10_800 / median_time(vector, repeats),
        plume.n_filaments,
    )


def bench_grid(n_live: int, repeats: int) -> tuple[float, int]:
    plume, _ = plume_with(n_live)
    north = np.linspace(DOMAIN[0], DOMAIN[1], 200)
    east = np.linspace(DOMAIN[2], DOMAIN[3], 80)
    plume.concentration_grid(north, east, 2.0)
    return median_time(lambda: plume.concentration_grid(north, east, 2.0), repeats), plume.n_filaments


def bench_mission(dt: float, repeats: int) -> tuple[float, float, int, int]:
    box = (-180.0, 180.0, -180.0, 180.0)
    results = []
    for r in range(repeats):
        t = time.perf_counter()
        flow = MeanderingFlow(box, 100 + r)
        plume = FilamentPlume(flow, (43.0, -55.0), box, 200 + r)
        spin_up(plume, flow, 4000.0, dt)
        t_spin = time.perf_counter() - t
        hits = 0
        n_q = 0
        t = time.perf_counter()
        steps = round(1200.0 / dt)
        per_step = 9.0 * dt
        for s in range(steps):
            plume.step(dt)
            flow.step(dt)
            # queries due in this step (9 Hz), along a lawnmower across the plume at 1.5 m/s
            for q in range(int((s + 1) * per_step) - int(s * per_step)):
                tq = (int(s * per_step) + q) / 9.0
                along = -100.0 + 1.5 * tq * 0.2
                across = 80.0 * math.sin(1.5 * tq / 80.0)
                north = 43.0 - 0.7 * along + 0.7 * across
                east = -55.0 + 0.7 * along + 0.7 * across
                hits += plume.concentration_at(north, east, 2.0) > 0.2
                n_q += 1
        results.append((time.perf_counter() - t, t_spin, plume.n_filaments, n_q))
    wall = statistics.median(r[0] for r in results)
    spin = statistics.median(r[1] for r in results)
    return wall, spin, results[0][2], results[0][3]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per figure (the median is printed)")
    args = parser.parse_args()
    rep = args.repeats

    print("plumetrace plume benchmark (one core)")
    print(f"  {machine_description()}")
    print(f"  set-up: domain {DOMAIN} m, source {SOURCE} m, uniform {SPEED} m/s toward north, {RATE:g} filaments/s,"
          " floor = 0, library defaults otherwise, dt = 1 s; median of", rep, "repeats")  # fmt: skip
    cold, warm = compile_times()
    print(f"compile: first import {cold:.2f} s (compiling, empty cache), cached import {warm:.2f} s")
    for n in (10_000, 100_000):
        k = bench_update_kernel(n, rep)
        s, n_end = bench_plume_step(n, rep)
        print(f"filament updates/s at ~{n:>7,} live: kernel {k:,.3g}, whole step with release {s:,.3g} (n={n_end:,})")
    for n in (1_000, 10_000):
        sc, rb, vec, n_live = bench_queries(n, rep)
        print(
            f"point queries/s with {n_live:>6,} live: scalar calls {sc:,.3g}, scalar with cell rebuild every 9 "
            f"{rb:,.3g}, one array call {vec:,.3g}"
        )
    for n in (10_000, 30_000):
        t, n_live = bench_grid(n, rep)
        print(f"200 x 80 grid at 2 m with {n_live:,} live: {1e3 * t:.2f} ms")
    for dt in (1.0, 0.5):
        wall, spin, n_live, n_q = bench_mission(dt, max(1, rep // 2))
        print(
            f"mission (meandering flow, default plume, dt = {dt:g} s): 1200 s with {n_q:,} queries in {wall:.3f} s "
            f"= {1200.0 / wall:,.0f}x real time; {n_live:,} live filaments, uncapped; spin-up 4000 s took {spin:.2f} s"
        )


if __name__ == "__main__":
    main()
