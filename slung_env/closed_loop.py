"""A controller flying a maneuver on a plant, sampled every guidance period.

A plant is anything with `reset(load_position) -> truth`, `step(command, duration) -> truth`
and `set_load_velocity(velocity)`, whose truth has the attributes `time`, `vehicle_position`,
`vehicle_velocity`, `vehicle_acceleration`, `vehicle_attitude`, `load_position`,
`load_velocity` (NED, SI; `slung_env.sim.world.World` and `planners.model_loop.PointMassPlant`
are two). The controller sees the truth (error-free navigation and load state, the paper's
Sec. 7.3); the Gymnasium environment adds the sensing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from slung_env.controllers import Controller
from slung_env.maneuvers import Maneuver, Task
from slung_env.observation import (
    LOAD_POSITION,
    LOAD_VELOCITY,
    TIME,
    VEHICLE_ACCELERATION,
    VEHICLE_ATTITUDE,
    VEHICLE_POSITION,
    VEHICLE_VELOCITY,
)


class Plant(Protocol):
    def reset(self, load_position: np.ndarray) -> Any: ...

    def step(self, command: np.ndarray, duration: float) -> Any: ...

    def set_load_velocity(self, velocity: np.ndarray) -> None: ...


@dataclass(frozen=True)
class ClosedLoopTrace:
    """Samples at every guidance step (K of them).

    times : (K,) [s]; q, v : (K, 6) true [vehicle, load] positions [m] and velocities [m/s];
    forces : (K, 3) the force on the vehicle point [N] where the plant reports one (NaN
    otherwise); commands : (K, 9); q_ref, v_ref : (K, 6) the [vehicle, load] references;
    compute_time : (K,) [s] per act call.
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
    """The error-free observation of a plant's truth (slung_env.observation keys)."""
    return {
        TIME: np.array([truth.time]),
        VEHICLE_POSITION: np.array(truth.vehicle_position, dtype=np.float64),
        VEHICLE_VELOCITY: np.array(truth.vehicle_velocity, dtype=np.float64),
        VEHICLE_ACCELERATION: np.array(truth.vehicle_acceleration, dtype=np.float64),
        VEHICLE_ATTITUDE: np.array(truth.vehicle_attitude, dtype=np.float64),
        LOAD_POSITION: np.array(truth.load_position, dtype=np.float64),
        LOAD_VELOCITY: np.array(truth.load_velocity, dtype=np.float64),
    }


def run_closed_loop(
    controller: Controller,
    maneuver: Maneuver,
    plant: Plant,
    task: Task,
    *,
    duration: float | None = None,
) -> ClosedLoopTrace:
    """Fly `maneuver` from a hover with the load at rest at its reference.

    The controller acts every `task.guidance_period`; the maneuver's kicks set the load's
    velocity at their times (at the first guidance step at or after them).
    """
    period = task.guidance_period
    duration = maneuver.duration if duration is None else float(duration)
    truth = plant.reset(task.load_reference(0.0).position)
    kicks = list(maneuver.kicks)
    steps = round(duration / period)
    out: dict[str, list] = {key: [] for key in ("t", "q", "v", "u", "c", "qr", "vr", "cpu")}
    for k in range(steps + 1):
        while kicks and kicks[0].time <= truth.time + 1e-9:
            plant.set_load_velocity(kicks.pop(0).velocity)
            truth = plant.truth()
        obs = observation(truth)
        if k == 0:
            controller.reset(task, obs, {})
        command = controller.act(obs, {})
        ref_v, ref_l = task.vehicle_reference(truth.time), task.load_reference(truth.time)
        out["t"].append(truth.time)
        out["q"].append(np.concatenate([truth.vehicle_position, truth.load_position]))
        out["v"].append(np.concatenate([truth.vehicle_velocity, truth.load_velocity]))
        out["u"].append(getattr(truth, "vehicle_force", np.full(3, np.nan)))
        out["c"].append(command)
        out["qr"].append(np.concatenate([ref_v.position, ref_l.position]))
        out["vr"].append(np.concatenate([ref_v.velocity, ref_l.velocity]))
        out["cpu"].append(controller.compute_time.samples[-1])
        if k < steps:
            truth = plant.step(command, period)
    return ClosedLoopTrace(
        times=np.array(out["t"]),
        q=np.array(out["q"]),
        v=np.array(out["v"]),
        forces=np.array(out["u"]),
        commands=np.array(out["c"]),
        q_ref=np.array(out["qr"]),
        v_ref=np.array(out["vr"]),
        compute_time=np.array(out["cpu"]),
    )
