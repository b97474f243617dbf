"""The distilled planner: the network file, its forward pass, DAgger's labels and resume."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from agents import distill as distill_module
from agents.distill import DistillConfig, distill, fit, fly
from agents.distilled import (
    SHIPPED_DISTILLED,
    DistilledController,
    LearnerFeatures,
    MLPPolicy,
    command_from_offset,
    offset_from_command,
)
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv

TINY = DistillConfig(maneuvers=("waypoint",), iterations=2, episodes=1, hidden=(16,), epochs=3,
                     duration=6.0)  # fmt: skip


def _random_policy(rng, sizes=(5, 7, 9)) -> MLPPolicy:
    weights = [rng.normal(size=(a, b)) for a, b in itertools.pairwise(sizes)]
    return MLPPolicy(
        weights=weights, biases=[rng.normal(size=w.shape[1]) for w in weights],
        x_mean=rng.normal(size=sizes[0]), x_std=rng.uniform(0.5, 2.0, sizes[0]),
        y_mean=rng.normal(size=9), y_std=rng.uniform(0.5, 2.0, 9),
    )  # fmt: skip


def test_the_numpy_forward_pass_is_torchs_and_survives_a_save_and_load(tmp_path):
    import torch

    rng = np.random.default_rng(0)
    policy = _random_policy(rng)
    x = rng.normal(size=(4, 5))
    net = torch.nn.Sequential(
        torch.nn.Linear(5, 7), torch.nn.Tanh(), torch.nn.Linear(7, 9)
    ).double()
    with torch.no_grad():
        for layer, w, b in zip(net[::2], policy.weights, policy.biases, strict=True):
            layer.weight.copy_(torch.tensor(w.T))
            layer.bias.copy_(torch.tensor(b))
        expected = net(torch.tensor((x - policy.x_mean) / policy.x_std)).numpy()
    np.testing.assert_allclose(policy(x), expected * policy.y_std + policy.y_mean, rtol=1e-12)
    policy.record = {"summary": "test"}
    policy.save(tmp_path)
    loaded = MLPPolicy.load(tmp_path)
    np.testing.assert_array_equal(loaded(x), policy(x))  # float64 on disk: exact
    assert loaded.record == {"summary": "test"}


def test_fit_learns_a_linear_map_to_its_noise():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(4000, 6))
    a = rng.normal(size=(6, 9))
    y = x @ a + 0.01 * rng.normal(size=(4000, 9))
    policy = fit(x, y, DistillConfig(hidden=(64,), epochs=60, learning_rate=3e-3), {})
    test = rng.normal(size=(500, 6))
    error = policy(test) - test @ a
    # tanh units fit a linear map over +-3 sigma to a few percent of its 2.4 output std
    assert np.sqrt(np.mean(error**2)) < 0.1 * np.std(test @ a)


def test_bad_policy_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"policy: .*policy.json does not exist"):
        MLPPolicy.load(tmp_path)
    policy = _random_policy(np.random.default_rng(2))
    policy.save(tmp_path)
    meta = json.loads((tmp_path / "policy.json").read_text())
    (tmp_path / "policy.json").write_text(json.dumps({**meta, "format": 99}))
    with pytest.raises(
        ValueError, match=r"policy.json is not a readable policy record .*format 99"
    ):
        MLPPolicy.load(tmp_path)
    (tmp_path / "policy.json").write_text(json.dumps(meta))
    (tmp_path / "policy.npz").write_bytes(b"garbage")
    with pytest.raises(ValueError, match=r"policy.npz is not a readable policy"):
        MLPPolicy.load(tmp_path)
    with pytest.raises(ValueError, match=r"weights\[1\]: shape"):
        MLPPolicy(
            weights=[np.zeros((5, 7)), np.zeros((6, 9))],
            biases=[np.zeros(7), np.zeros(9)],
            x_mean=np.zeros(5),
            x_std=np.ones(5),
            y_mean=np.zeros(9),
            y_std=np.ones(9),
        )
    with pytest.raises(ValueError, match="non-finite"):
        MLPPolicy(
            weights=[np.full((5, 9), np.nan)],
            biases=[np.zeros(9)],
            x_mean=np.zeros(5),
            x_std=np.ones(5),
            y_mean=np.zeros(9),
            y_std=np.ones(9),
        )
    five = tmp_path / "five"
    policy.save(five)
    with pytest.raises(ValueError, match=r"takes 5 features, this environment gives 168"):
        DistilledController(five)


def test_the_offset_and_the_command_are_inverse():
    env = SlungLoadEnv("circle")
    obs, info = env.reset(seed=0)
    offset = np.arange(9.0)
    np.testing.assert_allclose(
        offset_from_command(obs, info["task"], command_from_offset(obs, info["task"], offset)),
        offset, atol=1e-12,
    )  # fmt: skip


def test_without_a_student_the_expert_flies_and_labels_its_own_commands():
    config = DistillConfig(maneuvers=("waypoint",), duration=8.0)
    episode = fly("waypoint", 3, config, None, 1.0, np.random.default_rng(0))
    env = SlungLoadEnv("waypoint", observation_mode="synthetic", duration=8.0)
    expert = make_controller("vi-ddp")
    obs, info = env.reset(seed=3)
    task = info["task"]
    expert.reset(task, obs, info)
    cost, labels = 0.0, []
    while True:
        command = expert.act(obs, info)
        labels.append(offset_from_command(obs, task, command))
        obs, reward, terminated, truncated, info = env.step(command)
        cost -= reward
        if terminated or truncated:
            break
    np.testing.assert_allclose(episode["labels"], np.array(labels), rtol=1e-12, atol=1e-12)
    assert episode["cost"] == pytest.approx(cost, rel=1e-12)
    assert episode["features"].shape == (80, LearnerFeatures(env.observation_space).size)


def test_a_distillation_writes_its_policy_and_resumes_from_its_data(tmp_path, monkeypatch):
    student = distill(TINY, tmp_path, progress=False)
    assert (tmp_path / "data" / "iteration_1.npz").is_file()
    record = json.loads((tmp_path / "policy.json").read_text())["record"]
    assert [it["iteration"] for it in record["iterations"]] == [0, 1]
    controller = DistilledController(tmp_path)
    env = SlungLoadEnv("waypoint", observation_mode="synthetic", duration=2.0)
    obs, info = env.reset(seed=0)
    controller.reset(info["task"], obs, info)
    assert np.all(np.isfinite(controller.act(obs, info)))
    # resumed: the iterations on disk are not flown again (only the validation episodes)
    labelled = []
    real_fly = distill_module.fly
    monkeypatch.setattr(distill_module, "fly", lambda *a, **k: (labelled.append(k.get(
        "label", True)), real_fly(*a, **k))[1])  # fmt: skip
    again = distill(TINY, tmp_path, progress=False)
    assert labelled and not any(labelled)
    np.testing.assert_allclose(again.weights[0], student.weights[0], rtol=1e-6)
    with pytest.raises(ValueError, match=r"config: .*config.json holds another configuration"):
        distill(DistillConfig(**{**TINY.__dict__, "epochs": 4}), tmp_path, progress=False)


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match=r"maneuvers: unknown 'loop'"):
        DistillConfig(maneuvers=("loop",))
    with pytest.raises(ValueError, match=r"episodes, seed: at most 10, 10 and in \[0, 9\]"):
        DistillConfig(seed=12)
    with pytest.raises(ValueError, match=r"epochs: must be an integer >= 1"):
        DistillConfig(epochs=0)


@pytest.mark.skipif(not (SHIPPED_DISTILLED / "policy.npz").exists(), reason="no shipped policy")
def test_the_shipped_distilled_policy_is_registered():
    controller = make_controller("distilled")
    assert controller.describe()["summary"].startswith("DAgger from vi-ddp")
