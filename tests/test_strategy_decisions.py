"""The map strategies still make the decisions recorded before their map code was made faster (issue 25).

``tests/data/strategy_decisions.json.xz`` holds, for a few (preset, seed, strategy) missions flown in closed loop
on commit 103b1ab (before the map's cost was cut), the planner's whole input stream (every nav, chem and flow
message) and every output it made (commands and the declaration). The test feeds the same inputs to a fresh
planner of today's code (a replay: the inputs do not depend on today's outputs) and compares every output:

* the same number and kinds of outputs; behaviors, controls and notes exactly (these are the decisions);
* times, speeds, altitudes and declared positions within 1e-9 (s, m/s, m, m), headings within 1e-9 deg mod 360.

The map's arithmetic may sum the same terms in another order (compiled loops instead of a matrix product) and
build its Gaussians by a recurrence (about 1e-14 relative), so its floats differ in the last bits; they reach the
headings and the declared points at about 1e-11 (deg, m), while any change of decision moves a heading by
degrees.

The amp-bayes cases were recorded with the map's age window of then, 1500 s; the default is now 3000 s (issue 25,
item 2), so they are replayed with ``max_age_s = 1500`` (:data:`RECORDED_WITH`): the map's code must make the
same decisions for the same parameters.

Regenerate only for an intended change of the map strategies' behaviour: ``python tests/test_strategy_decisions.py``.
"""

from __future__ import annotations

import dataclasses
import json
import lzma
import sys
from pathlib import Path
from typing import Any

import pytest

from plumetrace.planner.messages import Chem, Command, Declaration, FlowReading, Nav, Rejected
from plumetrace.planner.strategies.amp_bayes import AmpBayesParams
from plumetrace.registry import make_planner
from plumetrace.scenario import load_scenario
from plumetrace.sim import simulate

GOLDEN = Path(__file__).parent / "data" / "strategy_decisions.json.xz"

#: name -> (preset, seed, strategy, duration_s). Each declares within its duration; the amp-bayes ones fly the
#: fly-by after it, the infotaxis ones take a few dozen move decisions before it.
CASES: dict[str, tuple[str, int, str, float]] = {
    "amp-bayes-MSN008r1-seed0": ("MSN008r1", 0, "amp-bayes", 800.0),
    "amp-bayes-MSN009-seed0": ("MSN009", 0, "amp-bayes", 800.0),
    "amp-bayes-MSN010r3-seed1": ("MSN010r3", 1, "amp-bayes", 800.0),
    "infotaxis-MSN008r1-seed0": ("MSN008r1", 0, "infotaxis", 900.0),
    "infotaxis-MSN007r2-seed1": ("MSN007r2", 1, "infotaxis", 900.0),
}
#: strategy -> its own parameters when the cases were recorded, where today's defaults differ.
RECORDED_WITH: dict[str, Any] = {"amp-bayes": AmpBayesParams(max_age_s=1500.0)}
TOL = 1e-9  # s, m/s, m; deg for headings (mod 360)
KINDS: dict[str, Any] = {c.__name__: c for c in (Nav, Chem, FlowReading, Command, Declaration, Rejected)}
EXACT = {"behavior", "control", "note", "reason"}


def encode(m: Any) -> list[Any]:
    return [type(m).__name__, dataclasses.asdict(m)]


def decode(row: list[Any]) -> Any:
    return KINDS[row[0]](**row[1])


def record(name: str) -> dict[str, Any]:
    """One case flown in closed loop: its planner's inputs and outputs, in order."""
    preset, seed, strategy, duration_s = CASES[name]
    stream: list[Any] = []
    simulate(_recorded_scenario(preset, duration_s, strategy), seed, stream=stream, strategy=strategy)
    inputs = [encode(m) for m in stream if isinstance(m, Nav | Chem | FlowReading)]
    outputs = [encode(m) for m in stream if isinstance(m, Command | Declaration | Rejected)]
    return {"inputs": inputs, "outputs": outputs}


def replay(name: str, inputs: list[Any]) -> list[Any]:
    """Today's planner's outputs for the recorded inputs of one case."""
    preset, _, strategy, duration_s = CASES[name]
    planner = make_planner(_recorded_scenario(preset, duration_s, strategy).mission, strategy)
    return [out for row in inputs for out in planner.handle(decode(row))]


def _recorded_scenario(preset: str, duration_s: float, strategy: str) -> Any:
    """The case's scenario with the strategy's parameters of the recording (:data:`RECORDED_WITH`)."""
    scenario = load_scenario(preset).replace(duration_s=duration_s)
    if strategy not in RECORDED_WITH:
        return scenario
    params = {**scenario.mission.strategy_params, strategy: RECORDED_WITH[strategy]}
    return scenario.replace(mission=dataclasses.replace(scenario.mission, strategy_params=params))


def _golden() -> dict[str, Any]:
    with lzma.open(GOLDEN, "rt", encoding="utf-8") as fh:
        data: dict[str, Any] = json.load(fh)
    return data


def differences(want: Any, got: Any) -> list[str]:
    """What differs between a recorded output and today's, beyond the tolerance (empty when they agree)."""
    if type(want) is not type(got):
        return [f"{type(want).__name__} -> {type(got).__name__}"]
    out = []
    for f in dataclasses.fields(want):
        a, b = getattr(want, f.name), getattr(got, f.name)
        if f.name in EXACT or a is None or b is None:
            same = a == b
        elif f.name == "heading":
            same = abs((b - a + 180.0) % 360.0 - 180.0) <= TOL
        else:
            same = abs(b - a) <= TOL
        if not same:
            out.append(f"{f.name} {a!r} -> {b!r}")
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_map_strategy_makes_the_recorded_decisions(name: str) -> None:
    golden = _golden()[name]
    want = [decode(row) for row in golden["outputs"]]
    got = replay(name, golden["inputs"])
    assert len(got) == len(want), f"{name}: {len(want)} outputs recorded, {len(got)} today"
    for i, (w, g) in enumerate(zip(want, got, strict=True)):
        diff = differences(w, g)
        assert not diff, f"{name}: output {i} at t = {w.t}: {'; '.join(diff)}"


def test_the_cases_cover_declarations_flybys_and_decisions() -> None:
    golden = _golden()
    assert set(golden) == set(CASES)
    for name, case in golden.items():
        assert sum(row[0] == "Declaration" for row in case["outputs"]) == 1, f"{name} should declare once"
    behaviors = {row[1]["behavior"] for case in golden.values() for row in case["outputs"] if row[0] == "Command"}
    assert {"fly_by", "infotaxis", "track_in", "declare_source"} <= behaviors


def test_a_changed_decision_is_caught() -> None:
    """The comparison itself: a heading 1e-6 deg off, a turn across north within tolerance, another behavior."""
    c = Command(10.0, 359.9999999999, 1.5, 2.0, "track_in", "amp")
    assert differences(c, dataclasses.replace(c, heading=1e-11)) == []
    assert differences(c, dataclasses.replace(c, heading=359.9999989999))
    assert differences(c, dataclasses.replace(c, behavior="track_out"))
    assert differences(c, Declaration(10.0, 0.0, 0.0))


def write_golden() -> None:
    out = {}
    for name in CASES:
        out[name] = record(name)
        n = sum(row[0] == "Command" for row in out[name]["outputs"])
        print(name, len(out[name]["inputs"]), "inputs,", n, "commands", file=sys.stderr)
    with lzma.open(GOLDEN, "wt", encoding="utf-8", preset=9) as fh:
        json.dump(out, fh, separators=(",", ":"))


if __name__ == "__main__":
    write_golden()
