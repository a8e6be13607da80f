"""Monte Carlo experiments: the file, the seeds, running on processes and Dask, never losing work, the summary."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import numba
import pyarrow.parquet as pq
import pytest

from plumetrace.cli import main
from plumetrace.errors import ConfigError
from plumetrace.metrics import Cycle, MissionMetrics
from plumetrace.montecarlo import (
    LocalBackend,
    MissionTask,
    load_experiment,
    make_task,
    mission_world,
    run_experiment,
    run_mission,
    wilson_interval,
)
from plumetrace.montecarlo.draws import draw_source, draw_start
from plumetrace.montecarlo.executors import DaskBackend
from plumetrace.montecarlo.report import write_report
from plumetrace.montecarlo.schema import to_table
from plumetrace.montecarlo.stats import mcnemar_exact_p
from plumetrace.montecarlo.worker import result_row
from plumetrace.planner.messages import Declaration

#: A short mission: 150 s after a 300 s spin-up (about 0.1 s of wall time each).
SHORT_SCENARIO = """
[scenario]
name = "{name}"
description = "{description}"
duration_s = {duration}
launch = [76.9, -151.3]
launch_heading_deg = 116.9
spinup_s = 300.0

[oparea]
corners = [[130.0, -46.0], [54.0, -129.0], [-130.0, 46.0], [-54.0, 129.0]]

[mission]
speed = 1.5
altitude = 2.0
start = [49.7, -97.8]
home = [0.0, 0.0]

[world.flow]
kind = "{flow}"
mean_speed = 0.075
mean_direction_deg = 145.5

[world.plume]
source = [43.0, -55.0]
"""

EXPERIMENT = """
[experiment]
name = "small"
seeds = 3
scenarios = ["short.toml"]
success_radius_m = 20.0

[randomize]
source_jitter_m = 10.0
start_jitter_m = 20.0
flow_direction_jitter_deg = 15.0
flow_speed_range = [0.05, 0.10]
meander_range = [0.02, 0.06]

[grid]
lambda_s = [4.5, 8.5]
"""

#: The columns docs/montecarlo.md and DESIGN.md promise.
PROMISED = [
    *("scenario", "seed", "lambda_s", "status", "error_text", "declared", "correct", "false_declaration"),
    *("error_m", "T_F", "T_T", "T_D", "T_total", "D0", "D1", "D2", "D3", "cycles", "sim_s", "wall_s"),
    *("source_north", "source_east", "start_north", "start_east", "flow_direction_deg", "flow_speed"),
    *("meander", "world_seed", "mission_id"),
]


def write_scenario(directory: Path, name: str = "short", duration: float = 150.0, flow: str = "meander", **kw) -> Path:
    path = directory / f"{name}.toml"
    text = SHORT_SCENARIO.format(name=name, duration=duration, flow=flow, description=kw.get("description", ""))
    path.write_text(text, encoding="utf-8")
    return path


def write_experiment(directory: Path, text: str = EXPERIMENT, name: str = "experiment.toml") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    if not (directory / "short.toml").exists():
        write_scenario(directory)
    path = directory / name
    path.write_text(text, encoding="utf-8")
    return path


def rows_of(out: Path) -> list[dict]:
    return pq.read_table(out / "results.parquet").to_pylist()


def without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def journal_ids(out: Path) -> list[str]:
    return [
        json.loads(line)["mission_id"]
        for part in sorted((out / "journal").glob("part-*.jsonl"))
        for line in part.read_text().splitlines()
    ]


def start_run(exp: Path, out: Path) -> subprocess.Popen:
    """``plumetrace montecarlo`` on two workers, as the leader of a new session."""
    cmd = [sys.executable, "-m", "plumetrace", "montecarlo", str(exp), "--out", str(out), "--workers", "2"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def wait_for_parts(out: Path, count: int, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and len(list((out / "journal").glob("part-*.jsonl"))) < count:
        time.sleep(0.02)


# Worker functions for the failure tests: module level, so that worker processes can import them.
def raising_mission(task: MissionTask) -> dict:
    if task.key.seed == 1:
        raise RuntimeError(f"injected failure for seed {task.key.seed}")
    return run_mission(task)


def always_dying_mission(task: MissionTask) -> dict:
    if task.key.seed == 1:
        os._exit(3)  # kills its worker process, every time
    return run_mission(task)


def once_dying_mission(task: MissionTask) -> dict:
    """Seed 2 kills its worker the first time only (a marker file in the directory named by the description)."""
    marker = Path(task.scenario.description) / f"died-{task.mission_id}"
    if task.key.seed == 2 and not marker.exists():
        marker.write_text("x")
        os._exit(3)
    return run_mission(task)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small experiment run through the CLI on two workers."""
    d = tmp_path_factory.mktemp("reference")
    exp = write_experiment(d)
    out = d / "out"
    assert main(["montecarlo", str(exp), "--out", str(out), "--workers", "2"]) == 0
    return exp, out


