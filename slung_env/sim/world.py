"""The world stepper: vehicle, flight controller, flexible line, bucket and wind, together.

One `World` owns the state and advances it with a fixed physics step, a whole number of steps
per flight-control period. The flight controller runs at its own rate (100 Hz) and holds its
thrust and moment commands over that period; the wind is sampled once per period. The hot
loop (vehicle, line, bucket over the steps of one period) is one compiled kernel.

Two line integrators (`WorldParams.line_integrator`):

- "explicit", the reference: semi-implicit Euler for everything (velocities from the forces at
  the start of the step, positions from the new velocities: symplectic for the line and the
  bucket's translation), the tensions from the state at the start (`chain_forces`). The step
  is `time_step_safety` of the line's explicit stability limit (`CableParams.
  stable_time_step`, set by its dampers on the light nodes): 0.56 ms for 5 segments.
- "implicit", the default: the line's axial spring-damper implicit, so that the step is set
  by accuracy, `implicit_time_step` (5 ms; for long chains also `time_step_safety` of
  `CableParams.transverse_time_step`). The vehicle takes the same step (the explicit path's
  2 ms cap on it is not needed: its rotor lags are integrated exactly, the rest is slow).
  Each step is a half-step drift, a kick and a half-step drift (Stormer-Verlet, position
  form) of the line's nodes and the bucket:
  1. the nodes and the bucket drift half a step, the hook is put half a step on at its
     velocity; the segments' directions t_s, stretches and drag are taken there;
  2. every force but the tensions kicks: the vehicle takes its `vehicle_step` (with the
     line's drag and the half segment's weight at the hook), the bucket its `load_kick`,
     the nodes their drag and gravity. These are the free velocities v*;
  3. the tensions solve the tridiagonal complementarity problem of cable.py: stiffness on
     the stretch averaged over the step with weight theta on its end (theta = 1/2: the
     implicit midpoint rule for the axial modes, which leaves the bounce mode's damping
     as the damper makes it), damper on the stretch rate at the end (backward Euler: it
     damps the overdamped node modes at any step). The end masses along the segment are the
     vehicle's at its hook and the bucket's at its lid, with their rotation about the centre
     of mass: 1/m_eff = 1/m + (r x t)^T I^-1 (r x t);
  4. the tensions' impulses are added (the bodies' steps are affine in the line's force, so
     this is their step with the tension in it, to round-off) and the nodes and the bucket
     drift the second half.

Why this form. The fastest modes of the chain are the node-by-node axial ones: treated
implicitly, they no longer bound the step, and linearized along the frozen directions they
cost one O(n) tridiagonal solve per step instead of 9 times as many explicit steps. What stays
explicit (gravity, drag, the bodies' other forces, the sideways pull of a tension on a turning
segment, `CableParams.transverse_time_step`) is slow. The half steps make the reported state
consistent: semi-implicit Euler's velocities lag its positions by half a step, so the energy
it reports swings by dt / 2 times the power of gravity on the swinging bucket, 0.2% of the
swing's energy at 5 ms (the energy test allows 0.1%); the position form reports both at the
same instants, second order for the line and the bucket (energy within 1e-5 of the swing's
at 5 ms). An inextensible line (position-level constraints) was not chosen: the nylon's
stretch, the bounce mode and the jerk when a slack line snaps taut are part of the model.
The vehicle stays semi-implicit Euler (vehicle.py), first order: in the kicked hover the load
departs from the explicit's by about 0.9 mm per ms of step over the bench's 20 s (4.4 mm at
5 ms), small against the 1.6 cm the 5-segment line is off from a 40-segment one (bench.py).

`vehicle_mode="held"` pins the vehicle (the hook stays where it is), for tests of the line and
the load alone. The truth (`World.truth()`) is what sensors and metrics read; controllers see
it only through the sensing layer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numba import njit

from slung_env.frames import quaternion_to_matrix
from slung_env.observation import split_action
from slung_env.sim.cable import (
    AIR_DENSITY,
    CableParams,
    chain_forces,
    line_geometry_and_drag,
    solve_tensions,
    tension_system,
)
from slung_env.sim.flight_controller import (
    FC_STATE_SIZE,
    FlightControllerParams,
    disturbance_estimate,
    fc_compute,
)
from slung_env.sim.load import (
    LOAD_STATE_SIZE,
    P_AXIAL,
    P_CROSS,
    LoadParams,
    attachment_point,
    lid_impulse,
    lid_inverse_mass,
    load_drift,
    load_kick,
    load_step,
)
from slung_env.sim.rigid_body import quat_to_matrix, rotate_quaternion
from slung_env.sim.vehicle import (
    P_AIR_DENSITY,
    P_DRAG_AREA,
    P_GRAVITY,
    P_HOOK_OFFSET,
    X_POS,
    X_QUAT,
    X_THRUST,
    VehicleParams,
    hook_position,
    hook_velocity,
    hover_state,
    vehicle_step,
)
from slung_env.sim.vehicle import P_IXX as P_VEH_IXX
from slung_env.sim.vehicle import P_IYY as P_VEH_IYY
from slung_env.sim.vehicle import P_IZZ as P_VEH_IZZ
from slung_env.sim.vehicle import P_MASS as P_VEH_MASS
from slung_env.sim.wind import WindField, WindParams

VehicleMode = Literal["free", "held"]
LineIntegrator = Literal["explicit", "implicit"]
LINE_INTEGRATORS = ("explicit", "implicit")
PART_NAMES = ("the vehicle", "the cable", "the load")
# physics steps per flight-control period, at most: a 0.5 us step. 20x the finest line in
# use (the bench's 40-segment explicit reference takes 1032; the default implicit line 2, the
# explicit one 18), and already about 2x slower than real time for a 5-segment line at
# ~1 us per step. A count beyond it comes from parameters the model is not meant for (a
# 1e-6 m line needed 8e11: World.step never returned) and is refused when the World is built.
MAX_SUBSTEPS = 20_000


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
    # fraction of the line's explicit stability limit (exact for the linear chain); with the
    # implicit line, of its transverse limit (CableParams.transverse_time_step)
    time_step_safety: float = 0.8
    vehicle_mode: VehicleMode = "free"
    # how the line's axial spring-damper is integrated (module docstring): "explicit" (the
    # reference; step 0.56 ms for 5 segments) or "implicit" (step `implicit_time_step`)
    line_integrator: LineIntegrator = "implicit"
    # [s] the implicit line's physics step, at most, rounded to a whole number per
    # flight-control period. 5 ms: in the kicked hover the load stays within 2 cm of a
    # 40-segment explicit line (1.9 cm measured, bench.py; 10 ms gives 2.2 cm)
    implicit_time_step: float = 0.005
    # [-] weight of the step's end in the stretch the stiffness acts on, in [1/2, 1]: 1/2 is
    # the implicit midpoint rule (no numerical damping of the bounce mode); 1 also damps the
    # fastest modes, and the bounce mode by a damping ratio of about w dt / 4
    implicit_theta: float = 0.5

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gravity) and self.gravity > 0):
            raise ValueError(f"gravity: must be a finite number > 0, got {self.gravity!r}")
        if not (np.isfinite(self.command_delay) and self.command_delay >= 0):
            raise ValueError(f"command_delay: must be >= 0 [s], got {self.command_delay!r}")
        if not (0 < self.time_step_safety <= 1):
            raise ValueError(f"time_step_safety: must lie in (0, 1], got {self.time_step_safety!r}")
        if self.vehicle_mode not in ("free", "held"):
            raise ValueError(f"vehicle_mode: must be 'free' or 'held', got {self.vehicle_mode!r}")
        if self.line_integrator not in LINE_INTEGRATORS:
            raise ValueError(
                f"line_integrator: must be one of {', '.join(map(repr, LINE_INTEGRATORS))}, "
                f"got {self.line_integrator!r}"
            )
        if not (np.isfinite(self.implicit_time_step) and self.implicit_time_step > 0):
            raise ValueError(
                f"implicit_time_step: must be a finite number > 0 [s], got "
                f"{self.implicit_time_step!r}"
            )
        if not (0.5 <= self.implicit_theta <= 1.0):
            raise ValueError(f"implicit_theta: must lie in [0.5, 1], got {self.implicit_theta!r}")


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


class KernelParams(NamedTuple):
    """A World's constants, as its compiled step reads them (`World.kernel_params`); SI units."""

    vehicle: np.ndarray  # (VEHICLE_PARAM_SIZE,) VehicleParams.vector(), the world's gravity
    controller: np.ndarray  # (FC_PARAM_SIZE,) FlightControllerParams.vector()
    load: np.ndarray  # (9,) LoadParams.vector() with half a node's mass at the lid
    held: bool  # the vehicle is pinned (WorldParams.vehicle_mode == "held")
    node_mass: float  # [kg] of each internal node of the line
    segment_length: float  # [m] unstretched, l0
    stiffness: float  # [N/m] of a segment, k
    damping: float  # [N s/m] of a segment, c
    drag_factor: float  # [kg/m] 1/2 rho C_D d l0 of a segment
    half_segment_weight: float  # [N] the top half segment's weight, carried by the hook
    gravity: float  # [m/s^2]
    control_period: float  # [s] of the flight controller
    substeps: int  # physics steps per control period
    dt: float  # [s] the physics step, control_period / substeps
    implicit: bool  # WorldParams.line_integrator == "implicit"
    theta: float  # [-] WorldParams.implicit_theta


