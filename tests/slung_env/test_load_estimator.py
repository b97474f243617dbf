"""The load UKF (Secs. 5.1-5.2): the exact pendulum against a Cartesian simulation, the
paper's eqs. 58-59, the geometry, convergence and Monte Carlo consistency, and the load
position bias that navigation errors cause (the paper's Fig. 13); the wind states: the drag
model, their Monte Carlo consistency, the reset rule, the compiled kernels against the generic
UKF, and the 4-state filter kept bit for bit. (Against the world simulator:
test_wind_estimate.py.)"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.load_estimator import (
    LoadEstimator,
    LoadEstimatorParams,
    angular_offset,
    cholesky_lower,
    predicted_unit_vector,
    propagate_swing,
    swing_direction,
    swing_dynamics,
    swing_jacobian,
    swing_update,
    tangent_basis,
    wind_guard,
)
from slung_env.sensing.navigation import NavigationErrorParams, NavigationSolution
from slung_env.units import FT

# The paper's 4-state filter: the convergence, consistency and bias figures of its tests are
# its own (the wind states' are further down).
PARAMS = LoadEstimatorParams(estimate_wind=False)
WIND = LoadEstimatorParams()  # the default: the 6-state filter with the wind
L, G = PARAMS.length, PARAMS.gravity
E_Z = np.array([0.0, 0.0, 1.0])
HOOK = np.array([0.0, 0.0, 0.2])  # [m] body, as VehicleParams.hook_offset
CAMERA = np.array([0.3, 0.0, 0.4])  # [m] body, as VehicleParams.camera_offset
DT = 0.01  # [s] flight-control period
FRAME_STEPS = 13  # a camera frame every 0.13 s (the paper's 0.133 s processing time)


def _hook_acceleration(t: float) -> np.ndarray:
    return np.array([1.5 * np.sin(0.7 * t), 1.0 * np.cos(1.3 * t + 0.5), 0.8 * np.sin(0.9 * t)])


def _cartesian(t, y, acceleration):
    """Point mass on a rigid rod of length L from a pivot accelerating with a(t):
    rho'' = g e_z - a + lambda rho, lambda from d^2/dt^2 |rho|^2 = 0."""
    rho, v = y[:3], y[3:]
    f = G * E_Z - acceleration(t)
    lam = -(v @ v + rho @ f) / L**2
    return np.concatenate((v, f + lam * rho))


def _angles_from_cartesian(rho: np.ndarray) -> np.ndarray:
    th = np.arctan2(rho[0], rho[2])
    ph = np.arcsin(rho[1] / np.linalg.norm(rho, axis=0))
    return np.stack((th, ph))


def _solve_angles(x0, acceleration, model, t_eval):
    sol = solve_ivp(
        lambda t, x: swing_dynamics(x, acceleration(t), L, G, model),
        (0.0, t_eval[-1]),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=t_eval,
    )
    return sol.y


def test_exact_equations_match_a_cartesian_pendulum_with_an_accelerating_pivot():
    """30 deg / -20 deg with rates, the hook accelerating in all three axes: the exact
    angle equations and the constrained Cartesian simulation agree over 20 s."""
    x0 = np.array([np.radians(30.0), np.radians(-20.0), 0.2, -0.15])
    t = np.linspace(0.0, 20.0, 401)
    rho0 = L * swing_direction(x0[:2])
    v0 = L * swing_jacobian(x0[:2]) @ x0[2:]
    cart = solve_ivp(
        _cartesian,
        (0.0, 20.0),
        np.concatenate((rho0, v0)),
        args=(_hook_acceleration,),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=t,
    )
    assert np.max(np.abs(np.linalg.norm(cart.y[:3], axis=0) - L)) < 1e-8  # the rod holds
    reference = _angles_from_cartesian(cart.y[:3])
    exact = _solve_angles(x0, _hook_acceleration, "exact", t)
    # docs/sensing.md: 7e-12 rad; measured 7.13e-12. What is left is the two DOP853
    # integrations' own global error at rtol = atol = 1e-12 over 20 s, not a model error; it
    # moves with their step sequences (scipy version, libm round-off), so the figure is
    # asserted to +-50 %.
    error = np.max(np.abs(exact[:2] - reference))
    assert error == pytest.approx(7e-12, rel=0.5), error
    paper = _solve_angles(x0, _hook_acceleration, "paper", t)
    assert np.max(np.abs(paper[:2] - reference)) > 0.1  # eqs. 58-59 are far off here


def test_paper_equations_agree_for_small_angles_only():
    t = np.linspace(0.0, 20.0, 401)
    # 1 deg, gentle forcing: the forms differ by second-order terms only
    small = np.array([np.radians(1.0), np.radians(-0.5), 0.0, 0.0])
    gentle = lambda s: 0.02 * _hook_acceleration(s)  # noqa: E731
    exact = _solve_angles(small, gentle, "exact", t)
    paper = _solve_angles(small, gentle, "paper", t)
    amplitude = np.max(np.abs(exact[:2]))
    assert np.max(np.abs(exact[:2] - paper[:2])) < 2e-3 * amplitude
    # 30 deg with velocity, no forcing: cos(phi) and the velocity products matter
    large = np.array([np.radians(30.0), 0.0, 0.0, 0.3])
    still = lambda s: np.zeros(3)  # noqa: E731
    exact = _solve_angles(large, still, "exact", t)
    paper = _solve_angles(large, still, "paper", t)
    assert np.max(np.abs(exact[:2] - paper[:2])) > 0.05


def test_rk4_step_at_the_control_period_matches_the_ode_solution():
    x0 = np.array([np.radians(25.0), np.radians(10.0), -0.1, 0.2])
    a = np.array([0.8, -0.5, 0.3])  # held, as in predict
    x = x0.copy()
    for _ in range(2000):
        x = propagate_swing(x, a, DT, L, G)
    reference = _solve_angles(x0, lambda s: a, "exact", np.array([20.0]))[:, -1]
    np.testing.assert_allclose(x, reference, rtol=0, atol=1e-8)
    batch = propagate_swing(np.stack((x0, -x0)), a, DT, L, G, substeps=3)
    np.testing.assert_allclose(batch[0], propagate_swing(x0, a, DT, L, G), atol=1e-10)


def test_velocity_jacobian_is_the_papers_matrix_and_the_derivative_of_n():
    rng = np.random.default_rng(0)
    for _ in range(10):
        th, ph = rng.uniform(-1.0, 1.0, 2)
        paper = np.array(
            [
                [np.cos(th) * np.cos(ph), -np.sin(th) * np.sin(ph)],
                [0.0, np.cos(ph)],
                [-np.sin(th) * np.cos(ph), -np.cos(th) * np.sin(ph)],
            ]
        )
        J = swing_jacobian([th, ph])
        np.testing.assert_allclose(J, paper, atol=1e-15)
        h = 1e-6
        numeric = np.stack(
            [
                (swing_direction([th + h, ph]) - swing_direction([th - h, ph])) / (2 * h),
                (swing_direction([th, ph + h]) - swing_direction([th, ph - h])) / (2 * h),
            ],
            axis=1,
        )
        np.testing.assert_allclose(J, numeric, atol=1e-9)


def test_measurement_model_is_eq60_geometry():
    """The predicted unit vector equals (lid - camera) in NED rotated into the body."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = Rotation.random(random_state=rng).as_quat(scalar_first=True)
        C = quaternion_to_matrix(q)
        x = np.concatenate((rng.uniform(-0.5, 0.5, 2), np.zeros(2)))
        cg = rng.standard_normal(3)
        lid = cg + C @ HOOK + L * swing_direction(x[:2])
        d = C.T @ (lid - (cg + C @ CAMERA))
        v = predicted_unit_vector(x[None], C, HOOK, CAMERA, L)[0]
        np.testing.assert_allclose(v, d / np.linalg.norm(d), atol=1e-14)


