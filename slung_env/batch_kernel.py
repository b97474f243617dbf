"""The compiled step of N slung-load environments at once (`SlungLoadVectorEnv`'s core).

The state of the N environments is a structure of arrays, `BatchState` (one array per
quantity, leading axis = env), and what they share is `BatchConfig`. `step_all` advances every
active env by one guidance period in one call, in parallel over envs (numba `prange`):

1. the command is saturated as `SlungLoadEnv` does (`sim.command_limits`) and fed, through
   the transport delay, to the world: the same compiled physics as `sim.world.World`
   (`_advance_ticks`), the wind from the same compiled Dryden coefficients and filter
   (`sim.wind`), drawn from the env's own turbulence generator;
2. the truth of `World.truth()`, and the maneuver's kicks;
3. in "synthetic" mode the sensing of `sensing.pipeline.LoadSensing`: the navigation errors
   (`navigation_step`), the load UKF's tick predictions (`_predict_ticks`, 4 states or 6 with
   the wind), the frame captures (`synthetic_measurement`) and their delayed results, which
   roll the filter back to the capture time, update it (`swing_update`), apply the wind
   states' reset rule (`wind_guard`) and replay the stored accelerations and velocities;
   every random number comes from the env's own sensing generator in the order of the Python
   reference;
4. the reward (eq. 67's running cost on the truth, trapezoidal over the step), termination
   (ground contact, a non-finite state, a failed estimator) and truncation.

With obstacles, `collide_all` then measures each env's clearance of the load, the line and the
vehicle from its maneuver's obstacles (`maneuvers.obstacles.body_clearance`, with its kernels
`prism_distance` and `prism_segment_distance` in its order, over the env's rows of
`BatchObstacles.table`) and terminates the envs in contact that no other failure ended (the
single env's precedence). A separate call, made only when some maneuver of the batch has
obstacles, so that a batch without them runs the compiled `step_all` it ran before obstacles
existed, unchanged.

Each env's numbers are those of a single `SlungLoadEnv` with the same seed, to round-off
(tests/slung_env/test_vector_env.py); the clearance of a given truth is `body_clearance`'s bit
for bit. A non-finite state stops only its own env (`status`).
Status codes: `STATUS_*` below.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numba.core.errors import NumbaTypeSafetyWarning

from slung_env.maneuvers.obstacles import (
    LOAD_RADIUS,
    VEHICLE_RADIUS,
    prism_distance,
    prism_segment_distance,
)
from slung_env.sensing.load_estimator import _predict_ticks, swing_update, wind_guard
from slung_env.sensing.navigation import navigation_step
from slung_env.sensing.pipeline import synthetic_measurement
from slung_env.sim.command_limits import saturate_command
from slung_env.sim.load import attachment_point
from slung_env.sim.rigid_body import quat_to_matrix
from slung_env.sim.vehicle import hook_position, hook_velocity
from slung_env.sim.wind import _filter, gust_coefficients
from slung_env.sim.world import KernelParams, _advance_ticks

# prange's loop index is unsigned and the typed lists of generators index with int64: the cast
# is exact for any env count
warnings.filterwarnings(
    "ignore", message="unsafe cast from uint64 to int64", category=NumbaTypeSafetyWarning
)

STATUS_OK = 0
# 1, 2, 3: the vehicle, the cable, the load became non-finite (sim.world.PART_NAMES order)
STATUS_ESTIMATOR = 4  # the load UKF's covariance stopped being finite positive definite
STATUS_GROUND = 5  # the vehicle or the load reached the ground (z >= 0)
STATUS_BUFFER = 6  # a sensing buffer overflowed (a bug: the sizes follow from the config)
STATUS_COLLISION = 7  # a clearance < 0: the load, the line or the vehicle met an obstacle


class BatchConfig(NamedTuple):
    """What the N envs share (scalars SI, small arrays). See `SlungLoadVectorEnv`."""

    guidance_period: float  # [s]
    control_period: float  # [s] flight controller
    ticks_per_step: int
    delay_ticks: int  # transport delay of the command [ticks]
    held: bool  # vehicle pinned (WorldParams.vehicle_mode == "held")
    gravity: float  # [m/s^2]
    line_implicit: bool  # WorldParams.line_integrator == "implicit"
    line_theta: float  # its implicitness (World._theta)
    sensing: bool  # False: "true" mode (the truth is the observation)
    navigation_errors: bool
    nav_sigma: np.ndarray  # (3, 3) position [m], velocity [m/s], attitude [rad] sigmas
    nav_tau: np.ndarray  # (3,) [s] their correlation times
    nav_noise_density: float  # [m/s^2/sqrt(Hz)]
    nav_gravity: float  # [m/s^2]
    frame_period: float  # [s]
    latency: float  # [s]
    history: float  # [s] kept UKF snapshots, 2 (latency + frame_period)
    half_diagonal: float  # [rad] of the camera's field of view
    dropout: float  # probability
    noise_angle: float  # [rad] synthetic detection noise per axis
    hook_offset: np.ndarray  # (3,) [m] body
    camera_offset: np.ndarray  # (3,) [m] body
    ukf_Q: np.ndarray  # (n, n) per flight-control period; n = 4, or 6 with the wind states
    ukf_R: np.ndarray  # (2, 2) [rad^2]
    ukf_Wm: np.ndarray  # (2n+1,)
    ukf_Wc: np.ndarray  # (2n+1,)
    ukf_scale: float
    ukf_length: float  # [m]
    ukf_gravity: float  # [m/s^2]
    ukf_exact: bool
    ukf_substeps: int
    ukf_drag_per_mass: float  # [1/m] c / (m + m_line / 2)
    ukf_wind_decay: float  # exp(-control_period / tau)
    ukf_wind_bound: float  # [m/s] the reset rule's bound
    ukf_wind_variance: float  # [(m/s)^2] the wind states' initial variance
    ukf_wind_gate: float  # NIS above which an update leaves the wind alone
    weight_position: np.ndarray  # (6,) [1/m^2] eq. 67
    weight_velocity: np.ndarray  # (6,) [s^2/m^2]
    weight_control: np.ndarray  # (3,) [1/N^2]
    trim: np.ndarray  # (3,) [N] nominal trim force
    speed_limit: float  # [m/s] sim.command_limits
    horizontal_acceleration_limit: float  # [m/s^2]
    vertical_acceleration_limit: float  # [m/s^2]
    position_bound: float  # [m]


class BatchState(NamedTuple):
    """The N envs' state and outputs, leading axis = env (shapes with N omitted)."""

    # world (sim.world.World's attributes, per env)
    xv: np.ndarray  # (17,) vehicle
    px: np.ndarray  # (n+1, 3) line points
    pv: np.ndarray  # (n+1, 3)
    xl: np.ndarray  # (14,) bucket
    fc_state: np.ndarray  # (3,)
    pveh: np.ndarray  # (26,) vehicle parameters
    pfc: np.ndarray  # (12,) flight-controller parameters
    pload: np.ndarray  # (9,) load parameters
    node_mass: np.ndarray  # () [kg]
    l0: np.ndarray  # () [m] segment length
    k: np.ndarray  # () [N/m]
    c: np.ndarray  # () [N s/m]
    drag: np.ndarray  # () [kg/m]
    half_weight: np.ndarray  # () [N]
    substeps: np.ndarray  # () int
    physics_dt: np.ndarray  # () [s]
    forces: np.ndarray  # (n+1, 3) scratch
    tensions: np.ndarray  # (n,) [N]
    R: np.ndarray  # (3, 3) scratch
    last_acceleration: np.ndarray  # (3,)
    pending: np.ndarray  # (delay, 9) commands not yet seen
    ticks: np.ndarray  # () int, flight-control periods since reset
    time: np.ndarray  # () [s]
    steady_wind: np.ndarray  # (3,) [m/s]
    w20: np.ndarray  # () [m/s]
    wind_cos: np.ndarray  # () of the wind direction
    wind_sin: np.ndarray  # ()
    gust: np.ndarray  # (5,) Dryden filter state
    wind_now: np.ndarray  # (3,)
    hook_velocity_before: np.ndarray  # (3,)
    tick_hook_velocity: np.ndarray  # (T, 3) scratch
    tick_attitude: np.ndarray  # (T, 4) scratch
    winds: np.ndarray  # (T, 3) scratch
    commands: np.ndarray  # (T, 9) scratch
    queue: np.ndarray  # (T + delay, 9) scratch
    # kicks
    kick_time: np.ndarray  # (K,) [s]
    kick_velocity: np.ndarray  # (K, 3) [m/s]
    kick_count: np.ndarray  # () int
    kick_next: np.ndarray  # () int
    # the truth (sim.world.Truth)
    truth_time: np.ndarray  # ()
    vehicle_position: np.ndarray  # (3,)
    vehicle_velocity: np.ndarray  # (3,)
    vehicle_acceleration: np.ndarray  # (3,)
    vehicle_attitude: np.ndarray  # (4,)
    vehicle_rates: np.ndarray  # (3,)
    hook_position: np.ndarray  # (3,)
    hook_velocity: np.ndarray  # (3,)
    load_position: np.ndarray  # (3,)
    load_velocity: np.ndarray  # (3,)
    load_attitude: np.ndarray  # (4,)
    load_rates: np.ndarray  # (3,)
    attachment_position: np.ndarray  # (3,)
    cable_points: np.ndarray  # (n+1, 3)
    cable_tension: np.ndarray  # (n,)
    swing_angles: np.ndarray  # (2,)
    swing_rates: np.ndarray  # (2,)
    vehicle_force: np.ndarray  # (3,)
    # sensing (sensing.pipeline.LoadSensing)
    nav_error: np.ndarray  # (3, 3)
    nav_bias: np.ndarray  # (3,)
    ukf_x: np.ndarray  # (n,)
    ukf_P: np.ndarray  # (n, n)
    wind_resets: np.ndarray  # () int, resets of the wind states since reset
    snap_time: np.ndarray  # (S,) ring buffer of the UKF after each tick
    snap_x: np.ndarray  # (S, n)
    snap_P: np.ndarray  # (S, n, n)
    snap_acceleration: np.ndarray  # (S, 3) the tick's measured hook acceleration
    snap_velocity: np.ndarray  # (S, 3) the measured hook velocity at the tick's start
    snap_start: np.ndarray  # () int
    snap_count: np.ndarray  # () int
    pend_capture: np.ndarray  # (M,) [s] frames whose result has not arrived
    pend_ready: np.ndarray  # (M,) [s]
    pend_detected: np.ndarray  # (M,) bool
    pend_u: np.ndarray  # (M, 3)
    pend_attitude: np.ndarray  # (M, 4)
    pend_count: np.ndarray  # () int
    next_capture: np.ndarray  # () [s]
    frames: np.ndarray  # () int
    detections: np.ndarray  # () int
    detection: np.ndarray  # (3,) last applied measurement (zeros before any)
    # the observation (sensing.pipeline.SensedState)
    obs_time: np.ndarray  # ()
    obs_vehicle_position: np.ndarray  # (3,)
    obs_vehicle_velocity: np.ndarray  # (3,)
    obs_vehicle_acceleration: np.ndarray  # (3,)
    obs_vehicle_attitude: np.ndarray  # (4,)
    obs_load_position: np.ndarray  # (3,)
    obs_load_velocity: np.ndarray  # (3,)
    obs_swing_angles: np.ndarray  # (2,)
    obs_swing_rates: np.ndarray  # (2,)
    obs_wind_estimate: np.ndarray  # (3,) [m/s], z = 0
    # reward and episode
    cost: np.ndarray  # (3,) eq. 67 running terms at the current truth
    step_cost: np.ndarray  # (3,) the last step's terms (trapezoid times dt)
    reward: np.ndarray  # ()
    saturated: np.ndarray  # () int
    status: np.ndarray  # () int, STATUS_*
    terminated: np.ndarray  # () bool
    truncated: np.ndarray  # () bool
    elapsed_steps: np.ndarray  # () int
    max_steps: np.ndarray  # () int, the TimeLimit (0: none)
    episode_length: np.ndarray  # () [s]


