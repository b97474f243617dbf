"""Wrappers for learners: a normalized low-dimensional action and a flat float32 observation.

`AccelerationAction`: the agent's action a in [-1, 1]^3 is an acceleration request. The
wrapper turns it into the environment's 9-number command [p, v, a_ref + scale a], where p and
v are the current navigation position and velocity of the vehicle (so the flight controller
sees no position or velocity error and follows the requested acceleration) and a_ref is the
maneuver's feedforward acceleration now. scale [m/s^2] defaults to 2 m/s^2 (E: about half the
25-degree tilt limit's 4.6 m/s^2, so the agent cannot saturate the flight controller).

`RelativeObservation`: positions relative to the load reference now (the vehicle, the load
and the look-ahead reference points), so the task looks the same wherever it is flown; the
time becomes the fraction of the episode elapsed.

`learner_env(env)`: AccelerationAction + RelativeObservation + FlattenObservation + float32,
what stable-baselines3 accepts; combine with its VecNormalize for observation/reward
normalization.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import DtypeObservation, FlattenObservation

from slung_env.observation import VEHICLE_POSITION, VEHICLE_VELOCITY, make_action

ACCELERATION_SCALE = 2.0  # [m/s^2]


class AccelerationAction(gym.ActionWrapper):
    """Action Box(-1, 1, (3,), float32) -> the (9,) trajectory command; see the module doc."""

    def __init__(self, env: gym.Env, scale: float = ACCELERATION_SCALE) -> None:
        super().__init__(env)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale: must be a finite number > 0 [m/s^2], got {scale!r}")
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
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action: expected 3 finite numbers in [-1, 1], got {action!r}")
        if self._obs is None:
            raise RuntimeError("step: call reset() first")
        env = self.env.unwrapped
        t = float(self._obs["time"][0])
        a_ref = env.task.vehicle_reference(t).acceleration
        return make_action(
            self._obs[VEHICLE_POSITION],
            self._obs[VEHICLE_VELOCITY],
            a_ref + self.scale * np.clip(a, -1.0, 1.0),
        )


class RelativeObservation(gym.ObservationWrapper):
    """Positions relative to the current load reference; time as the episode's fraction."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        spaces_ = dict(env.observation_space.spaces)
        spaces_["time"] = spaces.Box(0.0, np.inf, (1,), np.float64)
        self.observation_space = spaces.Dict(spaces_)

    def observation(self, obs):
        return relative_observation(obs, self.env.unwrapped.task)


def acceleration_command(obs, task, action, scale: float = ACCELERATION_SCALE) -> np.ndarray:
    """The (9,) command of a normalized acceleration request `action` (3,) in [-1, 1]."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"action: expected 3 finite numbers in [-1, 1], got {action!r}")
    a_ref = task.vehicle_reference(float(obs["time"][0])).acceleration
    return make_action(
        obs[VEHICLE_POSITION], obs[VEHICLE_VELOCITY], a_ref + scale * np.clip(a, -1.0, 1.0)
    )


def relative_observation(obs, task) -> dict:
    """The observation dict with positions relative to the load reference now."""
    out = dict(obs)
    origin = obs["reference_position"][0]
    for key in ("vehicle_position", "load_position"):
        out[key] = obs[key] - origin
    out["reference_position"] = obs["reference_position"] - origin
    out["time"] = obs["time"] / task.episode_length
    return out


def learner_env(env: gym.Env, scale: float = ACCELERATION_SCALE) -> gym.Env:
    """The env as a learner sees it: 3-D normalized action, relative flat float32 obs."""
    relative = RelativeObservation(AccelerationAction(env, scale))
    return DtypeObservation(FlattenObservation(relative), np.float32)
