"""Issue 9's figures: what the trajectory, replay and Monte Carlo figures draw, and in which order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from plumetrace.plots import masked_track, mean_flow, mission_a_legs, trajectory_figure
from plumetrace.replay import write_replay


def straight_log(rows: int = 40) -> dict:
    """North at 1 m/s; Mission A for rows < 5 and >= 35, track-in from row 10, detections on rows 10-19, a
    declaration from row 30; the true current 0.1 m/s toward east."""
    t = np.arange(rows, dtype=float)
    control = np.array(["mission_a"] * 5 + ["amp"] * 30 + ["mission_a"] * (rows - 35), dtype=object)
    behavior = np.array(["find_plume"] * 10 + ["track_in"] * (rows - 10), dtype=object)
    declared = np.where(t >= 30, 25.0, np.nan)
    return {
        "t": t, "north": t.copy(), "east": np.zeros(rows), "detect": (t >= 10) & (t < 20), "behavior": behavior,
        "control": control, "declared_north": declared, "declared_east": np.where(t >= 30, 0.0, np.nan),
        "current_north": np.zeros(rows), "current_east": np.full(rows, 0.1),
    }  # fmt: skip


def test_mission_a_legs_split_at_the_amp() -> None:
    inbound, amp, back = mission_a_legs(straight_log())
    assert np.flatnonzero(inbound).tolist() == [0, 1, 2, 3, 4]
    assert np.flatnonzero(back).tolist() == [35, 36, 37, 38, 39] and amp.sum() == 30
    only = mission_a_legs({"t": np.arange(3.0)})
    assert only[1].all() and not only[0].any() and not only[2].any()


def _segments(x: np.ndarray, y: np.ndarray) -> list[list[tuple[float, float]]]:
    """The pieces a line through (x, y) is drawn in: runs of points with a finite x."""
    pieces: list[list[tuple[float, float]]] = [[]]
    for a, b in zip(x, y, strict=True):
        if np.isfinite(a):
            pieces[-1].append((float(a), float(b)))
        elif pieces[-1]:
            pieces.append([])
    return [p for p in pieces if p]


def test_a_masked_track_draws_the_pieces_of_the_nan_masked_line_with_one_gap_each() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=200), rng.normal(size=200)
    for sel in (rng.random(200) < 0.3, np.arange(200) >= 150, np.arange(200) < 1, np.ones(200, bool)):
        mx, my = masked_track(x, y, sel)
        assert _segments(mx, my) == _segments(np.where(sel, x, np.nan), y)
        runs = int((sel & ~np.r_[False, sel[:-1]]).sum())
        assert mx.size == sel.sum() + runs - (1 if sel[-1] else 0)  # one gap after every run but a final one


def test_mean_flow_prefers_the_true_current() -> None:
    log = straight_log()
    assert mean_flow(log) == (0.0, pytest.approx(0.1), "true current")
    log = {"t": np.arange(3.0), "flow_north": np.array([np.nan, 0.1, 0.3]), "flow_east": np.array([np.nan, 0.0, 0.0])}
    assert mean_flow(log) == (pytest.approx(0.2), 0.0, "flow estimate")
    assert mean_flow({"t": np.arange(3.0)}) is None


def test_the_trajectory_draws_legs_markers_arrow_and_detections_under_the_track() -> None:
    fig = trajectory_figure(straight_log(), None, source=(30.0, 1.0), home=(0.0, 0.0), rendezvous=(-5.0, 0.0))
    ax = fig.axes[0]
    labels = {line.get_label(): line for line in ax.get_lines()}
    for label in ("Mission A inbound", "Mission A return", "home", "rendezvous", "declared source", "track-in"):
        assert label in labels, label
    assert labels["detection"].get_zorder() < labels["track-in"].get_zorder()
    assert labels["detection"].get_color() != labels["track-in"].get_color()
    texts = [t.get_text() for t in ax.texts]
    assert any("0.10 m/s toward 90 deg" in t for t in texts)
    arrow = next(a for a in ax.texts if a.arrow_patch is not None)
    dx, dy = arrow.xy[0] - arrow.xyann[0], arrow.xy[1] - arrow.xyann[1]
    assert dy == pytest.approx(0.0, abs=1e-12) and dx > 0  # toward east: to the right


@pytest.mark.parametrize("behavior", ["track_in", "a_behavior_with_a_much_longer_name_than_the_amp_uses"])
def test_the_trajectory_legend_lies_beside_the_axes_and_everything_inside_the_figure(behavior: str) -> None:
    log = straight_log()
    log["behavior"] = np.where(log["behavior"] == "track_in", behavior, log["behavior"])
    fig = trajectory_figure(log, None, source=(30.0, 1.0), home=(0.0, 0.0), rendezvous=(-5.0, 0.0), title="a title")
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)  # as saved
    (legend,) = fig.legends
    ax = fig.axes[0]
    box, axes = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
    assert box.x0 > axes.x1 and box.x1 <= fig.bbox.x1  # right of the track, inside the figure
    assert behavior.replace("_", "-") in [t.get_text() for t in legend.get_texts()]
    drawn = ax.get_tightbbox(renderer)  # tick labels, axis labels and title
    assert drawn.x0 >= fig.bbox.x0 and drawn.y0 >= fig.bbox.y0 and drawn.y1 <= fig.bbox.y1
    assert drawn.x1 < box.x0


def test_the_trajectory_of_a_minimal_log_has_one_track() -> None:
    log = {"t": np.arange(5.0), "north": np.arange(5.0), "east": np.zeros(5), "detect": np.zeros(5, bool)}
    labels = [line.get_label() for line in trajectory_figure(log, None).axes[0].get_lines()]
    assert "AMP (no behavior column)" in labels


def test_the_replay_colours_the_track_by_behavior_and_marks_the_declaration(tmp_path: Path) -> None:
    out = tmp_path / "r.gif"
    assert write_replay(straight_log(), out, oparea=None, source=None, meta={}, step_s=39.0, filaments=False) == 2
    im = Image.open(out)
    im.seek(im.n_frames - 1)
    pixels = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)

    def near(rgb: tuple[int, int, int]) -> int:
        return int((np.abs(pixels - rgb).sum(axis=1) < 60).sum())

    assert near((0xD6, 0x27, 0x28)) > 20  # the track-in red (and the red declared circle)
    assert near((0x1F, 0x77, 0xB4)) > 5  # the find-plume blue


def test_the_monte_carlo_axes_carry_units_and_the_legend_clears_the_x_label(tmp_path: Path, monkeypatch) -> None:
    from plumetrace.montecarlo import report

    assert report.PARAMETER_SPECS["lambda_s"].unit == "s"
    figures: list[Figure] = []
    original = Figure.savefig

    def keep(self: Figure, *args, **kwargs) -> None:
        figures.append(self)
        original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    from plumetrace.montecarlo.experiment import load_experiment

    experiment = load_experiment(Path(__file__).parents[1] / "examples" / "quick.toml")
    rows = [
        {"scenario": "MSN008r1", "point": p.label, "seed": s, "status": "ok", "declared": s % 2 == 0,
         "correct": s % 4 == 0, "false_declaration": s % 4 == 2, "T_F": 100.0 + s, "T_T": 50.0, "T_D": 300.0,
         "T_total": 450.0 + s, "lambda_s": p.as_dict()["lambda_s"]}
        for p in experiment.points(experiment.scenarios[0]) for s in range(4)
    ]  # fmt: skip
    report.write_report(tmp_path, experiment, rows)
    outcomes, lambda_fig = figures
    renderer = FigureCanvasAgg(outcomes).get_renderer()
    outcomes.draw(renderer)  # the constrained layout, as saved
    (legend,) = outcomes.legends
    xlabel = outcomes.axes[0].xaxis.label
    assert not legend.get_window_extent(renderer).overlaps(xlabel.get_window_extent(renderer))
    assert [ax.get_xlabel() for ax in lambda_fig.axes] == ["lambda_s [s]", "lambda_s [s]"]
