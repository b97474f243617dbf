"""The vehicle's navigation solution: the truth plus the errors of a GPS-aided INS.

The paper drives its load estimator with the GTMax navigation solution (differential GPS
and an IMU, Sec. 4) and blames the estimate biases of Fig. 13 on that solution's attitude
error and accelerometer bias (Sec. 7.2); Sec. 7.3 repeats the runs with error-free
navigation. `NavigationSolution` reproduces both.

Error model (all errors independent, NED unless said otherwise)
----------------------------------------------------------------
- position error dp (3,) [m] and velocity error dv (3,) [m/s]: first-order Gauss-Markov
  processes, de/dt = -e / tau + w, with stationary standard deviation sigma;
- attitude error eps (3,) [rad]: a small rotation of the NED frame, so that the estimated
  body -> NED rotation is C^ = Rot(eps) C; eps_x, eps_y are the tilt (roll/pitch) errors,
  eps_z the heading error; each component Gauss-Markov with its own sigma;
- accelerometer bias b (3,) [m/s^2], body frame, constant over an episode (a turn-on bias),
  drawn at reset;
- acceleration noise n (3,) [m/s^2], white, per axis with density `acceleration_noise_density`
  [m/s^2/sqrt(Hz)], so its standard deviation per sample is density / sqrt(dt).

The Gauss-Markov processes are discretized exactly: e(t + dt) = phi e(t) + sigma
sqrt(1 - phi^2) w, phi = exp(-dt / tau), w ~ N(0, I); at reset they are drawn from their
stationary distribution N(0, sigma^2). (Position and velocity errors are modelled
separately, not as a derivative pair: a DGPS/INS blends the two sensors, and what matters
downstream is the size and time scale of each.)

Acceleration reported
---------------------
A GPS-aided INS gives the vehicle's acceleration from the specific force the accelerometers
measure, rotated with its own attitude estimate and compensated for gravity:
    f_b = C^T (a - g e_z) + b                (measured specific force, body)
    a^  = C^ f_b + g e_z + n
        = a + (Rot(eps) - I)(a - g e_z) + C^ b + n.
In hover (a ~ 0) the attitude term is about -g eps x e_z = g (-eps_y, eps_x, 0): a tilt
error of 0.3 deg reads as a 0.05 m/s^2 horizontal acceleration, which is what pulls the load
estimate aside (see `slung_env.sensing.load_estimator`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from slung_env._validation import vector3
from slung_env.frames import quaternion_to_matrix
from slung_env.sim.rigid_body import quat_to_matrix


@dataclass(frozen=True)
class NavigationErrorParams:
    """Error magnitudes of the navigation solution (1 sigma, per axis).

    Defaults: the DGPS/INS rows of docs/parameters.md#navigation-errors, with their marks
    (F found, E estimate).
    """

    enabled: bool = True  # False: error-free navigation (truth), the paper's Sec. 7.3 mode
    # [m] F: RTK-class DGPS/INS "position error < 0.1 m" (SPAN-IGM table, EURASIP J. Adv.
    # Signal Process. 2023); GTMax used differential GPS (Johnson & Schrage); range 0.02-0.5 m
    position_sigma: float = 0.1
    # [s] E: DGPS errors (multipath, residual atmosphere) decorrelate over tens of seconds
    position_correlation_time: float = 30.0
    # [m/s] F: same table, "velocity < 0.05 m/s"; range 0.03-0.1 m/s
    velocity_sigma: float = 0.05
    # [s] E: velocity errors follow the INS/GPS blending, a few seconds
    velocity_correlation_time: float = 2.0
    # [rad] = 0.3 deg, E: within the estimated 0.2-0.5 deg roll/pitch range
    # (docs/parameters.md#navigation-errors)
    tilt_sigma: float = float(np.radians(0.3))
    # [rad] = 0.75 deg, E: within the estimated 0.5-1 deg heading range
    # (docs/parameters.md#navigation-errors)
    heading_sigma: float = float(np.radians(0.75))
    # [s] E: aided-INS attitude errors wander on the time scale of the GPS corrections, a minute
    attitude_correlation_time: float = 60.0
    # [m/s^2] = 2 mg, per body axis, drawn at reset and held. F (ranges): MTi-G 2000 ug,
    # FSAS 1000 ug (Hindawi MPE 2013 Table 6; range 1-5 mg); the GTMax IMU's value E
    accelerometer_bias_sigma: float = 0.02
    # [m/s^2/sqrt(Hz)] E: vibration left in the reported acceleration, 0.05 m/s^2 at 100 Hz
    acceleration_noise_density: float = 0.005
    # [m/s^2] the INS's gravity model; standard gravity, as the world (sim.world.WorldParams)
    gravity: float = 9.80665

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool | np.bool_):
            raise ValueError(f"enabled: must be a bool, got {self.enabled!r}")
        for f in fields(self):
            if f.name == "enabled":
                continue
            value = getattr(self, f.name)
            positive = f.name.endswith("correlation_time") or f.name == "gravity"
            ok = np.isfinite(value) and (value > 0 if positive else value >= 0)
            if not ok:
                allowed = "> 0" if positive else ">= 0"
                raise ValueError(f"{f.name}: must be a finite number {allowed}, got {value!r}")

    @classmethod
    def error_free(cls) -> NavigationErrorParams:
        """The paper's Sec. 7.3 mode: the navigation solution equals the truth."""
        return cls(enabled=False)


