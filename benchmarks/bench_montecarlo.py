"""Benchmark of the Monte Carlo engine: missions per minute for the default scenario.

Run:  python benchmarks/bench_montecarlo.py [--seeds 16] [--workers 1 2]

For each worker count, runs an experiment of ``--seeds`` missions of the default scenario (MSN008r1, as
shipped: 2400 s at most, ending earlier at the rendezvous; no randomisation) through ``run_experiment`` on local
processes into a temporary directory, and prints: missions per minute over the whole run (worker start-up,
journal writes, consolidation, summary and figures included, which is what a user sees), the median wall
time of one mission inside a worker, and the rate the workers alone would sustain (workers x 60 / median).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from bench_plume import machine_description
from plumetrace.montecarlo.executors import default_workers
from plumetrace.montecarlo.experiment import experiment_from_dict
from plumetrace.montecarlo.run import run_experiment
from plumetrace.scenario import DEFAULT_SCENARIO


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=16, help="missions per run (default 16)")
    parser.add_argument(
        "--workers", type=int, nargs="+", default=sorted({1, default_workers()}), help="worker counts to time"
    )
    args = parser.parse_args()
    print(machine_description())
    experiment = experiment_from_dict({"experiment": {"name": "bench", "seeds": args.seeds}})
    print(f"scenario {DEFAULT_SCENARIO}, {args.seeds} missions per run")
    for workers in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            report = run_experiment(experiment, Path(tmp) / "out", workers=workers, progress=False)
            wall = time.perf_counter() - t0
            rows = pq.read_table(Path(tmp) / "out" / "results.parquet").to_pylist()
        per_mission = statistics.median(r["wall_s"] for r in rows)
        sim = statistics.median(r["sim_s"] for r in rows)
        declared = sum(1 for r in rows if r["declared"])
        print(
            f"  {workers} worker{'s' if workers > 1 else ''}: {report.finished} missions in {wall:5.1f} s = "
            f"{60.0 * report.finished / wall:5.1f} missions/min; one mission {per_mission:.2f} s wall for "
            f"{sim:.0f} s simulated (median); workers alone {60.0 * workers / per_mission:5.1f} missions/min; "
            f"{declared} declared, {report.errors} errors"
        )


if __name__ == "__main__":
    main()
