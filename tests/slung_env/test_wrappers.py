"""The learner wrappers: the spec re-make, the batched mappings, and the vector wrappers giving
each env exactly what the single-env `learner_env` gives it, through autoresets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv

import slung_env  # noqa: F401  (registers the ids)
from slung_env.damping import DampingController, DampingGains
from slung_env.env import DomainRandomization, SlungLoadEnv
from slung_env.wrappers import (
    PREVIEW_TIMES,
    VectorLearnerObservation,
    VectorReferenceOffsetAction,
    learner_env,
    learner_observation,
    learner_vector_env,
    offset_command,
    relative_observation,
)

pytestmark = pytest.mark.filterwarnings("ignore:.*precision lowered:UserWarning")

ALL = ("hover", "waypoint", "circle", "waypoint_smooth")
# Per-env keywords: maneuver mixes (a new Task at resets), short episodes (autoresets), envs
# sharing a Task and envs not (the vector wrappers group them); env 2 is flown into the ground.
ENV_KWARGS = [
    {"maneuver": ALL, "duration": 5.6},
    {"maneuver": ("circle", "waypoint_smooth"), "duration": 6.3},
    {"maneuver": "hover", "duration": 12.0},
    {"maneuver": ALL, "duration": 5.6},
    {"maneuver": ("waypoint", "hover"), "duration": 5.2},
    {"maneuver": "hover", "duration": 12.0, "randomization": DomainRandomization((2.5, 6.0))},
]
SCALE = 40.0  # [m] large enough to crash a hover in ~8 s


def _single(kw):
    return SlungLoadEnv(observation_mode="synthetic", **kw)


@pytest.mark.filterwarnings("ignore::UserWarning")  # check_env: infinite bounds, wrappers
def test_check_env_accepts_learner_env_and_it_is_remade_from_its_spec():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(learner_env(SlungLoadEnv(observation_mode="synthetic")), skip_render_check=True)
    sb3_check_env(learner_env(SlungLoadEnv(observation_mode="synthetic")), warn=False)
    # a bare SlungLoadEnv has no spec (gym.make gives one): re-making needs the registered id;
    # check_env re-makes the env from env.spec and compares it, which needs every wrapper's
    # constructor arguments recorded
    env = learner_env(gym.make("SlungLoadHover-v0", observation_mode="synthetic"), scale=3.0)
    check_env(env, skip_render_check=True)
    remade = env.spec.make()
    assert remade.observation_space == env.observation_space
    assert remade.action_space == env.action_space
    assert remade.get_wrapper_attr("scale") == 3.0
    action = np.array([0.3, -0.2, 0.1], dtype=np.float32)
    for e in (env, remade):
        e.reset(seed=4)
    for _ in range(3):
        np.testing.assert_array_equal(env.step(action)[0], remade.step(action)[0])


def test_the_mappings_take_a_batch_and_give_each_row_its_single_result():
    env = SlungLoadEnv(ALL, observation_mode="true")
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    n = 5
    batch = {k: np.stack([v] * n) for k, v in obs.items()}
    batch["time"] = rng.uniform(0.0, 60.0, (n, 1))
    batch["reference_position"] = rng.normal(0.0, 20.0, (n, 4, 3))
    actions = rng.uniform(-1.5, 1.5, (n, 3))
    gains = DampingGains(0.5, 0.5, 0.25)
    for task in env.tasks:
        commands = offset_command(batch, task, actions, 2.0)
        damped = offset_command(batch, task, actions, 2.0, gains)
        relative = relative_observation(batch, task)
        learner = learner_observation(batch, task, actions)
        assert commands.shape == damped.shape == (n, 9)
        for i in range(n):
            row = {k: v[i] for k, v in batch.items()}
            np.testing.assert_array_equal(commands[i], offset_command(row, task, actions[i], 2.0))
            np.testing.assert_array_equal(
                damped[i], offset_command(row, task, actions[i], 2.0, gains)
            )
            for key, value in relative_observation(row, task).items():
                np.testing.assert_array_equal(relative[key][i], value)
            for key, value in learner_observation(row, task, actions[i]).items():
                np.testing.assert_array_equal(learner[key][i], value)
    with pytest.raises(ValueError, match=r"action: expected 3 finite numbers in \[-1, 1\] per env"):
        offset_command(batch, env.task, actions[:, :2])
    with pytest.raises(ValueError, match="action: expected 3 finite"):
        offset_command(obs, env.task, [np.nan, 0.0, 0.0])


class _CountingTask:
    """A Task that counts its reference look-ups (equal when the Tasks are)."""

    calls = 0

    def __init__(self, task):
        self.task = task
        self.episode_length = task.episode_length

    def vehicle_reference(self, t):
        _CountingTask.calls += 1
        return self.task.vehicle_reference(t)

    def __eq__(self, other):
        return isinstance(other, _CountingTask) and self.task == other.task

    __hash__ = None


class _FixedTimes(VectorEnv):
    """A stand-in batch: given tasks and observation times; records the commands it gets."""

    def __init__(self, tasks, times):
        self.num_envs = len(tasks)
        self.tasks, self.times = tuple(tasks), np.asarray(times, dtype=np.float64)[:, None]
        self.single_observation_space = SlungLoadEnv("hover").observation_space
        self.single_action_space = SlungLoadEnv("hover").action_space
        self.metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}
        self.commands = None

    def get_attr(self, name):
        assert name == "task"
        return self.tasks

    def _obs(self):
        obs = self.single_observation_space.sample()
        obs = {k: np.stack([v] * self.num_envs) for k, v in obs.items()}
        return obs | {"time": self.times}

    def reset(self, *, seed=None, options=None):
        return self._obs(), {}

    def step(self, actions):
        self.commands = actions
        no = np.zeros(self.num_envs, dtype=bool)
        return self._obs(), np.zeros(self.num_envs), no, no, {}


def test_the_vector_action_groups_envs_by_task_one_reference_call_per_task():
    tasks = SlungLoadEnv(ALL, observation_mode="true").tasks
    # separate but equal Task objects, as separate envs hold them
    chosen = [0, 2, 2, 1, 3, 2, 0, 3]
    env_tasks = [_CountingTask(SlungLoadEnv(ALL, observation_mode="true").tasks[k]) for k in chosen]
    times = np.linspace(3.0, 40.0, len(chosen))
    batch = _FixedTimes(env_tasks, times)
    env = VectorReferenceOffsetAction(batch, scale=2.0)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (len(chosen), 3))
    _CountingTask.calls = 0
    env.step(actions)
    assert _CountingTask.calls == len(set(chosen))
    for i, k in enumerate(chosen):
        expected = offset_command({"time": times[i : i + 1]}, tasks[k], actions[i], 2.0)
        np.testing.assert_array_equal(batch.commands[i], expected)
    one = VectorReferenceOffsetAction(_FixedTimes(env_tasks[:1] * 3, times[:3]))
    one.reset()
    _CountingTask.calls = 0
    one.step(actions[:3])
    assert _CountingTask.calls == 1


def test_the_learner_observation_previews_the_planners_horizon_and_keeps_the_last_action():
    env = learner_env(SlungLoadEnv("circle", observation_mode="synthetic"), damping=None)
    learner = env.env.env  # under FlattenObservation and DtypeObservation
    space = learner.observation_space
    obs, _ = env.reset(seed=3)
    d = gym.spaces.unflatten(space, obs.astype(np.float64))
    np.testing.assert_array_equal(d["previous_action"], 0.0)
    np.testing.assert_allclose(d["preview_position"][0], 0.0, atol=1e-5)  # relative, now
    for _ in range(12):
        action = np.array([0.4, -2.0, 0.1], dtype=np.float32)
        obs, *_ = env.step(action)
    d = gym.spaces.unflatten(space, obs.astype(np.float64))
    np.testing.assert_allclose(d["previous_action"], [0.4, -1.0, 0.1], rtol=1e-6)  # clipped
    task = env.unwrapped.task
    t = 12 * 0.1  # [s] twelve steps of 0.1 s
    assert d["time"][0] * task.episode_length == pytest.approx(t)
    ref = task.load_reference(t + PREVIEW_TIMES)
    assert PREVIEW_TIMES[-1] == 12.0  # the planners' horizon: 120 knots of 0.1 s
    now = task.load_reference(t).position
    np.testing.assert_allclose(d["preview_position"], ref.position - now, atol=1e-4)
    np.testing.assert_allclose(d["preview_acceleration"], ref.acceleration, atol=1e-6)
    obs, _ = env.reset(seed=4)
    d = gym.spaces.unflatten(space, obs.astype(np.float64))
    np.testing.assert_array_equal(d["previous_action"], 0.0)


def test_a_zero_residual_on_the_damping_base_is_the_damping_law():
    gains = DampingGains(0.5, 0.5, 0.25)
    env = SlungLoadEnv("waypoint", observation_mode="synthetic")
    wrapped = learner_env(SlungLoadEnv("waypoint", observation_mode="synthetic"), damping=gains)
    law = DampingController(*gains.as_tuple())
    obs, info = env.reset(seed=2)
    wrapped.reset(seed=2)
    law.reset(env.task, obs, info)
    for _ in range(60):
        obs, reward, *_, info = env.step(law.act(obs, info))
        _, reward_wrapped, *_ = wrapped.step(np.zeros(3, dtype=np.float32))
        assert reward_wrapped == reward  # the same commands flown, bit for bit
    with pytest.raises(ValueError, match="velocity_gain: must be a finite number"):
        learner_env(SlungLoadEnv("hover"), damping={"position_gain": 0.5, "velocity_gain": -1})


@pytest.mark.parametrize("damping", [None, DampingGains(0.5, 0.5, 0.25)], ids=["reference", "law"])
@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP])
def test_vector_wrappers_give_each_env_what_learner_env_gives_it_through_autoresets(mode, damping):
    singles = SyncVectorEnv(
        [lambda kw=kw: learner_env(_single(kw), SCALE, damping) for kw in ENV_KWARGS],
        autoreset_mode=mode,
    )
    batch = SyncVectorEnv([lambda kw=kw: _single(kw) for kw in ENV_KWARGS], autoreset_mode=mode)
    vector = learner_vector_env(batch, SCALE, damping)
    assert vector.single_observation_space == singles.single_observation_space
    assert vector.single_action_space == singles.single_action_space
    assert vector.observation_space == singles.observation_space
    assert vector.action_space == singles.action_space

    def same(a, b):  # equal to round-off (today: bit for bit)
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)

    obs_s, _ = singles.reset(seed=7)
    obs_v, _ = vector.reset(seed=7)
    same(obs_v, obs_s)
    assert obs_v.dtype == np.float32
    rng = np.random.default_rng(0)
    ends, distinct_tasks = {"terminated": 0, "truncated": 0, "final_obs": 0}, set()
    for _ in range(150):
        actions = rng.uniform(-1.0, 1.0, (len(ENV_KWARGS), 3)).astype(np.float32)
        actions[2] = (0.0, 0.0, 1.0)  # down: ground contact
        obs_s, rew_s, term_s, trunc_s, info_s = singles.step(actions)
        obs_v, rew_v, term_v, trunc_v, info_v = vector.step(actions)
        same(obs_v, obs_s)
        np.testing.assert_allclose(rew_v, rew_s, rtol=1e-9)
        np.testing.assert_array_equal(term_v, term_s)
        np.testing.assert_array_equal(trunc_v, trunc_s)
        assert ("final_obs" in info_v) == ("final_obs" in info_s)
        if "final_obs" in info_s:
            np.testing.assert_array_equal(info_v["_final_obs"], info_s["_final_obs"])
            for i in np.flatnonzero(info_s["_final_obs"]):
                same(info_v["final_obs"][i], info_s["final_obs"][i])
                assert info_v["final_obs"][i].dtype == np.float32
                ends["final_obs"] += 1
        ends["terminated"] += int(term_s.sum())
        ends["truncated"] += int(trunc_s.sum())
        distinct_tasks.add(len(set(batch.get_attr("task"))))
    assert ends["terminated"] >= 1 and ends["truncated"] >= 6
    same_step = mode is AutoresetMode.SAME_STEP
    assert ends["final_obs"] == (ends["terminated"] + ends["truncated"] if same_step else 0)
    assert len(distinct_tasks) > 1  # the tasks the envs share change with the resets


def test_vector_wrappers_refuse_bad_input():
    batch = SyncVectorEnv([lambda: _single({"maneuver": "hover"})] * 2)
    with pytest.raises(ValueError, match=r"scale: must be a finite number > 0"):
        VectorReferenceOffsetAction(batch, scale=0.0)
    env = VectorReferenceOffsetAction(batch)
    with pytest.raises(RuntimeError, match=r"call reset\(\) first"):
        env.step(np.zeros((2, 3)))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected finite numbers in \[-1, 1\] of shape"):
        env.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"actions: expected finite numbers"):
        env.step(np.array([[0.0, 0.0, np.nan], [0.0, 0.0, 0.0]]))
    boxes = gym.make_vec("Pendulum-v1", num_envs=2, vectorization_mode="sync")
    with pytest.raises(ValueError, match="env: expected a Dict single_observation_space"):
        VectorLearnerObservation(boxes)


def test_the_wind_estimate_reaches_learners_only_when_asked():
    def make():
        return SlungLoadEnv("hover", observation_mode="synthetic", wind_speed=5.0, duration=3.0)

    plain, windy = learner_env(make()), learner_env(make(), wind_estimate=True)
    # the shipped policies' input size is fixed: the key is opt-in
    assert windy.observation_space.shape[0] == plain.observation_space.shape[0] + 3
    a, _ = plain.reset(seed=4)
    b, _ = windy.reset(seed=4)
    for _ in range(20):
        a, *_ = plain.step(np.zeros(3))
        b, *_ = windy.step(np.zeros(3))
    # Flatten orders the keys by name: "wind_estimate" is the last entry
    np.testing.assert_array_equal(b[:-3], a)
    raw = (
        windy.unwrapped._last_observation if hasattr(windy.unwrapped, "_last_observation") else None
    )
    assert raw is None or np.allclose(b[-3:], raw["wind_estimate"])
    assert np.linalg.norm(b[-3:-1]) > 1.0  # the estimate has picked the 5 m/s wind up after 2 s
    batch = learner_vector_env(SyncVectorEnv([make] * 2), wind_estimate=True)
    assert batch.single_observation_space.shape == windy.observation_space.shape
