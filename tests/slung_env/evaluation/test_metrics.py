"""Episode metrics against traces with a known answer."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slung_env.evaluation.metrics import episode_metrics, settling_time, swing_angle
from slung_env.units import FT, LBF
from tests.slung_env.evaluation.synthetic_trace import LINE, WEIGHT, synthetic_trace

OMEGA = 2 * np.pi / 7.3  # [rad/s] about the swing frequency of the 14 m line


def _metrics(trace, kicks=()):
    return episode_metrics(trace, kick_times=kicks, trim_force=WEIGHT)


def test_sinusoid_rms_and_max():
    a = 2.0
    period = 5.0  # 60 s and the last 10 s hold whole periods
    trace = synthetic_trace(lambda t: a * np.sin(2 * np.pi * t / period))
    m = _metrics(trace)
    # samples at 0..60 s inclusive: the mean of sin^2 over whole periods plus one zero sample
    assert m["rmse_xy_m"] == pytest.approx(a / np.sqrt(2), rel=2e-3)
    assert m["rmse_xy_ft"] == pytest.approx(m["rmse_xy_m"] / FT)
    assert m["rmse_y_ft"] == 0.0
    assert m["max_error_xy_m"] == pytest.approx(a * np.sin(2 * np.pi * 1.3 / period))  # sampled
    assert m["steady_rms_ft"] == pytest.approx(a / np.sqrt(2) / FT, rel=2e-2)
    assert m["kicks"] == 0 and math.isnan(m["settling_time_s"])  # no event, nothing to settle


def test_kick_peak_late_amplitude_decay_and_settling():
    a, tau, tk = 3.0, 12.0, 10.0  # [m], [s] decay time constant, [s] kick time

    def error(t):
        s = np.clip(t - tk, 0.0, None)
        return a * np.exp(-s / tau) * np.sin(OMEGA * s)

    m = _metrics(synthetic_trace(error, duration=60.0), kicks=[tk])
    s = np.arange(0.0, 10.0 + 1e-9, 0.1)
    peak = np.max(np.abs(a * np.exp(-s / tau) * np.sin(OMEGA * s)))
    s_late = np.arange(25.0, 35.0 + 1e-9, 0.1)
    late = np.max(np.abs(a * np.exp(-s_late / tau) * np.sin(OMEGA * s_late)))
    assert m["kick1_peak_ft"] == pytest.approx(peak / FT, rel=1e-9)
    assert m["kick1_late_ft"] == pytest.approx(late / FT, rel=1e-9)
    assert m["kick1_decay"] == pytest.approx(late / peak, rel=1e-9)
    # the envelope a exp(-s/tau) falls below 2.5 ft at s = tau ln(a / 2.5 ft); the swing's
    # last excursion above it lies within one half period before that
    envelope_time = tau * np.log(a / (2.5 * FT))
    assert envelope_time - 7.3 / 2 - 0.1 <= m["kick1_settling_s"] <= envelope_time + 0.1
    assert m["settling_time_s"] == m["kick1_settling_s"]
    # the swing angle of a load displaced by e from a hook straight above: atan(e / L)
    assert m["kick1_swing_peak_deg"] == pytest.approx(np.degrees(np.arctan(peak / LINE)), 1e-9)


def test_windows_past_the_end_are_nan_not_invented():
    m = _metrics(synthetic_trace(lambda t: 0.1 * np.sin(t), duration=30.0), kicks=[10.0])
    assert math.isnan(m["kick1_late_ft"]) and math.isnan(m["kick1_decay"])  # 35-45 s > 30 s
    assert not math.isnan(m["kick1_peak_ft"])


def test_settling_after_the_reference_comes_to_rest():
    def reference(t):
        x = np.clip(t - 5.0, 0.0, 10.0)  # moves 1 m/s from 5 s to 15 s, then rests
        return np.column_stack([x, np.zeros_like(t), np.full_like(t, -20.0)])

    def error(t):
        return np.where(t < 15.0, 2.0, 2.0 * np.exp(-(t - 15.0) / 2.0))

    m = _metrics(synthetic_trace(error, duration=40.0, reference=reference))
    expected = 2.0 * np.log(2.0 / (2.5 * FT))  # error falls below 2.5 ft
    assert m["settling_time_s"] == pytest.approx(expected, abs=0.1 + 1e-9)


def test_effort_cost_slack_and_estimate_bias():
    trace = synthetic_trace(lambda t: np.zeros_like(t), duration=10.0)
    trace["vehicle_force"][:, 0] += 3.0 * LBF  # a steady 3 lbf push
    trace["reward"][:] = -2.0
    trace["cost_position"][:] = 1.5
    trace["slack"][[10, 11, 12, 40, 80]] = True  # three separate slack episodes
    trace["hook_tension"][40] = -1.0
    trace["load_estimate_position"][:, 1] += 0.5 * FT
    trace["saturated"][[3, 4]] = 1
    m = _metrics(trace)
    assert m["effort_rms_lbf"] == pytest.approx(3.0)
    assert m["cost"] == pytest.approx(2.0 * 100)
    assert m["cost_position"] == pytest.approx(1.5 * 100)
    assert m["slack_events"] == 3 and m["slack_fraction"] == pytest.approx(5 / 101)
    assert m["min_hook_tension_n"] == -1.0
    assert m["estimate_bias_y_ft"] == pytest.approx(0.5) and m["estimate_bias_x_ft"] == 0
    assert m["estimate_rmse_xy_ft"] == pytest.approx(0.5)
    assert m["saturated_steps"] == 2
    assert m["compute_mean_ms"] == pytest.approx(1.0) and m["compute_std_ms"] < 1e-9


def test_swing_angle_of_a_displaced_load():
    trace = synthetic_trace(lambda t: np.full_like(t, LINE * np.tan(0.2)), duration=1.0)
    assert np.allclose(swing_angle(trace), 0.2)


@settings(max_examples=60, deadline=None)
@given(
    errors=st.lists(st.floats(0.0, 10.0), min_size=2, max_size=60),
    threshold=st.floats(0.01, 5.0),
    start=st.integers(0, 30),
)
def test_settling_time_is_the_last_exceedance(errors, threshold, start):
    e = np.array(errors)
    t = 0.1 * np.arange(e.size)
    start_t = t[min(start, e.size - 1)]
    result = settling_time(t, e, start_t, t[-1], threshold)
    inside = t >= start_t - 1e-9
    if e[-1] > threshold:
        assert math.isnan(result)
        return
    assert 0.0 <= result <= t[-1] - start_t + 1e-9
    # brute force: the first sample after which every later one is under the threshold
    idx = np.flatnonzero(inside)
    first_ok = next(i for i in idx if np.all(e[i:] <= threshold))
    assert result == pytest.approx(t[first_ok] - start_t)


@settings(max_examples=30, deadline=None)
@given(
    shift=st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3),
    amplitude=st.floats(0.0, 5.0),
)
def test_metrics_do_not_depend_on_where_the_hover_is(shift, amplitude):
    """Translating load, reference, vehicle and estimate together changes no error metric."""
    base = synthetic_trace(lambda t: amplitude * np.sin(OMEGA * t), duration=20.0)
    moved = {k: v.copy() for k, v in base.items()}
    for k in ("load_position", "load_reference_position", "load_estimate_position",
              "hook_position", "vehicle_position", "vehicle_reference_position"):  # fmt: skip
        moved[k] += np.array(shift)
    a, b = _metrics(base, [5.0]), _metrics(moved, [5.0])
    for key in ("rmse_xy_m", "max_error_xy_m", "kick1_peak_ft", "swing_max_deg",
                "estimate_rmse_xy_ft", "steady_rms_ft"):  # fmt: skip
        assert b[key] == pytest.approx(a[key], abs=1e-9 * (1 + max(map(abs, shift))))
    assert a["rmse_xy_m"] <= a["max_error_xy_m"] + 1e-12


def test_an_episode_that_recorded_nothing_gives_nan_not_an_exception():
    empty = {k: v[:0] for k, v in synthetic_trace(lambda t: np.zeros_like(t)).items()}
    m = _metrics(empty, kicks=[10.0])
    assert m["steps"] == 0 and m["duration_s"] == 0 and m["kicks"] == 0
    assert math.isnan(m["rmse_xy_m"]) and math.isnan(m["compute_mean_ms"])
