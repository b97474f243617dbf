"""The load reference trajectories of the maneuvers (Sec. 7 and Sec. 9's smooth way-point).

A `Reference` gives the LOAD reference (position, velocity, acceleration) at any times. All
times are floats or arrays of any shape; every sample has shape ``t.shape + (3,)``, NED (x
north, y east, z down), SI units. Piecewise definitions are right-continuous: at a switching
time the value of the segment that starts there is returned.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Literal, NamedTuple, get_args

import numpy as np
from numpy.typing import ArrayLike

from slung_env._validation import integer, nonnegative, positive, vector3
from slung_env.maneuvers.equality import ValueEquality

__all__ = [
    "DIRECTIONS",
    "CircleReference",
    "Direction",
    "HoverReference",
    "Reference",
    "ReferenceSample",
    "SmoothWaypointReference",
    "WaypointReference",
]

Direction = Literal["clockwise", "counterclockwise"]
DIRECTIONS: tuple[str, ...] = get_args(Direction)


def _times(t: ArrayLike) -> np.ndarray:
    """Return times `t` as a finite float64 array (any shape), else raise ValueError."""
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"t: must be finite real numbers [s], got {t!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError("t: must be finite real numbers [s], got a non-finite entry")
    return arr


class ReferenceSample(NamedTuple):
    """A reference at some times: each entry has shape t.shape + (3,), NED.

    position [m], velocity [m/s], acceleration [m/s^2].
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Reference(ABC):
    """A load reference trajectory, a function of time (NED, SI)."""

    @abstractmethod
    def load(self, t: ArrayLike) -> ReferenceSample:
        """Load reference at times `t`.

        Parameters
        ----------
        t : float or array_like, any shape [s]

        Returns
        -------
        ReferenceSample with entries of shape t.shape + (3,) [m, m/s, m/s^2].
        """

    @property
    @abstractmethod
    def t_end(self) -> float:
        """Time [s] from which the reference holds still (0.0 for a hover)."""

    @property
    @abstractmethod
    def switch_times(self) -> tuple[float, ...]:
        """Times [s] where the highest derivative this reference gives jumps (sorted)."""


def _line(start: np.ndarray, end: np.ndarray) -> tuple[float, np.ndarray]:
    """Distance [m] from start to end and the unit direction (3,) (zeros if they coincide)."""
    delta = end - start
    distance = float(np.linalg.norm(delta))
    unit = delta / distance if distance > 0.0 else np.zeros(3)
    unit.setflags(write=False)
    return distance, unit


def _along_line(
    start: np.ndarray,
    end: np.ndarray,
    unit: np.ndarray,
    s: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    done: np.ndarray,
) -> ReferenceSample:
    """Map path coordinate, speed, acceleration (shape S) to 3-D samples (S + (3,)).

    Where `done` is true the position is exactly `end` and velocity/acceleration are zero.
    """
    done3 = done[..., None]
    position = np.where(done3, end, start + s[..., None] * unit)
    velocity = np.where(done3, 0.0, v[..., None] * unit)
    acceleration = np.where(done3, 0.0, a[..., None] * unit)
    return ReferenceSample(position, velocity, acceleration)


@dataclass(frozen=True, eq=False)
class HoverReference(ValueEquality, Reference):
    """Hold the load at a fixed position (Maneuver 1, Sec. 7).

    Parameters
    ----------
    position : array_like (3,) [m]
        NED load position held at all times.
    """

    position: np.ndarray  # (3,) [m] NED load position; Sec. 7 (Maneuver 1)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", vector3("position", self.position))

    @property
    def t_end(self) -> float:
        """Time [s] from which the reference holds still: 0.0."""
        return 0.0

    @property
    def switch_times(self) -> tuple[float, ...]:
        """No switching times: ()."""
        return ()

    def load(self, t: ArrayLike) -> ReferenceSample:
        """Constant position, zero velocity and acceleration; entries t.shape + (3,)."""
        t = _times(t)
        position = np.broadcast_to(self.position, (*t.shape, 3)).copy()
        return ReferenceSample(position, np.zeros_like(position), np.zeros_like(position))


