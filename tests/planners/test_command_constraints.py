"""The command limits as plan constraints: their Jacobians against central differences, and
VI-DDP planning inside limits that its unconstrained plan breaks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.command_constraints import (
    CONSTRAINT_NAMES,
    CommandLimitConstraints,
    command_limit_sets,
    reachable_speed_limits,
)
from planners.cost import TrackingWeights, tracking_problem
from planners.euler import EulerDiscretization
from planners.guidance import LIMIT_MARGIN, VIDDPGuidance
from planners.numdiff import central_jacobian
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.env import SlungLoadEnv
from slung_env.sim.flight_controller import FlightControllerParams
from slung_env.sim.world import WorldParams

LIMITS = (2.0, 0.8, 0.5)  # [m/s, m/s^2, m/s^2]: low, so random plans reach them


def _trajectory(rng, model, n=5):
    system = model.system
    q = system.hanging_configuration([0.0, 0.0, -34.0])
    q[3:5] += rng.normal(0.0, 3.0, 2)
    v = rng.normal(0.0, 1.5, 6)
    us = system.trim_force + rng.normal(0.0, 60.0, (n, 3))
    x0 = np.concatenate(model.initial_state(q, v, us[0]))
    return model.rollout(x0, us), us


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    discretization=st.sampled_from(["vi", "euler"]),
    wind=st.floats(0.0, 12.0),
    measured_speed=st.one_of(st.none(), st.floats(0.0, 4.0)),
)
def test_the_jacobians_are_central_differences_through_the_dynamics(
    seed, discretization, wind, measured_speed
):
    rng = np.random.default_rng(seed)
    system = SlungLoadPointMass(air_velocity=(wind, -0.5 * wind))
    model = MidpointVI(system, 0.1) if discretization == "vi" else EulerDiscretization(system, 0.1)
    xs, us = _trajectory(rng, model)
    n, trim = len(us), system.trim_force
    # the guidance's layout: knot 0 the accelerations, knots 1 .. N-1 all, knot N the speed
    sets = command_limit_sets(model, *LIMITS, trim, measured_speed, n)
    speeds = np.full(n, LIMITS[0]) if measured_speed is None else sets[1].speeds
    zeros = np.zeros((n + 1, 6))
    problem = tracking_problem(model, TrackingWeights.paper(), xs[0], zeros, zeros, trim, sets)
    assert problem.constraint_names == CONSTRAINT_NAMES
    As, Bs = model.linearize_trajectory(xs, us)
    g = problem.constraints(xs, us)
    m = problem.constraint_size
    knots, which = np.divmod(np.arange((n + 1) * m), m)
    gx, gu = problem.constraint_jacobians(xs, us, As, Bs, knots, which)
    gx, gu = gx.reshape(n + 1, m, -1), gu.reshape(n + 1, m, -1)
    nq = model.nq

    def knot(k):
        """g[k] as a function of (x_k, u_k), x_{k+1} from the dynamics."""

        def at(z):
            x, u = z[: model.nx], z[model.nx :]
            trial, controls = xs.copy(), us.copy()
            trial[k] = x
            if k < n:
                controls[k] = u
                trial[k + 1] = np.concatenate(model.step(x[:nq], x[nq:], u))
            return problem.constraints(trial, controls)[k]

        return at

    for k in range(n + 1):
        z = np.concatenate([xs[k], us[min(k, n - 1)]])
        fd = central_jacobian(knot(k), z)
        # central differences at h ~ 1e-6 relative: truncation and round-off ~1e-7 of the
        # entries' scale
        scale = 1.0 + np.abs(fd).max()
        np.testing.assert_allclose(gx[k], fd[:, : model.nx], atol=1e-6 * scale)
        np.testing.assert_allclose(gu[k], fd[:, model.nx :], atol=1e-6 * scale)  # 0 at knot N
    # the entries a knot's model has not: the measured speed at knot 0, no acceleration at N
    assert g[0, 0] == -1.0 and np.all(g[n, 1:] == -1.0)
    assert not gx[0, 0].any() and not gx[n, 1:].any()
    # one set on a window: a row per knot, the last without its accelerations
    window = CommandLimitConstraints(model, speeds[1:], *LIMITS[1:], trim)
    window = window.evaluate(xs[2:], us[2:])
    np.testing.assert_array_equal(window[:-1], g[2:n])
    assert window[-1, 0] == g[n, 0] and np.all(window[-1, 1:] == -1.0)
    # the compiled values equal the module docstring's formulas written out
    vs, _ = model.velocity_trajectory(xs, system.trim_force, jacobian=False)
    v, a = vs[:, :3], np.diff(vs[:, :3], axis=0) / model.dt
    np.testing.assert_allclose(g[1:, 0], (v[1:] ** 2).sum(1) / speeds**2 - 1, rtol=1e-14)
    np.testing.assert_allclose(g[:n, 1], (a[:, :2] ** 2).sum(1) / LIMITS[1] ** 2 - 1, rtol=1e-12)
    np.testing.assert_allclose(g[:n, 2], a[:, 2] ** 2 / LIMITS[2] ** 2 - 1, rtol=1e-12)


def test_the_speed_limit_is_what_the_vehicle_can_slow_to():
    # from 3 m/s over a 2 m/s limit at 0.5 m/s^2 (the smaller acceleration limit): 2.95, 2.9,
    # ... m/s until the limit holds
    limits = reachable_speed_limits(2.0, 0.8, 0.5, 0.1, 3.0, 30)
    np.testing.assert_allclose(limits[:3], [2.95, 2.9, 2.85])
    assert np.all(limits[20:] == 2.0) and np.all(np.diff(limits) <= 0)
    # below the limit, the limit
    assert np.all(reachable_speed_limits(2.0, 0.8, 0.5, 0.1, 1.0, 30) == 2.0)


def test_the_limits_message_names_the_constraint_the_amount_and_the_knot():
    from planners.guidance import limits_message

    assert limits_message("speed", "of the squared limit", 0.0016, 1) == (
        "speed above its limit by 0.16 % (of the squared limit) at knot 1"
    )
    assert limits_message("vehicle clearance", "m", 0.0421, 57, 0.03) == (
        "vehicle clearance short by 0.0421 m at knot 57 (held to 0.03)"
    )


def test_bad_limits_are_refused():
    model = MidpointVI(SlungLoadPointMass(), 0.1)
    with pytest.raises(ValueError, match="horizontal_acceleration: must be"):
        CommandLimitConstraints(model, 5.0, -1.0, 3.0, model.system.trim_force)
    with pytest.raises(ValueError, match=r"speed: 3 limits for a window of 6 knots"):
        xs, us = _trajectory(np.random.default_rng(0), model)
        CommandLimitConstraints(model, [5.0] * 3, 4.0, 3.0, model.system.trim_force).evaluate(
            xs, us
        )
    with pytest.raises(ValueError, match="speed: must be a finite number > 0"):
        CommandLimitConstraints(model, [5.0, -1.0], 4.0, 3.0, model.system.trim_force)
    with pytest.raises(ValueError, match="entries: must be some of"):
        CommandLimitConstraints(model, 5.0, 4.0, 3.0, model.system.trim_force, entries=("tilt",))
    with pytest.raises(ValueError, match="command_limits: must be a bool"):
        VIDDPGuidance(command_limits="yes")


def _fly(command_limits, steps=200):
    """VI-DDP on the way-point with a flight controller limited to 3 m/s and 0.59 m/s^2
    horizontally: the 10 ft/s (3.05 m/s) reference itself is beyond the speed limit."""
    world = WorldParams(controller=FlightControllerParams(max_tilt=0.06, max_speed=3.0))
    env = SlungLoadEnv("waypoint", observation_mode="true", world=world, duration=steps * 0.1)
    controller = VIDDPGuidance(command_limits=command_limits)
    obs, info = env.reset(seed=1000)
    controller.reset(info["task"], obs, info)
    limits = info["task"].command_limits
    worst, saturated, flagged, plans = 0.0, 0, [], []
    for _ in range(steps):
        action = controller.act(obs, info)
        d = controller.diagnostics
        plan = controller.plan
        v = plan.velocities[:, :3]
        a = np.diff(v, axis=0) / plan.dt
        excess = max(
            np.linalg.norm(v[1:], axis=1).max() / limits.speed,
            np.linalg.norm(a[:, :2], axis=1).max() / limits.horizontal_acceleration,
            np.abs(a[:, 2]).max() / limits.vertical_acceleration,
        )
        if d.get("plan_limits_ok", True):
            worst = max(worst, excess)
        else:
            flagged.append(d["plan_limits_message"])
        plans.append(excess)
        obs, _, terminated, truncated, info = env.step(action)
        saturated += info["saturated"] > 0
        if terminated or truncated:
            break
    return worst, saturated, flagged, max(plans)


def test_vi_ddp_plans_inside_limits_its_free_plan_breaks():
    free_worst, free_saturated, _, _ = _fly(False)
    worst, saturated, flagged, _ = _fly(True)
    assert free_worst > 1.01  # unconstrained, the plan asks for more than the vehicle can fly
    # every plan reported feasible is inside its limits to the outer loop's tolerance (1e-3
    # of the squared limit: 5e-4 of the limit) and the 1 % margin
    assert worst <= LIMIT_MARGIN * (1 + 5e-4)
    # no plan is left above a limit: a vehicle already faster than the planned speed (its
    # flight controller overshoots the command) gets the speed it can slow to
    # (reachable_speed_limits); with the limit at every knot, 15 of the 200 cycles could not
    # slow down within one knot at 0.58 m/s^2 and were flagged
    assert not flagged, flagged[:3]
    # the environment cuts nothing (37 steps without the limits): the speed is planned to 95 %,
    # which the flight controller's overshoot (up to 2.2 %) stays below
    assert free_saturated > 30 and saturated == 0
