"""The augmented Lagrangian around the DDP, checked against the exact QP of LQ problems with
active state constraints.

The reference is exact: for linear dynamics, a quadratic cost and linear constraints G U <= h
in the stacked controls U, the problem is a strictly convex QP, whose dual is a QP in the
multipliers with only lambda >= 0, min 1/2 lambda' D lambda + e' lambda, D = G H^-1 G',
e = G H^-1 g + h; it is solved by bounded-variable least squares (an active-set method that
terminates at the KKT point), and U = -H^-1 (g + G' lambda).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planners.augmented_lagrangian import ALSettings, PenalizedProblem, solve_constrained
from planners.ddp import DDP, DDPSettings
from planners.problem import RunningModel, ShootingProblem, TerminalModel
from tests.planners.test_box_ddp import boxed_optimum
from tests.planners.test_ddp import (
    QuadraticRunning,
    QuadraticTerminal,
    condensed_lq,
    dense_lqr,
    random_lq_problem,
)

N = 20
EXACT = DDPSettings(max_iterations=50, min_expected_decrease=1e-14)
# tolerance: 3e-11, above the round-off floor of a solve at rho = 1e9 (seed 3314552 stalls at
# 1.9e-11 however many outer solves it gets); the inner solves exact (no relative stop)
TIGHT = ALSettings(
    max_outer=40, penalty_initial=10.0, penalty_max=1e9, tolerance=3e-11, inner_decrease=0.0
)


class KnotBound:
    """c' x_k <= d at each knot of its window (the models of knots 1 .. N-1 and the terminal
    one have it: knot 0 is the given state)."""

    names, units = ("bound",), ("-",)

    def __init__(self, c, d, nu):
        self.c, self.d, self.nu = np.asarray(c, float), float(d), nu

    def evaluate(self, xs, us):
        return (xs @ self.c - self.d)[:, None]

    def jacobians(self, xs, us, As, Bs, knots, which):
        return np.tile(self.c, (len(knots), 1)), np.zeros((len(knots), self.nu))


class NextKnotBound(KnotBound):
    """c' x_k+1 <= d, written on interval k (every running model): the As, Bs path of a
    constraint coupling two knots; the window's last knot has no next one (-1)."""

    names = ("next-knot bound",)

    def evaluate(self, xs, us):
        g = np.full((xs.shape[0], 1), -1.0)
        g[:-1, 0] = xs[1:] @ self.c - self.d
        return g

    def jacobians(self, xs, us, As, Bs, knots, which):
        return self.c @ As[knots], self.c @ Bs[knots]


def bound_problem(model, cost, x0, n, c, d, cross_knot=False):
    """The LQ problem with c' x_k <= d on x_1 .. x_N, at the knots or across them."""
    running = QuadraticRunning(cost)
    if cross_knot:
        models = [RunningModel(model, running, NextKnotBound(c, d, model.nu))] * n
        terminal = TerminalModel(QuadraticTerminal(cost))
    else:
        bound = KnotBound(c, d, model.nu)
        models = [RunningModel(model, running)] + [RunningModel(model, running, bound)] * (n - 1)
        terminal = TerminalModel(QuadraticTerminal(cost), bound)
    return ShootingProblem(x0, models, terminal)


