"""The sensing pipeline: frame timing, latency by rollback and replay, modes, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from slung_env.sensing.load_estimator import LoadEstimatorParams
from slung_env.sensing.navigation import NavigationErrorParams
from slung_env.sensing.pipeline import LoadSensing, SensingParams
from slung_env.sim.world import World
from slung_env.units import FT


def fly(params: SensingParams, steps: int = 60, seed: int = 3):
    """A kicked hover under a hold command; returns the pipeline and its states per step."""
    world = World(seed=seed)
    truth = world.reset(np.array([0.0, 0.0, -20.0]))
    world.set_load_velocity([5.0 * FT, 1.0, 0.0])
    truth = world.truth()
    vp = world.params.vehicle
    sensing = LoadSensing(params, vp.hook_offset, vp.camera_offset, np.random.default_rng(seed))
    states = [sensing.reset(truth)]
    hold = np.concatenate([truth.vehicle_position, np.zeros(6)])
    for _ in range(steps):
        truth = world.step(hold, 0.1)
        states.append(sensing.after_step(truth, world.last_ticks))
    return sensing, states


def fly_with_history(params: SensingParams, steps: int = 60, seed: int = 3):
    """`fly`, keeping the filter's whole history: {tick time: (x, P)}, each tick's entry as
    it stood once every frame captured at or before it had arrived (a later frame rolls the
    filter back to its own capture time only, so those entries are final)."""
    world = World(seed=seed)
    world.reset(np.array([0.0, 0.0, -20.0]))
    world.set_load_velocity([5.0 * FT, 1.0, 0.0])
    truth = world.truth()
    vp = world.params.vehicle
    sensing = LoadSensing(params, vp.hook_offset, vp.camera_offset, np.random.default_rng(seed))
    sensing.reset(truth)
    hold = np.concatenate([truth.vehicle_position, np.zeros(6)])
    history = {}
    for _ in range(steps):
        truth = world.step(hold, 0.1)
        state = sensing.after_step(truth, world.last_ticks)
        for t, x, P, *_ in sensing._snapshots:
            if t <= truth.time - params.latency + 1e-9:  # every frame up to t has arrived
                history[round(t, 9)] = (x.copy(), P.copy())
    return sensing, state, history


def test_latency_is_handled_exactly_by_rollback_and_replay():
    # docs/sensing.md: once every frame has arrived, the history equals a zero-latency filter's to
    # 1e-12: compared at every flight-control tick of the 6 s, state and covariance. The
    # two differ in the order of their float operations only (an update between, or after,
    # the compiled predicts of a step), so round-off is all that is allowed; measured 2e-16
    # (state) and 3e-19 (covariance).
    delayed, delayed_state, late = fly_with_history(SensingParams(mode="synthetic"))
    prompt, prompt_state, now = fly_with_history(SensingParams(mode="synthetic", latency=0.0))
    assert prompt_state.detections == delayed_state.detections > 40
    assert set(late) <= set(now) and len(late) == 586  # every tick from 0.01 s to 5.86 s
    state_error = max(np.max(np.abs(late[t][0] - now[t][0])) for t in late)
    covariance_error = max(np.max(np.abs(late[t][1] - now[t][1])) for t in late)
    assert state_error < 1e-12 and covariance_error < 1e-12
    # the delay costs freshness: the latest estimate differs from the prompt one
    assert not np.allclose(delayed.estimator.state, prompt.estimator.state)


def test_frames_arrive_at_the_paper_rate_and_the_estimate_tracks_the_swing():
    _, states = fly(SensingParams(mode="synthetic"), steps=100)
    assert states[-1].frames == pytest.approx(10.0 / 0.133, abs=1.5)
    assert states[-1].detections >= 0.9 * states[-1].frames
    # after a second of frames the swing estimate follows the truth within a few mrad
    world = World(seed=3)
    world.reset(np.array([0.0, 0.0, -20.0]))
    world.set_load_velocity([5.0 * FT, 1.0, 0.0])
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    for state in states[1:]:
        truth = world.step(hold, 0.1)
        if state.time > 2.0:
            assert np.max(np.abs(state.swing_angles - truth.swing_angles)) < 0.01


def test_true_mode_passes_the_truth():
    _, states = fly(SensingParams(mode="true"), steps=5)
    assert states[-1].frames == 0
    assert np.all(states[-1].swing_covariance == 0.0)
    np.testing.assert_array_equal(states[-1].wind_estimate, np.zeros(3))  # none passed
    world = World(seed=1)
    truth = world.reset(np.array([0.0, 0.0, -20.0]))
    sensing = LoadSensing(SensingParams(mode="true"), np.zeros(3), np.zeros(3),
                          np.random.default_rng(0))  # fmt: skip
    state = sensing.reset(truth, np.array([3.0, -4.0, 0.5]))
    np.testing.assert_array_equal(state.wind_estimate, [3.0, -4.0, 0.0])  # horizontal
    assert state.wind_resets == 0


def test_the_wind_estimate_and_the_replayed_hook_velocities():
    """The UKF's wind states reach the sensed state (z = 0); every snapshot keeps the measured
    hook velocity at its tick's start, which the replay after a late frame re-predicts with
    (the latency test above holds with them to 1e-12); estimate_wind=False gives zeros."""
    sensing, states = fly(SensingParams(mode="synthetic"), steps=30)
    e = sensing.estimator
    np.testing.assert_array_equal(states[-1].wind_estimate[:2], e.wind)
    assert states[-1].wind_estimate[2] == 0.0 and np.any(e.wind != 0.0)
    np.testing.assert_array_equal(states[-1].wind_covariance, e.wind_covariance)
    assert states[-1].swing_covariance.shape == (4, 4) and states[-1].wind_resets == 0
    _, x, P, a, v = sensing._snapshots[-1]
    assert x.shape == (6,) and P.shape == (6, 6) and a.shape == v.shape == (3,)
    # error-free navigation: the velocities are the world's hook velocities at the ticks' starts
    world = World(seed=2)
    truth = world.reset(np.array([0.0, 0.0, -20.0]))
    vp = world.params.vehicle
    exact = SensingParams(mode="synthetic", navigation=NavigationErrorParams.error_free())
    sensing = LoadSensing(exact, vp.hook_offset, vp.camera_offset, np.random.default_rng(2))
    sensing.reset(truth)
    for _ in range(3):
        truth = world.step(np.concatenate([truth.vehicle_position, [1.0, 0.5, 0, 0, 0, 0]]), 0.1)
        sensing.after_step(truth, world.last_ticks)
    ticks = world.last_ticks
    starts = np.vstack([ticks.hook_velocity_before, ticks.hook_velocity[:-1]])
    np.testing.assert_allclose([s[4] for s in list(sensing._snapshots)[-10:]], starts, atol=1e-12)
    np.testing.assert_allclose([s[3] for s in list(sensing._snapshots)[-10:]],
                               ticks.hook_acceleration(), atol=1e-9)  # fmt: skip
    four, states = fly(SensingParams(mode="synthetic", estimator=LoadEstimatorParams(
        estimate_wind=False)), steps=30)  # fmt: skip
    np.testing.assert_array_equal(states[-1].wind_estimate, np.zeros(3))
    assert four._snapshots[-1][1].shape == (4,)


def test_bad_parameters():
    with pytest.raises(ValueError, match="mode: must be one of"):
        SensingParams(mode="radar")
    with pytest.raises(ValueError, match="dropout"):
        SensingParams(dropout=1.0)
    with pytest.raises(ValueError, match="frame_period"):
        SensingParams(frame_period=0.0)
    with pytest.raises(ValueError, match="camera_measure"):
        LoadSensing(
            dataclasses.replace(SensingParams(), mode="camera"),
            np.zeros(3),
            np.zeros(3),
            np.random.default_rng(0),
        )