class BatchObstacles(NamedTuple):
    """The obstacles of the N envs' maneuvers and their clearance (`body_clearance`).

    Apart from `BatchState`: numba's parallel loop takes named tuples of at most 100 fields
    (NUMBA_PARFOR_MAX_TUPLE_SIZE), which BatchState nearly fills.
    """

    # (K, 6) every maneuver's `Obstacles.table`, one after the other (K = 0 without obstacles);
    # env i's maneuver has the rows start[i] : start[i] + count[i]
    table: np.ndarray
    start: np.ndarray  # (N,) int, the first row of env i's maneuver
    count: np.ndarray  # (N,) int, its obstacles (0: none)
    clearance: np.ndarray  # (N,) [m] the smallest of load, line, vehicle (+inf without)
    body: np.ndarray  # (N,) int, which: its index in obstacles.BODIES (-1 without obstacles)
    obstacle: np.ndarray  # (N,) int, the nearest obstacle's index in the maneuver's (-1: none)


@njit(cache=True)
def _world_step(i, s, c, command, rng):
    """`World.step(command, guidance_period)` for env i; returns 0 or 1 + the failing part."""
    T, D, cp = c.ticks_per_step, c.delay_ticks, c.control_period
    queue = s.queue[i]
    for j in range(D):
        queue[j, :] = s.pending[i, j]
    for t in range(T):
        tau = cp * t
        for j in range(3):
            p, v, a = command[j], command[3 + j], command[6 + j]
            queue[D + t, j] = p + v * tau + 0.5 * a * tau * tau
            queue[D + t, 3 + j] = v + a * tau
            queue[D + t, 6 + j] = a
    commands = s.commands[i]
    for t in range(T):
        commands[t, :] = queue[t]
    for j in range(D):
        s.pending[i, j, :] = queue[T + j]
    winds = s.winds[i]
    xv = s.xv[i]
    if s.w20[i] > 0.0:
        altitude = max(-xv[2], 1.0)
        r0, r1, r2 = xv[3] - s.wind_now[i, 0], xv[4] - s.wind_now[i, 1], xv[5] - s.wind_now[i, 2]
        airspeed = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        a_u, b_u, phi_v, low_v, phi_w, low_w, sigma = gust_coefficients(
            cp, altitude, airspeed, s.w20[i]
        )
        noise = np.empty((T, 5))
        for t in range(T):
            for j in range(5):
                noise[t, j] = rng.standard_normal()
        _filter(
            s.gust[i],
            a_u,
            b_u,
            phi_v,
            low_v,
            phi_w,
            low_w,
            sigma,
            s.wind_cos[i],
            s.wind_sin[i],
            noise,
            winds,
        )
        for t in range(T):
            for j in range(3):
                winds[t, j] = s.steady_wind[i, j] + winds[t, j]
    else:
        for t in range(T):
            winds[t, :] = s.steady_wind[i]
    kp = KernelParams(
        s.pveh[i],
        s.pfc[i],
        s.pload[i],
        c.held,
        s.node_mass[i],
        s.l0[i],
        s.k[i],
        s.c[i],
        s.drag[i],
        s.half_weight[i],
        c.gravity,
        cp,
        s.substeps[i],
        s.physics_dt[i],
        c.line_implicit,
        c.line_theta,
    )
    status, tick = _advance_ticks(
        kp, xv, s.px[i], s.pv[i], s.xl[i], s.fc_state[i], s.forces[i], s.tensions[i], s.R[i],
        commands, winds, s.last_acceleration[i], s.tick_hook_velocity[i], s.tick_attitude[i],
    )  # fmt: skip
    if status:
        s.ticks[i] += tick + 1
        s.time[i] = s.ticks[i] * cp
        return status
    s.ticks[i] += T
    s.time[i] = s.ticks[i] * cp
    return 0


