"""The machine's floor for one filament update, the engine's cost against it, and its speed-up on two threads.

Run:  python benchmarks/limit.py [--repeats 9] [--sizes 100000 1000000]

At each size n (filaments, all alive, spread over a 100 m plume in a uniform 0.1 m/s flow, dt = 1 s), on fresh
copies of the same state before every timed call, the median of ``--repeats`` calls, all kinds interleaved:

- floor, memory: a compiled pass over the state an update must read and write (north, east, z and age read
  and written, the filament id read: 72 bytes a filament) that only adds a constant;
- floor, normals: three standard normals a filament, the cheaper of NumPy's own algorithm drawn in compiled
  code from a Generator (the issue's reference) and the plume's counter-based stream (what the engine uses);
- floor = memory + normals: what one update cannot avoid, one core;
- engine: ``_kernels.update_filaments`` (flow, normals, reflection, ageing, removal) on one core, in the
  uniform flow (which it does not interpolate) and on the default meandering flow's grid (51 x 51 nodes,
  interpolated bilinearly), and its cost / floor against the target of 2;
- threads: ``update_filaments_parallel`` on 2 threads against the serial kernel, and a whole
  ``FilamentPlume.step`` with ``threads=2`` against ``threads=1``; speed-up against the target of 1.7.

The machine is shared: the kinds alternate within each repeat so that load hits them alike, and the script
prints the load average before and after.
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics
import time
from collections.abc import Callable

import numba
import numpy as np
from numba import njit

from bench_plume import ISSUE_NORMAL_NS, MachineWatch, machine_description, normal_ns, steady_plume
from plumetrace.world import _kernels, _stream
from plumetrace.world.flow import MeanderingFlow, UniformFlow

BYTES_PER_UPDATE = 72
TARGET_FLOOR_RATIO = 2.0
TARGET_SPEEDUP = 1.7
KEY = np.uint64(12345)


@njit(cache=True)
def stream_state(n: int, north: np.ndarray, east: np.ndarray, z: np.ndarray, age: np.ndarray, ids: np.ndarray) -> None:
    """The update's memory traffic and nothing else."""
    for k in range(n):
        north[k] += 1e-3
        east[k] += 1e-3
        z[k] += 1e-3
        age[k] += 1.0 + 0.0 * ids[k]


@njit(cache=True)
def generator_normals(n: int, rng: np.random.Generator) -> float:
    """Three normals a filament from a NumPy Generator in compiled code (their sum, so that none is skipped)."""
    s = 0.0
    for _ in range(n):
        s += rng.standard_normal() + rng.standard_normal() + rng.standard_normal()
    return s


@njit(cache=True)
def stream_normals(n: int, step_key: np.uint64) -> float:
    """Three normals a filament from the plume's counter-based stream, keyed as the update keys them."""
    s = 0.0
    for k in range(n):
        key = _stream.mix(step_key, np.uint64(k))
        s += _stream.normal(key, 0, 3) + _stream.normal(key, 1, 3) + _stream.normal(key, 2, 3)
    return s


