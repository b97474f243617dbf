"""The DDP solver: LQR optimality, monotone cost, Armijo, stopping rules, cost derivatives."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.cost import TrackingWeights, tracking_problem
from planners.ddp import DDP, DDPSettings
from planners.errors import IntegrationError
from planners.euler import EulerDiscretization
from planners.numdiff import central_jacobian
from planners.problem import CostDerivatives, RunningModel, ShootingProblem, TerminalModel
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI

SLUNG = SlungLoadPointMass()


class LinearModel:
    """x_{k+1} = A x_k + B u_k (+ c), the same matrices at every knot."""

    def __init__(self, A, B, c=None):
        self.A, self.B = np.asarray(A, float), np.asarray(B, float)
        self.nx, self.nu = self.B.shape
        self.c = np.zeros(self.nx) if c is None else np.asarray(c, float)

    def rollout(self, x0, us):
        xs = [np.asarray(x0, float)]
        for u in us:
            xs.append(self.A @ xs[-1] + self.B @ u + self.c)
        return np.array(xs)

    def linearize_trajectory(self, xs, us):
        n = len(us)
        return np.tile(self.A, (n, 1, 1)), np.tile(self.B, (n, 1, 1))


class QuadraticCost:
    """sum_k 1/2 [x;u]' [[Q, N'], [N, R]] [x;u] + q'x + r'u, terminal 1/2 x'Qf x + qf'x."""

    def __init__(self, Q, R, Nxu, q, r, Qf, qf):
        self.Q, self.R, self.N, self.q, self.r, self.Qf, self.qf = Q, R, Nxu, q, r, Qf, qf

    def problem(self, model, x0, n, constraints=(None, None)) -> ShootingProblem:
        """The LQ problem on n knots from x0; constraints: (knots 0 .. N-1's, knot N's)."""
        running = RunningModel(model, QuadraticRunning(self), constraints[0])
        return ShootingProblem(
            x0, [running] * n, TerminalModel(QuadraticTerminal(self), constraints[1])
        )


class QuadraticRunning:
    def __init__(self, c):
        self.c = c

    def value(self, xs, us, reference):
        c = self.c
        return float(sum(
            0.5 * x @ c.Q @ x + 0.5 * u @ c.R @ u + u @ c.N @ x + c.q @ x + c.r @ u
            for x, u in zip(xs, us, strict=True)
        ))  # fmt: skip

    def derivatives(self, xs, us, reference):
        c, n = self.c, len(us)
        return CostDerivatives(
            xs @ c.Q + us @ c.N + c.q,
            us @ c.R + xs @ c.N.T + c.r,
            np.tile(c.Q, (n, 1, 1)),
            np.tile(c.R, (n, 1, 1)),
            np.tile(c.N, (n, 1, 1)),
        )


class QuadraticTerminal:
    def __init__(self, c):
        self.c = c

    def value(self, x, reference):
        return float(0.5 * x @ self.c.Qf @ x + self.c.qf @ x)

    def derivatives(self, x, reference):
        return x @ self.c.Qf + self.c.qf, self.c.Qf


def dense_lqr(model, cost, x0, n):
    """The optimal controls by one dense least-squares solve: x = Phi x0 + Gamma U + offsets."""
    H, g = condensed_lq(model, cost, x0, n)
    return np.linalg.solve(H, -g).reshape(n, model.nu)


def condensed_lq(model, cost, x0, n):
    """(H, g): the LQ problem as 1/2 U'HU + g'U in the stacked controls U (the states
    eliminated by x = Phi x0 + Gamma U + offsets)."""
    nx, nu = model.nx, model.nu
    Phi = np.zeros(((n + 1) * nx, nx))
    Gam = np.zeros(((n + 1) * nx, n * nu))
    off = np.zeros((n + 1) * nx)
    Phi[:nx] = np.eye(nx)
    for k in range(n):
        rows, prev = slice((k + 1) * nx, (k + 2) * nx), slice(k * nx, (k + 1) * nx)
        Phi[rows] = model.A @ Phi[prev]
        Gam[rows] = model.A @ Gam[prev]
        Gam[rows, k * nu : (k + 1) * nu] += model.B
        off[rows] = model.A @ off[prev] + model.c
    Qbig = np.zeros(((n + 1) * nx, (n + 1) * nx))
    qbig = np.zeros((n + 1) * nx)
    for k in range(n):
        Qbig[k * nx : (k + 1) * nx, k * nx : (k + 1) * nx] = cost.Q
        qbig[k * nx : (k + 1) * nx] = cost.q
    Qbig[n * nx :, n * nx :] = cost.Qf
    qbig[n * nx :] = cost.qf
    Rbig = np.kron(np.eye(n), cost.R)
    Nbig = np.zeros((n * nu, (n + 1) * nx))
    for k in range(n):
        Nbig[k * nu : (k + 1) * nu, k * nx : (k + 1) * nx] = cost.N
    xa = Phi @ x0 + off
    H = Gam.T @ Qbig @ Gam + Rbig + Nbig @ Gam + Gam.T @ Nbig.T
    g = Gam.T @ (Qbig @ xa + qbig) + Nbig @ xa + np.tile(cost.r, n)
    return H, g


def random_lq_problem(rng, nx=4, nu=2):
    A = np.eye(nx) + 0.1 * rng.normal(size=(nx, nx))
    B = 0.1 * rng.normal(size=(nx, nu))
    M = rng.normal(size=(nx + nu, nx + nu))
    W = M @ M.T + 0.5 * np.eye(nx + nu)  # jointly positive definite [x; u] weight
    Qf = np.eye(nx) * 2.0
    cost = QuadraticCost(
        W[:nx, :nx],
        W[nx:, nx:],
        W[nx:, :nx],
        rng.normal(size=nx),
        rng.normal(size=nu),
        Qf,
        rng.normal(size=nx),
    )
    return LinearModel(A, B, c=0.05 * rng.normal(size=nx)), cost


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_one_iteration_lands_on_the_lqr_solution(seed):
    rng = np.random.default_rng(seed)
    model, cost = random_lq_problem(rng)
    n = 30
    x0 = rng.normal(size=model.nx)
    us0 = rng.normal(size=(n, model.nu))
    problem = cost.problem(model, x0, n)
    result = DDP(problem, DDPSettings(max_iterations=1)).solve(us0)
    u_star = dense_lqr(model, cost, x0, n)
    assert result.iterations == 1 and result.steps == [1.0]
    np.testing.assert_allclose(result.us, u_star, rtol=0, atol=1e-8 * (1 + np.abs(u_star).max()))
    # on an LQ problem the quadratic model is exact: actual decrease = model decrease
    assert result.surprise[0] == pytest.approx(1.0, abs=1e-8)
    # and a second iteration finds nothing left to gain
    again = DDP(problem, DDPSettings(max_iterations=3)).solve(result.us)
    assert again.stop_reason == "expected_decrease" and again.iterations == 1


def test_lqr_on_the_euler_mass_spring_tracking_cost():
    # The eq. 67 cost on an Euler model is linear-quadratic: one iteration is optimal.
    from planners.systems import MassSpring

    model = EulerDiscretization(MassSpring(), 0.05)
    n = 80
    t = 0.05 * np.arange(n + 1)
    problem = tracking_problem(
        model,
        TrackingWeights(position=(4.0,), velocity=(0.5,), control=(0.2,), terminal=(10.0,)),
        np.array([0.3, 0.0]),
        q_ref=np.sin(t)[:, None],
        v_ref=np.cos(t)[:, None],
        u_ref=np.zeros(1),
    )
    one = DDP(problem, DDPSettings(max_iterations=1)).solve(np.zeros((n, 1)))
    many = DDP(problem, DDPSettings(max_iterations=10)).solve(one.us)
    np.testing.assert_allclose(one.us, many.us, atol=1e-9)
    assert many.iterations == 1 and many.stop_reason == "expected_decrease"


def hover_problem(model, swing=3.0, kick=3.05, n=120, weights=None):
    qh = SLUNG.hanging_configuration([0.0, 0.0, -34.0])
    q = qh.copy()
    q[3] += swing
    x0 = np.concatenate(model.initial_state(q, np.array([0, 0, 0, kick, 0, 0.0]), SLUNG.trim_force))
    problem = tracking_problem(
        model,
        weights or TrackingWeights.paper(),
        x0,
        np.tile(qh, (n + 1, 1)),
        np.zeros((n + 1, 6)),
        SLUNG.trim_force,
    )
    return problem, np.tile(SLUNG.trim_force, (n, 1))


@pytest.mark.parametrize("line_search", ["open_loop", "closed_loop"])
@pytest.mark.parametrize("model", [MidpointVI(SLUNG, 0.1), EulerDiscretization(SLUNG, 0.1)])
def test_cost_never_increases_and_armijo_holds(model, line_search):
    problem, us0 = hover_problem(model)
    s = DDPSettings(max_iterations=8, line_search=line_search)
    result = DDP(problem, s).solve(us0)
    assert result.iterations >= 2
    assert np.all(np.diff(result.costs) <= 0)
    for expected, actual in zip(result.expected_decrease, result.actual_decrease, strict=True):
        assert actual >= s.armijo_kappa * expected > 0
    # the returned trajectory is the rollout of the returned controls, with that cost
    np.testing.assert_allclose(model.rollout(problem.x0, result.us), result.xs, atol=1e-9)
    assert problem.cost(result.xs, result.us) == pytest.approx(result.cost, rel=1e-12)
    assert result.cost < 0.5 * result.costs[0]


def capped(problem, bound):
    """The problem with its dynamics capped (CappedModel), its costs the same."""
    running = RunningModel(CappedModel(problem.running_models[0].dynamics, bound),
                           problem.running_models[0].cost)  # fmt: skip
    return ShootingProblem(
        problem.x0, [running] * problem.horizon, problem.terminal_model, problem.reference
    )


class CappedModel:
    """Wraps a model; rollouts of controls beyond a bound fail, like a diverging plant."""

    def __init__(self, model, bound):
        self.model, self.bound = model, bound
        self.nx, self.nu = model.nx, model.nu

    def rollout(self, x0, us):
        if np.max(np.abs(us - SLUNG.trim_force)) > self.bound:
            raise IntegrationError("control beyond the test bound", knot=0)
        return self.model.rollout(x0, us)

    def linearize_trajectory(self, xs, us):
        return self.model.linearize_trajectory(xs, us)


def test_rejected_steps_are_not_taken():
    # Steps whose rollout fails count as rejected: the search shortens the step, and if all
    # tries fail the nominal is kept unchanged.
    vi = MidpointVI(SLUNG, 0.1)
    problem, us0 = hover_problem(vi)
    free = DDP(problem, DDPSettings(max_iterations=1)).solve(us0)
    full = np.max(np.abs(free.us - us0))
    cut = DDP(capped(problem, 0.5 * full), DDPSettings(max_iterations=1)).solve(us0)
    assert cut.line_search_tries[0] > 1 and 0 < cut.steps[0] < 1
    assert cut.steps[0] == pytest.approx(0.7 ** (cut.line_search_tries[0] - 1))
    stuck = DDP(capped(problem, 0.0), DDPSettings(max_iterations=3)).solve(us0)
    assert stuck.stop_reason == "line_search_failed"
    assert stuck.line_search_tries == [15] and stuck.steps == [0.0]
    np.testing.assert_array_equal(stuck.us, us0)
    nominal = problem.rollout(us0)
    assert stuck.costs == [problem.cost(nominal, us0)]
    np.testing.assert_array_equal(stuck.xs, nominal)


def test_expected_decrease_stop_fires():
    vi = MidpointVI(SLUNG, 0.1)
    problem, us0 = hover_problem(vi)
    converged = DDP(problem, DDPSettings(max_iterations=30)).solve(us0)
    assert converged.stop_reason == "expected_decrease"
    assert converged.iterations < 30
    # a loose tolerance stops earlier, before any line search
    loose = DDP(problem, DDPSettings(max_iterations=30, min_expected_decrease=1e12))
    r = loose.solve(us0)
    assert r.stop_reason == "expected_decrease" and r.iterations == 1 and r.steps == []
    np.testing.assert_array_equal(r.us, us0)


def test_first_order_decrease_equals_the_gradient_along_the_step():
    # -D of Algorithm 2 is the directional derivative of J along dU*: check it against a
    # central difference of the true cost along the same direction.
    vi = MidpointVI(SLUNG, 0.1)
    problem, us0 = hover_problem(vi)
    result = DDP(problem, DDPSettings(max_iterations=1)).solve(us0)
    dus = (result.us - us0) / result.steps[0]
    h = 1e-4
    up, down = us0 + h * dus, us0 - h * dus
    fd = (problem.cost(problem.rollout(up), up) - problem.cost(problem.rollout(down), down)) / (
        2 * h
    )
    assert -result.expected_decrease[0] / result.steps[0] == pytest.approx(fd, rel=1e-5)


@pytest.mark.parametrize(
    "model", [MidpointVI(SLUNG, 0.1), MidpointVI(SLUNG, 0.1, 0.3), EulerDiscretization(SLUNG, 0.1)]
)
def test_cost_gradient_matches_finite_differences(model):
    rng = np.random.default_rng(5)
    problem, us0 = hover_problem(model, n=12)
    cost = problem.cost
    us = us0 + rng.normal(0, 20, us0.shape)
    xs = problem.rollout(us) + rng.normal(0, 0.05, (13, 12))
    d = problem.cost_derivatives(xs, us)
    grad_x = central_jacobian(lambda v: np.array([cost(v.reshape(13, 12), us)]), xs.ravel())
    grad_u = central_jacobian(lambda v: np.array([cost(xs, v.reshape(12, 3))]), us.ravel())
    np.testing.assert_allclose(d.lx.ravel(), grad_x[0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(d.lu.ravel(), grad_u[0], rtol=1e-5, atol=1e-6)
    # Gauss-Newton Hessian: exact on the u block and the position block
    weights = problem.running_models[0].cost.weights
    np.testing.assert_allclose(d.luu[0], 2 * 0.1 * np.diag(weights.control))
    assert np.all(np.linalg.eigvalsh(d.lxx) > -1e-9)


def test_hanging_load_at_rest_costs_nothing_beyond_the_reference():
    # The VI's momentum carries dt g / 2 along the cable for a load at rest; the cost's
    # velocity removes it, so holding the trim at the reference costs exactly zero.
    for model in (
        MidpointVI(SLUNG, 0.1),
        MidpointVI(SLUNG, 0.2, 0.4),
        EulerDiscretization(SLUNG, 0.1),
    ):
        problem, us0 = hover_problem(model, swing=0.0, kick=0.0)
        xs = problem.rollout(us0)
        assert problem.cost(xs, us0) == pytest.approx(0.0, abs=1e-16)
        d = problem.cost_derivatives(xs, us0)
        # round-off only; the dt g / 2 bias would give gradients of order 10 here
        assert np.max(np.abs(d.lx)) < 1e-9 and np.max(np.abs(d.lu)) < 1e-9
        result = DDP(problem, DDPSettings()).solve(us0)
        assert result.stop_reason == "expected_decrease" and result.iterations == 1


def test_the_relative_stop_cuts_the_same_iterations_short():
    # the relative rule stops the same iterates earlier: its costs are the absolute run's
    # first ones bit for bit, and it stops at the first expansion whose -D falls below the
    # fraction of the cost (where the absolute run's next step decreases it by less)
    problem, us0 = hover_problem(MidpointVI(SLUNG, 0.1))
    exact = DDP(problem, DDPSettings(max_iterations=30)).solve(us0)
    fraction = 1e-5
    short = DDP(problem, DDPSettings(max_iterations=30, relative_decrease=fraction)).solve(us0)
    stopped = len(short.costs)
    assert short.stop_reason == "expected_decrease" and stopped < len(exact.costs)
    assert short.costs == exact.costs[:stopped]
    # every step taken had -D (at its full step) above the fraction of the cost it left
    for i, step in enumerate(short.steps):
        assert short.expected_decrease[i] / step >= fraction * short.costs[i]
    # the rest of the absolute run buys less than the fraction of the cost (its -D was below)
    assert exact.costs[stopped - 1] - exact.cost < fraction * short.cost
    with pytest.raises(ValueError, match="relative_decrease: must be >= 0"):
        DDPSettings(relative_decrease=-1e-5)


def test_bad_settings_and_shapes():
    with pytest.raises(ValueError, match="max_iterations"):
        DDPSettings(max_iterations=0)
    with pytest.raises(ValueError, match="armijo_beta"):
        DDPSettings(armijo_beta=1.5)
    with pytest.raises(ValueError, match="line_search"):
        DDPSettings(line_search="backtracking")
    vi = MidpointVI(SLUNG, 0.1)
    problem, us0 = hover_problem(vi)
    x0, q_ref, v_ref = problem.x0, problem.reference["q"], problem.reference["v"]
    with pytest.raises(ValueError, match="us_init"):
        DDP(problem, DDPSettings()).solve(us0[:, :2])
    with pytest.raises(ValueError, match=r"us_init: expected shape \(120, 3\) \(the horizon\)"):
        DDP(problem, DDPSettings()).solve(us0[:-1])
    with pytest.raises(ValueError, match="x0"):
        tracking_problem(vi, TrackingWeights.paper(), x0[:6], q_ref, v_ref, SLUNG.trim_force)
    with pytest.raises(ValueError, match=r"weights\.control: expected 3"):
        tracking_problem(
            vi,
            TrackingWeights((1.0,) * 6, (1.0,) * 6, (1.0,) * 2, (1.0,) * 6),
            x0,
            q_ref,
            v_ref,
            SLUNG.trim_force,
        )
    with pytest.raises(ValueError, match="q_ref"):
        tracking_problem(vi, TrackingWeights.paper(), x0, q_ref[:, :5], v_ref, SLUNG.trim_force)
    with pytest.raises(ValueError, match="units"):
        TrackingWeights.paper("furlongs")
    with pytest.raises(ValueError, match="control: weights must be > 0"):
        TrackingWeights((1.0,) * 6, (1.0,) * 6, (0.0,) * 3, (1.0,) * 6)
