"""Vehicle 6-DOF: free fall, trim, rigid-body invariants, drag, hook moment, rotor lags and rate
limits, step vs derivative consistency and convergence, hook/camera poses, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slung_env.frames import quaternion_to_matrix
from slung_env.sim.vehicle import (
    GRAVITY,
    P_AIR_DENSITY,
    P_CAMERA_OFFSET,
    P_DRAG_AREA,
    P_GRAVITY,
    P_HOOK_OFFSET,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_MASS,
    P_MAX_MOMENT,
    P_MAX_THRUST,
    P_MIN_THRUST,
    P_MOMENT_RATE_LIMIT,
    P_MOMENT_TIME_CONSTANT,
    P_THRUST_RATE_LIMIT,
    P_THRUST_TIME_CONSTANT,
    VEHICLE_PARAM_SIZE,
    VEHICLE_STATE_SIZE,
    X_MOMENT,
    X_OMEGA,
    X_POS,
    X_QUAT,
    X_THRUST,
    X_VEL,
    VehicleParams,
    camera_pose,
    hook_position,
    hook_velocity,
    hover_state,
    validate_state,
    vehicle_derivative,
    vehicle_step,
)

PARAMS = VehicleParams(hook_offset=(0.0, 0.0, 0.5))  # the figures below assume 0.5 m
P = PARAMS.vector()
ZERO3 = np.zeros(3)
START = np.array([1.0, -2.0, -30.0])  # [m] NED


def quat(axis, angle) -> np.ndarray:
    """Unit quaternion (4,) of a rotation by `angle` [rad] about `axis` (3,)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    return np.r_[math.cos(angle / 2), math.sin(angle / 2) * a]


def quat_mul(p, q) -> np.ndarray:
    w1, v1 = p[0], p[1:]
    w2, v2 = q[0], q[1:]
    return np.r_[w1 * w2 - v1 @ v2, w1 * v2 + w2 * v1 + np.cross(v1, v2)]


def derivative(x, thrust, moments, hook=ZERO3, wind=ZERO3, p=P) -> np.ndarray:
    dx = np.empty(VEHICLE_STATE_SIZE)
    vehicle_derivative(x, float(thrust), np.asarray(moments, float), hook, wind, p, dx)
    return dx


def general_state() -> np.ndarray:
    """Tilted, rotating, moving, with the rotor states away from their commands."""
    x = hover_state(START, PARAMS)
    x[X_VEL] = (2.0, -1.0, 0.5)
    x[X_QUAT] = quat((0.3, -0.5, 0.8), 0.4)
    x[X_OMEGA] = (0.4, -0.3, 0.6)
    x[X_THRUST] = 600.0
    x[X_MOMENT] = (2.0, -3.0, 1.0)
    return x


GENERAL_INPUTS = dict(
    thrust=650.0,
    moments=np.array([5.0, -4.0, 3.0]),
    hook=np.array([3.0, -2.0, 40.0]),
    wind=np.array([-3.0, 2.0, 0.3]),
)


# ----------------------------------------------------------------------------- layout


def test_state_layout_and_parameter_vector():
    assert VEHICLE_STATE_SIZE == 17
    assert (X_POS, X_VEL, X_QUAT, X_OMEGA, X_THRUST, X_MOMENT) == (
        slice(0, 3),
        slice(3, 6),
        slice(6, 10),
        slice(10, 13),
        13,
        slice(14, 17),
    )
    p = VehicleParams(mass=70.0, inertia=(4.0, 11.0, 9.0), hook_offset=(0.1, 0.2, 0.6)).vector()
    assert p.shape == (VEHICLE_PARAM_SIZE,) and p.dtype == np.float64
    assert p[P_MASS] == 70.0
    assert (p[P_IXX], p[P_IYY], p[P_IZZ]) == (4.0, 11.0, 9.0)
    assert tuple(p[P_HOOK_OFFSET : P_HOOK_OFFSET + 3]) == (0.1, 0.2, 0.6)
    assert tuple(p[P_CAMERA_OFFSET : P_CAMERA_OFFSET + 3]) == PARAMS.camera_offset
    assert tuple(p[P_DRAG_AREA : P_DRAG_AREA + 3]) == PARAMS.drag_area
    assert p[P_THRUST_TIME_CONSTANT] == PARAMS.thrust_time_constant
    assert p[P_MOMENT_TIME_CONSTANT] == PARAMS.moment_time_constant
    assert p[P_GRAVITY] == GRAVITY
    # max thrust: the thrust/weight margin 1.39 over vehicle + bucket (docs/parameters.md#vehicle)
    assert PARAMS.max_thrust / ((64.0 + 3.81) * GRAVITY) == pytest.approx(1.39, abs=0.01)


