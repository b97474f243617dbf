"""The guidance model with the load's drag in a wind: F = c |r| r, r = w - v_load,xy.

Linearizations against central differences (hypothesis), Newton against the closed form, the
trapezoidal knot forcing's impulse (the drag at both knots, p_{k+1} implicit) and its solver's
status, the steady lean in a wind as a fixed point, the convergence orders (second order at
alpha = 1/2), and the no-drag regression:
with c = 0, or a load at rest in still air, everything is bit-identical to the model without
drag (`data/no_drag_reference.npz`, computed by the code before the drag existed).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from planners.errors import IntegrationError
from planners.euler import EulerDiscretization
from planners.numdiff import central_jacobian
from planners.systems import ConstantMassSystem, ForceDerivatives, SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.sim.lumped_drag import LOAD_DRAG
from tests.planners.test_linearization import EPS, check_linearization, slung_points

CALM = SlungLoadPointMass()
FAST = settings(max_examples=150, deadline=None)
SLOW = settings(max_examples=40, deadline=None)
REFERENCE = Path(__file__).parent / "data" / "no_drag_reference.npz"

drags = st.one_of(st.just(LOAD_DRAG), st.floats(0.0, 2.0))  # [kg/m]; 2 is 34x the project's
winds = st.tuples(st.floats(-15.0, 15.0), st.floats(-15.0, 15.0))  # [m/s]
time_steps = st.floats(0.01, 0.3)
alphas = st.floats(0.0, 1.0)


def windy(drag: float = LOAD_DRAG, wind=(6.0, -3.0)) -> SlungLoadPointMass:
    return SlungLoadPointMass(load_drag=drag, air_velocity=wind)


def off_the_kink(v, wind) -> None:
    """Skip points whose load moves with the air (|r| < 1 mm/s): there c |r| r is C^1 only and
    a central difference errs by c h / m (2.6e-7 at c = 1 kg/m, h = 1e-6 m/s), above the
    random tests' tolerance; `test_linearization_where_the_load_moves_with_the_air` checks
    that case with its own bound."""
    assume(np.hypot(v[3] - wind[0], v[4] - wind[1]) > 1e-3)


def swung(system, theta: float, phi: float, vehicle=(0.0, 0.0, -50.0)) -> np.ndarray:
    xv = np.asarray(vehicle, dtype=float)
    direction = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    return np.concatenate([xv, xv + system.cable_length * direction])


# -- the model's fields and force ----------------------------------------------------------


def test_fields_are_validated_and_stored_as_floats():
    s = SlungLoadPointMass(load_drag=1, air_velocity=np.array([3, -4]))
    assert s.load_drag == 1.0 and isinstance(s.load_drag, float)
    assert s.air_velocity == (3.0, -4.0) and isinstance(s.air_velocity, tuple)
    assert hash(s) == hash(SlungLoadPointMass(load_drag=1.0, air_velocity=(3.0, -4.0)))
    assert CALM.load_drag == 0.0 and CALM.air_velocity == (0.0, 0.0)
    for bad in (-0.1, np.nan, np.inf, "x", None, True):
        with pytest.raises(ValueError, match=r"^load_drag: must be a finite number >= 0 \[kg/m\]"):
            SlungLoadPointMass(load_drag=bad)
    for bad in ((1.0,), (np.nan, 0.0), (0.0, np.inf), (1.0, 2.0, 3.0), "ab", None, 5.0):
        with pytest.raises(ValueError, match=r"^air_velocity: must be 2 finite numbers \[m/s\]"):
            SlungLoadPointMass(air_velocity=bad)
    # the caller's way of setting the current wind
    moved = dataclasses.replace(windy(), air_velocity=(1.0, 2.0))
    assert moved.air_velocity == (1.0, 2.0) and moved.load_drag == LOAD_DRAG


def test_drag_force_and_its_jacobian():
    s = windy(0.5, (6.0, -3.0))
    v = np.array([0.3, 0.1, -0.2, 2.0, 1.0, 0.7])  # only the load's horizontal part counts
    r = np.array([6.0 - 2.0, -3.0 - 1.0])
    F = s.load_drag_force(v[3:])
    np.testing.assert_allclose(F, [*(0.5 * np.linalg.norm(r) * r), 0.0], rtol=1e-15)
    f = s.force_derivatives(np.zeros(6), v, np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(f.F, [1.0, 2.0, 3.0, *F], rtol=1e-15)
    J = central_jacobian(lambda w: s.force_derivatives(np.zeros(6), w, np.zeros(3)).F, v)
    np.testing.assert_allclose(f.F_v, J, rtol=0, atol=1e-8)
    # the knot force is the drag alone; the quadrature point's force the input alone
    k = s.knot_force(np.zeros(6), v)
    np.testing.assert_array_equal(k.F, f.F - [1.0, 2.0, 3.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(k.F_v, f.F_v)
    np.testing.assert_array_equal(s.quadrature_force_derivatives(np.zeros(6), v, [1, 2, 3]).F,
                                  [1.0, 2.0, 3.0, 0.0, 0.0, 0.0])  # fmt: skip
    # at r = 0 the force and its Jacobian vanish (no division by |r|)
    f0 = s.force_derivatives(np.zeros(6), np.array([0, 0, 0, 6.0, -3.0, 5.0]), np.zeros(3))
    assert not np.any(f0.F) and not np.any(f0.F_v)
    assert CALM.knot_force(np.zeros(6), v) is None


# -- linearizations against central differences --------------------------------------------


@FAST
@given(point=slung_points(), dt=time_steps, alpha=alphas, drag=drags, wind=winds)
def test_vi_closed_form_linearization_with_drag(point, dt, alpha, drag, wind):
    # Random states move the load relative to the air (|v| up to 10 m/s, |w| up to 21 m/s).
    # Tolerance: check_linearization's 1e-6 of each block plus the differencing's round-off
    # floor 100 eps max|output| / step. Near r = 0 the drag is C^1 only, and the central
    # difference's truncation there is c |dr/dx|^2 h (h = 1e-6 max|x|): below 1e-7 of it here.
    q, v, u = point
    off_the_kink(v, wind)
    system = windy(drag, wind)
    vi = MidpointVI(system, dt, alpha)
    p = system.mass_matrix @ v
    try:
        vi.step(q, p, u)
    except IntegrationError:
        assume(False)
    check_linearization(vi, q, p, u)


@SLOW
@given(point=slung_points(), dt=time_steps, alpha=alphas, drag=drags, wind=winds)
def test_vi_newton_agrees_with_closed_form_with_drag(point, dt, alpha, drag, wind):
    # The generic path (knot force through `MechanicalSystem.knot_force`, Newton's residual,
    # momentum and implicit linearization) against the compiled closed form: the same map.
    # Newton stops at a residual of 1e-11 N s, so the states agree to ~1e-12 relative.
    q, v, u = point
    system = windy(drag, wind)
    p = system.mass_matrix @ v
    fast = MidpointVI(system, dt, alpha)
    newton = MidpointVI(system, dt, alpha, solver="newton", tol=1e-11)
    try:
        q1, p1 = fast.step(q, p, u)
        A, B = fast.linearize(q, p, u)
    except IntegrationError:
        assume(False)
    q1n, p1n = newton.step(q, p, u)
    np.testing.assert_allclose(q1n, q1, rtol=0, atol=1e-10 * (1 + np.max(np.abs(q))))
    np.testing.assert_allclose(p1n, p1, rtol=0, atol=1e-10 * (1 + np.max(np.abs(p))))
    An, Bn = newton.linearize(q, p, u)
    np.testing.assert_allclose(An, A, rtol=0, atol=1e-10 * np.max(np.abs(A)))
    np.testing.assert_allclose(Bn, B, rtol=0, atol=1e-10 * np.max(np.abs(B)))


@FAST
@given(point=slung_points(max_speed=20.0, off_constraint=0.2), dt=time_steps, drag=drags,
       wind=winds)  # fmt: skip
def test_euler_linearization_with_drag(point, dt, drag, wind):
    q, v, u = point
    check_linearization(EulerDiscretization(windy(drag, wind), dt), q, v, u)


@FAST
@given(point=slung_points(max_speed=20.0, off_constraint=0.2), drag=drags, wind=winds)
def test_acceleration_jacobians_with_drag(point, drag, wind):
    q, v, u = point
    off_the_kink(v, wind)
    system = windy(drag, wind)
    a_q, a_v, a_u = system.acceleration_jacobians(q, v, u)
    for J, f, x in (
        (a_q, lambda w: system.acceleration(w, v, u), q),
        (a_v, lambda w: system.acceleration(q, w, u), v),
        (a_u, lambda w: system.acceleration(q, v, w), u),
    ):
        J_fd = central_jacobian(f, x)
        step = 1e-6 * max(1.0, np.max(np.abs(x)))
        floor = 100 * EPS * max(1.0, np.max(np.abs(f(x)))) / step
        assert np.max(np.abs(J - J_fd)) <= 1e-6 * np.max(np.abs(J_fd)) + floor


@pytest.mark.parametrize("model_type", [MidpointVI, EulerDiscretization])
def test_linearization_where_the_load_moves_with_the_air(model_type):
    # r = 0 at the knot (exactly for Euler, to round-off for the VI's velocity map), where
    # c |r| r is not twice differentiable: the analytic drag Jacobian is 0 there, and the
    # central differences' error is c |dr/dx|^2 h, far below the tolerance.
    system = windy(1.0, (2.0, -1.0))
    model = model_type(system, 0.1)
    q = swung(system, 0.3, 1.0)
    q0, s0 = model.initial_state(q, np.array([2.0, -1.0, 0.0, 2.0, -1.0, 0.0]))
    v = model.velocity(q0, s0)
    assert np.max(np.abs(v[3:5] - [2.0, -1.0])) < 1e-12  # the load is carried by the wind
    check_linearization(model, q0, s0, system.trim_force)


def test_compiled_trajectory_linearization_matches_per_knot_calls_with_drag():
    rng = np.random.default_rng(11)
    system = windy(0.3, (8.0, 2.0))
    for model in (MidpointVI(system, 0.1), MidpointVI(system, 0.1, 0.3),
                  EulerDiscretization(system, 0.1)):  # fmt: skip
        q0, s0 = model.initial_state(swung(system, 0.2, 0.5), rng.normal(0, 1, 6))
        us = system.trim_force + rng.normal(0, 50, (30, 3))
        xs = model.rollout(np.concatenate([q0, s0]), us)
        As, Bs = model.linearize_trajectory(xs, us)
        for k in (0, 13, 29):
            A, B = model.linearize(xs[k, :6], xs[k, 6:], us[k])
            np.testing.assert_array_equal(As[k], A)
            np.testing.assert_array_equal(Bs[k], B)
            np.testing.assert_array_equal(np.concatenate(model.step(xs[k, :6], xs[k, 6:], us[k])),
                                          xs[k + 1])  # fmt: skip


def test_linearization_off_a_rollout_matches_per_knot_calls_with_drag():
    # the compiled linearization carries the drag and its Jacobian from one knot's step to
    # the next only when xs[k + 1] is that step's result bit for bit: states that are not a
    # rollout of us (a perturbed one, and every other knot of one) get them evaluated afresh
    rng = np.random.default_rng(12)
    system = windy(0.3, (8.0, 2.0))
    vi = MidpointVI(system, 0.1)
    q0, p0 = vi.initial_state(swung(system, 0.2, 0.5), rng.normal(0, 1, 6))
    us = system.trim_force + rng.normal(0, 50, (20, 3))
    xs = vi.rollout(np.concatenate([q0, p0]), us)
    xs[1::2, 6:] += rng.normal(0, 1e-3, (10, 6))  # momenta off the rollout at odd knots
    As, Bs = vi.linearize_trajectory(xs, us)
    for k in range(20):
        A, B = vi.linearize(xs[k, :6], xs[k, 6:], us[k])
        np.testing.assert_array_equal(As[k], A)
        np.testing.assert_array_equal(Bs[k], B)


@pytest.mark.parametrize("alpha", [0.5, 0.3, 1.0])
def test_the_step_takes_the_trapezoidal_impulse_of_the_drag(alpha):
    # The cable's impulses cancel in the total momentum, so over a step the pair's horizontal
    # momentum changes by the external impulse: dt u_xy + (1 - alpha) dt F(x_k) + alpha dt
    # F(x_{k+1}), the drag at both knots (F(x_{k+1}) implicit in p_{k+1}, to round-off).
    system = windy(0.5, (9.0, -4.0))
    vi = MidpointVI(system, 0.1, alpha)
    rng = np.random.default_rng(4)
    u = system.trim_force + np.array([40.0, -30.0, 10.0])
    q0, p0 = vi.initial_state(swung(system, 0.5, 2.0), rng.normal(0, 3, 6), u)
    xs = vi.rollout(np.concatenate([q0, p0]), np.tile(u, (10, 1)))
    F = system.vi_knot_force_trajectory(xs)[0]  # (11, 6), the load's x, y entries
    change = (xs[1:, 6:8] + xs[1:, 9:11]) - (xs[:-1, 6:8] + xs[:-1, 9:11])
    impulse = 0.1 * (u[:2] + (1 - alpha) * F[:-1, 3:5] + alpha * F[1:, 3:5])
    np.testing.assert_allclose(change, impulse, rtol=0, atol=1e-13)
    assert np.max(np.abs(F[1:] - F[:-1])) > 0.1  # the drag changes from knot to knot


def test_a_drag_that_does_not_converge_has_its_status():
    # Newton's iterations of the implicit momentum stop at their cap with the kernel's status,
    # and the model raises IntegrationError naming it (non-finite forcing is the only way to
    # get there: the residual's Jacobian has eigenvalues >= 1 and the drag is monotone)
    from planners.systems import slung_kernels as kern
    from planners.systems.slung_load import _raise_on_status

    system = windy()
    M, m, L, g, c, wx, wy = system._params
    q = swung(system, 0.3, 1.0)
    p = np.array([10.0, 0.0, 0.0, 1.0, 2.0, 0.0])
    q1, p1 = np.empty(6), np.empty(6)
    status, _, _, _ = kern.vi_step_forced(q, p, np.zeros(3), 0.1, 0.5, M, m, L, g, c, wx, wy,
                                          0.0, 0.0, q1, p1)  # fmt: skip
    assert status == kern.STATUS_OK
    status, _, _, _ = kern.vi_step_forced(q, p, np.zeros(3), 0.1, 0.5, M, m, L, g, c, wx,
                                          np.nan, 0.0, 0.0, q1, p1)  # fmt: skip
    assert status == kern.STATUS_DRAG_NOT_CONVERGED
    with pytest.raises(IntegrationError, match="did not converge in 30 Newton iterations") as e:
        _raise_on_status(status, 3)
    assert e.value.knot == 3


@pytest.mark.parametrize("alpha", [0.5, 0.3])
def test_velocity_trajectory_matches_velocity_with_drag(alpha):
    # the compiled velocity map (the knot drag taken off the momenta for alpha != 1/2) equals
    # the generic `velocity`, and its Jacobian the central differences of it
    system = windy(0.4, (7.0, -2.0))
    vi = MidpointVI(system, 0.1, alpha)
    rng = np.random.default_rng(2)
    u = system.trim_force + np.array([30.0, -10.0, 5.0])
    q0, p0 = vi.initial_state(swung(system, 0.4, 1.0), rng.normal(0, 2, 6), u)
    xs = vi.rollout(np.concatenate([q0, p0]), np.tile(u, (8, 1)))
    vs, J = vi.velocity_trajectory(xs, u)
    for x, v, Jx in zip(xs, vs, J, strict=True):
        np.testing.assert_allclose(v, vi.velocity(x[:6], x[6:], u), rtol=0, atol=1e-13)
        J_fd = central_jacobian(lambda y: vi.velocity(y[:6], y[6:], u), x)
        np.testing.assert_allclose(Jx, J_fd, rtol=0, atol=1e-7)
    # and the drag changes it only off the midpoint rule
    calm = MidpointVI(dataclasses.replace(system, load_drag=0.0), 0.1, alpha)
    gap = np.max(np.abs(calm.velocity_trajectory(xs, u)[0] - vs))
    assert (gap == 0.0) == (alpha == 0.5)


@dataclass(frozen=True)
class DraggedPuck(ConstantMassSystem):
    """A planar puck with a knot force c |w - v| (w - v) and no compiled kernels: the generic
    path, with the velocity map's Jacobian by central differences."""

    drag: float = 0.8  # [kg/m]
    wind: tuple[float, float] = (1.5, -0.5)  # [m/s]

    nq: ClassVar[int] = 2
    nu: ClassVar[int] = 2

    @property
    def mass_matrix(self):
        return 1.7 * np.eye(2)

    @property
    def input_matrix(self):
        return np.eye(2)

    def potential(self, q):
        return 0.5 * 3.0 * float(q @ q)

    def potential_gradient(self, q):
        return 3.0 * q

    def potential_hessian(self, q):
        return 3.0 * np.eye(2)

    def knot_force(self, q, v):
        r = np.asarray(self.wind) - v
        nr = np.linalg.norm(r)
        J = self.drag * (nr * np.eye(2) + (np.outer(r, r) / nr if nr else 0.0))
        return ForceDerivatives(self.drag * nr * r, np.zeros((2, 2)), -J, np.zeros((2, 2)))

    def force_derivatives(self, q, v, u):
        k, f = self.knot_force(q, v), super().force_derivatives(q, v, u)
        return ForceDerivatives(f.F + k.F, f.F_q, k.F_v, f.F_u)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.8])
