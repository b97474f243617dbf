"""The navigation error model: error-free mode, error statistics, the acceleration model,
seeding, input checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.navigation import NavigationErrorParams, NavigationSolution

G = 9.80665


def _truth(rng):
    q = rng.standard_normal(4)
    return rng.standard_normal(3) * 10, rng.standard_normal(3), rng.standard_normal(3), q / 3.0


def test_error_free_mode_returns_the_truth_exactly():
    rng = np.random.default_rng(0)
    nav = NavigationSolution(NavigationErrorParams.error_free(), np.random.default_rng(1))
    for _ in range(50):
        pos, vel, acc, q = _truth(rng)
        est = nav.measure(pos, vel, acc, q, 0.01)
        np.testing.assert_array_equal(est.position, pos)
        np.testing.assert_array_equal(est.velocity, vel)
        np.testing.assert_array_equal(est.acceleration, acc)
        np.testing.assert_array_equal(est.attitude, q)
    errors = nav.errors
    for e in (errors.position, errors.velocity, errors.attitude, errors.accelerometer_bias):
        np.testing.assert_array_equal(e, np.zeros(3))


def _lag1(x: np.ndarray) -> float:
    """Lag-1 autocorrelation pooled over the columns of x : (N, k)."""
    x = x - x.mean(axis=0)
    return float(np.sum(x[1:] * x[:-1]) / np.sum(x * x))


def test_error_statistics_match_the_parameters():
    """Stationary std and correlation time of each Gauss-Markov error, from a long run
    with dt = tau / 8 .. tau / 2 (the exact discretization gives lag-1 correlation exp(-dt/tau))."""
    params = NavigationErrorParams(
        position_sigma=0.3,
        position_correlation_time=2.0,
        velocity_sigma=0.07,
        velocity_correlation_time=0.5,
        tilt_sigma=0.004,
        heading_sigma=0.012,
        attitude_correlation_time=4.0,
        accelerometer_bias_sigma=0.0,
        acceleration_noise_density=0.0,
    )
    nav = NavigationSolution(params, np.random.default_rng(7))
    dt, steps = 0.25, 40_000
    pos, vel = np.zeros(3), np.zeros(3)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    dp, dv, eps = (np.empty((steps, 3)) for _ in range(3))
    for k in range(steps):
        est = nav.measure(pos, vel, np.zeros(3), q, dt)
        dp[k], dv[k] = est.position, est.velocity
        eps[k] = nav.errors.attitude  # C^ = Rot(eps) C: test_acceleration_is_the_specific_force
    for errors, sigma, tau in (
        (dp, np.full(3, 0.3), 2.0),
        (dv, np.full(3, 0.07), 0.5),
        (eps, np.array([0.004, 0.004, 0.012]), 4.0),
    ):
        np.testing.assert_allclose(errors.std(axis=0), sigma, rtol=0.06)
        tau_hat = -dt / np.log(_lag1(errors))
        assert tau_hat == pytest.approx(tau, rel=0.08)


def test_default_parameters_are_the_dgps_ins_rows():
    p = NavigationErrorParams()
    assert p.enabled
    assert p.position_sigma == 0.1 and p.velocity_sigma == 0.05
    assert np.degrees(p.tilt_sigma) == pytest.approx(0.3)
    assert np.degrees(p.heading_sigma) == pytest.approx(0.75)
    assert p.accelerometer_bias_sigma == pytest.approx(2e-3 * G, rel=0.02)


def test_accelerometer_bias_is_constant_in_an_episode_and_drawn_at_reset():
    params = NavigationErrorParams(accelerometer_bias_sigma=0.03)
    nav = NavigationSolution(params, np.random.default_rng(11))
    b0 = nav.errors.accelerometer_bias.copy()
    for _ in range(20):
        nav.measure(np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 0, 0, 0], 0.01)
    np.testing.assert_array_equal(nav.errors.accelerometer_bias, b0)
    biases = []
    for _ in range(3000):
        nav.reset()
        biases.append(nav.errors.accelerometer_bias)
    np.testing.assert_allclose(np.std(biases, axis=0), 0.03, rtol=0.06)


def test_acceleration_noise_is_white_with_the_given_density():
    params = NavigationErrorParams(
        tilt_sigma=0.0,
        heading_sigma=0.0,
        accelerometer_bias_sigma=0.0,
        acceleration_noise_density=0.005,
    )
    nav = NavigationSolution(params, np.random.default_rng(5))
    dt = 0.01
    acc = np.array([0.3, -0.2, 0.1])
    noise = np.array(
        [
            nav.measure(np.zeros(3), np.zeros(3), acc, [1.0, 0, 0, 0], dt).acceleration - acc
            for _ in range(20_000)
        ]
    )
    np.testing.assert_allclose(noise.std(axis=0), 0.005 / np.sqrt(dt), rtol=0.03)
    assert abs(_lag1(noise)) < 0.02


def test_acceleration_is_the_specific_force_estimate():
    """a^ = Rot(eps) (a - g e_z) + g e_z + C^ b; in hover a tilt error eps reads as
    g (-eps_y, eps_x, 0)."""
    params = NavigationErrorParams(acceleration_noise_density=0.0)
    nav = NavigationSolution(params, np.random.default_rng(2))
    rng = np.random.default_rng(3)
    e_z = np.array([0.0, 0.0, 1.0])
    for _ in range(20):
        pos, vel, acc, q = _truth(rng)
        est = nav.measure(pos, vel, acc, q, 0.1)
        err = nav.errors
        rot_eps = Rotation.from_rotvec(np.array(err.attitude)).as_matrix()
        C = quaternion_to_matrix(q)
        C_hat = quaternion_to_matrix(est.attitude)
        np.testing.assert_allclose(C_hat, rot_eps @ C, atol=1e-12)
        expected = rot_eps @ (acc - G * e_z) + G * e_z + C_hat @ err.accelerometer_bias
        np.testing.assert_allclose(est.acceleration, expected, atol=1e-12)
        np.testing.assert_allclose(est.position - pos, err.position, atol=1e-12)
        np.testing.assert_allclose(est.velocity - vel, err.velocity, atol=1e-12)
    # hover, level, no bias: the sign of the gravity-compensation error
    params = NavigationErrorParams(acceleration_noise_density=0.0, accelerometer_bias_sigma=0.0)
    nav = NavigationSolution(params, np.random.default_rng(4))
    est = nav.measure(np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 0, 0, 0], 0.01)
    eps = nav.errors.attitude
    assert np.linalg.norm(eps[:2]) > 1e-3  # a tilt error large enough to see the sign
    # to first order in eps; the rest is O(g |eps|^2)
    np.testing.assert_allclose(
        est.acceleration[:2], G * np.array([-eps[1], eps[0]]), rtol=0, atol=G * eps @ eps
    )


def _sequence(seed: int) -> np.ndarray:
    nav = NavigationSolution(NavigationErrorParams(), np.random.default_rng(seed))
    out = []
    for k in range(50):
        est = nav.measure([k, 0, -30], [1, 0, 0], [0, 0.1, 0], [1.0, 0, 0, 0], 0.01)
        out.append(np.concatenate([est.position, est.velocity, est.acceleration, est.attitude]))
    return np.array(out)


def test_seeded_runs_are_deterministic():
    np.testing.assert_array_equal(_sequence(42), _sequence(42))
    assert not np.allclose(_sequence(42), _sequence(43))
    nav = NavigationSolution(NavigationErrorParams(), np.random.default_rng(42))
    first = nav.errors.position.copy()
    nav.reset(np.random.default_rng(42))
    np.testing.assert_array_equal(nav.errors.position, first)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("position_sigma", -0.1),
        ("velocity_sigma", np.nan),
        ("tilt_sigma", np.inf),
        ("position_correlation_time", 0.0),
        ("attitude_correlation_time", -1.0),
        ("accelerometer_bias_sigma", -1e-3),
        ("gravity", 0.0),
        ("enabled", "yes"),
    ],
)
def test_bad_parameters_raise(field, value):
    with pytest.raises(ValueError, match=f"^{field}: must be"):
        NavigationErrorParams(**{field: value})


def test_bad_measure_inputs_raise():
    nav = NavigationSolution(NavigationErrorParams(), np.random.default_rng(0))
    good = dict(
        truth_position=np.zeros(3),
        truth_velocity=np.zeros(3),
        truth_acceleration=np.zeros(3),
        truth_attitude=np.array([1.0, 0, 0, 0]),
        dt=0.01,
    )
    for field, value, match in [
        ("truth_position", np.zeros(2), "expected shape"),
        ("truth_velocity", [np.nan, 0, 0], "finite"),
        ("truth_acceleration", "up", "3 finite numbers"),
        ("truth_attitude", np.zeros(4), "quaternion"),
        ("dt", 0.0, "> 0"),
        ("dt", np.nan, "> 0"),
    ]:
        with pytest.raises(ValueError, match=f"^{field}: .*{match}"):
            nav.measure(**{**good, field: value})
    with pytest.raises(ValueError, match="rng"):
        NavigationSolution(NavigationErrorParams(), 42)
    with pytest.raises(ValueError, match="params"):
        NavigationSolution({"position_sigma": 0.1}, np.random.default_rng(0))
