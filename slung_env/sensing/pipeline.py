"""The observation pipeline of Sec. 5: navigation solution, camera frames, detector, load UKF.

After every world step (`LoadSensing.after_step`):
1. the navigation solution samples the truth at the flight-control rate (the hook's
   acceleration and the attitude of every tick, `World.last_ticks`) and adds its errors;
2. the load UKF predicts at every tick with the navigation's hook acceleration and velocity
   (the velocity sets the relative wind of the load's drag, for the wind states);
3. a frame is captured every `frame_period` (0.133 s, Sec. 8) at the first step end at or
   after its scheduled time, and its result arrives `latency` (0.133 s, the processing time)
   later: the filter is then rolled back to the capture time, updated with the measurement and
   the navigation attitude of that time, and re-predicted to now with the stored
   accelerations and velocities, so the latency costs freshness, not consistency;
4. the estimate (navigation solution, swing angles and rates, load position and velocity they
   imply, covariance, the wind estimate) is what the controller observes.

Measurement modes:
- "camera": the frame is rendered and searched by the white-disk detector (eqs. 61-63),
  gated by the UKF's predicted lid pixel;
- "synthetic": the detector's geometric output without rendering: the true direction to the
  lid, perturbed by `pixel_noise` pixels (for the equidistant lens of eq. 63 a pixel is the
  same angle rho = FOV / width in every direction, so this is isotropic angular noise), lost
  with probability `dropout` or when the lid is out of the field of view;
- "true": the truth itself (error-free navigation, true load; the paper's Sec. 7.3 and more),
  and as the wind estimate the true air velocity at the load (steady + gust, horizontal),
  which the caller passes (`true_wind`): the world knows it, the truth record does not.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numba import njit

from slung_env._validation import require_fields
from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.camera import FRAME_LATENCY, FRAME_PERIOD, CameraParams
from slung_env.sensing.detector import DetectorParams
from slung_env.sensing.load_estimator import (
    LoadEstimator,
    LoadEstimatorParams,
    predicted_unit_vector,
)
from slung_env.sensing.navigation import NavigationErrorParams, NavigationSolution
from slung_env.sensing.wind_prior import WIND_PRIOR_SIGMA
from slung_env.sim.rigid_body import quat_to_matrix

SensingMode = Literal["camera", "synthetic", "true"]
SENSING_MODES = ("camera", "synthetic", "true")


@dataclass(frozen=True)
class SensingParams:
    """How the controller's view of the world is made."""

    mode: SensingMode = "camera"
    navigation: NavigationErrorParams = field(default_factory=NavigationErrorParams)
    estimator: LoadEstimatorParams = field(default_factory=LoadEstimatorParams)
    frame_period: float = FRAME_PERIOD  # [s] Sec. 8
    latency: float = FRAME_LATENCY  # [s] Sec. 8
    pixel_noise: float = 1.0  # [px] synthetic mode; E: the detector's sub-pixel jitter
    dropout: float = 0.02  # synthetic mode: probability a frame has no detection; E
    camera: CameraParams = field(default_factory=CameraParams)  # the camera mode's camera
    detector: DetectorParams = field(default_factory=DetectorParams)  # and its detector

    def __post_init__(self) -> None:
        if self.mode not in SENSING_MODES:
            raise ValueError(f"mode: must be one of {SENSING_MODES}, got {self.mode!r}")
        require_fields(self, positive=("frame_period",), nonnegative=("latency", "pixel_noise"))
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout: must lie in [0, 1), got {self.dropout!r}")

    @property
    def radians_per_pixel(self) -> float:
        """rho of eq. 63 [rad/px]."""
        return self.camera.field_of_view / self.camera.width