@njit(cache=True)
def _truth(i, s):
    """`World.truth()` of env i into the truth arrays."""
    xv, xl = s.xv[i], s.xl[i]
    pveh = s.pveh[i]
    hp = hook_position(xv, pveh)
    hv = hook_velocity(xv, pveh)
    attach_pos, attach_vel = np.empty(3), np.empty(3)
    attachment_point(xl, s.pload[i], np.empty((3, 3)), attach_pos, attach_vel)
    n = s.px.shape[1] - 1
    s.cable_points[i, :, :] = s.px[i]
    s.cable_points[i, 0, :] = hp
    s.cable_points[i, n, :] = attach_pos
    d0, d1, d2 = xl[0] - hp[0], xl[1] - hp[1], xl[2] - hp[2]
    e0, e1, e2 = xl[3] - hv[0], xl[4] - hv[1], xl[5] - hv[2]
    r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    phi = math.asin(min(max(d1 / r, -1.0), 1.0))
    theta = math.atan2(d0, d2)
    rdot = (d0 * e0 + d1 * e1 + d2 * e2) / r
    phidot = (e1 - math.sin(phi) * rdot) / (r * max(math.cos(phi), 1e-9))
    thetadot = (d2 * e0 - d0 * e2) / max(d0 * d0 + d2 * d2, 1e-12)
    s.truth_time[i] = s.time[i]
    for j in range(3):
        s.vehicle_position[i, j] = xv[j]
        s.vehicle_velocity[i, j] = xv[3 + j]
        s.vehicle_acceleration[i, j] = s.last_acceleration[i, j]
        s.vehicle_rates[i, j] = xv[10 + j]
        s.hook_position[i, j] = hp[j]
        s.hook_velocity[i, j] = hv[j]
        s.load_position[i, j] = xl[j]
        s.load_velocity[i, j] = xl[3 + j]
        s.load_rates[i, j] = xl[10 + j]
        s.attachment_position[i, j] = attach_pos[j]
    for j in range(4):
        s.vehicle_attitude[i, j] = xv[6 + j]
        s.load_attitude[i, j] = xl[6 + j]
    s.cable_tension[i, :] = s.tensions[i]
    s.swing_angles[i, 0], s.swing_angles[i, 1] = theta, phi
    s.swing_rates[i, 0], s.swing_rates[i, 1] = thetadot, phidot
    R = np.empty((3, 3))
    quat_to_matrix(xv[6:10], R)
    for j in range(3):
        s.vehicle_force[i, j] = -xv[13] * R[j, 2]