class _ImplicitScratch(NamedTuple):
    """Work arrays of `_advance_implicit` for a line of n segments (allocated once per call
    of `_advance_ticks`)."""

    tangents: np.ndarray  # (n, 3)
    stretch: np.ndarray  # (n,)
    free_rates: np.ndarray  # (n,)
    work: np.ndarray  # (n, 5)
    active: np.ndarray  # (n,) bool
    vectors: np.ndarray  # (13,)
    rotations: np.ndarray  # (2, 3, 3)


@njit(cache=True)
def _advance_ticks(
    kp,
    xv,
    px,
    pv,
    xl,
    fc_state,
    forces,
    tensions,
    R,
    commands,
    winds,
    acceleration,
    tick_hook_velocity,
    tick_attitude,
):
    """Fly len(commands) flight-control periods: at each, the flight controller turns the
    command (9,) into rotor commands that `_advance` (explicit line) or `_advance_implicit`
    holds over kp.substeps physics steps of kp.dt.

    kp : KernelParams. The state, advanced in place: xv (17,) vehicle, px, pv (n+1, 3) line
    points and velocities, xl (14,) bucket, fc_state (FC_STATE_SIZE,), tensions (n,) [N];
    scratch forces (n+1, 3), R (3, 3). commands : (ticks, 9); winds : (ticks, 3) the wind of
    each period. Writes acceleration (3,), the vehicle's mean acceleration over the last
    period, and per period tick_hook_velocity (ticks, 3) [m/s] and tick_attitude (ticks, 4),
    the vehicle's quaternion. Returns (status, tick): status 0, or 1 + the part.
    """
    thrust = 0.0
    moments = np.zeros(3)
    v_before = np.empty(3)
    n = px.shape[0] - 1
    scratch = _ImplicitScratch(
        np.empty((n, 3)),
        np.empty(n),
        np.empty(n),
        np.empty((n, 5)),
        np.empty(n, dtype=np.bool_),
        np.empty(13),
        np.empty((2, 3, 3)),
    )
    for tick in range(commands.shape[0]):
        if not kp.held:
            thrust, moments = fc_compute(
                xv, commands[tick], fc_state, kp.controller, kp.vehicle, kp.control_period
            )
        for i in range(3):
            v_before[i] = xv[3 + i]
        if kp.implicit:
            status = _advance_implicit(
                kp, xv, px, pv, xl, thrust, moments, winds[tick], forces, tensions, R, scratch
            )
        else:
            status = _advance(kp, xv, px, pv, xl, thrust, moments, winds[tick], forces, tensions, R)
        if status:
            return status, tick
        for i in range(3):
            acceleration[i] = (xv[3 + i] - v_before[i]) / kp.control_period
        hv = hook_velocity(xv, kp.vehicle)
        for i in range(3):
            tick_hook_velocity[tick, i] = hv[i]
        for i in range(4):
            tick_attitude[tick, i] = xv[6 + i]
    return 0, -1