# ----------------------------------------------------------------------------- translation


def test_free_fall_accelerates_at_g():
    x = hover_state(START, PARAMS)
    x[X_THRUST] = 0.0
    dx = derivative(x, 0.0, ZERO3)
    np.testing.assert_allclose(dx[X_VEL], [0.0, 0.0, GRAVITY], atol=1e-14)

    p = dataclasses.replace(PARAMS, air_density=0.0).vector()
    dt, n = 1e-3, 1000
    for _ in range(n):
        vehicle_step(x, 0.0, ZERO3, ZERO3, ZERO3, p, dt)
    t = n * dt
    assert x[X_VEL][2] == pytest.approx(GRAVITY * t, rel=1e-12)
    # semi-implicit Euler (position from the new velocity): z = g dt^2 n (n + 1) / 2
    assert x[2] - START[2] == pytest.approx(GRAVITY * dt * dt * n * (n + 1) / 2, rel=1e-9)
    np.testing.assert_allclose(x[0:2], START[0:2], atol=0)
    np.testing.assert_allclose(x[X_OMEGA], 0.0, atol=0)

    # with air, the top drag area slows the fall: v = v_t tanh(g t / v_t)
    x2 = hover_state(START, PARAMS)
    x2[X_THRUST] = 0.0
    for _ in range(n):
        vehicle_step(x2, 0.0, ZERO3, ZERO3, ZERO3, P, dt)
    v_t = math.sqrt(2 * PARAMS.mass * GRAVITY / (PARAMS.air_density * PARAMS.drag_area[2]))
    assert x2[X_VEL][2] == pytest.approx(v_t * math.tanh(GRAVITY * t / v_t), rel=1e-3)


@pytest.mark.parametrize("extra_weight", [0.0, 37.4])
def test_hover_state_is_an_equilibrium(extra_weight):
    x = hover_state(START, PARAMS, extra_weight=extra_weight)
    thrust = PARAMS.mass * GRAVITY + extra_weight
    assert x[X_THRUST] == pytest.approx(thrust)
    np.testing.assert_array_equal(x[X_QUAT], [1.0, 0.0, 0.0, 0.0])
    hook = np.array([0.0, 0.0, extra_weight])
    dx = derivative(x, thrust, ZERO3, hook)
    np.testing.assert_allclose(dx, 0.0, atol=1e-12)
    x0 = x.copy()
    for _ in range(2000):
        vehicle_step(x, thrust, ZERO3, hook, ZERO3, P, 1e-3)
    np.testing.assert_allclose(x, x0, atol=1e-9)
    # without the hook force it is not one (so the test above can fail)
    if extra_weight:
        assert derivative(x0, thrust, ZERO3)[5] == pytest.approx(-extra_weight / PARAMS.mass)


def test_hover_state_offset_hook_is_trimmed():
    params = dataclasses.replace(PARAMS, hook_offset=(0.2, -0.1, 0.5))
    x = hover_state(START, params, extra_weight=50.0)
    dx = derivative(x, x[X_THRUST], x[X_MOMENT], np.array([0.0, 0.0, 50.0]), p=params.vector())
    np.testing.assert_allclose(dx, 0.0, atol=1e-12)


def test_thrust_acts_along_body_minus_z():
    x = hover_state(START, PARAMS)
    x[X_QUAT] = quat((1.0, 0.0, 0.0), 0.3)  # roll right 0.3 rad
    p = dataclasses.replace(PARAMS, air_density=0.0).vector()
    dx = derivative(x, x[X_THRUST], ZERO3, p=p)
    R = quaternion_to_matrix(x[X_QUAT])
    expected = R @ [0.0, 0.0, -x[X_THRUST] / PARAMS.mass] + [0.0, 0.0, GRAVITY]
    np.testing.assert_allclose(dx[X_VEL], expected, atol=1e-12)
    assert dx[4] > 0.0  # rolled right: pushed east