# -- a small experiment ---------------------------------------------------------------------------------------------
def test_small_experiment_on_two_workers_writes_rows_summary_and_figures(reference) -> None:
    exp, out = reference
    rows = rows_of(out)
    assert len(rows) == 6 and len({r["mission_id"] for r in rows}) == 6
    assert [(r["lambda_s"], r["seed"]) for r in rows] == [(4.5, 0), (4.5, 1), (4.5, 2), (8.5, 0), (8.5, 1), (8.5, 2)]
    assert set(PROMISED) <= set(rows[0])
    assert all(r["status"] == "ok" and r["scenario"] == "short" and r["sim_s"] > 0 for r in rows)
    for r in rows:  # the draws stay within their ranges
        assert math.dist((r["source_north"], r["source_east"]), (43.0, -55.0)) <= 10.0
        assert math.dist((r["start_north"], r["start_east"]), (49.7, -97.8)) <= 20.0
        assert abs((r["flow_direction_deg"] - 145.5 + 180) % 360 - 180) <= 15.0
        assert 0.05 <= r["flow_speed"] <= 0.10 and 0.02 <= r["meander"] <= 0.06
    # common worlds: both points fly the same worlds, seed by seed
    by_seed = {}
    for r in rows:
        by_seed.setdefault(r["seed"], []).append((r["world_seed"], r["source_north"], r["flow_speed"]))
    assert all(a == b for a, b in by_seed.values())
    assert len({w[0][0] for w in by_seed.values()}) == 3
    summary = (out / "summary.md").read_text()
    assert "| lambda_s=4.5 | 3 | 0 |" in summary and "Wilson" in summary
    assert (out / "montecarlo-outcomes.png").stat().st_size > 0 and (out / "montecarlo-lambda_s.png").stat().st_size > 0
    assert json.loads((out / "experiment.json").read_text())["fingerprint"] == load_experiment(exp).fingerprint()


def test_a_rerun_with_everything_finished_runs_nothing_and_adds_nothing(reference, capsys) -> None:
    exp, out = reference
    before = rows_of(out)
    assert main(["montecarlo", str(exp), "--out", str(out)]) == 0
    assert "6 already there, 0 run now" in capsys.readouterr().out
    assert rows_of(out) == before and len(journal_ids(out)) == 6


def test_one_and_two_workers_give_the_same_rows(reference, tmp_path) -> None:
    exp, out = reference
    report = run_experiment(load_experiment(exp), tmp_path / "one", workers=1, progress=False)
    assert report.finished == 6 and report.errors == 0
    assert without_wall(rows_of(tmp_path / "one")) == without_wall(rows_of(out))


def test_a_dask_local_cluster_gives_the_same_rows(reference, tmp_path) -> None:
    distributed = pytest.importorskip("distributed", reason="dask[distributed] is not installed (plumetrace[dask])")
    exp, out = reference
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        backend = DaskBackend(client)
        report = run_experiment(load_experiment(exp), tmp_path / "dask", backend=backend, progress=False)
    assert report.finished == 6 and report.errors == 0
    assert without_wall(rows_of(tmp_path / "dask")) == without_wall(rows_of(out))


# -- never losing work ------------------------------------------------------------------------------------------------
def test_a_killed_run_resumes_without_duplicates(reference, tmp_path) -> None:
    exp_text = EXPERIMENT.replace("seeds = 3", "seeds = 6")
    exp = write_experiment(tmp_path, exp_text)
    out = tmp_path / "out"
    proc = start_run(exp, out)
    try:
        wait_for_parts(out, 3)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the run and its workers, mid-experiment
        proc.wait()
    finished_before = set(journal_ids(out))
    assert 3 <= len(finished_before) < 12, "the kill came too late to test anything"
    assert not (out / "results.parquet").exists()
    report = run_experiment(load_experiment(exp), out, workers=2, progress=False)
    assert report.skipped == len(finished_before) and report.counts.finished == 12 - len(finished_before)
    ids = journal_ids(out)
    assert len(ids) == len(set(ids)) == 12  # nothing twice, nothing missing
    rows = rows_of(out)
    assert len(rows) == 12 and all(r["status"] == "ok" for r in rows)
    # the first six missions are the reference experiment's: the same rows, whichever run finished them
    first = [r for r in rows if r["seed"] < 3]
    assert without_wall(first) == without_wall(rows_of(reference[1]))


