"""Wrappers for learners: a normalized low-dimensional action and a flat float32 observation.

`ReferenceOffsetAction`: the agent's action a in [-1, 1]^3 shifts a base command's position by
`scale` a. The base is the maneuver's vehicle reference now, [p_ref, v_ref, a_ref] (with a = 0
the agent is the reference follower, Sec. 7.1, and the flight controller's position loop keeps
it stable), or, with `damping` gains, the `damping` law's command (a = 0 is that law: the agent
learns a residual on a stable swing-damping feedback). scale [m] defaults to 5 m (E: a third of
the line's length, enough to lead a swing of several metres without asking the flight
controller for more than its limits).

`LearnerObservation`: positions relative to the load reference now (the vehicle, the load and
the env's 4 s look-ahead points), the time as the fraction of the episode elapsed, and two
learner-only keys: the load reference's preview over the planners' whole horizon
("preview_position" relative to the load reference now, "preview_velocity",
"preview_acceleration", each (13, 3) at 0, 1, ..., 12 s ahead, read from the Task as the
planners read it) and "previous_action" (3,), the last normalized action (zero after a reset).
The env's `wind_estimate` is left out unless asked for (`wind_estimate=True`): the shipped
policies were trained before the key existed, and their input size is fixed.

`learner_env(env)`: ReferenceOffsetAction + LearnerObservation + FlattenObservation + float32,
what stable-baselines3 accepts; combine with its VecNormalize for observation/reward
normalization.

`learner_vector_env(envs)`: the same two mappings for a `gymnasium.vector.VectorEnv` of
SlungLoadEnvs (`VectorReferenceOffsetAction`, `VectorLearnerObservation`), computed for all N
envs at once (one call per distinct Task); env i gets exactly what `learner_env` gives it,
through autoresets in every mode (`info["final_obs"]` of SAME_STEP is mapped with the task of
the episode it ends). The mapping functions (`offset_command`, `learner_observation`) are
shared by the single-env wrappers, the vector wrappers and `agents.ppo_controller`; they take
any leading batch shape.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers import DtypeObservation, FlattenObservation

from slung_env._validation import positive
from slung_env.damping import OFFSET_BOUND, DampingGains, damping_command

OFFSET_SCALE = OFFSET_BOUND  # [m] the damping law's offset bound: one action space for both
_POSITIONS = ("vehicle_position", "load_position")  # made relative to the load reference now
# [s] the preview's times ahead: the planners' horizon (120 knots of 0.1 s), one point a
# second (the swing's period is 7.5 s, so a second resolves it)
PREVIEW_TIMES = np.linspace(0.0, 12.0, 13)
PREVIEW_KEYS = ("preview_position", "preview_velocity", "preview_acceleration")
PREVIOUS_ACTION = "previous_action"
WIND_ESTIMATE = "wind_estimate"  # slung_env.observation's key, opt-in for learners


# -- the mappings (one implementation each; any leading batch shape) ---------------------------


def damping_gains(damping: DampingGains | Mapping[str, float] | None) -> DampingGains | None:
    """The base law's gains from DampingGains, a dict of its fields, or None (no law)."""
    if damping is None or isinstance(damping, DampingGains):
        return damping
    if isinstance(damping, Mapping):
        return DampingGains(**damping)
    raise ValueError(
        f"damping: expected DampingGains, a dict of its gains or None, got {damping!r}"
    )


def offset_command(
    obs, task, action, scale: float = OFFSET_SCALE, damping: DampingGains | None = None
) -> np.ndarray:
    """The command (..., 9) [m, m/s, m/s^2] for normalized offsets `action` (..., 3) in [-1, 1].

    The base command is the vehicle reference of `task` (one Task for the whole batch) at
    obs["time"] (..., 1) [s], or with `damping` gains the `damping` law's command for `obs`
    (which then needs the load estimate and the reference entries); the offset, `scale` [m]
    times the clipped action, is added to its position. Without a batch axis: obs["time"] (1,),
    action (3,) -> (9,).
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
    if damping is None:
        base = np.concatenate([ref.position, ref.velocity, ref.acceleration], axis=-1)
    else:
        base = damping_command(obs, ref, *damping.as_tuple())
    base[..., :3] += scale * np.clip(a, -1.0, 1.0)
    return base.astype(np.float64)


def learner_observation(obs, task, previous_action) -> dict:
    """The learner's observation dict (module docstring) for env observations `obs` of `task`
    and the last normalized actions `previous_action` (..., 3); entries keep their leading
    batch shape."""
    return _learner(obs, task.episode_length, [(task, ...)], previous_action)


def relative_observation(obs, task) -> dict:
    """The observation dict with positions relative to the load reference now [m] and the time
    as the fraction of `task`'s episode (no preview, no previous action)."""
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