def _exp_map(u: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The unit vector at angular offset delta (2,) [rad] from u along tangent_basis(u)."""
    angle = float(np.linalg.norm(delta))
    if angle == 0.0:
        return u.copy()
    return np.cos(angle) * u + np.sin(angle) * (delta @ tangent_basis(u)) / angle


def test_angular_offset_inverts_the_exponential_map():
    rng = np.random.default_rng(2)
    for scale in (1e-14, 1e-3, 0.5):
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        basis = tangent_basis(u)
        np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-15)
        np.testing.assert_allclose(basis @ u, 0.0, atol=1e-15)
        deltas = scale * rng.standard_normal((5, 2))
        v = np.array([_exp_map(u, d) for d in deltas])
        np.testing.assert_allclose(angular_offset(v, u, basis), deltas, rtol=1e-9, atol=1e-15)
    down = np.array([0.0, 0.0, 1.0])  # downward camera: e1, e2 are body x, y
    np.testing.assert_allclose(tangent_basis(down), [[1, 0, 0], [0, 1, 0]], atol=1e-15)


# -- the filter on simulated truth --------------------------------------------------------


def _attitude(t: float, phase: np.ndarray) -> np.ndarray:
    rotvec = [0.05 * np.sin(0.4 * t + phase[0]), 0.05 * np.sin(0.35 * t + phase[1]), 0.3]
    return Rotation.from_rotvec(rotvec).as_quat(scalar_first=True)


def _run(seed: int, duration: float, x_true0=None, filter_params=PARAMS):
    """Truth from the exact model with the process noise Q and camera noise R of PARAMS,
    error-free navigation; the filter runs with `filter_params` (PARAMS: its own Q and R).
    Returns (times, errors (K, 4), covariances (K, 4, 4), nis (K,)) at the K camera updates."""
    rng = np.random.default_rng(seed)
    est = LoadEstimator(filter_params)
    P0 = PARAMS.initial_covariance
    x = rng.multivariate_normal(np.zeros(4), P0) if x_true0 is None else np.array(x_true0)
    chol_q = np.linalg.cholesky(PARAMS.process_covariance(DT))
    phase = rng.uniform(0.0, 2.0 * np.pi, 3)
    sigma = PARAMS.measurement_sigma
    times, errors, covariances, nis = [], [], [], []
    for k in range(round(duration / DT)):
        a = 0.5 * _hook_acceleration(k * DT + phase[2])
        x = propagate_swing(x, a, DT, L, G) + chol_q @ rng.standard_normal(4)
        est.predict(a, DT)
        if (k + 1) % FRAME_STEPS:
            continue
        q = _attitude((k + 1) * DT, phase)
        u = predicted_unit_vector(x[None], quaternion_to_matrix(q), HOOK, CAMERA, L)[0]
        assert est.update(_exp_map(u, sigma * rng.standard_normal(2)), q, HOOK, CAMERA)
        times.append((k + 1) * DT)
        errors.append(x - est.state)
        covariances.append(est.covariance)
        nis.append(est.nis)
    return np.array(times), np.array(errors), np.array(covariances), np.array(nis)


# Converged: angle error |e[:2]| < 0.2 deg and rate error |e[2:]| < 1.5 deg/s (the bounds the
# settled filter keeps, checked below; its angle sigma settles at 0.066 deg), from then on.
CONVERGED_ANGLE, CONVERGED_RATE = np.radians(0.2), np.radians(1.5)  # [rad], [rad/s]
FRAME = FRAME_STEPS * DT  # [s] the time between updates


def _convergence_time(t: np.ndarray, e: np.ndarray, rates: bool = True) -> float:
    """The first update time from which on the error stays converged (angles and, with
    `rates`, the rates)."""
    above = np.linalg.norm(e[:, :2], axis=1) >= CONVERGED_ANGLE
    if rates:
        above |= np.linalg.norm(e[:, 2:], axis=1) >= CONVERGED_RATE
    (index,) = np.nonzero(above)
    assert index.size == 0 or index[-1] + 1 < t.size, "never converged"
    return float(t[0] if index.size == 0 else t[index[-1] + 1])


def test_converges_from_a_20_degree_initial_error():
    x_true0 = [np.radians(20.0) / np.sqrt(2), -np.radians(20.0) / np.sqrt(2), 0.0, 0.0]
    t, e, P, _ = _run(5, 6.0, x_true0)
    assert np.degrees(np.linalg.norm(x_true0[:2])) == pytest.approx(20.0)
    # docs/sensing.md: "converges from a 20 deg error in about 0.5 s". Measured: 0.39 s (the third
    # update), the angles alone 0.26 s (the second). A convergence time is a whole number
    # of frames (an update every 0.13 s), so it is asserted to the frame (+-half a frame);
    # over noise seeds 0-9 it is 3 frames, 4 for one seed (the noise of the updates).
    assert _convergence_time(t, e) == pytest.approx(3 * FRAME, abs=FRAME / 2)
    assert _convergence_time(t, e, rates=False) == pytest.approx(2 * FRAME, abs=FRAME / 2)
    runs = [_run(seed, 3.0, x_true0)[:2] for seed in range(10)]
    frames = np.round([_convergence_time(*run) / FRAME for run in runs])
    assert sorted(frames) == [3] * 9 + [4], frames
    assert {round(_convergence_time(*run, rates=False) / FRAME) for run in runs} == {2}
    late = t >= 3.0
    assert np.degrees(np.max(np.abs(e[late, :2]))) < 0.2  # from 20 deg to < 0.2 deg
    assert np.degrees(np.max(np.abs(e[late, 2:]))) < 1.5  # [deg/s]
    sigmas = np.sqrt(np.diagonal(P[late], axis1=1, axis2=2))
    assert np.all(np.abs(e[late]) < 4.0 * sigmas)


RUNS, MC_DURATION, WINDOW = 50, 20.0, 1.0  # Monte Carlo runs, their length, check window [s]


def _monte_carlo(filter_params=PARAMS):
    """RUNS runs x 20 s, initial states drawn from P0 (20 deg on the angles): the update
    times (K,), NEES (RUNS, K) and NIS (RUNS, K)."""
    nees, nis = [], []
    for seed in range(RUNS):
        t, e, P, nis_run = _run(100 + seed, MC_DURATION, filter_params=filter_params)
        nees.append(np.einsum("ki,kij,kj->k", e, np.linalg.inv(P), e))
        nis.append(nis_run)
    return t, np.array(nees), np.array(nis)


def _inconsistent_windows(t, nees, nis, alpha=0.05, dof=4):
    """The checks that fail, as (statistic, window start [s] or None for the whole run,
    mean, low, high): in every 1 s window, the run-averaged NEES (`dof`) and NIS (2 dof)
    inside their two-sided chi-square bounds, and the NIS over the whole run.

    NEES: the errors are correlated in time, so a window's mean is held to the bounds of a
    single time's, chi2(4 runs) / runs (conservative: averaging correlated values only
    narrows the spread). NIS: a consistent filter's innovations are white, so the sum over
    a window's K updates and the runs is chi2(2 runs K), and likewise over the whole run.
    Bonferroni: each of the 2 W + 1 checks at alpha / (2 W + 1), so a consistent filter
    fails any with probability <= alpha."""
    runs = nees.shape[0]
    window = np.floor(t / WINDOW + 1e-9).astype(int)
    starts = np.unique(window)
    a = alpha / (2 * starts.size + 1)
    everywhere = np.ones(t.size, bool)
    checks = [("NIS", None, nis, 2, everywhere, True)]  # (name, start, values, dof, mask, pooled)
    for w in starts:
        k = window == w
        checks += [("NEES", w * WINDOW, nees, dof, k, False), ("NIS", w * WINDOW, nis, 2, k, True)]
    out = []
    for name, start, values, dof, k, pooled in checks:
        samples = runs * int(k.sum()) if pooled else runs  # the chi2 terms in the mean
        lo, hi = chi2.ppf([a / 2, 1 - a / 2], dof * samples) / samples
        mean = float(values[:, k].mean())
        if not lo < mean < hi:
            out.append((name, start, mean, lo, hi))
    return out


def test_nees_and_nis_are_consistent_over_monte_carlo_runs():
    """docs/sensing.md: NEES and NIS over 50 Monte Carlo runs inside their 95 % chi-square bounds,
    checked in every 1 s window (20 windows x 2 statistics, and the NIS of the whole run;
    Bonferroni). Measured: NEES 3.7-4.5 per window (bounds 2.83-5.42), 5.18 in the first
    (the 20 deg transient); NIS 1.83-2.17 (bounds ~1.69-2.34 for 8 updates), 2.32 in the
    first; the whole run's NIS 2.025 (bounds 1.93-2.07)."""
    t, nees, nis = _monte_carlo()
    assert t.size == 153 and np.floor(t[-1] / WINDOW) == 19
    assert _inconsistent_windows(t, nees, nis) == []


