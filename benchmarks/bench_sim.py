"""Benchmark of a whole simulated mission (one core): real-time factor and peak memory.

Run:  python benchmarks/bench_sim.py [--seeds 5] [--duration 1200]

Flies the default scenario (MSN008r1: meandering flow, full, uncapped 2 g/min plume spun up for 1500 s,
vehicle, 9 Hz fluorometer, ADCP, LBL navigation and the AMP at 1 Hz) for ``--duration`` simulated seconds
(less when Mission A reaches the rendezvous first; each run reports its own length) over ``--seeds`` seeds,
and prints per run and as medians: simulated seconds, wall seconds (building the world and the spin-up
included), real-time factor, live filaments at the end, and the process's peak resident memory.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

from bench_plume import machine_description
from plumetrace.scenario import load_scenario
from plumetrace.sim import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=1200.0, help="simulated seconds per run (default 1200)")
    args = parser.parse_args()
    scenario = load_scenario("MSN008r1").replace(duration_s=args.duration)
    print(machine_description())
    print(
        f"scenario {scenario.name}: duration {args.duration:g} s, plume dt {scenario.plume_dt_s:g} s, "
        f"spin-up {scenario.spinup_s:g} s, domain {scenario.domain}"
    )
    simulate(scenario.replace(duration_s=10.0), 0)  # warm-up: numba kernels loaded from the cache
    factors, walls = [], []
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        r = simulate(scenario, seed)
        wall = time.perf_counter() - t0
        factors.append(r.sim_s / wall)
        walls.append(wall)
        print(
            f"  seed {seed}: {r.sim_s:7.1f} s simulated in {wall:5.2f} s = {r.sim_s / wall:6.0f}x real time; "
            f"{r.columns['n_filaments'][-1]} live filaments; ended: {r.status}"
        )
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(
        f"median: {statistics.median(walls):.2f} s wall, {statistics.median(factors):.0f}x real time; "
        f"peak resident memory {peak_mb:.0f} MB"
    )


if __name__ == "__main__":
    main()