def test_an_interrupted_run_keeps_its_rows_and_an_extended_experiment_reuses_them(reference, tmp_path) -> None:
    exp, _ = reference
    out = tmp_path / "out"

    def interrupt(rows):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_experiment(load_experiment(exp), out, workers=2, progress=False, on_rows=interrupt)
    partial = rows_of(out)  # consolidated on the way out
    assert 1 <= len(partial) < 6
    assert "Incomplete" in (out / "summary.md").read_text()
    # more seeds: the same experiment extended, so the directory is accepted and finished missions are kept
    bigger = write_experiment(tmp_path, EXPERIMENT.replace("seeds = 3", "seeds = 4"), "bigger.toml")
    report = run_experiment(load_experiment(bigger), out, workers=2, progress=False)
    assert report.skipped == len(partial) and report.finished == 8
    assert len(journal_ids(out)) == 8


def test_a_mission_that_raises_is_recorded_and_the_rest_finish_then_retry_errors(reference, tmp_path) -> None:
    exp, _ = reference
    out = tmp_path / "out"
    report = run_experiment(
        load_experiment(exp), out, workers=2, progress=False, mission_fn=raising_mission, world_fn=None
    )
    rows = rows_of(out)
    assert report.finished == 6 and report.errors == 2
    failed = [r for r in rows if r["status"] == "error"]
    assert [r["seed"] for r in failed] == [1, 1]
    assert failed[0]["error_text"] == "RuntimeError: injected failure for seed 1"
    assert failed[0]["declared"] is None and failed[0]["world_seed"] is not None  # the draws are still recorded
    assert all(r["status"] == "ok" for r in rows if r["seed"] != 1)
    assert "injected failure" in (out / "summary.md").read_text()
    again = run_experiment(load_experiment(exp), out, workers=2, progress=False, retry_errors=True)
    assert again.skipped == 4 and again.errors == 0
    assert len(rows_of(out)) == 6


ONE_POINT = EXPERIMENT.replace("seeds = 3", "seeds = 4").replace("lambda_s = [4.5, 8.5]", "")


def test_a_worker_that_always_dies_is_retried_once_alone_then_recorded(tmp_path) -> None:
    exp = write_experiment(tmp_path, ONE_POINT)
    report = run_experiment(
        load_experiment(exp), tmp_path / "out", workers=2, progress=False, mission_fn=always_dying_mission
    )
    rows = rows_of(tmp_path / "out")
    assert len(rows) == 4 and report.counts.died_twice == 1
    assert [r["status"] for r in rows] == ["ok", "error", "ok", "ok"]  # the missions in flight with it are innocent
    assert rows[1]["error_text"].startswith("worker process died twice while running this mission")


def test_a_worker_that_dies_once_is_retried_and_its_mission_finishes(tmp_path) -> None:
    markers = tmp_path / "markers"
    markers.mkdir()
    write_scenario(tmp_path, description=str(markers))
    exp = write_experiment(tmp_path, ONE_POINT)
    report = run_experiment(
        load_experiment(exp), tmp_path / "out", workers=2, progress=False, mission_fn=once_dying_mission
    )
    assert report.counts.worker_deaths >= 1 and report.counts.died_twice == 0
    assert [r["status"] for r in rows_of(tmp_path / "out")] == ["ok"] * 4
    assert len(list(markers.iterdir())) == 1


