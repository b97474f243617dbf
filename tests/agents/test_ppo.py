"""The PPO baseline: training CLI (smoke, resume), the controller, bad policy files."""

from __future__ import annotations

import json
from pathlib import Path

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


def test_resume_continues_the_step_count(smoke_run, tmp_path, monkeypatch):
    import os
    import shutil

    run = tmp_path / "resumed"
    shutil.copytree(smoke_run, run)
    before = json.loads((run / "evaluations.json").read_text())
    # a run killed after an evaluation at 1536 but before its checkpoint there (eval-every
    # below checkpoint-every): the resumed run evaluates 1536 again and must not keep both
    stale = {"timesteps": 1536, "cost": {"hover": 12345.0}, "mean_cost": 12345.0,
             "wall_seconds": 1.0}  # fmt: skip
    (run / "evaluations.json").write_text(json.dumps([*before, stale]))
    replaced, real_replace = [], os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (replaced.append(Path(b).name),
                                                     real_replace(a, b))[1])  # fmt: skip
    assert train_main(["--out", str(run), *SMOKE[:1], "2048", *SMOKE[2:]]) == 0
    after = json.loads((run / "evaluations.json").read_text())
    steps = [e["timesteps"] for e in after]
    assert steps[: len(before)] == [e["timesteps"] for e in before]
    assert after[-1]["timesteps"] >= 2048 > before[-1]["timesteps"]
    assert len(steps) == len(set(steps)), steps
    assert 12345.0 not in [e["mean_cost"] for e in after]
    assert {"config.json", "evaluations.json"} <= set(replaced)  # written atomically
    with pytest.raises(ValueError, match=r"config: .*config.json holds a different config"):
        train_main(["--out", str(run), *SMOKE, "--seed", "5"])


def test_a_changed_setting_is_refused_with_the_keys_and_both_values(smoke_run, tmp_path):
    import shutil

    run = tmp_path / "changed"
    shutil.copytree(smoke_run, run)
    with pytest.raises(ValueError) as info:
        train_main(["--out", str(run), *SMOKE, "--seed", "5", "--n-steps", "128"])
    message = str(info.value)
    assert "seed: 0 in the run, 5 now" in message and "n_steps: 256 in the run, 128 now" in message
    assert "only timesteps, vector_backend may change" in message


def test_a_checkpoint_without_its_config_is_refused(smoke_run, tmp_path):
    import shutil

    run = tmp_path / "noconfig"
    shutil.copytree(smoke_run, run)
    (run / "config.json").unlink()
    with pytest.raises(ValueError, match=r"checkpoint.model.zip exists but .*config.json does not"):
        train_main(["--out", str(run), *SMOKE, "--seed", "5"])
    (run / "config.json").write_text('{"seed": ')  # torn
    with pytest.raises(ValueError, match=r"config.json is not valid JSON"):
        train_main(["--out", str(run), *SMOKE])


def test_a_run_stopped_before_its_first_checkpoint_says_it_restarts_from_zero(
    smoke_run, tmp_path, capsys
):
    import shutil

    run = tmp_path / "early"
    shutil.copytree(smoke_run, run)
    shutil.rmtree(run / "checkpoint")
    (run / "evaluations.json").unlink()
    assert train_main(["--out", str(run), *SMOKE[:1], "64", *SMOKE[2:]]) == 0
    assert "no checkpoint yet: starting from step 0" in capsys.readouterr().out


def test_bad_policy_files(tmp_path, smoke_run):
    import shutil

    with pytest.raises(FileNotFoundError, match=r"policy: .*model.zip does not exist"):
        PPOController(tmp_path)
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(FileNotFoundError, match=r"policy: .*config.json does not exist"):
        PPOController(tmp_path)
    (tmp_path / "config.json").write_text('{"algorithm": "td3"}')
    with pytest.raises(ValueError, match=r"config.json: algorithm must be one of \('ppo', 'sac'\)"):
        PPOController(tmp_path)
    (tmp_path / "config.json").write_text('{"algorithm": "ppo", "normalize": false}')
    with pytest.raises(ValueError, match=r"policy: .*model.zip is not a readable PPO policy"):
        PPOController(tmp_path)
    import gymnasium as gym
    from stable_baselines3 import PPO

    other = tmp_path / "other"
    other.mkdir()
    PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, batch_size=64).save(
        str(other / "model.zip")
    )
    (other / "config.json").write_text('{"algorithm": "ppo", "normalize": false}')
    with pytest.raises(ValueError, match=r"trained for observations of shape \(3,\)"):
        PPOController(other)
    # a normalized policy without its statistics is refused (it would act on raw inputs)
    bare = tmp_path / "bare"
    shutil.copytree(smoke_run, bare)
    (bare / "vecnormalize.pkl").unlink()
    with pytest.raises(
        FileNotFoundError, match=r"vecnormalize.pkl does not exist, but .*normalize"
    ):
        PPOController(bare)
    # the algorithm is the config's, not guessed from the archive
    config = json.loads((bare / "config.json").read_text())
    (bare / "config.json").write_text(json.dumps({**config, "algorithm": "sac"}))
    with pytest.raises(ValueError, match=r"model.zip is not a readable SAC policy"):
        PPOController(bare)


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


def test_loading_a_policy_is_said_to_run_its_code(tmp_path, capsys):
    """model.zip and vecnormalize.pkl are unpickled: a policy directory is trusted code."""
    assert "trusted code" in PPOController.__doc__ and "pickle" in PPOController.__doc__
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    (tmp_path / "config.json").write_text('{"algorithm": "ppo"}')
    with pytest.raises(ValueError, match=r"trusted code"):
        PPOController(tmp_path)
    from slung_env.evaluation.cli import main as eval_main

    for cli in (lambda: train_main(["--help"]), lambda: eval_main(["run", "--help"])):
        with pytest.raises(SystemExit):
            cli()
        assert "trust" in capsys.readouterr().out
