"""The shooting problem: per-knot models against a dense reference, runs of shared models
against knot-by-knot evaluation, the protocols it checks, and its constraint layout."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.ddp import DDP, DDPSettings
from planners.errors import IntegrationError
from planners.problem import RunningModel, ShootingProblem, TerminalModel
from tests.planners.test_augmented_lagrangian import KnotBound, NextKnotBound
from tests.planners.test_ddp import (
    LinearModel,
    QuadraticRunning,
    QuadraticTerminal,
    random_lq_problem,
)


def time_varying_lq(rng, n=12, switch=5, nx=4, nu=2):
    """An LQ problem whose dynamics and cost change at knot `switch`: its models per knot."""
    (m1, c1), (m2, c2) = random_lq_problem(rng, nx, nu), random_lq_problem(rng, nx, nu)
    first, second = RunningModel(m1, QuadraticRunning(c1)), RunningModel(m2, QuadraticRunning(c2))
    models = [first] * switch + [second] * (n - switch)
    return (
        models,
        TerminalModel(QuadraticTerminal(c2)),
        [(m1, c1)] * switch + [(m2, c2)] * (n - switch),
    )


def dense_time_varying_optimum(knots, terminal_cost, x0):
    """The optimal controls of the knot-by-knot LQ problem by one dense solve: the states
    eliminated as x = Phi x0 + Gamma U + offsets, J = 1/2 U'HU + g'U + const."""
    n = len(knots)
    nx, nu = knots[0][0].nx, knots[0][0].nu
    # x_k = P[k] x0 + G[k] U + o[k]
    P, G, o = [np.eye(nx)], [np.zeros((nx, n * nu))], [np.zeros(nx)]
    for k, (m, _) in enumerate(knots):
        Gk = m.A @ G[-1]
        Gk[:, k * nu : (k + 1) * nu] += m.B
        P.append(m.A @ P[-1])
        G.append(Gk)
        o.append(m.A @ o[-1] + m.c)
    H = np.zeros((n * nu, n * nu))
    g = np.zeros(n * nu)
    for k, (_, c) in enumerate(knots):
        Su = np.zeros((nu, n * nu))
        Su[:, k * nu : (k + 1) * nu] = np.eye(nu)
        xa = P[k] @ x0 + o[k]
        H += G[k].T @ c.Q @ G[k] + Su.T @ c.R @ Su + Su.T @ c.N @ G[k] + G[k].T @ c.N.T @ Su
        g += G[k].T @ (c.Q @ xa + c.q) + Su.T @ (c.N @ xa + c.r)
    xa = P[n] @ x0 + o[n]
    H += G[n].T @ terminal_cost.Qf @ G[n]
    g += G[n].T @ (terminal_cost.Qf @ xa + terminal_cost.qf)
    return np.linalg.solve(H, -g).reshape(n, nu)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), switch=st.integers(1, 11))
def test_per_knot_models_land_on_the_dense_lq_solution(seed, switch):
    # dynamics and cost that change mid-horizon: one DDP iteration is the exact optimum
    rng = np.random.default_rng(seed)
    models, terminal, knots = time_varying_lq(rng, switch=switch)
    x0 = rng.normal(size=4)
    problem = ShootingProblem(x0, models, terminal)
    result = DDP(problem, DDPSettings(max_iterations=1)).solve(rng.normal(size=(12, 2)))
    expected = dense_time_varying_optimum(knots, terminal.cost.c, x0)
    # round-off: the condensed Hessian's condition is ~1e4
    np.testing.assert_allclose(result.us, expected, atol=1e-8 * (1 + np.abs(expected).max()))
    # the rollout is the knot-by-knot composition of the two models
    xs = [x0]
    for (m, _), u in zip(knots, result.us, strict=True):
        xs.append(m.A @ xs[-1] + m.B @ u + m.c)
    np.testing.assert_allclose(result.xs, np.array(xs), rtol=0, atol=1e-12)


def test_runs_of_shared_models_equal_knot_by_knot_evaluation():
    # the same problem with one model object per knot (12 runs) and with shared ones (2 runs)
    rng = np.random.default_rng(1)
    models, terminal, _ = time_varying_lq(rng)
    apart = [RunningModel(m.dynamics, m.cost) for m in models]  # equal, not identical
    x0, us = rng.normal(size=4), rng.normal(size=(12, 2))
    shared, each = ShootingProblem(x0, models, terminal), ShootingProblem(x0, apart, terminal)
    xs = shared.rollout(us)
    np.testing.assert_array_equal(each.rollout(us), xs)
    assert each.cost(xs, us) == pytest.approx(shared.cost(xs, us), rel=1e-14)
    for a, b in zip(shared.linearize(xs, us), each.linearize(xs, us), strict=True):
        np.testing.assert_array_equal(a, b)
    da, db = shared.cost_derivatives(xs, us), each.cost_derivatives(xs, us)
    for name in ("lx", "lu", "lxx", "luu", "lux"):
        np.testing.assert_allclose(getattr(da, name), getattr(db, name), rtol=1e-14)


class FailingModel(LinearModel):
    """A linear model whose rollout fails at its local step `at`."""

    def __init__(self, A, B, at):
        super().__init__(A, B)
        self.at = at

    def rollout(self, x0, us):
        if len(us) > self.at:
            raise IntegrationError("test failure", knot=self.at)
        return super().rollout(x0, us)


def test_a_failed_step_names_the_problems_knot():
    rng = np.random.default_rng(2)
    models, terminal, knots = time_varying_lq(rng, switch=5)
    m2 = knots[-1][0]
    failing = RunningModel(FailingModel(m2.A, m2.B, at=2), models[-1].cost)
    problem = ShootingProblem(np.zeros(4), models[:5] + [failing] * 7, terminal)
    with pytest.raises(IntegrationError) as err:
        problem.rollout(np.zeros((12, 2)))
    assert err.value.knot == 7 and "step 7" in str(err.value)


class NoLinearization:
    nx, nu = 4, 2

    def rollout(self, x0, us):
        return np.zeros((len(us) + 1, 4))


def test_the_protocols_are_checked_with_the_member_named():
    rng = np.random.default_rng(3)
    models, terminal, _ = time_varying_lq(rng)
    cost = models[0].cost
    with pytest.raises(ValueError, match=r"running_models\[0\]\.dynamics: .*lacks "
                                         r"linearize_trajectory"):  # fmt: skip
        ShootingProblem(np.zeros(4), [RunningModel(NoLinearization(), cost)] * 3, terminal)
    with pytest.raises(ValueError, match=r"terminal_model\.cost: a NoLinearization is not a "
                                         r"TerminalCost.*lacks derivatives, value"):  # fmt: skip
        ShootingProblem(np.zeros(4), models, TerminalModel(NoLinearization()))
    with pytest.raises(ValueError, match=r"running_models\[3\]: expected a RunningModel"):
        ShootingProblem(np.zeros(4), [*models[:3], models[0].dynamics, *models[4:]], terminal)
    with pytest.raises(ValueError, match="x0"):
        ShootingProblem(np.zeros(3), models, terminal)
    with pytest.raises(ValueError, match=r"reference\['q'\]: expected 13 \(knots\) or 12"):
        ShootingProblem(np.zeros(4), models, terminal, {"q": np.zeros((11, 6))})
    with pytest.raises(ValueError, match=r"problem: a tuple is not a Problem.*lacks cost"):
        DDP((), DDPSettings())
    problem = ShootingProblem(np.zeros(4), models, terminal)
    with pytest.raises(ValueError, match="closed-loop line search needs rollout_feedback"):
        DDP(problem, DDPSettings(line_search="closed_loop"))

    class Unitless(KnotBound):
        units = ()

    unitless = RunningModel(models[0].dynamics, cost, Unitless(np.ones(4), 1.0, 2))
    with pytest.raises(ValueError, match="1 names but 0 units"):
        ShootingProblem(np.zeros(4), [unitless] * 3, terminal)


def test_the_constraint_columns_are_the_union_of_the_models_sets():
    rng = np.random.default_rng(4)
    models, terminal, _ = time_varying_lq(rng, n=6, switch=3)
    dynamics, cost = models[0].dynamics, models[0].cost
    here, next_ = KnotBound(np.ones(4), 0.5, 2), NextKnotBound(np.ones(4), 0.5, 2)
    knot_models = [RunningModel(dynamics, cost, next_)] + [RunningModel(dynamics, cost, here)] * 5
    problem = ShootingProblem(np.zeros(4), knot_models, TerminalModel(terminal.cost, here))
    # the widest set first (a tie: in knot order), then the others' new names
    assert problem.constraint_names == ("next-knot bound", "bound")
    us = rng.normal(size=(6, 2))
    xs = problem.rollout(us)
    g = problem.constraints(xs, us)
    np.testing.assert_allclose(g[0], [xs[1].sum() - 0.5, -1.0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(g[1:, 0], -1.0)
    np.testing.assert_allclose(g[1:, 1], xs[1:].sum(axis=1) - 0.5, rtol=0, atol=1e-15)  # round-off
    As, Bs = problem.linearize(xs, us)
    gx, gu = problem.constraint_jacobians(xs, us, As, Bs, np.array([0, 3, 6]), np.array([0, 1, 1]))
    np.testing.assert_allclose(gx, [np.ones(4) @ As[0], np.ones(4), np.ones(4)])
    np.testing.assert_allclose(gu, [np.ones(4) @ Bs[0], np.zeros(2), np.zeros(2)])

    class Metres(KnotBound):
        units = ("m",)

    with pytest.raises(ValueError, match="'bound' comes in two units"):
        ShootingProblem(np.zeros(4), [RunningModel(dynamics, cost, here)] * 6,
                        TerminalModel(terminal.cost, Metres(np.ones(4), 0.5, 2)))  # fmt: skip
