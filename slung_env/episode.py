"""The episode loop: a controller flying one episode, shared by every caller.

`fly_episode` is the one loop that the env's helper (`slung_env.env.run_controller`), the
evaluation runner (`slung_env.evaluation.runner.run_episode`) and the model-plant loop
(`slung_env.closed_loop.run_closed_loop`) use, with one latency rule (`charged_seconds`):

- "off": the controller's compute time is not charged (the command acts at once);
- "measured": each call's measured compute time is charged to the env, which starts the
  command that much later (an env built with `charge_latency`; otherwise it is only recorded
  in `info["compute_time"]`);
- a number [s]: that fixed delay is charged at every call.

Anything with Gymnasium's `reset`/`step` and `charge_compute_time(seconds)` can be flown:
`SlungLoadEnv` (or a wrapper of it) and `slung_env.closed_loop.PlantEpisode`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from slung_env.controllers import Controller

Latency = Literal["off", "measured"] | float
LATENCY_NAMES = ("off", "measured")


class EpisodeEnv(Protocol):
    """What `fly_episode` needs of an environment (Gymnasium's API plus latency)."""

    def reset(self, *, seed: int | None = None) -> tuple[dict[str, np.ndarray], dict]: ...

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]: ...

    def charge_compute_time(self, seconds: float) -> None: ...


def check_latency(latency: Any) -> Latency:
    """`latency` if it is "off", "measured" or a finite number of seconds >= 0."""
    if isinstance(latency, str):
        if latency in LATENCY_NAMES:
            return latency
    elif isinstance(latency, int | float) and not isinstance(latency, bool):
        if math.isfinite(latency) and latency >= 0:
            return float(latency)
    raise ValueError(
        f"latency: must be 'off', 'measured' or a finite number of seconds >= 0, got {latency!r}"
    )


def charged_seconds(latency: Latency, compute_seconds: float) -> float | None:
    """The delay [s] to charge for a call that took `compute_seconds`; None charges nothing."""
    if latency == "off":
        return None
    return float(compute_seconds) if latency == "measured" else float(latency)


@dataclass(frozen=True)
class EpisodeEnd:
    """How an episode ended: the number of steps flown, the flags and the last info."""

    steps: int
    terminated: bool
    truncated: bool
    info: dict[str, Any]


OnReset = Callable[[dict[str, np.ndarray], dict], None]
OnStep = Callable[[np.ndarray, float, float, dict[str, np.ndarray], dict], None]


def fly_episode(
    env: EpisodeEnv,
    controller: Controller,
    *,
    seed: int | None = None,
    latency: Latency = "measured",
    on_reset: OnReset | None = None,
    on_step: OnStep | None = None,
) -> EpisodeEnd:
    """Reset `env` and `controller`, then act and step until the env ends the episode.

    on_reset(obs, info) sees the first observation; on_step(action, compute_seconds, reward,
    obs, info) every step, after the env stepped. Exceptions of the controller or the env
    propagate (what the callbacks recorded is kept by their owner).
    """
    latency = check_latency(latency)
    charge = getattr(env, "unwrapped", env).charge_compute_time
    obs, info = env.reset(seed=seed)
    controller.reset(info["task"], obs, info)
    if on_reset is not None:
        on_reset(obs, info)
    steps = 0
    while True:
        action = controller.act(obs, info)
        compute = controller.compute_time.samples[-1]
        seconds = charged_seconds(latency, compute)
        if seconds is not None:
            charge(seconds)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        if on_step is not None:
            on_step(action, compute, reward, obs, info)
        if terminated or truncated:
            return EpisodeEnd(steps, bool(terminated), bool(truncated), info)
