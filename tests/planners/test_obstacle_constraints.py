"""The obstacles as plan constraints: values and Jacobians against the geometry and central
differences, the constraint stack, and a plan that keeps its clearance where the free plan
goes through."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planners.augmented_lagrangian import ALSettings, ConstraintStack, solve_constrained
from planners.command_constraints import CommandLimitConstraints
from planners.cost import TrackingWeights, tracking_problem
from planners.ddp import DDP, DDPSettings
from planners.numdiff import central_jacobian
from planners.obstacle_constraints import (
    FLANK_ROUNDING,
    LINE_FRACTIONS,
    VEHICLE_ALLOWANCE,
    ObstacleConstraints,
)
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.maneuvers.obstacles import (
    LOAD_RADIUS,
    VEHICLE_RADIUS,
    Obstacles,
    Pole,
    Wall,
    body_clearance,
)

SYSTEM = SlungLoadPointMass()
MODEL = MidpointVI(SYSTEM, 0.1)
POLE = Pole((10.0, 3.0), 1.5, 60.0, "pole")
RIDGE = Wall((20.0, -10.0), (20.0, 10.0), 1.0, 23.0, "ridge")
OBSTACLES = Obstacles((POLE, RIDGE))


def _ridge_profile(p, margin, eps=FLANK_ROUNDING):
    """The module docstring's wall constraint written out for this ridge (a north-facing
    segment at north 20 m, east -10..10 m): required altitude minus the point's."""
    s = np.hypot(p[0] - 20.0, p[1] - np.clip(p[1], -10.0, 10.0))
    x = s - 0.5 - margin
    required = 23.0 + margin + eps * np.log(2.0) - eps * np.log1p(np.exp(x / eps))
    return required - (-p[2])


def _states(rng, n):
    """(n+1, 12) VI states: the vehicle near the obstacles at 30-40 m, the load hanging off it."""
    xs = np.zeros((n + 1, MODEL.nx))
    for k in range(n + 1):
        xv = np.array([rng.uniform(0, 30), rng.uniform(-8, 8), -rng.uniform(30, 40)])
        q = SYSTEM.hanging_configuration(xv)
        q[3:5] += rng.normal(0, 3, 2)
        xs[k] = np.concatenate(MODEL.initial_state(q, rng.normal(0, 1, 6), SYSTEM.trim_force))
    return xs


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), clearance=st.floats(0.0, 3.0))
def test_values_are_the_geometry_and_jacobians_central_differences(seed, clearance):
    rng = np.random.default_rng(seed)
    n = 4
    xs, us = _states(rng, n), np.tile(SYSTEM.trim_force, (n, 1))
    c = ObstacleConstraints(OBSTACLES, clearance, MODEL.nx, MODEL.nu)
    g = c.evaluate(xs, us)
    for k in range(n + 1):
        xv, xl = xs[k, :3], xs[k, 3:6]
        points = [xv, xl, *((1 - f) * xv + f * xl for f in LINE_FRACTIONS)]
        radii = [VEHICLE_RADIUS + VEHICLE_ALLOWANCE, LOAD_RADIUS, 0.0, 0.0, 0.0]
        expected = [
            max(r + clearance - POLE.signed_distance(p), _ridge_profile(p, r + clearance))
            for p, r in zip(points, radii, strict=True)
        ]
        np.testing.assert_allclose(g[k], expected, rtol=0, atol=1e-12)
    knots, which = np.divmod(np.arange((n + 1) * c.size), c.size)
    gx, gu = c.jacobians(xs, us, None, None, knots, which)
    assert not gu.any()
    for k in range(n + 1):
        # central differences are exact to round-off away from the distance's kinks (the
        # nearest obstacle or face changing within the step)
        def at(x, k=k):
            trial = xs.copy()
            trial[k] = x
            return c.evaluate(trial, us)[k]

        fd = central_jacobian(at, xs[k])
        rows = gx[knots == k]
        kink = np.abs(rows - fd).max(axis=1) > 1e-6
        assume(kink.sum() <= 1)  # a point on a kink is rare; the others must agree
        np.testing.assert_allclose(rows[~kink], fd[~kink], atol=1e-6)


