"""The world stepper: vehicle, flight controller, flexible line, bucket and wind, together.

One `World` owns the state and advances it with a fixed physics step suited to the stiff line
(a fraction `time_step_safety` of the chain's explicit stability limit, rounded so that a whole
number of steps fits in a flight-control period). The flight controller runs at its own rate
(100 Hz) and holds its thrust and moment commands over that period; the wind is sampled once
per period. The hot loop (vehicle, chain, bucket over the sub-steps of one period) is one
compiled kernel. Integration is semi-implicit Euler: velocities from the forces at the start
of the step, positions from the new velocities (symplectic for the chain and the bucket's
translation, so energy stays bounded without damping).

`vehicle_mode="held"` pins the vehicle (the hook stays where it is), for tests of the line and
the load alone. The truth (`World.truth()`) is what sensors and metrics read; controllers see
it only through the sensing layer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numba import njit

from slung_env.frames import quaternion_to_matrix
from slung_env.observation import split_action
from slung_env.sim.cable import AIR_DENSITY, CableParams, chain_forces
from slung_env.sim.flight_controller import FC_STATE_SIZE, FlightControllerParams, fc_compute
from slung_env.sim.load import LOAD_STATE_SIZE, LoadParams, attachment_point, load_step
from slung_env.sim.vehicle import (
    P_GRAVITY,
    VehicleParams,
    hook_position,
    hook_velocity,
    hover_state,
    vehicle_step,
)
from slung_env.sim.wind import WindField, WindParams

VehicleMode = Literal["free", "held"]
PART_NAMES = ("the vehicle", "the cable", "the load")


class SimulationError(RuntimeError):
    """The state became non-finite; the message names the time and the part."""


@dataclass(frozen=True)
class WorldParams:
    """Everything the world is made of."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    controller: FlightControllerParams = field(default_factory=FlightControllerParams)
    cable: CableParams = field(default_factory=CableParams)
    load: LoadParams = field(default_factory=LoadParams)
    wind: WindParams = field(default_factory=WindParams)
    gravity: float = 9.80665  # [m/s^2] standard gravity
    command_delay: float = 0.0  # [s] transport delay on the trajectory command; E: off
    # fraction of the line's explicit stability limit (exact for the linear chain)
    time_step_safety: float = 0.8
    vehicle_mode: VehicleMode = "free"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gravity) and self.gravity > 0):
            raise ValueError(f"gravity: must be a finite number > 0, got {self.gravity!r}")
        if not (np.isfinite(self.command_delay) and self.command_delay >= 0):
            raise ValueError(f"command_delay: must be >= 0 [s], got {self.command_delay!r}")
        if not (0 < self.time_step_safety <= 1):
            raise ValueError(f"time_step_safety: must lie in (0, 1], got {self.time_step_safety!r}")
        if self.vehicle_mode not in ("free", "held"):
            raise ValueError(f"vehicle_mode: must be 'free' or 'held', got {self.vehicle_mode!r}")


@dataclass(frozen=True)
class Truth:
    """The true state at `time` [s] (NED, SI). Cable arrays run from the hook to the lid."""

    time: float
    vehicle_position: np.ndarray  # (3,) centre of mass
    vehicle_velocity: np.ndarray  # (3,)
    vehicle_acceleration: np.ndarray  # (3,) mean over the last flight-control period
    vehicle_attitude: np.ndarray  # (4,) body -> NED, scalar first
    vehicle_rates: np.ndarray  # (3,) body [rad/s]
    hook_position: np.ndarray  # (3,)
    hook_velocity: np.ndarray  # (3,)
    load_position: np.ndarray  # (3,) centre of mass
    load_velocity: np.ndarray  # (3,)
    load_attitude: np.ndarray  # (4,)
    load_rates: np.ndarray  # (3,)
    attachment_position: np.ndarray  # (3,) lid centre
    cable_points: np.ndarray  # (n+1, 3) hook, internal nodes, lid centre
    cable_tension: np.ndarray  # (n,) [N] per segment, hook first
    swing_angles: np.ndarray  # (2,) theta_w, phi_w [rad] of hook -> load (Sec. 5.1)
    swing_rates: np.ndarray  # (2,) [rad/s]
    vehicle_force: np.ndarray  # (3,) [N] rotor thrust vector, NED (eq. 67's u on the world)

    @property
    def hook_tension(self) -> float:
        """Tension of the top segment [N]."""
        return float(self.cable_tension[0])

    @property
    def slack(self) -> bool:
        """True when any segment carries no tension."""
        return bool(np.any(self.cable_tension <= 0.0))