@njit(cache=True)
def _apply_kicks(i, s):
    """`SlungLoadEnv._apply_kicks`: kicks due by the truth's time set the load's velocity."""
    n = s.px.shape[1] - 1
    kicked = False
    while s.kick_next[i] < s.kick_count[i] and (
        s.kick_time[i, s.kick_next[i]] <= s.truth_time[i] + 1e-9
    ):
        velocity = s.kick_velocity[i, s.kick_next[i]]
        for j in range(3):
            change = velocity[j] - s.xl[i, 3 + j]
            for node in range(1, n):
                s.pv[i, node, j] += (node / n) * change
            s.xl[i, 3 + j] = velocity[j]
        s.kick_next[i] += 1
        kicked = True
    if kicked:
        _truth(i, s)


@njit(cache=True)
def _running_cost(i, s, c, ref_vehicle_position, ref_vehicle_velocity, ref_load_position,
                  ref_load_velocity, out):  # fmt: skip
    """eq. 67's running terms (position, velocity, control) at env i's truth."""
    position = 0.0
    velocity = 0.0
    for j in range(3):
        e = s.vehicle_position[i, j] - ref_vehicle_position[j]
        position += e * e * c.weight_position[j]
    for j in range(3):
        e = s.load_position[i, j] - ref_load_position[j]
        position += e * e * c.weight_position[3 + j]
    for j in range(3):
        e = s.vehicle_velocity[i, j] - ref_vehicle_velocity[j]
        velocity += e * e * c.weight_velocity[j]
    for j in range(3):
        e = s.load_velocity[i, j] - ref_load_velocity[j]
        velocity += e * e * c.weight_velocity[3 + j]
    control = 0.0
    for j in range(3):
        e = s.vehicle_force[i, j] - c.trim[j]
        control += e * e * c.weight_control[j]
    out[0], out[1], out[2] = position, velocity, control


