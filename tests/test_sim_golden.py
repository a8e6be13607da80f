"""Golden runs: re-simulate recorded (scenario, seed) pairs and require the very same log, bit for bit.

``tests/data/golden/sim_runs.json`` holds, per run, the sha256 of every log column's bytes and of the message stream
between the simulator and the planner, the status, the declaration and the hand-back reason, and the scenario files
the runs were made from (so retuning a preset does not move the golden runs; changing the simulator or the planner
does). Any change of behaviour, in the world or in the planner (a flipped Track-Out sign, a changed Find-Plume
tie-break), changes a digest and fails here.

After an intended change of behaviour, regenerate and review the diff: ``python tests/test_sim_golden.py``.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from plumetrace.log import SIM_COLUMNS
from plumetrace.scenario import Scenario, load_scenario, scenario_from_dict
from plumetrace.sim import SimResult, simulate

GOLDEN = Path(__file__).parent / "data" / "golden" / "sim_runs.json"

#: name -> (preset, scenario-file edits, seed, duration_s). Two declare and reach the rendezvous, one declares and
#: is still going home at the duration, one hands back after a Find-Plume timeout (100 s: the calibrated plume is
#: found within about 140 s), the rest run to the duration; together they fly every AMP behavior.
CASES: dict[str, tuple[str, tuple[tuple[str, str], ...], int, float]] = {
    "MSN008r1-seed0": ("MSN008r1", (), 0, 700.0),
    "MSN008r1-seed1": ("MSN008r1", (), 1, 600.0),
    "MSN007r2-seed0": ("MSN007r2", (), 0, 900.0),
    "MSN007r2-seed1": ("MSN007r2", (), 1, 600.0),
    "MSN009-seed0": ("MSN009", (), 0, 600.0),
    "MSN009-seed1": ("MSN009", (), 1, 600.0),
    "MSN010r1-find-timeout-seed0": ("MSN010r1", (("[planner]", "[planner]\nfind_timeout_s = 100.0"),), 0, 700.0),
}


def column_digest(values: Any) -> str:
    """sha256 (first 16 hex digits) of a log column: float64/bool/int64 bytes, or its strings joined by newlines."""
    arr = np.asarray(values)
    data = "\n".join(arr.tolist()).encode() if arr.dtype.kind in "UO" else np.ascontiguousarray(arr).tobytes()
    return hashlib.sha256(data).hexdigest()[:16]


def digest(result: SimResult, stream: list[Any]) -> dict[str, Any]:
    """What a golden run records of a result and its stream (every message in and out of the planner)."""
    d = result.declaration
    return {
        "stream": hashlib.sha256("\n".join(map(repr, stream)).encode()).hexdigest()[:16],
        "stream_messages": len(stream),
        "status": result.status,
        "message": result.message,
        "rows": len(result.columns["t"]),
        "declaration": None if d is None else [d.t, d.north, d.east],
        "handback_reason": result.handback_reason,
        "counters": result.counters,
        "columns": {name: column_digest(result.columns[name]) for name in SIM_COLUMNS},
    }


def case_scenario(text: str, duration_s: float) -> Scenario:
    return scenario_from_dict(tomllib.loads(text), source="golden", text=text).replace(duration_s=duration_s)


def _golden() -> dict[str, Any]:
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_golden_run_is_reproduced_bit_for_bit(name: str) -> None:
    golden = _golden()
    case = golden["runs"][name]
    stream: list[Any] = []
    scenario = case_scenario(golden["scenarios"][case["scenario"]], case["duration_s"])
    got = digest(simulate(scenario, case["seed"], stream=stream), stream)
    changed = [k for k in case["columns"] if got["columns"][k] != case["columns"][k]]
    assert not changed, f"{name}: columns {changed} differ from {GOLDEN.name} (see this file's docstring)"
    assert {k: got[k] for k in got if k != "columns"} == {k: case[k] for k in got if k != "columns"}


def test_the_golden_runs_cover_every_ending_and_behavior() -> None:
    runs = _golden()["runs"]
    assert set(runs) == set(CASES)
    assert {r["handback_reason"] for r in runs.values()} == {"home reached", "Find-Plume search timed out", None}
    assert {r["status"] for r in runs.values()} == {"rendezvous", "duration"}


def write_golden(simulate: Any = simulate) -> None:
    """Re-simulate every case with ``simulate`` and rewrite the golden file."""
    scenarios: dict[str, str] = {}
    runs: dict[str, Any] = {}
    for name, (preset, edits, seed, duration_s) in CASES.items():
        text = load_scenario(preset).text
        for old, new in edits:
            assert old in text, (preset, old)
            text = text.replace(old, new)
        key = preset if not edits else name.removesuffix(f"-seed{seed}")
        scenarios[key] = text
        stream: list[Any] = []
        result = simulate(case_scenario(text, duration_s), seed, stream=stream)
        runs[name] = {"scenario": key, "seed": seed, "duration_s": duration_s, **digest(result, stream)}
        print(name, result.status, result.handback_reason, file=sys.stderr)
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps({"scenarios": scenarios, "runs": runs}, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    write_golden()