@dataclass(frozen=True)
class TickSamples:
    """Samples at the end of every flight-control period of the last `World.step`.

    times : (ticks,) [s]; hook_velocity : (ticks, 3) [m/s] NED; vehicle_attitude : (ticks, 4);
    hook_velocity_before : (3,) the hook velocity at the start of the step; period [s].
    """

    times: np.ndarray
    hook_velocity: np.ndarray
    vehicle_attitude: np.ndarray
    hook_velocity_before: np.ndarray
    period: float

    def hook_acceleration(self) -> np.ndarray:
        """(ticks, 3) mean hook acceleration over each period [m/s^2], NED."""
        velocities = np.vstack([self.hook_velocity_before, self.hook_velocity])
        return np.diff(velocities, axis=0) / self.period


@njit(cache=True)
def _advance_ticks(
    xv,
    pveh,
    held,
    px,
    pv,
    node_mass,
    xl,
    pload,
    commands,
    winds,
    fc_state,
    pfc,
    control_period,
    gravity,
    l0,
    k,
    c,
    drag_factor,
    half_segment_weight,
    substeps,
    dt,
    forces,
    tensions,
    R,
    acceleration,
    tick_hook_velocity,
    tick_attitude,
):
    """Fly len(commands) flight-control periods: at each, the flight controller turns the
    command (9,) into rotor commands that `_advance` holds over `substeps` physics steps.

    winds : (ticks, 3) the wind of each period. Writes `acceleration` (3,), the vehicle's mean
    acceleration over the last period. Returns (status, tick): status 0, or 1 + the part.
    """
    thrust = 0.0
    moments = np.zeros(3)
    v_before = np.empty(3)
    for tick in range(commands.shape[0]):
        if not held:
            thrust, moments = fc_compute(xv, commands[tick], fc_state, pfc, pveh, control_period)
        for i in range(3):
            v_before[i] = xv[3 + i]
        status = _advance(
            xv,
            pveh,
            held,
            px,
            pv,
            node_mass,
            xl,
            pload,
            thrust,
            moments,
            winds[tick],
            gravity,
            l0,
            k,
            c,
            drag_factor,
            half_segment_weight,
            substeps,
            dt,
            forces,
            tensions,
            R,
        )
        if status:
            return status, tick
        for i in range(3):
            acceleration[i] = (xv[3 + i] - v_before[i]) / control_period
        hv = hook_velocity(xv, pveh)
        for i in range(3):
            tick_hook_velocity[tick, i] = hv[i]
        for i in range(4):
            tick_attitude[tick, i] = xv[6 + i]
    return 0, -1


@njit(cache=True)
def _advance(
    xv,
    pveh,
    held,
    px,
    pv,
    node_mass,
    xl,
    pload,
    thrust,
    moments,
    wind,
    gravity,
    l0,
    k,
    c,
    drag_factor,
    half_segment_weight,
    substeps,
    dt,
    forces,
    tensions,
    R,
):
    """Advance everything over `substeps` steps of `dt`; returns 0 or 1 + the failing part."""
    n = px.shape[0] - 1
    hook_force = np.empty(3)
    attach_force = np.empty(3)
    attach_pos = np.empty(3)
    attach_vel = np.empty(3)
    for _ in range(substeps + 1):
        # checked at the start of every step, so the part that went non-finite first is named
        status = _first_non_finite(xv, px, pv, xl)
        if status or _ == substeps:
            return status
        hp = hook_position(xv, pveh)
        hv = hook_velocity(xv, pveh)
        attachment_point(xl, pload, R, attach_pos, attach_vel)
        for i in range(3):
            px[0, i] = hp[i]
            pv[0, i] = hv[i]
            px[n, i] = attach_pos[i]
            pv[n, i] = attach_vel[i]
        chain_forces(px, pv, wind, l0, k, c, drag_factor, forces, tensions)
        for i in range(3):
            hook_force[i] = forces[0, i]
            attach_force[i] = forces[n, i]
        hook_force[2] += half_segment_weight
        if not held:
            vehicle_step(xv, thrust, moments, hook_force, wind, pveh, dt)
        load_step(xl, attach_force, wind, gravity, pload, dt, R)
        for j in range(1, n):
            for i in range(3):
                pv[j, i] += dt * forces[j, i] / node_mass
            pv[j, 2] += dt * gravity
            for i in range(3):
                px[j, i] += dt * pv[j, i]
    return 0


