"""Experiments that compare strategies: the ``strategy`` grid key, its column, the per-strategy summary."""

from __future__ import annotations

import pytest

from plumetrace.errors import ConfigError
from plumetrace.montecarlo import load_experiment
from plumetrace.montecarlo.report import strategy_markdown
from plumetrace.montecarlo.run import make_task
from plumetrace.montecarlo.schema import schema
from plumetrace.montecarlo.stats import paired_rates, paired_times
from test_montecarlo import rows_of, write_experiment

GRID = """
[experiment]
name = "strategies"
seeds = 2
scenarios = ["short.toml"]

[grid]
strategy = {strategies}
"""


def test_strategy_is_a_grid_key_and_reaches_the_mission(tmp_path) -> None:
    e = load_experiment(write_experiment(tmp_path, GRID.format(strategies='["amp", "amp-bayes", "surge-cast"]')))
    points = e.points(e.scenarios[0])
    assert [p.label for p in points] == ["strategy=amp", "strategy=amp-bayes", "strategy=surge-cast"]
    tasks = [make_task(e, k) for k in e.missions()]
    assert [t.scenario.mission.strategy for t in tasks] == ["amp"] * 2 + ["amp-bayes"] * 2 + ["surge-cast"] * 2
    assert tasks[0].draws == tasks[2].draws  # common worlds: the strategies fly the same seeds' worlds
    names = schema(e.grid_keys).names
    assert names.count("strategy") == 1 and names[names.index("point") + 1] == "strategy"


@pytest.mark.parametrize(
    ("strategies", "key"),
    [('["amp", "nope"]', "grid.strategy[1]"), ('["amp", "amp"]', "grid.strategy[1]"), ("[]", "grid.strategy")],
)
def test_a_bad_strategy_list_is_refused(tmp_path, strategies, key) -> None:
    with pytest.raises(ConfigError) as info:
        load_experiment(write_experiment(tmp_path, GRID.format(strategies=strategies)))
    assert info.value.key == key


def row(strategy: str, seed: int, declared: bool, t_d: float | None, scenario: str = "short") -> dict:
    return {"scenario": scenario, "seed": seed, "strategy": strategy, "status": "ok", "declared": declared,
            "correct": declared, "false_declaration": False, "T_D": t_d, "T_F": 100.0, "T_T": 50.0,
            "T_total": None if t_d is None else 150.0 + t_d, "distance_m": 1000.0}  # fmt: skip


AMP = [row("amp", 0, True, 400.0), row("amp", 1, True, 300.0), row("amp", 2, False, None), row("amp", 3, True, 100.0)]
BAYES = [row("b", 0, True, 100.0), row("b", 1, True, 200.0), row("b", 2, True, 50.0), row("b", 3, True, 150.0)]


def test_paired_strategy_statistics_hand_values() -> None:
    t = paired_times(AMP, BAYES, "T_D")
    # three worlds where both declared: differences -300, -100, +50
    assert t == {"pairs": 3, "median_diff": -100.0, "faster": 2, "slower": 1, "p": 1.0}
    r = paired_rates(AMP, BAYES, "declared")
    assert (r["pairs"], r["b"], r["c"], r["diff"]) == (4, 1, 0, 0.25)
    other_scenario = [row("b", 0, True, 10.0, scenario="elsewhere")]  # same seed, another world: no pair
    assert paired_times(AMP, other_scenario, "T_D")["pairs"] == 0


def test_the_summary_has_a_strategy_table(tmp_path) -> None:
    e = load_experiment(write_experiment(tmp_path, GRID.format(strategies='["amp", "infotaxis"]')))
    nav_errors = [4.0, 8.0, 30.0, 6.0]  # the navigated-frame errors judged by default; error_m is ignored
    verdicts = [True, False, None, True]  # two checks confirmed of the three flown
    bayes = [
        {**r, "strategy": "infotaxis", "error_nav_m": err, "error_m": 100.0, "confirmed": v}
        for r, err, v in zip(BAYES, nav_errors, verdicts, strict=True)
    ]
    rows = AMP + bayes
    text = "\n".join(strategy_markdown(e, rows))
    assert "## Strategies" in text
    amp_line = next(line for line in text.splitlines() if line.startswith("| amp |"))
    info_line = next(line for line in text.splitlines() if line.startswith("| infotaxis |"))
    assert "75% (30-95)" in amp_line  # 3 of 4 declared, Wilson 95 %
    assert "+25 pp (1+/0-), p = 1" in info_line and "-100 s (2 faster/1 slower), p = 1" in info_line
    assert "7.0 [5.5, 13.5] (4)" in info_line  # median and numpy quartiles of 4, 6, 8, 30
    assert "2 of 3 confirmed" in info_line and "| - |" in amp_line


def test_a_strategy_experiment_runs_and_records_each_missions_strategy(tmp_path) -> None:
    from plumetrace.montecarlo.run import run_experiment

    text = GRID.format(strategies='["amp", "surge-cast"]').replace("seeds = 2", "seeds = 1")
    e = load_experiment(write_experiment(tmp_path, text))
    report = run_experiment(e, tmp_path / "out", workers=1, progress=False)
    assert report.finished == 2 and report.errors == 0
    rows = rows_of(tmp_path / "out")
    assert sorted(r["strategy"] for r in rows) == ["amp", "surge-cast"]
    assert all(r["distance_m"] > 0.0 for r in rows)
    assert "## Strategies" in (tmp_path / "out" / "summary.md").read_text(encoding="utf-8")
