"""The vehicle's own flight controller: model inversion with an optional adaptive element.

A stand-in for the GTMax baseline controller, an adaptive neural-network model-inversion
controller (paper Sec. 4, ref. 53; Johnson & Kannan), which the guidance (the paper's DDP, the
reference follower of Sec. 7.1, ...) commands with a vehicle trajectory: ``command`` (9,) =
[position (3), velocity (3), acceleration (3)] of the vehicle's centre of mass, NED, SI
(`slung_env.observation`). It knows the vehicle's mass and inertia, not the load (apart from an
optional known weight, `load_weight_feedforward`). One call of `fc_compute`, at `rate` [Hz]:

Outer loop (translation), per unit mass, NED::

    e_p    = p_cmd - p
    v_corr = wn / (2 zeta) e_p,  horizontal part limited to max_speed, vertical to
             max_climb_rate (both ways)
    a_fb   = 2 zeta wn (v_cmd + v_corr - v)      (= wn^2 e_p + 2 zeta wn (v_cmd - v) unlimited)
    a_des  = a_cmd + a_fb - d_hat
    F      = M (a_des - g e_z) - W_ff e_z        (W_ff = load_weight_feedforward, e_z down)

The required thrust vector F [N] is limited: its upward part -F_z to
[max(min_thrust, MIN_LIFT_FRACTION M g), max_thrust], its horizontal part to the tilt limit
``-F_z tan(max_tilt)`` and to what the thrust limit leaves, ``sqrt(max_thrust^2 - F_z^2)``.
Thrust command: T = |F|. Desired attitude: body -z along F, heading north (yaw 0): b3 = -F/|F|,
b2 = b3 x n / |b3 x n| (n = north), b1 = b2 x b3.

Inner loops (rotation)::

    q_e     = conj(q) (x) q_des   (shortest way, q_e,w >= 0)
    w_des   = 2 w_att vec(q_e)     (= w_att times the rotation vector for small errors)
    Q       = I (K_rate (w_des - w)) + w x I w,  each axis limited to +-max_moment

Adaptive element (``adaptive=True``, the stand-in for the NN adaptation of ref. 53): d_hat
[m/s^2], NED, estimates the unmodelled force per unit mass (the cable pull beyond W_ff, drag,
wind) from the acceleration mismatch, measured acceleration minus the acceleration the
controller's model expects from the rotor thrust state T = x[13] and the attitude,
``a_model = g e_z - (T / M) R e_z + (W_ff / M) e_z``::

    d_hat_dot = L (a - a_model - d_hat)            (L = adaptive_gain [1/s])

The acceleration a is not measured: the law is realized with the velocity as a nonlinear
disturbance observer, d_hat = z + L v and z_dot = -L (a_model + d_hat), so
d_hat_dot = L (v_dot - a_model - d_hat) exactly. For a constant unmodelled acceleration d,
d_hat -> d with time constant 1 / L, whatever the loops do, so the steady offset d / wn^2
of the plain PD loop goes to zero; a nominal transient (a step command) leaves d_hat ~ 0, so
there is no integrator wind-up. ``|d_hat| <= adaptive_limit``.

The 3 entries of `fc_state` (`FC_STATE_SIZE`) hold the observer state z [m/s^2] (not d_hat
itself; zeros = no estimate for a vehicle at rest); `disturbance_estimate(x, fc_state, p_fc)`
gives d_hat. With ``adaptive=False`` fc_state is not touched and d_hat = 0. A velocity jump
(a bump) reads as an impulse force: d_hat jumps by L dv and decays with 1 / L; noise on the
velocity passes into d_hat with the gain L.

Design figures (all defaults; linearized, the 0.15 s rotor lag kept): attitude chain
``K w_att / (tau s^3 + s^2 + K s + K w_att)`` without overshoot, -3 dB bandwidth 3.6 rad/s;
5 m position step 9.4 % overshoot, 2 % settling 6.3 s (simulated: 8.8 %, 6.3 s, see
tests/slung_env/test_flight_controller.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from slung_env._validation import in_interval
from slung_env.observation import ACTION_SIZE, split_action
from slung_env.sim.vehicle import (
    P_GRAVITY,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_MASS,
    P_MAX_MOMENT,
    P_MAX_THRUST,
    P_MIN_THRUST,
    VehicleParams,
    _param_vector,
    validate_state,
)

__all__ = [
    "FC_PARAM_SIZE",
    "FC_P_ADAPTIVE",
    "FC_P_ADAPTIVE_GAIN",
    "FC_P_ADAPTIVE_LIMIT",
    "FC_P_ATTITUDE_FREQUENCY",
    "FC_P_LOAD_WEIGHT_FEEDFORWARD",
    "FC_P_MAX_CLIMB_RATE",
    "FC_P_MAX_SPEED",
    "FC_P_MAX_TILT",
    "FC_P_POSITION_DAMPING",
    "FC_P_POSITION_FREQUENCY",
    "FC_P_RATE",
    "FC_P_RATE_GAIN",
    "FC_STATE_SIZE",
    "MIN_LIFT_FRACTION",
    "FlightController",
    "FlightControllerParams",
    "disturbance_estimate",
    "fc_compute",
]

FC_STATE_SIZE = 3  # adaptive element: observer state z [m/s^2], NED; d_hat = z + L v
MIN_LIFT_FRACTION = 0.1  # lowest upward thrust commanded, x M g: keeps the thrust direction

# parameter vector layout (FlightControllerParams.vector())
FC_P_RATE = 0  # [Hz]
FC_P_POSITION_FREQUENCY = 1  # [rad/s]
FC_P_POSITION_DAMPING = 2  # [-]
FC_P_ATTITUDE_FREQUENCY = 3  # [rad/s]
FC_P_RATE_GAIN = 4  # [1/s]
FC_P_MAX_TILT = 5  # [rad]
FC_P_MAX_SPEED = 6  # [m/s]
FC_P_MAX_CLIMB_RATE = 7  # [m/s]
FC_P_ADAPTIVE = 8  # 1.0 on, 0.0 off
FC_P_ADAPTIVE_GAIN = 9  # [1/s]
FC_P_ADAPTIVE_LIMIT = 10  # [m/s^2]
FC_P_LOAD_WEIGHT_FEEDFORWARD = 11  # [N]
FC_PARAM_SIZE = 12


@dataclass(frozen=True)
class FlightControllerParams:
    """Gains and limits of the flight controller (module docstring for the control law).

    Marks as docs/parameters.md#marks: E = our estimate; no GTMax controller numbers are public
    (the gains of ref. 53 are not in the excerpts found), so these are defaults to sweep
    (docs/parameters.md#flight-controller). The gains are tuned for the `VehicleParams` defaults
    (moment_time_constant 0.15 s).
    """

    rate: float = 100.0  # [Hz] E: design choice, docs/design.md#rates-and-timing
    # [rad/s] E: 0.7 (the usual figure), a fifth of the attitude bandwidth (3.6 rad/s) so the
    # loops stay apart: the attitude lag lifts the 5 m step overshoot from the 4.6 % of
    # zeta = 0.7 to 9.4 %; wn = 0.8 gives 12.5 %, 1.0 gives 21 %; 0.6 gives 7 % but settles
    # slower (7.6 s). Below the load's swing, 0.84 rad/s (docs/parameters.md#derived-figures)
    position_frequency: float = 0.7
    position_damping: float = 0.7  # [-] E: the standard second-order choice
    # [rad/s] E: with rate_gain 6 and the 0.15 s flapping lag the attitude step has no
    # overshoot (so a tilt at max_tilt is not exceeded) and a -3 dB closed-loop bandwidth of
    # 3.6 rad/s, inside the 2-4 rad/s of docs/parameters.md#flight-controller; stable for any
    # lag < 1 / 1.75 = 0.57 s
    attitude_frequency: float = 1.75
    # [1/s] E: the largest-bandwidth overshoot-free attitude chain found for this
    # attitude_frequency (K = 3.4, the rate loop alone damped 0.7, overshoots 9.5 %); rate
    # loop tau s^2 + s + K damped 0.53 at 6.3 rad/s
    rate_gain: float = 6.0
    # [rad] E: 20-30 deg, the middle (docs/parameters.md#flight-controller)
    max_tilt: float = math.radians(25.0)
    # [m/s] E: limit on the speed the position error alone asks for (not on the commanded
    # velocity); above the paper's 10 ft/s = 3 m/s manoeuvres (Sec. 7) so those stay linear
    max_speed: float = 5.0
    # [m/s] E: 2-4 m/s (docs/parameters.md#flight-controller); the same limit, vertical
    max_climb_rate: float = 3.0
    # the adaptive element (the paper's NN adaptation, ref. 53, here a disturbance observer);
    # on by default: without it the vehicle sags 1.3 m under the load's weight
    adaptive: bool = True
    # [1/s] E: estimate time constant 1 s; its velocity feedthrough (d_hat = z + L v) then
    # equals the outer loop's own velocity gain 2 zeta wn = 0.98, so it passes no more
    # navigation noise. Must be <= rate (L dt <= 1)
    adaptive_gain: float = 1.0
    # [m/s^2] E: |d_hat| bound; 3 m/s^2 = 190 N on 64 kg, inside the thrust margin
    # max_thrust - M g = 294 N; the 37 N bucket is 0.58 m/s^2
    adaptive_limit: float = 3.0
    load_weight_feedforward: float = 0.0  # [N] known extra weight compensated in the thrust

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("rate", in_interval("rate", self.rate, 0.0, open_low=True))
        for name in (
            "position_frequency",
            "attitude_frequency",
            "rate_gain",
            "max_speed",
            "max_climb_rate",
        ):
            put(name, in_interval(name, getattr(self, name), 0.0, open_low=True))
        put(
            "position_damping",
            in_interval("position_damping", self.position_damping, 0.0, 5.0, open_low=True),
        )
        put(
            "max_tilt",
            in_interval("max_tilt", self.max_tilt, 0.0, math.radians(60.0), open_low=True),
        )
        if not isinstance(self.adaptive, bool | np.bool_):
            raise ValueError(f"adaptive: must be True or False, got {self.adaptive!r}")
        put("adaptive", bool(self.adaptive))
        put("adaptive_gain", in_interval("adaptive_gain", self.adaptive_gain, 0.0, self.rate))
        put("adaptive_limit", in_interval("adaptive_limit", self.adaptive_limit, 0.0))
        put(
            "load_weight_feedforward",
            in_interval("load_weight_feedforward", self.load_weight_feedforward, 0.0),
        )

    @property
    def period(self) -> float:
        """1 / rate [s]."""
        return 1.0 / self.rate

    def vector(self) -> np.ndarray:
        """The (FC_PARAM_SIZE,) float64 vector `fc_compute` reads (`FC_P_*` index)."""
        p = np.empty(FC_PARAM_SIZE)
        p[FC_P_RATE] = self.rate
        p[FC_P_POSITION_FREQUENCY] = self.position_frequency
        p[FC_P_POSITION_DAMPING] = self.position_damping
        p[FC_P_ATTITUDE_FREQUENCY] = self.attitude_frequency
        p[FC_P_RATE_GAIN] = self.rate_gain
        p[FC_P_MAX_TILT] = self.max_tilt
        p[FC_P_MAX_SPEED] = self.max_speed
        p[FC_P_MAX_CLIMB_RATE] = self.max_climb_rate
        p[FC_P_ADAPTIVE] = 1.0 if self.adaptive else 0.0
        p[FC_P_ADAPTIVE_GAIN] = self.adaptive_gain
        p[FC_P_ADAPTIVE_LIMIT] = self.adaptive_limit
        p[FC_P_LOAD_WEIGHT_FEEDFORWARD] = self.load_weight_feedforward
        return p


# ----------------------------------------------------------------------------- kernel


@njit(cache=True)
def _quat_from_matrix(R):
    """Unit quaternion (4,) (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    q = np.empty(4)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0] = 0.25 * s
        q[1] = (R[2, 1] - R[1, 2]) / s
        q[2] = (R[0, 2] - R[2, 0]) / s
        q[3] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (R[0, 1] + R[1, 0]) / s
        q[3] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q[0] = (R[0, 2] - R[2, 0]) / s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q[0] = (R[1, 0] - R[0, 1]) / s
        q[1] = (R[0, 2] + R[2, 0]) / s
        q[2] = (R[1, 2] + R[2, 1]) / s
        q[3] = 0.25 * s
    return q


@njit(cache=True)
def _model_acceleration(x, m, g, w_ff):
    """(3,) [m/s^2] NED: what the controller's model predicts from the rotor thrust state.

    g e_z - (T / M) R e_z + (W_ff / M) e_z: gravity, the thrust x[13] along body -z and the
    known extra weight; drag, the cable pull beyond W_ff, wind: the unmodelled rest.
    """
    w, a, b, c = x[6], x[7], x[8], x[9]
    n2 = w * w + a * a + b * b + c * c
    # third column of R(q) for the normalized quaternion
    r0 = 2.0 * (a * c + w * b) / n2
    r1 = 2.0 * (b * c - w * a) / n2
    r2 = 1.0 - 2.0 * (a * a + b * b) / n2
    t_m = x[13] / m
    out = np.empty(3)
    out[0] = -t_m * r0
    out[1] = -t_m * r1
    out[2] = g - t_m * r2 + w_ff / m
    return out


@njit(cache=True)
def disturbance_estimate(x_vehicle, fc_state, p_fc):
    """The adaptive estimate d_hat (3,) [m/s^2], NED: fc_state + L v, norm <= adaptive_limit.

    Zero when the adaptive element is off. x_vehicle : (17,); fc_state : (FC_STATE_SIZE,);
    p_fc : `FlightControllerParams.vector()`.
    """
    d_hat = np.zeros(3)
    if p_fc[FC_P_ADAPTIVE] > 0.5:
        gain = p_fc[FC_P_ADAPTIVE_GAIN]
        for i in range(3):
            d_hat[i] = fc_state[i] + gain * x_vehicle[3 + i]
        n = math.sqrt(d_hat[0] ** 2 + d_hat[1] ** 2 + d_hat[2] ** 2)
        lim = p_fc[FC_P_ADAPTIVE_LIMIT]
        if n > lim:
            for i in range(3):
                d_hat[i] *= lim / n
    return d_hat


@njit(cache=True)
def fc_compute(x_vehicle, command, fc_state, p_fc, p_vehicle, dt_fc):
    """One flight-control update: rotor commands that track `command`.

    Parameters
    ----------
    x_vehicle : (17,) float64
        Vehicle state as the controller sees it (`slung_env.sim.vehicle` layout; of the
        actuator entries only the thrust x[13] is used, by the adaptive element).
    command : (9,) float64
        [position (3) [m], velocity (3) [m/s], acceleration (3) [m/s^2]] of the CG, NED.
    fc_state : (FC_STATE_SIZE,) float64
        Observer state z [m/s^2], NED, of the adaptive element (d_hat = z + L v, module
        docstring); updated IN PLACE; left alone when adaptive is off. Zeros to start.
    p_fc : (FC_PARAM_SIZE,) float64
        `FlightControllerParams.vector()`.
    p_vehicle : (VEHICLE_PARAM_SIZE,) float64
        `VehicleParams.vector()` (the model the controller inverts: mass, inertia, limits).
    dt_fc : float
        Time to the next update [s] (the adaptive integration step), normally 1 / rate.

    Returns
    -------
    thrust_cmd : float
        [N], in [min_thrust, max_thrust].
    moment_cmd : (3,) float64
        (L, M, N) [N m], body, each within +-max_moment.
    """
    m = p_vehicle[P_MASS]
    g = p_vehicle[P_GRAVITY]
    t_max = p_vehicle[P_MAX_THRUST]
    t_min = p_vehicle[P_MIN_THRUST]
    wn = p_fc[FC_P_POSITION_FREQUENCY]
    zeta = p_fc[FC_P_POSITION_DAMPING]
    w_ff = p_fc[FC_P_LOAD_WEIGHT_FEEDFORWARD]

    # ---- adaptive element: d_hat = z + L v (z in fc_state); z_dot = -L (a_model + d_hat)
    d_hat = np.zeros(3)
    if p_fc[FC_P_ADAPTIVE] > 0.5:
        gain = p_fc[FC_P_ADAPTIVE_GAIN]
        d_hat = disturbance_estimate(x_vehicle, fc_state, p_fc)
        a_model = _model_acceleration(x_vehicle, m, g, w_ff)
        for i in range(3):
            # restart from the bounded estimate, then one explicit Euler step of z
            fc_state[i] = d_hat[i] - gain * x_vehicle[3 + i]
            fc_state[i] -= dt_fc * gain * (a_model[i] + d_hat[i])

    # ---- outer loop: the acceleration wanted
    k_corr = wn / (2.0 * zeta)
    v_corr = np.empty(3)
    for i in range(3):
        v_corr[i] = k_corr * (command[i] - x_vehicle[i])
    h = math.sqrt(v_corr[0] * v_corr[0] + v_corr[1] * v_corr[1])
    vmax = p_fc[FC_P_MAX_SPEED]
    if h > vmax:
        v_corr[0] *= vmax / h
        v_corr[1] *= vmax / h
    vz = p_fc[FC_P_MAX_CLIMB_RATE]
    v_corr[2] = min(max(v_corr[2], -vz), vz)
    a_des = np.empty(3)
    for i in range(3):
        a_fb = 2.0 * zeta * wn * (command[3 + i] + v_corr[i] - x_vehicle[3 + i])
        a_des[i] = command[6 + i] + a_fb - d_hat[i]

    # ---- thrust vector, limited: lift first, then tilt and what the thrust limit leaves
    fx = m * a_des[0]
    fy = m * a_des[1]
    lift = -(m * (a_des[2] - g) - w_ff)  # upward part, -F_z
    lift = min(max(lift, max(t_min, MIN_LIFT_FRACTION * m * g)), t_max)
    h = math.sqrt(fx * fx + fy * fy)
    hmax = min(
        lift * math.tan(p_fc[FC_P_MAX_TILT]), math.sqrt(max(t_max * t_max - lift * lift, 0.0))
    )
    if h > hmax:
        fx *= hmax / h
        fy *= hmax / h
    thrust = math.sqrt(fx * fx + fy * fy + lift * lift)
    thrust = min(max(thrust, t_min), t_max)

    # ---- desired attitude: body z (down) = -F / |F|, heading north
    norm_f = math.sqrt(fx * fx + fy * fy + lift * lift)
    Rd = np.empty((3, 3))
    b3 = np.array([-fx / norm_f, -fy / norm_f, lift / norm_f])
    # b2 = b3 x (1, 0, 0) = (0, b3_z, -b3_y), normalized
    nb2 = math.sqrt(b3[2] * b3[2] + b3[1] * b3[1])
    b2 = np.array([0.0, b3[2] / nb2, -b3[1] / nb2])
    b1 = np.array(
        [
            b2[1] * b3[2] - b2[2] * b3[1],
            b2[2] * b3[0] - b2[0] * b3[2],
            b2[0] * b3[1] - b2[1] * b3[0],
        ]
    )
    for i in range(3):
        Rd[i, 0] = b1[i]
        Rd[i, 1] = b2[i]
        Rd[i, 2] = b3[i]
    qd = _quat_from_matrix(Rd)

    # ---- attitude error q_e = conj(q) (x) q_d -> desired body rates
    qw, qa, qb, qc = x_vehicle[6], x_vehicle[7], x_vehicle[8], x_vehicle[9]
    qn = math.sqrt(qw * qw + qa * qa + qb * qb + qc * qc)
    qw, qa, qb, qc = qw / qn, -qa / qn, -qb / qn, -qc / qn  # conjugate, normalized
    ew = qw * qd[0] - qa * qd[1] - qb * qd[2] - qc * qd[3]
    ex = qw * qd[1] + qa * qd[0] + qb * qd[3] - qc * qd[2]
    ey = qw * qd[2] - qa * qd[3] + qb * qd[0] + qc * qd[1]
    ez = qw * qd[3] + qa * qd[2] - qb * qd[1] + qc * qd[0]
    sign = 1.0 if ew >= 0.0 else -1.0
    k_att = 2.0 * p_fc[FC_P_ATTITUDE_FREQUENCY] * sign
    w_des0, w_des1, w_des2 = k_att * ex, k_att * ey, k_att * ez

    # ---- rate loop: Q = I K (w_des - w) + w x I w, saturated
    w0, w1, w2 = x_vehicle[10], x_vehicle[11], x_vehicle[12]
    ix, iy, iz = p_vehicle[P_IXX], p_vehicle[P_IYY], p_vehicle[P_IZZ]
    k = p_fc[FC_P_RATE_GAIN]
    moments = np.empty(3)
    moments[0] = ix * k * (w_des0 - w0) + (w1 * iz * w2 - w2 * iy * w1)
    moments[1] = iy * k * (w_des1 - w1) + (w2 * ix * w0 - w0 * iz * w2)
    moments[2] = iz * k * (w_des2 - w2) + (w0 * iy * w1 - w1 * ix * w0)
    for i in range(3):
        lim = p_vehicle[P_MAX_MOMENT + i]
        moments[i] = min(max(moments[i], -lim), lim)
    return thrust, moments


# ----------------------------------------------------------------------------- Python wrapper


class FlightController:
    """The flight controller with its state, for use outside the world stepper.

    Parameters
    ----------
    params : FlightControllerParams, optional
    vehicle_params : VehicleParams or (VEHICLE_PARAM_SIZE,) ndarray, optional
        The vehicle model the controller inverts (default `VehicleParams()`).

    Examples
    --------
    >>> fc = FlightController()
    >>> from slung_env.sim.vehicle import hover_state
    >>> x = hover_state([0.0, 0.0, -30.0], VehicleParams())
    >>> thrust, moments = fc.compute(x, np.r_[x[:3], np.zeros(6)])
    >>> round(thrust, 1)
    627.6
    """

    def __init__(
        self,
        params: FlightControllerParams | None = None,
        vehicle_params: VehicleParams | np.ndarray | None = None,
    ) -> None:
        self.params = params if params is not None else FlightControllerParams()
        if not isinstance(self.params, FlightControllerParams):
            raise ValueError(
                f"params: expected FlightControllerParams, got {type(self.params).__name__}"
            )
        self._p_fc = self.params.vector()
        self._p_vehicle = _param_vector(
            vehicle_params if vehicle_params is not None else VehicleParams()
        )
        self.state = np.zeros(FC_STATE_SIZE)

    @property
    def period(self) -> float:
        """Update period 1 / rate [s]."""
        return self.params.period

    def disturbance_estimate(self, x) -> np.ndarray:
        """The adaptive estimate d_hat (3,) [m/s^2], NED, for the vehicle state x (17,)."""
        return disturbance_estimate(validate_state(x), self.state, self._p_fc)

    def reset(self) -> None:
        """Zero the adaptive observer state (d_hat = L v: zero for a vehicle at rest)."""
        self.state[:] = 0.0

    def compute(self, x, command) -> tuple[float, np.ndarray]:
        """(thrust [N], moments (3,) [N m]) for the vehicle state x (17,) and `command` (9,).

        Checks the inputs (ValueError naming `x` or the command entry), then advances the
        adaptive state by one period.
        """
        xv = validate_state(x)
        if np.shape(command) != (ACTION_SIZE,):
            raise ValueError(f"command: expected shape ({ACTION_SIZE},), got {np.shape(command)}")
        try:
            split_action(command)
        except ValueError as err:
            raise ValueError(str(err).replace("action:", "command:", 1)) from None
        cmd = np.ascontiguousarray(command, dtype=np.float64)
        thrust, moments = fc_compute(xv, cmd, self.state, self._p_fc, self._p_vehicle, self.period)
        return float(thrust), moments
