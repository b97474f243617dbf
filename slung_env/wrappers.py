"""Wrappers for learners: a normalized low-dimensional action and a flat float32 observation.

`ReferenceOffsetAction`: the agent's action a in [-1, 1]^3 shifts the vehicle's reference
position by `scale` a: the command is [p_ref + scale a, v_ref, a_ref] of the maneuver's
vehicle reference now. With a = 0 the agent is the reference follower (Sec. 7.1) and the
flight controller's position loop keeps it stable; the agent learns the corrections that damp
the swing. scale [m] defaults to 5 m (E: a third of the line's length, enough to lead a swing
of several metres without asking the flight controller for more than its limits).

`RelativeObservation`: positions relative to the load reference now (the vehicle, the load
and the look-ahead reference points), so the task looks the same wherever it is flown; the
time becomes the fraction of the episode elapsed.

`learner_env(env)`: ReferenceOffsetAction + RelativeObservation + FlattenObservation + float32,
what stable-baselines3 accepts; combine with its VecNormalize for observation/reward
normalization.

`learner_vector_env(envs)`: the same two mappings for a `gymnasium.vector.VectorEnv` of
SlungLoadEnvs (`VectorReferenceOffsetAction`, `VectorLearnerObservation`), computed for all N
envs at once (one call per distinct Task); env i gets exactly what `learner_env` gives it,
through autoresets in every mode (`info["final_obs"]` of SAME_STEP is mapped with the task of
the episode it ends). The mapping functions (`offset_command`, `relative_observation`) are
shared by the single-env wrappers, the vector wrappers and `agents.ppo_controller`; they take
any leading batch shape.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers import DtypeObservation, FlattenObservation

OFFSET_SCALE = 5.0  # [m]
_POSITIONS = ("vehicle_position", "load_position")  # made relative to the load reference now


# -- the mappings (one implementation each; any leading batch shape) ---------------------------


def offset_command(obs, task, action, scale: float = OFFSET_SCALE) -> np.ndarray:
    """The command (..., 9) [m, m/s, m/s^2] for normalized offsets `action` (..., 3) in [-1, 1].

    obs["time"] (..., 1) [s] is where the vehicle reference of `task` (one Task for the whole
    batch) is read; the offset is `scale` [m] times the clipped action. Without a batch axis:
    obs["time"] (1,), action (3,) -> (9,).
    """
    t = np.asarray(obs["time"], dtype=np.float64)[..., 0]
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (*t.shape, 3) or not np.all(np.isfinite(a)):
        if not t.shape:
            raise ValueError(f"action: expected 3 finite numbers in [-1, 1], got {action!r}")
        got = f"shape {a.shape}" if a.shape != (*t.shape, 3) else "a non-finite entry"
        raise ValueError(
            f"action: expected 3 finite numbers in [-1, 1] per env, shape {(*t.shape, 3)}; "
            f"got {got}"
        )
    ref = task.vehicle_reference(t)
    position = ref.position + scale * np.clip(a, -1.0, 1.0)
    return np.concatenate([position, ref.velocity, ref.acceleration], axis=-1).astype(np.float64)


def relative_observation(obs, task) -> dict:
    """The observation dict with positions relative to the load reference now [m] and the time
    as the fraction of `task`'s episode; entries keep their leading batch shape."""
    return _relative(obs, task.episode_length)


def _relative(obs, episode_length) -> dict:
    """`relative_observation` with the episode length [s]: a float, or (N, 1) for a batch."""
    out = dict(obs)
    origin = obs["reference_position"][..., 0, :]
    for key in _POSITIONS:
        out[key] = obs[key] - origin
    out["reference_position"] = obs["reference_position"] - origin[..., None, :]
    out["time"] = obs["time"] / episode_length
    return out


def relative_observation_space(space: spaces.Dict) -> spaces.Dict:
    """The env's observation Dict with the time as a fraction of the episode, Box(0, inf)."""
    spaces_ = dict(space.spaces)
    spaces_["time"] = spaces.Box(0.0, np.inf, (1,), np.float64)
    return spaces.Dict(spaces_)


def flat_float32_space(space: spaces.Dict) -> spaces.Box:
    """What FlattenObservation + DtypeObservation(float32) make of the Dict `space`."""
    flat = spaces.flatten_space(space)
    low, high = flat.low.astype(np.float32), flat.high.astype(np.float32)
    return spaces.Box(low, high, flat.shape, np.float32)


