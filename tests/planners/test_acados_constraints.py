"""acados NMPC's constraints: the rows against the project's kernels, a tightened limit kept, the
obstacle maneuvers' plans clear of what the free plans fly through, the diagnostics, and an
unconstrained task flown bit for bit as before.

The solvers are compiled into a temporary cache (5-20 s each, marked slow); the tests skip,
saying why, without the `acados` extra.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from planners import acados_ocp
from planners.acados_ocp import GuidanceOCP, SolverKey, constraint_names
from planners.command_constraints import CommandLimitConstraints, reachable_speed_limits
from planners.cost import TrackingWeights, tracking_problem
from planners.guidance import SPEED_MARGIN, planned_limits
from planners.obstacle_constraints import LINE_FRACTIONS, VEHICLE_ALLOWANCE, ObstacleConstraints
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv
from slung_env.maneuvers import NO_OBSTACLES
from slung_env.maneuvers.obstacles import LOAD_RADIUS, VEHICLE_RADIUS, Obstacles, Pole, Wall
from slung_env.sim.command_limits import CommandLimits
from slung_env.sim.lumped_drag import LOAD_DRAG
from tests.planners.test_acados import problem as waypoint_problem  # the way-point at 8 s

needs_acados = pytest.mark.skipif(
    not acados_ocp.acados_available(), reason="the acados extra is not installed (.[acados])"
)
N, DT = 120, 0.1
POLE = Pole((10.0, 3.0), 1.5, 60.0, "pole")
RIDGE = Wall((20.0, -10.0), (20.0, 10.0), 1.0, 23.0, "ridge")


@pytest.fixture(scope="module", autouse=True)
def solver_cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(acados_ocp.CACHE_VARIABLE, str(tmp_path_factory.mktemp("acados")))
        yield


def rows_function(key):
    """casadi's h and h_e of `key` as a function of (x, u, parameters)."""
    ca = pytest.importorskip("casadi")
    if key.integrator == "vi":
        x, u, par, dynamics, q, velocity = acados_ocp._vi_model(key.dt, key.alpha)
    else:
        x, u, par, dynamics, q, velocity = acados_ocp._minimal_model()
    par = ca.vertcat(par, ca.SX.sym("c", key.parameter_count - len(acados_ocp.PARAMETERS)))
    h, h_e = acados_ocp._constraint_expressions(key, x, u, par, dynamics, q, velocity)
    return ca.Function("h", [x, u, par], [h, h_e])


def random_state(rng, system, vi):
    """A VI state (q, p) near the obstacles: vehicle 30-40 m up, the load swung off it."""
    xv = np.array([rng.uniform(0, 30), rng.uniform(-8, 8), -rng.uniform(30, 40)])
    q = system.hanging_configuration(xv)
    q[3:5] += rng.normal(0, 3, 2)
    return vi.initial_state(q, rng.normal(0, 2, 6), system.trim_force)