def test_a_knot_force_on_the_generic_path(alpha):
    # The base class's default quadrature force (the whole force less the knot force) and the
    # differenced velocity map: the linearization against central differences of the step,
    # to the differenced Jacobian's accuracy (1e-5 of a block, as the other Newton tests).
    puck = DraggedPuck()
    vi = MidpointVI(puck, 0.05, alpha, solver="newton", tol=1e-13)
    q, p, u = np.array([0.3, -0.2]), np.array([0.9, 1.4]), np.array([0.5, -1.0])
    np.testing.assert_allclose(puck.quadrature_force_derivatives(q, p, u).F, u, atol=1e-15)
    check_linearization(vi, q, p, u, rtol=1e-5)
    # the step is the trapezoidal knot forcing: p_1 - p_0 = dt (input + spring at q_alpha) +
    # (1 - alpha) dt F_0 + alpha dt F_1, F_1 at the new knot's velocity p_1 / m (implicit)
    q1, p1 = vi.step(q, p, u)
    qa = (1 - alpha) * q + alpha * q1
    F_0, F_1 = puck.knot_force(q, p / 1.7).F, puck.knot_force(q1, p1 / 1.7).F
    impulse = 0.05 * (u - 3.0 * qa + (1 - alpha) * F_0 + alpha * F_1)
    np.testing.assert_allclose(p1 - p, impulse, rtol=0, atol=1e-14)
    assert alpha == 0.0 or np.max(np.abs(F_1 - F_0)) > 1e-3  # and F_1 is not F_0


