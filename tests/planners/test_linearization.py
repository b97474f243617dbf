"""Every linearization against central finite differences of its own step (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planners.errors import IntegrationError
from planners.euler import EulerDiscretization
from planners.numdiff import NumDiffDiscretization, central_jacobian
from planners.systems import MassSpring, SlungLoadPointMass
from planners.variational import MidpointVI
from tests.planners.toy_systems import ChargedParticle, Pendulum

SLUNG = SlungLoadPointMass()
FAST = settings(max_examples=150, deadline=None)
SLOW = settings(max_examples=40, deadline=None)


EPS = np.finfo(float).eps


def check_linearization(model, q, s, u, rtol=1e-6, rel_step=None):
    """Compare (A, B) with the central-difference twin, block by block.

    Blocks are [q, s] rows x [q, s, u] columns. Each block must agree to rtol of its own
    size, plus the round-off floor of the differencing, 100 eps max|output| / step.
    rel_step: the twin's relative step (None: its default).
    """
    q, s, u = (np.asarray(a, dtype=float) for a in (q, s, u))
    A, B = model.linearize(q, s, u)
    twin = NumDiffDiscretization(model)
    if rel_step is not None:
        twin.rel_step = rel_step
    A_fd, B_fd = twin.linearize(q, s, u)
    J, J_fd = np.hstack([A, B]), np.hstack([A_fd, B_fd])
    nq = q.size
    outputs = model.step(q, s, u)
    columns = [(slice(0, nq), q), (slice(nq, 2 * nq), s), (slice(2 * nq, J.shape[1]), u)]
    for r, out in zip((slice(0, nq), slice(nq, 2 * nq)), outputs, strict=True):
        for c, x in columns:
            step = twin.rel_step * max(1.0, np.max(np.abs(x)))
            floor = 100 * EPS * max(1.0, np.max(np.abs(out))) / step
            scale = np.max(np.abs(J_fd[r, c]))
            err = np.max(np.abs(J[r, c] - J_fd[r, c]))
            assert err <= rtol * scale + floor, (r, c, err, scale, floor)


@st.composite
def slung_points(draw, max_speed=10.0, off_constraint=0.02):
    """(q, p-or-qdot source velocity, u): vehicle anywhere, load swung up to 70 degrees,
    the cable possibly stretched or shortened by a few percent (the maps are defined there)."""
    xv = np.array(draw(st.lists(st.floats(-100, 100), min_size=3, max_size=3)))
    theta = draw(st.floats(0.0, 1.2))
    phi = draw(st.floats(0.0, 2 * np.pi))
    stretch = draw(st.floats(1 - off_constraint, 1 + off_constraint))
    direction = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    q = np.concatenate([xv, xv + stretch * SLUNG.cable_length * direction])
    v = np.array(draw(st.lists(st.floats(-max_speed, max_speed), min_size=6, max_size=6)))
    u = SLUNG.trim_force + np.array(draw(st.lists(st.floats(-500, 500), min_size=3, max_size=3)))
    return q, v, u


time_steps = st.floats(0.01, 0.3)
alphas = st.floats(0.0, 1.0)


@FAST
@given(point=slung_points(), dt=time_steps, alpha=alphas)
def test_slung_vi_closed_form_linearization(point, dt, alpha):
    q, v, u = point
    vi = MidpointVI(SLUNG, dt, alpha)
    p = SLUNG.mass_matrix @ v
    try:
        vi.step(q, p, u)
    except IntegrationError:
        assume(False)
    check_linearization(vi, q, p, u)


@SLOW
@given(point=slung_points(), dt=time_steps, alpha=alphas)
def test_slung_vi_newton_agrees_with_closed_form(point, dt, alpha):
    q, v, u = point
    p = SLUNG.mass_matrix @ v
    fast = MidpointVI(SLUNG, dt, alpha)
    newton = MidpointVI(SLUNG, dt, alpha, solver="newton", tol=1e-11)
    try:
        q1, p1 = fast.step(q, p, u)
        A, B = fast.linearize(q, p, u)
    except IntegrationError:
        assume(False)
    q1n, p1n = newton.step(q, p, u)
    np.testing.assert_allclose(q1n, q1, rtol=0, atol=1e-10 * (1 + np.max(np.abs(q))))
    np.testing.assert_allclose(p1n, p1, rtol=0, atol=1e-8 * (1 + np.max(np.abs(p))))
    An, Bn = newton.linearize(q, p, u)
    np.testing.assert_allclose(An, A, rtol=0, atol=1e-8 * np.max(np.abs(A)))
    np.testing.assert_allclose(Bn, B, rtol=0, atol=1e-8 * np.max(np.abs(B)))


@SLOW
@given(point=slung_points(), dt=time_steps, alpha=alphas)
def test_slung_vi_newton_linearization(point, dt, alpha):
    # The generic implicit linearization (constrained case, D^2h term) on its own.
    q, v, u = point
    vi = MidpointVI(SLUNG, dt, alpha, solver="newton", tol=1e-12)
    p = SLUNG.mass_matrix @ v
    try:
        vi.step(q, p, u)
    except IntegrationError:
        assume(False)
    # The Newton solve's round-off is amplified by the constrained system's conditioning at
    # small dt, and central differences divide it by the step: at the load hanging at rest,
    # dt = 0.01, alpha = 0, the p-p block differs by 7e-8 / 1e-6 / 6e-6 / 1.7e-5 at relative
    # steps 1e-4 / 1e-5 / 1e-6 / 1e-7, while Newton's linearization equals the closed form's
    # to 1e-16. A step of 1e-5 keeps that noise and the O(step^2) truncation under 1e-5.
    check_linearization(vi, q, p, u, rtol=1e-5, rel_step=1e-5)


@FAST
@given(point=slung_points(max_speed=20.0, off_constraint=0.2), dt=time_steps)
def test_slung_euler_linearization(point, dt):
    q, v, u = point
    check_linearization(EulerDiscretization(SLUNG, dt), q, v, u)


@FAST
@given(point=slung_points(max_speed=20.0, off_constraint=0.2))
def test_slung_acceleration_jacobians(point):
    q, v, u = point
    a_q, a_v, a_u = SLUNG.acceleration_jacobians(q, v, u)
    for J, f, x in (
        (a_q, lambda w: SLUNG.acceleration(w, v, u), q),
        (a_v, lambda w: SLUNG.acceleration(q, w, u), v),
        (a_u, lambda w: SLUNG.acceleration(q, v, w), u),
    ):
        J_fd = central_jacobian(f, x)
        step = 1e-6 * max(1.0, np.max(np.abs(x)))
        floor = 100 * EPS * max(1.0, np.max(np.abs(f(x)))) / step  # the differencing's round-off
        assert np.max(np.abs(J - J_fd)) <= 1e-6 * np.max(np.abs(J_fd)) + floor


def test_compiled_trajectory_linearization_matches_per_knot_calls():
    rng = np.random.default_rng(7)
    for model in (MidpointVI(SLUNG, 0.1), EulerDiscretization(SLUNG, 0.1)):
        q0, s0 = model.initial_state(
            SLUNG.hanging_configuration([0, 0, -30.0]) + 0.0, rng.normal(0, 1, 6), SLUNG.trim_force
        )
        us = SLUNG.trim_force + rng.normal(0, 50, (40, 3))
        xs = model.rollout(np.concatenate([q0, s0]), us)
        As, Bs = model.linearize_trajectory(xs, us)
        for k in (0, 17, 39):
            A, B = model.linearize(xs[k, :6], xs[k, 6:], us[k])
            np.testing.assert_array_equal(As[k], A)
            np.testing.assert_array_equal(Bs[k], B)
            q1, s1 = model.step(xs[k, :6], xs[k, 6:], us[k])
            np.testing.assert_array_equal(np.concatenate([q1, s1]), xs[k + 1])


@pytest.mark.parametrize("alpha", [0.0, 0.3, 0.5, 1.0])
def test_mass_spring_vi_linearization_is_exact(alpha):
    # A linear system: the map is linear, so A, B equal the finite differences to round-off
    # and A maps any state exactly.
    vi = MidpointVI(MassSpring(), 0.05, alpha)
    A, B = vi.linearize([0.2], [0.4], [0.1])
    A_fd, B_fd = NumDiffDiscretization(vi).linearize([0.2], [0.4], [0.1])
    np.testing.assert_allclose(A, A_fd, atol=1e-9)
    np.testing.assert_allclose(B, B_fd, atol=1e-9)
    x1 = np.concatenate(vi.step([0.7], [-0.3], [0.0]))
    np.testing.assert_allclose(A @ np.array([0.7, -0.3]), x1, atol=1e-14)
    assert np.linalg.det(A) == pytest.approx(1.0, abs=1e-12)  # symplectic in 1 DOF


@SLOW
@given(
    theta=st.floats(-2.5, 2.5),
    omega=st.floats(-3, 3),
    torque=st.floats(-5, 5),
    dt=time_steps,
    alpha=alphas,
)
def test_pendulum_vi_linearization(theta, omega, torque, dt, alpha):
    vi = MidpointVI(Pendulum(), dt, alpha, tol=1e-13)
    p = [Pendulum().mass_matrix[0, 0] * omega]
    check_linearization(vi, [theta], p, [torque], rtol=1e-5)


@SLOW
@given(
    state=st.lists(st.floats(-3, 3), min_size=6, max_size=6),
    dt=time_steps,
    alpha=alphas,
)
def test_gyroscopic_and_dissipative_system_vi_linearization(state, dt, alpha):
    # L_qv != 0 (magnetic field), F_q != 0 (external spring), F_v != 0 (drag).
    system = ChargedParticle(spring=0.7, drag=0.4)
    vi = MidpointVI(system, dt, alpha, tol=1e-13)
    q, v, u = np.array(state[:2]), np.array(state[2:4]), np.array(state[4:])
    p = system.lagrangian_derivatives(q, v).L_v
    check_linearization(vi, q, p, u, rtol=1e-5)