@pytest.mark.slow
@pytest.mark.parametrize(
    "wrong",
    [
        {"pixel_error": np.sqrt(0.8), "detector_jitter": np.sqrt(0.8)},  # R 20 % low
        {"pixel_error": np.sqrt(1.2), "detector_jitter": np.sqrt(1.2)},  # R 20 % high
        {"swing_acceleration_psd": 0.8e-4},  # Q 20 % low
    ],
    ids=["R-20%", "R+20%", "Q-20%"],
)
def test_the_consistency_check_fails_a_filter_with_R_or_Q_20_percent_off(wrong):
    """The check above can fail: the truth keeps PARAMS' noise, the filter assumes R or Q
    20 % off (in variance). R 20 % low or high: the NIS leaves its bounds in 14 and 5 of the
    windows. Q 20 % low: the whole run's NIS, 2.13. (Q 20 % high is not caught: the NIS of
    the whole run is 1.944 against a bound of 1.93, the NEES 7 % low in every window, inside
    the +-30 % that 50 runs resolve.)"""
    params = LoadEstimatorParams(estimate_wind=False, **wrong)
    r_ratio = params.measurement_sigma**2 / PARAMS.measurement_sigma**2
    q_ratio = params.swing_acceleration_psd / PARAMS.swing_acceleration_psd
    assert sorted([r_ratio, q_ratio, 1.0]) in (  # exactly one of R, Q 20 % off
        pytest.approx([0.8, 1.0, 1.0]),
        pytest.approx([1.0, 1.0, 1.2]),
    )
    assert _inconsistent_windows(*_monte_carlo(params)) != []


# -- navigation errors: the bias of the paper's Fig. 13 -------------------------------------


def _hover_with_navigation(nav_params, seed: int, duration: float, noise: bool = True):
    """A hovering vehicle (level within 1 deg, heading 0.5 rad) with the load hanging still;
    the filter is driven by the navigation solution, the camera sees the true geometry.
    Returns the time means over t >= 10 s of: the lid estimate's error relative to the hook
    (3,), L eps x n (3,) with eps the navigation tilt error, the total lid-position error (3,)
    and the navigation position error (3,)."""
    rng = np.random.default_rng(seed)
    nav = NavigationSolution(nav_params, np.random.default_rng(seed + 1))
    est = LoadEstimator(PARAMS)
    q = Rotation.from_rotvec([0.02, -0.01, 0.5]).as_quat(scalar_first=True)
    C = quaternion_to_matrix(q)
    position = np.array([0.0, 0.0, -30.0])
    n_true = swing_direction(np.zeros(2))  # hanging straight down
    lid = position + C @ HOOK + L * n_true
    u = predicted_unit_vector(np.zeros((1, 4)), C, HOOK, CAMERA, L)[0]
    sigma = PARAMS.measurement_sigma if noise else 0.0
    rows = []
    for k in range(round(duration / DT)):
        solution = nav.measure(position, np.zeros(3), np.zeros(3), q, DT)
        est.predict(solution.acceleration, DT)
        if (k + 1) % FRAME_STEPS == 0:
            est.update(_exp_map(u, sigma * rng.standard_normal(2)), solution.attitude, HOOK, CAMERA)
        if k * DT >= 10.0:
            relative = L * (swing_direction(est.swing_angles) - n_true)
            predicted = L * np.cross(nav.errors.attitude, n_true)
            total = est.load_position(solution.position, solution.attitude, HOOK) - lid
            rows.append(np.concatenate((relative, predicted, total, nav.errors.position)))
    return np.split(np.mean(rows, axis=0), 4)


def test_navigation_tilt_error_biases_the_load_position_by_L_eps():
    """Fig. 13's bias: a tilt error eps of the navigation attitude moves the lid estimate by
    L eps x n = L (eps_y, -eps_x, 0) for a hanging load (both the measurement's body -> NED
    rotation and the INS gravity compensation are tilted by eps). With the default 0.3 deg
    tilt sigma that is L sigma = 7.3 cm = 0.24 ft per horizontal axis (1 sigma); the seeds
    here give 1-13 cm. Position and velocity errors, bias and noise are on (the defaults)."""
    assert L * NavigationErrorParams().tilt_sigma == pytest.approx(0.0734, abs=5e-4)
    sizes = []
    for seed in (0, 1, 2):
        relative, predicted, total, nav_position = _hover_with_navigation(
            NavigationErrorParams(), seed, 40.0
        )
        # size and sign: within 10 % + 5 mm of L eps x n on each horizontal axis
        np.testing.assert_allclose(relative[:2], predicted[:2], rtol=0.1, atol=5e-3)
        assert abs(relative[2]) < 2e-3  # a tilt moves the lid sideways, not down
        # the total lid error adds the navigation position error (and a mm from C^ r_ha)
        np.testing.assert_allclose(total, relative + nav_position, atol=3e-3)
        sizes.append(np.max(np.abs(relative[:2])))
    assert 0.01 < max(sizes) < 0.25  # cm-sized to 0.8 ft: the Fig. 13 order