# -- physics: the steady lean ---------------------------------------------------------------


def leaning(system, vehicle=(10.0, 5.0, -40.0)):
    """The steady state in the system's wind: the line leaning downwind by
    tan theta = |F| / (m g), F the drag on the load at rest; the force that holds it."""
    F = system.load_drag_force(np.zeros(3))
    theta = np.arctan(np.linalg.norm(F) / (system.load_mass * system.gravity))
    q = swung(system, theta, np.arctan2(F[1], F[0]), vehicle)
    return q, system.trim_force - F, theta


@pytest.mark.parametrize("alpha", [0.5, 0.25])
@pytest.mark.parametrize("solver", ["closed_form", "newton"])
def test_the_vi_leans_the_line_by_the_drag_over_the_weight_in_a_steady_wind(alpha, solver):
    # (q_lean, p = initial_state at rest) is a fixed point of the discrete map: its knot
    # velocity is 0, the drag is the load-at-rest drag, and cable, weight, drag and the
    # holding force balance (measured: 1e-12 m drift over 300 steps). 6.7 m/s of wind on the
    # project's drag: 2.95 N, a 4.0 degree lean.
    system = windy(LOAD_DRAG, (6.0, -3.0))
    q, u, theta = leaning(system)
    assert np.degrees(theta) == pytest.approx(4.044, abs=1e-3)
    vi = MidpointVI(system, 0.1, alpha, solver=solver, tol=1e-12)
    x0 = np.concatenate(vi.initial_state(q, np.zeros(6), u))
    n = 300 if solver == "closed_form" else 20
    xs = vi.rollout(x0, np.tile(u, (n, 1)))
    np.testing.assert_allclose(xs, np.tile(x0, (n + 1, 1)), rtol=0, atol=1e-10)
    # and it is not a fixed point at another angle, nor under the still-air trim
    q_off, _, _ = leaning(windy(LOAD_DRAG, (7.0, -3.0)))
    x_off = np.concatenate(vi.initial_state(q_off, np.zeros(6), u))
    assert np.max(np.abs(vi.rollout(x_off, np.tile(u, (n, 1)))[-1, :6] - q_off)) > 1e-3
    x_trim = vi.rollout(x0, np.tile(system.trim_force, (n, 1)))[-1]
    assert np.max(np.abs(x_trim[:6] - q)) > 1e-2


