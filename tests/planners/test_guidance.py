"""Receding-horizon guidance on the guidance model itself (plant = the VI at 1 ms)."""

from __future__ import annotations

import numpy as np
import pytest

from planners.cost import TrackingWeights
from planners.guidance import DDPGuidance, EulerDDPGuidance, Plan, VIDDPGuidance
from planners.model_loop import run_on_model
from slung_env.controllers import ReferenceFollower, make_controller
from slung_env.maneuvers import Task, make_maneuver
from slung_env.observation import (
    LOAD_POSITION,
    LOAD_VELOCITY,
    TIME,
    VEHICLE_ACCELERATION,
    VEHICLE_ATTITUDE,
    VEHICLE_POSITION,
    VEHICLE_VELOCITY,
)
from slung_env.units import FT

HOVER = make_maneuver("hover")


@pytest.fixture(scope="module")
def hover_runs():
    return {
        "reference": run_on_model(ReferenceFollower(), HOVER),
        "vi-ddp": run_on_model(VIDDPGuidance(), HOVER),
        "vi-ddp-si-literal": run_on_model(
            VIDDPGuidance(weights=TrackingWeights.paper("si_literal")), HOVER
        ),
    }


def late_swing(trace, kick_time):
    """Max |x error| [ft] 25-35 s after a kick (the paper's "30 s after the kick")."""
    w = trace.window(kick_time + 25.0, kick_time + 35.0)
    return float(np.max(np.abs(trace.load_error[w, 0]))) / FT


def test_vi_ddp_damps_a_10_fps_kick_and_the_reference_follower_does_not(hover_runs):
    # Measured 25-35 s after the 10 ft/s kick: reference follower 6.9 ft (about 14 ft peak to
    # peak; the paper's Sec. 7.1: "a 12 foot oscillation"), VI-DDP 0.05 ft.
    assert late_swing(hover_runs["reference"], 50.0) > 4.0
    assert late_swing(hover_runs["vi-ddp"], 50.0) < 0.5
    # both kicks are felt at first: the plan cannot prevent the initial excursion
    for name in ("reference", "vi-ddp"):
        w = hover_runs[name].window(50.0, 60.0)
        assert np.max(np.abs(hover_runs[name].load_error[w, 0])) / FT > 8.0


def test_vi_ddp_holds_the_paper_steady_state_error(hover_runs):
    # Sec. 7.2: "at steady state the load tracking error is always less than 2.5 feet"; here
    # (true state, no wind) measured 0.02 ft 25-35 s after the 5 ft/s kick.
    assert late_swing(hover_runs["vi-ddp"], 10.0) < 0.5
    before_kick = hover_runs["vi-ddp"].window(0.0, 10.0)
    assert np.max(hover_runs["vi-ddp"].horizontal_load_error()[before_kick]) / FT < 2.5


def test_weights_read_literally_in_si_do_not_damp_the_kick(hover_runs):
    # The reading that chose the default: in SI the control penalty dominates and the plan
    # barely leaves the trim (measured 8.0 ft 25-35 s after the kick, no better than the
    # reference follower); read in feet and pounds it damps the swing (0.05 ft).
    assert late_swing(hover_runs["vi-ddp-si-literal"], 50.0) > 4.0
    assert late_swing(hover_runs["vi-ddp-si-literal"], 50.0) > 20 * late_swing(
        hover_runs["vi-ddp"], 50.0
    )


@pytest.mark.parametrize("controller_type", [VIDDPGuidance, EulerDDPGuidance])
def test_circle_is_tracked_after_the_transient(controller_type):
    # Measured RMS horizontal load error over 25-45 s: VI-DDP 0.08 ft, Euler-DDP 0.02 ft,
    # reference follower 2.4 ft (checked below).
    circle = make_maneuver("circle", duration=45.0)
    trace = run_on_model(controller_type(), circle)
    error = trace.horizontal_load_error()[trace.window(25.0, 45.0)] / FT
    assert np.sqrt(np.mean(error**2)) < 0.5
    follower = run_on_model(ReferenceFollower(), circle)
    error_ref = follower.horizontal_load_error()[follower.window(25.0, 45.0)] / FT
    assert np.sqrt(np.mean(error_ref**2)) > 1.5