@njit(cache=True)
def _observe_truth(i, s):
    """The "true" mode's observation: the truth itself."""
    s.obs_time[i] = s.truth_time[i]
    s.obs_vehicle_position[i, :] = s.vehicle_position[i]
    s.obs_vehicle_velocity[i, :] = s.vehicle_velocity[i]
    s.obs_vehicle_acceleration[i, :] = s.vehicle_acceleration[i]
    s.obs_vehicle_attitude[i, :] = s.vehicle_attitude[i]
    s.obs_load_position[i, :] = s.load_position[i]
    s.obs_load_velocity[i, :] = s.load_velocity[i]
    s.obs_swing_angles[i, :] = s.swing_angles[i]
    s.obs_swing_rates[i, :] = s.swing_rates[i]
    T = s.winds.shape[1]
    s.obs_wind_estimate[i, 0], s.obs_wind_estimate[i, 1] = (
        s.winds[i, T - 1, 0],
        s.winds[i, T - 1, 1],
    )
    s.obs_wind_estimate[i, 2] = 0.0


@njit(cache=True)
def _snap(i, s, j):
    """Ring-buffer slot of env i's j-th kept snapshot."""
    return (s.snap_start[i] + j) % s.snap_time.shape[1]


@njit(cache=True)
def _guard(i, s, c, x, P):
    """The wind states' reset rule on x (n,), P (n, n) in place, counted for env i."""
    if wind_guard(x, P, c.ukf_wind_bound, c.ukf_wind_variance):
        s.wind_resets[i] += 1


@njit(cache=True)
def _update(i, s, c, u, attitude, x, P, x_out, P_out):
    """One camera update of x (n,), P (n, n) with the unit vector u and the capture-time
    navigation attitude, then the wind's reset rule; returns False if the filter refused it."""
    C = np.empty((3, 3))
    quat_to_matrix(attitude, C)
    ok, _ = swing_update(
        x,
        P,
        u,
        C,
        c.hook_offset,
        c.camera_offset,
        c.ukf_length,
        c.ukf_Wm,
        c.ukf_Wc,
        c.ukf_scale,
        c.ukf_R,
        c.ukf_wind_gate,
        x_out,
        P_out,
    )
    if ok:
        _guard(i, s, c, x_out, P_out)
    return ok


@njit(cache=True)
def _predict(c, x, P, accelerations, velocities, xs, Ps):
    """The UKF's tick predictions from x (n,), P (n, n) with `accelerations` (k, 3) and the
    hook velocities at the ticks' starts (k, 3)."""
    return _predict_ticks(
        x.copy(), np.linalg.cholesky(P), accelerations, velocities, c.control_period, c.ukf_Q,
        c.ukf_Wm, c.ukf_Wc, c.ukf_scale, c.ukf_length, c.ukf_gravity, c.ukf_exact,
        c.ukf_substeps, c.ukf_drag_per_mass, c.ukf_wind_decay, xs, Ps,
    )  # fmt: skip