def test_accelerometer_bias_alone_leaves_a_millimetre_offset_against_the_bias():
    """A constant acceleration error b conflicts with the camera; the lid estimate keeps
    on average -0.0385 s^2 x b (1/37 of the L b / g the pendulum alone would settle to;
    -0.023 s^2 right after a frame, -0.056 s^2 just before the next): 0.77 mm against a
    2 mg bias, opposite to it. Noise-free camera, level hover."""
    b = np.array([0.02, -0.05, 0.0])  # [m/s^2] NED
    est = LoadEstimator(PARAMS)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    u = predicted_unit_vector(np.zeros((1, 4)), np.eye(3), HOOK, CAMERA, L)[0]
    offsets = []
    for k in range(round(40.0 / DT)):
        est.predict(b, DT)
        if (k + 1) % FRAME_STEPS == 0:
            est.update(u, q, HOOK, CAMERA)
        if k * DT >= 20.0:
            offsets.append(L * swing_direction(est.swing_angles)[:2])
    offset = np.mean(offsets, axis=0)
    np.testing.assert_allclose(offset, -0.0385 * b[:2], rtol=0.05)
    assert np.all(np.abs(offset) < 0.05 * L * np.abs(b[:2]) / G)
    # through the navigation model (bias in the body frame, level, no other errors)
    only_bias = NavigationErrorParams(
        position_sigma=0.0,
        velocity_sigma=0.0,
        tilt_sigma=0.0,
        heading_sigma=0.0,
        acceleration_noise_density=0.0,
    )
    relative, _, _, _ = _hover_with_navigation(only_bias, 3, 30.0, noise=False)
    assert np.max(np.abs(relative)) < 5e-3


# -- API and input checks -------------------------------------------------------------------


@pytest.mark.parametrize("params", [PARAMS, WIND], ids=["4 states", "6 states"])
def test_update_without_detection_does_nothing(params):
    est = LoadEstimator(params)
    est.predict(np.zeros(3), DT)
    x, P = est.state, est.covariance
    assert est.update(None, [1.0, 0, 0, 0], HOOK, CAMERA) is False
    np.testing.assert_array_equal(est.state, x)
    np.testing.assert_array_equal(est.covariance, P)
    assert np.isnan(est.nis) and est.updates == 0


def test_defaults_and_outputs():
    p = LoadEstimatorParams()
    assert p.length == pytest.approx(46.0 * FT)
    assert p.measurement_sigma == pytest.approx(np.radians(57.5) / 1360 * np.sqrt(2.0))
    np.testing.assert_allclose(np.sqrt(np.diag(p.initial_covariance))[:2], np.radians(20.0))
    np.testing.assert_allclose(np.sqrt(np.diag(p.initial_covariance))[4:], 2.0)  # [m/s]
    assert p.estimate_wind and p.state_size == 6 and PARAMS.state_size == 4
    # the drag of sim.lumped_drag over the load plus half the line: 0.0587 / 3.985 [1/m]
    assert p.drag == pytest.approx(0.0587, abs=5e-5)
    assert p.load_mass + 0.5 * p.line_mass == pytest.approx(3.985, abs=1e-3)
    assert p.drag_per_mass == pytest.approx(p.drag / (p.load_mass + 0.5 * p.line_mass))
    Q = p.process_covariance(DT)
    np.testing.assert_allclose(Q[2, 2], 1e-4 * DT)
    np.testing.assert_allclose(Q[0, 2], 1e-4 * DT**2 / 2)
    np.testing.assert_array_equal(Q[:4, :4], PARAMS.process_covariance(DT))
    x0 = np.array([0.1, -0.2, 0.05, 0.03, 4.0, -1.0])
    est = LoadEstimator(p, x0=x0)
    np.testing.assert_array_equal(est.swing_angles, x0[:2])
    np.testing.assert_array_equal(est.swing_rates, x0[2:4])
    np.testing.assert_array_equal(est.wind, x0[4:])
    assert est.covariance.shape == (6, 6) and est.wind_covariance.shape == (2, 2)
    four = LoadEstimator(PARAMS, x0=x0[:4])
    assert four.covariance.shape == (4, 4)
    np.testing.assert_array_equal(four.wind, np.zeros(2))
    np.testing.assert_array_equal(four.wind_covariance, np.zeros((2, 2)))
    # load position and velocity (Sec. 5.1) against a finite difference of the geometry
    w = np.array([0.1, -0.2, 0.3])  # [rad/s] body rates
    q0 = Rotation.from_rotvec([0.1, 0.0, 0.4])
    v_h = np.array([1.0, 2.0, -0.5])

    def position(t):
        est.reset(x0=x0 + t * np.concatenate((x0[2:4], np.zeros(4))))
        q = (q0 * Rotation.from_rotvec(w * t)).as_quat(scalar_first=True)
        return est.load_position(v_h * t, q, HOOK)

    h = 1e-6
    numeric = (position(h) - position(-h)) / (2 * h)
    est.reset(x0=x0)
    velocity = est.load_velocity(v_h, q0.as_quat(scalar_first=True), HOOK, w)
    np.testing.assert_allclose(velocity, numeric, atol=1e-7)


@pytest.mark.parametrize("params", [PARAMS, WIND], ids=["4 states", "6 states"])
def test_process_noise_follows_the_predict_period(params):
    est = LoadEstimator(params)
    n = params.state_size
    for dt in (0.01, 0.1, 0.02, 0.01):
        est.reset(P0=1e-12 * np.eye(n))  # so that the predicted P is Q(dt) within 1e-11
        est.predict(np.zeros(3), dt)
        np.testing.assert_array_equal(est.filter.Q, params.process_covariance(dt))
        np.testing.assert_allclose(est.covariance, params.process_covariance(dt), atol=1e-11)