def test_drag_opposes_the_relative_wind():
    rho, (cx, cy, cz) = PARAMS.air_density, PARAMS.drag_area
    m = PARAMS.mass
    x = hover_state(START, PARAMS)
    thrust = x[X_THRUST]
    # level, heading north, wind from the south at 5 m/s: front area, pushed north
    dx = derivative(x, thrust, ZERO3, wind=np.array([5.0, 0.0, 0.0]))
    np.testing.assert_allclose(dx[X_VEL], [0.5 * rho * cx * 25.0 / m, 0.0, 0.0], atol=1e-12)
    # heading east (yaw 90 deg): the same wind meets the side area
    x[X_QUAT] = quat((0.0, 0.0, 1.0), math.pi / 2)
    dx = derivative(x, thrust, ZERO3, wind=np.array([5.0, 0.0, 0.0]))
    np.testing.assert_allclose(dx[X_VEL], [0.5 * rho * cy * 25.0 / m, 0.0, 0.0], atol=1e-12)
    # a general case: drag force . relative velocity < 0, and no drag moving with the air
    rng = np.random.default_rng(3)
    p0 = dataclasses.replace(PARAMS, air_density=0.0).vector()
    for _ in range(20):
        x = general_state()
        x[X_QUAT] = quat(rng.normal(size=3), rng.uniform(0, math.pi))
        x[X_VEL] = rng.normal(scale=4.0, size=3)
        wind = rng.normal(scale=4.0, size=3)
        drag = m * (derivative(x, 600.0, ZERO3, wind=wind) - derivative(x, 600.0, ZERO3, p=p0))
        assert drag[X_VEL] @ (x[X_VEL] - wind) < 0.0
        no_drag = derivative(x, 600.0, ZERO3, wind=x[X_VEL].copy())
        np.testing.assert_allclose(no_drag, derivative(x, 600.0, ZERO3, p=p0), atol=1e-12)
    # per body axis: top area for a vertical relative wind when level
    x = hover_state(START, PARAMS)
    dx = derivative(x, thrust, ZERO3, wind=np.array([0.0, 0.0, -4.0]))  # updraft
    assert dx[5] == pytest.approx(-0.5 * rho * cz * 16.0 / m)


# ----------------------------------------------------------------------------- rotation


def test_hook_force_produces_r_cross_f_moment():
    rng = np.random.default_rng(7)
    p0 = dataclasses.replace(PARAMS, air_density=0.0).vector()
    inertia = np.diag(PARAMS.inertia)
    r = np.asarray(PARAMS.hook_offset)
    for _ in range(10):
        x = general_state()
        x[X_QUAT] = quat(rng.normal(size=3), rng.uniform(0, math.pi))
        x[X_OMEGA] = rng.normal(size=3)
        force = rng.normal(scale=30.0, size=3)
        with_f = derivative(x, 600.0, ZERO3, force, p=p0)
        without = derivative(x, 600.0, ZERO3, p=p0)
        R = quaternion_to_matrix(x[X_QUAT])
        np.testing.assert_allclose(
            inertia @ (with_f[X_OMEGA] - without[X_OMEGA]), np.cross(r, R.T @ force), atol=1e-12
        )
        np.testing.assert_allclose(with_f[X_VEL] - without[X_VEL], force / PARAMS.mass, atol=1e-12)
    # level, pulled forward at the hook below the CG: nose up (positive pitch moment)
    x = hover_state(START, PARAMS)
    dx = derivative(x, x[X_THRUST], ZERO3, np.array([10.0, 0.0, 0.0]))
    np.testing.assert_allclose(dx[X_OMEGA], [0.0, 10.0 * 0.5 / PARAMS.inertia[1], 0.0])