def hover_observation(t=0.0, load_offset=(0.0, 0.0, 0.0)):
    task = Task.from_maneuver(HOVER)
    ref_v, ref_l = task.vehicle_reference(t), task.load_reference(t)
    return task, {
        TIME: np.array([t]),
        VEHICLE_POSITION: ref_v.position.copy(),
        VEHICLE_VELOCITY: np.zeros(3),
        VEHICLE_ACCELERATION: np.zeros(3),
        VEHICLE_ATTITUDE: np.array([1.0, 0.0, 0.0, 0.0]),
        LOAD_POSITION: ref_l.position + np.asarray(load_offset),
        LOAD_VELOCITY: np.zeros(3),
    }


def test_estimates_off_the_constraint_are_projected_and_planned():
    task, obs = hover_observation(load_offset=(1.0, 0.0, 0.4))  # 0.4 m too long a cable
    guidance = VIDDPGuidance()
    guidance.reset(task, obs, {})
    action = guidance.act(obs, {})
    assert guidance.diagnostics["plan_ok"]
    d = guidance.plan.xs[:, :3] - guidance.plan.xs[:, 3:6]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), task.cable_length, atol=1e-9)
    assert np.all(np.isfinite(action))


def test_a_failed_solve_keeps_the_last_good_plan_and_says_so():
    task, obs = hover_observation(load_offset=(2.0, 0.0, 0.0))
    guidance = VIDDPGuidance()
    guidance.reset(task, obs, {})
    guidance.act(obs, {})
    good = guidance.plan
    bad = dict(obs)
    bad[TIME] = np.array([0.1])
    bad[LOAD_POSITION] = bad[VEHICLE_POSITION].copy()  # estimate on the vehicle: cannot project
    action = guidance.act(bad, {})
    assert not guidance.diagnostics["plan_ok"]
    assert "cannot be projected" in guidance.diagnostics["plan_message"]
    assert guidance.plan is good
    np.testing.assert_allclose(action[:3], good.vehicle_command(0.1)[0])
    nan_obs = dict(obs)
    nan_obs[TIME] = np.array([0.2])
    nan_obs[LOAD_VELOCITY] = np.array([np.nan, 0.0, 0.0])
    action = guidance.act(nan_obs, {})
    assert not guidance.diagnostics["plan_ok"] and np.all(np.isfinite(action))


def test_warm_start_shifts_the_previous_solution_and_holds_the_trim():
    dt, n = 0.1, 5
    us = np.arange(n * 3, dtype=float).reshape(n, 3)
    plan = Plan(
        t0=1.0, dt=dt, xs=np.zeros((n + 1, 12)), us=us, velocities=np.zeros((n + 1, 6)), cost=0.0
    )
    trim = np.array([0.0, 0.0, -9.0])
    shifted = plan.shifted_controls(1.2, trim)
    np.testing.assert_array_equal(shifted[:3], us[2:])
    np.testing.assert_array_equal(shifted[3:], np.tile(trim, (2, 1)))
    np.testing.assert_array_equal(plan.shifted_controls(1.0, trim), us)


def test_command_reproduces_the_plans_first_interval():
    # the paper's command (no lead): the first interval's mean acceleration
    task, obs = hover_observation(load_offset=(2.0, 1.0, 0.0))
    guidance = VIDDPGuidance(command_lead=0.0)
    guidance.reset(task, obs, {})
    action = guidance.act(obs, {})
    plan = guidance.plan
    p, v, a = action[:3], action[3:6], action[6:]
    # holding the command with constant acceleration lands on the plan's second knot
    np.testing.assert_allclose(v + a * plan.dt, plan.velocities[1, :3], atol=1e-12)
    np.testing.assert_allclose(p, plan.xs[0, :3], atol=1e-12)


