"""Episode metrics from a trace (`slung_env.evaluation.trace`), all scored on the TRUE state.

Tracking error e(t) = load - load reference; "xy" is its horizontal norm, the paper's measure.
Obstacles: `min_clearance_m` is the smallest clearance of load, line and vehicle over the steps
(NaN without obstacles), `collisions` 1 if the episode ended in a collision (a clearance < 0,
which the env terminates on), else 0 (docs/obstacles.md#metrics).
Values are in SI with feet beside them where the paper quotes feet. A metric that does not
apply (no kick, a window past the end) is NaN, never a made-up number.

Windows (`MetricSettings`):
- steady state: the last `steady_window` seconds of the episode;
- per kick i: its peak error within `peak_window` after it and its amplitude (max error)
  `late_window` after it (the paper's "12 ft oscillation 30 s after the kick", Sec. 7.1);
- settling: the time after an event (a kick, or the reference coming to rest) until the
  horizontal error stays below `settle_threshold` up to the next event or the end.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from slung_env.units import FT, LBF

TIMING_METRICS = (  # wall-clock figures: they differ between runs, the others do not
    "compute_mean_ms",
    "compute_std_ms",
    "compute_p50_ms",
    "compute_p99_ms",
    "compute_max_ms",
    "controller_real_time_factor",
    "real_time_factor",
    "wall_s",
)


@dataclass(frozen=True)
class MetricSettings:
    steady_window: float = 10.0  # [s] E: the last 10 s; the paper's "steady state" (Sec. 7.2)
    peak_window: float = 10.0  # [s] E: more than one swing period (7.3 s) after a kick
    late_window: tuple[float, float] = (25.0, 35.0)  # [s] Sec. 7.1: "about 30 s after"
    settle_threshold: float = 2.5 * FT  # [m] Sec. 7.2: steady error "less than 2.5 feet"
    rest_speed: float = 1e-3  # [m/s] the reference is at rest below this speed


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def _max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else float("nan")


def _min(x: np.ndarray) -> float:
    return float(np.min(x)) if x.size else float("nan")


def _window(t: np.ndarray, start: float, end: float) -> np.ndarray:
    """Mask of samples in [start, end]; empty when the window runs past the end of t."""
    if t.size == 0 or end > t[-1] + 1e-9:
        return np.zeros_like(t, dtype=bool)
    return (t >= start - 1e-9) & (t <= end + 1e-9)


def settling_time(t: np.ndarray, error: np.ndarray, start: float, end: float, threshold: float):
    """Seconds after `start` until `error` stays <= threshold through `end`; NaN if never.

    Uses the samples in [start, end]; 0 when it never exceeds the threshold.
    """
    inside = (t >= start - 1e-9) & (t <= end + 1e-9)
    ts, es = t[inside], error[inside]
    if ts.size == 0 or es[-1] > threshold:
        return float("nan")
    above = np.flatnonzero(es > threshold)
    if above.size == 0:
        return 0.0
    return float(ts[above[-1] + 1] - start)


def swing_angle(trace: dict[str, np.ndarray]) -> np.ndarray:
    """(K+1,) [rad] angle of the hook -> load line from the vertical (the true swing)."""
    d = trace["load_position"] - trace["hook_position"]
    return np.arctan2(np.linalg.norm(d[:, :2], axis=1), d[:, 2])


def episode_metrics(
    trace: dict[str, np.ndarray],
    *,
    kick_times: Sequence[float],
    trim_force: float,
    settings: MetricSettings = MetricSettings(),
) -> dict[str, float]:
    """The row of metrics of one episode.

    trace : the columns of `trace.py`; kick_times [s]; trim_force [N] the nominal weight of
    vehicle and load, (M + m) g, which the effort is measured from.
    """
    s = settings
    t = trace["time"]
    error = trace["load_position"] - trace["load_reference_position"]
    exy = np.linalg.norm(error[:, :2], axis=1)
    m: dict[str, float] = {
        "steps": float(trace["reward"].size),
        "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
        "rmse_xy_m": _rms(exy),
        "rmse_xy_ft": _rms(exy) / FT,
        "rmse_x_ft": _rms(error[:, 0]) / FT,
        "rmse_y_ft": _rms(error[:, 1]) / FT,
        "rmse_3d_m": _rms(np.linalg.norm(error, axis=1)),
        "max_error_xy_m": _max(exy),
        "max_error_xy_ft": _max(exy) / FT,
    }
    steady = _window(t, t[-1] - s.steady_window, t[-1]) if t.size else np.zeros(0, bool)
    m["steady_rms_ft"] = _rms(exy[steady]) / FT
    m["steady_max_ft"] = _max(exy[steady]) / FT

    angle = np.degrees(swing_angle(trace))
    m["swing_max_deg"] = _max(angle)
    kicks = [k for k in sorted(kick_times) if t.size and k <= t[-1] + 1e-9]
    ref_speed = np.linalg.norm(trace["load_reference_velocity"], axis=1)
    moving = np.flatnonzero(ref_speed > s.rest_speed)
    rest_time = float(t[moving[-1] + 1]) if moving.size and moving[-1] + 1 < t.size else None
    events = sorted([*kicks, *([rest_time] if rest_time is not None and moving.size else [])])
    for i, tk in enumerate(kicks, start=1):
        following = [e for e in events if e > tk + 1e-9]
        next_event = following[0] if following else float(t[-1])
        peak = _window(t, tk, min(tk + s.peak_window, float(t[-1])))
        late = _window(t, tk + s.late_window[0], tk + s.late_window[1])
        m[f"kick{i}_time_s"] = float(tk)
        m[f"kick{i}_peak_ft"] = _max(exy[peak]) / FT
        m[f"kick{i}_late_ft"] = _max(exy[late]) / FT
        peak_ft = m[f"kick{i}_peak_ft"]
        m[f"kick{i}_decay"] = m[f"kick{i}_late_ft"] / peak_ft if peak_ft > 0 else float("nan")
        m[f"kick{i}_swing_peak_deg"] = _max(angle[peak])
        m[f"kick{i}_swing_late_deg"] = _max(angle[late])
        m[f"kick{i}_settling_s"] = settling_time(t, exy, tk, next_event, s.settle_threshold)
    m["kicks"] = float(len(kicks))
    if events:
        m["settling_time_s"] = settling_time(t, exy, events[-1], float(t[-1]), s.settle_threshold)
    else:
        m["settling_time_s"] = float("nan")

    effort = np.linalg.norm(trace["vehicle_force"] - np.array([0.0, 0.0, -trim_force]), axis=1)
    m["effort_rms_n"] = _rms(effort)
    m["effort_rms_lbf"] = _rms(effort) / LBF
    m["cost"] = float(-np.sum(trace["reward"]))
    for term in ("position", "velocity", "control"):
        m[f"cost_{term}"] = float(np.sum(trace[f"cost_{term}"]))
    slack = trace["slack"].astype(bool)
    m["slack_events"] = float(np.count_nonzero(slack[1:] & ~slack[:-1]) + bool(slack[:1].any()))
    m["slack_fraction"] = float(np.mean(slack)) if slack.size else float("nan")
    m["min_hook_tension_n"] = _min(trace["hook_tension"])
    m["saturated_steps"] = float(np.count_nonzero(trace["saturated"]))
    # a trace stored before the clearance column: no obstacles (trace.ADDED_COLUMNS)
    clearance = trace.get("clearance", np.full(trace["reward"].shape, np.inf))
    finite_clearance = clearance[np.isfinite(clearance)]
    m["min_clearance_m"] = _min(finite_clearance)
    m["collisions"] = float(clearance.size > 0 and bool(clearance[-1] < 0.0))

    est = trace["load_estimate_position"] - trace["load_position"]
    est_xy = np.linalg.norm(est[:, :2], axis=1)
    m["estimate_rmse_xy_ft"] = _rms(est_xy) / FT
    m["estimate_max_xy_ft"] = _max(est_xy) / FT
    m["estimate_bias_x_ft"] = float(np.mean(est[:, 0])) / FT if est.size else float("nan")
    m["estimate_bias_y_ft"] = float(np.mean(est[:, 1])) / FT if est.size else float("nan")

    ct = trace["compute_time"]
    m["compute_calls"] = float(ct.size)
    m["compute_mean_ms"] = 1e3 * float(np.mean(ct)) if ct.size else float("nan")
    m["compute_std_ms"] = 1e3 * float(np.std(ct)) if ct.size else float("nan")
    m["compute_p50_ms"] = 1e3 * float(np.percentile(ct, 50)) if ct.size else float("nan")
    m["compute_p99_ms"] = 1e3 * float(np.percentile(ct, 99)) if ct.size else float("nan")
    m["compute_max_ms"] = 1e3 * _max(ct)
    return m
