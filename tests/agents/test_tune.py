"""slung-tune-ppo: Optuna trials on training seeds, a resumable study, the best settings."""

from __future__ import annotations

import json

import optuna
import pytest

from agents import tune
from agents.train import TrainConfig

BASE = TrainConfig(num_envs=2, n_steps=64, batch_size=128, timesteps=192, maneuvers=("hover",),
                   eval_every=10**6, checkpoint_every=10**6, eval_episodes=1)  # fmt: skip


def test_a_trial_draws_every_setting_of_the_space_and_caps_the_minibatch():
    params = {"learning_rate": 1e-4, "log_std_init": -2.0, "n_epochs": 3, "batch_size": 8192,
              "gamma": 0.995, "net_arch": "[64, 64]"}  # fmt: skip
    config = tune.suggest(optuna.trial.FixedTrial(params), BASE)
    assert (config.learning_rate, config.log_std_init, config.n_epochs, config.gamma) == (
        1e-4,
        -2.0,
        3,
        0.995,
    )
    assert config.net_arch == (64, 64)
    assert config.batch_size == 128  # the base's rollout, 2 envs x 64 steps


def test_the_tuning_seeds_are_neither_held_out_nor_the_training_evaluations():
    from agents.compare import HELDOUT_SEEDS
    from agents.train import EVAL_SEED_OFFSET

    tuning = set(range(tune.TUNING_SEED_OFFSET, tune.TUNING_SEED_OFFSET + tune.TUNING_EPISODES))
    assert not tuning & set(HELDOUT_SEEDS)
    assert not tuning & set(range(EVAL_SEED_OFFSET, EVAL_SEED_OFFSET + 100))


@pytest.mark.slow
def test_a_study_runs_resumes_and_writes_the_best_settings(tmp_path, monkeypatch):
    monkeypatch.setattr(tune, "TUNING_EPISODES", 1)
    study = tune.run_study(tmp_path, 2, BASE, progress=False)
    assert len(study.trials) == 2 and study.best_value > 0
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["tuning_cost"] == study.best_value and set(tune.SPACE) <= set(best)
    again = tune.run_study(tmp_path, 2, BASE, progress=False)  # done: no trial runs
    assert len(again.trials) == 2
    # best.json is a config file for slung-train
    fields = {k: v for k, v in best.items() if k in TrainConfig.__dataclass_fields__}
    TrainConfig(**{**fields, "net_arch": tuple(fields["net_arch"])})