@njit(cache=True)
def synthetic_measurement(
    rng,
    attitude,
    vehicle_position,
    attachment_position,
    camera_offset,
    half_diagonal,
    dropout,
    noise_angle,
    out,
):  # pragma: no cover - numba
    """The synthetic mode's detection: the true camera -> lid unit vector (body), perturbed.

    attitude (4,) body -> NED, vehicle_position and attachment_position (3,) [m] NED (the
    truth), camera_offset (3,) [m] body; half_diagonal [rad] of the field of view; dropout
    probability; noise_angle [rad] 1 sigma per tangent axis. Writes out (3,); returns False
    (no detection, nothing written) when the lid is out of view (no random draw) or dropped
    out (one uniform draw); else two standard normals are drawn.
    """
    R = np.empty((3, 3))
    quat_to_matrix(attitude, R)
    r = np.empty(3)
    for i in range(3):
        camera = vehicle_position[i] + (
            R[i, 0] * camera_offset[0] + R[i, 1] * camera_offset[1] + R[i, 2] * camera_offset[2]
        )
        r[i] = attachment_position[i] - camera
    d = np.empty(3)
    for i in range(3):
        d[i] = R[0, i] * r[0] + R[1, i] * r[1] + R[2, i] * r[2]
    nd = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    u0, u1, u2 = d[0] / nd, d[1] / nd, d[2] / nd
    if math.acos(min(max(u2, -1.0), 1.0)) > half_diagonal:  # boresight: body +z
        return False
    if rng.random() < dropout:
        return False
    n0 = noise_angle * rng.standard_normal()
    n1 = noise_angle * rng.standard_normal()
    a0, a1 = (1.0, 0.0) if abs(u0) < 0.9 else (0.0, 1.0)
    # e1 = u x a (a has no z), normalized; e2 = u x e1
    c0, c1, c2 = -u2 * a1, u2 * a0, u0 * a1 - u1 * a0
    nc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    c0, c1, c2 = c0 / nc, c1 / nc, c2 / nc
    f0, f1, f2 = u1 * c2 - u2 * c1, u2 * c0 - u0 * c2, u0 * c1 - u1 * c0
    v0, v1, v2 = u0 + n0 * c0 + n1 * f0, u1 + n0 * c1 + n1 * f1, u2 + n0 * c2 + n1 * f2
    nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    out[0], out[1], out[2] = v0 / nv, v1 / nv, v2 / nv
    return True


@dataclass(frozen=True)
class SensedState:
    """What the controller observes. NED, SI; swing angles of Sec. 5.1."""

    time: float
    vehicle_position: np.ndarray
    vehicle_velocity: np.ndarray
    vehicle_acceleration: np.ndarray
    vehicle_attitude: np.ndarray
    load_position: np.ndarray
    load_velocity: np.ndarray
    swing_angles: np.ndarray
    swing_rates: np.ndarray
    swing_covariance: np.ndarray  # (4, 4)
    detection: np.ndarray | None  # the last measured unit vector (body) or None
    frames: int  # frames processed so far
    detections: int  # of which with a detection
    # (3,) [m/s] NED, z = 0: the UKF's horizontal air velocity (zeros with estimate_wind
    # False), or in the "true" mode the true one
    wind_estimate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wind_covariance: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))  # [(m/s)^2]
    wind_resets: int = 0  # resets of the diverged wind states since reset (LoadEstimator)