# -- the seeds and the draws ---------------------------------------------------------------------------------------
def test_draws_depend_on_the_mission_only_and_stay_inside(tmp_path) -> None:
    exp = write_experiment(
        tmp_path,
        EXPERIMENT.replace("source_jitter_m = 10.0", "source_jitter_m = 3000.0").replace(
            "start_jitter_m = 20.0", "start_jitter_m = 3000.0"
        ),
    )
    e = load_experiment(exp)
    keys = e.missions()
    forward = [mission_world(e, k)[1] for k in keys]
    backward = [mission_world(e, k)[1] for k in reversed(keys)][::-1]
    assert forward == backward
    scenario = e.scenarios[0]
    area = scenario.mission.oparea
    n0, n1, e0, e1 = scenario.domain
    for d in forward:
        assert area.contains(*area.to_planning(*d.start))
        assert n0 <= d.source[0] <= n1 and e0 <= d.source[1] <= e1
    # every scenario built from the draws is valid (the Mission and the world accept it)
    assert make_task(e, keys[0]).scenario.mission.start == forward[0].start


def test_each_quantity_has_its_own_stream_and_common_worlds_can_be_switched_off(tmp_path) -> None:
    e1 = load_experiment(write_experiment(tmp_path, EXPERIMENT, "a.toml"))
    e2 = load_experiment(write_experiment(tmp_path, EXPERIMENT.replace("source_jitter_m = 10.0", ""), "b.toml"))
    for k1, k2 in zip(e1.missions(), e2.missions(), strict=True):
        d1, d2 = mission_world(e1, k1)[1], mission_world(e2, k2)[1]
        assert d2.source == (43.0, -55.0) and d1.source != d2.source
        assert (d1.start, d1.flow_speed, d1.world_seed) == (d2.start, d2.flow_speed, d2.world_seed)
    e3 = load_experiment(
        write_experiment(tmp_path, EXPERIMENT.replace("[randomize]", "common_worlds = false\n[randomize]"), "c.toml")
    )
    a, b = (mission_world(e3, k)[1] for k in (e3.missions()[0], e3.missions()[3]))  # same seed, other point
    assert a.world_seed != b.world_seed and a.source != b.source


def test_draws_outside_are_redrawn_then_clipped() -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    for _ in range(50):
        n, e = draw_source(rng, (0.0, 0.0), 1e6, (-1.0, 1.0, -1.0, 1.0))
        assert -1.0 <= n <= 1.0 and -1.0 <= e <= 1.0
    from plumetrace.frames import OpArea

    area = OpArea.from_corners([[130.0, -46.0], [54.0, -129.0], [-130.0, 46.0], [-54.0, 129.0]])
    for _ in range(50):
        assert area.contains(*area.to_planning(*draw_start(rng, (0.0, 0.0), 1e6, area)))


# -- rows and statistics -----------------------------------------------------------------------------------------
def _fake_result(error: float | None, frame_offset: tuple[float, float] = (0.0, 0.0)) -> SimpleNamespace:
    cycle = Cycle(0.0, 10.0, 20.0, 50.0, 10.0, 10.0, 30.0, 50.0, 15.0, 20.0, 40.0, 60.0, 4 / 3, 1 / 3, True)
    declaration = None if error is None else Declaration(t=50.0, north=43.0 + error, east=-55.0)
    metrics = MissionMetrics(
        [cycle], None if error is None else (43.0 + error, -55.0), None if error is None else (error, 0.0, error)
    )
    return SimpleNamespace(
        metrics=metrics,
        declaration=declaration,
        status="rendezvous",
        message="",
        handback_reason="home reached",
        sim_s=60.0,
        wall_s=0.1,
        frame_offset=frame_offset,
        confirmed=None,
        columns={
            "control": ["mission_a", "amp", "amp", "amp", "mission_a"],
            "north": [0.0, 0.0, 3.0, 3.0, 9.0],
            "east": [0.0, 0.0, 4.0, 8.0, 9.0],
        },
    )


@pytest.mark.parametrize(
    ("error", "declared", "correct", "false"),
    [(None, False, False, False), (5.0, True, True, False), (20.0, True, True, False), (25.0, True, False, True)],
)
def test_a_row_says_declared_correct_or_false(tmp_path, error, declared, correct, false) -> None:
    e = load_experiment(write_experiment(tmp_path))
    row = result_row(make_task(e, e.missions()[0]), _fake_result(error))  # type: ignore[arg-type]
    assert (row["declared"], row["correct"], row["false_declaration"]) == (declared, correct, false)
    assert (row["T_D"], row["D3"], row["cycles"], row["status"]) == (30.0, 60.0, 1, "ok")
    assert row["distance_m"] == pytest.approx(9.0)  # 5 m + 4 m flown while control = amp
    assert row["strategy"] == "amp"