@dataclass(frozen=True)
class NavigationEstimate:
    """What the navigation solution reports (NED, SI).

    position (3,) [m], velocity (3,) [m/s], acceleration (3,) [m/s^2] of the vehicle's
    centre of mass; attitude (4,) unit quaternion, scalar first, body -> NED.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    attitude: np.ndarray


@dataclass(frozen=True)
class NavigationErrors:
    """The current error state (for metrics and tests; a controller never sees it).

    position (3,) [m], velocity (3,) [m/s], attitude (3,) [rad] (NED rotation vector: tilt
    x, y and heading z), accelerometer_bias (3,) [m/s^2] in the body frame.
    """

    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    accelerometer_bias: np.ndarray


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


ERROR_NAMES = ("position", "velocity", "attitude")  # the rows of the compiled error state


@njit(cache=True)
def navigation_step(
    errors,
    bias,
    sigma,
    tau,
    noise_density,
    gravity,
    rng,
    position,
    velocity,
    acceleration,
    attitude,
    dt,
    out_position,
    out_velocity,
    out_acceleration,
    out_attitude,
):  # pragma: no cover - numba
    """Advance the errors by dt [s] and write the navigation solution (module docstring).

    errors : (3, 3) rows position [m], velocity [m/s], attitude [rad] (updated in place);
    bias : (3,) [m/s^2] body; sigma : (3, 3) their stationary sigmas; tau : (3,) [s];
    rng : numpy Generator (3 x 3 then 3 standard normals, the order of the Python
    reference). Truth: position, velocity, acceleration (3,) NED, attitude (4,) body -> NED.
    """
    for row in range(3):
        phi = math.exp(-dt / tau[row])
        for j in range(3):
            errors[row, j] = (
                phi * errors[row, j]
                + sigma[row, j] * math.sqrt(1.0 - phi * phi) * rng.standard_normal()
            )
    n = math.sqrt(attitude[0] ** 2 + attitude[1] ** 2 + attitude[2] ** 2 + attitude[3] ** 2)
    qw, qx, qy, qz = attitude[0] / n, attitude[1] / n, attitude[2] / n, attitude[3] / n
    e0, e1, e2 = errors[2, 0], errors[2, 1], errors[2, 2]
    angle = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    if angle == 0.0:
        pw, px, py, pz = 1.0, 0.0, 0.0, 0.0
    else:
        k = math.sin(0.5 * angle) / angle
        pw, px, py, pz = math.cos(0.5 * angle), k * e0, k * e1, k * e2
    hw = pw * qw - px * qx - py * qy - pz * qz
    hx = pw * qx + px * qw + py * qz - pz * qy
    hy = pw * qy - px * qz + py * qw + pz * qx
    hz = pw * qz + px * qy - py * qx + pz * qw
    nh = math.sqrt(hw * hw + hx * hx + hy * hy + hz * hz)
    out_attitude[0], out_attitude[1] = hw / nh, hx / nh
    out_attitude[2], out_attitude[3] = hy / nh, hz / nh
    C = np.empty((3, 3))
    C_hat = np.empty((3, 3))
    quat_to_matrix(attitude, C)
    quat_to_matrix(out_attitude, C_hat)
    specific = np.empty(3)  # body: C^T (a - g e_z) + b
    for i in range(3):
        specific[i] = (
            C[0, i] * acceleration[0]
            + C[1, i] * acceleration[1]
            + C[2, i] * (acceleration[2] - gravity)
            + bias[i]
        )
    scale = noise_density / math.sqrt(dt)
    for i in range(3):
        noise = scale * rng.standard_normal()
        out_acceleration[i] = (
            (C_hat[i, 0] * specific[0] + C_hat[i, 1] * specific[1] + C_hat[i, 2] * specific[2])
            + (gravity if i == 2 else 0.0)
            + noise
        )
        out_position[i] = position[i] + errors[0, i]
        out_velocity[i] = velocity[i] + errors[1, i]


class NavigationSolution:
    """A GPS-aided INS solution: the truth plus seeded error processes (module docstring).

    Parameters
    ----------
    params : NavigationErrorParams
    rng : numpy.random.Generator
        The only source of randomness; `reset(rng)` can replace it.
    """

    def __init__(self, params: NavigationErrorParams, rng: np.random.Generator):
        if not isinstance(params, NavigationErrorParams):
            raise ValueError(f"params: must be a NavigationErrorParams, got {params!r}")
        self.params = params
        p = params
        # rows in ERROR_NAMES order: position [m], velocity [m/s], attitude [rad]
        self.sigma = np.array(
            [
                np.full(3, p.position_sigma),
                np.full(3, p.velocity_sigma),
                [p.tilt_sigma, p.tilt_sigma, p.heading_sigma],
            ]
        )
        self.tau = np.array(
            [p.position_correlation_time, p.velocity_correlation_time, p.attitude_correlation_time]
        )
        self.error_state = np.zeros((3, 3))  # (3, 3), rows as sigma; updated in place
        self.bias = np.zeros(3)  # [m/s^2] body
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng: must be a numpy.random.Generator, got {rng!r}")
        self.reset(rng)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Draw new errors from their stationary distributions (and a new bias).

        rng : numpy.random.Generator, optional; replaces the generator given before.
        """
        if rng is not None:
            if not isinstance(rng, np.random.Generator):
                raise ValueError(f"rng: must be a numpy.random.Generator, got {rng!r}")
            self._rng = rng
        if not self.params.enabled:
            return
        for row in range(len(ERROR_NAMES)):
            self.error_state[row] = self.sigma[row] * self._rng.standard_normal(3)
        self.bias[:] = self.params.accelerometer_bias_sigma * self._rng.standard_normal(3)

    @property
    def errors(self) -> NavigationErrors:
        """The current error state (zeros in error-free mode)."""
        return NavigationErrors(
            position=_readonly(self.error_state[0]),
            velocity=_readonly(self.error_state[1]),
            attitude=_readonly(self.error_state[2]),
            accelerometer_bias=_readonly(self.bias),
        )

    def measure(
        self,
        truth_position,
        truth_velocity,
        truth_acceleration,
        truth_attitude,
        dt: float,
    ) -> NavigationEstimate:
        """Advance the errors by dt and return the navigation solution of this truth.

        Parameters
        ----------
        truth_position : (3,) [m] NED
        truth_velocity : (3,) [m/s] NED
        truth_acceleration : (3,) [m/s^2] NED, the vehicle's kinematic acceleration
        truth_attitude : (4,) quaternion, scalar first, body -> NED (normalized here)
        dt : float [s], > 0, time since the previous call (or since reset)

        Returns
        -------
        NavigationEstimate; in error-free mode exactly the truth (the attitude as given).
        """
        pos = vector3("truth_position", truth_position)
        vel = vector3("truth_velocity", truth_velocity)
        acc = vector3("truth_acceleration", truth_acceleration)
        try:
            quaternion_to_matrix(truth_attitude)
        except ValueError:
            raise ValueError(
                f"truth_attitude: must be a finite nonzero (4,) quaternion, got {truth_attitude!r}"
            ) from None
        q = np.array(truth_attitude, dtype=np.float64)
        if not (isinstance(dt, int | float | np.number) and np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be a finite number > 0 [s], got {dt!r}")
        if not self.params.enabled:
            return NavigationEstimate(_readonly(pos), _readonly(vel), _readonly(acc), _readonly(q))
        out = np.empty((3, 3)), np.empty(4)
        p = self.params
        navigation_step(
            self.error_state,
            self.bias,
            self.sigma,
            self.tau,
            p.acceleration_noise_density,
            p.gravity,
            self._rng,
            pos,
            vel,
            acc,
            q,
            float(dt),
            out[0][0],
            out[0][1],
            out[0][2],
            out[1],
        )
        return NavigationEstimate(
            position=_readonly(out[0][0]),
            velocity=_readonly(out[0][1]),
            acceleration=_readonly(out[0][2]),
            attitude=_readonly(out[1]),
        )