def test_rotor_moments_and_gyroscopic_term():
    x = hover_state(START, PARAMS)
    x[X_MOMENT] = (3.0, -6.0, 2.0)
    x[X_OMEGA] = (0.5, -0.2, 0.7)
    inertia = np.diag(PARAMS.inertia)
    w = x[X_OMEGA]
    dx = derivative(x, x[X_THRUST], x[X_MOMENT])
    np.testing.assert_allclose(
        inertia @ dx[X_OMEGA], x[X_MOMENT] - np.cross(w, inertia @ w), atol=1e-12
    )


def test_torque_free_rotation_conserves_momentum_and_energy():
    x = hover_state(START, PARAMS)
    x[X_THRUST] = 0.0
    x[X_OMEGA] = (1.0, 0.3, -2.0)
    inertia = np.diag(PARAMS.inertia)

    def invariants(x):
        R = quaternion_to_matrix(x[X_QUAT])
        w = x[X_OMEGA]
        return R @ (inertia @ w), 0.5 * w @ inertia @ w

    h0, e0 = invariants(x)
    dt = 1e-4
    worst_h, worst_e = 0.0, 0.0
    for k in range(20000):  # 2 s, several tumbles
        vehicle_step(x, 0.0, ZERO3, ZERO3, ZERO3, P, dt)
        if k % 500 == 0:
            h, e = invariants(x)
            worst_h = max(worst_h, np.linalg.norm(h - h0) / np.linalg.norm(h0))
            worst_e = max(worst_e, abs(e - e0) / e0)
    assert worst_h < 2e-3
    assert worst_e < 2e-3
    assert np.linalg.norm(x[X_QUAT]) == pytest.approx(1.0, abs=1e-14)
    # the rates did change direction in the body (the test exercises w x I w)
    assert np.linalg.norm(x[X_OMEGA] - np.array([1.0, 0.3, -2.0])) > 0.1


def test_quaternion_update_is_the_exact_rotation():
    x = hover_state(START, PARAMS)
    x[X_THRUST] = 0.0
    w = np.array([0.0, 0.0, 2.0])  # pure yaw: no gyroscopic coupling, so w stays constant
    x[X_OMEGA] = w
    p = dataclasses.replace(PARAMS, air_density=0.0).vector()
    dt = 0.05
    for _ in range(10):
        vehicle_step(x, 0.0, ZERO3, ZERO3, ZERO3, p, dt)
    np.testing.assert_allclose(x[X_QUAT], quat((0.0, 0.0, 1.0), 1.0), atol=1e-14)


# ----------------------------------------------------------------------------- rotor lags


def test_lags_reach_63_percent_in_one_time_constant():
    dt = 1e-4
    x = hover_state(START, PARAMS)
    t0, m0 = x[X_THRUST], x[X_MOMENT].copy()
    d_thrust, d_moment = 20.0, np.array([1.0, -2.0, 1.5])  # below the rate limits
    n_t = round(PARAMS.thrust_time_constant / dt)
    n_m = round(PARAMS.moment_time_constant / dt)
    for k in range(max(n_t, n_m)):
        vehicle_step(x, t0 + d_thrust, m0 + d_moment, ZERO3, ZERO3, P, dt)
        if k + 1 == n_t:
            frac_t = (x[X_THRUST] - t0) / d_thrust
        if k + 1 == n_m:
            frac_m = (x[X_MOMENT] - m0) / d_moment
    assert frac_t == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    np.testing.assert_allclose(frac_m, 1.0 - math.exp(-1.0), atol=1e-9)
    dx = derivative(hover_state(START, PARAMS), t0 + d_thrust, m0 + d_moment)
    assert dx[X_THRUST] == pytest.approx(d_thrust / PARAMS.thrust_time_constant)
    np.testing.assert_allclose(dx[X_MOMENT], d_moment / PARAMS.moment_time_constant)