@dataclass(frozen=True, eq=False)
class WaypointReference(ValueEquality, Reference):
    """Straight line start -> end with a trapezoidal speed profile (Maneuver 2, Sec. 7).

    Holds at `start` until `t_start`, accelerates at `a_max` to `v_max`, cruises, decelerates at
    `a_max` and holds at `end`. If the distance D < v_max^2 / a_max the profile is a triangle
    with peak speed sqrt(a_max D). The acceleration is piecewise constant and jumps at the
    switching times (as the paper notes, Sec. 9).

    Parameters
    ----------
    start, end : array_like (3,) [m]
        NED load positions.
    t_start : float [s], >= 0
        Time the motion begins.
    v_max : float [m/s], > 0
        Speed limit (cruise speed of a trapezoid).
    a_max : float [m/s^2], > 0
        Acceleration limit (magnitude during both ramps).
    """

    start: np.ndarray  # (3,) [m] NED; Sec. 7 (Maneuver 2)
    end: np.ndarray  # (3,) [m] NED; Sec. 7 (Maneuver 2)
    t_start: float  # [s] time the motion begins
    v_max: float  # [m/s] speed limit; Sec. 7
    a_max: float  # [m/s^2] acceleration limit; Sec. 7
    distance: float = field(init=False, compare=False)  # [m] |end - start|
    peak_speed: float = field(init=False, compare=False)  # [m/s] v_max or the triangle's peak
    _unit: np.ndarray = field(init=False, repr=False, compare=False)  # (3,) direction
    _ramp_time: float = field(init=False, repr=False, compare=False)  # [s] each ramp
    _cruise_time: float = field(init=False, repr=False, compare=False)  # [s] at peak speed

    def __post_init__(self) -> None:
        start, end = vector3("start", self.start), vector3("end", self.end)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "t_start", nonnegative("t_start", self.t_start))
        v_max = positive("v_max", self.v_max)
        a_max = positive("a_max", self.a_max)
        object.__setattr__(self, "v_max", v_max)
        object.__setattr__(self, "a_max", a_max)
        distance, unit = _line(start, end)
        if distance >= v_max * v_max / a_max:  # trapezoid: reaches v_max
            peak = v_max
            cruise = (distance - v_max * v_max / a_max) / v_max
        else:  # triangle
            peak = math.sqrt(a_max * distance)
            cruise = 0.0
        object.__setattr__(self, "distance", distance)
        object.__setattr__(self, "peak_speed", peak)
        object.__setattr__(self, "_unit", unit)
        object.__setattr__(self, "_ramp_time", peak / a_max)
        object.__setattr__(self, "_cruise_time", cruise)

    @property
    def travel_time(self) -> float:
        """Duration [s] of the motion: D/v_max + v_max/a_max (trapezoid), 2 sqrt(D/a_max)."""
        return 2.0 * self._ramp_time + self._cruise_time

    @property
    def t_end(self) -> float:
        """Time [s] the load arrives at `end`."""
        return self.t_start + self.travel_time

    @property
    def switch_times(self) -> tuple[float, ...]:
        """Times [s] where the acceleration jumps (3 for a triangle, 4 for a trapezoid)."""
        t0, ta, tc = self.t_start, self._ramp_time, self._cruise_time
        times = (t0, t0 + ta, t0 + ta + tc, t0 + 2.0 * ta + tc)
        return tuple(sorted(set(times)))

    def load(self, t: ArrayLike) -> ReferenceSample:
        """Load reference at times `t`; entries t.shape + (3,) [m, m/s, m/s^2]."""
        t = _times(t)
        a, vp, distance = self.a_max, self.peak_speed, self.distance
        ta, tc, total = self._ramp_time, self._cruise_time, self.travel_time
        tau = t - self.t_start
        left = total - tau  # time to arrival
        phase = [tau < 0.0, tau < ta, tau < ta + tc, tau < total]
        cruise = 0.5 * a * ta**2 + vp * (tau - ta)
        s = np.select(phase, [0.0, 0.5 * a * tau**2, cruise, distance - 0.5 * a * left**2], 0.0)
        v = np.select(phase, [0.0, a * tau, vp, a * left], 0.0)
        acc = np.select(phase, [0.0, a, 0.0, -a], 0.0)
        return _along_line(self.start, self.end, self._unit, s, v, acc, tau >= total)