class LoadSensing:
    """Navigation + camera + UKF for one episode; see the module docstring.

    Parameters
    ----------
    params : SensingParams
    hook_offset, camera_offset : (3,) [m] body-frame offsets of the vehicle
    rng : numpy Generator (navigation errors, synthetic noise)
    camera_measure : callable or None
        For the "camera" mode: (truth, predicted_unit_vector_body or None) -> unit vector in
        the body frame or None; the renderer and detector live behind it.
    """

    def __init__(self, params, hook_offset, camera_offset, rng, camera_measure=None) -> None:
        self.params = params
        self.hook_offset = np.asarray(hook_offset, dtype=np.float64)
        self.camera_offset = np.asarray(camera_offset, dtype=np.float64)
        self.rng = rng
        if params.mode == "camera" and camera_measure is None:
            raise ValueError("camera_measure: the camera mode needs a renderer and detector")
        self.camera_measure = camera_measure
        nav = params.navigation if params.mode != "true" else NavigationErrorParams.error_free()
        self.navigation = NavigationSolution(nav, rng)
        self.estimator = LoadEstimator(params.estimator)

    def reset(self, truth, true_wind=None, wind_prior=None) -> SensedState:
        """Start an episode at `truth` (the world's, at t = 0, load hanging at rest);
        true_wind (3,) [m/s] NED, the air velocity at the load (the "true" mode's wind
        estimate; None: zeros); wind_prior (2,) [m/s], a first wind estimate from the
        vehicle's own disturbance observer (`slung_env.sensing.wind_prior`), which starts the
        filter's wind states with sigma WIND_PRIOR_SIGMA (None: zero, with the filter's
        initial sigma)."""
        self.navigation.reset(self.rng)
        self.estimator.reset()
        e = self.estimator
        if wind_prior is not None and e.params.estimate_wind:
            x0, P0 = e.state.copy(), e.covariance.copy()
            x0[4:6] = wind_prior
            P0[4:6, 4:6] = WIND_PRIOR_SIGMA**2 * np.eye(2)
            e.reset(x0, P0)
        # (time, x, P, acceleration, velocity) after each tick; the hook's acceleration over
        # the tick and velocity at its start, as the navigation measured them
        self._snapshots: deque = deque()
        self._pending: list = []  # (capture_time, ready_time, measurement, attitude)
        self._next_capture = 0.0
        self._frames = self._detections = 0
        self._last_detection = None
        self._nav = self.navigation.measure(
            truth.vehicle_position,
            truth.vehicle_velocity,
            truth.vehicle_acceleration,
            truth.vehicle_attitude,
            1e-3,  # [s] a first sample: the error processes start from their stationary draw
        )
        return self._state(truth, true_wind)

    def after_step(self, truth, ticks, true_wind=None) -> SensedState:
        """Fold in one world step: `truth` at its end, `ticks` its per-period samples;
        true_wind as in `reset` (the "true" mode's)."""
        p = self.params
        if p.mode == "true":  # the truth is the observation: nothing to sample or filter
            return self._state(truth, true_wind)
        self._period = ticks.period
        accelerations = ticks.hook_acceleration()
        # The navigation errors are sampled once per step (their correlation times are 2 s
        # and more, Gauss-Markov, exactly discretized over the step); their effect on the
        # hook acceleration at the step's end is held over its ticks.
        nav = self.navigation.measure(
            truth.vehicle_position,
            truth.vehicle_velocity,
            accelerations[-1],
            ticks.vehicle_attitude[-1],
            ticks.period * ticks.times.size,
        )
        measured = accelerations + (nav.acceleration - accelerations[-1])
        # the hook's velocity at each tick's start, with the navigation's velocity error held
        starts = np.vstack((ticks.hook_velocity_before[None, :], ticks.hook_velocity[:-1]))
        velocities = starts + (nav.velocity - truth.vehicle_velocity)
        xs, Ps = self.estimator.predict_ticks(measured, ticks.period, velocities)
        for i, t in enumerate(ticks.times):
            self._snapshots.append((t, xs[i], Ps[i], measured[i], velocities[i]))
        self._nav = nav
        horizon = truth.time - 2.0 * (p.latency + p.frame_period)
        while self._snapshots and self._snapshots[0][0] < horizon:
            self._snapshots.popleft()
        if truth.time >= self._next_capture - 1e-9:
            self._capture(truth, nav)
            self._next_capture += p.frame_period
        ready = [m for m in self._pending if m[1] <= truth.time + 1e-9]
        self._pending = [m for m in self._pending if m[1] > truth.time + 1e-9]
        for capture_time, _, measurement, attitude in ready:
            self._apply(capture_time, measurement, attitude)
        return self._state(truth)

    # -- frames -----------------------------------------------------------------------------

    def _capture(self, truth, nav) -> None:
        p = self.params
        self._frames += 1
        if p.mode == "synthetic":
            measurement = self._synthetic(truth)
        else:
            predicted = self._predicted_direction(nav.attitude)
            measurement = self.camera_measure(truth, predicted)
        if measurement is not None:
            self._detections += 1
        self._pending.append((truth.time, truth.time + p.latency, measurement, nav.attitude))

    def _synthetic(self, truth) -> np.ndarray | None:
        p = self.params
        half_diagonal = 0.5 * p.radians_per_pixel * np.hypot(p.camera.width, p.camera.height)
        out = np.empty(3)
        detected = synthetic_measurement(
            self.rng,
            np.asarray(truth.vehicle_attitude, dtype=np.float64),
            np.asarray(truth.vehicle_position, dtype=np.float64),
            np.asarray(truth.attachment_position, dtype=np.float64),
            self.camera_offset,
            float(half_diagonal),
            float(p.dropout),
            float(p.pixel_noise * p.radians_per_pixel),
            out,
        )
        return out if detected else None

    def _predicted_direction(self, attitude) -> np.ndarray:
        return predicted_unit_vector(
            self.estimator.state[None, :],
            quaternion_to_matrix(attitude),
            self.hook_offset,
            self.camera_offset,
            self.estimator.params.length,
        )[0]

    def _apply(self, capture_time, measurement, attitude) -> None:
        """Roll the filter back to the capture time, update, re-predict to now."""
        if measurement is None:
            return
        self._last_detection = measurement
        snapshots = list(self._snapshots)
        index = next((i for i, s in enumerate(snapshots) if abs(s[0] - capture_time) < 1e-9), None)
        f = self.estimator.filter
        if index is None:  # older than the stored history: apply it now
            self.estimator.update(measurement, attitude, self.hook_offset, self.camera_offset)
            return
        now_x, now_P = f.x.copy(), f.P.copy()
        f.reset(snapshots[index][1], snapshots[index][2])
        try:
            self.estimator.update(measurement, attitude, self.hook_offset, self.camera_offset)
        except ValueError:
            f.reset(now_x, now_P)
            return
        replay = snapshots[index + 1 :]
        t_c, _, _, a_c, v_c = snapshots[index]
        self._snapshots = deque(snapshots[:index])
        self._snapshots.append((t_c, f.x.copy(), f.P.copy(), a_c, v_c))  # with the update
        if replay:
            accelerations = np.array([s[3] for s in replay])
            velocities = np.array([s[4] for s in replay])
            xs, Ps = self.estimator.predict_ticks(accelerations, self._period, velocities)
            for i, (t, _, _, a, v) in enumerate(replay):
                self._snapshots.append((t, xs[i], Ps[i], a, v))

    def _state(self, truth, true_wind=None) -> SensedState:
        nav = self._nav
        if self.params.mode == "true":
            wind = np.zeros(3)
            if true_wind is not None:
                wind[:2] = np.asarray(true_wind, dtype=np.float64)[:2]
            return SensedState(
                time=truth.time,
                vehicle_position=truth.vehicle_position.copy(),
                vehicle_velocity=truth.vehicle_velocity.copy(),
                vehicle_acceleration=truth.vehicle_acceleration.copy(),
                vehicle_attitude=truth.vehicle_attitude.copy(),
                load_position=truth.load_position.copy(),
                load_velocity=truth.load_velocity.copy(),
                swing_angles=truth.swing_angles.copy(),
                swing_rates=truth.swing_rates.copy(),
                swing_covariance=np.zeros((4, 4)),
                detection=None,
                frames=0,
                detections=0,
                wind_estimate=wind,
            )
        e = self.estimator
        wind = np.zeros(3)
        wind[:2] = e.wind
        return SensedState(
            time=truth.time,
            vehicle_position=nav.position,
            vehicle_velocity=nav.velocity,
            vehicle_acceleration=nav.acceleration,
            vehicle_attitude=nav.attitude,
            load_position=e.load_position(nav.position, nav.attitude, self.hook_offset),
            load_velocity=e.load_velocity(nav.velocity, nav.attitude, self.hook_offset),
            swing_angles=e.swing_angles.copy(),
            swing_rates=e.swing_rates.copy(),
            swing_covariance=e.covariance[:4, :4].copy(),
            detection=self._last_detection,
            frames=self._frames,
            detections=self._detections,
            wind_estimate=wind,
            wind_covariance=e.wind_covariance,
            wind_resets=e.wind_resets,
        )