def _flatten_batch(space: spaces.Dict, obs: dict, n: int) -> np.ndarray:
    """`spaces.flatten(space, obs_i)` for each of n envs at once: (n, flatdim) float32."""
    parts = [np.asarray(obs[key], dtype=s.dtype).reshape(n, -1) for key, s in space.spaces.items()]
    return np.concatenate(parts, axis=1).astype(np.float32)


# -- single-env wrappers -------------------------------------------------------------------------


def _checked_scale(scale: float) -> float:
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale: must be a finite number > 0 [m], got {scale!r}")
    return float(scale)


class ReferenceOffsetAction(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """Action Box(-1, 1, (3,), float32) -> the (9,) trajectory command; see the module doc."""

    def __init__(self, env: gym.Env, scale: float = OFFSET_SCALE) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, scale=scale)
        gym.ActionWrapper.__init__(self, env)
        self.scale = _checked_scale(scale)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self._obs: dict[str, np.ndarray] | None = None

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        self._obs = obs
        return obs, reward, terminated, truncated, info

    def action(self, action) -> np.ndarray:
        if self._obs is None:
            raise RuntimeError("step: call reset() first")
        return offset_command(self._obs, self.env.unwrapped.task, action, self.scale)


class RelativeObservation(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Positions relative to the current load reference; time as the episode's fraction."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ObservationWrapper.__init__(self, env)
        self.observation_space = relative_observation_space(env.observation_space)

    def observation(self, obs):
        return relative_observation(obs, self.env.unwrapped.task)


def learner_env(env: gym.Env, scale: float = OFFSET_SCALE) -> gym.Env:
    """The env as a learner sees it: 3-D normalized action, relative flat float32 obs."""
    relative = RelativeObservation(ReferenceOffsetAction(env, scale))
    return DtypeObservation(FlattenObservation(relative), np.float32)


# -- vector wrappers -----------------------------------------------------------------------------


class _EnvTasks:
    """The current Task of each of a vector env's N envs (`get_attr("task")`), grouped by
    equal Tasks, refreshed only when some env may have been reset."""

    def __init__(self, env: VectorEnv) -> None:
        self._base = env.unwrapped
        self._n = env.num_envs
        mode = env.metadata.get("autoreset_mode")
        self._mode = AutoresetMode(mode) if isinstance(mode, str) else mode
        self._distinct: list[Any] = []  # each distinct Task seen, by value
        self._by_id: dict[int, tuple[Any, int]] = {}  # id -> (the Task kept alive, its index)
        self._done_before = False
        self.groups: list[tuple[Any, slice | np.ndarray]] = []  # (Task, the envs that have it)
        self.episode_lengths = np.ones(self._n)  # (N,) [s]

    def refresh(self) -> None:
        tasks = tuple(self._base.get_attr("task"))
        if len(tasks) != self._n:
            raise ValueError(f"task: expected {self._n} tasks from get_attr, got {len(tasks)}")
        if len(self._by_id) > 4 * self._n + 64:  # new Task objects at every reset: forget
            self._by_id.clear()
        index = np.empty(self._n, dtype=np.intp)
        for i, task in enumerate(tasks):
            hit = self._by_id.get(id(task))
            if hit is None or hit[0] is not task:
                k = next((j for j, d in enumerate(self._distinct) if d == task), None)
                if k is None:
                    k = len(self._distinct)
                    self._distinct.append(task)
                self._by_id[id(task)] = hit = (task, k)
            index[i] = hit[1]
        used = np.unique(index)
        if used.size == 1:
            self.groups = [(self._distinct[used[0]], slice(None))]
        else:
            self.groups = [(self._distinct[k], np.flatnonzero(index == k)) for k in used]
        lengths = np.array([d.episode_length for d in self._distinct], dtype=np.float64)
        self.episode_lengths = lengths[index]
        self._done_before = False

    def after_step(self, terminations, truncations) -> None:
        """Refresh if this step (SAME_STEP) or the last (NEXT_STEP) ended an episode."""
        done = bool(np.any(terminations) or np.any(truncations))
        if self._mode is AutoresetMode.SAME_STEP:
            stale = done
        elif self._mode is AutoresetMode.NEXT_STEP:
            stale = self._done_before
        elif self._mode is AutoresetMode.DISABLED:
            stale = False  # resets go through reset()
        else:
            stale = done or self._done_before
        if stale:
            self.refresh()
        self._done_before = done


class VectorReferenceOffsetAction(VectorWrapper):
    """Actions (N, 3) in [-1, 1] -> the (N, 9) commands, env i as `ReferenceOffsetAction`.

    One `offset_command` call per distinct Task among the envs; the reference is read at each
    env's last observed time (the reset observation after a SAME_STEP autoreset).
    """

    def __init__(self, env: VectorEnv, scale: float = OFFSET_SCALE) -> None:
        super().__init__(env)
        self.scale = _checked_scale(scale)
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._tasks = _EnvTasks(env)
        self._time: np.ndarray | None = None  # (N, 1) [s]

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._time = np.array(obs["time"], dtype=np.float64)
        self._tasks.refresh()
        return obs, info

    def step(self, actions):
        obs, rewards, terminations, truncations, info = self.env.step(self.actions(actions))
        self._time = np.array(obs["time"], dtype=np.float64)
        self._tasks.after_step(terminations, truncations)
        return obs, rewards, terminations, truncations, info

    def actions(self, actions) -> np.ndarray:
        """(N, 3) normalized offsets -> (N, 9) commands [m, m/s, m/s^2]."""
        if self._time is None:
            raise RuntimeError("step: call reset() first")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 3) or not np.all(np.isfinite(a)):
            raise ValueError(
                f"actions: expected finite numbers in [-1, 1] of shape ({self.num_envs}, 3), "
                f"got shape {a.shape}"
            )
        (task, envs), *others = self._tasks.groups
        if not others:
            return offset_command({"time": self._time}, task, a, self.scale)
        commands = np.empty((self.num_envs, 9))
        for task, envs in self._tasks.groups:
            commands[envs] = offset_command({"time": self._time[envs]}, task, a[envs], self.scale)
        return commands