@pytest.mark.parametrize("lead", [0.0, 0.04, 0.25, 0.3, 1.0])
def test_the_command_lead_takes_the_acceleration_that_far_ahead(lead):
    # position and velocity stay the plan's at t; the acceleration is the interval means
    # (at their midpoints) interpolated at t + lead: a brute-force np.interp per axis
    task, obs = hover_observation(load_offset=(2.0, 1.0, 0.0))
    guidance = VIDDPGuidance(horizon=12.0, command_lead=lead)
    guidance.reset(task, obs, {})
    guidance.act(obs, {})
    plan = guidance.plan
    means = np.diff(plan.velocities[:, :3], axis=0) / plan.dt
    midpoints = plan.t0 + (np.arange(plan.horizon) + 0.5) * plan.dt
    for t in (0.0, 0.05, 0.13, 11.9, 11.99):
        p0, v0, a0 = plan.vehicle_command(t)
        p, v, a = plan.vehicle_command(t, lead)
        np.testing.assert_array_equal(p, p0)
        np.testing.assert_array_equal(v, v0)
        if lead == 0.0:  # the paper's command: the mean of the interval holding t
            expected = means[min(int((t - plan.t0) / plan.dt + 1e-9), plan.horizon - 1)]
        else:
            expected = [np.interp(t + lead, midpoints, means[:, i]) for i in range(3)]
        np.testing.assert_allclose(a, expected, rtol=0, atol=1e-12)  # round-off of the weights
    assert lead != 0.25 or np.all(plan.vehicle_command(0.05, lead)[2] != a0)
    action = guidance.act(obs, {})  # the controller commands with its lead
    np.testing.assert_allclose(action[6:], guidance.plan.vehicle_command(0.0, lead)[2])
    with pytest.raises(ValueError, match=r"command_lead: must lie in \[0.0, 1.0\], got 1.5"):
        VIDDPGuidance(command_lead=1.5)


@pytest.mark.parametrize("lead", [0.03, 0.1, 0.37])
def test_the_command_lead_is_exact_for_an_acceleration_linear_in_time(lead):
    # v(t) = a0 t + j t^2 / 2 makes every interval's mean the acceleration at its midpoint, so
    # the lead's interpolation returns a(t + lead) = a0 + j (t + lead) to round-off, from the
    # first interval's midpoint on (before it, the first mean is held)
    dt, n = 0.1, 30
    a0, jerk = np.array([1.0, -2.0, 0.5]), np.array([-3.0, 1.5, 0.2])
    times = dt * np.arange(n + 1)
    velocities = np.zeros((n + 1, 6))
    velocities[:, :3] = np.outer(times, a0) + 0.5 * np.outer(times**2, jerk)
    plan = Plan(0.0, dt, np.zeros((n + 1, 12)), np.zeros((n, 3)), velocities, 0.0)
    for t in np.linspace(0.05, 2.5, 50):
        _, _, a = plan.vehicle_command(t, lead)
        np.testing.assert_allclose(a, a0 + jerk * max(t + lead, dt / 2), rtol=0, atol=1e-12)
    # without a lead the command lags by half an interval on average: the interval's mean
    _, _, a = plan.vehicle_command(0.0)
    np.testing.assert_allclose(a, a0 + jerk * dt / 2, rtol=0, atol=1e-12)


def test_registered_names_and_bad_arguments():
    assert isinstance(make_controller("vi-ddp"), VIDDPGuidance)
    assert isinstance(make_controller("euler-ddp"), EulerDDPGuidance)
    assert isinstance(make_controller("reference"), ReferenceFollower)
    with pytest.raises(
        ValueError,
        match="unknown name 'lqr'; registered: acados-nmpc, damping, distilled, euler-ddp, ppo, "
        "reference, vi-ddp",
    ):
        make_controller("lqr")
    with pytest.raises(ValueError, match="discretization: must be one of"):
        DDPGuidance("rk4")
    with pytest.raises(ValueError, match="horizon: must be a finite number > 0"):
        VIDDPGuidance(horizon=0.0)
    with pytest.raises(ValueError, match="dt: must be a finite number > 0"):
        EulerDDPGuidance(dt=-0.1)
    with pytest.raises(ValueError, match="alpha"):
        VIDDPGuidance(alpha=2.0)
    with pytest.raises(ValueError, match=r"weights\.position: the slung model needs 6"):
        VIDDPGuidance(weights=TrackingWeights((1.0,) * 3, (1.0,) * 6, (1.0,) * 3, (1.0,) * 6))
    with pytest.raises(RuntimeError, match="call reset"):
        VIDDPGuidance().act(hover_observation()[1], {})


def planned_hover():
    """A guidance with a good plan at t = 0, and that observation."""
    task, obs = hover_observation(load_offset=(2.0, 0.0, 0.0))
    guidance = VIDDPGuidance()
    guidance.reset(task, obs, {})
    guidance.act(obs, {})
    assert guidance.diagnostics["plan_ok"]
    return task, obs, guidance


def observed_at(obs, t, **changes):
    out = dict(obs)
    out[TIME] = np.array([t])
    out.update(changes)
    return out