def test_the_stack_puts_sets_side_by_side():
    rng = np.random.default_rng(2)
    n = 5
    xs = _states(rng, n)
    us = SYSTEM.trim_force + rng.normal(0, 30, (n, 3))
    limits = CommandLimitConstraints(MODEL, 2.0, 1.0, 0.5, SYSTEM.trim_force)
    obstacles = ObstacleConstraints(OBSTACLES, 1.0, MODEL.nx, MODEL.nu)
    stack = ConstraintStack(limits, obstacles)
    assert stack.size == 8 and stack.names == limits.names + obstacles.names
    g = stack.evaluate(xs, us)
    np.testing.assert_array_equal(
        g, np.hstack([limits.evaluate(xs, us), obstacles.evaluate(xs, us)])
    )
    As, Bs = MODEL.linearize_trajectory(xs, us)
    knots = np.array([1, 2, 3, 4, 2])
    which = np.array([0, 1, 3, 7, 5])
    gx, gu = stack.jacobians(xs, us, As, Bs, knots, which)
    lx, lu = limits.jacobians(xs, us, As, Bs, knots[:2], which[:2])
    ox, ou = obstacles.jacobians(xs, us, As, Bs, knots[2:], which[2:] - 3)
    np.testing.assert_array_equal(gx, np.vstack([lx, ox]))
    np.testing.assert_array_equal(gu, np.vstack([lu, ou]))


def test_the_load_allowance_widens_the_loads_margin_only():
    # the load's column keeps the allowance more: exactly at a pole (margin - distance), at
    # least that at a wall (its profile rises with the margin and widens with it); the
    # vehicle's and the line's columns are unchanged; the guidance passes its keyword on
    rng = np.random.default_rng(4)
    xs = _states(rng, 6)
    plain = ObstacleConstraints(OBSTACLES, 1.0, MODEL.nx, MODEL.nu)
    wide = ObstacleConstraints(OBSTACLES, 1.0, MODEL.nx, MODEL.nu, load_allowance=0.2)
    g0, g1 = plain.evaluate(xs, None), wide.evaluate(xs, None)
    np.testing.assert_array_equal(np.delete(g1, 1, axis=1), np.delete(g0, 1, axis=1))
    assert np.all(g1[:, 1] >= g0[:, 1] + 0.2 - 1e-12)
    pole = ObstacleConstraints(Obstacles((POLE,)), 1.0, MODEL.nx, MODEL.nu, load_allowance=0.2)
    np.testing.assert_allclose(
        pole.evaluate(xs, None)[:, 1],
        ObstacleConstraints(Obstacles((POLE,)), 1.0, MODEL.nx, MODEL.nu).evaluate(xs, None)[:, 1]
        + 0.2,
        rtol=0,
        atol=1e-12,
    )
    assert wide.margin[1] == pytest.approx(plain.margin[1] + 0.2, abs=1e-15)
    from planners.guidance import VIDDPGuidance
    from slung_env.env import SlungLoadEnv

    env = SlungLoadEnv("slalom", observation_mode="true")
    obs, info = env.reset(seed=0)
    guidance = VIDDPGuidance(load_allowance=0.2)
    guidance.reset(info["task"], obs, info)
    assert guidance._obstacles.margin[1] == pytest.approx(LOAD_RADIUS + 0.2 + 1.0)
    with pytest.raises(ValueError, match=r"load_allowance: must lie in \[0.0, 1.0\]"):
        VIDDPGuidance(load_allowance=-0.1)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="clearance: must be a finite number >= 0"):
        ObstacleConstraints(OBSTACLES, -1.0, 12, 3)
    with pytest.raises(ValueError, match="load_allowance: must be a finite number >= 0"):
        ObstacleConstraints(OBSTACLES, 1.0, 12, 3, load_allowance=float("nan"))
    with pytest.raises(ValueError, match="obstacles: expected an Obstacles"):
        ObstacleConstraints((OBSTACLES,), 1.0, 12, 3)