def _learner(obs, episode_length, groups, previous_action) -> dict:
    """`learner_observation` for envs grouped by Task: groups [(Task, index of its envs)]."""
    out = _relative(obs, episode_length)
    t = np.asarray(obs["time"], dtype=np.float64)[..., 0]
    origin = np.asarray(obs["reference_position"], dtype=np.float64)[..., 0, :]
    shape = (*t.shape, PREVIEW_TIMES.size, 3)
    preview = {key: np.empty(shape) for key in PREVIEW_KEYS}
    for task, envs in groups:
        ref = task.load_reference(t[envs][..., None] + PREVIEW_TIMES)
        preview["preview_position"][envs] = ref.position - origin[envs][..., None, :]
        preview["preview_velocity"][envs] = ref.velocity
        preview["preview_acceleration"][envs] = ref.acceleration
    out.update(preview)
    out[PREVIOUS_ACTION] = np.clip(np.asarray(previous_action, dtype=np.float64), -1.0, 1.0)
    return out


def learner_observation_space(space: spaces.Dict, wind_estimate: bool = False) -> spaces.Dict:
    """The env's observation Dict with the time as a fraction of the episode, Box(0, inf), and
    the preview and previous-action keys; without `wind_estimate` unless asked (flattening
    follows this space's keys, so the mapped dict may keep it)."""
    spaces_ = dict(space.spaces)
    if not wind_estimate:
        spaces_.pop(WIND_ESTIMATE, None)
    spaces_["time"] = spaces.Box(0.0, np.inf, (1,), np.float64)
    for key in PREVIEW_KEYS:
        spaces_[key] = spaces.Box(-np.inf, np.inf, (PREVIEW_TIMES.size, 3), np.float64)
    spaces_[PREVIOUS_ACTION] = spaces.Box(-1.0, 1.0, (3,), np.float64)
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