@pytest.mark.parametrize(
    ("load_position", "message"),
    [
        # 100 m from the vehicle: used to give plan_ok and a 9.6 m/s^2 dive
        (lambda v, length: v + np.array([100.0, 0.0, 0.0]), "hook-to-load distance 100."),
        # at the cable length but above the hook: an inverted pendulum
        (lambda v, length: v - np.array([0.0, 0.0, length]), "not below the hook"),
        # 30 % too long a line
        (lambda v, length: v + np.array([0.0, 0.0, 1.3 * length]), "of the cable length"),
    ],
)
def test_a_physically_inconsistent_estimate_keeps_the_last_good_plan(load_position, message):
    task, obs, guidance = planned_hover()
    good = guidance.plan
    bad = observed_at(
        obs, 0.1, **{LOAD_POSITION: load_position(obs[VEHICLE_POSITION], task.cable_length)}
    )
    action = guidance.act(bad, {})
    assert not guidance.diagnostics["plan_ok"]
    assert message in guidance.diagnostics["plan_message"]
    assert guidance.plan is good  # not the new "last good plan"
    np.testing.assert_allclose(action[:3], good.vehicle_command(0.1)[0])
    np.testing.assert_allclose(action[6:], good.vehicle_command(0.1, guidance.command_lead)[2])
    assert np.linalg.norm(action[6:]) < 1.0  # no dive


@pytest.mark.parametrize(
    ("key", "value"),
    [
        (VEHICLE_ATTITUDE, np.array([np.nan, 0.0, 0.0, 0.0])),
        (VEHICLE_ATTITUDE, np.zeros(4)),
        (VEHICLE_POSITION, np.array([0.0, np.inf, -30.0])),
        (VEHICLE_VELOCITY, np.array([0.0, np.nan, 0.0])),
        (LOAD_POSITION, np.array([np.nan, 0.0, -16.0])),
    ],
)
def test_a_non_finite_input_keeps_the_last_good_plan_and_names_the_key(key, value):
    _, obs, guidance = planned_hover()
    good = guidance.plan
    action = guidance.act(observed_at(obs, 0.1, **{key: value}), {})  # used to raise
    assert not guidance.diagnostics["plan_ok"]
    assert key in guidance.diagnostics["plan_message"]
    assert guidance.plan is good
    np.testing.assert_allclose(action[:3], good.vehicle_command(0.1)[0])


def test_a_non_finite_time_keeps_the_last_plan_one_period_on():
    task, obs, guidance = planned_hover()
    good = guidance.plan
    guidance.act(observed_at(obs, 0.1), {})
    last = guidance.plan
    assert last is not good
    action = guidance.act(observed_at(obs, np.nan), {})  # used to raise
    assert not guidance.diagnostics["plan_ok"]
    assert "time" in guidance.diagnostics["plan_message"]
    assert guidance.plan is last
    # evaluated at the previous time plus one guidance period
    np.testing.assert_allclose(action[:3], last.vehicle_command(0.2)[0])
    # and with no plan yet: the reference there
    fresh = VIDDPGuidance()
    fresh.reset(task, obs, {})
    action = fresh.act(observed_at(obs, np.inf), {})
    assert not fresh.diagnostics["plan_ok"] and "no plan yet" in fresh.diagnostics["plan_message"]
    np.testing.assert_allclose(action[:3], task.vehicle_reference(0.0).position)


def test_the_projects_own_value_errors_inside_the_solve_surface(monkeypatch):
    from planners import guidance as guidance_module
    from planners.errors import IntegrationError

    _, obs, guidance = planned_hover()

    def bug(self, x0, us_init, xs_init=None):
        raise ValueError("us_init: expected shape (N, 3), got (3,)")

    monkeypatch.setattr(guidance_module.DDP, "solve", bug)
    with pytest.raises(ValueError, match="us_init: expected shape"):  # used to be a failed plan
        guidance.act(observed_at(obs, 0.1), {})

    def diverged(self, x0, us_init, xs_init=None):  # the solver's documented failure
        raise IntegrationError("the initial trajectory has a non-finite cost", knot=0)

    monkeypatch.setattr(guidance_module.DDP, "solve", diverged)
    good = guidance.plan
    action = guidance.act(observed_at(obs, 0.2), {})
    assert not guidance.diagnostics["plan_ok"]
    assert (
        guidance.diagnostics["plan_message"]
        == "step 0: the initial trajectory has a non-finite cost"
    )
    assert guidance.plan is good
    np.testing.assert_allclose(action[:3], good.vehicle_command(0.2)[0])