@pytest.mark.parametrize(("frame", "correct"), [("navigated", True), ("true", False)])
def test_success_is_judged_in_the_chosen_frame(tmp_path, frame, correct) -> None:
    # declared 25 m north of the true source in a frame shifted 12 m north and 5 m east: the planner's own
    # error is hypot(25 - 12, 0 - 5) = 13.93 m, within 20 m; as surveyed, 25 m, beyond it
    text = EXPERIMENT.replace("success_radius_m = 20.0", f'success_radius_m = 20.0\nsuccess_frame = "{frame}"')
    e = load_experiment(write_experiment(tmp_path, text))
    row = result_row(make_task(e, e.missions()[0]), _fake_result(25.0, (12.0, 5.0)))  # type: ignore[arg-type]
    assert row["error_m"] == pytest.approx(25.0)
    assert row["error_nav_m"] == pytest.approx(math.hypot(13.0, 5.0))
    assert (row["frame_offset_north"], row["frame_offset_east"]) == (12.0, 5.0)
    assert (row["correct"], row["false_declaration"]) == (correct, not correct)


def test_a_worker_flies_its_mission_on_one_thread(tmp_path, monkeypatch) -> None:
    """Workers share the cores: inside run_mission the world's kernels may use one thread, and only there."""
    from plumetrace.montecarlo import worker
    from plumetrace.world.threads import thread_limit

    seen = []

    def fake_simulate(scenario, seed):
        seen.append(thread_limit())
        return _fake_result(5.0)

    monkeypatch.setattr(worker, "simulate", fake_simulate)
    e = load_experiment(write_experiment(tmp_path))
    assert run_mission(make_task(e, e.missions()[0]))["status"] == "ok"
    assert seen == [1]
    assert thread_limit() == numba.config.NUMBA_NUM_THREADS


def test_wilson_interval_and_mcnemar() -> None:
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    assert mcnemar_exact_p(0, 0) == 1.0
    assert mcnemar_exact_p(0, 6) == pytest.approx(2 / 64)
    assert mcnemar_exact_p(3, 3) == 1.0


def test_mcnemar_exact_p_past_1023_discordant_pairs():
    # 2.0**n overflows a float from n = 1024 on (a study of 4,480 fleet missions has more discordant pairs)
    assert mcnemar_exact_p(600, 600) == 1.0
    # b = 500, c = 700: 2 P(X <= 500), X ~ Binomial(1200, 1/2), summed in exact fractions (the normal
    # approximation with continuity correction, z = (600 - 500.5) / sqrt(300) = 5.745, gives 9.2e-9 beside it)
    exact = 2 * sum(Fraction(math.comb(1200, i), 2**1200) for i in range(501))
    assert mcnemar_exact_p(500, 700) == pytest.approx(float(exact), rel=1e-12)
    assert 8e-9 < float(exact) < 9.2e-9
    # 2 / 2**1100 is below the smallest float: the division gives 0.0 where 2.0**1100 raised
    assert mcnemar_exact_p(0, 1100) == 0.0


# -- refusals --------------------------------------------------------------------------------------------------------
def _base(**changes: str) -> str:
    text = EXPERIMENT
    for old, new in changes.items():
        text = text.replace(old, new)
    return text