@njit(cache=True)
def _advance(kp, xv, px, pv, xl, thrust, moments, wind, forces, tensions, R):
    """Advance everything over kp.substeps steps of kp.dt (the explicit line) under the rotor
    commands thrust [N], moments (3,) [N m] and the wind (3,) [m/s]; returns 0 or 1 + the
    failing part. Arguments as `_advance_ticks`'."""
    pveh, pload, gravity, dt, substeps = kp.vehicle, kp.load, kp.gravity, kp.dt, kp.substeps
    node_mass = kp.node_mass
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
        chain_forces(
            px, pv, wind, kp.segment_length, kp.stiffness, kp.damping, kp.drag_factor, forces,
            tensions,
        )  # fmt: skip
        for i in range(3):
            hook_force[i] = forces[0, i]
            attach_force[i] = forces[n, i]
        hook_force[2] += kp.half_segment_weight
        if not kp.held:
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
def _hook_kinematics(xv, pveh, R, position, velocity):
    """Hook position and velocity (3,) each (as `hook_position`, `hook_velocity`, without
    allocating) from the vehicle's rotation R (3, 3), body -> NED."""
    r0, r1, r2 = pveh[P_HOOK_OFFSET], pveh[P_HOOK_OFFSET + 1], pveh[P_HOOK_OFFSET + 2]
    w0, w1, w2 = xv[10], xv[11], xv[12]
    c0 = w1 * r2 - w2 * r1
    c1 = w2 * r0 - w0 * r2
    c2 = w0 * r1 - w1 * r0
    for i in range(3):
        position[i] = xv[i] + R[i, 0] * r0 + R[i, 1] * r1 + R[i, 2] * r2
        velocity[i] = xv[3 + i] + R[i, 0] * c0 + R[i, 1] * c1 + R[i, 2] * c2


