"""Flight controller in closed loop with the vehicle (vehicle_step at 1 ms, fc_compute at 100 Hz,
no load, no wind): hover, steps, ramps, the tilt and thrust limits, an unmodelled constant force
with and without the adaptive element, a yaw disturbance, the wrapper class, bad input.

Measured with the defaults (wn = 0.7 rad/s, zeta = 0.7, attitude 1.75 rad/s, rate gain 6 /s,
rotor lags 0.06 / 0.15 s); the linear design (docstring of flight_controller) predicts 9.4 %
and 6.3 s for the horizontal step:

| case | overshoot | 2 % settling |
|---|---|---|
| 5 m north step | 8.8 % | 6.3 s |
| 5 m climb step | 4.4 % | 8.3 s |
| 5 m north step, adaptive on | 9.4 % | 6.4 s |

2 m/s ramp with the full command (position, velocity): steady lag 0.039 m = the front drag
0.5 rho C_D S v^2 / (M wn^2); position-only command: 4.04 m = 2 zeta v / wn + the drag lag.
40 N down at the hook: offset 1.276 m = F / (M wn^2) without adaptation, < 1e-6 m with it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slung_env.sim.flight_controller import (
    FC_P_ADAPTIVE,
    FC_P_MAX_TILT,
    FC_P_POSITION_FREQUENCY,
    FC_PARAM_SIZE,
    FC_STATE_SIZE,
    FlightController,
    FlightControllerParams,
    disturbance_estimate,
    fc_compute,
)
from slung_env.sim.vehicle import (
    GRAVITY,
    X_OMEGA,
    X_QUAT,
    X_THRUST,
    VehicleParams,
    hover_state,
    vehicle_step,
)

VEHICLE = VehicleParams(hook_offset=(0.0, 0.0, 0.5))
FC = FlightControllerParams(adaptive=False)  # the tests turn adaptation on where they need it
DT = 1e-3  # [s] physics step
START = np.array([0.0, 0.0, -30.0])  # [m] NED
WN, ZETA = FC.position_frequency, FC.position_damping
SETTLING_BOUND = 1.5 * 4.0 / (ZETA * WN)  # [s] 12.2 s


def simulate(
    duration,
    command,
    fc_params=FC,
    x0=None,
    hook_force=(0.0, 0.0, 0.0),
):
    """Closed loop; returns times (N+1,), states (N+1, 17), thrust commands (N+1,), fc_state.

    `command(t)` gives the (9,) command; `hook_force` (3,) [N] NED is a constant external force.
    """
    p_v, p_fc = VEHICLE.vector(), fc_params.vector()
    x = hover_state(START, VEHICLE) if x0 is None else np.array(x0, dtype=np.float64)
    fc_state = np.zeros(FC_STATE_SIZE)
    hook = np.asarray(hook_force, dtype=np.float64)
    wind = np.zeros(3)
    period = 1.0 / fc_params.rate
    sub = round(period / DT)
    n = round(duration / DT)
    states = np.empty((n + 1, 17))
    thrust_cmds = np.empty(n + 1)
    states[0] = x
    thrust = moments = None
    for k in range(n):
        if k % sub == 0:
            thrust, moments = fc_compute(x, command(k * DT), fc_state, p_fc, p_v, period)
        vehicle_step(x, thrust, moments, hook, wind, p_v, DT)
        states[k + 1] = x
        thrust_cmds[k + 1] = thrust
    thrust_cmds[0] = thrust_cmds[1]
    return np.arange(n + 1) * DT, states, thrust_cmds, fc_state


def hold(position, velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0)):
    c = np.r_[position, velocity, acceleration].astype(np.float64)
    return lambda _t: c


def tilt(states) -> np.ndarray:
    """Angle between body z and NED z [rad], per row."""
    q = states[:, X_QUAT]
    r22 = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2)
    return np.arccos(np.clip(r22, -1.0, 1.0))


def yaw(states) -> np.ndarray:
    q = states[:, X_QUAT]
    return np.arctan2(
        2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2)
    )


def step_figures(t, y, target):
    """(overshoot fraction, 2 % settling time [s]) of a response y from 0 to `target`."""
    overshoot = (np.max(y) - target) / target
    outside = np.flatnonzero(np.abs(y - target) > 0.02 * abs(target))
    return overshoot, t[outside[-1] + 1]


# ----------------------------------------------------------------------------- closed loop


def test_holds_hover():
    _t, x, thrust, _ = simulate(10.0, hold(START))
    assert np.max(np.abs(x[:, 0:3] - START)) < 1e-9
    assert np.max(np.abs(x[:, 3:6])) < 1e-9
    np.testing.assert_allclose(thrust, VEHICLE.mass * GRAVITY, rtol=1e-12)


def test_follows_a_5_m_horizontal_step():
    t, x, _, _ = simulate(20.0, hold(START + np.array([5.0, 0.0, 0.0])))
    overshoot, settling = step_figures(t, x[:, 0], 5.0)
    # measured 8.8 %, 6.3 s; zeta = 0.7 alone would give 4.6 %, the attitude lag adds the rest
    assert 0.046 < overshoot < 0.10
    assert 0.5 * 4.0 / (ZETA * WN) < settling < SETTLING_BOUND
    assert np.max(np.abs(x[:, 1])) < 1e-9  # nothing east
    # T = |F| while the attitude lags the desired one: measured 7.8 cm altitude excursion
    assert np.max(np.abs(x[:, 2] - START[2])) < 0.1
    assert abs(x[-1, 0] - 5.0) < 1e-3


def test_follows_a_5_m_climb_step():
    t, x, _, _ = simulate(20.0, hold(START + np.array([0.0, 0.0, -5.0])))
    climb = START[2] - x[:, 2]
    overshoot, settling = step_figures(t, climb, 5.0)
    assert overshoot < 0.10  # measured 4.4 %
    assert settling < SETTLING_BOUND  # measured 8.3 s
    assert np.max(tilt(x)) < 1e-9


def test_follows_a_2_m_per_s_ramp_with_small_lag():
    speed = 2.0

    def ramp(t):
        return np.r_[START + np.array([speed * t, 0.0, 0.0]), speed, 0.0, 0.0, 0.0, 0.0, 0.0]

    t, x, _, _ = simulate(25.0, ramp)
    lag = speed * t[-1] - x[-1, 0]
    drag_lag = 0.5 * VEHICLE.air_density * VEHICLE.drag_area[0] * speed**2 / VEHICLE.mass / WN**2
    assert lag == pytest.approx(drag_lag, rel=0.05)  # 0.039 m
    assert abs(x[-1, 3] - speed) < 1e-3

    # a position-only ramp: the type-1 lag 2 zeta v / wn (4 m)
    def position_only(t):
        return np.r_[START + np.array([speed * t, 0.0, 0.0]), np.zeros(6)]

    t, x, _, _ = simulate(30.0, position_only)
    lag = speed * t[-1] - x[-1, 0]
    assert lag == pytest.approx(2 * ZETA * speed / WN + drag_lag, rel=0.01)


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, -0.8, 0.0)])
def test_tilt_never_exceeds_max_tilt_for_a_50_m_step(direction):
    target = START + 50.0 * np.asarray(direction)
    _t, x, _, _ = simulate(35.0, hold(target))
    assert np.max(tilt(x)) < FC.max_tilt
    assert np.linalg.norm(x[-1, 0:3] - target) < 0.05
    # the limit really binds when the error-driven speed may be high: 20 deg, 20 m/s
    fast = dataclasses.replace(FC, max_tilt=math.radians(20.0), max_speed=20.0)
    _t, x, _, _ = simulate(35.0, hold(target), fc_params=fast)
    angles = tilt(x)
    assert np.max(angles) <= fast.max_tilt + math.radians(0.01)  # numerically at the limit
    assert np.sum(angles > fast.max_tilt - math.radians(0.5)) * DT > 3.0  # held there > 3 s
    assert np.linalg.norm(x[-1, 0:3] - target) < 0.05


def test_rotor_thrust_stays_within_limits():
    # a violent climb demand: the thrust saturates at max_thrust, never beyond
    def demand(t):
        up = -15.0 if t < 2.0 else 0.0
        return np.r_[START, 0.0, 0.0, 0.0, 0.0, 0.0, up]

    _t, x, thrust, _ = simulate(12.0, demand)
    assert np.max(thrust) == pytest.approx(VEHICLE.max_thrust)
    assert np.all(thrust >= VEHICLE.min_thrust) and np.all(thrust <= VEHICLE.max_thrust)
    assert np.max(x[:, X_THRUST]) <= VEHICLE.max_thrust
    assert np.max(x[:, X_THRUST]) > 0.99 * VEHICLE.max_thrust
    # and a dive demand: lift floors at 10 % of the weight, thrust >= min_thrust
    _t, x, thrust, _ = simulate(
        4.0, lambda t: np.r_[START, 0.0, 0.0, 0.0, 0.0, 0.0, 15.0 if t < 1.0 else 0.0]
    )
    assert np.min(thrust) == pytest.approx(0.1 * VEHICLE.mass * GRAVITY)
    assert np.min(x[:, X_THRUST]) >= VEHICLE.min_thrust


def test_unmodelled_constant_force_offset_and_adaptation():
    force = np.array([0.0, 0.0, 40.0])  # [N] down at the hook, like the bucket's weight
    offset = force[2] / VEHICLE.mass / WN**2  # [m] 1.276

    _t, x, _, fc_state = simulate(30.0, hold(START), hook_force=force)
    assert x[-1, 2] - START[2] == pytest.approx(offset, rel=1e-3)
    np.testing.assert_array_equal(fc_state, 0.0)  # untouched when adaptive is off

    adaptive = dataclasses.replace(FC, adaptive=True)
    _t, x, _, fc_state = simulate(30.0, hold(START), fc_params=adaptive, hook_force=force)
    assert abs(x[-1, 2] - START[2]) < 1e-3
    assert np.max(x[:, 2] - START[2]) < 0.5 * offset  # and the sag is smaller on the way
    d_hat = disturbance_estimate(x[-1], fc_state, adaptive.vector())
    np.testing.assert_allclose(d_hat, force / VEHICLE.mass, atol=1e-3)


def test_known_weight_feedforward_removes_the_offset():
    force = np.array([0.0, 0.0, 40.0])
    ff = dataclasses.replace(FC, load_weight_feedforward=40.0)
    x0 = hover_state(START, VEHICLE, extra_weight=40.0)
    _t, x, _, _ = simulate(10.0, hold(START), fc_params=ff, x0=x0, hook_force=force)
    assert np.max(np.abs(x[:, 0:3] - START)) < 1e-9


def test_adaptive_element_does_not_spoil_a_step():
    adaptive = dataclasses.replace(FC, adaptive=True)
    t, x, _, _ = simulate(20.0, hold(START + np.array([5.0, 0.0, 0.0])), fc_params=adaptive)
    overshoot, settling = step_figures(t, x[:, 0], 5.0)
    assert overshoot < 0.10  # measured 9.4 % (an integral of the error would give 20-70 %)
    assert settling < SETTLING_BOUND  # measured 6.4 s


def test_yaw_disturbance_is_rejected():
    x0 = hover_state(START, VEHICLE)
    psi0 = 0.5  # [rad] yawed east of north, turning further at 1 rad/s
    x0[X_QUAT] = (math.cos(psi0 / 2), 0.0, 0.0, math.sin(psi0 / 2))
    x0[X_OMEGA] = (0.0, 0.0, 1.0)
    t, x, _, _ = simulate(8.0, hold(START), x0=x0)
    psi = yaw(x)
    assert np.max(psi) > psi0  # it kept turning first
    late = t > 3.0
    assert np.max(np.abs(psi[late])) < math.radians(1.0)
    assert abs(psi[-1]) < math.radians(0.01)
    assert np.max(np.abs(x[:, 0:3] - START)) < 0.01
    assert np.max(np.abs(x[:, 16])) <= VEHICLE.max_moment[2]


@pytest.mark.parametrize("cover", [1.0, -1.0])
def test_heading_step_turns_the_short_way(cover):
    """A 170 deg heading error turns the short way back, with no position loss, whichever of
    the two quaternions (q or -q) stands for the attitude."""
    x0 = hover_state(START, VEHICLE)
    psi0 = math.radians(-170.0)
    x0[X_QUAT] = cover * np.array([math.cos(psi0 / 2), 0.0, 0.0, math.sin(psi0 / 2)])
    _t, x, _, _ = simulate(10.0, hold(START), x0=x0)
    psi = yaw(x)
    assert np.all(psi[: len(psi) // 2] <= math.radians(1.0))  # turned through west
    assert abs(psi[-1]) < math.radians(0.5)
    assert np.max(np.abs(x[:, 0:3] - START)) < 0.01


# ----------------------------------------------------------------------------- wrapper, input


def test_flight_controller_class():
    fc = FlightController(dataclasses.replace(FC, adaptive=True), VEHICLE)
    x = hover_state(START, VEHICLE)
    thrust, moments = fc.compute(x, np.r_[START, np.zeros(6)])
    assert thrust == pytest.approx(VEHICLE.mass * GRAVITY)
    np.testing.assert_allclose(moments, 0.0, atol=1e-12)
    assert fc.period == 0.01
    x[5] = 1.0  # sinking: the observer sees an unexplained velocity
    fc.compute(x, np.r_[START, np.zeros(6)])
    assert np.any(fc.state != 0.0)
    assert fc.disturbance_estimate(x)[2] > 0.0
    fc.reset()
    np.testing.assert_array_equal(fc.state, 0.0)
    with pytest.raises(ValueError, match="command: commanded velocity"):
        fc.compute(x, np.r_[START, np.nan, 0.0, 0.0, np.zeros(3)])
    with pytest.raises(ValueError, match="command: expected shape"):
        fc.compute(x, np.zeros(6))
    with pytest.raises(ValueError, match="x: expected shape"):
        fc.compute(np.zeros(13), np.zeros(9))
    with pytest.raises(ValueError, match="params"):
        FlightController(VEHICLE)  # type: ignore[arg-type]


def test_parameter_vector():
    p = FlightControllerParams(position_frequency=0.5, adaptive=True).vector()
    assert p.shape == (FC_PARAM_SIZE,)
    assert p[FC_P_POSITION_FREQUENCY] == 0.5
    assert p[FC_P_ADAPTIVE] == 1.0
    assert p[FC_P_MAX_TILT] == pytest.approx(math.radians(25.0))
    assert FC_STATE_SIZE == 3


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("rate", 0.0),
        ("position_frequency", -0.7),
        ("position_damping", 0.0),
        ("attitude_frequency", float("nan")),
        ("rate_gain", 0.0),
        ("max_tilt", 1.2),  # beyond 60 deg
        ("max_tilt", 0.0),
        ("max_speed", 0.0),
        ("max_climb_rate", -1.0),
        ("adaptive", "yes"),
        ("adaptive_gain", -0.1),
        ("adaptive_gain", 150.0),  # above the rate: the observer step would overshoot
        ("adaptive_limit", -1.0),
        ("load_weight_feedforward", -5.0),
    ],
)
def test_bad_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FlightControllerParams(**{field: value})
