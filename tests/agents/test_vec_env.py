"""GymnasiumVecEnv: SB3's VecEnv conventions as DummyVecEnv keeps them, over a gymnasium
VectorEnv in SAME_STEP mode, and a tiny PPO learning through it as through DummyVecEnv."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv
from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan, VecNormalize

from agents.vec_env import GymnasiumVecEnv
from slung_env.env import SlungLoadEnv
from slung_env.wrappers import learner_env, learner_vector_env

pytestmark = pytest.mark.filterwarnings("ignore:.*precision lowered:UserWarning")

SAME_STEP = AutoresetMode.SAME_STEP
# env 0 is flown into the ground (terminated), envs 1 and 2 end by time (truncated)
ENV_KWARGS = [
    {"maneuver": "hover", "duration": 12.0},
    {"maneuver": ("hover", "waypoint", "circle"), "duration": 5.6},
    {"maneuver": ("circle", "waypoint_smooth"), "duration": 6.3},
]
SCALE = 40.0  # [m]


def _single(kw, render_mode=None):
    return SlungLoadEnv(observation_mode="synthetic", render_mode=render_mode, **kw)


def _adapter(kwargs=ENV_KWARGS, scale=SCALE, **adapter_kwargs):
    batch = SyncVectorEnv([lambda kw=kw: _single(kw) for kw in kwargs], autoreset_mode=SAME_STEP)
    return GymnasiumVecEnv(learner_vector_env(batch, scale), **adapter_kwargs)


def _dummy(kwargs=ENV_KWARGS, scale=SCALE):
    return DummyVecEnv([lambda kw=kw: learner_env(_single(kw), scale) for kw in kwargs])


def _actions(rng, n):
    actions = rng.uniform(-1.0, 1.0, (n, 3)).astype(np.float32)
    actions[0] = (0.0, 0.0, 1.0)  # down: ground contact
    return actions


def test_steps_resets_and_infos_are_dummyvecenvs():
    dummy, adapter = _dummy(), _adapter()
    assert adapter.observation_space == dummy.observation_space
    assert adapter.action_space == dummy.action_space
    assert adapter.num_envs == dummy.num_envs == 3
    for env in (dummy, adapter):
        assert env.seed(3) == [3, 4, 5]
    np.testing.assert_array_equal(adapter.reset(), dummy.reset())
    np.testing.assert_equal(adapter.reset_infos, dummy.reset_infos)
    rng = np.random.default_rng(0)
    seen = {"terminated": 0, "truncated": 0}
    for _ in range(100):
        actions = _actions(rng, 3)
        obs_d, rew_d, done_d, infos_d = dummy.step(actions)
        obs_a, rew_a, done_a, infos_a = adapter.step(actions)
        np.testing.assert_array_equal(obs_a, obs_d)
        np.testing.assert_array_equal(rew_a, rew_d)
        assert rew_a.dtype == rew_d.dtype and done_a.dtype == done_d.dtype == bool
        np.testing.assert_array_equal(done_a, done_d)
        # every key, terminal_observation and TimeLimit.truncated included, nested dicts
        np.testing.assert_equal(infos_a, infos_d)
        np.testing.assert_equal(adapter.reset_infos, dummy.reset_infos)
        for i in np.flatnonzero(done_d):
            truncated = infos_d[i]["TimeLimit.truncated"]
            seen["truncated" if truncated else "terminated"] += 1
            assert infos_a[i]["terminal_observation"].dtype == np.float32
            assert type(infos_a[i]["saturated"]) is type(infos_d[i]["saturated"])
    assert seen["terminated"] >= 1 and seen["truncated"] >= 2
    adapter.close()


class _NoSubEnvs(VectorEnv):
    """A batch without separate sub-envs (like the native one): delegates to a SyncVectorEnv."""

    def __init__(self, inner):
        self._inner = inner
        self.num_envs = inner.num_envs
        self.single_observation_space = inner.single_observation_space
        self.single_action_space = inner.single_action_space
        self.observation_space, self.action_space = inner.observation_space, inner.action_space
        self.metadata = inner.metadata
        self.render_mode = inner.render_mode

    def reset(self, **kwargs):
        return self._inner.reset(**kwargs)

    def step(self, actions):
        return self._inner.step(actions)

    def render(self):
        return self._inner.render()

    def call(self, name, *args, **kwargs):
        return self._inner.call(name, *args, **kwargs)

    def get_attr(self, name):
        return self._inner.get_attr(name)

    def set_attr(self, name, values):
        return self._inner.set_attr(name, values)


def test_seeds_options_attributes_methods_and_render():
    env = _adapter()
    env.seed(11)
    obs = env.reset()
    reference = learner_vector_env(
        SyncVectorEnv([lambda kw=kw: _single(kw) for kw in ENV_KWARGS], autoreset_mode=SAME_STEP),
        SCALE,
    )
    np.testing.assert_array_equal(obs, reference.reset(seed=11)[0])
    assert env._seeds == [None, None, None]  # used once, as SB3's VecEnvs do
    env.set_options({})
    env.reset()  # one dict for all envs is passed on (SlungLoadEnv takes no option keys)
    env.set_options({"unused": 1})
    with pytest.raises(ValueError, match=r"options: unknown key\(s\) \['unused'\]"):
        env.reset()
    env.set_options([{"a": 1}, {}, {}])
    with pytest.raises(ValueError, match="options: a gymnasium VectorEnv takes one options dict"):
        env.reset()
    env.set_options(None)

    assert [t.episode_length for t in env.get_attr("task")] == [12.0, 5.6, 6.3]
    assert env.get_attr("dt", indices=[1]) == [0.1]
    env.set_attr("charge_latency", True, indices=1)
    assert env.get_attr("charge_latency") == [False, True, False]
    env.set_attr("charge_latency", False)
    assert env.get_attr("charge_latency") == [False, False, False]
    assert env.env_method("charge_compute_time", 0.05) == [None, None, None]
    assert env.env_method("charge_compute_time", seconds=0.0, indices=[2]) == [None]
    assert env.get_attr("_compute_time") == [0.05, 0.05, 0.0]
    assert env.env_is_wrapped(Monitor) == [False, False, False]
    assert env.has_attr("task") and not env.has_attr("no_such_attribute")
    assert callable(env.get_attr("reset")[0])  # the method, not called (as DummyVecEnv)
    with pytest.raises(RuntimeError, match="call step_async"):
        env.step_wait()
    with pytest.warns(UserWarning, match="no `render_mode`"):
        assert env.render() is None

    native_like = GymnasiumVecEnv(
        learner_vector_env(
            _NoSubEnvs(
                SyncVectorEnv(
                    [lambda kw=kw: _single(kw, "rgb_array") for kw in ENV_KWARGS[:2]],
                    autoreset_mode=SAME_STEP,
                )
            )
        )
    )
    native_like.reset()
    assert native_like.env_method("charge_compute_time", 0.01) == [None, None]
    native_like.set_attr("charge_latency", True, indices=[1])
    assert native_like.get_attr("charge_latency") == [False, True]
    assert native_like.get_attr("_compute_time", indices=0) == [0.01]
    with pytest.raises(ValueError, match="indices: _NoSubEnvs calls methods on all 2 envs"):
        native_like.env_method("charge_compute_time", 0.01, indices=[1])
    assert native_like.env_is_wrapped(Monitor, indices=[0]) == [False]
    image = native_like.render("rgb_array")
    frame = native_like.get_images()[0]
    assert image.shape == (2 * frame.shape[0], frame.shape[1], 3)


def test_bad_input_and_info_keys():
    batch = SyncVectorEnv([lambda: _single(ENV_KWARGS[1])] * 2)  # NEXT_STEP: SB3 needs SAME_STEP
    with pytest.raises(ValueError, match=r"autoreset_mode'\] must be AutoresetMode.SAME_STEP"):
        GymnasiumVecEnv(learner_vector_env(batch))
    with pytest.raises(ValueError, match=r"env: expected a gymnasium\.vector\.VectorEnv"):
        GymnasiumVecEnv(learner_env(_single(ENV_KWARGS[1])))
    # only SB3's own keys, and the kept ones, when info_keys is given
    env = _adapter(info_keys=("failure",))
    env.reset()
    assert env.reset_infos == [{}, {}, {}]
    rng = np.random.default_rng(0)
    for _ in range(60):
        _, _, dones, infos = env.step(_actions(rng, 3))
        for i, info in enumerate(infos):
            sb3 = {"TimeLimit.truncated"} | ({"terminal_observation"} if dones[i] else set())
            assert set(info) == sb3 | {"failure"}


def test_sb3_vec_check_nan_passes_and_observations_are_in_the_space():
    env = VecCheckNan(_adapter(), raise_exception=True)
    env.seed(0)
    obs = env.reset()
    rng = np.random.default_rng(2)
    for _ in range(10):
        obs, *_ = env.step(_actions(rng, 3))
        assert all(env.observation_space.contains(o) for o in obs)


def _tiny_ppo(venv):
    env = VecNormalize(venv, gamma=0.99)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=32,
        batch_size=32,
        n_epochs=2,
        policy_kwargs={"net_arch": [16]},
        seed=0,
        device="cpu",
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<time> folder in /tmp
    model.learn(total_timesteps=64)
    return model, env


def test_a_tiny_ppo_learns_through_it_with_vecnormalize_as_through_dummyvecenv():
    kwargs = ENV_KWARGS[1:]
    model_a, norm_a = _tiny_ppo(_adapter(kwargs, scale=5.0))
    model_d, norm_d = _tiny_ppo(_dummy(kwargs, scale=5.0))
    assert model_a.num_timesteps == model_d.num_timesteps == 64
    for (name, a), (_, d) in zip(
        model_a.policy.state_dict().items(), model_d.policy.state_dict().items(), strict=True
    ):
        assert torch.equal(a, d), name
    np.testing.assert_array_equal(norm_a.obs_rms.mean, norm_d.obs_rms.mean)
    np.testing.assert_array_equal(norm_a.ret_rms.var, norm_d.ret_rms.var)
