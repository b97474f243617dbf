"""Box-DDP: the controls' box inside the solver, checked against the QP of LQ problems.

The reference is exact: for linear dynamics and a quadratic cost the controls' problem is a
strictly convex QP in U = (u_0 .. u_{N-1}), 1/2 U'HU + g'U with H = L L', solved with its
box by bounded-variable least squares (scipy's BVLS, an active-set method that terminates
at the KKT point) on ||L'U + L^-1 g||.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from planners.ddp import DDP, DDPSettings, box_qp
from tests.planners.test_ddp import condensed_lq, dense_lqr, random_lq_problem


def boxed_optimum(H, g, lower, upper):
    L = np.linalg.cholesky(0.5 * (H + H.T))
    b = -scipy.linalg.solve_triangular(L, g, lower=True)
    return lsq_linear(L.T, b, bounds=(lower, upper), method="bvls", tol=1e-15).x


def kkt_residual(H, g, U, lower, upper):
    """The largest violation of the box QP's first-order conditions at U."""
    grad = H @ U + g
    at_low, at_high = U <= lower + 1e-12, U >= upper - 1e-12
    free = ~(at_low | at_high)
    worst = np.max(np.abs(grad[free])) if free.any() else 0.0
    worst = max(worst, np.max(-grad[at_low], initial=0.0), np.max(grad[at_high], initial=0.0))
    return max(worst, np.max(lower - U, initial=0.0), np.max(U - upper, initial=0.0))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_box_ddp_lands_on_the_qp_solution_with_active_bounds(seed):
    rng = np.random.default_rng(seed)
    model, cost = random_lq_problem(rng, nx=4, nu=2)
    n = 20
    x0 = 3.0 * rng.normal(size=model.nx)
    free_optimum = dense_lqr(model, cost, x0, n)
    # bounds that cut the unconstrained optimum: the 30-70 % quantiles of its controls
    lower = np.quantile(free_optimum, 0.3, axis=0)
    upper = np.quantile(free_optimum, 0.7, axis=0)
    H, g = condensed_lq(model, cost, x0, n)
    expected = boxed_optimum(H, g, np.tile(lower, n), np.tile(upper, n)).reshape(n, 2)
    active = np.mean((expected <= lower + 1e-9) | (expected >= upper - 1e-9))
    assert active > 0.2  # the bounds bind: this is a constrained problem
    ddp = DDP(cost.problem(model, x0, n),
              DDPSettings(max_iterations=50, min_expected_decrease=1e-14),
              control_bounds=(lower, upper))  # fmt: skip
    result = ddp.solve(rng.normal(size=(n, 2)))
    scale = 1.0 + np.abs(expected).max()
    # round-off: the QP's Hessian has condition ~1e4, so the two solutions agree to ~1e-10
    np.testing.assert_allclose(result.us, expected, rtol=0, atol=1e-8 * scale)
    assert kkt_residual(H, g, result.us.ravel(), np.tile(lower, n), np.tile(upper, n)) < 1e-7 * (
        1 + np.abs(g).max()
    )
    assert np.all(result.us >= lower) and np.all(result.us <= upper)  # exactly feasible
    assert np.all(np.diff(result.costs) <= 1e-9 * abs(result.costs[0]))  # monotone


def test_bounds_that_do_not_bind_change_nothing():
    rng = np.random.default_rng(3)
    model, cost = random_lq_problem(rng)
    x0, us0 = rng.normal(size=model.nx), rng.normal(size=(30, model.nu))
    problem = cost.problem(model, x0, 30)
    free = DDP(problem, DDPSettings(max_iterations=1)).solve(us0)
    wide = np.full(model.nu, 1e6)
    boxed = DDP(problem, DDPSettings(max_iterations=1), control_bounds=(-wide, wide))
    result = boxed.solve(us0)
    np.testing.assert_allclose(result.us, free.us, rtol=0, atol=1e-10)
    np.testing.assert_allclose(result.K, free.K, rtol=0, atol=1e-10)


def test_per_knot_bounds_and_feedback_only_on_free_entries():
    rng = np.random.default_rng(5)
    model, cost = random_lq_problem(rng, nx=4, nu=2)
    n = 10
    x0 = 3.0 * rng.normal(size=model.nx)
    lower = np.full((n, 2), -np.inf)
    upper = np.full((n, 2), np.inf)
    lower[:, 0] = upper[:, 0] = 0.25  # the first input pinned at 0.25
    ddp = DDP(cost.problem(model, x0, n),
              DDPSettings(max_iterations=30, min_expected_decrease=1e-14),
              control_bounds=(lower, upper))  # fmt: skip
    result = ddp.solve(np.zeros((n, 2)))
    np.testing.assert_array_equal(result.us[:, 0], 0.25)
    np.testing.assert_array_equal(result.K[:, 0, :], 0.0)  # no feedback on a held input
    H, g = condensed_lq(model, cost, x0, n)
    # BVLS needs lower < upper: the pinned input's reference box is 1e-13 wide
    expected = boxed_optimum(H, g, lower.ravel(), upper.ravel() + 1e-13).reshape(n, 2)
    np.testing.assert_allclose(result.us, expected, rtol=0, atol=1e-8)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 6))
def test_box_qp_meets_the_kkt_conditions(seed, n):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = 3.0 * rng.normal(size=n)
    lower = -rng.uniform(0.0, 1.0, size=n)
    upper = rng.uniform(0.0, 1.0, size=n)
    x = rng.normal(size=n)
    free = np.empty(n, dtype=np.bool_)
    L = np.empty((n, n))
    assert box_qp(H, g, lower, upper, x, free, L) == 0
    np.testing.assert_allclose(x, boxed_optimum(H, g, lower, upper), rtol=0, atol=1e-9)
    assert kkt_residual(H, g, x, lower, upper) < 1e-9 * (1 + np.abs(g).max())


@pytest.mark.parametrize(
    "bounds, words",
    [
        ((np.ones(2), np.zeros(2)), "lower must be <= upper"),
        ((np.zeros(3), np.ones(3)), "shape (2,)"),
        ((np.array([np.nan, 0.0]), np.ones(2)), "NaN"),
    ],
)
def test_bad_bounds_are_refused(bounds, words):
    model, cost = random_lq_problem(np.random.default_rng(0), nx=4, nu=2)
    problem = cost.problem(model, np.zeros(4), 5)
    with pytest.raises(ValueError, match="control_bounds"):
        try:
            DDP(problem, DDPSettings(), control_bounds=bounds)
        except ValueError as err:
            assert words in str(err)
            raise
    with pytest.raises(ValueError, match="open_loop"):
        DDP(
            problem,
            DDPSettings(line_search="closed_loop"),
            control_bounds=(-1.0 * np.ones(2), np.ones(2)),
        )