BAD = [
    ("[grid]\nlambda_s = [4.5]\n", "experiment"),
    (_base(**{'name = "small"\n': ""}), "experiment.name"),
    (_base(**{'name = "small"': 'name = ""'}), "experiment.name"),
    (_base(**{"seeds = 3": "seeds = 0"}), "experiment.seeds"),
    (_base(**{"seeds = 3": 'seeds = "ten"'}), "experiment.seeds"),
    (_base(**{"seeds = 3": "seeds = 3\nrepeats = 2"}), "experiment.repeats"),
    (_base() + "\n[extra]\nx = 1\n", "extra"),
    (_base(**{'scenarios = ["short.toml"]': "scenarios = []"}), "experiment.scenarios"),
    (_base(**{'scenarios = ["short.toml"]': 'scenarios = ["nowhere.toml"]'}), "experiment.scenarios[0]"),
    (_base(**{'scenarios = ["short.toml"]': 'scenarios = ["short.toml", "short.toml"]'}), "experiment.scenarios[1]"),
    (_base(**{"success_radius_m = 20.0": "success_radius_m = -1.0"}), "experiment.success_radius_m"),
    (_base(**{"seeds = 3": 'seeds = 3\ndesign = "random"'}), "experiment.design"),
    (_base(**{"seeds = 3": "seeds = 3\nfirst_seed = -1"}), "experiment.first_seed"),
    (_base(**{"source_jitter_m = 10.0": "source_jitter_m = -5.0"}), "randomize.source_jitter_m"),
    (_base(**{"source_jitter_m = 10.0": "source_jiter_m = 5.0"}), "randomize.source_jiter_m"),
    (_base(**{"flow_direction_jitter_deg = 15.0": "flow_direction_jitter_deg = 200.0"}), "randomize.flow_direction"),
    (_base(**{"[0.05, 0.10]": "[0.10, 0.05]"}), "randomize.flow_speed_range"),
    (_base(**{"[0.05, 0.10]": "[0.10]"}), "randomize.flow_speed_range"),
    (_base(**{"[0.05, 0.10]": "[-0.1, 0.05]"}), "randomize.flow_speed_range"),
    (_base(**{'scenarios = ["short.toml"]': 'scenarios = ["uniform.toml"]'}), "randomize.meander_range"),
    (_base(**{"lambda_s = [4.5, 8.5]": "lambda_z = [4.5]"}), "grid.lambda_z"),
    (_base(**{"lambda_s = [4.5, 8.5]": "lambda_s = 4.5"}), "grid.lambda_s"),
    (_base(**{"lambda_s = [4.5, 8.5]": "lambda_s = []"}), "grid.lambda_s"),
    (_base(**{"lambda_s = [4.5, 8.5]": "lambda_s = [4.5, 0.0]"}), "grid.lambda_s[1]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "lambda_s = [4.5, 4.5]"}), "grid.lambda_s[1]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "m_points = [6.5]"}), "grid.m_points[0]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "beta_deg = [95.0]"}), "grid.beta_deg[0]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "d_leaf_m = [20.0, 5.0]"}), "grid.d_leaf_m"),
    (_base(**{"lambda_s = [4.5, 8.5]": "turning_radius_m = [8.0, 20.0]"}), "grid"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.sample_rate_hz = [1.0, 20.0]"}), "grid.fluorometer.sample_rate_hz"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.sample_rate_hz = [0.0]"}), "grid.fluorometer.sample_rate_hz"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.resolution = [-0.01]"}), "grid.fluorometer.resolution"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.resolution = [true]"}), "grid.fluorometer.resolution[0]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.resolution = [0.01, 0.01]"}), "grid.fluorometer.resolution[1]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.resolution = 0.01"}), "grid.fluorometer.resolution"),
    (_base(**{"lambda_s = [4.5, 8.5]": "fluorometer.gain = [1.0]"}), "grid.fluorometer.gain"),
    (_base(**{"lambda_s = [4.5, 8.5]": "amp-bayes.mas = [0.7]"}), "grid.amp-bayes.mas"),
    (_base(**{"lambda_s = [4.5, 8.5]": "amp.mass = [0.7]"}), "grid.amp.mass"),
    (_base(**{"lambda_s = [4.5, 8.5]": "amp-bayes.mass = [0.7, 1.5]"}), "grid.amp-bayes.mass[1]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "amp-bayes.checks = [1.5]"}), "grid.amp-bayes.checks[0]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "amp-bayes.mass = [0.7, 0.7]"}), "grid.amp-bayes.mass[1]"),
    (_base(**{"lambda_s = [4.5, 8.5]": "amp-bayes.mass = 0.7"}), "grid.amp-bayes.mass"),
    ("[experiment\nname = 1", "file"),
]


