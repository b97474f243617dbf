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
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import DtypeObservation, FlattenObservation

from slung_env.observation import make_action

OFFSET_SCALE = 5.0  # [m]


class ReferenceOffsetAction(gym.ActionWrapper):
    """Action Box(-1, 1, (3,), float32) -> the (9,) trajectory command; see the module doc."""

    def __init__(self, env: gym.Env, scale: float = OFFSET_SCALE) -> None:
        super().__init__(env)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale: must be a finite number > 0 [m], got {scale!r}")
        self.scale = float(scale)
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


class RelativeObservation(gym.ObservationWrapper):
    """Positions relative to the current load reference; time as the episode's fraction."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        spaces_ = dict(env.observation_space.spaces)
        spaces_["time"] = spaces.Box(0.0, np.inf, (1,), np.float64)
        self.observation_space = spaces.Dict(spaces_)

    def observation(self, obs):
        return relative_observation(obs, self.env.unwrapped.task)


def offset_command(obs, task, action, scale: float = OFFSET_SCALE) -> np.ndarray:
    """The (9,) command for a normalized offset `action` (3,) in [-1, 1] at the obs's time."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"action: expected 3 finite numbers in [-1, 1], got {action!r}")
    ref = task.vehicle_reference(float(obs["time"][0]))
    return make_action(ref.position + scale * np.clip(a, -1.0, 1.0), ref.velocity, ref.acceleration)


def relative_observation(obs, task) -> dict:
    """The observation dict with positions relative to the load reference now."""
    out = dict(obs)
    origin = obs["reference_position"][0]
    for key in ("vehicle_position", "load_position"):
        out[key] = obs[key] - origin
    out["reference_position"] = obs["reference_position"] - origin
    out["time"] = obs["time"] / task.episode_length
    return out


def learner_env(env: gym.Env, scale: float = OFFSET_SCALE) -> gym.Env:
    """The env as a learner sees it: 3-D normalized action, relative flat float32 obs."""
    relative = RelativeObservation(ReferenceOffsetAction(env, scale))
    return DtypeObservation(FlattenObservation(relative), np.float32)