def constrained_qp(model, cost, x0, n, c, d):
    """The exact constrained optimum U (n, nu) and the multipliers of c' x_k <= d, k = 1..n."""
    H, g = condensed_lq(model, cost, x0, n)
    nx, nu = model.nx, model.nu
    Gam = np.zeros(((n + 1) * nx, n * nu))
    Phi, off = np.zeros(((n + 1) * nx, nx)), np.zeros((n + 1) * nx)
    Phi[:nx] = np.eye(nx)
    for k in range(n):
        rows, prev = slice((k + 1) * nx, (k + 2) * nx), slice(k * nx, (k + 1) * nx)
        Phi[rows], Gam[rows] = model.A @ Phi[prev], model.A @ Gam[prev]
        Gam[rows, k * nu : (k + 1) * nu] += model.B
        off[rows] = model.A @ off[prev] + model.c
    C = np.kron(np.eye(n + 1), c)[1:]  # c' x_k, k = 1..n
    G, h = C @ Gam, d - C @ (Phi @ x0 + off)
    Hinv_Gt, Hinv_g = np.linalg.solve(H, G.T), np.linalg.solve(H, g)
    lam = boxed_optimum(G @ Hinv_Gt, G @ Hinv_g + h, np.zeros(n), np.full(n, np.inf))
    return (-(Hinv_g + Hinv_Gt @ lam)).reshape(n, nu), lam


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), cross_knot=st.booleans())
def test_the_constrained_ddp_lands_on_the_qp_solution(seed, cross_knot):
    rng = np.random.default_rng(seed)
    model, cost = random_lq_problem(rng, nx=4, nu=2)
    x0 = 3.0 * rng.normal(size=model.nx)
    free = model.rollout(x0, dense_lqr(model, cost, x0, N))
    c = rng.normal(size=model.nx)
    # cuts the free optimum at 40 % of its knots (at half, some instances' optimum costs 70x
    # the free one and the multipliers, ~1e5, need more outer solves than the test allows)
    d = float(np.quantile(free[1:] @ c, 0.6))
    expected, lam = constrained_qp(model, cost, x0, N, c, d)
    assume(np.count_nonzero(lam > 1e-9) >= 1)  # the bound binds
    problem = bound_problem(model, cost, x0, N, c, d, cross_knot)
    result = solve_constrained(problem, np.zeros((N, 2)), EXACT, TIGHT)
    scale = 1.0 + np.abs(expected).max()
    # the multiplier method converges linearly; 3e-11 on the constraints gives ~1e-8 in U
    np.testing.assert_allclose(result.ddp.us, expected, atol=1e-7 * scale)
    assert result.feasible and result.violation <= TIGHT.tolerance
    knots = slice(0, N) if cross_knot else slice(1, N + 1)
    # the multipliers, the next solve's warm start, are the QP's to 5e-3 of the largest plus
    # rho times the tolerance: they are lambda + rho g with rho up to 1e9, so the last solve's
    # ~1e-11 in g shows, and adjacent active knots make them ill-conditioned (measured 2.5e-3
    # at seed 42777, where round-off in the last bit of g moves the outer loop's penalty path)
    mult = result.multipliers[knots, 0]
    slack = 5e-3 * lam.max() + result.penalty * TIGHT.tolerance
    np.testing.assert_allclose(mult, lam, atol=slack)
    assert np.all(mult >= 0)


def test_inactive_constraints_change_nothing_bit_for_bit():
    rng = np.random.default_rng(3)
    model, cost = random_lq_problem(rng)
    x0 = rng.normal(size=model.nx)
    us0 = rng.normal(size=(N, model.nu))
    settings_ = DDPSettings(max_iterations=3)
    free = DDP(cost.problem(model, x0, N), settings_).solve(us0)
    far = bound_problem(model, cost, x0, N, np.ones(model.nx), 1e6)
    result = solve_constrained(far, us0, settings_, ALSettings())
    np.testing.assert_array_equal(result.ddp.us, free.us)
    np.testing.assert_array_equal(result.ddp.xs, free.xs)
    assert result.cost == free.cost and result.outer_iterations == 1
    assert not result.multipliers.any() and result.penalty == ALSettings().penalty_initial