@njit(cache=True)
def _apply_measurement(i, s, c, capture_time, u, attitude):
    """`LoadSensing._apply`: roll back to the capture, update, replay; returns status."""
    for j in range(3):
        s.detection[i, j] = u[j]
    index = -1
    for j in range(s.snap_count[i]):
        if abs(s.snap_time[i, _snap(i, s, j)] - capture_time) < 1e-9:
            index = j
            break
    n = s.ukf_x.shape[1]
    x_new, P_new = np.empty(n), np.empty((n, n))
    if index < 0:  # older than the history: applied now
        if _update(i, s, c, u, attitude, s.ukf_x[i], s.ukf_P[i], x_new, P_new):
            s.ukf_x[i, :] = x_new
            s.ukf_P[i, :, :] = P_new
        return STATUS_OK
    slot = _snap(i, s, index)
    if not _update(i, s, c, u, attitude, s.snap_x[i, slot], s.snap_P[i, slot], x_new, P_new):
        return STATUS_OK  # refused: the filter stays as it was (the reference's rule)
    s.snap_x[i, slot, :] = x_new
    s.snap_P[i, slot, :, :] = P_new
    replay = s.snap_count[i] - index - 1
    if replay == 0:
        s.ukf_x[i, :] = x_new
        s.ukf_P[i, :, :] = P_new
        return STATUS_OK
    accelerations, velocities = np.empty((replay, 3)), np.empty((replay, 3))
    for j in range(replay):
        accelerations[j, :] = s.snap_acceleration[i, _snap(i, s, index + 1 + j)]
        velocities[j, :] = s.snap_velocity[i, _snap(i, s, index + 1 + j)]
    xs, Ps = np.empty((replay, n)), np.empty((replay, n, n))
    if not _predict(c, x_new, P_new, accelerations, velocities, xs, Ps):
        return STATUS_ESTIMATOR
    for j in range(replay):
        slot = _snap(i, s, index + 1 + j)
        s.snap_x[i, slot, :] = xs[j]
        s.snap_P[i, slot, :, :] = Ps[j]
    s.ukf_x[i, :] = xs[replay - 1]
    s.ukf_P[i, :, :] = Ps[replay - 1]
    return STATUS_OK


@njit(cache=True)
def _sense(i, s, c, t0, rng):
    """`LoadSensing.after_step` for env i after a world step that began at t0 [s]."""
    T, cp = c.ticks_per_step, c.control_period
    hv = s.tick_hook_velocity[i]
    accelerations = np.empty((T, 3))
    for t in range(T):
        for j in range(3):
            before = s.hook_velocity_before[i, j] if t == 0 else hv[t - 1, j]
            accelerations[t, j] = (hv[t, j] - before) / cp
    position, velocity = s.obs_vehicle_position[i], s.obs_vehicle_velocity[i]
    acceleration, attitude = s.obs_vehicle_acceleration[i], s.obs_vehicle_attitude[i]
    last = accelerations[T - 1]
    if c.navigation_errors:
        navigation_step(
            s.nav_error[i],
            s.nav_bias[i],
            c.nav_sigma,
            c.nav_tau,
            c.nav_noise_density,
            c.nav_gravity,
            rng,
            s.vehicle_position[i],
            s.vehicle_velocity[i],
            last,
            s.tick_attitude[i, T - 1],
            cp * T,
            position,
            velocity,
            acceleration,
            attitude,
        )
    else:
        position[:] = s.vehicle_position[i]
        velocity[:] = s.vehicle_velocity[i]
        acceleration[:] = last
        attitude[:] = s.tick_attitude[i, T - 1]
    measured, velocities = np.empty((T, 3)), np.empty((T, 3))
    for t in range(T):
        for j in range(3):
            measured[t, j] = accelerations[t, j] + (acceleration[j] - last[j])
            start = s.hook_velocity_before[i, j] if t == 0 else hv[t - 1, j]
            velocities[t, j] = start + (velocity[j] - s.vehicle_velocity[i, j])
    n = s.ukf_x.shape[1]
    xs, Ps = np.empty((T, n)), np.empty((T, n, n))
    _guard(i, s, c, s.ukf_x[i], s.ukf_P[i])
    if not _predict(c, s.ukf_x[i], s.ukf_P[i], measured, velocities, xs, Ps):
        return STATUS_ESTIMATOR
    s.ukf_x[i, :] = xs[T - 1]
    s.ukf_P[i, :, :] = Ps[T - 1]
    size = s.snap_time.shape[1]
    for t in range(T):
        if s.snap_count[i] == size:
            return STATUS_BUFFER
        slot = _snap(i, s, s.snap_count[i])
        s.snap_time[i, slot] = t0 + cp * (t + 1)
        s.snap_x[i, slot, :] = xs[t]
        s.snap_P[i, slot, :, :] = Ps[t]
        s.snap_acceleration[i, slot, :] = measured[t]
        s.snap_velocity[i, slot, :] = velocities[t]
        s.snap_count[i] += 1
    now = s.truth_time[i]
    horizon = now - c.history
    while s.snap_count[i] > 0 and s.snap_time[i, s.snap_start[i]] < horizon:
        s.snap_start[i] = (s.snap_start[i] + 1) % size
        s.snap_count[i] -= 1
    if now >= s.next_capture[i] - 1e-9:
        s.frames[i] += 1
        m = s.pend_count[i]
        if m == s.pend_capture.shape[1]:
            return STATUS_BUFFER
        detected = synthetic_measurement(
            rng,
            s.vehicle_attitude[i],
            s.vehicle_position[i],
            s.attachment_position[i],
            c.camera_offset,
            c.half_diagonal,
            c.dropout,
            c.noise_angle,
            s.pend_u[i, m],
        )
        if detected:
            s.detections[i] += 1
        s.pend_capture[i, m] = now
        s.pend_ready[i, m] = now + c.latency
        s.pend_detected[i, m] = detected
        s.pend_attitude[i, m, :] = attitude
        s.pend_count[i] += 1
        s.next_capture[i] += c.frame_period
    kept = 0
    for m in range(s.pend_count[i]):
        if s.pend_ready[i, m] <= now + 1e-9:
            if s.pend_detected[i, m]:
                status = _apply_measurement(
                    i,
                    s,
                    c,
                    s.pend_capture[i, m],
                    s.pend_u[i, m].copy(),
                    s.pend_attitude[i, m].copy(),
                )
                if status:
                    return status
        else:
            s.pend_capture[i, kept] = s.pend_capture[i, m]
            s.pend_ready[i, kept] = s.pend_ready[i, m]
            s.pend_detected[i, kept] = s.pend_detected[i, m]
            s.pend_u[i, kept, :] = s.pend_u[i, m]
            s.pend_attitude[i, kept, :] = s.pend_attitude[i, m]
            kept += 1
    s.pend_count[i] = kept
    _observe_estimate(i, s, c)
    return STATUS_OK