@njit(cache=True)
def _hook_inverse_mass(pveh, R, t):
    """Inverse mass [1/kg] of the vehicle at its hook along the unit vector t (3,) NED:
    1/m + (r x a)^T I^-1 (r x a), a = R^T t, r the hook offset (body), R (3, 3) body -> NED."""
    a0 = R[0, 0] * t[0] + R[1, 0] * t[1] + R[2, 0] * t[2]
    a1 = R[0, 1] * t[0] + R[1, 1] * t[1] + R[2, 1] * t[2]
    a2 = R[0, 2] * t[0] + R[1, 2] * t[1] + R[2, 2] * t[2]
    r0, r1, r2 = pveh[P_HOOK_OFFSET], pveh[P_HOOK_OFFSET + 1], pveh[P_HOOK_OFFSET + 2]
    c0 = r1 * a2 - r2 * a1
    c1 = r2 * a0 - r0 * a2
    c2 = r0 * a1 - r1 * a0
    return (
        1.0 / pveh[P_VEH_MASS]
        + c0 * c0 / pveh[P_VEH_IXX]
        + c1 * c1 / pveh[P_VEH_IYY]
        + c2 * c2 / pveh[P_VEH_IZZ]
    )


@njit(cache=True)
def _vehicle_hook_impulse(xv, q0, R0, force, pveh, dt):
    """Add to a vehicle just stepped by `vehicle_step` what a further hook force (3,) [N] NED
    over that step would have done, exactly (the step is affine in the hook force): velocity
    dt F / m, position dt^2 F / m, rates dt I^-1 (r x R0^T F), and the attitude re-rotated
    from q0 (4,) (the quaternion before the step) by the new rates. R0 (3, 3): the rotation
    at q0, the one `vehicle_step` resolved the hook force with."""
    m = pveh[P_VEH_MASS]
    for i in range(3):
        dv = dt * force[i] / m
        xv[3 + i] += dv
        xv[i] += dt * dv
    fb0 = R0[0, 0] * force[0] + R0[1, 0] * force[1] + R0[2, 0] * force[2]
    fb1 = R0[0, 1] * force[0] + R0[1, 1] * force[1] + R0[2, 1] * force[2]
    fb2 = R0[0, 2] * force[0] + R0[1, 2] * force[1] + R0[2, 2] * force[2]
    r0, r1, r2 = pveh[P_HOOK_OFFSET], pveh[P_HOOK_OFFSET + 1], pveh[P_HOOK_OFFSET + 2]
    xv[10] += dt * (r1 * fb2 - r2 * fb1) / pveh[P_VEH_IXX]
    xv[11] += dt * (r2 * fb0 - r0 * fb2) / pveh[P_VEH_IYY]
    xv[12] += dt * (r0 * fb1 - r1 * fb0) / pveh[P_VEH_IZZ]
    for i in range(4):
        xv[6 + i] = q0[i]
    rotate_quaternion(xv[6:10], xv[10], xv[11], xv[12], dt)


