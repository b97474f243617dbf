"""Closed-loop runs of a controller on the guidance model itself (the point-mass plant).

The plant is `SlungLoadPointMass` integrated finely by the VI (1 ms by default), with the
vehicle's flight controller reduced to a load-unaware PD tracker at 100 Hz: it holds each
command (position, velocity, acceleration) over the guidance period, extrapolating it with the
commanded acceleration, and produces the force

    u = M (a_ref + wn^2 (p_ref - x_v) + 2 zeta wn (v_ref - v_v)) - (M + m) g z,

the last term being the steady state of the paper's adaptive element (it cancels the load's
weight, not its swing); in a wind (a system with `load_drag` and `air_velocity`) it also
cancels the steady pull of the load's drag, -c |w| w at rest, as that element would. The
controller sees the true state (error-free navigation, Sec. 7.3), the air velocity included.
This isolates the guidance from the world simulator's richer physics: the plan's model and the
plant differ only by the time step and the flight controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners._validation import positive
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.closed_loop import ClosedLoopTrace, run_closed_loop
from slung_env.controllers import Controller
from slung_env.maneuvers import Maneuver, Task
from slung_env.objective import TrackingWeights, running_cost_terms
from slung_env.observation import split_action


@dataclass(frozen=True)
class TrackerGains:
    """The point-mass plant's flight controller."""

    natural_frequency: float = 0.7  # wn [rad/s]; E: position loop typical of this class
    damping: float = 0.7  # zeta [-]; E: as above
    rate: float = 100.0  # [Hz]; the flight controller's rate (FlightControllerParams.rate)

    def __post_init__(self) -> None:
        positive("natural_frequency", self.natural_frequency)
        positive("damping", self.damping)
        positive("rate", self.rate)


@dataclass(frozen=True)
class PointMassTruth:
    """The plant's true state (the attributes `slung_env.closed_loop` reads)."""

    time: float
    vehicle_position: np.ndarray
    vehicle_velocity: np.ndarray
    vehicle_acceleration: np.ndarray
    vehicle_attitude: np.ndarray
    load_position: np.ndarray
    load_velocity: np.ndarray
    vehicle_force: np.ndarray  # (3,) [N] the tracker's force on the vehicle
    air_velocity: np.ndarray  # (3,) [m/s] NED, the plant's (horizontal) wind


class PointMassPlant:
    """The guidance model as a plant: the VI at `plant_dt`, a PD tracker at `gains.rate`."""

    def __init__(
        self,
        system: SlungLoadPointMass | None = None,
        plant_dt: float = 1e-3,
        gains: TrackerGains | None = None,
    ) -> None:
        self.system = system or SlungLoadPointMass()
        self.gains = gains or TrackerGains()
        self._tick = 1.0 / self.gains.rate
        self._substeps = max(1, round(self._tick / positive("plant_dt", plant_dt)))
        self.vi = MidpointVI(self.system, self._tick / self._substeps)
        s = self.system
        wind = np.array([*s.air_velocity, 0.0])
        self._air = wind
        # the adaptive element's steady state: the weight and the drag of the load at rest
        self._weight = -s.load_drag * np.linalg.norm(wind) * wind
        self._weight[2] = -(s.vehicle_mass + s.load_mass) * s.gravity
        self.reset(np.array([0.0, 0.0, -20.0]))

    def reset(self, load_position) -> PointMassTruth:
        s = self.system
        start = np.asarray(load_position, dtype=np.float64)
        q = s.hanging_configuration(start - np.array([0.0, 0.0, s.cable_length]))
        self._x = np.concatenate(self.vi.initial_state(q, np.zeros(6), self._weight))
        self._force = self._weight.copy()
        self._time = 0.0
        return self.truth()

    def set_load_velocity(self, velocity) -> None:
        v = self.vi.velocity(self._x[:6], self._x[6:], self._force)
        v[3:] = velocity
        self._x = np.concatenate(self.vi.initial_state(self._x[:6], v, self._force))

    def step(self, command, duration: float) -> PointMassTruth:
        """Track the command (9,) for `duration` [s] (a multiple of the tracker's period)."""
        p_c, v_c, a_c = split_action(command)
        s, wn, zeta = self.system, self.gains.natural_frequency, self.gains.damping
        ticks = round(duration / self._tick)
        for i in range(ticks):
            tau = i * self._tick
            v = self.vi.velocity(self._x[:6], self._x[6:], self._force)
            p_ref = p_c + v_c * tau + 0.5 * a_c * tau * tau
            v_ref = v_c + a_c * tau
            feedback = wn * wn * (p_ref - self._x[:3]) + 2 * zeta * wn * (v_ref - v[:3])
            self._force = s.vehicle_mass * (a_c + feedback) + self._weight
            self._x = self.vi.rollout(self._x, np.tile(self._force, (self._substeps, 1)))[-1]
        self._time += ticks * self._tick
        return self.truth()

    def truth(self) -> PointMassTruth:
        v = self.vi.velocity(self._x[:6], self._x[6:], self._force)
        return PointMassTruth(
            time=self._time,
            vehicle_position=self._x[:3].copy(),
            vehicle_velocity=v[:3],
            vehicle_acceleration=(self._force - self._weight) / self.system.vehicle_mass,
            vehicle_attitude=np.array([1.0, 0.0, 0.0, 0.0]),
            load_position=self._x[3:6].copy(),
            load_velocity=v[3:],
            vehicle_force=self._force.copy(),
            air_velocity=self._air.copy(),
        )


def run_on_model(
    controller: Controller,
    maneuver: Maneuver,
    *,
    system: SlungLoadPointMass | None = None,
    plant_dt: float = 1e-3,
    gains: TrackerGains | None = None,
    guidance_period: float = 0.1,
    duration: float | None = None,
) -> ClosedLoopTrace:
    """Drive `controller` through `maneuver` on the point-mass plant (module docstring)."""
    plant = PointMassPlant(system, plant_dt, gains)
    s = plant.system
    task = Task.from_maneuver(
        maneuver,
        vehicle_mass=s.vehicle_mass,
        load_mass=s.load_mass,
        cable_length=s.cable_length,
        gravity=s.gravity,
        guidance_period=positive("guidance_period", guidance_period),
        load_drag=s.load_drag,
    )
    return run_closed_loop(controller, maneuver, plant, task, duration=duration)


def closed_loop_cost(trace: ClosedLoopTrace, weights: TrackingWeights, trim) -> float:
    """Eq. 67's running cost on the true trajectory: sum over samples of terms x period."""
    period = float(trace.times[1] - trace.times[0]) if trace.times.size > 1 else 0.0
    terms = running_cost_terms(
        weights, trace.q - trace.q_ref, trace.v - trace.v_ref, trace.forces - trim
    )
    return period * float(sum(np.sum(t[:-1]) for t in terms.values()))