@njit(cache=True)
def _observe_estimate(i, s, c):
    """`LoadSensing._state`: the load position and velocity the UKF implies."""
    C = np.empty((3, 3))
    quat_to_matrix(s.obs_vehicle_attitude[i], C)
    x = s.ukf_x[i]
    L = c.ukf_length
    th, ph = x[0], x[1]
    st, ct, sp, cph = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
    n = (st * cph, sp, ct * cph)
    J = ((ct * cph, -st * sp), (0.0, cph), (-st * cph, -ct * sp))
    for j in range(3):
        hook = C[j, 0] * c.hook_offset[0] + C[j, 1] * c.hook_offset[1]
        hook += C[j, 2] * c.hook_offset[2]
        s.obs_load_position[i, j] = (s.obs_vehicle_position[i, j] + hook) + L * n[j]
        s.obs_load_velocity[i, j] = s.obs_vehicle_velocity[i, j] + (
            (L * J[j][0]) * x[2] + (L * J[j][1]) * x[3]
        )
    s.obs_swing_angles[i, 0], s.obs_swing_angles[i, 1] = x[0], x[1]
    s.obs_swing_rates[i, 0], s.obs_swing_rates[i, 1] = x[2], x[3]
    if x.shape[0] > 4:
        s.obs_wind_estimate[i, 0], s.obs_wind_estimate[i, 1] = x[4], x[5]
    else:
        s.obs_wind_estimate[i, 0] = s.obs_wind_estimate[i, 1] = 0.0
    s.obs_wind_estimate[i, 2] = 0.0
    s.obs_time[i] = s.truth_time[i]


@njit(cache=True)
def _clearance(i, s, o):
    """`body_clearance` of env i's truth into o.clearance[i], o.body[i], o.obstacle[i].

    The same kernels on the same floats in the same order as `body_clearance` (its
    `_points_kernel` on (load, vehicle), then `_segments_kernel` on hook -> load, each the
    first row on a tie; then the first body of load, line, vehicle on a tie), so the same
    result bit for bit.
    """
    count = o.count[i]
    if count == 0:
        o.clearance[i] = math.inf
        o.body[i] = -1
        o.obstacle[i] = -1
        return
    table = o.table
    start = o.start[i]
    lx, ly, lz = s.load_position[i, 0], s.load_position[i, 1], s.load_position[i, 2]
    vx, vy, vz = s.vehicle_position[i, 0], s.vehicle_position[i, 1], s.vehicle_position[i, 2]
    hx, hy, hz = s.hook_position[i, 0], s.hook_position[i, 1], s.hook_position[i, 2]
    load, load_j = math.inf, -1
    for j in range(count):
        d = prism_distance(lx, ly, lz, table[start + j])[0]
        if d < load:
            load, load_j = d, j
    vehicle, vehicle_j = math.inf, -1
    for j in range(count):
        d = prism_distance(vx, vy, vz, table[start + j])[0]
        if d < vehicle:
            vehicle, vehicle_j = d, j
    line, line_j = math.inf, -1
    for j in range(count):
        d = prism_segment_distance(hx, hy, hz, lx, ly, lz, table[start + j])
        if d < line:
            line, line_j = d, j
    load -= LOAD_RADIUS
    vehicle -= VEHICLE_RADIUS
    value, body, obstacle = load, 0, load_j  # BODIES order: load, line, vehicle
    if line < value:
        value, body, obstacle = line, 1, line_j
    if vehicle < value:
        value, body, obstacle = vehicle, 2, vehicle_j
    o.clearance[i] = value
    o.body[i] = body
    o.obstacle[i] = obstacle