def test_the_plan_goes_around_a_pole_the_free_plan_goes_through():
    # hover 4 m south of a pole's face, the reference on the far side: the free plan flies
    # straight through; the constrained one keeps every point 1 m clear
    pole = Obstacles((Pole((0.0, 0.0), 1.5, 60.0, "pole"),))
    n = 120
    start = SYSTEM.hanging_configuration([-8.0, 0.3, -34.0])
    goal = SYSTEM.hanging_configuration([8.0, 0.0, -34.0])
    x0 = np.concatenate(MODEL.initial_state(start, np.zeros(6), SYSTEM.trim_force))
    constraints = ObstacleConstraints(pole, 1.0, MODEL.nx, MODEL.nu)
    problem = partial(
        tracking_problem, MODEL, TrackingWeights.paper(), x0, np.tile(goal, (n + 1, 1)),
        np.zeros((n + 1, 6)), SYSTEM.trim_force,
    )  # fmt: skip
    us0 = np.tile(SYSTEM.trim_force, (n, 1))
    settings_ = DDPSettings(max_iterations=30)
    free = DDP(problem(), settings_).solve(us0)
    assert constraints.evaluate(free.xs, free.us).max() > 1.0  # the free plan hits the pole
    # knots 1 .. N keep the clearance (knot 0 is the given state)
    result = solve_constrained(
        problem((None, constraints, constraints)), us0, settings_, ALSettings(max_outer=10)
    )
    assert result.feasible and result.violation <= 1e-3  # 1 mm of the 1 m clearance
    xs = result.ddp.xs
    whole_line = pole.segment_distance(xs[1:, :3], xs[1:, 3:6])
    assert whole_line.min() > 0.9  # between its points the line keeps 90 % of the clearance
    # the detour costs: the constrained plan is dearer than the free one, and still arrives
    assert result.cost > free.cost
    # (within 1.5 m at the horizon's end: the vehicle keeps 3 m from the face, its allowance
    # included, measured 1.006 m)
    assert np.linalg.norm(xs[-1, 3:5] - goal[3:5]) < 1.5
    # the inner solves' relative stop (ALSettings.inner_decrease, 1e-4 of the cost): without
    # it 109 DDP iterations instead of 44 for a plan 1.1e-4 cheaper. The tail it cuts shrinks
    # about 2x an iteration, each step taking about -D / 2, so it sums to about the -D it
    # stopped at: within 2x the fraction
    exact = solve_constrained(
        problem((None, constraints, constraints)), us0, settings_,
        ALSettings(max_outer=10, inner_decrease=0.0),
    )  # fmt: skip
    assert exact.feasible and exact.inner_iterations > 2 * result.inner_iterations
    fraction = ALSettings().inner_decrease
    assert exact.cost <= result.cost <= (1 + 2 * fraction) * exact.cost


def test_the_guidance_flies_the_slalom_keeping_its_clearance():
    # VI-DDP on the guidance model (true state) past the slalom's three poles: the plans keep
    # the clearance, and with the multipliers carried from cycle to cycle and the far knots
    # held to 3 cm (HELD_AHEAD) one outer solve is enough in most cycles where an obstacle is
    # active (the count does not depend on the machine's speed)
    from collections import Counter

    from planners.guidance import VIDDPGuidance
    from planners.model_loop import run_on_model
    from slung_env.maneuvers import make_maneuver

    maneuver = make_maneuver("slalom")
    guidance = VIDDPGuidance()
    outer, active, solve = [], [], guidance._solve

    def solve_and_count(t, q, v):
        plan, report = solve(t, q, v)
        outer.append(report.diagnostics["plan_limits_outer"])
        active.append(plan.multipliers[:, 3:].any())  # an obstacle's multiplier (after 3 limits)
        return plan, report

    guidance._solve = solve_and_count
    trace = run_on_model(guidance, maneuver, duration=25.0)
    # measured: 171 of 226 active cycles need one outer solve (142 with the inner solves run
    # to the absolute 1e-6; with the whole horizon held to 1 mm, 43 of 250 cycles did)
    counts = Counter(o for o, a in zip(outer, active, strict=True) if a)
    assert sum(counts.values()) > 150  # the poles are in the plans most of the flight
    assert counts[1] > 0.5 * sum(counts.values())
    # the flown clearance (the model's vehicle point as the hook) keeps the 1 m to 1 mm
    clearance = [
        body_clearance(maneuver.obstacles, q[:3], q[:3], q[3:]).clearance for q in trace.q
    ]
    assert min(clearance) >= 1.0 - 1e-3
