"""slung-train on one batch of envs: the backend switch, and a 2-env run that resumes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from agents.train import TrainConfig, make_env, make_training_env
from agents.train import main as train_main
from slung_env.vector_env import SlungLoadVectorEnv

pytestmark = pytest.mark.filterwarnings("ignore:.*precision lowered:UserWarning")

SYNC = TrainConfig(num_envs=3, vector_backend="sync", maneuvers=("hover", "circle"), batch_size=128)


def test_the_sync_backend_is_the_learner_env_n_times_in_same_step_mode():
    env = make_training_env(SYNC)
    single = make_env(SYNC)()
    assert isinstance(env.unwrapped, SyncVectorEnv) and env.num_envs == 3
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, *single.observation_space.shape) and obs.dtype == np.float32
    # training randomizes the world; evaluation (single envs) does not
    assert env.unwrapped.envs[0].randomization is not None
    assert make_env(SYNC, evaluation=True)().unwrapped.randomization is None


def test_native_is_the_default_batch_and_equals_the_sync_one():
    config = TrainConfig(num_envs=2, maneuvers=("hover", "circle"), batch_size=128)
    assert config.vector_backend == "native"
    native = make_training_env(config)
    sync = make_training_env(
        TrainConfig(
            num_envs=2, maneuvers=("hover", "circle"), vector_backend="sync", batch_size=128
        )
    )
    assert type(native.unwrapped) is SlungLoadVectorEnv
    assert native.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert native.unwrapped.envs[0].randomization is not None
    a, b = native.reset(seed=4)[0], sync.reset(seed=4)[0]
    np.testing.assert_allclose(a, b, rtol=1e-6)
    actions = np.random.default_rng(0).uniform(-1, 1, (30, 2, 3))
    for action in actions:  # float32 observations: equal to their precision
        a, ra, *_ = native.step(action)
        b, rb, *_ = sync.step(action)
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(ra, rb, rtol=1e-9)
    # the native batch does not render frames: the camera mode takes the sync one
    camera = TrainConfig(
        num_envs=2, maneuvers=("hover",), observation_mode="camera", batch_size=128
    )
    assert type(make_training_env(camera).unwrapped) is SyncVectorEnv


def test_bad_backend():
    with pytest.raises(ValueError, match=r"vector_backend: must be one of \('native', 'sync'\)"):
        TrainConfig(vector_backend="subprocess")


def test_a_two_env_run_in_one_process_resumes_and_may_change_the_backend(tmp_path, monkeypatch):
    import tempfile

    from stable_baselines3 import PPO

    scratch = tmp_path / "tmp"  # where SB3's default logger would leave an SB3-<time> folder
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    args = ["--out", str(tmp_path), "--num-envs", "2", "--n-steps", "32", "--maneuvers", "hover"]
    args += ["--eval-every", "10000", "--checkpoint-every", "64"]  # evaluation: test_ppo.py
    assert train_main([*args, "--timesteps", "128", "--vector-backend", "sync"]) == 0
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["num_envs"] == 2 and config["vector_backend"] == "sync"
    del config["vector_backend"]  # as a run from before the field was there
    (tmp_path / "config.json").write_text(json.dumps(config))
    assert train_main([*args, "--timesteps", "256", "--vector-backend", "native"]) == 0
    assert PPO.load(tmp_path / "model.zip", device="cpu").num_timesteps == 256
    assert json.loads((tmp_path / "config.json").read_text())["vector_backend"] == "native"
    assert list(scratch.glob("SB3-*")) == []  # neither the fresh nor the resumed run left one