@njit(cache=True)
def _advance_implicit(kp, xv, px, pv, xl, thrust, moments, wind, forces, tensions, R, scratch):
    """`_advance` with the line's axial spring-damper implicit (module docstring); scratch:
    an `_ImplicitScratch` of the line."""
    pveh, pload, gravity, dt, substeps = kp.vehicle, kp.load, kp.gravity, kp.dt, kp.substeps
    held, theta = kp.held, kp.theta
    tangents, stretch, free_rates = scratch.tangents, scratch.stretch, scratch.free_rates
    work, active = scratch.work, scratch.active
    n = px.shape[0] - 1
    hook_force = scratch.vectors[0:3]
    attach_force = scratch.vectors[3:6]
    point = scratch.vectors[6:9]
    q_vehicle = scratch.vectors[9:13]
    Rv = scratch.rotations[0]
    R_end = scratch.rotations[1]
    max_passes = 3 * n + 10
    w_node = 1.0 / kp.node_mass
    half = 0.5 * dt
    for step in range(substeps + 1):
        # checked at the start of every step, so the part that went non-finite first is named
        status = _non_finite_part(xv, px, pv, xl)
        if status or step == substeps:
            return status
        # the ends' velocities at the start of the step; drift half a step to the midpoint
        quat_to_matrix(xv[6:10], Rv)
        _hook_kinematics(xv, pveh, Rv, px[0], pv[0])
        attachment_point(xl, pload, R, point, pv[n])
        for i in range(3):
            px[0, i] += half * pv[0, i]
        for j in range(1, n):
            for i in range(3):
                px[j, i] += half * pv[j, i]
        load_drift(xl, half)
        attachment_point(xl, pload, R, px[n], point)  # R: the bucket's rotation, midpoint
        # the geometry at the midpoint (drag from the velocities at the start)
        line_geometry_and_drag(
            px, pv, wind, kp.segment_length, kp.drag_factor, forces, tangents, stretch
        )
        for s in range(n):
            rate = (
                tangents[s, 0] * (pv[s + 1, 0] - pv[s, 0])
                + tangents[s, 1] * (pv[s + 1, 1] - pv[s, 1])
                + tangents[s, 2] * (pv[s + 1, 2] - pv[s, 2])
            )
            stretch[s] -= (1.0 - theta) * half * rate  # e at the midpoint -> the base stretch
        w_hook = 0.0 if held else _hook_inverse_mass(pveh, Rv, tangents[0])
        w_lid = lid_inverse_mass(pload, R, tangents[n - 1])
        # every force but the tensions, explicitly: the vehicle's step and the bucket's and
        # nodes' kicks leave the free velocities v* (the ends' in pv[0], pv[n])
        for i in range(3):
            hook_force[i] = forces[0, i]
            attach_force[i] = forces[n, i]
        hook_force[2] += kp.half_segment_weight
        if not held:
            for i in range(4):
                q_vehicle[i] = xv[6 + i]
            vehicle_step(xv, thrust, moments, hook_force, wind, pveh, dt)
            quat_to_matrix(xv[6:10], R_end)
            _hook_kinematics(xv, pveh, R_end, point, pv[0])
        load_kick(xl, attach_force, wind, gravity, pload, dt, R)
        attachment_point(xl, pload, R_end, point, pv[n])
        for j in range(1, n):
            for i in range(3):
                pv[j, i] += dt * forces[j, i] * w_node
            pv[j, 2] += dt * gravity
        for s in range(n):
            free_rates[s] = (
                tangents[s, 0] * (pv[s + 1, 0] - pv[s, 0])
                + tangents[s, 1] * (pv[s + 1, 1] - pv[s, 1])
                + tangents[s, 2] * (pv[s + 1, 2] - pv[s, 2])
            )
        tension_system(
            tangents, stretch, free_rates, w_hook, w_lid, w_node, kp.stiffness, kp.damping,
            theta * half, dt, work,
        )  # fmt: skip
        solve_tensions(work, tensions, active, max_passes)
        # the tensions' impulses (the bodies' steps are affine in the line's force), then the
        # second half drift at the new velocities
        if not held:
            for i in range(3):
                point[i] = tensions[0] * tangents[0, i]
            _vehicle_hook_impulse(xv, q_vehicle, Rv, point, pveh, dt)
        for i in range(3):
            point[i] = -tensions[n - 1] * tangents[n - 1, i]
        lid_impulse(xl, R, point, pload, dt)
        load_drift(xl, half)
        for j in range(1, n):
            for i in range(3):
                pv[j, i] += (
                    dt
                    * w_node
                    * (tensions[j] * tangents[j, i] - tensions[j - 1] * tangents[j - 1, i])
                )
                px[j, i] += half * pv[j, i]
    return 0