def state(n: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(0)
    return (
        rng.uniform(0.0, 100.0, n),
        rng.normal(0.0, 2.0, n),
        rng.uniform(0.0, 2.0, n),
        np.sort(rng.uniform(0.0, 1000.0, n))[::-1].copy(),
        np.arange(n, dtype=np.int64),
    )


def update_params(flow: UniformFlow | MeanderingFlow) -> np.ndarray:
    g = flow.grid()
    p = np.zeros(_kernels.N_PARAMS)
    p[[_kernels.P_DT, _kernels.P_SIGMA_H, _kernels.P_KZ, _kernels.P_AGE_MAX, _kernels.P_TOP]] = (
        1.0, 0.1, 1.5e-3, math.inf, math.inf,
    )  # fmt: skip
    p[[_kernels.P_NORTH_MIN, _kernels.P_NORTH_MAX, _kernels.P_EAST_MIN, _kernels.P_EAST_MAX]] = -1e9, 1e9, -1e9, 1e9
    p[[_kernels.P_GRID_NORTH0, _kernels.P_GRID_EAST0]] = g.north0, g.east0
    p[[_kernels.P_GRID_INV_D_NORTH, _kernels.P_GRID_INV_D_EAST]] = 1.0 / g.d_north, 1.0 / g.d_east
    return p


def timed(fn: Callable[[], object], prepare: Callable[[], object] | None = None) -> float:
    if prepare is not None:
        prepare()
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def kernel_figures(n: int, repeats: int) -> dict[str, float]:
    """Median seconds per call of each kind at n filaments."""
    base = state(n)
    work = [a.copy() for a in base]
    flow = UniformFlow(0.1, 0.0)
    p = update_params(flow)
    p[_kernels.P_UNIFORM] = 1.0
    g = flow.grid()
    meander = MeanderingFlow((-200.0, 200.0, -200.0, 200.0), 3)
    gm = meander.grid()
    pm = update_params(meander)
    flag = np.zeros(n, dtype=np.uint8)
    rng = np.random.default_rng(1)

    def fresh() -> None:
        for w, b in zip(work, base, strict=True):
            w[:] = b

    def update(kernel: Callable[..., object]) -> Callable[[], object]:
        return lambda: kernel(n, *work, flag, KEY, p, g.v_north, g.v_east)

    def parallel() -> object:
        numba.set_num_threads(2)
        return _kernels.update_filaments_parallel(n, *work, flag, KEY, p, g.v_north, g.v_east)

    kinds: dict[str, tuple[Callable[[], object], Callable[[], object] | None]] = {
        "memory": (lambda: stream_state(n, *work), fresh),
        "generator normals": (lambda: generator_normals(n, rng), None),
        "stream normals": (lambda: stream_normals(n, np.uint64(12345)), None),
        "engine": (update(_kernels.update_filaments), fresh),
        "engine, meandering flow": (
            lambda: _kernels.update_filaments(n, *work, flag, KEY, pm, gm.v_north, gm.v_east),
            fresh,
        ),
        "engine, 2 threads": (parallel, fresh),
    }
    times: dict[str, list[float]] = {k: [] for k in kinds}
    for fn, prepare in kinds.values():  # compile and warm up
        timed(fn, prepare)
    for _ in range(repeats):
        for name, (fn, prepare) in kinds.items():
            times[name].append(timed(fn, prepare))
    return {k: statistics.median(v) for k, v in times.items()}


def step_figures(n_live: int, repeats: int) -> tuple[float, float, int]:
    """Median seconds of a whole plume step on 1 and on 2 threads (the same plume, stepped alternately)."""
    one, _ = steady_plume(n_live, seed=7, threads=2)
    two = copy.deepcopy(one)
    one.threads, two.threads = 1, 2
    t1, t2 = [], []
    for _ in range(repeats):
        t1.append(timed(lambda: one.step(1.0)))
        t2.append(timed(lambda: two.step(1.0)))
    return statistics.median(t1), statistics.median(t2), one.n_filaments


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="timed calls per kind (the median is printed)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000], help="filaments")
    args = parser.parse_args()
    print("plumetrace engine against the machine's floor (issue 14)")
    print(f"  {machine_description()}; numba threads available: {numba.config.NUMBA_NUM_THREADS}")
    watch = MachineWatch()
    for n in args.sizes:
        t = {k: v / n * 1e9 for k, v in kernel_figures(n, args.repeats).items()}  # ns per filament
        normals = min(t["generator normals"], t["stream normals"])
        floor = t["memory"] + normals
        ratio = t["engine"] / floor
        speedup = t["engine"] / t["engine, 2 threads"]
        s1, s2, live = step_figures(n, args.repeats)
        print(f"n = {n:,} filaments")
        print(
            f"  floor: memory {t['memory']:.1f} ns ({BYTES_PER_UPDATE / t['memory']:.1f} GB/s for "
            f"{BYTES_PER_UPDATE} B) + 3 normals {normals:.1f} ns (Generator {t['generator normals']:.1f}, "
            f"counter-based {t['stream normals']:.1f}) = {floor:.1f} ns per update"
        )
        print(
            f"  engine, 1 thread, uniform flow: {t['engine']:.1f} ns per update = {ratio:.2f}x the floor "
            f"(target <= {TARGET_FLOOR_RATIO:g}x: ratio to target {ratio / TARGET_FLOOR_RATIO:.2f})"
        )
        ratio_m = t["engine, meandering flow"] / floor
        print(
            f"  engine, 1 thread, meandering flow's grid: {t['engine, meandering flow']:.1f} ns per update = "
            f"{ratio_m:.2f}x the floor (ratio to target {ratio_m / TARGET_FLOOR_RATIO:.2f})"
        )
        print(
            f"  2 threads: update kernel {t['engine, 2 threads']:.1f} ns = {speedup:.2f}x speed-up; whole step "
            f"({live:,} live) {1e3 * s1:.2f} ms -> {1e3 * s2:.2f} ms = {s1 / s2:.2f}x "
            f"(target >= {TARGET_SPEEDUP:g}x: ratios to target {speedup / TARGET_SPEEDUP:.2f}, "
            f"{s1 / s2 / TARGET_SPEEDUP:.2f})"
        )

    print(
        f"  yardstick: NumPy draws a normal in {normal_ns():.1f} ns now ({ISSUE_NORMAL_NS:g} ns when issue 14 was "
        "written); the ratios above are within this run"
    )
    print(f"  {watch.report()}")


if __name__ == "__main__":
    main()
