"""How much of the plume's path the vehicle sees at its altitude, by the dye's age and the distance across it.

For each preset and seed: the scenario's ocean, spun up as a mission's (``Scenario.build_ocean``), is stepped
on for ``--duration`` s in 1 s steps while the flow is recorded at one point (the source, or ``--record-at`` m
down-flow of it along the mean flow). Every ``--every`` s after the record holds the oldest age asked, the
concentration is sampled at the mission's altitude on the path the record gives (the source plus the water's
displacement X(tau) over the last tau s, the path amp-bayes's map assumes) and at ``--across`` m either side of
it; a sample at or above the scenario's detection threshold counts. Prints the share of samples that count, per
age and distance across (docs/strategies.md, "The age window and the trade-off": the dye's rise).

    python validation/dye_rise.py --presets MSN008r1,MSN009,MSN010r2 --seeds 1,2
    python validation/dye_rise.py --presets MSN008r1,MSN009,MSN010r2 --seeds 1,2 --duration 4000 --every 10 \
        --across 0,8,16,24 --ages 100,200,400,600,900,1200,1600,2000,2500,3000
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from paired_arms import fail  # validation/, beside this script

from plumetrace.errors import ConfigError
from plumetrace.scenario import load_scenario, preset_names

AGES_S = "20,50,100,150,200,300,400,600,900"  # the default of --ages, s


def numbers(text: str, key: str, kind: type) -> list:
    try:
        values = [kind(v) for v in text.split(",") if v.strip()]
    except ValueError:
        fail(f"{key} {text!r}: a comma-separated list of {kind.__name__} values is expected")
    if not values:
        fail(f"{key} {text!r}: at least one value is expected")
    return values


def seen(
    preset: str, seed: int, duration_s: int, every_s: int, record_at_m: float, ages: list[int], across: list[float]
):
    """Samples at or above the threshold and samples taken, arrays (ages, distances across)."""
    scenario = load_scenario(preset)
    flow, plume = scenario.build_ocean(seed)
    source = np.asarray(scenario.world.source, dtype=float)
    a = math.radians(scenario.flow_direction_deg)
    where = source + record_at_m * np.array([math.cos(a), math.sin(a)])
    threshold, altitude = scenario.mission.params.threshold, scenario.mission.altitude
    oldest = max(ages)
    record: list[tuple[float, float]] = []
    hits = np.zeros((len(ages), len(across)))
    n = np.zeros_like(hits)
    for t in range(1, duration_s + 1):
        plume.step(1.0)
        flow.step(1.0)
        record.append(flow.velocity_at(float(where[0]), float(where[1])))
        if t <= oldest or t % every_s:
            continue
        v = np.asarray(record[::-1])  # the newest first
        x = np.cumsum(v, axis=0)  # x[k]: the water's displacement over the last k + 1 s
        for i, age in enumerate(ages):
            centre = source + x[age - 1]
            d = v[age - 1] / (np.hypot(*v[age - 1]) or 1.0)
            normal = np.array([-d[1], d[0]])
            for j, off in enumerate(across):
                for side in (1.0,) if off == 0.0 else (1.0, -1.0):
                    p = centre + side * off * normal
                    hits[i, j] += plume.concentration_at(float(p[0]), float(p[1]), altitude) >= threshold
                    n[i, j] += 1
    return hits, n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", default="MSN008r1,MSN009,MSN010r2", help="comma-separated preset names")
    ap.add_argument("--seeds", default="1,2", help="comma-separated world seeds")
    ap.add_argument("--duration", type=int, default=1900, help="seconds stepped after the spin-up (> the oldest age)")
    ap.add_argument("--every", type=int, default=5, help="seconds between two samplings, >= 1")
    ap.add_argument("--record-at", type=float, default=0.0, help="the flow record's distance down-flow, m")
    ap.add_argument("--ages", default=AGES_S, help="dye ages sampled, whole seconds >= 1, comma-separated")
    ap.add_argument("--across", default="0,4,8,16", help="distances across the path, m, comma-separated, >= 0")
    a = ap.parse_args()
    presets = [p.strip() for p in a.presets.split(",") if p.strip()]
    unknown = [p for p in presets if p not in preset_names()]
    if unknown or not presets:
        fail(f"--presets {a.presets!r}: {', '.join(unknown) or 'none given'}; known: {', '.join(preset_names())}")
    seeds = numbers(a.seeds, "--seeds", int)
    ages = numbers(a.ages, "--ages", int)
    if any(v < 1 for v in ages):
        fail(f"--ages {a.ages!r}: ages must be whole seconds >= 1")
    across = numbers(a.across, "--across", float)
    if any(v < 0.0 for v in across):
        fail(f"--across {a.across!r}: distances must be >= 0")
    if a.duration <= max(ages):
        fail(f"--duration {a.duration}: must exceed the oldest age, {max(ages)} s")
    if a.every < 1:
        fail(f"--every {a.every}: must be >= 1 s")
    for preset in presets:
        hits = n = 0.0
        try:
            for seed in seeds:
                h, m = seen(preset, seed, a.duration, a.every, a.record_at, ages, across)
                hits, n = hits + h, n + m
        except ConfigError as exc:
            fail(str(exc))
        print(f"{preset}, seeds {', '.join(map(str, seeds))}: share of samples at or above the threshold")
        print("  age, s  " + " ".join(f"{off:>6g} m" for off in across))
        for i, age in enumerate(ages):
            print(f"  {age:6d}  " + " ".join(f"{hits[i, j] / n[i, j]:8.2f}" for j in range(len(across))))


if __name__ == "__main__":
    main()
