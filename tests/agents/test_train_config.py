"""slung-train's settings: hyperparameter flags, a config file, and what is refused."""

from __future__ import annotations

import json
import re

import pytest

from agents import train as train_module
from agents.train import TrainConfig


@pytest.fixture
def captured(monkeypatch):
    seen = []
    monkeypatch.setattr(train_module, "train", lambda config, out, **k: seen.append(config)
                        or out / "model.zip")  # fmt: skip
    return seen


def test_flags_and_a_config_file_set_the_hyperparameters(tmp_path, captured):
    assert train_module.main(["--out", str(tmp_path), "--learning-rate", "1e-4", "--gamma",
                              "0.995", "--net-arch", "64", "32", "--ent-coef", "0.01",
                              "--log-std-init", "-2", "--n-epochs", "3"]) == 0  # fmt: skip
    c = captured[-1]
    assert (c.learning_rate, c.gamma, c.net_arch, c.ent_coef, c.log_std_init, c.n_epochs) == (
        1e-4,
        0.995,
        (64, 32),
        0.01,
        -2.0,
        3,
    )
    assert c.batch_size == TrainConfig.batch_size  # the default fits the default rollout
    path = tmp_path / "settings.json"
    path.write_text(json.dumps({"learning_rate": 5e-5, "batch_size": 1024, "num_envs": 8,
                                "action_base": "reference", "net_arch": [32, 32]}))  # fmt: skip
    assert train_module.main(["--out", str(tmp_path), "--config", str(path),
                              "--learning-rate", "2e-4"]) == 0  # fmt: skip
    c = captured[-1]
    assert c.learning_rate == 2e-4  # the command line overrides the file
    assert (c.batch_size, c.num_envs, c.action_base, c.net_arch) == (1024, 8, "reference",
                                                                      (32, 32))  # fmt: skip
    assert train_module.main(["--out", str(tmp_path), "--num-envs", "2"]) == 0
    assert captured[-1].batch_size == 2 * TrainConfig.n_steps  # capped at the small rollout


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--learning-rate", "0"], r"learning_rate: must be a number in \[1e-07, 1.0\]"),
        (["--gamma", "1.5"], r"gamma: must be a number in \[0.0, 1.0\]"),
        (["--batch-size", "99999"], r"batch_size: must be <= n_steps x num_envs = 16384"),
        (["--net-arch", "0"], r"net_arch: must be layer widths >= 1"),
        (["--n-epochs", "0"], r"n_epochs: must be an integer >= 1"),
    ],
)
def test_bad_settings_are_refused_naming_the_field(tmp_path, captured, capsys, argv, message):
    with pytest.raises(SystemExit):
        train_module.main(["--out", str(tmp_path), *argv])
    assert re.search(message, capsys.readouterr().err)
    assert not captured


def test_a_bad_config_file_is_named(tmp_path, captured, capsys):
    path = tmp_path / "c.json"
    for text, message in (('{"learning_rte": 1}', "unknown field 'learning_rte'"),
                          ("[1, 2]", "must hold a JSON object"),
                          ("{", "is not valid JSON")):  # fmt: skip
        path.write_text(text)
        with pytest.raises(SystemExit):
            train_module.main(["--out", str(tmp_path), "--config", str(path)])
        assert message in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train_module.main(["--out", str(tmp_path), "--config", str(tmp_path / "missing.json")])
    assert "cannot be read" in capsys.readouterr().err


def test_hyperparameters_reach_ppo_and_the_warm_up_freezes_only_the_actor(tmp_path, monkeypatch):
    import torch

    made = []
    real = train_module._algorithm

    def capture(config, env, run):
        model = real(config, env, run)
        actor = [*model.policy.mlp_extractor.policy_net.parameters(),
                 *model.policy.action_net.parameters(), model.policy.log_std]  # fmt: skip
        critic = [*model.policy.mlp_extractor.value_net.parameters(),
                  *model.policy.value_net.parameters()]  # fmt: skip
        made.append((model, [p.detach().clone() for p in actor], actor,
                     [p.detach().clone() for p in critic], critic))  # fmt: skip
        return model

    monkeypatch.setattr(train_module, "_algorithm", capture)
    config = TrainConfig(num_envs=4, n_steps=64, batch_size=128, n_epochs=3, clip_range=0.1,
                         ent_coef=0.01, max_grad_norm=0.7, timesteps=512, maneuvers=("hover",),
                         eval_every=10**6, checkpoint_every=10**6, eval_episodes=1,
                         critic_warmup=512)  # fmt: skip
    train_module.train(config, tmp_path, progress=False, evaluations_on=False)
    model, actor_before, actor, critic_before, critic = made[0]
    assert (model.n_epochs, model.batch_size, model.ent_coef, model.max_grad_norm) == (
        3,
        128,
        0.01,
        0.7,
    )
    assert model.clip_range(1.0) == 0.1
    assert all(torch.equal(a, b) for a, b in zip(actor_before, actor, strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(critic_before, critic, strict=True))