class VectorLearnerObservation(VectorWrapper):
    """Dict observations (N, ...) -> (N, D) float32, env i as RelativeObservation +
    FlattenObservation + float32; `info["final_obs"]` (SAME_STEP) is mapped too, with the
    episode length of the episode it ends."""

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env)
        if not isinstance(env.single_observation_space, spaces.Dict):
            raise ValueError(
                f"env: expected a Dict single_observation_space, got {env.single_observation_space}"
            )
        self._relative_space = relative_observation_space(env.single_observation_space)
        self.single_observation_space = flat_float32_space(self._relative_space)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._tasks = _EnvTasks(env)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._tasks.refresh()
        return self._map(obs, self._tasks.episode_lengths), info

    def step(self, actions):
        ending = self._tasks.episode_lengths  # of the episodes this step may end
        obs, rewards, terminations, truncations, info = self.env.step(actions)
        self._tasks.after_step(terminations, truncations)
        if "final_obs" in info:
            ended = info.get("_final_obs")
            final = self._map_final(info["final_obs"], ended, ending)
            info = {**info, "final_obs": final}
        return self._map(obs, self._tasks.episode_lengths), rewards, terminations, truncations, info

    def _map(self, obs: dict, episode_lengths: np.ndarray) -> np.ndarray:
        relative = _relative(obs, episode_lengths[:, None])
        return _flatten_batch(self._relative_space, relative, len(episode_lengths))

    def _map_final(self, final_obs, mask, episode_lengths: np.ndarray) -> np.ndarray:
        """The object array (N,) of final observations: mapped where `mask`, else None."""
        out = np.full(self.num_envs, None, dtype=object)
        if mask is None:
            mask = np.array([o is not None for o in final_obs], dtype=bool)
        ended = np.flatnonzero(mask)
        if ended.size:
            batch = {k: np.stack([final_obs[i][k] for i in ended]) for k in final_obs[ended[0]]}
            for i, row in zip(ended, self._map(batch, episode_lengths[ended]), strict=True):
                out[i] = row
        return out


def learner_vector_env(env: VectorEnv, scale: float = OFFSET_SCALE) -> VectorEnv:
    """A vector env of SlungLoadEnvs as a learner sees it: actions (N, 3) in [-1, 1],
    observations (N, D) float32; env i exactly as `learner_env` gives it."""
    return VectorLearnerObservation(VectorReferenceOffsetAction(env, scale))