def _ramp(tau: np.ndarray, k: int) -> np.ndarray:
    """H_k(tau) = tau^k / k! for tau >= 0, else 0 (H_0 is the right-continuous step)."""
    return np.where(tau >= 0.0, np.maximum(tau, 0.0) ** k / math.factorial(k), 0.0)


def _double_box(tau: np.ndarray, n: int, t1: float, t2: float) -> np.ndarray:
    """G_n(tau): H_n filtered by box filters of durations t1 and t2 [s], for n in {2,1,0,-1}.

    G_n = [H_{n+2}(tau) - H_{n+2}(tau-t1) - H_{n+2}(tau-t2) + H_{n+2}(tau-t1-t2)] / (t1 t2),
    H_{-1} being the delta. For tau >= t1 + t2 it is the degree-n polynomial
    E[H_n(tau - U)], U = U1 + U2 uniform on [0, t1] and [0, t2] (mean m, variance var), which
    is evaluated directly to avoid the cancellation of the difference form at large tau.
    """
    k = n + 2
    early = (_ramp(tau, k) - _ramp(tau - t1, k) - _ramp(tau - t2, k) + _ramp(tau - t1 - t2, k)) / (
        t1 * t2
    )
    x = tau - 0.5 * (t1 + t2)
    var = (t1 * t1 + t2 * t2) / 12.0
    if n == 2:
        late = 0.5 * (x * x + var)
    elif n == 1:
        late = x
    elif n == 0:
        late = np.ones_like(tau)
    elif n == -1:
        late = np.zeros_like(tau)
    else:
        raise ValueError(f"n: must be one of 2, 1, 0, -1, got {n!r}")
    return np.where(tau >= t1 + t2, late, early)


