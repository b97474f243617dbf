"""A controller flying a maneuver on a plant, sampled every guidance period.

A plant is anything with `reset(load_position) -> truth`, `step(command, duration) -> truth`,
`set_load_velocity(velocity)` and `truth()`, whose truth has the attributes `time`,
`vehicle_position`, `vehicle_velocity`, `vehicle_acceleration`, `vehicle_attitude`,
`load_position`, `load_velocity` (NED, SI; `slung_env.sim.world.World` and
`planners.model_loop.PointMassPlant` are two). The controller sees the truth (error-free
navigation and load state, the paper's Sec. 7.3); the Gymnasium environment adds the sensing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from slung_env.controllers import Controller
from slung_env.episode import fly_episode
from slung_env.maneuvers import Maneuver, Task
from slung_env.observation import (
    LOAD_POSITION,
    LOAD_VELOCITY,
    TIME,
    VEHICLE_ACCELERATION,
    VEHICLE_ATTITUDE,
    VEHICLE_POSITION,
    VEHICLE_VELOCITY,
    WIND_ESTIMATE,
)


class Plant(Protocol):
    def reset(self, load_position: np.ndarray) -> Any: ...

    def step(self, command: np.ndarray, duration: float) -> Any: ...

    def set_load_velocity(self, velocity: np.ndarray) -> None: ...

    def truth(self) -> Any: ...


@dataclass(frozen=True)
class ClosedLoopTrace:
    """Samples at the start and after every guidance step (K = steps + 1 of them).

    times : (K,) [s]; q, v : (K, 6) true [vehicle, load] positions [m] and velocities [m/s];
    forces : (K, 3) the force on the vehicle point [N] where the plant reports one (NaN
    otherwise); q_ref, v_ref : (K, 6) the [vehicle, load] references; commands : (K - 1, 9)
    the command flown from each sample but the last; compute_time : (K - 1,) [s] per act call.
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    forces: np.ndarray
    commands: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    compute_time: np.ndarray

    @property
    def load_error(self) -> np.ndarray:
        """(K, 3) load position minus its reference [m]."""
        return self.q[:, 3:] - self.q_ref[:, 3:]

    def horizontal_load_error(self) -> np.ndarray:
        """(K,) horizontal distance of the load from its reference [m]."""
        return np.linalg.norm(self.load_error[:, :2], axis=1)

    def window(self, start: float, end: float) -> np.ndarray:
        """Boolean mask of the samples with start <= t < end."""
        return (self.times >= start) & (self.times < end)


def observation(truth: Any) -> dict[str, np.ndarray]:
    """The error-free observation of a plant's truth (slung_env.observation keys); with the
    wind estimate the true air velocity if the truth has one (`air_velocity`, (3,) NED)."""
    obs = {
        TIME: np.array([truth.time]),
        VEHICLE_POSITION: np.array(truth.vehicle_position, dtype=np.float64),
        VEHICLE_VELOCITY: np.array(truth.vehicle_velocity, dtype=np.float64),
        VEHICLE_ACCELERATION: np.array(truth.vehicle_acceleration, dtype=np.float64),
        VEHICLE_ATTITUDE: np.array(truth.vehicle_attitude, dtype=np.float64),
        LOAD_POSITION: np.array(truth.load_position, dtype=np.float64),
        LOAD_VELOCITY: np.array(truth.load_velocity, dtype=np.float64),
    }
    if hasattr(truth, "air_velocity"):
        obs[WIND_ESTIMATE] = np.array(truth.air_velocity, dtype=np.float64)
    return obs


class PlantEpisode:
    """A plant flying a maneuver, seen through the episode loop's env interface.

    reset() puts the load at rest at its reference and returns the error-free observation
    with info {"task", "truth"}; step(command) holds the command for one guidance period;
    the maneuver's kicks set the load's velocity at the first sample at or after their
    times; the episode truncates after `duration` [s] (default the maneuver's). The plant
    has no latency model: only a zero compute time can be charged.
    """

    def __init__(
        self, plant: Plant, maneuver: Maneuver, task: Task, duration: float | None = None
    ) -> None:
        self.plant, self.maneuver, self.task = plant, maneuver, task
        duration = maneuver.duration if duration is None else float(duration)
        self.steps = round(duration / task.guidance_period)
        if self.steps < 1:
            raise ValueError(
                f"duration: must be at least one guidance period "
                f"({task.guidance_period} s), got {duration!r}"
            )

    def reset(self, *, seed: int | None = None) -> tuple[dict[str, np.ndarray], dict]:
        """seed is accepted for the loop's sake: the plant is deterministic."""
        self._kicks = list(self.maneuver.kicks)
        self._k = 0
        return self._sample(self.plant.reset(self.task.load_reference(0.0).position))

    def step(self, command: np.ndarray):
        self._k += 1
        obs, info = self._sample(self.plant.step(command, self.task.guidance_period))
        return obs, 0.0, False, self._k >= self.steps, info

    def charge_compute_time(self, seconds: float) -> None:
        if seconds != 0:
            raise ValueError(
                f"seconds: the model plant has no latency model (fly it with latency='off'), "
                f"got {seconds!r}"
            )

    def _sample(self, truth: Any) -> tuple[dict[str, np.ndarray], dict]:
        while self._kicks and self._kicks[0].time <= truth.time + 1e-9:
            self.plant.set_load_velocity(self._kicks.pop(0).velocity)
            truth = self.plant.truth()
        return observation(truth), {"task": self.task, "truth": truth}


def run_closed_loop(
    controller: Controller,
    maneuver: Maneuver,
    plant: Plant,
    task: Task,
    *,
    duration: float | None = None,
) -> ClosedLoopTrace:
    """Fly `maneuver` from a hover with the load at rest at its reference (`PlantEpisode`,
    through the shared episode loop `slung_env.episode.fly_episode`, latency "off")."""
    out: dict[str, list] = {key: [] for key in ("t", "q", "v", "u", "c", "qr", "vr", "cpu")}

    def sample(obs, info):
        truth = info["truth"]
        ref_v, ref_l = task.vehicle_reference(truth.time), task.load_reference(truth.time)
        out["t"].append(truth.time)
        out["q"].append(np.concatenate([truth.vehicle_position, truth.load_position]))
        out["v"].append(np.concatenate([truth.vehicle_velocity, truth.load_velocity]))
        out["u"].append(getattr(truth, "vehicle_force", np.full(3, np.nan)))
        out["qr"].append(np.concatenate([ref_v.position, ref_l.position]))
        out["vr"].append(np.concatenate([ref_v.velocity, ref_l.velocity]))

    def step(command, compute, reward, obs, info):
        out["c"].append(command)
        out["cpu"].append(compute)
        sample(obs, info)

    episode = PlantEpisode(plant, maneuver, task, duration)
    fly_episode(episode, controller, latency="off", on_reset=sample, on_step=step)
    return ClosedLoopTrace(
        times=np.array(out["t"]),
        q=np.array(out["q"]),
        v=np.array(out["v"]),
        forces=np.array(out["u"]),
        commands=np.array(out["c"]).reshape(-1, 9),
        q_ref=np.array(out["qr"]),
        v_ref=np.array(out["vr"]),
        compute_time=np.array(out["cpu"]),
    )