def test_the_wind_is_an_exact_gauss_markov_process_and_stays_bounded_unobserved():
    """Q_w = sigma_w^2 (1 - Phi^2), Phi = exp(-dt / tau) for any dt; the mean decays by Phi
    per step; without information (no frames) P_ww goes from the initial 4 to the stationary
    25 (m/s)^2 and no further, whatever the step."""
    p = WIND
    for dt in (0.01, 0.1, 7.0):
        phi = np.exp(-dt / p.wind_time_constant)
        assert p.wind_decay(dt) == pytest.approx(phi, rel=1e-15)
        Q = p.process_covariance(dt)
        np.testing.assert_allclose(
            Q[4:, 4:], p.wind_sigma**2 * (1 - phi**2) * np.eye(2), rtol=1e-12
        )
        np.testing.assert_array_equal(Q[:4, 4:], 0.0)
    est = LoadEstimator(p, x0=[0, 0, 0, 0, 3.0, -2.0])
    est.predict(np.zeros(3), 10.0)
    np.testing.assert_allclose(est.wind, np.exp(-10.0 / 500.0) * np.array([3.0, -2.0]), rtol=1e-9)
    est = LoadEstimator(p)
    variances = []
    for _ in range(60):
        est.predict_ticks(np.zeros((100, 3)), 0.1)  # 10 s each, calm and still: no force
        variances.append(np.diag(est.wind_covariance))
    variances = np.array(variances)
    assert np.all(np.diff(variances, axis=0) > -1e-9)  # growing from 4 ...
    assert np.all(variances < p.wind_sigma**2 + 1e-6)  # ... towards 25, never beyond
    assert variances[-1] == pytest.approx(25.0 - 21.0 * np.exp(-2 * 600.0 / 500.0), rel=1e-9)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("length", 0.0, "length: must be a finite number > 0"),
        ("gravity", np.nan, "gravity: must be a finite number > 0"),
        ("model", "linear", r"model: must be one of \('exact', 'paper'\)"),
        ("substeps", 0, "substeps: must be an integer >= 1"),
        ("swing_acceleration_psd", -1.0, "swing_acceleration_psd: must be"),
        ("detector_jitter", -1.0, "detector_jitter: must be a finite number >= 0"),
        ("initial_angle_sigma", 0.0, "initial_angle_sigma: must be"),
        ("sigma_alpha", 0.0, "sigma_alpha: must be a finite number > 0"),
        ("estimate_wind", "yes", "estimate_wind: must be a bool"),
        ("drag", -0.1, r"drag: must be a finite number >= 0 \[kg/m\]"),
        ("load_mass", 0.0, r"load_mass: must be a finite number > 0 \[kg\]"),
        ("line_mass", np.inf, r"line_mass: must be a finite number >= 0 \[kg\]"),
        ("wind_time_constant", 0.0, r"wind_time_constant: must be a finite number > 0 \[s\]"),
        ("wind_sigma", -1.0, r"wind_sigma: must be a finite number > 0 \[m/s\]"),
        ("initial_wind_sigma", np.nan, r"initial_wind_sigma: must be a finite number > 0"),
        ("wind_bound", 0.0, r"wind_bound: must be a finite number > 0 \[m/s\]"),
        ("wind_gate", 0.0, r"wind_gate: must be a number > 0 \(inf: no gate\)"),
        ("wind_gate", np.nan, "wind_gate: must be a number > 0"),
    ],
)
def test_bad_parameters_raise(field, value, match):
    with pytest.raises(ValueError, match=match):
        LoadEstimatorParams(**{field: value})


