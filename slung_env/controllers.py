"""The Controller contract, its registry, and the unoptimized reference follower (Sec. 7.1).

Every controller the benchmark compares (VI-DDP, Euler-DDP, PPO, the reference follower, and
any third party's) implements `Controller`: `reset(task, obs, info)` at the start of an
episode, `act(obs, info) -> action` once per guidance period, a `name`, and per-call compute
time statistics. Subclass `ControllerBase`, which keeps the bookkeeping (timing, checking the
action) and calls the hooks `_reset_impl` and `_act_impl`.

Controllers are found by name through the entry-point group `slung_env.controllers`
(pyproject.toml: name = "module:Class"); `make_controller(name)` resolves one, so a new
controller joins the benchmark with no change to this package.
"""

from __future__ import annotations

import inspect
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from slung_env.maneuvers import Task
from slung_env.observation import TIME, make_action, split_action

ENTRY_POINT_GROUP = "slung_env.controllers"


@dataclass
class ComputeTimeStats:
    """Wall-clock seconds of every `act` call of an episode (the paper's Fig. 23 histogram)."""

    samples: list[float] = field(default_factory=list)

    def add(self, seconds: float) -> None:
        self.samples.append(float(seconds))

    @property
    def count(self) -> int:
        return len(self.samples)

    @property
    def mean(self) -> float:
        return float(np.mean(self.samples)) if self.samples else float("nan")

    @property
    def std(self) -> float:
        return float(np.std(self.samples)) if self.samples else float("nan")

    @property
    def max(self) -> float:
        return float(np.max(self.samples)) if self.samples else float("nan")

    def summary(self) -> dict[str, float]:
        return {"count": self.count, "mean": self.mean, "std": self.std, "max": self.max}


@runtime_checkable
class Controller(Protocol):
    """What the environment and `slung-eval` drive."""

    name: str

    def reset(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None: ...

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray: ...

    @property
    def compute_time(self) -> ComputeTimeStats: ...


class ControllerBase(ABC):
    """Bookkeeping for controllers: subclasses implement `_reset_impl` and `_act_impl`.

    `act` times the hook, checks that the command is a finite (9,) vector (raising a
    ValueError naming the entry otherwise) and records the time. `diagnostics` holds what
    the controller wants to show in the env's `info` after each call.
    """

    name: ClassVar[str]

    def __init__(self) -> None:
        self._compute_time = ComputeTimeStats()
        self._task: Task | None = None
        self.diagnostics: dict[str, Any] = {}

    @property
    def compute_time(self) -> ComputeTimeStats:
        return self._compute_time

    @classmethod
    def missing_requirement(cls) -> str:
        """Why this controller cannot run on this machine ("" if it can), e.g. an optional
        extra that is not installed: studies leave such a controller out, saying why."""
        return ""

    @property
    def task(self) -> Task:
        if self._task is None:
            raise RuntimeError(f"{self.name}: call reset(task, obs, info) before act")
        return self._task

    def reset(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        if not isinstance(task, Task):
            raise ValueError(f"task: expected a slung_env.maneuvers.Task, got {type(task)}")
        self._task = task
        self._compute_time = ComputeTimeStats()
        self.diagnostics = {}
        self._reset_impl(task, obs, info)

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        task = self.task
        del task  # only checks that reset was called
        t0 = time.perf_counter()
        action = self._act_impl(obs, info)
        self._compute_time.add(time.perf_counter() - t0)
        split_action(action)  # raises on a bad command
        return np.asarray(action, dtype=np.float64)

    @abstractmethod
    def _reset_impl(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        """Prepare for an episode."""

    @abstractmethod
    def _act_impl(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        """The (9,) command for this observation."""


class ReferenceFollower(ControllerBase):
    """The unoptimized baseline of Sec. 7.1: command the vehicle reference of the maneuver.

    The vehicle simply follows the load reference raised by the cable length, with no
    regard for the load.
    """

    name = "reference"

    def _reset_impl(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        pass

    def _act_impl(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        ref = self.task.vehicle_reference(float(obs[TIME][0]))
        return make_action(ref.position, ref.velocity, ref.acceleration)


def available_controllers() -> dict[str, EntryPoint]:
    """Controller names registered in the entry-point group, mapped to their entry points."""
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def missing_requirement(name: str) -> str:
    """Why the registered controller `name` cannot run here ("" if it can)."""
    check = getattr(available_controllers()[name].load(), "missing_requirement", None)
    return check() if callable(check) else ""


def make_controller(name: str, **options: Any) -> Controller:
    """Instantiate a registered controller by name with its constructor's keyword `options`.

    Unknown names list the registered ones; unknown options list the constructor's keywords.
    """
    known = available_controllers()
    if name not in known:
        raise ValueError(
            f"controller: unknown name {name!r}; registered: {', '.join(sorted(known)) or 'none'}"
        )
    cls = known[name].load()
    if options:
        parameters = inspect.signature(cls).parameters
        takes_any = any(p.kind is p.VAR_KEYWORD for p in parameters.values())
        unknown = sorted(set(options) - set(parameters))
        if unknown and not takes_any:
            raise ValueError(
                f"{unknown[0]}: not an option of controller {name!r}; "
                f"allowed: {', '.join(parameters) or 'none'}"
            )
    controller = cls(**options)
    if not isinstance(controller, Controller):
        raise TypeError(f"controller {name!r} ({known[name].value}) lacks the Controller API")
    return controller