def test_rate_limits_and_saturation_are_respected():
    dt = 1e-3
    x = hover_state(START, PARAMS)
    x[X_THRUST] = 0.0
    rate_t = PARAMS.thrust_rate_limit
    rate_m = np.asarray(PARAMS.moment_rate_limit)
    max_m = np.asarray(PARAMS.max_moment)
    big_m = np.array([1e4, -1e4, 1e4])
    history = [x[[13, 14, 15, 16]].copy()]
    for _ in range(2000):
        vehicle_step(x, 1e5, big_m, ZERO3, ZERO3, P, dt)
        history.append(x[[13, 14, 15, 16]].copy())
    h = np.array(history)
    steps = np.abs(np.diff(h, axis=0))
    assert np.all(steps[:, 0] <= rate_t * dt * (1 + 1e-12))
    assert np.all(steps[:, 1:] <= rate_m * dt * (1 + 1e-12))
    # the limits bind at the start (else the test would prove nothing)
    assert steps[0, 0] == pytest.approx(rate_t * dt)
    np.testing.assert_allclose(steps[0, 1:], rate_m * dt)
    # saturated commands: the actuators end at their authority, never beyond
    assert h[:, 0].max() <= PARAMS.max_thrust
    assert h[-1, 0] == pytest.approx(PARAMS.max_thrust)
    assert np.all(np.abs(h[:, 1:]) <= max_m)
    np.testing.assert_allclose(h[-1, 1:], max_m * np.sign(big_m), rtol=1e-5)
    # the derivative applies the same limits
    y = hover_state(START, PARAMS)
    y[X_THRUST] = 0.0
    dx = derivative(y, 1e5, big_m)
    assert dx[X_THRUST] == pytest.approx(rate_t)
    np.testing.assert_allclose(dx[X_MOMENT], rate_m * np.sign(big_m))
    # and the lower thrust limit (a negative command lags towards min_thrust = 0)
    y = hover_state(START, PARAMS)
    y[X_THRUST] = 100.0
    dx = derivative(y, -500.0, ZERO3)
    assert dx[X_THRUST] == pytest.approx(-100.0 / PARAMS.thrust_time_constant)


# ----------------------------------------------------------------------------- consistency


def test_step_agrees_with_derivative_to_first_order():
    x = general_state()
    f = derivative(x, **GENERAL_INPUTS)
    errors = []
    for dt in (1e-3, 1e-4, 1e-5):
        y = x.copy()
        vehicle_step(
            y,
            GENERAL_INPUTS["thrust"],
            GENERAL_INPUTS["moments"],
            GENERAL_INPUTS["hook"],
            GENERAL_INPUTS["wind"],
            P,
            dt,
        )
        errors.append(np.linalg.norm((y - x) / dt - f))
    errors = np.array(errors) / np.linalg.norm(f)
    assert np.all(errors[1:] < errors[:-1])
    ratio = errors[:-1] / errors[1:]
    np.testing.assert_allclose(ratio, 10.0, rtol=0.2)  # O(dt)
    assert errors[-1] < 1e-4


def test_step_converges_to_the_exact_solution():
    x0 = general_state()
    args = (
        GENERAL_INPUTS["thrust"],
        GENERAL_INPUTS["moments"],
        GENERAL_INPUTS["hook"],
        GENERAL_INPUTS["wind"],
        P,
    )
    t_end = 1.0

    def rhs(_t, y):
        dx = np.empty(VEHICLE_STATE_SIZE)
        vehicle_derivative(np.ascontiguousarray(y), *args, dx)
        return dx

    exact = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-11).y[:, -1]
    exact[X_QUAT] /= np.linalg.norm(exact[X_QUAT])
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        x = x0.copy()
        for _ in range(round(t_end / dt)):
            vehicle_step(x, *args, dt)
        errors.append(np.linalg.norm(x - exact))
    ratio = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratio, 2.0, rtol=0.15)  # first order
    assert errors[-1] < 0.05


# ----------------------------------------------------------------------------- poses


def test_hook_and_camera_poses():
    x = hover_state(START, PARAMS)
    x[X_QUAT] = quat((0.0, 0.0, 1.0), math.pi / 2)  # heading east
    np.testing.assert_allclose(hook_position(x, P), START + np.array([0.0, 0.0, 0.5]), atol=1e-14)
    pos, R = camera_pose(x, P)
    np.testing.assert_allclose(
        pos, START + np.array([0.0, 0.3, 0.4]), atol=1e-14
    )  # nose points east
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-14)

    x = general_state()
    R_ref = quaternion_to_matrix(x[X_QUAT])
    pos, R = camera_pose(x, P)
    np.testing.assert_allclose(R, R_ref, atol=1e-14)
    np.testing.assert_allclose(pos, x[X_POS] + R_ref @ PARAMS.camera_offset, atol=1e-14)
    np.testing.assert_allclose(
        hook_position(x, P), x[X_POS] + R_ref @ PARAMS.hook_offset, atol=1e-14
    )