def test_bad_inputs_raise():
    est = LoadEstimator()
    q = [1.0, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="acceleration_hook_ned: must be finite"):
        est.predict([np.nan, 0, 0], DT)
    with pytest.raises(ValueError, match="acceleration_hook_ned: expected shape"):
        est.predict([0, 0], DT)
    with pytest.raises(ValueError, match="velocity_hook_ned: must be finite"):
        est.predict(np.zeros(3), DT, [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="dt: must be a finite number > 0"):
        est.predict(np.zeros(3), 0.0)
    with pytest.raises(ValueError, match=r"velocities: expected a finite \(2, 3\) array"):
        est.predict_ticks(np.zeros((2, 3)), DT, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="unit_vector_body: must have norm 1"):
        est.update([0.0, 0.0, 2.0], q, HOOK, CAMERA)
    with pytest.raises(ValueError, match="unit_vector_body: must be finite"):
        est.update([np.nan, 0.0, 1.0], q, HOOK, CAMERA)
    with pytest.raises(ValueError, match="attitude: must be a finite nonzero"):
        est.update([0.0, 0.0, 1.0], [0.0, 0, 0, 0], HOOK, CAMERA)
    with pytest.raises(ValueError, match="hook_offset: expected shape"):
        est.update([0.0, 0.0, 1.0], q, [0.0, 0.2], CAMERA)
    with pytest.raises(ValueError, match="camera_offset: must be finite"):
        est.update([0.0, 0.0, 1.0], q, HOOK, [np.inf, 0, 0])
    with pytest.raises(ValueError, match="P0: must be symmetric positive definite"):
        LoadEstimator(P0=np.zeros((6, 6)))
    with pytest.raises(ValueError, match=r"P0: expected shape \(4, 4\)"):
        LoadEstimator(PARAMS, P0=np.eye(6))
    with pytest.raises(ValueError, match="x0: expected shape"):
        LoadEstimator(x0=np.zeros(4))
    with pytest.raises(ValueError, match="model: must be one of"):
        swing_dynamics(np.zeros(4), np.zeros(3), L, G, model="small-angle")
    with pytest.raises(ValueError, match=r"x: expected shape \(4,\) or \(6,\)"):
        swing_dynamics(np.zeros(5), np.zeros(3), L, G)
    with pytest.raises(ValueError, match=r"x: expected shape \(\.\.\., 4\) or \(\.\.\., 6\)"):
        propagate_swing(np.zeros((2, 5)), np.zeros(3), DT, L, G)


# -- the 4-state filter, bit for bit ------------------------------------------------------------

GOLDEN = Path(__file__).parent / "data" / "four_state_filter.json"


def _golden_inputs(seed: int = 20):
    """30 frames of (hook accelerations (10, 3), attitude, unit vector) from a wandering
    swing state (the inputs the golden outputs were recorded with)."""
    rng = np.random.default_rng(seed)
    blocks = []
    x_true = np.array([0.15, -0.1, 0.05, 0.02])
    for _ in range(30):
        acc = rng.normal(0.0, 0.8, (10, 3))
        q = Rotation.from_rotvec(rng.normal(0, 0.05, 3) + np.array([0.0, 0.0, 0.3])).as_quat(
            scalar_first=True
        )
        x_true = x_true + rng.normal(0, 0.01, 4)
        C = quaternion_to_matrix(q)
        u = predicted_unit_vector(x_true[None], C, HOOK, CAMERA, 14.0208)[0]
        blocks.append((acc, q, u))
    return blocks


def _golden_run(compiled: bool) -> np.ndarray:
    """[state, covariance, nis] (30, 21) after each frame of `_golden_inputs`, 4 states."""
    est = LoadEstimator(PARAMS)
    out = []
    for acc, q, u in _golden_inputs():
        if compiled:
            est.predict_ticks(acc, 0.01)
        else:
            for a in acc:
                est.predict(a, 0.01)
        est.update(u, q, HOOK, CAMERA)
        out.append(np.concatenate([est.state, est.covariance.ravel(), [est.nis]]))
    return np.array(out)


def test_the_four_state_filter_is_the_one_before_the_wind_states_bit_for_bit():
    """`estimate_wind=False` is the 4-state filter of commit faa9693, to the last bit: its
    compiled ticks, its generic predict and update, and its process model, recorded then
    (data/four_state_filter.json; libm's sin and cos are the only platform dependence)."""
    golden = json.loads(GOLDEN.read_text())
    results = {
        "compiled": _golden_run(True),
        "generic": _golden_run(False),
        "propagate": propagate_swing(
            np.array([[0.3, -0.2, 0.1, 0.4], [-0.5, 0.1, -0.3, 0.0]]),
            np.array([0.5, -0.3, 0.2]),
            0.01,
            14.0208,
            9.80665,
        ),
    }
    for key, value in results.items():
        expected = np.array([float.fromhex(v) for v in golden[key]]).reshape(golden["shapes"][key])
        np.testing.assert_array_equal(value, expected, err_msg=key)


# -- the drag model -----------------------------------------------------------------------------


def _hook_velocity(t: float) -> np.ndarray:
    """A hook velocity (3,) [m/s] whose derivative is `_hook_acceleration`, plus a drift."""
    return np.array(
        [
            1.0 - 1.5 / 0.7 * np.cos(0.7 * t),
            -0.5 + 1.0 / 1.3 * np.sin(1.3 * t + 0.5),
            -0.8 / 0.9 * np.cos(0.9 * t),
        ]
    )


def test_drag_model_matches_a_cartesian_pendulum_pushed_by_the_lumped_drag():
    """The wind states' process model: a point mass on a rod from an accelerating, moving
    pivot, pushed by F = c |r| r (horizontal, r = w - v_load) in a 6 m/s wind. The angle
    equations with a -> a - F / m_e (and v_load from the swing rates) and the constrained
    Cartesian simulation agree over 20 s; without the drag they are metres apart."""
    wind = np.array([6.0, -2.0])
    k = WIND.drag_per_mass

    def cartesian(t, y):
        rho, v = y[:3], y[3:]
        r = wind - (_hook_velocity(t)[:2] + v[:2])
        f = G * E_Z - _hook_acceleration(t)
        f[:2] += k * np.linalg.norm(r) * r
        lam = -(v @ v + rho @ f) / L**2
        return np.concatenate((v, f + lam * rho))

    x0 = np.array([np.radians(10.0), np.radians(-5.0), 0.1, -0.05, *wind])
    t = np.linspace(0.0, 20.0, 201)
    rho0 = L * swing_direction(x0[:2])
    v0 = L * swing_jacobian(x0[:2]) @ x0[2:4]
    tol = dict(method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    cart = solve_ivp(cartesian, (0.0, 20.0), np.concatenate((rho0, v0)), **tol)
    reference = _angles_from_cartesian(cart.y[:3])

    def angles(t, x):
        return swing_dynamics(x, _hook_acceleration(t), L, G, "exact", _hook_velocity(t), k)

    exact = solve_ivp(angles, (0.0, 20.0), x0, **tol).y
    assert np.max(np.abs(exact[:2] - reference)) < 1e-9
    np.testing.assert_array_equal(exact[4:], np.repeat(wind[:, None], t.size, axis=1))
    still = solve_ivp(lambda t, x: swing_dynamics(x[:4], _hook_acceleration(t), L, G), (0, 20),
                      x0[:4], **tol).y  # fmt: skip
    assert np.max(np.abs(still[:2] - reference)) > 0.02  # the drag moves the load by > 0.3 m
    # RK4 at the control period, with the hook velocity v + a t inside each step
    x = x0.copy()
    for i in range(2000):
        tk = i * DT
        x = propagate_swing(x, _hook_acceleration(tk + DT / 2), DT, L, G,
                            hook_velocity=_hook_velocity(tk), drag_per_mass=k)  # fmt: skip
    np.testing.assert_allclose(x[:4], exact[:4, -1], atol=2e-5)  # the held acceleration's error


# -- the wind states on simulated truth ---------------------------------------------------------


def _run_wind(seed: int, duration: float, filter_params=WIND, truth_params=WIND):
    """`_run` with the wind states: truth from the 6-state model with `truth_params` (its
    Q, R, P0, drag and Gauss-Markov wind; the hook moving at about 1 m/s), the filter with
    `filter_params`. Returns (times, errors (K, 6), covariances (K, 6, 6), nis (K,))."""
    rng = np.random.default_rng(seed)
    est = LoadEstimator(filter_params)
    x = rng.multivariate_normal(np.zeros(6), truth_params.initial_covariance)
    chol_q = np.linalg.cholesky(truth_params.process_covariance(DT))
    phase = rng.uniform(0.0, 2.0 * np.pi, 3)
    v = rng.normal(0.0, 1.0, 3)  # [m/s] the hook's velocity at the tick's start
    sigma = truth_params.measurement_sigma
    k_drag, decay = truth_params.drag_per_mass, truth_params.wind_decay(DT)
    times, errors, covariances, nis = [], [], [], []
    for k in range(round(duration / DT)):
        a = 0.5 * _hook_acceleration(k * DT + phase[2])
        x = propagate_swing(x, a, DT, L, G, hook_velocity=v, drag_per_mass=k_drag,
                            wind_decay=decay) + chol_q @ rng.standard_normal(6)  # fmt: skip
        est.predict(a, DT, v)
        v = v + a * DT
        if (k + 1) % FRAME_STEPS:
            continue
        q = _attitude((k + 1) * DT, phase)
        u = predicted_unit_vector(x[None], quaternion_to_matrix(q), HOOK, CAMERA, L)[0]
        assert est.update(_exp_map(u, sigma * rng.standard_normal(2)), q, HOOK, CAMERA)
        times.append((k + 1) * DT)
        errors.append(x - est.state)
        covariances.append(est.covariance)
        nis.append(est.nis)
    assert est.wind_resets == 0
    return np.array(times), np.array(errors), np.array(covariances), np.array(nis)


ACQUISITION = 4.0  # [s] about half a swing period (7.5 s): see the consistency test


def _wind_monte_carlo(filter_params=WIND, truth_params=WIND):
    """RUNS runs x 20 s of `_run_wind`: times (K,), NEES (RUNS, K) of the 6 states and of
    the wind's 2, NIS (RUNS, K)."""
    nees, nees_wind, nis = [], [], []
    for seed in range(RUNS):
        t, e, P, nis_run = _run_wind(100 + seed, MC_DURATION, filter_params, truth_params)
        nees.append(np.einsum("ki,kij,kj->k", e, np.linalg.inv(P), e))
        w, Pw = e[:, 4:], P[:, 4:, 4:]
        nees_wind.append(np.einsum("ki,kij,kj->k", w, np.linalg.inv(Pw), w))
        nis.append(nis_run)
    return t, np.array(nees), np.array(nees_wind), np.array(nis)


def _window_means(t, values):
    window = np.floor(t / WINDOW + 1e-9).astype(int)
    return np.array([values[:, window == w].mean() for w in np.unique(window)])


def test_wind_states_nees_and_nis_are_consistent_over_monte_carlo_runs():
    """docs/sensing.md: the 6-state filter on truth from its own model (50 runs x 20 s,
    wind from P0, 2 m/s per axis, and its Gauss-Markov process; the hook moving at ~1 m/s):
    the 6-state NEES and the NIS inside their 95 % chi-square bounds in every 1 s window
    (Bonferroni over the 41 checks, as the 4-state test). Measured: NEES 5.5-7.6 per window
    (bounds 4.54-7.71; 7.62 in the first, the 20 deg transient), NIS 1.73-2.17, the whole
    run's 1.968 (bounds 1.93-2.07).

    The wind's own 2-dof NEES is the weak part: over the acquisition, the first ~4 s (half a
    swing period, before a steady force and the initial swing can be told apart), it is
    2.7-3.1 (the UKF's Gaussian on a quadratic force is overconfident in a few runs: one
    reaches 28); from 4 s on 1.65-2.5, inside its bounds (1.21-3.04)."""
    t, nees, nees_wind, nis = _wind_monte_carlo()
    assert t.size == 153
    assert _inconsistent_windows(t, nees, nis, dof=6) == []
    later = t >= ACQUISITION
    assert _inconsistent_windows(t[later], nees_wind[:, later], nis[:, later], dof=2) == []
    early = _window_means(t, nees_wind)[: round(ACQUISITION / WINDOW)]
    assert np.all((early > 2.0) & (early < 3.5)), early  # the documented acquisition figure


@pytest.mark.slow
@pytest.mark.parametrize(
    "wrong",
    [{"drag": 0.7 * WIND.drag}, {"wind_sigma": 1.0}],
    ids=["drag-30%", "wind Q 25x low"],
)
def test_the_wind_consistency_check_fails_a_wrong_wind_model(wrong):
    """The check above can fail: the truth keeps WIND's model, the filter's drag is 30 % low
    (the wind it infers 20 % high) or its wind process noise 25 times too low."""
    import dataclasses

    t, _, nees_wind, nis = _wind_monte_carlo(dataclasses.replace(WIND, **wrong))
    later = t >= ACQUISITION
    assert _inconsistent_windows(t[later], nees_wind[:, later], nis[:, later], dof=2) != []


def test_accelerometer_bias_reads_as_a_wind_and_leaves_no_lid_offset():
    """With the wind states, the 4-state filter's conflict (above) goes into the wind: the
    bias b is a force m_e b, so the estimate heads along b to where its drag explains it
    (|w| ~ sqrt(|b| / (c / m_e)) = 1.9 m/s for this b; it settles at 1.56 m/s, the mean of a
    posterior 0.8 m/s wide on a quadratic force), and the lid offset drops below 0.1 mm
    (the 4-state filter's: 2 mm). Noise-free camera, level hover."""
    b = np.array([0.02, -0.05, 0.0])  # [m/s^2] NED
    est = LoadEstimator(WIND)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    u = predicted_unit_vector(np.zeros((1, 4)), np.eye(3), HOOK, CAMERA, L)[0]
    for k in range(round(60.0 / DT)):
        est.predict(b, DT)
        if (k + 1) % FRAME_STEPS == 0:
            est.update(u, q, HOOK, CAMERA)
    w = est.wind
    across = w[0] * b[1] - w[1] * b[0]
    assert abs(across) < 0.02 * np.linalg.norm(w) * np.linalg.norm(b)  # along b
    assert w @ b[:2] > 0
    assert np.linalg.norm(w) == pytest.approx(1.56, abs=0.05)
    assert np.linalg.norm(w) < np.sqrt(np.linalg.norm(b) / WIND.drag_per_mass)
    assert np.max(np.abs(L * swing_direction(est.swing_angles)[:2])) < 1e-4
    assert est.wind_resets == 0


# -- the reset rule -------------------------------------------------------------------------------


def test_a_diverged_wind_is_reset_and_counted():
    """A wind beyond wind_bound (30 m/s) or not finite is reset to 0 with its initial
    covariance, its cross-covariances zeroed, the swing states and their covariance kept;
    every reset counts, `reset` zeroes the count."""
    x0 = np.array([0.05, -0.02, 0.01, 0.0, 40.0, 5.0])  # |w| = 40 m/s: diverged
    P0 = 0.5 * WIND.initial_covariance + 0.01
    est = LoadEstimator(WIND, x0=x0, P0=P0)
    assert est.wind_resets == 0
    est.predict(np.zeros(3), DT)  # checked before the step: w was reset, then predicted
    assert est.wind_resets == 1
    x_ref = LoadEstimator(WIND, x0=np.concatenate([x0[:4], [0.0, 0.0]]),
                          P0=_wind_reset(P0)).filter  # fmt: skip
    x_ref.predict(DT, hook_acceleration=np.zeros(3), hook_velocity=np.zeros(3))
    np.testing.assert_array_equal(est.state, x_ref.x)
    np.testing.assert_array_equal(est.covariance, x_ref.P)
    # through a bad measurement: a strongly swing-correlated wind and a frame 0.3 rad off
    P = np.diag([0.1, 0.1, 0.01, 0.01, 400.0, 400.0])
    P[0, 4] = P[4, 0] = 0.99 * np.sqrt(0.1 * 400.0)
    est.reset(x0=[0.0, 0.0, 0.0, 0.0, 25.0, 0.0], P0=P)
    assert est.wind_resets == 0
    u = predicted_unit_vector(np.array([[0.3, 0.0, 0.0, 0.0]]), np.eye(3), HOOK, CAMERA, L)[0]
    assert est.update(u, [1.0, 0, 0, 0], HOOK, CAMERA)
    assert est.wind_resets == 1
    np.testing.assert_array_equal(est.wind, 0.0)
    np.testing.assert_array_equal(est.wind_covariance, 4.0 * np.eye(2))
    np.testing.assert_array_equal(est.covariance[:4, 4:], 0.0)
    assert est.swing_angles[0] > 0.1 and np.isfinite(est.nis)  # the update itself is kept
    # the compiled rule: non-finite w or variances, the bound, and 4 states untouched
    for bad in ([np.nan, 0.0], [30.1, 0.0], [21.3, 21.3]):
        x, P = np.concatenate([[0.1, 0.2, 0.3, 0.4], bad]), P0.copy()
        assert wind_guard(x, P, 30.0, 4.0)
        np.testing.assert_array_equal(x, [0.1, 0.2, 0.3, 0.4, 0.0, 0.0])
        np.testing.assert_array_equal(P, _wind_reset(P0))
    x, P = np.array([0.0, 0.0, 0.0, 0.0, 29.9, 0.0]), P0.copy()
    P_nan = P0.copy()
    P_nan[5, 5] = np.inf
    assert not wind_guard(x, P, 30.0, 4.0) and wind_guard(x.copy(), P_nan, 30.0, 4.0)
    assert not wind_guard(np.full(4, np.nan), np.eye(4), 30.0, 4.0)


def _wind_reset(P):
    """P with the wind block reset as the rule does (initial variance 4, no cross terms)."""
    out = P.copy()
    out[4:, :] = out[:, 4:] = 0.0
    out[4, 4] = out[5, 5] = 4.0
    return out


# -- the compiled kernels against the generic UKF ------------------------------------------------


@pytest.mark.parametrize("params", [PARAMS, WIND], ids=["4 states", "6 states"])
def test_compiled_multi_tick_predict_equals_repeated_predicts(params):
    rng = np.random.default_rng(4)
    accelerations = rng.normal(0.0, 1.5, (25, 3))
    velocities = rng.normal(0.0, 2.0, (25, 3))
    slow, fast = LoadEstimator(params), LoadEstimator(params)
    x0 = np.array([0.2, -0.1, 0.3, 0.05, 4.0, -3.0])[: params.state_size]
    slow.reset(x0)
    fast.reset(x0)
    states = []
    for a, v in zip(accelerations, velocities, strict=True):
        slow.predict(a, 0.01, v)
        states.append(slow.state.copy())
    xs, Ps = fast.predict_ticks(accelerations, 0.01, velocities)
    np.testing.assert_allclose(xs, np.array(states), rtol=0, atol=1e-12)
    np.testing.assert_allclose(Ps[-1], slow.covariance, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.state, slow.state, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="accelerations"):
        fast.predict_ticks(np.zeros((3, 2)), 0.01)


def _random_spd(seed: int, n: int, sigmas: np.ndarray) -> np.ndarray:
    """An SPD (n, n) with standard deviations ~sigmas (n,) and random correlations."""
    a = np.random.default_rng(seed).normal(size=(n, n))
    C = a @ a.T / n + 0.2 * np.eye(n)
    d = 1.0 / np.sqrt(np.diag(C))
    return (C * np.outer(d, d)) * np.outer(sigmas, sigmas)


@settings(max_examples=40, deadline=None)
@given(
    angles=st.tuples(*[st.floats(-0.6, 0.6)] * 2),
    rates=st.tuples(*[st.floats(-1.0, 1.0)] * 2),
    wind=st.tuples(*[st.floats(-12.0, 12.0)] * 2),
    acceleration=st.tuples(*[st.floats(-4.0, 4.0)] * 3),
    velocity=st.tuples(*[st.floats(-6.0, 6.0)] * 3),
    spread=st.floats(0.01, 1.0),
    seed=st.integers(0, 1000),
    ticks=st.integers(1, 15),
)
def test_compiled_predict_equals_the_generic_ukf_predict_at_arbitrary_states(
    angles, rates, wind, acceleration, velocity, spread, seed, ticks
):
    """`_predict_ticks` (the env's and the batch's) against `UnscentedKalmanFilter.predict`
    with the same process model, for 6 states at arbitrary states, covariances, hook motions
    (the hook velocity advancing with its acceleration) and tick counts."""
    x0 = np.array([*angles, *rates, *wind])
    sigmas = spread * np.array([0.3, 0.3, 0.5, 0.5, 3.0, 3.0])
    P0 = _random_spd(seed, 6, sigmas)
    a = np.tile(acceleration, (ticks, 1))
    v = np.array(velocity) + DT * np.arange(ticks)[:, None] * a
    generic, fast = LoadEstimator(WIND, x0, P0), LoadEstimator(WIND, x0, P0)
    for k in range(ticks):
        generic.predict(a[k], DT, v[k])
    xs, Ps = fast.predict_ticks(a, DT, v)
    np.testing.assert_allclose(xs[-1], generic.state, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(Ps[-1], generic.covariance, rtol=1e-9, atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(
    angles=st.tuples(*[st.floats(-0.6, 0.6)] * 2),
    rates=st.tuples(*[st.floats(-1.0, 1.0)] * 2),
    wind=st.tuples(*[st.floats(-12.0, 12.0)] * 2),
    sigma=st.floats(1e-3, 0.4),
    tilt=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    miss=st.tuples(*[st.floats(-0.05, 0.05)] * 2),
    wind_states=st.booleans(),
    seed=st.integers(0, 1000),
    gate=st.sampled_from([np.inf, WIND.wind_gate, 0.5]),
)
def test_compiled_update_equals_the_generic_ukf_update(
    angles, rates, wind, sigma, tilt, miss, wind_states, seed, gate
):
    """`swing_update` (the batched env's) against the generic UKF's update, 4 or 6 states,
    arbitrary priors (the wind's correlated with the swing), with the wind gate open,
    the default's or nearly shut (a NIS above it leaves the wind at its prior). The filter
    alone: no reset rule."""
    params = WIND if wind_states else PARAMS
    n = params.state_size
    x0 = np.array([*angles, *rates, *wind])[:n]
    P0 = _random_spd(seed, n, sigma * np.array([1.0, 1.0, 1.0, 1.0, 20.0, 20.0])[:n])
    attitude = Rotation.from_rotvec(tilt).as_quat(scalar_first=True)
    C = quaternion_to_matrix(attitude)
    truth = np.array([angles[0] + miss[0], angles[1] + miss[1], 0.0, 0.0])
    u = predicted_unit_vector(truth[None], C, HOOK, CAMERA, L)[0]
    generic = LoadEstimator(params, x0=x0, P0=P0)
    generic.filter.update(
        np.zeros(2),
        hold=slice(4, 6) if wind_states else None,
        hold_above=gate,
        body_to_ned=C,
        hook_offset=HOOK,
        camera_offset=CAMERA,
        measured=u,
        basis=tangent_basis(u),
    )
    f = generic.filter
    x_out, P_out = np.empty(n), np.empty((n, n))
    ok, nis = swing_update(
        x0,
        P0,
        u,
        C,
        HOOK,
        CAMERA,
        L,
        f.points.Wm,
        f.points.Wc,
        f.points._scale,
        f.R,
        gate,
        x_out,
        P_out,
    )
    assert ok
    if wind_states and nis > gate:
        np.testing.assert_array_equal(x_out[4:], x0[4:])  # held
    np.testing.assert_allclose(x_out, f.x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(P_out, f.P, rtol=1e-9, atol=1e-14 * max(1.0, np.abs(P0).max()))
    assert nis == pytest.approx(f.nis, rel=1e-9, abs=1e-12)


def test_compiled_update_and_cholesky_refuse_an_indefinite_covariance():
    P = np.diag([1.0, 1.0, -1e-3, 1.0])
    L_out = np.empty((4, 4))
    assert not cholesky_lower(P, L_out)
    assert not cholesky_lower(np.full((4, 4), np.nan), L_out)
    good = np.array([[4.0, 2.0], [2.0, 3.0]])
    L2 = np.empty((2, 2))
    assert cholesky_lower(good, L2)
    np.testing.assert_allclose(L2, np.linalg.cholesky(good), rtol=1e-15)
    f = LoadEstimator(PARAMS).filter
    x_out, P_out = np.zeros(4), np.zeros((4, 4))
    ok, _ = swing_update(
        np.zeros(4),
        P,
        np.array([0.0, 0.0, 1.0]),
        np.eye(3),
        HOOK,
        CAMERA,
        L,
        f.points.Wm,
        f.points.Wc,
        f.points._scale,
        f.R,
        np.inf,
        x_out,
        P_out,
    )
    assert not ok and not np.any(x_out) and not np.any(P_out)
