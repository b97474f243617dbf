"""The PPO baseline: training CLI (smoke, resume), the controller, bad policy files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.ppo_controller import SHIPPED_POLICY, PPOController
from agents.train import main as train_main
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv, run_controller

SMOKE = [
    "--timesteps",
    "1024",
    "--num-envs",
    "1",
    "--n-steps",
    "256",
    "--eval-every",
    "512",
    "--eval-episodes",
    "1",
    "--checkpoint-every",
    "512",
    "--maneuvers",
    "hover",
]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("ppo")
    assert train_main(["--out", str(run), *SMOKE]) == 0
    return run


def test_a_smoke_run_writes_a_policy_that_loads_and_acts(smoke_run):
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "config.json",
        "learning_curve.png",
        "evaluations.json",
    ):
        assert (smoke_run / name).is_file(), name
    controller = PPOController(smoke_run)
    env = SlungLoadEnv("hover", observation_mode="synthetic")
    obs, info = env.reset(seed=0)
    controller.reset(info["task"], obs, info)
    action = controller.act(obs, info)
    assert action.shape == (9,) and np.all(np.isfinite(action))


def test_resume_continues_the_step_count(smoke_run, tmp_path):
    import shutil

    run = tmp_path / "resumed"
    shutil.copytree(smoke_run, run)
    before = json.loads((run / "evaluations.json").read_text())
    assert train_main(["--out", str(run), *SMOKE[:1], "2048", *SMOKE[2:]]) == 0
    after = json.loads((run / "evaluations.json").read_text())
    assert [e["timesteps"] for e in after[: len(before)]] == [e["timesteps"] for e in before]
    assert after[-1]["timesteps"] >= 2048 > before[-1]["timesteps"]
    with pytest.raises(ValueError, match=r"config: .*config.json holds a different config"):
        train_main(["--out", str(run), *SMOKE, "--seed", "5"])


def test_bad_policy_files(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"policy: .*model.zip does not exist"):
        PPOController(tmp_path)
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"policy: .*model.zip is not a readable policy"):
        PPOController(tmp_path)
    import gymnasium as gym
    from stable_baselines3 import PPO

    other = tmp_path / "other"
    other.mkdir()
    PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, batch_size=64).save(
        str(other / "model.zip")
    )
    with pytest.raises(ValueError, match=r"trained for observations of shape \(3,\)"):
        PPOController(other)


@pytest.mark.skipif(not (SHIPPED_POLICY / "model.zip").exists(), reason="no shipped policy")
def test_the_shipped_policy_is_registered_deterministic_and_beats_the_reference():
    env = SlungLoadEnv("hover", observation_mode="synthetic")
    returns = {}
    for name in ("ppo", "reference"):
        _, rewards, _ = run_controller(env, make_controller(name), seed=3)
        returns[name] = sum(rewards)
    _, again, _ = run_controller(env, make_controller("ppo"), seed=3)
    assert sum(again) == returns["ppo"]
    assert returns["ppo"] > returns["reference"]


def test_sac_smoke_run(tmp_path):
    # The CLI also trains SAC (stable-baselines3 makes it cheap); PPO is what ships.
    assert (
        train_main(
            [
                "--out",
                str(tmp_path),
                "--algorithm",
                "sac",
                "--timesteps",
                "300",
                "--num-envs",
                "1",
                "--eval-every",
                "300",
                "--eval-episodes",
                "1",
                "--checkpoint-every",
                "300",
                "--maneuvers",
                "hover",
            ]
        )
        == 0
    )
    controller = PPOController(tmp_path)
    env = SlungLoadEnv("hover", observation_mode="true")
    obs, info = env.reset(seed=0)
    controller.reset(info["task"], obs, info)
    assert np.all(np.isfinite(controller.act(obs, info)))