def test_the_swing_damps_out_to_the_lean():
    # Not put there: from hanging straight under the holding force the drag damps the swing
    # (rate 2 c |r| / m = 0.2 /s) and the line settles at the lean (measured after 120 s:
    # 0.0026 degrees from it, left over from the pair's slow drift, 0.003 m/s).
    system = windy(LOAD_DRAG, (6.0, -3.0))
    _, u, theta = leaning(system)
    vi = MidpointVI(system, 0.1)
    x0 = np.concatenate(vi.initial_state(system.hanging_configuration([10, 5, -40.0]),
                                         np.zeros(6), u))  # fmt: skip
    xs = vi.rollout(x0, np.tile(u, (1200, 1)))
    d = xs[:, 3:6] - xs[:, :3]
    lean = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
    assert np.max(lean[50:150]) > theta + np.radians(0.5)  # it swings past the lean first
    assert abs(lean[-1] - theta) < np.radians(0.01)
    assert np.linalg.norm(vi.velocity(xs[-1, :6], xs[-1, 6:], u)) < 0.01


def test_the_continuous_model_and_euler_lean_the_same():
    system = windy(LOAD_DRAG, (6.0, -3.0))
    q, u, _ = leaning(system)
    a, lam = system.constrained_dynamics(q, np.zeros(6), u)
    np.testing.assert_allclose(a, 0.0, atol=1e-13)
    # the line's tension carries the load's weight and its drag
    tension = 2.0 * lam[0] * system.cable_length
    drag = np.linalg.norm(system.load_drag_force(np.zeros(3)))
    assert tension == pytest.approx(np.hypot(drag, system.load_mass * system.gravity), rel=1e-13)
    # the compiled dynamics equal the generic formula with force_derivatives' drag
    generic = super(SlungLoadPointMass, system).constrained_dynamics
    rng = np.random.default_rng(5)
    for _ in range(10):
        qr, vr = swung(system, rng.uniform(0, 1.2), rng.uniform(0, 6.3)), rng.normal(0, 4, 6)
        ur = system.trim_force + rng.normal(0, 200, 3)
        a, lam = system.constrained_dynamics(qr, vr, ur)
        a_ref, lam_ref = generic(qr, vr, ur)
        np.testing.assert_allclose(a, a_ref, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(lam, lam_ref, rtol=1e-11)
    euler = EulerDiscretization(system, 0.1)
    x0 = np.concatenate(euler.initial_state(q, np.zeros(6)))
    xs = euler.rollout(x0, np.tile(u, (100, 1)))
    np.testing.assert_allclose(xs, np.tile(x0, (101, 1)), rtol=0, atol=1e-11)


# -- convergence ----------------------------------------------------------------------------


@dataclass(frozen=True)
class QuadratureDrag(SlungLoadPointMass):
    """The same drag evaluated at the VI's quadrature point (Newton only): no knot force."""

    def knot_force(self, q, v):
        return None

    def quadrature_force_derivatives(self, q, v, u):
        return self.force_derivatives(q, v, u)


def continuous_solution(system, q, v, u, t_end):
    """The continuous drag-forced constrained dynamics by DOP853 at rtol 1e-13."""
    qp, vp = system.project(q, v)

    def rhs(_, x):
        return np.concatenate([x[6:], system.acceleration(x[:6], x[6:], u)])

    sol = solve_ivp(rhs, (0, t_end), np.concatenate([qp, vp]), method="DOP853", rtol=1e-13,
                    atol=1e-12)  # fmt: skip
    return sol.y[:, -1]


def final_errors(model, q, v, u, x_ref, t_end):
    xs = model.rollout(np.concatenate(model.initial_state(q, v, u)),
                       np.tile(u, (round(t_end / model.dt), 1)))  # fmt: skip
    v_end = model.velocity(xs[-1, :6], xs[-1, 6:], u)
    return np.max(np.abs(xs[-1, :6] - x_ref[:6])), np.max(np.abs(v_end - x_ref[6:]))


def swinging_flight():
    """6 s of a swinging, accelerating pair in 10 m/s of wind (5.9 N of drag at rest)."""
    system = windy(LOAD_DRAG, (10.0, 0.0))
    u = system.trim_force + np.array([40.0, -20.0, 10.0])
    return system, swung(system, 0.35, 2.0), np.array([1, -0.5, 0.2, -1, 2, 0.0]), u


def gentle_flight():
    """6 s from the steady lean in 5 m/s of wind, the vehicle pushed by 20 N north, 10 N east."""
    system = windy(LOAD_DRAG, (5.0, 0.0))
    q, u, _ = leaning(system, (0.0, 0.0, -50.0))
    return system, q, np.zeros(6), u + np.array([20.0, 10.0, 0.0])


@pytest.mark.parametrize(
    ("flight", "vi_error"), [(swinging_flight, (4e-3, 6e-3)), (gentle_flight, (3e-4, 6e-4))]
)
def test_convergence_orders_with_drag(flight, vi_error):
    # End-position errors [m] at dt = 0.1 / 0.05 s against the continuous model, measured:
    #                          swinging, 10 m/s                gentle, 5 m/s
    #   VI (trapezoidal drag)  4.8e-3 / 1.2e-3  order 2.00     4.5e-4 / 1.1e-4  order 2.00
    #   VI (quadrature drag)   4.2e-3 / 1.0e-3  order 2.00     4.7e-4 / 1.2e-4  order 2.00
    #   Euler                  2.0e-1 / 9.5e-2  order 1.10     8.5e-2 / 4.3e-2  order 1.00
    # (at dt = 0.025 s the VI's are 3.0e-4 / 2.8e-5 m, order 2.00 again; the VI with no drag:
    # 5.6e-3 / 1.4e-3 swinging; the first-order knot drag this replaced: 4.6e-2 / 2.2e-2 and
    # 6.9e-3 / 3.3e-3, order 1.07 / 1.05). The trapezoidal forcing is second order, its
    # error that of the same drag at the quadrature point (Newton), 43x (swinging) and 190x
    # (gentle) below Euler's at dt = 0.1 s; velocities converge alike (1.8e-3 / 4.5e-4 m/s
    # swinging).
    t_end = 6.0
    system, q, v, u = flight()
    x_ref = continuous_solution(system, q, v, u, t_end)
    errors = {}
    for name, make in (
        ("vi", lambda dt: MidpointVI(system, dt)),
        ("quadrature", lambda dt: MidpointVI(QuadratureDrag(**_fields(system)), dt,
                                             solver="newton", tol=1e-12)),
        ("euler", lambda dt: EulerDiscretization(system, dt)),
    ):  # fmt: skip
        errors[name] = np.array([final_errors(make(dt), q, v, u, x_ref, t_end)
                                 for dt in (0.1, 0.05)])  # fmt: skip
    order = {name: np.log2(e[0] / e[1]) for name, e in errors.items()}
    assert np.all(np.abs(order["vi"] - 2.0) < 0.1), order
    assert np.all(np.abs(order["quadrature"] - 2.0) < 0.1), order
    assert np.all(np.abs(order["euler"] - 1.0) < 0.2), order
    assert np.all(errors["vi"][:, 0] < 0.05 * errors["euler"][:, 0])
    assert np.all(errors["vi"][:, 0] < 1.5 * errors["quadrature"][:, 0])
    assert vi_error[0] < errors["vi"][0, 0] < vi_error[1]  # the docstrings' figure


def _fields(system):
    return {f.name: getattr(system, f.name) for f in dataclasses.fields(system)}


# -- no drag: bit-identical to the model without it ----------------------------------------


def reference_case():
    """The inputs of data/no_drag_reference.npz (its generator, run before the drag existed)."""
    data = np.load(REFERENCE)
    return data, data["q"], data["v"], data["us"]


@pytest.mark.parametrize(
    "system",
    [CALM, SlungLoadPointMass(load_drag=0.0, air_velocity=(7.0, -2.0))],
    ids=["default", "zero drag in a wind"],
)
def test_no_drag_is_bit_identical_to_the_model_without_drag(system):
    data, q, v, us = reference_case()
    models = {"vi05": MidpointVI(system, 0.1), "vi03": MidpointVI(system, 0.1, 0.3),
              "euler": EulerDiscretization(system, 0.1)}  # fmt: skip
    for name, model in models.items():
        x0 = np.concatenate(model.initial_state(q, v, us[0]))
        np.testing.assert_array_equal(x0, data[f"{name}_x0"])
        xs = model.rollout(x0, us)
        np.testing.assert_array_equal(xs, data[f"{name}_xs"])
        As, Bs = model.linearize_trajectory(xs, us)
        np.testing.assert_array_equal(As, data[f"{name}_As"])
        np.testing.assert_array_equal(Bs, data[f"{name}_Bs"])
        vs, J = model.velocity_trajectory(xs, system.trim_force)
        np.testing.assert_array_equal(vs, data[f"{name}_vs"])
        np.testing.assert_array_equal(J, data[f"{name}_J"])
    # the Newton path goes through LAPACK: equal to round-off on another machine's library
    newton = MidpointVI(system, 0.1, solver="newton")
    xs = data["vi05_xs"]
    for k in (0, 7):
        x1 = np.concatenate(newton.step(xs[k, :6], xs[k, 6:], us[k]))
        np.testing.assert_allclose(x1, data[f"newton{k}_x1"], rtol=1e-14, atol=1e-13)
        A, B = newton.linearize(xs[k, :6], xs[k, 6:], us[k])
        np.testing.assert_allclose(A, data[f"newton{k}_A"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(B, data[f"newton{k}_B"], rtol=1e-12, atol=1e-15)
    for i in range(4):
        qi, vi_, ui = (data[f"pt{i}_{key}"] for key in "qvu")
        a, lam = system.constrained_dynamics(qi, vi_, ui)
        np.testing.assert_array_equal(a, data[f"pt{i}_a"])
        np.testing.assert_array_equal(lam, data[f"pt{i}_lam"])
        for J, key in zip(system.acceleration_jacobians(qi, vi_, ui), ("aq", "av", "au"),
                          strict=True):  # fmt: skip
            np.testing.assert_array_equal(J, data[f"pt{i}_{key}"])


@pytest.mark.parametrize("model_type", [MidpointVI, EulerDiscretization])
def test_a_load_at_rest_in_still_air_feels_no_drag(model_type):
    # drag on, no wind, the load hanging at rest: r = 0 exactly at every knot (the VI's
    # knot velocity of the hanging load is exactly 0 horizontally), so the rollout and its
    # linearization are bit-identical to the model without drag
    drag = SlungLoadPointMass(load_drag=LOAD_DRAG)
    states = []
    for system in (CALM, drag):
        model = model_type(system, 0.1)
        x0 = np.concatenate(model.initial_state(system.hanging_configuration([1, 2, -30.0]),
                                                np.zeros(6), system.trim_force))  # fmt: skip
        us = np.tile(system.trim_force, (50, 1))
        us[:, 2] += np.linspace(-20.0, 20.0, 50)  # vertical only: the load stays below
        xs = model.rollout(x0, us)
        states.append((xs, *model.linearize_trajectory(xs, us)))
    for calm, dragged in zip(*states, strict=True):
        np.testing.assert_array_equal(dragged, calm)
