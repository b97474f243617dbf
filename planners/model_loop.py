"""Closed-loop runs of a controller on the guidance model itself (the point-mass plant).

The plant is `SlungLoadPointMass` integrated finely by the VI (1 ms by default), with the
vehicle's flight controller reduced to a load-unaware PD tracker at 100 Hz: it holds each
command (position, velocity, acceleration) over the guidance period, extrapolating it with the
commanded acceleration, and produces the force

    u = M (a_ref + wn^2 (p_ref - x_v) + 2 zeta wn (v_ref - v_v)) - (M + m) g z,

the last term being the steady state of the paper's adaptive element (it cancels the load's
weight, not its swing). The controller sees the true state (error-free navigation, Sec. 7.3).
This isolates the guidance from the world simulator's richer physics: the plan's model and the
plant differ only by the time step and the flight controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners._validation import positive
from planners.cost import TrackingWeights, running_cost_terms
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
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
    split_action,
)


@dataclass(frozen=True)
class TrackerGains:
    """The point-mass plant's flight controller."""

    natural_frequency: float = 0.7  # wn [rad/s]; E: position loop typical of this class
    damping: float = 0.7  # zeta [-]; E: as above
    rate: float = 100.0  # [Hz]; the flight controller's rate (DESIGN.md)

    def __post_init__(self) -> None:
        positive("natural_frequency", self.natural_frequency)
        positive("damping", self.damping)
        positive("rate", self.rate)


@dataclass(frozen=True)
class ModelTrace:
    """Samples at every guidance step k (K of them).

    times : (K,) [s]; q, v : (K, 6) true [vehicle, load] positions [m] and velocities [m/s];
    forces : (K, 3) the force on the vehicle then [N]; commands : (K, 9); q_ref, v_ref :
    (K, 6) the [vehicle, load] references [m], [m/s]; compute_time : (K,) [s] per act call.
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

    def cost(self, weights: TrackingWeights, trim: np.ndarray) -> float:
        """Eq. 67's running cost on the true trajectory, sum over samples of terms * period."""
        period = float(self.times[1] - self.times[0]) if self.times.size > 1 else 0.0
        terms = running_cost_terms(
            weights, self.q - self.q_ref, self.v - self.v_ref, self.forces - trim
        )
        return period * float(sum(np.sum(t[:-1]) for t in terms.values()))

    def horizontal_load_error(self) -> np.ndarray:
        """(K,) horizontal distance of the load from its reference [m]."""
        return np.linalg.norm(self.load_error[:, :2], axis=1)

    def window(self, start: float, end: float) -> np.ndarray:
        """Boolean mask of the samples with start <= t < end."""
        return (self.times >= start) & (self.times < end)


def run_on_model(
    controller: Controller,
    maneuver: Maneuver,
    *,
    system: SlungLoadPointMass | None = None,
    plant_dt: float = 1e-3,
    gains: TrackerGains | None = None,
    guidance_period: float = 0.1,
    duration: float | None = None,
) -> ModelTrace:
    """Drive `controller` through `maneuver` on the point-mass plant; see the module docstring.

    The plant starts at rest with the load hanging at its reference. `duration` defaults to
    the maneuver's.
    """
    system = system or SlungLoadPointMass()
    gains = gains or TrackerGains()
    plant_dt = positive("plant_dt", plant_dt)
    guidance_period = positive("guidance_period", guidance_period)
    duration = maneuver.duration if duration is None else positive("duration", duration)
    task = Task.from_maneuver(
        maneuver,
        vehicle_mass=system.vehicle_mass,
        load_mass=system.load_mass,
        cable_length=system.cable_length,
        gravity=system.gravity,
        guidance_period=guidance_period,
    )
    M, m, g = system.vehicle_mass, system.load_mass, system.gravity
    weight = np.array([0.0, 0.0, -(M + m) * g])
    wn, zeta = gains.natural_frequency, gains.damping
    ticks_per_step = max(1, round(guidance_period * gains.rate))
    tick = guidance_period / ticks_per_step
    substeps = max(1, round(tick / plant_dt))
    plant_dt = tick / substeps
    plant = MidpointVI(system, plant_dt)

    start = task.load_reference(0.0).position
    q = system.hanging_configuration(start - np.array([0.0, 0.0, system.cable_length]))
    x = np.concatenate(plant.initial_state(q, np.zeros(6), weight))
    force = weight.copy()
    kicks = list(maneuver.kicks)

    steps = round(duration / guidance_period)
    out = {key: [] for key in ("t", "q", "v", "u", "cmd", "qref", "vref", "cpu")}
    for k in range(steps + 1):
        t = k * guidance_period
        while kicks and kicks[0].time <= t + 1e-9:
            kick = kicks.pop(0)
            v = plant.velocity(x[:6], x[6:], force)
            v[3:] = kick.velocity
            x = np.concatenate(plant.initial_state(x[:6], v, force))
        v = plant.velocity(x[:6], x[6:], force)
        obs = {
            TIME: np.array([t]),
            VEHICLE_POSITION: x[:3].copy(),
            VEHICLE_VELOCITY: v[:3].copy(),
            VEHICLE_ACCELERATION: (force - weight) / M,
            VEHICLE_ATTITUDE: np.array([1.0, 0.0, 0.0, 0.0]),
            LOAD_POSITION: x[3:6].copy(),
            LOAD_VELOCITY: v[3:].copy(),
        }
        if k == 0:
            controller.reset(task, obs, {})
        n_before = controller.compute_time.count
        command = controller.act(obs, {})
        cpu = (
            controller.compute_time.samples[-1] if controller.compute_time.count > n_before else 0.0
        )
        ref_l, ref_v = task.load_reference(t), task.vehicle_reference(t)
        out["t"].append(t)
        out["q"].append(x[:6].copy())
        out["v"].append(v)
        out["u"].append(force.copy())
        out["cmd"].append(command)
        out["qref"].append(np.concatenate([ref_v.position, ref_l.position]))
        out["vref"].append(np.concatenate([ref_v.velocity, ref_l.velocity]))
        out["cpu"].append(cpu)
        if k == steps:
            break
        p_c, v_c, a_c = split_action(command)
        for i in range(ticks_per_step):
            tau = i * tick
            v = plant.velocity(x[:6], x[6:], force)
            p_ref = p_c + v_c * tau + 0.5 * a_c * tau * tau
            v_ref = v_c + a_c * tau
            force = M * (a_c + wn * wn * (p_ref - x[:3]) + 2 * zeta * wn * (v_ref - v[:3])) + weight
            x = plant.rollout(x, np.tile(force, (substeps, 1)))[-1]
    return ModelTrace(
        times=np.array(out["t"]),
        q=np.array(out["q"]),
        v=np.array(out["v"]),
        forces=np.array(out["u"]),
        commands=np.array(out["cmd"]),
        q_ref=np.array(out["qref"]),
        v_ref=np.array(out["vref"]),
        compute_time=np.array(out["cpu"]),
    )
