"""The Gymnasium environment: the env checker, vectorisation, reproducible resets, the observation, the reward and
its endings, rendering, and the AMP run as a policy reproducing ``simulate``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plumetrace.planner.messages import Nav
from plumetrace.scenario import load_scenario, preset_names
from plumetrace.sim import simulate

gymnasium = pytest.importorskip("gymnasium")
pg = pytest.importorskip("plumetrace.gym")


def test_every_variant_is_registered() -> None:
    ids = pg.environment_ids()
    assert {"plumetrace/PlumeTracing-v0", "plumetrace/PlumeTracingDiscrete-v0"} <= set(ids)
    assert len(ids) == 2 + 2 * len(preset_names())
    assert all(i in gymnasium.registry for i in ids)
    env = gymnasium.make("plumetrace/PlumeTracingDiscrete-MSN010r1-v0")
    assert env.unwrapped.scenario.name == "MSN010r1" and env.action_space == gymnasium.spaces.Discrete(8)


@pytest.mark.parametrize("discrete", [False, True])
def test_the_gymnasium_env_checker_passes(discrete: bool) -> None:
    from gymnasium.utils.env_checker import check_env

    short = load_scenario("MSN008r1").replace(spinup_s=200.0)  # a younger plume: quicker resets
    env_id = "plumetrace/PlumeTracingDiscrete-v0" if discrete else "plumetrace/PlumeTracing-v0"
    check_env(gymnasium.make(env_id, render_mode="rgb_array", scenario=short).unwrapped)


def test_reset_with_a_seed_is_reproducible_and_other_seeds_differ() -> None:
    env = pg.PlumeTracingEnv()
    actions = [np.array([a], dtype=np.float32) for a in (0.1, -0.4, 0.9, 0.0, 0.5)]

    def rollout(seed: int) -> list[np.ndarray]:
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, reward, *_ = env.step(a)
            out += [obs, np.array([reward])]
        return out

    first, again, other = rollout(3), rollout(3), rollout(4)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(first, other, strict=True))


def test_the_observation_is_the_planners_percept_of_the_cycle() -> None:
    env = pg.PlumeTracingEnv(load_scenario("MSN008r1").replace(warm_start=False))  # the planner starts at the start
    obs, info = env.reset(seed=0)
    area = env.scenario.mission.oparea
    nav = [m for m in info["messages"] if isinstance(m, Nav)]
    assert info["t"] == pytest.approx(1.0) and len(nav) == 10  # the hand-over tick and nine more, one cycle
    x, y = area.to_planning(nav[-2].north, nav[-2].east)  # the cycle sees the messages before its time
    assert obs[5] == pytest.approx(x / (0.5 * area.length), abs=1e-6)
    assert obs[6] == pytest.approx(y / (0.5 * area.width), abs=1e-6)
    theta = math.radians(area.heading_to_planning(nav[-2].heading))
    assert (obs[7], obs[8]) == pytest.approx((math.sin(theta), math.cos(theta)), abs=1e-6)
    assert obs[4] == 0.0 or obs[2:4].any()  # no flow estimate yet, or one given with its flag
    assert obs[9] == env.time_limit_s  # no detection yet
    p = env.percept
    assert obs[0] == pytest.approx(p.max_sample) and p.n_samples == 9


def test_a_heading_out_of_the_oparea_hands_back_with_the_whole_time_cost() -> None:
    env = pg.PlumeTracingEnv(discrete=True, n_headings=4, time_limit_s=900.0, time_cost=0.02)
    _, first = env.reset(seed=1)
    out = env.scenario.mission.oparea.axis_bearing_deg + 90.0  # toward +y, across the OpArea's short side
    action = pg.action_of(env, out)
    assert env.heading_of(action) == pytest.approx(90.0 * round(out / 90.0) % 360.0)  # nearest of N, E, S, W
    total, terminated, info = 0.0, False, {}
    while not terminated:
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        assert not truncated
    assert info["declared"] is False and "outside the OpArea" in info["handback_reason"]
    # leaving costs as much as using up the time limit (from the time reset returns at)
    assert total == pytest.approx(-0.02 * (900.0 - first["t"]))


def test_the_time_limit_truncates() -> None:
    env = pg.PlumeTracingEnv(load_scenario("MSN008r1").replace(warm_start=False), time_limit_s=3.0)
    assert env.reset(seed=0)[1]["t"] == pytest.approx(1.0)  # the first cycle, a second after the hand-over
    ends = [env.step(np.array([0.0], dtype=np.float32))[2:4] for _ in range(2)]
    assert ends == [(False, False), (False, True)]  # t = 2 s, then t = 3 s


@pytest.mark.parametrize("warm_start", [True, False])
def test_the_amp_as_a_policy_reproduces_simulate(warm_start: bool) -> None:
    scenario = load_scenario("MSN008r1").replace(warm_start=warm_start)
    run = simulate(scenario, 0)
    cycle = run.metrics.cycles[-1]
    env = pg.PlumeTracingEnv(scenario, time_limit_s=scenario.duration_s)  # never truncated before the run ends
    t_reset = env.reset(seed=0)[1]["t"]
    episode = pg.run_episode(env, pg.PlannerPolicy(env), seed=0)
    assert episode.declared and run.declared
    assert episode.t == pytest.approx(cycle.T_total)  # the declaration after the same Mission-B time
    src = scenario.world.source
    error = math.hypot(run.declaration.north - src[0], run.declaration.east - src[1])
    assert episode.error_m == pytest.approx(error)
    expected = -0.01 * (episode.t - t_reset) + (100.0 if error <= 20.0 else 0.0)  # steps from reset's time
    assert episode.reward == pytest.approx(expected)


def test_make_vec_steps_several_environments() -> None:
    envs = gymnasium.make_vec("plumetrace/PlumeTracing-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=[0, 1])
    assert obs.shape == (2, len(pg.OBSERVATION_NAMES)) and not np.array_equal(obs[0], obs[1])
    obs, reward, terminated, truncated, _ = envs.step(np.zeros((2, 1), dtype=np.float32))
    ticks = -reward / 0.01 * 9.0  # the first step ends at the first cycle after the hand-over: 1 to 9 ticks
    assert obs.shape == (2, 10) and ticks == pytest.approx(np.round(ticks)) and ((ticks >= 1) & (ticks <= 9)).all()
    assert not terminated.any() and not truncated.any()
    envs.close()


def test_render_draws_the_replay_picture() -> None:
    env = pg.PlumeTracingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([0.5], dtype=np.float32))
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    pink = (image[..., 0] > 200) & (image[..., 1] < 200) & (image[..., 2] > 150)  # the dye filaments
    assert pink.sum() > 50 and (image < 250).any()
    assert pg.PlumeTracingEnv().render() is None  # no render mode: nothing drawn


def test_an_unknown_declaration_rule_is_refused_with_the_known_ones() -> None:
    from plumetrace.errors import ConfigError

    with pytest.raises(ConfigError, match=r"declaration_rule.*known: .*amp"):
        pg.PlumeTracingEnv(declaration_rule="moth")