def test_the_rows_are_the_project_constraints_at_random_states():
    # the vi model's rows are DDPGuidance's formulation itself (its step, its velocity map):
    # speed, accelerations (v_1 - v_0) / dt and the obstacle values must agree to round-off;
    # the obstacle rows, one per point and obstacle, are ObstacleConstraints' value as their max
    pytest.importorskip("casadi")
    obstacles = Obstacles((POLE, Pole((25.0, -4.0), 1.0, 20.0, "short"), RIDGE))
    key = SolverKey("vi", N, DT, 0.5, "sqp", 50, True, 2, 1)
    f = rows_function(key)
    names = constraint_names(key)
    assert names[:3] == ("speed", "horizontal_acceleration", "vertical_acceleration")
    assert len(names) == 3 + 5 * 3 and names[3] == "vehicle clearance, pole 0"
    rng = np.random.default_rng(7)
    limits, clearance = np.array([4.0, 3.0, 2.0]), 1.0
    for drag, wind in ((0.0, (0.0, 0.0)), (LOAD_DRAG, (6.0, -3.0))):
        system = SlungLoadPointMass(load_drag=drag, air_velocity=wind)
        vi = MidpointVI(system, DT)
        limit_rows = CommandLimitConstraints(vi, *limits, system.trim_force)
        obstacle_rows = ObstacleConstraints(obstacles, clearance, vi.nx, vi.nu)
        constraints = acados_ocp.constraint_parameters(key, limits, obstacle_rows.margin,
                                                       obstacles.table)  # fmt: skip
        par = np.concatenate([acados_ocp.parameters(system), constraints])
        for _ in range(40):
            q0, p0 = random_state(rng, system, vi)
            u0 = system.trim_force + rng.normal(0, 150, 3)
            xs = np.vstack([np.concatenate([q0, p0]), np.concatenate(vi.step(q0, p0, u0))])
            h, h_e = (np.array(a).ravel() for a in f(xs[0], u0, par))
            g = limit_rows.evaluate(np.vstack([xs[0], xs]), u0[None].repeat(2, 0))
            # speed at knot 0 of the 3-knot trajectory (x0, x0, x1) is -1: take it from knot 1
            np.testing.assert_allclose(h[0], g[1, 0], rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(h[1:3], g[1, 1:], rtol=1e-9, atol=1e-10)
            obstacle = obstacle_rows.evaluate(np.vstack([xs[0], xs[0]]), None)[1]  # (5,)
            np.testing.assert_allclose(h[3:].reshape(5, 3).max(axis=1), obstacle, atol=1e-9)
            np.testing.assert_allclose(h_e, h[[0, *range(3, h.size)]], atol=0)


def test_the_pole_rows_are_the_exact_signed_distance_and_the_wall_rows_the_ridge():
    # points all around (inside, above, beside, on the axis): a pole's row is its margin less
    # the prism's exact signed distance (Obstacles.signed_distance); a wall's is the ridge
    # profile (ObstacleConstraints); the continuous model's rows are the same geometry
    pytest.importorskip("casadi")
    key = SolverKey("rk4", N, DT, 0.5, "rti", 1, False, 1, 1)
    f = rows_function(key)
    table = Obstacles((POLE, RIDGE)).table
    rng = np.random.default_rng(11)
    system = SlungLoadPointMass()
    clearance, length = 0.5, system.cable_length
    ridge = ObstacleConstraints(Obstacles((RIDGE,)), clearance, 12, 3)
    margins = ridge.margin  # the radii plus the clearance
    np.testing.assert_allclose(margins[1:], np.array([LOAD_RADIUS, 0.0, 0.0, 0.0]) + clearance)
    assert margins[0] == pytest.approx(VEHICLE_RADIUS + VEHICLE_ALLOWANCE + clearance)
    constraints = acados_ocp.constraint_parameters(key, None, margins, table)
    par = np.concatenate([acados_ocp.parameters(system), constraints])
    fractions = np.array([0.0, 1.0, *LINE_FRACTIONS])
    for i in range(300):
        xv = np.array([rng.uniform(0, 25), rng.uniform(-6, 8), -rng.uniform(0, 70)])
        if i % 50 == 0:
            xv[:2] = POLE.center  # on the pole's axis
        theta, phi = rng.uniform(-1, 1, 2)
        x = np.concatenate([xv, [theta, phi], rng.normal(0, 2, 5)])
        q, _ = acados_ocp.cartesian(x[None], length)
        h = np.array(f(x, system.trim_force, par)[0]).ravel().reshape(5, 2)
        points = (1 - fractions)[:, None] * q[0, :3] + fractions[:, None] * q[0, 3:]
        np.testing.assert_allclose(h[:, 0], margins - POLE.signed_distance(points), atol=1e-8)
        np.testing.assert_allclose(h[:, 1], ridge.evaluate(np.vstack([q, q]), None)[1],
                                   atol=1e-9)  # fmt: skip


def test_the_rk4_acceleration_is_the_step_erk_takes_and_the_digest_knows_the_constraints():
    # rk4's acceleration row is (v(x_1) - v(x_0)) / dt through one RK4 step, the step acados'
    # ERK (4 stages, 1 step) takes: checked against the step written here in numpy
    ca = pytest.importorskip("casadi")
    key = SolverKey("rk4", N, DT, 0.5, "rti", 1, True, 0, 0)
    f = rows_function(key)
    x, u, par, dynamics, _, _ = acados_ocp._minimal_model()
    xdot = ca.Function("xdot", [x, u, par], [dynamics["f_expl_expr"]])
    system = SlungLoadPointMass(load_drag=LOAD_DRAG, air_velocity=(5.0, 2.0))
    p = acados_ocp.parameters(system)
    limits = np.array([4.0, 3.0, 2.0])
    rng = np.random.default_rng(5)
    for _ in range(20):
        x0 = np.concatenate([[0.0, 0.0, -30.0], rng.uniform(-0.8, 0.8, 2), rng.normal(0, 2, 5)])
        u0 = system.trim_force + rng.normal(0, 150, 3)

        def step(z, u0=u0):
            return np.array(xdot(z, u0, p)).ravel()

        k1 = step(x0)
        k2 = step(x0 + 0.5 * DT * k1)
        k3 = step(x0 + 0.5 * DT * k2)
        k4 = step(x0 + DT * k3)
        x1 = x0 + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        a = (x1[5:8] - x0[5:8]) / DT
        h = np.array(f(x0, u0, np.concatenate([p, limits, np.zeros(5)]))[0]).ravel()
        expected = [x0[5:8] @ x0[5:8] / 16 - 1, (a[0] ** 2 + a[1] ** 2) / 9 - 1, a[2] ** 2 / 4 - 1]
        np.testing.assert_allclose(h, expected, rtol=1e-12, atol=1e-12)
    # solvers of other constraints never share a cache entry; the unconstrained key's digest
    # is the one it had before the constraints existed
    kinds = ((False, 0, 0), (True, 0, 0), (True, 3, 0), (True, 0, 1), (False, 3, 0))
    assert len({SolverKey("rk4", N, DT, 0.5, "rti", 1, *c).digest() for c in kinds}) == 5
    assert SolverKey("rk4", N, DT, 0.5, "rti", 1).parameter_count == len(acados_ocp.PARAMETERS)


def test_the_irk_acceleration_row_is_the_gauss_legendre_step_to_its_order():
    # "irk" takes its acceleration row through the RK4 step, a surrogate of the 2-stage
    # Gauss-Legendre step acados' IRK takes (solved here by Newton): both fourth order, they
    # agree to 2.3e-5 m/s^2 (measured, 400 random states in calm air and 6.7 m/s of wind),
    # 1e-5 of the squared limit, against the 1e-3 the diagnostics allow
    ca = pytest.importorskip("casadi")
    x, u, par, dynamics, _, _ = acados_ocp._minimal_model()
    f = ca.Function("f", [x, u, par], [dynamics["f_expl_expr"]])
    step = acados_ocp._rk4_step(x, u, par, dynamics["f_expl_expr"], DT)
    rk4 = ca.Function("rk4", [x, u, par], [step])
    a = np.array([[0.25, 0.25 - np.sqrt(3) / 6], [0.25 + np.sqrt(3) / 6, 0.25]])
    k = ca.SX.sym("k", 20)
    stages = [x + DT * (a[i, 0] * k[:10] + a[i, 1] * k[10:]) for i in range(2)]
    residual = ca.vertcat(*[k[10 * i : 10 * i + 10] - f(stages[i], u, par) for i in range(2)])
    newton = ca.Function("newton", [k, x, u, par], [residual, ca.jacobian(residual, k)])
    rng = np.random.default_rng(2)
    system = SlungLoadPointMass(load_drag=LOAD_DRAG, air_velocity=(6.0, -3.0))
    p = acados_ocp.parameters(system)
    for _ in range(40):
        x0 = np.concatenate([[0.0, 0.0, -30.0], rng.uniform(-0.6, 0.6, 2), rng.normal(0, 2, 3),
                             rng.normal(0, 0.5, 2)])  # fmt: skip
        u0 = system.trim_force + rng.normal(0, 150, 3)
        kv = np.tile(np.array(f(x0, u0, p)).ravel(), 2)
        for _ in range(20):
            r, J = (np.array(m) for m in newton(kv, x0, u0, p))
            kv = kv - np.linalg.solve(J, r.ravel())
        gauss = x0 + DT * 0.5 * (kv[:10] + kv[10:])
        explicit = np.array(rk4(x0, u0, p)).ravel()
        # [m/s^2]: the accelerations (v_1 - v_0) / dt, 4x the measured 2.3e-5
        np.testing.assert_allclose((explicit - x0)[5:8] / DT, (gauss - x0)[5:8] / DT, atol=1e-4)


@needs_acados
@pytest.mark.slow
def test_a_tightened_limit_the_free_plan_breaks_is_kept():
    # the VI as dynamics, converged SQP: the free plan accelerates at 1.74 m/s^2 and flies at
    # 3.28 m/s; limited to 1.0 m/s^2 and 3.0 m/s (both reachable from the state) the plan keeps
    # them to round-off, no slack used, and its cost is eq. 67 (the slacks' penalty left out)
    system, q, v, q_ref, v_ref = waypoint_problem()
    limits = np.array([3.0, 1.0, 0.3])
    plans = {}
    for constrained in (False, True):
        ocp = GuidanceOCP(SolverKey("vi", N, DT, 0.5, "sqp", 50, constrained))
        ocp.configure(system, TrackingWeights.paper())
        if constrained:
            ocp.set_constraints(limits, None, np.zeros((0, 6)))
        x0 = ocp.initial_state(q, v)
        sol = ocp.solve(x0, np.tile(x0, (N + 1, 1)), np.tile(system.trim_force, (N, 1)), q_ref,
                        v_ref)  # fmt: skip
        assert sol.status == 0
        plans[constrained] = (ocp, sol)
    ocp, free = plans[False]
    g_free = CommandLimitConstraints(ocp, *limits, system.trim_force).evaluate(free.xs, free.us)
    assert g_free[:, 0].max() > 0.1 and g_free[:, 1].max() > 1.0  # 3.28 m/s, 1.74 m/s^2
    ocp, kept = plans[True]
    g = CommandLimitConstraints(ocp, *limits, system.trim_force).evaluate(kept.xs, kept.us)
    assert g.max() < 1e-9 and kept.slack < 1e-9
    assert g[:, 0].max() > -1e-6 and g[:, 1].max() > -1e-6  # both limits bind
    problem = tracking_problem(MidpointVI(system, DT), TrackingWeights.paper(), kept.xs[0],
                               q_ref, v_ref, system.trim_force)  # fmt: skip
    assert problem.cost(kept.xs, kept.us) == pytest.approx(kept.cost, rel=1e-12)
    assert kept.cost > free.cost


def fly(controller, env, until: float, seed: int = 0):
    """Fly `controller` in `env` until time `until` [s]; the task, the last observation and
    info."""
    obs, info = env.reset(seed=seed)
    task = info["task"]
    controller.reset(task, obs, info)
    while float(np.ravel(obs["time"])[0]) < until - 1e-9:
        obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
        assert not (terminated or truncated), info.get("failure")
    return task, obs, info


def planned_clearances(task, plan, cable_length):
    """(N, 3) the exact clearance [m] of the plan's knots 1 .. N beyond their margins: the
    attachment point (less VEHICLE_RADIUS + VEHICLE_ALLOWANCE + clearance), the load (less
    LOAD_RADIUS + clearance), the whole line hook -> load (segment distance, less the
    clearance)."""
    q, _ = acados_ocp.cartesian(plan.xs, cable_length)
    hook, load = q[1:, :3], q[1:, 3:]
    obstacles, c = task.obstacles, task.clearance
    return np.column_stack([
        obstacles.signed_distance(hook) - VEHICLE_RADIUS - VEHICLE_ALLOWANCE - c,
        obstacles.signed_distance(load) - LOAD_RADIUS - c,
        obstacles.segment_distance(hook, load) - c,
    ])  # fmt: skip


@needs_acados
@pytest.mark.slow
@pytest.mark.parametrize(("maneuver", "until"), [("slalom", 8.0), ("waypoint_ridge", 5.0)])
def test_the_plan_keeps_the_clearance_the_free_plan_flies_through(maneuver, until):
    # RTI in closed loop (true state) until the obstacle is inside the horizon, then a few
    # cycles: every plan keeps the points' margins to 1 mm by the project's exact geometry
    # (the poles' signed distance; over the ridge the profile is stricter than the distance),
    # the whole line at least 0.8 m (between the points it may cut a corner), while the free
    # controller, told no obstacle, plans through the obstacle from the same state
    env = SlungLoadEnv(maneuver, observation_mode="true", duration=until + 1.0)
    controller = make_controller("acados-nmpc")
    task, obs, info = fly(controller, env, until)
    free = make_controller("acados-nmpc", command_limits=False)
    free.reset(dataclasses.replace(task, obstacles=NO_OBSTACLES), obs, info)
    for _ in range(5):
        free.act(obs, info)  # RTI: a few iterations on the same state to converge
    length = task.cable_length
    assert planned_clearances(task, free.plan, length).min() < -0.3
    for _ in range(5):
        action = controller.act(obs, info)
        d = controller.diagnostics
        assert d["plan_ok"] and d["plan_constrained"], d
        assert d["plan_limits_ok"] and d["plan_limits_message"] == "", d
        clearance = planned_clearances(task, controller.plan, length)
        assert clearance[:, :2].min() > -1e-3
        assert clearance[:, 2].min() > -0.2
        obs, _, terminated, _, info = env.step(action)
        assert not terminated and info["clearance"] > 0.0


def waypoint_in_flight():
    """acados-nmpc flying the way-point (true state) at 8 s: (controller, task, obs, info)."""
    env = SlungLoadEnv("waypoint", observation_mode="true", duration=9.0)
    controller = make_controller("acados-nmpc")
    return controller, *fly(controller, env, 8.0)


@needs_acados
@pytest.mark.slow
def test_a_speed_cut_below_the_flown_one_is_planned_as_what_the_vehicle_can_slow_to():
    # the way-point in flight at 8 s (1.8 m/s), then the planned speed cut to 0.5 m/s: as
    # DDPGuidance's, knot k's limit becomes what the vehicle can slow to by then
    # (reachable_speed_limits), so speed and acceleration hold together, where a flat 0.5 m/s
    # at knot 1 could not (0.37 m/s a knot at the smaller acceleration limit)
    controller, task, obs, info = waypoint_in_flight()
    d = controller.diagnostics
    assert d["plan_limits_ok"] and not d["plan_constrained"]  # the free plan kept the limits
    slow = dataclasses.replace(task.command_limits, speed=0.5 / SPEED_MARGIN)
    assert isinstance(slow, CommandLimits)
    controller.reset(dataclasses.replace(task, command_limits=slow), obs, info)
    for _ in range(6):  # RTI from the trim: a few iterations on the same state
        controller.act(obs, info)
    d = controller.diagnostics
    assert d["plan_ok"] and d["plan_constrained"] and d["plan_limits_ok"], d
    plan, limits = controller.plan, planned_limits(slow)
    speeds = np.linalg.norm(plan.velocities[:, :3], axis=1)
    reachable = reachable_speed_limits(*limits, DT, speeds[0], N)
    assert speeds[0] > 1.7 and speeds[1] > 1.2 * limits[0]  # beyond the flat limit ...
    assert np.all(speeds[1:] <= reachable * (1 + 1e-3))  # ... within the reachable one
    # the report's constraint is the plan's: knot 1's speed against its reachable limit
    g = CommandLimitConstraints(controller._constrained, np.concatenate([[limits[0]], reachable]),
                                *limits[1:], np.zeros(3)).evaluate(plan.xs, plan.us)  # fmt: skip
    assert g[1:].max() <= 1e-3 and d["plan_limits_violation"] == max(0.0, g[1:].max())


@needs_acados
@pytest.mark.slow
def test_a_limit_that_cannot_hold_is_reported_with_its_knot():
    # the way-point in flight at 8 s, then a pole put 0.5 m beside the load's bounding sphere:
    # the load cannot keep its 1 m clearance by knot 1 (it would move 0.5 m sideways in
    # 0.1 s), nor the vehicle above it its 3 m (radius, allowance, clearance), so the soft
    # constraints give the least violating plan, flown, with the diagnostics naming the worst
    # constraint (measured: the vehicle's, 0.95 m short) and its knot
    controller, task, obs, info = waypoint_in_flight()
    q, _ = acados_ocp.cartesian(controller.plan.xs, task.cable_length)
    load, along = q[1, 3:5], controller.plan.velocities[1, 3:5]
    side = np.array([-along[1], along[0]]) / np.linalg.norm(along)
    radius = 1.5
    centre = load + side * (LOAD_RADIUS + 0.5 + radius)
    pole = Obstacles((Pole(tuple(centre), radius, 60.0, "pole"),))
    controller.reset(dataclasses.replace(task, obstacles=pole), obs, info)
    for _ in range(6):
        controller.act(obs, info)
    d = controller.diagnostics
    assert d["plan_ok"] and d["plan_constrained"] and not d["plan_limits_ok"], d
    assert d["plan_limits_slack"] > 0.1
    match = re.fullmatch(r"(.+) short by ([\d.e+-]+) m at knot (\d+)", d["plan_limits_message"])
    assert match, d["plan_limits_message"]
    assert match[1] in ("vehicle clearance", "load clearance"), d["plan_limits_message"]
    assert 1 <= int(match[3]) <= 3, d["plan_limits_message"]
    assert float(match[2]) == pytest.approx(d["plan_limits_violation"], rel=1e-2)
    assert d["plan_limits_violation"] > 0.1


@needs_acados
@pytest.mark.slow
def test_a_task_whose_limits_are_not_reached_flies_the_unconstrained_plans_bit_for_bit():
    # the kicked hover (true state, 6 s): with the limits on (the default) every cycle's free
    # plan keeps them, so it is flown as it is: the same actions and plans as without them
    env = SlungLoadEnv("hover", observation_mode="true", duration=6.0)
    actions = {}
    for limits in (True, False):
        controller = make_controller("acados-nmpc", command_limits=limits)
        obs, info = env.reset(seed=0)
        controller.reset(info["task"], obs, info)
        flown, done = [], False
        while not done:
            action = controller.act(obs, info)
            if limits:
                d = controller.diagnostics
                assert d["plan_limits_ok"] and not d["plan_constrained"], d
            else:
                assert "plan_limits_ok" not in controller.diagnostics
            flown.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        actions[limits] = np.array(flown)
    np.testing.assert_array_equal(actions[True], actions[False])
