"""The slung-load guidance model (Sec. 6.1): constraint, conservation laws, period, accuracy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from planners.euler import EulerDiscretization
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.units import FT, LB

SYSTEM = SlungLoadPointMass()
L = SYSTEM.cable_length


def swung_configuration(theta: float, phi: float = 0.0, z_vehicle: float = -50.0) -> np.ndarray:
    """Vehicle at (0, 0, z_vehicle), load swung by theta from the vertical at azimuth phi."""
    xv = np.array([0.0, 0.0, z_vehicle])
    offset = L * np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    return np.concatenate([xv, xv + offset])


def test_paper_defaults():
    assert SYSTEM.vehicle_mass == 64.0
    assert SYSTEM.load_mass == pytest.approx(3.810, abs=5e-4)
    assert SYSTEM.cable_length == pytest.approx(14.021, abs=5e-4)
    assert SYSTEM.load_mass == 8.4 * LB and SYSTEM.cable_length == 46 * FT


def test_constraint_holds_to_round_off_over_1e4_steps_under_random_forces():
    # Measured max |h| / L^2 = 7e-14 with positions reaching 3.6 km.
    rng = np.random.default_rng(0)
    vi = MidpointVI(SYSTEM, 0.1)
    q0, p0 = vi.initial_state(
        swung_configuration(0.3, 1.0), np.array([1, -0.5, 0.2, -1, 2, 0.0]), SYSTEM.trim_force
    )
    weight = (SYSTEM.vehicle_mass + SYSTEM.load_mass) * SYSTEM.gravity
    us = SYSTEM.trim_force + rng.normal(0.0, 0.1 * weight, (10_000, 3))
    xs = vi.rollout(np.concatenate([q0, p0]), us)
    d = xs[:, :3] - xs[:, 3:6]
    assert np.max(np.abs(np.sum(d * d, axis=1) - L**2)) / L**2 < 1e-12


def test_constraint_holds_on_the_newton_path_too():
    rng = np.random.default_rng(1)
    vi = MidpointVI(SYSTEM, 0.1, solver="newton")
    q0, p0 = vi.initial_state(swung_configuration(0.5), np.zeros(6), SYSTEM.trim_force)
    us = SYSTEM.trim_force + rng.normal(0.0, 100.0, (300, 3))
    xs = vi.rollout(np.concatenate([q0, p0]), us)
    d = xs[:, :3] - xs[:, 3:6]
    assert np.max(np.abs(np.sum(d * d, axis=1) - L**2)) < 1e-9


def test_momentum_is_conserved_with_no_input():
    # With u = 0 only gravity (along z) and the internal cable force act: the horizontal
    # momentum and the angular momentum about the vertical are conserved to round-off
    # (measured drifts 3e-13 kg m/s and 1e-10 kg m^2/s while the pair falls 5 km).
    vi = MidpointVI(SYSTEM, 0.1)
    q0, p0 = vi.initial_state(swung_configuration(0.4, 0.7), np.array([1, -2, 0, 3, 1, 0.5]))
    xs = vi.rollout(np.concatenate([q0, p0]), np.zeros((10_000, 3)))
    momentum = xs[:, 6:9] + xs[:, 9:12]
    assert np.max(np.abs(momentum[:, :2] - momentum[0, :2])) < 1e-10
    spin = np.cross(xs[:, 0:3], xs[:, 6:9])[:, 2] + np.cross(xs[:, 3:6], xs[:, 9:12])[:, 2]
    assert np.max(np.abs(spin - spin[0])) < 1e-8 * max(1.0, abs(spin[0]))
    assert abs(spin[0]) > 1.0  # the test is not vacuous


def test_energy_error_is_bounded_with_the_trim_force():
    # The trim force is constant, so E = T + V - u . x_v is a conserved quantity of the
    # continuous system; the VI keeps its error bounded with no drift over 1e4 steps
    # (measured: max error 0.18% of the swing energy, the same 0.161 J in the first and the
    # last tenth of the run).
    vi = MidpointVI(SYSTEM, 0.1)
    u = SYSTEM.trim_force
    q0, p0 = vi.initial_state(swung_configuration(0.6, 0.3), np.array([0, 0, 0, 0, 3, 0.0]), u)
    xs = vi.rollout(np.concatenate([q0, p0]), np.tile(u, (10_000, 1)))
    energy = np.array(
        [SYSTEM.energy(x[:6], vi.velocity(x[:6], x[6:], u)) - u @ x[:3] for x in xs[::5]]
    )
    error = np.abs(energy - energy[0])
    swing_energy = SYSTEM.load_mass * SYSTEM.gravity * L * (1 - np.cos(0.6))
    assert np.max(error) < 0.01 * swing_energy
    tenth = len(error) // 10
    assert np.max(error[-tenth:]) < 2.0 * np.max(error[:tenth]) + 1e-9


@pytest.mark.parametrize(("dt", "tolerance"), [(0.01, 2e-5), (0.1, 1e-3)])
def test_small_swings_have_the_two_body_period(dt, tolerance):
    # Expected 2 pi sqrt(L M / (g (M + m))) = 7.2987 s; measured relative errors 3.2e-6
    # (dt = 0.01) and -3.0e-4 (dt = 0.1) for a 0.01 rad swing over 10 periods.
    vi = MidpointVI(SYSTEM, dt)
    u = SYSTEM.trim_force
    q0, p0 = vi.initial_state(swung_configuration(0.01, z_vehicle=0.0), np.zeros(6), u)
    period = SYSTEM.swing_period
    n = round(10 * period / dt)
    xs = vi.rollout(np.concatenate([q0, p0]), np.tile(u, (n, 1)))
    x = xs[:, 3] - xs[:, 0]
    t = dt * np.arange(n + 1)
    i = np.flatnonzero((x[:-1] > 0) & (x[1:] <= 0))
    crossings = t[i] + dt * x[i] / (x[i] - x[i + 1])
    measured = np.mean(np.diff(crossings))
    assert len(crossings) >= 9
    assert abs(measured - period) / period < tolerance
    assert period == pytest.approx(
        2 * np.pi * np.sqrt(L * 64.0 / (SYSTEM.gravity * (64.0 + SYSTEM.load_mass)))
    )


def test_hanging_load_at_rest_is_a_fixed_point_with_zero_velocity():
    vi = MidpointVI(SYSTEM, 0.1)
    u = SYSTEM.trim_force
    q0, p0 = vi.initial_state(SYSTEM.hanging_configuration([5.0, -3.0, -40.0]), np.zeros(6), u)
    # the discrete momentum carries half a step of gravity (dt g / 2 along the cable) ...
    assert p0[5] / SYSTEM.load_mass == pytest.approx(0.5 * 0.1 * SYSTEM.gravity, rel=1e-12)
    # ... which is not a velocity
    np.testing.assert_allclose(vi.velocity(q0, p0, u), 0.0, atol=1e-14)
    xs = vi.rollout(np.concatenate([q0, p0]), np.tile(u, (100, 1)))
    np.testing.assert_allclose(xs, np.tile(xs[0], (101, 1)), atol=1e-12)


def reference_solution(q, v, u, t_end):
    """The continuous constrained dynamics integrated by DOP853 at rtol 1e-13."""
    qp, vp = SYSTEM.project(q, v)

    def rhs(_, x):
        return np.concatenate([x[6:], SYSTEM.acceleration(x[:6], x[6:], u)])

    sol = solve_ivp(
        rhs, (0, t_end), np.concatenate([qp, vp]), method="DOP853", rtol=1e-13, atol=1e-12
    )
    return sol.y[:, -1]


@pytest.mark.parametrize(("model_type", "order"), [(MidpointVI, 2.0), (EulerDiscretization, 1.0)])
def test_convergence_order_against_the_continuous_solution(model_type, order):
    # Over 6 s of a swinging, accelerating pair. Measured orders, position / velocity:
    # VI 2.000 / 2.001; Euler 1.00 / 1.06. The VI's velocity comes from `velocity(q, p)`.
    q = swung_configuration(0.35, 2.0)
    v = np.array([1, -0.5, 0.2, -1, 2, 0.0])
    u = SYSTEM.trim_force + np.array([40.0, -20.0, 10.0])
    x_ref = reference_solution(q, v, u, 6.0)
    errors_q, errors_v = [], []
    for dt in (0.05, 0.025, 0.0125):
        model = model_type(SYSTEM, dt)
        xs = model.rollout(
            np.concatenate(model.initial_state(q, v, u)), np.tile(u, (round(6 / dt), 1))
        )
        errors_q.append(np.max(np.abs(xs[-1, :6] - x_ref[:6])))
        errors_v.append(np.max(np.abs(model.velocity(xs[-1, :6], xs[-1, 6:], u) - x_ref[6:])))
    for errors in (errors_q, errors_v):
        observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert np.all(np.abs(observed - order) < 0.15), observed


def test_euler_agrees_with_vi_as_dt_shrinks():
    # Positions after 3 s; the gap shrinks like dt (Euler's error dominates). Measured
    # 4.7e-2, 4.6e-3, 4.6e-4 m.
    q = swung_configuration(0.3, 0.5)
    v = np.array([0.5, 0, 0, -1, 1, 0.0])
    u = SYSTEM.trim_force + np.array([10.0, 0.0, -5.0])
    gaps = []
    for dt in (0.01, 0.001, 0.0001):
        n = round(3.0 / dt)
        vi, eu = MidpointVI(SYSTEM, dt), EulerDiscretization(SYSTEM, dt)
        x_vi = vi.rollout(np.concatenate(vi.initial_state(q, v, u)), np.tile(u, (n, 1)))[-1]
        x_eu = eu.rollout(np.concatenate(eu.initial_state(q, v, u)), np.tile(u, (n, 1)))[-1]
        gaps.append(np.max(np.abs(x_vi[:6] - x_eu[:6])))
    assert gaps[2] < 1e-3
    assert 5 < gaps[0] / gaps[1] < 20 and 5 < gaps[1] / gaps[2] < 20


def test_initial_state_and_velocity_are_inverse():
    vi = MidpointVI(SYSTEM, 0.1)
    q = swung_configuration(0.7, -1.0)
    v = np.array([3.0, -1.0, 0.5, -2.0, 4.0, 1.0])
    u = SYSTEM.trim_force + np.array([30.0, 0.0, 0.0])
    q_proj, v_proj = SYSTEM.project(q, v)
    q0, p0 = vi.initial_state(q, v, u)
    np.testing.assert_allclose(q0, q_proj, atol=1e-13)
    np.testing.assert_allclose(vi.velocity(q0, p0, u), v_proj, atol=1e-12)
    # the projected velocity is tangent to the cable and keeps the total momentum
    d, dv = q_proj[:3] - q_proj[3:], v_proj[:3] - v_proj[3:]
    assert abs(d @ dv) < 1e-12
    M = SYSTEM.mass_matrix
    np.testing.assert_allclose((M @ v_proj).reshape(2, 3).sum(0), (M @ v).reshape(2, 3).sum(0))


def test_projection_keeps_the_centre_of_mass():
    q = swung_configuration(0.4)
    q[3:] += np.array([0.3, -0.2, 0.5])  # load estimate off the sphere
    q_proj, _ = SYSTEM.project(q, np.zeros(6))
    M, m = SYSTEM.vehicle_mass, SYSTEM.load_mass
    np.testing.assert_allclose(M * q_proj[:3] + m * q_proj[3:], M * q[:3] + m * q[3:], atol=1e-10)
    assert np.linalg.norm(q_proj[:3] - q_proj[3:]) == pytest.approx(L, abs=1e-12)


def test_compiled_continuous_dynamics_match_the_generic_formula():
    rng = np.random.default_rng(3)
    generic = super(SlungLoadPointMass, SYSTEM).constrained_dynamics
    for _ in range(20):
        q = swung_configuration(rng.uniform(0, 1.2), rng.uniform(0, 6.3))
        v = rng.normal(0, 3, 6)
        u = SYSTEM.trim_force + rng.normal(0, 200, 3)
        a, lam = SYSTEM.constrained_dynamics(q, v, u)
        a_ref, lam_ref = generic(q, v, u)
        np.testing.assert_allclose(a, a_ref, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(lam, lam_ref, rtol=1e-11)
    # hanging at rest under the trim force: tension = load weight, no acceleration
    a, lam = SYSTEM.constrained_dynamics(
        SYSTEM.hanging_configuration([0, 0, 0]), np.zeros(6), SYSTEM.trim_force
    )
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    assert 2 * lam[0] * L == pytest.approx(SYSTEM.load_mass * SYSTEM.gravity, rel=1e-12)