@njit(cache=True)
def _step_env(i, s, c, action, ref_vp, ref_vv, ref_lp, ref_lv, wind_rng, sensing_rng):
    """One guidance period of env i (the module docstring's four parts)."""
    command = np.empty(9)
    s.saturated[i] = saturate_command(
        action,
        command,
        c.speed_limit,
        c.horizontal_acceleration_limit,
        c.vertical_acceleration_limit,
        c.position_bound,
    )
    before = s.cost[i].copy()
    t0 = s.time[i]
    status = _world_step(i, s, c, command, wind_rng)
    if status == STATUS_OK:
        _truth(i, s)
        if c.sensing:
            status = _sense(i, s, c, t0, sensing_rng)
        else:
            _observe_truth(i, s)
        for j in range(3):  # after the sensing, which differentiates from the old value
            s.hook_velocity_before[i, j] = s.tick_hook_velocity[i, c.ticks_per_step - 1, j]
            s.wind_now[i, j] = s.winds[i, c.ticks_per_step - 1, j]
        _apply_kicks(i, s)
        _running_cost(i, s, c, ref_vp, ref_vv, ref_lp, ref_lv, s.cost[i])
    reward = 0.0
    for j in range(3):
        s.step_cost[i, j] = 0.5 * (before[j] + s.cost[i, j]) * c.guidance_period
        reward -= s.step_cost[i, j]
    if status == STATUS_OK and (s.vehicle_position[i, 2] >= 0 or s.load_position[i, 2] >= 0):
        status = STATUS_GROUND
    if status != STATUS_OK:
        reward = -abs(reward) if math.isfinite(reward) else -1e6
    s.status[i] = status
    s.reward[i] = reward
    s.terminated[i] = status != STATUS_OK
    s.elapsed_steps[i] += 1
    s.truncated[i] = (not s.terminated[i]) and s.truth_time[i] >= s.episode_length[i] - 1e-9
    if s.max_steps[i] > 0 and s.elapsed_steps[i] >= s.max_steps[i]:
        s.truncated[i] = True  # gymnasium's TimeLimit


@njit(cache=True, parallel=True)
def step_all(s, c, actions, active, ref_vp, ref_vv, ref_lp, ref_lv, wind_rngs, sensing_rngs):
    """Step every env i with active[i] by one guidance period, in parallel over envs.

    actions (N, 9) [m, m/s, m/s^2], already checked finite; ref_* (N, 3): the vehicle and
    load reference positions [m] and velocities [m/s] at each env's time after the step;
    wind_rngs, sensing_rngs: typed lists of each env's numpy Generators.
    """
    for i in prange(actions.shape[0]):
        if active[i]:
            _step_env(
                i,
                s,
                c,
                actions[i],
                ref_vp[i],
                ref_vv[i],
                ref_lp[i],
                ref_lv[i],
                wind_rngs[i],
                sensing_rngs[i],
            )


@njit(cache=True)
def _collide(i, s, o):
    """Env i's clearance and, in contact with no other failure, its termination (`collide_all`)."""
    _clearance(i, s, o)
    if s.status[i] == STATUS_OK and o.clearance[i] < 0.0:
        s.status[i] = STATUS_COLLISION
        reward = s.reward[i]
        s.reward[i] = -abs(reward) if math.isfinite(reward) else -1e6
        s.terminated[i] = True
        s.truncated[i] = s.max_steps[i] > 0 and s.elapsed_steps[i] >= s.max_steps[i]


@njit(cache=True, parallel=True)
def collide_all(s, o, active):
    """After `step_all`: the clearance of every env i with active[i] (`_clearance`, on the truth
    the step left: the previous one when the world failed, as the single env measures it), and
    the termination of those in contact (clearance < 0) that no other failure ended, as
    `SlungLoadEnv.step` orders them (a simulator failure, then ground contact, then a
    collision): status STATUS_COLLISION, the failure's reward -|reward| (-1e6 if not finite),
    terminated, and truncated only by the TimeLimit (as in `_step_env`)."""
    for i in prange(active.shape[0]):
        if active[i]:
            # through a function: numba 0.68's parallel loop loses an assignment to an array
            # of a named tuple written in the loop's body itself (s.status[i] = ... is dropped)
            _collide(i, s, o)