def test_hook_velocity_is_the_derivative_of_the_hook_position():
    x0 = general_state()
    w = x0[X_OMEGA].copy()

    def rigid(t):
        """Constant-velocity, constant-body-rate motion, exactly (any rates)."""
        x = x0.copy()
        x[X_POS] = x0[X_POS] + t * x0[X_VEL]
        x[X_QUAT] = quat_mul(x0[X_QUAT], quat(w, np.linalg.norm(w) * t))
        return x

    h = 1e-6
    fd = (hook_position(rigid(h), P) - hook_position(rigid(-h), P)) / (2 * h)
    np.testing.assert_allclose(hook_velocity(x0, P), fd, atol=1e-7)
    assert np.linalg.norm(hook_velocity(x0, P) - x0[X_VEL]) > 0.1  # omega x r matters


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass", 0.0),
        ("mass", float("nan")),
        ("inertia", (5.0, 12.0)),
        ("inertia", (5.0, -1.0, 10.0)),
        ("inertia", (1.0, 1.0, 5.0)),  # not a rigid body: Izz > Ixx + Iyy
        ("thrust_time_constant", 0.0),
        ("moment_time_constant", -0.1),
        ("max_thrust", 500.0),  # below the weight
        ("min_thrust", -1.0),
        ("min_thrust", 700.0),
        ("thrust_rate_limit", 0.0),
        ("max_moment", (60.0, 0.0, 60.0)),
        ("moment_rate_limit", (1.0, 1.0)),
        ("drag_area", (0.5, -1.2, 0.8)),
        ("air_density", -1.0),
        ("hook_offset", (0.0, float("inf"), 0.5)),
        ("camera_offset", "front"),
    ],
)
def test_bad_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: value})


def test_bad_helper_inputs():
    with pytest.raises(ValueError, match="position"):
        hover_state([0.0, 0.0], PARAMS)
    with pytest.raises(ValueError, match="position"):
        hover_state([0.0, np.nan, -3.0], PARAMS)
    with pytest.raises(ValueError, match="extra_weight"):
        hover_state(START, PARAMS, extra_weight=500.0)  # beyond max_thrust
    with pytest.raises(ValueError, match="extra_weight"):
        hover_state(START, PARAMS, extra_weight=float("nan"))
    with pytest.raises(ValueError, match="p:"):
        hover_state(START, np.zeros(3))
    # the packed vector is accepted too (the world stepper passes it)
    np.testing.assert_array_equal(hover_state(START, P), hover_state(START, PARAMS))
    with pytest.raises(ValueError, match="x: expected shape"):
        validate_state(np.zeros(16))
    with pytest.raises(ValueError, match="not finite"):
        validate_state(np.full(17, np.nan))
    with pytest.raises(ValueError, match="quaternion"):
        validate_state(np.zeros(17))
    assert validate_state(hover_state(START, PARAMS)).shape == (17,)


def test_parameters_are_frozen_and_typed():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PARAMS.mass = 1.0  # type: ignore[misc]
    p = VehicleParams(inertia=[5, 12, 10], max_thrust=900)
    assert p.inertia == (5.0, 12.0, 10.0) and isinstance(p.inertia, tuple)
    assert p.vector()[P_MAX_THRUST] == 900.0
    assert p.vector()[P_MIN_THRUST] == 0.0
    assert p.vector()[P_AIR_DENSITY] == 1.225
    assert p.vector()[P_THRUST_RATE_LIMIT] == PARAMS.thrust_rate_limit
    assert tuple(p.vector()[P_MAX_MOMENT : P_MAX_MOMENT + 3]) == PARAMS.max_moment
    assert tuple(p.vector()[P_MOMENT_RATE_LIMIT : P_MOMENT_RATE_LIMIT + 3]) == (
        PARAMS.moment_rate_limit
    )
