"""The one episode loop: its latency rule, and that the env helper, the evaluation runner and
the model-plant loop fly the same episode through it."""

from __future__ import annotations

import numpy as np
import pytest

from slung_env.closed_loop import PlantEpisode, run_closed_loop
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv, run_controller
from slung_env.episode import charged_seconds, check_latency, fly_episode
from slung_env.evaluation.runner import make_env, run_episode
from slung_env.evaluation.study import EpisodeSpec
from slung_env.sim.world import World


def spec(latency) -> EpisodeSpec:
    return EpisodeSpec(
        controller="reference", maneuver="hover", seed=4, observation_mode="synthetic",
        navigation_errors=True, wind_speed=0.0, turbulence="light", planner_dt="default",
        latency=latency, duration=6.0, camera_scale=4,
    )  # fmt: skip


def test_the_latency_rule():
    assert charged_seconds("off", 0.03) is None
    assert charged_seconds("measured", 0.03) == 0.03
    assert charged_seconds(0.05, 0.03) == 0.05
    assert check_latency(0) == 0.0 and check_latency("measured") == "measured"
    for bad in ("on", -0.1, float("nan"), float("inf"), True, None, [0.1]):
        with pytest.raises(ValueError, match=r"latency: must be 'off', 'measured' or a finite"):
            check_latency(bad)


@pytest.mark.parametrize("latency", ["off", 0.05])
def test_the_runner_and_the_env_helper_fly_the_same_episode(latency):
    row, columns, _ = run_episode(spec(latency).to_dict())
    assert not row["failure"], row["error"]
    env = make_env(spec(latency))
    assert env.charge_latency == (latency != "off")
    _, rewards, infos = run_controller(env, make_controller("reference"), seed=4, latency=latency)
    np.testing.assert_array_equal(columns["reward"], rewards)
    charged = [info["compute_time"] for info in infos[1:]]
    assert charged == ([0.0] * len(rewards) if latency == "off" else [0.05] * len(rewards))


def test_a_charged_latency_changes_the_flight_and_off_does_not_charge():
    env = SlungLoadEnv("waypoint", observation_mode="true", duration=8.0, charge_latency=True)
    flown = {}
    for latency in ("off", 0.05):
        _, rewards, _ = run_controller(env, make_controller("reference"), seed=0, latency=latency)
        flown[latency] = np.array(rewards)
    assert len(flown["off"]) == len(flown[0.05]) == env.episode_steps
    assert not np.array_equal(flown["off"], flown[0.05])  # the delay reached the world


def test_callbacks_see_every_sample_and_the_end_is_reported():
    env = SlungLoadEnv("hover", observation_mode="true", duration=2.0)
    seen = []
    end = fly_episode(
        env,
        make_controller("reference"),
        seed=1,
        latency="off",
        on_reset=lambda obs, info: seen.append(("reset", float(obs["time"][0]))),
        on_step=lambda a, c, r, obs, info: seen.append(("step", float(obs["time"][0]))),
    )
    assert end.truncated and not end.terminated and end.steps == env.episode_steps == 20
    assert seen[0] == ("reset", 0.0) and len(seen) == 21
    np.testing.assert_allclose([t for _, t in seen], 0.1 * np.arange(21), atol=1e-9)


def test_the_model_plant_loop_flies_through_the_same_loop():
    env = SlungLoadEnv("hover", observation_mode="true", duration=3.0)
    maneuver, task = env.maneuver, env.task
    trace = run_closed_loop(make_controller("reference"), maneuver, World(), task)
    assert trace.times.shape == (31,) and trace.commands.shape == (30, 9)
    assert trace.compute_time.shape == (30,)
    np.testing.assert_allclose(trace.times, 0.1 * np.arange(31), atol=1e-9)
    with pytest.raises(ValueError, match="the model plant has no latency model"):
        fly_episode(PlantEpisode(World(), maneuver, task), make_controller("reference"))
    with pytest.raises(ValueError, match="duration: must be at least one guidance period"):
        PlantEpisode(World(), maneuver, task, duration=0.01)