@njit(cache=True)
def _non_finite_part(xv, px, pv, xl):
    """`_first_non_finite` without temporaries: 0, or 1 (vehicle), 2 (nodes), 3 (load)."""
    for i in range(xv.shape[0]):
        if not np.isfinite(xv[i]):
            return 1
    n = px.shape[0] - 1
    for j in range(1, n):
        for i in range(3):
            if not (np.isfinite(px[j, i]) and np.isfinite(pv[j, i])):
                return 2
    for i in range(xl.shape[0]):
        if not np.isfinite(xl[i]):
            return 3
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


def _quaternion_from_z(axis: np.ndarray) -> np.ndarray:
    """The unit quaternion (4,) (scalar first) of the smallest rotation taking body z
    (0, 0, 1) to the unit vector `axis` (3,), NED."""
    w = 1.0 + axis[2]
    q = np.array([w, -axis[1], axis[0], 0.0])  # (1 + z.a, z x a)
    return q / np.linalg.norm(q)


def physics_substeps(p: WorldParams) -> int:
    """The physics steps per flight-control period of a World of `p` (module docstring).

    Raises ValueError naming the parameters that set the step, the count and the bound when
    the count exceeds MAX_SUBSTEPS (instead of a World.step that does not return).
    """
    cable = p.cable
    control_period = 1.0 / p.controller.rate
    if p.line_integrator == "implicit":
        # the static tension of the top segment (bucket, half a segment at the lid and the
        # internal nodes) sets the transverse limit
        end_mass = p.load.mass + 0.5 * cable.node_mass
        top = (end_mass + cable.node_mass * (cable.segments - 1)) * p.gravity
        limit = min(p.implicit_time_step, p.time_step_safety * cable.transverse_time_step(top))
        substeps = float(np.ceil(control_period / limit * (1.0 - 1e-12)))
    else:
        limit = min(cable.stable_time_step(p.load.mass), 0.002)  # 2 ms also bounds the vehicle's
        substeps = float(np.ceil(control_period / (p.time_step_safety * limit)))
    if not substeps <= MAX_SUBSTEPS:  # also NaN
        _refuse_substeps(p, substeps, control_period)
    return max(1, int(substeps))