def test_the_penalty_terms_gradient_is_that_of_the_total():
    # the augmented cost's first derivatives against central differences of its total, with
    # some constraints active and some multipliers positive
    rng = np.random.default_rng(7)
    model, cost = random_lq_problem(rng, nx=3, nu=2)
    n = 6
    x0, us = rng.normal(size=3), rng.normal(size=(n, 2))
    xs = model.rollout(x0, us)
    c = rng.normal(size=3)
    problem = bound_problem(model, cost, x0, n, c, float(np.median(xs[1:] @ c)), True)
    lam = np.abs(rng.normal(size=(n + 1, 1))) * (rng.random((n + 1, 1)) < 0.5)
    al = PenalizedProblem(problem, lam, 5.0)
    As, Bs = model.linearize_trajectory(xs, us)
    d = al.cost_derivatives(xs, us, As, Bs)
    # the total as a function of the controls; its gradient by the adjoint of the dynamics
    lam_x = d.lx[n]
    grad = np.zeros((n, 2))
    for k in range(n - 1, -1, -1):
        grad[k] = d.lu[k] + Bs[k].T @ lam_x
        lam_x = d.lx[k] + As[k].T @ lam_x
    h = 1e-6
    for k in range(n):
        for j in range(2):
            up, down = us.copy(), us.copy()
            up[k, j] += h
            down[k, j] -= h
            fd = al.cost(al.rollout(up), up) - al.cost(al.rollout(down), down)
            # the penalty is C1 with a kink in its second derivative: central differences
            # are exact to O(h) there, ~1e-6 relative
            assert fd / (2 * h) == pytest.approx(grad[k, j], rel=1e-5, abs=1e-6)


def test_far_knots_are_held_to_their_own_tolerance():
    # the first 8 knots to 1e-6, the rest to 5e-2: the bound binds on both, the outer loop
    # stops once the far knots are within theirs (3 solves here, 6 with every knot at 1e-6)
    rng = np.random.default_rng(0)
    model, cost = random_lq_problem(rng, nx=4, nu=2)
    x0 = 3.0 * rng.normal(size=4)
    free = model.rollout(x0, dense_lqr(model, cost, x0, N))
    c = rng.normal(size=4)
    problem = bound_problem(model, cost, x0, N, c, float(np.quantile(free[1:] @ c, 0.6)))
    g_free = problem.constraints(free, np.zeros((N, 2)))
    assert g_free[:8].max() > 1.0 and g_free[8:].max() > 1.0
    whole = ALSettings(tolerance=1e-6, max_outer=30, inner_decrease=0.0)  # exact inner solves
    near = replace(whole, near_knots=8, far_tolerance=5e-2)
    tight = solve_constrained(problem, np.zeros((N, 2)), EXACT, whole)
    loose = solve_constrained(problem, np.zeros((N, 2)), EXACT, near)
    g = problem.constraints(loose.ddp.xs, loose.ddp.us)
    assert loose.feasible and g[:8].max() <= 1e-6 and g[8:].max() <= 5e-2
    assert loose.outer_iterations < tight.outer_iterations


def test_bad_settings_and_multipliers_are_refused():
    with pytest.raises(ValueError, match="max_outer: must be an integer >= 1"):
        ALSettings(max_outer=0)
    with pytest.raises(ValueError, match="penalty_initial: must be a finite number > 0"):
        ALSettings(penalty_initial=-1.0)
    with pytest.raises(ValueError, match="penalty_max: must be finite and >= penalty_initial"):
        ALSettings(penalty_initial=10.0, penalty_max=1.0)
    with pytest.raises(ValueError, match="tolerance"):
        ALSettings(tolerance=float("nan"))
    with pytest.raises(ValueError, match="near_knots: must be None or an integer >= 1"):
        ALSettings(near_knots=0)
    with pytest.raises(ValueError, match="far_tolerance: must be a finite number > 0"):
        ALSettings(far_tolerance=-1.0)
    with pytest.raises(ValueError, match="inner_decrease: must be a finite number >= 0"):
        ALSettings(inner_decrease=float("inf"))
    rng = np.random.default_rng(0)
    model, cost = random_lq_problem(rng)
    problem = bound_problem(model, cost, np.zeros(model.nx), N, np.ones(model.nx), 1.0)
    args = (problem, np.zeros((N, model.nu)), EXACT, TIGHT)
    with pytest.raises(ValueError, match="multipliers: expected finite entries >= 0"):
        solve_constrained(*args, multipliers=-np.ones((N + 1, 1)))
    with pytest.raises(ValueError, match="multipliers"):
        solve_constrained(*args, multipliers=np.zeros((N, 1)))
    with pytest.raises(ValueError, match="penalty: must be a finite number > 0"):
        solve_constrained(*args, penalty=0.0)