@pytest.mark.parametrize(("text", "key"), BAD, ids=[f"{i}-{k}" for i, (_, k) in enumerate(BAD)])
def test_a_bad_experiment_file_is_refused_naming_the_key(tmp_path, text, key) -> None:
    write_scenario(tmp_path, "uniform", flow="uniform")
    path = write_experiment(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    assert info.value.key.startswith(key), str(info.value)


def test_the_cross_check_names_the_parameters(tmp_path) -> None:
    path = write_experiment(tmp_path, _base(**{"lambda_s = [4.5, 8.5]": "d_leaf_m = [20.0, 5.0]"}))
    with pytest.raises(ConfigError, match=r"grid.d_leaf_m = 5.0: must be greater than planner.turning_radius_m"):
        load_experiment(path)


def test_the_command_refuses_with_exit_2_before_anything_runs(reference, tmp_path, capsys) -> None:
    exp, out = reference
    bad = write_experiment(tmp_path, _base(**{"lambda_s = [4.5, 8.5]": "lambda_s = [0.0]"}), "bad.toml")
    assert main(["montecarlo", str(bad), "--out", str(tmp_path / "new")]) == 2
    assert "grid.lambda_s[0] = 0.0: must be a finite number in (0, inf) s" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
    with pytest.raises(SystemExit) as refused:  # --workers is checked by the argument parser, as everywhere
        main(["montecarlo", str(exp), "--out", str(tmp_path / "w"), "--workers", "0"])
    assert refused.value.code == 2
    assert not (tmp_path / "w").exists()
    # an --out that holds a different experiment (another success radius), or files that are not one
    other = write_experiment(tmp_path, _base(**{"success_radius_m = 20.0": "success_radius_m = 10.0"}), "other.toml")
    assert main(["montecarlo", str(other), "--out", str(out)]) == 2
    assert "holds a different experiment" in capsys.readouterr().err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "log.parquet").write_text("x")
    assert main(["montecarlo", str(exp), "--out", str(foreign)]) == 2
    assert "not a Monte Carlo experiment" in capsys.readouterr().err
    assert sorted(p.name for p in foreign.iterdir()) == ["log.parquet"]


def test_force_replaces_a_different_experiment(reference, tmp_path) -> None:
    _, out = reference
    target = tmp_path / "out"
    shutil.copytree(out, target)
    other = write_experiment(
        tmp_path, _base(**{"success_radius_m = 20.0": "success_radius_m = 10.0", "seeds = 3": "seeds = 1"}), "o.toml"
    )
    assert main(["montecarlo", str(other), "--out", str(target), "--force", "--workers", "2"]) == 0
    assert len(rows_of(target)) == 2 and len(journal_ids(target)) == 2


def test_a_strategy_s_own_parameter_is_a_grid_key_on_the_same_worlds(tmp_path) -> None:
    from plumetrace.montecarlo.worker import worlds
    from plumetrace.snapshot import world_key

    text = _base(**{"lambda_s = [4.5, 8.5]": 'strategy = ["amp-bayes"]\namp-bayes.mass = [0.6, 0.9]\n'
                    '"amp-bayes.checks" = [0, 2]', "seeds = 3": "seeds = 1"})  # fmt: skip
    e = load_experiment(write_experiment(tmp_path, text))
    assert e.grid["amp-bayes.mass"] == (0.6, 0.9) and e.grid["amp-bayes.checks"] == (0, 2)
    tasks = [make_task(e, k) for k in e.run_order()]
    tables = [t.scenario.mission.strategy_params["amp-bayes"] for t in tasks]
    assert [(p.mass, p.checks) for p in tables] == [(0.6, 0), (0.6, 2), (0.9, 0), (0.9, 2)]
    assert all(p.radius_m == 10.0 for p in tables)  # the rest of the table as the scenario has it (defaults)
    assert all(world_key(t.scenario) == world_key(tasks[0].scenario) for t in tasks)  # one world, four arms
    assert [len(g) for g in worlds(tasks)] == [4]
    rows = [result_row(t, _fake_result(5.0)) for t in tasks]  # type: ignore[arg-type]
    table = to_table(rows, e.grid_keys)
    assert table.column("amp-bayes.checks").type == "int64" and table.column("amp-bayes.mass").type == "double"
    assert table.column("amp-bayes.mass").to_pylist() == [0.6, 0.6, 0.9, 0.9]


def test_an_unknown_grid_key_is_one_short_line_with_a_suggestion(tmp_path) -> None:
    path = write_experiment(tmp_path, _base(**{"lambda_s = [4.5, 8.5]": "lamda_s = [4.5]"}))
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    text = str(info.value)  # every allowed key listed made it over 1,000 characters
    assert "\n" not in text and len(text) - len(str(path)) < 400  # the path's length is the machine's
    assert "did you mean lambda_s?" in text and "fleet.link.FIELD" in text and "STRATEGY.FIELD" in text


def test_an_unreachable_dask_scheduler_is_refused() -> None:
    pytest.importorskip("distributed", reason="dask[distributed] is not installed (plumetrace[dask])")
    with pytest.raises(ConfigError, match="--dask"):
        DaskBackend.connect("tcp://127.0.0.1:1", timeout_s=0.5)


def test_local_backend_refuses_zero_workers() -> None:
    with pytest.raises(ConfigError, match="--workers"):
        LocalBackend(0)


