"""The kilometre-scale plume (bundled scenario KM3): real-time factor of the world, and peak memory.

Run:  python benchmarks/bench_km.py [--seconds 300] [--threads 1 2] [--seed 0]

Builds KM3's world as the simulator does (3 km x 3 km meandering ocean, MSN008r1's source, about 1e6 live
filaments after the 27,000 s spin-up in 20 s steps), then flies ``--seconds`` of a mission's world at dt = 1 s:
the plume step, the flow step, and the fluorometer's nine point queries a second along a lawnmower across the
plume at 1.5 m/s, 2 m off the bottom, 100-600 m down-flow of the source. Prints the cost of each part per
simulated second, the real-time factor against the target of 50x, and the peak resident memory of the process.
``--threads``: the kernels' thread counts, taken in turn one simulated second each (default 1 and all that numba
has), so that each count's figures come from the same run and the same plume (which does not depend on them).
"""

from __future__ import annotations

import argparse
import math
import resource
import statistics
import time

from bench_plume import ISSUE_NORMAL_NS, MachineWatch, machine_description, normal_ns
from plumetrace.scenario import load_scenario
from plumetrace.world.scenario import build_world
from plumetrace.world.threads import limit_threads, thread_limit

TARGET = 50.0


def track(t: float, source: tuple[float, float], direction_deg: float) -> tuple[float, float]:
    """A lawnmower at 1.5 m/s: 200 m legs across the mean flow, advancing down-flow from 100 m to 600 m."""
    a = math.radians(direction_deg)
    along_u, cross_u = (math.cos(a), math.sin(a)), (-math.sin(a), math.cos(a))
    leg = 200.0
    s = 1.5 * t
    k, r = divmod(s, leg)
    along = 100.0 + (20.0 * k) % 500.0
    cross = (r if int(k) % 2 == 0 else leg - r) - leg / 2.0
    return (
        source[0] + along * along_u[0] + cross * cross_u[0],
        source[1] + along * along_u[1] + cross * cross_u[1],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0, help="simulated seconds timed after the spin-up")
    parser.add_argument(
        "--threads", type=int, nargs="+", help="kernel thread counts, in turn (default: 1 and all that numba has)"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    counts = args.threads or sorted({1, thread_limit()})
    scenario = load_scenario("KM3")
    print("plumetrace kilometre-scale plume (scenario KM3)")
    print(f"  {machine_description()}; kernel threads, in turn: {', '.join(map(str, counts))}")
    watch = MachineWatch()
    t = time.perf_counter()
    world = build_world(
        scenario.world, scenario.domain, scenario.launch, scenario.launch_heading_deg, args.seed,
        spinup_s=scenario.spinup_s, plume_dt_s=scenario.spinup_dt_s or scenario.plume_dt_s,
    )  # fmt: skip
    spin = time.perf_counter() - t
    plume, flow = world.plume, world.flow
    n0, n1, e0, e1 = plume.domain
    print(
        f"domain {n1 - n0:.0f} m x {e1 - e0:.0f} m, flow grid {flow.grid().v_north.shape}; spin-up "
        f"{scenario.spinup_s:.0f} s in {scenario.spinup_dt_s:g} s steps on {thread_limit()} threads took "
        f"{spin:.1f} s; {plume.n_filaments:,} live filaments"
    )
    direction = float(scenario.world.flow_options.get("mean_direction_deg", 135.0))
    parts = {n: {"plume step": [], "flow step": [], "9 queries": []} for n in counts}
    hits = 0
    steps = round(args.seconds)
    for s in range(steps):
        n = counts[s % len(counts)]
        with limit_threads(n):
            t = time.perf_counter()
            plume.step(1.0)
            t1 = time.perf_counter()
            flow.step(1.0)
            t2 = time.perf_counter()
            for q in range(9):
                north, east = track(s + q / 9.0, plume.source, direction)
                hits += plume.concentration_at(north, east, 2.0) > 0.2
            t3 = time.perf_counter()
        parts[n]["plume step"].append(t1 - t)
        parts[n]["flow step"].append(t2 - t1)
        parts[n]["9 queries"].append(t3 - t2)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    speed = normal_ns()
    factors = {}
    for n, kinds in parts.items():
        per_second = sum(sum(v) for v in kinds.values()) / len(kinds["plume step"])
        factors[n] = 1.0 / per_second
        print(
            f"{n} thread{'s' if n > 1 else ''}: "
            + ", ".join(f"{k} median {1e3 * statistics.median(v):.2f} ms" for k, v in kinds.items())
            + f"; {factors[n]:.1f}x real time (target >= {TARGET:g}x: ratio to target {factors[n] / TARGET:.2f});"
            f" about {factors[n] * speed / ISSUE_NORMAL_NS:.0f}x at the yardstick's speed"
        )
    if len(counts) > 1:
        print(f"  speed-up {max(counts)} threads / 1: {factors[max(counts)] / factors[min(counts)]:.2f}x")
    print(
        f"  {args.seconds:g} s simulated, {plume.n_filaments:,} live filaments at the end; {hits} of {9 * steps} "
        f"queries above 0.2 ppb; peak resident memory {peak_mb:.0f} MB"
    )
    print(f"  yardstick: NumPy draws a normal in {speed:.1f} ns now ({ISSUE_NORMAL_NS:g} ns when issue 14 was written)")
    print(f"  {watch.report()}")


if __name__ == "__main__":
    main()