@dataclass(frozen=True, eq=False)
class SmoothWaypointReference(ValueEquality, Reference):
    """Maneuver 2 with jerk and snap limits, the variant proposed in Sec. 9.

    The path coordinate's acceleration is a trapezoid's piecewise constant
    a(t) = sum_i c_i H(t - t_i), filtered by two box (moving-average) filters of durations
    T1 = a_max / j_max and T2 = j_max / s_max, and evaluated in closed form:
    s(t) = sum_i c_i G_2(t - t_i), speed with G_1, acceleration G_0, jerk G_{-1}.
    Averaging keeps the distance and the bounds |v| <= v_max and |a| <= a_max, and gives
    |jerk| <= j_max and |snap| <= s_max.

    The filters are causal: the load holds at `start` until `t_start` exactly and the motion
    lags the plain trapezoid by (T1 + T2) / 2 and ends T1 + T2 after it would.

    The jerk and snap bounds need each acceleration ramp to last at least T1 + T2 and the
    cruise at least T1. When the move is too short for that (or v_max / a_max < T1 + T2) the
    unfiltered trapezoid uses a lower acceleration and cruise speed, chosen in closed form so
    that all four bounds hold (`base_acceleration`, `base_speed`); for the paper's Maneuver 2
    they are a_max and v_max, i.e. exactly the filtered trapezoid of `WaypointReference`.

    Parameters
    ----------
    start, end : array_like (3,) [m]
        NED load positions.
    t_start : float [s], >= 0
        Time the motion begins.
    v_max, a_max, j_max, s_max : float, > 0
        Limits on speed [m/s], acceleration [m/s^2], jerk [m/s^3] and snap [m/s^4].
    """

    start: np.ndarray  # (3,) [m] NED; Sec. 7 (Maneuver 2)
    end: np.ndarray  # (3,) [m] NED; Sec. 7 (Maneuver 2)
    t_start: float  # [s] time the motion begins
    v_max: float  # [m/s] speed limit; Sec. 7
    a_max: float  # [m/s^2] acceleration limit; Sec. 7
    j_max: float  # [m/s^3] jerk limit; Sec. 9 (value: the vehicle's limits)
    s_max: float  # [m/s^4] snap limit; Sec. 9 (value: the vehicle's limits)
    distance: float = field(init=False, compare=False)  # [m] |end - start|
    base_acceleration: float = field(init=False, compare=False)  # [m/s^2] unfiltered ramps
    base_speed: float = field(init=False, compare=False)  # [m/s] unfiltered cruise speed
    filter_times: tuple[float, float] = field(init=False, compare=False)  # [s] (T1, T2)
    _unit: np.ndarray = field(init=False, repr=False, compare=False)  # (3,) direction
    _step_times: np.ndarray = field(init=False, repr=False, compare=False)  # (4,) [s] t_i
    _steps: np.ndarray = field(init=False, repr=False, compare=False)  # (4,) [m/s^2] c_i
    _base_time: float = field(init=False, repr=False, compare=False)  # [s] unfiltered motion

    def __post_init__(self) -> None:
        start, end = vector3("start", self.start), vector3("end", self.end)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "t_start", nonnegative("t_start", self.t_start))
        limits = {k: positive(k, getattr(self, k)) for k in ("v_max", "a_max", "j_max", "s_max")}
        for k, v in limits.items():
            object.__setattr__(self, k, v)
        v_max, a_max = limits["v_max"], limits["a_max"]
        t1 = a_max / limits["j_max"]
        t2 = limits["j_max"] / limits["s_max"]
        distance, unit = _line(start, end)
        if distance > 0.0:
            # Ramps >= T1 + T2 and cruise >= T1 (see the class docstring), in closed form.
            acc = min(a_max, v_max / (t1 + t2), distance / ((t1 + t2) * (2.0 * t1 + t2)))
            speed = min(v_max, 0.5 * acc * (math.sqrt(t1 * t1 + 4.0 * distance / acc) - t1))
            ramp = speed / acc
            cruise = max(distance / speed - ramp, 0.0)
        else:
            acc = speed = ramp = cruise = 0.0
        t0 = self.t_start
        step_times = np.array([t0, t0 + ramp, t0 + ramp + cruise, t0 + 2.0 * ramp + cruise])
        steps = np.array([acc, -acc, -acc, acc])
        for arr in (step_times, steps):
            arr.setflags(write=False)
        object.__setattr__(self, "distance", distance)
        object.__setattr__(self, "base_acceleration", acc)
        object.__setattr__(self, "base_speed", speed)
        object.__setattr__(self, "filter_times", (t1, t2))
        object.__setattr__(self, "_unit", unit)
        object.__setattr__(self, "_step_times", step_times)
        object.__setattr__(self, "_steps", steps)
        object.__setattr__(self, "_base_time", 2.0 * ramp + cruise if distance > 0.0 else 0.0)

    @property
    def delay(self) -> float:
        """Lag [s] of the motion behind the unfiltered trapezoid: (T1 + T2) / 2."""
        return 0.5 * sum(self.filter_times)

    @property
    def travel_time(self) -> float:
        """Duration [s] of the motion: the unfiltered trapezoid's plus T1 + T2 (0 if D = 0)."""
        return self._base_time + sum(self.filter_times) if self.distance > 0.0 else 0.0

    @property
    def t_end(self) -> float:
        """Time [s] the load arrives at `end`."""
        return self.t_start + self.travel_time

    @property
    def switch_times(self) -> tuple[float, ...]:
        """Times [s] where the snap jumps: t_i, t_i + T1, t_i + T2, t_i + T1 + T2 (sorted)."""
        if self.distance == 0.0:
            return ()
        t1, t2 = self.filter_times
        shifts = np.array([0.0, t1, t2, t1 + t2])
        return tuple(sorted(set((self._step_times[:, None] + shifts).ravel().tolist())))

    def _path(self, t: np.ndarray, n: int) -> np.ndarray:
        """sum_i c_i G_n(t - t_i): shape t.shape (path position n=2 ... jerk n=-1)."""
        g = _double_box(t[..., None] - self._step_times, n, *self.filter_times)
        # an explicit sum over the 4 steps (not over times): the same rounding for any shape
        return sum((g[..., i] * c for i, c in enumerate(self._steps.tolist())), np.zeros(t.shape))

    def load(self, t: ArrayLike) -> ReferenceSample:
        """Load reference at times `t`; entries t.shape + (3,) [m, m/s, m/s^2]."""
        t = _times(t)
        s, v, a = self._path(t, 2), self._path(t, 1), self._path(t, 0)
        return _along_line(self.start, self.end, self._unit, s, v, a, t >= self.t_end)

    def jerk(self, t: ArrayLike) -> np.ndarray:
        """Jerk [m/s^3] of the load reference at times `t`: shape t.shape + (3,)."""
        t = _times(t)
        j = np.where(t >= self.t_end, 0.0, self._path(t, -1))
        return j[..., None] * self._unit