#: The experiment files shipped: examples/ and the studies of validation/.
_EXPERIMENT_FILES = [
    p for d in ("examples", "validation") for p in sorted((Path(__file__).parents[1] / d).glob("*.toml"))
]


@pytest.mark.parametrize("path", _EXPERIMENT_FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_the_shipped_examples_are_valid(path) -> None:
    experiment = load_experiment(path)
    assert experiment.missions()


def test_a_fluorometer_grid_flies_the_same_worlds_with_the_sensor_changed(tmp_path) -> None:
    """``fluorometer.*`` grid keys set the simulated sensor of each point, on the very same randomised worlds."""
    text = _base(**{"lambda_s = [4.5, 8.5]": "fluorometer.sample_rate_hz = [1.0, 9.0]\n"
                                              '"fluorometer.resolution" = [0.0, 0.05]'})  # fmt: skip
    experiment = load_experiment(write_experiment(tmp_path, text))
    assert experiment.grid_keys == ("fluorometer.sample_rate_hz", "fluorometer.resolution")
    worlds = {}
    for key in experiment.missions():
        scenario, draws = mission_world(experiment, key)
        point = key.point.as_dict()
        fluorometer = scenario.world.fluorometer
        assert (fluorometer.sample_rate_hz, fluorometer.resolution) == (
            point["fluorometer.sample_rate_hz"], point["fluorometer.resolution"])  # fmt: skip
        assert fluorometer.noise_relative == experiment.scenarios[0].world.fluorometer.noise_relative
        assert scenario.mission.params == experiment.scenarios[0].mission.params
        worlds.setdefault(key.seed, set()).add((draws.world_seed, draws.source, draws.start))
    assert all(len(w) == 1 for w in worlds.values())  # paired: one world per seed across the 4 points


def test_a_one_at_a_time_fluorometer_study_has_the_scenarios_sensor_as_baseline(tmp_path) -> None:
    text = _base(**{"lambda_s = [4.5, 8.5]": "fluorometer.sample_rate_hz = [1.0, 9.0]",
                    "seeds = 3": 'seeds = 3\ndesign = "one-at-a-time"'})  # fmt: skip
    experiment = load_experiment(write_experiment(tmp_path, text))
    labels = [p.label for p in experiment.points(experiment.scenarios[0])]
    assert labels == ["baseline", "fluorometer.sample_rate_hz=1"]  # the scenario's own 9 Hz is the baseline


def test_the_outcomes_figure_keeps_the_one_at_a_time_labels(tmp_path, monkeypatch) -> None:
    from matplotlib.figure import Figure

    drawn, save = {}, Figure.savefig

    def keep(fig, out, **kw):
        drawn[Path(out).name] = fig
        return save(fig, out, **kw)

    monkeypatch.setattr(Figure, "savefig", keep)
    text = _base(**{"seeds = 3": 'seeds = 1\ndesign = "one-at-a-time"'})
    e = load_experiment(write_experiment(tmp_path, text))
    rows = [result_row(make_task(e, k), _fake_result(5.0)) for k in e.missions()]  # type: ignore[arg-type]
    write_report(tmp_path, e, rows)
    labels = [t.get_text() for t in drawn["montecarlo-outcomes.png"].axes[0].get_yticklabels()]
    assert labels[0] == "baseline" and len(labels) == len({p.label for p in e.points(e.scenarios[0])})


def test_a_fluorometer_study_is_reported_with_its_figure(tmp_path) -> None:
    """Rows of a two-rate study (results faked: the report is under test) go into the table with their grid
    column and get their figure, whose baseline is the scenario's own sensor."""
    text = _base(**{"lambda_s = [4.5, 8.5]": "fluorometer.sample_rate_hz = [1.0, 9.0]", "seeds = 3": "seeds = 1"})
    e = load_experiment(write_experiment(tmp_path, text))
    rows = [result_row(make_task(e, k), _fake_result(5.0)) for k in e.missions()]  # type: ignore[arg-type]
    assert to_table(rows, e.grid_keys).column("fluorometer.sample_rate_hz").to_pylist() == [1.0, 9.0]
    summary, figures = write_report(tmp_path, e, rows)
    assert tmp_path / "montecarlo-fluorometer.sample_rate_hz.png" in figures
    assert "| fluorometer.sample_rate_hz=1 | 1 | 0 |" in summary.read_text()