def _refuse_substeps(p: WorldParams, substeps: float, control_period: float) -> None:
    """The ValueError of `physics_substeps`: the count, the bound and what sets the step."""
    c = p.cable
    line = (
        f"cable.length={c.length!r} m, cable.segments={c.segments!r}, "
        f"cable.linear_density={c.linear_density!r} kg/m"
    )
    if p.line_integrator == "implicit":
        cause = (
            f"implicit_time_step={p.implicit_time_step!r} s and the line's transverse limit "
            f"(time_step_safety={p.time_step_safety!r}, {line}, load.mass={p.load.mass!r} kg)"
        )
    else:
        cause = (
            f"the explicit line's stability limit (time_step_safety={p.time_step_safety!r}, "
            f"{line}, cable.axial_stiffness={c.axial_stiffness!r} N, "
            f"cable.damping_ratio={c.damping_ratio!r}, load.mass={p.load.mass!r} kg); "
            "line_integrator='implicit' lifts it"
        )
    raise ValueError(
        f"substeps: the {p.line_integrator} line needs {substeps:.0f} physics steps per "
        f"flight-control period ({control_period} s), more than the bound {MAX_SUBSTEPS}; "
        f"set by {cause}"
    )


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
        self._implicit = p.line_integrator == "implicit"
        self._theta = float(p.implicit_theta)
        self.substeps = physics_substeps(p)
        self.physics_dt = self.control_period / self.substeps
        self._delay_ticks = round(p.command_delay / self.control_period)
        self._R = np.empty((3, 3))
        self._forces = np.empty((cable.segments + 1, 3))
        self._tensions = np.zeros(cable.segments)
        self.kernel_params = KernelParams(
            vehicle=self._pveh,
            controller=self._pfc,
            load=self._pload,
            held=p.vehicle_mode == "held",
            node_mass=float(cable.node_mass),
            segment_length=float(cable.segment_length),
            stiffness=float(self._k),
            damping=float(self._c),
            drag_factor=float(self._drag),
            half_segment_weight=float(0.5 * cable.node_mass * p.gravity),
            gravity=float(p.gravity),
            control_period=float(self.control_period),
            substeps=int(self.substeps),
            dt=float(self.physics_dt),
            implicit=self._implicit,
            theta=self._theta,
        )
        self.reset(np.array([0.0, 0.0, -20.0]), seed=seed)

    # -- set-up -----------------------------------------------------------------------------

    def reset(self, load_position, seed: int | None = None) -> Truth:
        """Hover with the load hanging at rest at `load_position` (3,) NED, line at its
        static stretch; t = 0. In a steady wind the line starts at its static lean
        (`_steady_line`): the vehicle upwind of the load, each segment along the weight and
        drag it carries, the bucket along the last segment, and the flight controller's
        disturbance observer at the line's and the air's steady pull, so an episode in wind
        starts in the steady state a hover in that wind settles to (the gusts aside)."""
        p = self.params
        cable, g = p.cable, p.gravity
        load_position = np.asarray(load_position, dtype=np.float64)
        if load_position.shape != (3,) or not np.all(np.isfinite(load_position)):
            raise ValueError(f"load_position: expected a finite (3,) array, got {load_position}")
        n = cable.segments
        # static stretch of each segment from the weight hanging below it
        below = self._pload[0] + cable.node_mass * np.arange(n - 1, -1, -1)
        line_weight = (self._pload[0] + cable.node_mass * (n - 1) + 0.5 * cable.node_mass) * g
        hook_offset = np.asarray(p.vehicle.hook_offset, dtype=np.float64)
        self._xl = np.zeros(LOAD_STATE_SIZE)
        self._xl[:3] = load_position
        self._xl[6] = 1.0
        steady = p.wind.steady_velocity
        pull = np.zeros(3)  # the horizontal force the line and the air put on the vehicle
        if np.any(steady != 0.0):
            nodes, attitude, tensions, pull = self._steady_line(steady)
            self._xl[6:10] = attitude
            lid = load_position - quaternion_to_matrix(attitude)[:, 2] * p.load.attachment_height
            self._px = nodes + (lid - nodes[-1])
            hook = self._px[0].copy()
            self._tensions[:] = tensions
        else:
            lengths = cable.segment_length + g * below / self._k
            attach = load_position - np.array([0.0, 0.0, p.load.attachment_height])
            hook = attach - np.array([0.0, 0.0, np.sum(lengths)])
            self._px = np.zeros((n + 1, 3))
            self._px[:, :] = hook
            self._px[1:, 2] += np.cumsum(lengths)
            self._tensions[:] = below * g
        self._xv = hover_state(hook - hook_offset, self._pveh, extra_weight=line_weight)
        if np.any(pull != 0.0):
            # tilted into the wind: the thrust holds the weight, the line's pull and the drag
            # (the offset hook's trim moment of `hover_state` is kept; it is small)
            held = pull + np.array([0.0, 0.0, self._xv[X_THRUST]])
            self._xv[X_QUAT] = _quaternion_from_z(held / np.linalg.norm(held))
            self._xv[X_THRUST] = np.linalg.norm(held)
            self._xv[X_POS] = hook - quaternion_to_matrix(self._xv[X_QUAT]) @ hook_offset
        self._pv = np.zeros((n + 1, 3))
        self._fc_state = np.zeros(FC_STATE_SIZE)
        if p.controller.adaptive:
            # start the observer at its steady state (d_hat = z at rest): the line's pull
            # beyond any known feedforward, and the steady wind's, per unit vehicle mass
            unknown = line_weight - p.controller.load_weight_feedforward
            self._fc_state[2] = unknown / p.vehicle.mass
            self._fc_state[:2] = pull[:2] / p.vehicle.mass
        self._time = 0.0
        self._ticks = 0
        self._last_acceleration = np.zeros(3)
        hold = np.concatenate([self._xv[:3], np.zeros(6)])
        self._pending = np.tile(hold, (self._delay_ticks, 1))  # commands not yet seen
        self._wind = WindField(p.wind, np.random.default_rng(seed))
        self._wind_now = np.zeros(3)
        self._hook_velocity_before = np.zeros(3)
        self.last_ticks: TickSamples | None = None
        return self.truth()

    def _steady_line(self, wind: np.ndarray, iterations: int = 8):
        """The line at rest in the steady `wind` (3,) [m/s], NED: node positions (n+1, 3)
        from the hook (node 0 at the origin), the bucket's attitude (4,), the segment
        tensions (n,) [N] and the horizontal force (3,) [N] on the vehicle (the line's pull,
        half the top segment's drag and the fuselage's own drag).

        From the bucket up, each segment carries the weight and the drag of everything below
        it and lies along that force; its cross-flow drag depends on its direction, and the
        bucket's drag on its attitude (the pull at the lid balances the bucket's own weight
        and drag, so at rest its axis lies along them), hence a fixed point, converged to
        round-off in a few iterations (the lean is a few degrees)."""
        p = self.params
        cable, g = p.cable, p.gravity
        n = cable.segments
        down = np.array([0.0, 0.0, 1.0])
        directions = np.tile(down, (n, 1))
        rel = -np.asarray(wind, dtype=np.float64)  # the air relative to the line at rest
        axis = down  # the bucket's axis: along its own weight and drag (the lid's pull)
        for _ in range(iterations):
            attitude = _quaternion_from_z(axis)
            R = quaternion_to_matrix(attitude)
            b = R.T @ rel
            cross = np.hypot(b[0], b[1])
            drag_body = np.array(
                [
                    -self._pload[P_CROSS] * cross * b[0],
                    -self._pload[P_CROSS] * cross * b[1],
                    -self._pload[P_AXIAL] * abs(b[2]) * b[2],
                ]
            )
            carried = self._pload[0] * g * down + R @ drag_body  # the bucket (+ half a node)
            axis = carried / np.linalg.norm(carried)
            segment = np.empty((n, 3))  # each segment's cross-flow drag [N] (`segment_drag`)
            for s_ in range(n):
                normal = rel - (rel @ directions[s_]) * directions[s_]
                segment[s_] = -self._drag * np.linalg.norm(normal) * normal
            below = np.empty((n, 3))
            for s_ in range(n - 1, -1, -1):
                carried = carried + 0.5 * segment[s_]  # the lower end's half
                below[s_] = carried
                carried = carried + 0.5 * segment[s_]  # the upper end's half ...
                if s_ > 0:  # ... on an inner node, with its weight
                    carried = carried + cable.node_mass * g * down
            directions = below / np.linalg.norm(below, axis=1)[:, None]
        tensions = np.linalg.norm(below, axis=1)
        lengths = cable.segment_length + tensions / self._k
        nodes = np.zeros((n + 1, 3))
        nodes[1:] = np.cumsum(lengths[:, None] * directions, axis=0)
        vehicle_drag = (
            0.5
            * self._pveh[P_AIR_DENSITY]
            * self._pveh[P_DRAG_AREA : P_DRAG_AREA + 3]
            * np.abs(rel)
            * -rel
        )  # level body axes = NED
        pull = below[0] + 0.5 * segment[0] + vehicle_drag
        pull[2] = 0.0
        return nodes, attitude, tensions, pull

    def disturbance_estimate(self) -> np.ndarray:
        """The flight controller's disturbance observer d_hat (3,) [m/s^2] NED: what the
        vehicle itself estimates of the unmodelled force on it per unit mass."""
        return disturbance_estimate(self._xv, self._fc_state, self._pfc)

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
            *self._kernel_arguments(
                np.ascontiguousarray(commands), winds, hook_velocities, attitudes
            )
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

    def _kernel_arguments(self, commands, winds, hook_velocities, attitudes) -> tuple:
        """The arguments of `_advance_ticks` for this world, in order, around the per-call
        arrays: commands (ticks, 9), winds (ticks, 3) and the outputs hook_velocities
        (ticks, 3), attitudes (ticks, 4)."""
        return (
            self.kernel_params,
            self._xv,
            self._px,
            self._pv,
            self._xl,
            self._fc_state,
            self._forces,
            self._tensions,
            self._R,
            commands,
            winds,
            self._last_acceleration,
            hook_velocities,
            attitudes,
        )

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