class ReferenceOffsetAction(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """Action Box(-1, 1, (3,), float32) -> the (9,) trajectory command; see the module doc.

    scale [m] > 0; damping: the base law's gains (DampingGains or a dict of them), None for
    the reference follower.
    """

    def __init__(
        self,
        env: gym.Env,
        scale: float = OFFSET_SCALE,
        damping: DampingGains | Mapping[str, float] | None = None,
    ) -> None:
        gains = damping_gains(damping)
        gym.utils.RecordConstructorArgs.__init__(
            self, scale=scale, damping=None if gains is None else gains.as_dict()
        )
        gym.ActionWrapper.__init__(self, env)
        self.scale = positive("scale", scale, "[m]")
        self.damping = gains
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
        return offset_command(self._obs, self.env.unwrapped.task, action, self.scale, self.damping)


class LearnerObservation(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The learner's observation dict (module docstring): relative positions, the episode's
    fraction, the 12 s reference preview and the previous action (zero after a reset)."""

    def __init__(self, env: gym.Env, wind_estimate: bool = False) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, wind_estimate=wind_estimate)
        gym.Wrapper.__init__(self, env)
        self.observation_space = learner_observation_space(env.observation_space, wind_estimate)
        self._previous = np.zeros(3)

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._previous = np.zeros(3)
        return self.observation(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._previous = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self.observation(obs), reward, terminated, truncated, info

    def observation(self, obs):
        return learner_observation(obs, self.env.unwrapped.task, self._previous)


def learner_env(
    env: gym.Env,
    scale: float = OFFSET_SCALE,
    damping: DampingGains | Mapping[str, float] | None = None,
    wind_estimate: bool = False,
) -> gym.Env:
    """The env as a learner sees it: 3-D normalized action (an offset on the reference, or on
    the `damping` law with its gains), the flat float32 learner observation (with the wind
    estimate if asked)."""
    learner = LearnerObservation(ReferenceOffsetAction(env, scale, damping), wind_estimate)
    return DtypeObservation(FlattenObservation(learner), np.float32)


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


_COMMAND_KEYS = (
    "time",
    "load_position",
    "load_velocity",
    "reference_position",
    "reference_velocity",
)  # what `offset_command` reads (the damping base: all)


class VectorReferenceOffsetAction(VectorWrapper):
    """Actions (N, 3) in [-1, 1] -> the (N, 9) commands, env i as `ReferenceOffsetAction`.

    One `offset_command` call per distinct Task among the envs; the base command is computed
    from each env's last observation (the reset observation after a SAME_STEP autoreset).
    """

    def __init__(
        self,
        env: VectorEnv,
        scale: float = OFFSET_SCALE,
        damping: DampingGains | Mapping[str, float] | None = None,
    ) -> None:
        super().__init__(env)
        self.scale = positive("scale", scale, "[m]")
        self.damping = damping_gains(damping)
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._tasks = _EnvTasks(env)
        self._obs: dict[str, np.ndarray] | None = None  # (N, ...) each

    def _keep(self, obs) -> None:
        keys = _COMMAND_KEYS if self.damping is not None else ("time",)
        self._obs = {k: np.array(obs[k], dtype=np.float64) for k in keys}

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._keep(obs)
        self._tasks.refresh()
        return obs, info

    def step(self, actions):
        obs, rewards, terminations, truncations, info = self.env.step(self.actions(actions))
        self._keep(obs)
        self._tasks.after_step(terminations, truncations)
        return obs, rewards, terminations, truncations, info

    def actions(self, actions) -> np.ndarray:
        """(N, 3) normalized offsets -> (N, 9) commands [m, m/s, m/s^2]."""
        if self._obs is None:
            raise RuntimeError("step: call reset() first")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 3) or not np.all(np.isfinite(a)):
            raise ValueError(
                f"actions: expected finite numbers in [-1, 1] of shape ({self.num_envs}, 3), "
                f"got shape {a.shape}"
            )
        (task, envs), *others = self._tasks.groups
        if not others:
            return offset_command(self._obs, task, a, self.scale, self.damping)
        commands = np.empty((self.num_envs, 9))
        for task, envs in self._tasks.groups:
            obs = {k: v[envs] for k, v in self._obs.items()}
            commands[envs] = offset_command(obs, task, a[envs], self.scale, self.damping)
        return commands


def _within(groups, envs: np.ndarray, n: int) -> list[tuple[Any, np.ndarray]]:
    """The (Task, index) groups of n envs restricted to `envs`, indexed within `envs`."""
    out = []
    for task, members in groups:
        mask = np.zeros(n, dtype=bool)
        mask[members] = True
        inside = np.flatnonzero(mask[envs])
        if inside.size:
            out.append((task, inside))
    return out


class VectorLearnerObservation(VectorWrapper):
    """Dict observations (N, ...) -> (N, D) float32, env i as LearnerObservation +
    FlattenObservation + float32 (its previous action zero where its observation starts an
    episode); `info["final_obs"]` (SAME_STEP) is mapped too, with the Task of the episode it
    ends and the action that ended it."""

    def __init__(self, env: VectorEnv, wind_estimate: bool = False) -> None:
        super().__init__(env)
        if not isinstance(env.single_observation_space, spaces.Dict):
            raise ValueError(
                f"env: expected a Dict single_observation_space, got {env.single_observation_space}"
            )
        self._learner_space = learner_observation_space(env.single_observation_space, wind_estimate)
        self.single_observation_space = flat_float32_space(self._learner_space)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._tasks = _EnvTasks(env)
        self._mode = self._tasks._mode
        self._previous = np.zeros((self.num_envs, 3))
        self._done_before = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._tasks.refresh()
        self._previous = np.zeros((self.num_envs, 3))
        self._done_before = np.zeros(self.num_envs, dtype=bool)
        return self._map(obs, self._tasks.episode_lengths, self._tasks.groups), info

    def step(self, actions):
        ending = self._tasks.episode_lengths, self._tasks.groups  # of the episodes it may end
        obs, rewards, terminations, truncations, info = self.env.step(actions)
        taken = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 3), -1, 1)
        self._tasks.after_step(terminations, truncations)
        done = np.asarray(terminations, dtype=bool) | np.asarray(truncations, dtype=bool)
        if "final_obs" in info:
            final = self._map_final(info["final_obs"], info.get("_final_obs"), ending, taken)
            info = {**info, "final_obs": final}
        # the envs whose observation starts an episode: reset this step (SAME_STEP) or at this
        # step, the one after their end (NEXT_STEP; their action was not flown)
        if self._mode is AutoresetMode.SAME_STEP:
            taken[done] = 0.0
        elif self._mode is AutoresetMode.NEXT_STEP:
            taken[self._done_before] = 0.0
        self._done_before = done
        self._previous = taken
        mapped = self._map(obs, self._tasks.episode_lengths, self._tasks.groups)
        return mapped, rewards, terminations, truncations, info

    def _map(self, obs: dict, episode_lengths: np.ndarray, groups, previous=None) -> np.ndarray:
        previous = self._previous if previous is None else previous
        learner = _learner(obs, episode_lengths[:, None], groups, previous)
        return _flatten_batch(self._learner_space, learner, len(episode_lengths))

    def _map_final(self, final_obs, mask, ending, taken: np.ndarray) -> np.ndarray:
        """The object array (N,) of final observations: mapped where `mask`, else None."""
        out = np.full(self.num_envs, None, dtype=object)
        if mask is None:
            mask = np.array([o is not None for o in final_obs], dtype=bool)
        ended = np.flatnonzero(mask)
        if ended.size:
            lengths, groups = ending
            batch = {k: np.stack([final_obs[i][k] for i in ended]) for k in final_obs[ended[0]]}
            groups = _within(groups, ended, self.num_envs)
            rows = self._map(batch, lengths[ended], groups, taken[ended])
            for i, row in zip(ended, rows, strict=True):
                out[i] = row
        return out


def learner_vector_env(
    env: VectorEnv,
    scale: float = OFFSET_SCALE,
    damping: DampingGains | Mapping[str, float] | None = None,
    wind_estimate: bool = False,
) -> VectorEnv:
    """A vector env of SlungLoadEnvs as a learner sees it: actions (N, 3) in [-1, 1],
    observations (N, D) float32; env i exactly as `learner_env` gives it."""
    return VectorLearnerObservation(VectorReferenceOffsetAction(env, scale, damping), wind_estimate)