@dataclass(frozen=True, eq=False)
class CircleReference(ValueEquality, Reference):
    """Constant-speed horizontal circle through `start` (Maneuver 3, Sec. 7).

    Holds at `start` until `t_start`, then goes `laps` times round a circle of `radius` at
    speed 2 pi radius / period, then holds at `start`. The circle always starts heading north
    (+x): "clockwise" seen from above (a positive turn about NED z) puts the centre at
    start + radius (0, 1, 0), east of start; "counterclockwise" puts it at start - radius
    (0, 1, 0). The velocity jumps at the start and at the end of the circle (as in the paper).

    Parameters
    ----------
    start : array_like (3,) [m]
        NED load position where the circle begins and ends.
    radius : float [m], > 0
    period : float [s], > 0
        Time of one lap.
    t_start : float [s], >= 0
    laps : int, >= 1
    direction : {"clockwise", "counterclockwise"}
        Sense of rotation seen from above.
    """

    start: np.ndarray  # (3,) [m] NED; Sec. 7 (Maneuver 3)
    radius: float  # [m] Sec. 7: 50 ft
    period: float  # [s] one lap; Sec. 7: 75 s
    t_start: float  # [s] time the circle begins
    laps: int  # [-] number of laps; Sec. 7: one
    direction: Direction  # sense seen from above
    centre: np.ndarray = field(init=False, compare=False)  # (3,) [m] NED centre

    def __post_init__(self) -> None:
        start = vector3("start", self.start)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "radius", positive("radius", self.radius))
        object.__setattr__(self, "period", positive("period", self.period))
        object.__setattr__(self, "t_start", nonnegative("t_start", self.t_start))
        object.__setattr__(self, "laps", integer("laps", self.laps))
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction: must be one of {DIRECTIONS}, got {self.direction!r}")
        centre = start + self._sense * self.radius * np.array([0.0, 1.0, 0.0])
        centre.setflags(write=False)
        object.__setattr__(self, "centre", centre)

    @property
    def _sense(self) -> float:
        return 1.0 if self.direction == "clockwise" else -1.0

    @property
    def speed(self) -> float:
        """Speed [m/s] along the circle: 2 pi radius / period."""
        return 2.0 * math.pi * self.radius / self.period

    @property
    def t_end(self) -> float:
        """Time [s] the last lap ends."""
        return self.t_start + self.laps * self.period

    @property
    def switch_times(self) -> tuple[float, ...]:
        """Times [s] where the velocity jumps: (t_start, t_end)."""
        return (self.t_start, self.t_end)

    def load(self, t: ArrayLike) -> ReferenceSample:
        """Load reference at times `t`; entries t.shape + (3,) [m, m/s, m/s^2]."""
        t = _times(t)
        tau = t - self.t_start
        on = (tau >= 0.0) & (tau < self.laps * self.period)
        omega = 2.0 * math.pi / self.period
        phi = omega * np.where(on, tau, 0.0)
        sin, cos, r, k = np.sin(phi), np.cos(phi), self.radius, self._sense
        zero = np.zeros_like(phi)
        offset = r * np.stack([sin, k * 2.0 * np.sin(0.5 * phi) ** 2, zero], axis=-1)
        gate = on[..., None]
        velocity = np.where(gate, r * omega * np.stack([cos, k * sin, zero], axis=-1), 0.0)
        acceleration = np.where(gate, r * omega**2 * np.stack([-sin, k * cos, zero], axis=-1), 0.0)
        return ReferenceSample(self.start + offset, velocity, acceleration)