@njit(cache=True)
def _first_non_finite(xv, px, pv, xl):
    """0 if all is finite, else 1 (vehicle), 2 (cable's internal nodes) or 3 (load)."""
    if not np.all(np.isfinite(xv)):
        return 1
    n = px.shape[0] - 1
    if not (np.all(np.isfinite(px[1:n])) and np.all(np.isfinite(pv[1:n]))):
        return 2
    if not np.all(np.isfinite(xl)):
        return 3
    return 0


class World:
    """The simulated world; see the module docstring.

    Parameters
    ----------
    params : WorldParams
    seed : int or None
        Seeds the wind's turbulence (the only randomness in the world).
    """

    def __init__(self, params: WorldParams | None = None, seed: int | None = None) -> None:
        self.params = params or WorldParams()
        p = self.params
        self._pveh = p.vehicle.vector()
        self._pveh[P_GRAVITY] = p.gravity  # one gravity for the whole world
        self._pfc = p.controller.vector()
        cable = p.cable
        self._pload = p.load.vector(extra_mass=0.5 * cable.node_mass)
        self._k = cable.segment_stiffness()
        self._c = cable.segment_damping(p.load.mass)
        self._drag = (
            0.5 * AIR_DENSITY * cable.drag_coefficient * cable.diameter * cable.segment_length
        )
        self.control_period = 1.0 / p.controller.rate
        limit = min(
            cable.stable_time_step(p.load.mass), 0.002
        )  # 2 ms also bounds the vehicle's step
        self.substeps = max(1, int(np.ceil(self.control_period / (p.time_step_safety * limit))))
        self.physics_dt = self.control_period / self.substeps
        self._delay_ticks = round(p.command_delay / self.control_period)
        self._R = np.empty((3, 3))
        self._forces = np.empty((cable.segments + 1, 3))
        self._tensions = np.zeros(cable.segments)
        self.reset(np.array([0.0, 0.0, -20.0]), seed=seed)

    # -- set-up -----------------------------------------------------------------------------

    def reset(self, load_position, seed: int | None = None) -> Truth:
        """Hover with the load hanging at rest at `load_position` (3,) NED, line at its
        static stretch; t = 0."""
        p = self.params
        cable, g = p.cable, p.gravity
        load_position = np.asarray(load_position, dtype=np.float64)
        if load_position.shape != (3,) or not np.all(np.isfinite(load_position)):
            raise ValueError(f"load_position: expected a finite (3,) array, got {load_position}")
        n = cable.segments
        # static stretch of each segment from the weight hanging below it
        below = self._pload[0] + cable.node_mass * np.arange(n - 1, -1, -1)
        lengths = cable.segment_length + g * below / self._k
        attach = load_position - np.array([0.0, 0.0, p.load.attachment_height])
        hook = attach - np.array([0.0, 0.0, np.sum(lengths)])
        hook_offset = np.asarray(p.vehicle.hook_offset, dtype=np.float64)
        line_weight = (self._pload[0] + cable.node_mass * (n - 1) + 0.5 * cable.node_mass) * g
        self._xv = hover_state(hook - hook_offset, self._pveh, extra_weight=line_weight)
        self._px = np.zeros((n + 1, 3))
        self._px[:, :] = hook
        self._px[1:, 2] += np.cumsum(lengths)
        self._pv = np.zeros((n + 1, 3))
        self._xl = np.zeros(LOAD_STATE_SIZE)
        self._xl[:3] = load_position
        self._xl[6] = 1.0
        self._fc_state = np.zeros(FC_STATE_SIZE)
        if p.controller.adaptive:
            # start the observer at its steady state (d_hat = z at rest): the line's pull
            # beyond any known feedforward, per unit vehicle mass, downward
            unknown = line_weight - p.controller.load_weight_feedforward
            self._fc_state[2] = unknown / p.vehicle.mass
        self._time = 0.0
        self._ticks = 0
        self._last_acceleration = np.zeros(3)
        hold = np.concatenate([self._xv[:3], np.zeros(6)])
        self._pending = np.tile(hold, (self._delay_ticks, 1))  # commands not yet seen
        self._wind = WindField(p.wind, np.random.default_rng(seed))
        self._wind_now = np.zeros(3)
        self._tensions[:] = below * g
        self._hook_velocity_before = np.zeros(3)
        self.last_ticks: TickSamples | None = None
        return self.truth()

    # -- disturbances -----------------------------------------------------------------------

    def set_load_velocity(self, velocity) -> None:
        """Set the bucket's velocity (the paper's kicks, Sec. 7); the line's nodes get the
        same change scaled by their distance down the line, so it does not jerk."""
        velocity = np.asarray(velocity, dtype=np.float64)
        if velocity.shape != (3,) or not np.all(np.isfinite(velocity)):
            raise ValueError(f"velocity: expected a finite (3,) array, got {velocity}")
        change = velocity - self._xl[3:6]
        n = self.params.cable.segments
        self._pv[1:n] += np.outer(np.arange(1, n) / n, change)
        self._xl[3:6] = velocity

    def push_vehicle(self, velocity_change) -> None:
        """Add a velocity change (3,) [m/s] to the vehicle (a gust or a bump)."""
        dv = np.asarray(velocity_change, dtype=np.float64)
        if dv.shape != (3,) or not np.all(np.isfinite(dv)):
            raise ValueError(f"velocity_change: expected a finite (3,) array, got {dv}")
        self._xv[3:6] += dv

    # -- stepping ---------------------------------------------------------------------------

    @property
    def time(self) -> float:
        return self._time

    def step(self, command, duration: float) -> Truth:
        """Track `command` (9,) (position, velocity, acceleration of the vehicle at the
        current time, held with its acceleration) for `duration` [s], a whole number of
        flight-control periods."""
        position, velocity, acceleration = split_action(command)
        ticks = round(duration / self.control_period)
        if ticks < 1 or abs(ticks * self.control_period - duration) > 1e-9:
            raise ValueError(
                f"duration: must be a positive multiple of {self.control_period} s, got {duration}"
            )
        p = self.params
        tau = self.control_period * np.arange(ticks)[:, None]
        issued = np.hstack(
            [
                position + velocity * tau + 0.5 * acceleration * tau * tau,
                velocity + acceleration * tau,
                np.broadcast_to(acceleration, (ticks, 3)),
            ]
        )
        # transport delay: the flight controller sees what was issued delay_ticks earlier
        queue = np.vstack([self._pending, issued])
        commands = queue[:ticks]
        self._pending = queue[ticks:]
        if p.wind.w20_effective > 0.0:
            altitude = max(-float(self._xv[2]), 1.0)
            airspeed = float(np.linalg.norm(self._xv[3:6] - self._wind_now))
            winds = np.ascontiguousarray(
                self._wind.sample(ticks, self.control_period, altitude, airspeed)
            )
        else:  # no turbulence: the steady wind, without running the filters
            winds = np.tile(p.wind.steady_velocity, (ticks, 1))
        hook_velocities = np.empty((ticks, 3))
        attitudes = np.empty((ticks, 4))
        status, tick = _advance_ticks(
            self._xv,
            self._pveh,
            p.vehicle_mode == "held",
            self._px,
            self._pv,
            p.cable.node_mass,
            self._xl,
            self._pload,
            np.ascontiguousarray(commands),
            winds,
            self._fc_state,
            self._pfc,
            self.control_period,
            p.gravity,
            p.cable.segment_length,
            self._k,
            self._c,
            self._drag,
            0.5 * p.cable.node_mass * p.gravity,
            self.substeps,
            self.physics_dt,
            self._forces,
            self._tensions,
            self._R,
            self._last_acceleration,
            hook_velocities,
            attitudes,
        )
        if status:
            self._ticks += tick + 1
            self._time = self._ticks * self.control_period
            raise SimulationError(
                f"t = {self._time:.3f} s: {PART_NAMES[status - 1]} became non-finite"
            )
        t0 = self._time
        self._ticks += ticks
        self._time = self._ticks * self.control_period
        self._wind_now = winds[-1]
        self.last_ticks = TickSamples(
            times=t0 + self.control_period * np.arange(1, ticks + 1),
            hook_velocity=hook_velocities,
            vehicle_attitude=attitudes,
            hook_velocity_before=self._hook_velocity_before,
            period=self.control_period,
        )
        self._hook_velocity_before = hook_velocities[-1].copy()
        return self.truth()

    # -- the truth --------------------------------------------------------------------------

    def truth(self) -> Truth:
        xv, xl = self._xv, self._xl
        hp = np.asarray(hook_position(xv, self._pveh))
        hv = np.asarray(hook_velocity(xv, self._pveh))
        attach_pos, attach_vel = np.empty(3), np.empty(3)
        attachment_point(xl, self._pload, np.empty((3, 3)), attach_pos, attach_vel)
        points = self._px.copy()
        points[0], points[-1] = hp, attach_pos
        d = xl[:3] - hp
        dd = xl[3:6] - hv
        r = float(np.linalg.norm(d))
        phi = float(np.arcsin(np.clip(d[1] / r, -1.0, 1.0)))
        theta = float(np.arctan2(d[0], d[2]))
        rdot = float(d @ dd) / r
        phidot = (dd[1] - np.sin(phi) * rdot) / (r * max(np.cos(phi), 1e-9))
        thetadot = (d[2] * dd[0] - d[0] * dd[2]) / max(d[0] ** 2 + d[2] ** 2, 1e-12)
        return Truth(
            time=self._time,
            vehicle_position=xv[0:3].copy(),
            vehicle_velocity=xv[3:6].copy(),
            vehicle_acceleration=self._last_acceleration.copy(),
            vehicle_attitude=xv[6:10].copy(),
            vehicle_rates=xv[10:13].copy(),
            hook_position=hp,
            hook_velocity=hv,
            load_position=xl[0:3].copy(),
            load_velocity=xl[3:6].copy(),
            load_attitude=xl[6:10].copy(),
            load_rates=xl[10:13].copy(),
            attachment_position=attach_pos,
            cable_points=points,
            cable_tension=self._tensions.copy(),
            swing_angles=np.array([theta, phi]),
            swing_rates=np.array([thetadot, phidot]),
            vehicle_force=-xv[13] * quaternion_to_matrix(xv[6:10])[:, 2],
        )

    def mechanical_energy(self) -> float:
        """Kinetic + gravitational + elastic energy of the line and the bucket [J] (the
        vehicle's excluded: it is driven), for conservation tests."""
        p = self.params
        g, m_node = p.gravity, p.cable.node_mass
        nodes = slice(1, p.cable.segments)
        energy = 0.5 * m_node * float(np.sum(self._pv[nodes] ** 2))
        energy -= m_node * g * float(np.sum(self._px[nodes, 2]))
        xl = self._xl
        m_load = self._pload[0]
        inertia = p.load.inertia
        energy += 0.5 * m_load * float(xl[3:6] @ xl[3:6]) - m_load * g * float(xl[2])
        energy += 0.5 * float(np.sum(inertia * xl[10:13] ** 2))
        d = np.diff(self.truth().cable_points, axis=0)
        stretch = np.maximum(np.linalg.norm(d, axis=1) - p.cable.segment_length, 0.0)
        return energy + 0.5 * self._k * float(np.sum(stretch**2))
