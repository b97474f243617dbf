"""The vehicle: a 6-DOF rigid body (GTMax / Yamaha RMAX class) with first-order rotor lags.

State x : (17,) float64, the layout below (module constants):

| slice | name | unit | meaning |
|---|---|---|---|
| `X_POS` = 0:3 | position | m | centre of mass (CG), NED |
| `X_VEL` = 3:6 | velocity | m/s | CG, NED |
| `X_QUAT` = 6:10 | attitude | - | unit quaternion (w, x, y, z), body FRD -> NED |
| `X_OMEGA` = 10:13 | rates | rad/s | body angular velocity, FRD |
| `X_THRUST` = 13 | thrust | N | actual rotor thrust, along body -z |
| `X_MOMENT` = 14:17 | moments | N m | actual rotor moments (L, M, N), body |

Model (continuous time, `vehicle_derivative`):

    T_dot   = sat_rate((sat(T_cmd) - T) / tau_T)                 rotor thrust lag
    Q_dot   = sat_rate((sat(Q_cmd) - Q) / tau_Q)                 flapping / pedal lag, per axis
    p_dot   = v
    M v_dot = R (-T e_z) + M g e_z + R D_b + F_hook
              D_b,i = -1/2 rho (C_D S)_i |u_i| u_i,  u = R^T (v - wind)   fuselage drag, body axes
    I w_dot = Q + r_hook x (R^T F_hook) - w x I w                 I = diag(Ixx, Iyy, Izz)
    q_dot   = 1/2 q (x) (0, w)

with R = R(q) body -> NED, e_z = (0, 0, 1) (down), sat() the thrust / moment authority limits and
sat_rate() the actuator rate limits. Drag acts at the CG (no aerodynamic moments): a placeholder
for a fuselage with its aerodynamic centre near the rotor mast. Rotor thrust and moments are
the actuator states; no blade-element or inflow model (the paper's GUST has one, Sec. 4: not
public).

`vehicle_step` is one semi-implicit Euler step: the actuator states first, then the velocity
from the forces at the new thrust, then the position with the new velocity; the rates from the
new moments, then the attitude rotated exactly by the new rates over dt. The two linear lags
use their exact discretization ``(1 - exp(-dt / tau))`` (the same first-order consistency, and
stable at any dt), with the per-step change limited to ``rate_limit * dt``.

All kernels are numba-compiled and take the parameter vector of `VehicleParams.vector()`
(indexed by the `P_*` constants), not the dataclass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from slung_env._validation import finite, in_interval, triple
from slung_env._validation import vector3 as _vector3
from slung_env.sim.rigid_body import quat_to_matrix

__all__ = [
    "GRAVITY",
    "P_AIR_DENSITY",
    "P_CAMERA_OFFSET",
    "P_DRAG_AREA",
    "P_GRAVITY",
    "P_HOOK_OFFSET",
    "P_IXX",
    "P_IYY",
    "P_IZZ",
    "P_MASS",
    "P_MAX_MOMENT",
    "P_MAX_THRUST",
    "P_MIN_THRUST",
    "P_MOMENT_RATE_LIMIT",
    "P_MOMENT_TIME_CONSTANT",
    "P_THRUST_RATE_LIMIT",
    "P_THRUST_TIME_CONSTANT",
    "VEHICLE_PARAM_SIZE",
    "VEHICLE_STATE_SIZE",
    "X_MOMENT",
    "X_OMEGA",
    "X_POS",
    "X_QUAT",
    "X_THRUST",
    "X_VEL",
    "VehicleParams",
    "camera_pose",
    "hook_position",
    "hook_velocity",
    "hover_state",
    "validate_state",
    "vehicle_derivative",
    "vehicle_step",
]

# [m/s^2] standard gravity (the paper gives no value), as WorldParams.gravity; vector() packs it
# at P_GRAVITY, so a world with another gravity overwrites that entry
GRAVITY = 9.80665

# ----------------------------------------------------------------------------- state layout

VEHICLE_STATE_SIZE = 17
X_POS = slice(0, 3)  # [m] CG position, NED
X_VEL = slice(3, 6)  # [m/s] CG velocity, NED
X_QUAT = slice(6, 10)  # (w, x, y, z) body FRD -> NED
X_OMEGA = slice(10, 13)  # [rad/s] body rates
X_THRUST = 13  # [N] actual rotor thrust (along body -z)
X_MOMENT = slice(14, 17)  # [N m] actual rotor moments (L, M, N), body

# Integer offsets of the same layout, for the compiled kernels.
_POS, _VEL, _QUAT, _OMEGA, _THRUST, _MOMENT = 0, 3, 6, 10, 13, 14

# ----------------------------------------------------------------------------- parameter vector
# Scalars are one entry; the (3,) groups start at the index given and take three entries.

P_MASS = 0  # [kg]
P_IXX = 1  # [kg m^2]
P_IYY = 2  # [kg m^2]
P_IZZ = 3  # [kg m^2]
P_THRUST_TIME_CONSTANT = 4  # [s]
P_MOMENT_TIME_CONSTANT = 5  # [s]
P_MAX_THRUST = 6  # [N]
P_MIN_THRUST = 7  # [N]
P_THRUST_RATE_LIMIT = 8  # [N/s]
P_MAX_MOMENT = 9  # 9:12 (L, M, N) [N m]
P_MOMENT_RATE_LIMIT = 12  # 12:15 [N m/s]
P_DRAG_AREA = 15  # 15:18 (front, side, top) C_D S [m^2]
P_AIR_DENSITY = 18  # [kg/m^3]
P_HOOK_OFFSET = 19  # 19:22 body vector CG -> hook [m]
P_CAMERA_OFFSET = 22  # 22:25 body vector CG -> camera [m]
P_GRAVITY = 25  # [m/s^2]
VEHICLE_PARAM_SIZE = 26


# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class VehicleParams:
    """Mass properties, rotor actuator model and aerodynamics of a GTMax-class helicopter.

    Marks (docs/parameters.md#marks): F found in a published source, R recalled, E our
    estimate. Few RMAX-specific rotor, inertia or controller figures are public: the E rows are
    defaults to sweep. Sources: docs/parameters.md#vehicle. Tuples are stored as tuples of
    floats; `vector()` packs everything for the kernels.
    """

    mass: float = 64.0  # [kg] F: GTMax empty mass, paper Sec. 1; verticalmag.com (2015) (H)
    # (Ixx, Iyy, Izz) principal, about the CG [kg m^2] E: X-Cell inertias of Gavrilets scaled
    # by m L^2, x~31; ranges 3-7 / 8-18 / 7-14 (docs/parameters.md#vehicle)
    inertia: tuple[float, float, float] = (5.0, 12.0, 10.0)
    # [s] E: rotor thrust lag = uniform-inflow (Pitt-Peters) time constant 0.849 / (4 lambda0
    # Omega) with lambda0 = v_i / (Omega R) = 5.8 / 139 = 0.042 (hover, T ~ 630 N, R 1.56 m,
    # Omega 89 rad/s; docs/parameters.md#vehicle): 0.057 s, rounded up to 0.06 for the
    # collective servo
    thrust_time_constant: float = 0.06
    # [s] E: flapping lag with flybar, 0.1-0.3 s (docs/parameters.md#vehicle); 0.15 keeps a
    # 2-4 rad/s attitude loop without rotor inversion well damped (stability needs w_att < 1/tau)
    moment_time_constant: float = 0.15
    # [N] E: the MTOW weight, 94 kg g = 1.39 x the weight of 64 + 3.81 kg (the thrust/weight
    # margin of docs/parameters.md#vehicle)
    max_thrust: float = 94.0 * GRAVITY
    min_thrust: float = 0.0  # [N] E: collective at flat pitch (no negative thrust modelled)
    # [N/s] E: collective servo sweeps the whole 0..max_thrust range in ~0.3 s
    thrust_rate_limit: float = 3000.0
    # (L, M, N) [N m] E: cyclic authority ~T h beta = 630 N x 0.6 m mast x 0.15 rad ~ 60 N m
    # (roll, 12 rad/s^2 on Ixx); pitch 80 so the heavier pitch axis keeps 6.7 rad/s^2 on Iyy;
    # yaw ~ the main-rotor hover torque P / Omega = 6.3 kW / 89 rad/s ~ 70 N m as tail-rotor
    # margin, rounded down
    max_moment: tuple[float, float, float] = (60.0, 80.0, 60.0)
    # [N m/s] E: full authority reached in 0.2 s (cyclic and pedal servo slew)
    moment_rate_limit: tuple[float, float, float] = (300.0, 400.0, 300.0)
    # (front, side, top) C_D S [m^2] E: X-Cell areas scaled by L^2; ranges 0.4-0.6 / 0.9-1.5 /
    # 0.6-1.0 (docs/parameters.md#vehicle)
    drag_area: tuple[float, float, float] = (0.5, 1.2, 0.8)
    air_density: float = 1.225  # [kg/m^3] F: ISA sea level
    # body CG -> hook [m]; E: a belly hook on a ~0.4 m deep fuselage with the CG near its
    # middle. The swing's decay is sensitive to it (docs/world.md: 0.5 m makes the unoptimized
    # swing grow, 0.2 m decays slowly, 0 faster): sweep it
    hook_offset: tuple[float, float, float] = (0.0, 0.0, 0.2)
    # body CG -> camera [m] E: forward under the nose (downward camera, paper Sec. 4)
    camera_offset: tuple[float, float, float] = (0.3, 0.0, 0.4)

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("mass", in_interval("mass", self.mass, 0.0, open_low=True))
        inertia = triple("inertia", self.inertia, 0.0, open_low=True)
        a, b, c = inertia
        if a + b < c or b + c < a or c + a < b:
            raise ValueError(
                "inertia: principal moments must satisfy the triangle inequality "
                f"(each <= the sum of the other two), got {inertia}"
            )
        put("inertia", inertia)
        for name in ("thrust_time_constant", "moment_time_constant", "thrust_rate_limit"):
            put(name, in_interval(name, getattr(self, name), 0.0, open_low=True))
        put("min_thrust", in_interval("min_thrust", self.min_thrust, 0.0))
        weight = self.mass * GRAVITY
        put("max_thrust", in_interval("max_thrust", self.max_thrust, weight, open_low=True))
        if self.min_thrust >= weight:
            raise ValueError(
                f"min_thrust: must lie in [0, {weight}) (below the weight mass*g), "
                f"got {self.min_thrust!r}"
            )
        put("max_moment", triple("max_moment", self.max_moment, 0.0, open_low=True))
        put(
            "moment_rate_limit",
            triple("moment_rate_limit", self.moment_rate_limit, 0.0, open_low=True),
        )
        put("drag_area", triple("drag_area", self.drag_area, 0.0))
        put("air_density", in_interval("air_density", self.air_density, 0.0))
        put("hook_offset", triple("hook_offset", self.hook_offset))
        put("camera_offset", triple("camera_offset", self.camera_offset))

    @property
    def weight(self) -> float:
        """mass * g [N]."""
        return self.mass * GRAVITY

    def vector(self) -> np.ndarray:
        """The (VEHICLE_PARAM_SIZE,) float64 parameter vector the kernels read (`P_*` index)."""
        p = np.empty(VEHICLE_PARAM_SIZE)
        p[P_MASS] = self.mass
        p[P_IXX], p[P_IYY], p[P_IZZ] = self.inertia
        p[P_THRUST_TIME_CONSTANT] = self.thrust_time_constant
        p[P_MOMENT_TIME_CONSTANT] = self.moment_time_constant
        p[P_MAX_THRUST] = self.max_thrust
        p[P_MIN_THRUST] = self.min_thrust
        p[P_THRUST_RATE_LIMIT] = self.thrust_rate_limit
        p[P_MAX_MOMENT : P_MAX_MOMENT + 3] = self.max_moment
        p[P_MOMENT_RATE_LIMIT : P_MOMENT_RATE_LIMIT + 3] = self.moment_rate_limit
        p[P_DRAG_AREA : P_DRAG_AREA + 3] = self.drag_area
        p[P_AIR_DENSITY] = self.air_density
        p[P_HOOK_OFFSET : P_HOOK_OFFSET + 3] = self.hook_offset
        p[P_CAMERA_OFFSET : P_CAMERA_OFFSET + 3] = self.camera_offset
        p[P_GRAVITY] = GRAVITY
        return p


def _param_vector(p: Any) -> np.ndarray:
    """A VehicleParams or an already packed vector, as the (VEHICLE_PARAM_SIZE,) vector."""
    if isinstance(p, VehicleParams):
        return p.vector()
    arr = np.asarray(p, dtype=np.float64)
    if arr.shape != (VEHICLE_PARAM_SIZE,) or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"p: expected VehicleParams or a finite ({VEHICLE_PARAM_SIZE},) vector from "
            f"VehicleParams.vector(), got {type(p).__name__} of shape {arr.shape}"
        )
    return arr


# ----------------------------------------------------------------------------- compiled helpers


@njit(cache=True)
def _rotation(x, R):
    """R (3, 3) <- body -> NED rotation of the quaternion x[6:10] (normalized first)."""
    quat_to_matrix(x[_QUAT : _QUAT + 4], R)


@njit(cache=True)
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


_ACTUATORS = 4  # thrust, then the moments L, M, N: the contiguous states x[_THRUST + k]


@njit(cache=True)
def _actuator(x, thrust_cmd, moment_cmd, p, k):
    """Actuator k (0: thrust [N], 1-3: moments L, M, N [N m]) of state x: (its state, its
    command saturated to the authority limits, time constant [s], rate limit [per s])."""
    if k == 0:
        target = _clip(thrust_cmd, p[P_MIN_THRUST], p[P_MAX_THRUST])
        return x[_THRUST], target, p[P_THRUST_TIME_CONSTANT], p[P_THRUST_RATE_LIMIT]
    i = k - 1
    limit = p[P_MAX_MOMENT + i]
    target = _clip(moment_cmd[i], -limit, limit)
    return x[_MOMENT + i], target, p[P_MOMENT_TIME_CONSTANT], p[P_MOMENT_RATE_LIMIT + i]


@njit(cache=True)
def _dynamics(x, hook_force_ned, wind_ned, p, acc, omega_dot):
    """acc (3,) [m/s^2] NED and omega_dot (3,) [rad/s^2] body at the actuator states of x."""
    R = np.empty((3, 3))
    _rotation(x, R)
    m = p[P_MASS]
    thrust = x[_THRUST]
    # relative air velocity in the body frame, then quadratic drag per body axis
    rel0 = x[_VEL] - wind_ned[0]
    rel1 = x[_VEL + 1] - wind_ned[1]
    rel2 = x[_VEL + 2] - wind_ned[2]
    half_rho = 0.5 * p[P_AIR_DENSITY]
    drag_b = np.empty(3)
    for i in range(3):
        u = R[0, i] * rel0 + R[1, i] * rel1 + R[2, i] * rel2
        drag_b[i] = -half_rho * p[P_DRAG_AREA + i] * abs(u) * u
    for i in range(3):
        f = -R[i, 2] * thrust + hook_force_ned[i]
        for j in range(3):
            f += R[i, j] * drag_b[j]
        acc[i] = f / m
    acc[2] += p[P_GRAVITY]
    # hook force in the body frame and its moment about the CG
    fb = np.empty(3)
    for i in range(3):
        fb[i] = R[0, i] * hook_force_ned[0] + R[1, i] * hook_force_ned[1]
        fb[i] += R[2, i] * hook_force_ned[2]
    r0, r1, r2 = p[P_HOOK_OFFSET], p[P_HOOK_OFFSET + 1], p[P_HOOK_OFFSET + 2]
    w0, w1, w2 = x[_OMEGA], x[_OMEGA + 1], x[_OMEGA + 2]
    ix, iy, iz = p[P_IXX], p[P_IYY], p[P_IZZ]
    # I w_dot = Q + r x F - w x (I w)
    omega_dot[0] = (x[_MOMENT] + r1 * fb[2] - r2 * fb[1] - (w1 * iz * w2 - w2 * iy * w1)) / ix
    omega_dot[1] = (x[_MOMENT + 1] + r2 * fb[0] - r0 * fb[2] - (w2 * ix * w0 - w0 * iz * w2)) / iy
    omega_dot[2] = (x[_MOMENT + 2] + r0 * fb[1] - r1 * fb[0] - (w0 * iy * w1 - w1 * ix * w0)) / iz


# ----------------------------------------------------------------------------- kernels


@njit(cache=True)
def vehicle_derivative(x, thrust_cmd, moment_cmd, hook_force_ned, wind_ned, p, dx):
    """Continuous right-hand side dx = f(x, u) of the vehicle model (module docstring).

    Parameters
    ----------
    x : (17,) float64
        Vehicle state (layout `X_*`).
    thrust_cmd : float
        Commanded rotor thrust [N]; saturated to [min_thrust, max_thrust].
    moment_cmd : (3,) float64
        Commanded rotor moments (L, M, N) [N m], body; saturated to +-max_moment.
    hook_force_ned : (3,) float64
        External force on the vehicle at the hook [N], NED (e.g. the cable pull).
    wind_ned : (3,) float64
        Wind velocity at the vehicle [m/s], NED.
    p : (VEHICLE_PARAM_SIZE,) float64
        `VehicleParams.vector()`.
    dx : (17,) float64
        Output: the time derivative of x (quaternion part 1/2 q (x) (0, w)).
    """
    acc = np.empty(3)
    omega_dot = np.empty(3)
    _dynamics(x, hook_force_ned, wind_ned, p, acc, omega_dot)
    for i in range(3):
        dx[_POS + i] = x[_VEL + i]
        dx[_VEL + i] = acc[i]
        dx[_OMEGA + i] = omega_dot[i]
    w, a, b, c = x[_QUAT], x[_QUAT + 1], x[_QUAT + 2], x[_QUAT + 3]
    w0, w1, w2 = x[_OMEGA], x[_OMEGA + 1], x[_OMEGA + 2]
    dx[_QUAT] = 0.5 * (-a * w0 - b * w1 - c * w2)
    dx[_QUAT + 1] = 0.5 * (w * w0 + b * w2 - c * w1)
    dx[_QUAT + 2] = 0.5 * (w * w1 + c * w0 - a * w2)
    dx[_QUAT + 3] = 0.5 * (w * w2 + a * w1 - b * w0)
    for k in range(_ACTUATORS):  # first-order lags, rate-limited
        actual, target, tau, rate = _actuator(x, thrust_cmd, moment_cmd, p, k)
        dx[_THRUST + k] = _clip((target - actual) / tau, -rate, rate)


@njit(cache=True)
def vehicle_step(x, thrust_cmd, moment_cmd, hook_force_ned, wind_ned, p, dt):
    """Advance the state x (17,) IN PLACE by one semi-implicit Euler step of dt [s].

    Order: thrust and moment actuator states (exact lag, rate-limited change); velocity from
    the forces at the new thrust; position with the new velocity; rates from the new moments;
    attitude rotated exactly by the new rates over dt, then normalized. Arguments as
    `vehicle_derivative` (dt > 0 [s] instead of dx).
    """
    for k in range(_ACTUATORS):  # the lags exactly over dt, the change rate-limited
        actual, target, tau, rate = _actuator(x, thrust_cmd, moment_cmd, p, k)
        change = (target - actual) * (1.0 - math.exp(-dt / tau))
        x[_THRUST + k] = actual + _clip(change, -rate * dt, rate * dt)
    acc = np.empty(3)
    omega_dot = np.empty(3)
    _dynamics(x, hook_force_ned, wind_ned, p, acc, omega_dot)
    for i in range(3):
        x[_VEL + i] += dt * acc[i]
        x[_POS + i] += dt * x[_VEL + i]
        x[_OMEGA + i] += dt * omega_dot[i]
    # q <- q (x) exp(w dt / 2), body rates
    w0, w1, w2 = x[_OMEGA], x[_OMEGA + 1], x[_OMEGA + 2]
    rate = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    half = 0.5 * rate * dt
    c = math.cos(half)
    s = math.sin(half) / rate if rate > 0.0 else 0.5 * dt
    r1, r2, r3 = s * w0, s * w1, s * w2
    qw, qa, qb, qc = x[_QUAT], x[_QUAT + 1], x[_QUAT + 2], x[_QUAT + 3]
    nw = qw * c - qa * r1 - qb * r2 - qc * r3
    na = qw * r1 + qa * c + qb * r3 - qc * r2
    nb = qw * r2 - qa * r3 + qb * c + qc * r1
    nc = qw * r3 + qa * r2 - qb * r1 + qc * c
    norm = math.sqrt(nw * nw + na * na + nb * nb + nc * nc)
    x[_QUAT] = nw / norm
    x[_QUAT + 1] = na / norm
    x[_QUAT + 2] = nb / norm
    x[_QUAT + 3] = nc / norm


@njit(cache=True)
def hook_position(x, p):
    """Hook position (3,) [m], NED: CG + R hook_offset. x : (17,), p : parameter vector."""
    R = np.empty((3, 3))
    _rotation(x, R)
    out = np.empty(3)
    for i in range(3):
        out[i] = x[_POS + i]
        for j in range(3):
            out[i] += R[i, j] * p[P_HOOK_OFFSET + j]
    return out


@njit(cache=True)
def hook_velocity(x, p):
    """Hook velocity (3,) [m/s], NED: v + R (w x hook_offset). x : (17,), p : parameter vector."""
    R = np.empty((3, 3))
    _rotation(x, R)
    r0, r1, r2 = p[P_HOOK_OFFSET], p[P_HOOK_OFFSET + 1], p[P_HOOK_OFFSET + 2]
    w0, w1, w2 = x[_OMEGA], x[_OMEGA + 1], x[_OMEGA + 2]
    c0 = w1 * r2 - w2 * r1
    c1 = w2 * r0 - w0 * r2
    c2 = w0 * r1 - w1 * r0
    out = np.empty(3)
    for i in range(3):
        out[i] = x[_VEL + i] + R[i, 0] * c0 + R[i, 1] * c1 + R[i, 2] * c2
    return out


@njit(cache=True)
def camera_pose(x, p):
    """(position (3,) [m] NED, rotation (3, 3) body -> NED) of the body-fixed camera.

    The camera's position is CG + R camera_offset; its rotation is the body's (the camera's
    own axes relative to the body are the sensing model's business).
    """
    R = np.empty((3, 3))
    _rotation(x, R)
    pos = np.empty(3)
    for i in range(3):
        pos[i] = x[_POS + i]
        for j in range(3):
            pos[i] += R[i, j] * p[P_CAMERA_OFFSET + j]
    return pos, R


# ----------------------------------------------------------------------------- Python helpers


def hover_state(position, p, *, extra_weight: float = 0.0) -> np.ndarray:
    """The trim state (17,) hovering at `position`: level, heading north, at rest.

    Parameters
    ----------
    position : (3,) array_like
        CG position [m], NED.
    p : VehicleParams or (VEHICLE_PARAM_SIZE,) ndarray
        The vehicle (or its `vector()`).
    extra_weight : float, keyword
        Extra downward force at the hook [N] held in trim, e.g. the slung load's weight. The
        thrust is mass * g + extra_weight; it must lie within [min_thrust, max_thrust].

    Returns
    -------
    x : (17,) float64
        Position as given, zero velocity and rates, quaternion (1, 0, 0, 0), thrust state the
        trim thrust, moment states zero (the hook is on the body z axis through the CG in the
        default geometry, so a vertical hook force has no moment; with an offset hook the
        trim moment is r x F, set here too).
    """
    pos = _vector3("position", position)
    pv = _param_vector(p)
    w = finite("extra_weight", extra_weight)
    thrust = pv[P_MASS] * pv[P_GRAVITY] + w
    if not pv[P_MIN_THRUST] <= thrust <= pv[P_MAX_THRUST]:
        raise ValueError(
            f"extra_weight: hover thrust mass*g + extra_weight must lie in "
            f"[{pv[P_MIN_THRUST]}, {pv[P_MAX_THRUST]}] N, i.e. extra_weight in "
            f"[{pv[P_MIN_THRUST] - thrust + w}, {pv[P_MAX_THRUST] - thrust + w}], got {w!r}"
        )
    x = np.zeros(VEHICLE_STATE_SIZE)
    x[X_POS] = pos
    x[X_QUAT] = (1.0, 0.0, 0.0, 0.0)
    x[X_THRUST] = thrust
    # level attitude: the hook force (0, 0, w) is already in body axes
    r = pv[P_HOOK_OFFSET : P_HOOK_OFFSET + 3]
    moment = -np.cross(r, np.array([0.0, 0.0, w]))
    limits = pv[P_MAX_MOMENT : P_MAX_MOMENT + 3]
    if np.any(np.abs(moment) > limits):
        raise ValueError(
            f"extra_weight: the trim moment {moment} N m of the hook offset exceeds max_moment"
        )
    x[X_MOMENT] = moment + 0.0  # no negative zeros
    return x


def validate_state(x, name: str = "x") -> np.ndarray:
    """`x` as a contiguous float64 (17,) state with a nonzero quaternion, else ValueError."""
    arr = np.ascontiguousarray(x, dtype=np.float64)
    if arr.shape != (VEHICLE_STATE_SIZE,):
        raise ValueError(f"{name}: expected shape ({VEHICLE_STATE_SIZE},), got {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name}: entry {bad[0]} is not finite ({arr[bad[0]]})")
    if not np.linalg.norm(arr[X_QUAT]) > 0.0:
        raise ValueError(f"{name}: the quaternion x[6:10] must be nonzero")
    return arr
