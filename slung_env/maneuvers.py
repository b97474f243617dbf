"""The paper's maneuvers (Sec. 7), their load reference trajectories, and the controller's Task.

A `Reference` gives the LOAD reference (position, velocity, acceleration) at any times; the
vehicle reference is the same raised by the cable length (Sec. 7: "identical except for an
offset in the altitude", so it is not dynamically feasible). A `Maneuver` is a reference, a
duration and the velocity kicks the simulator applies to the load (Sec. 7.2). A `Task` is what a
controller may know before it starts: the reference and the nominal parameters, never the kicks.

All times are floats or arrays of any shape; every sample has shape ``t.shape + (3,)``, NED
(x north, y east, z down), SI units. Piecewise definitions are right-continuous: at a switching
time the value of the segment that starts there is returned.

Examples
--------
>>> m = make_maneuver("waypoint")
>>> task = Task.from_maneuver(m)
>>> task.vehicle_reference(np.linspace(0.0, m.duration, 451)).position.shape
(451, 3)
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any, Literal, NamedTuple, get_args

import numpy as np
from numpy.typing import ArrayLike

from slung_env._validation import vector3
from slung_env.units import FT, LB

__all__ = [
    "FT",
    "LB",
    "LOAD_ALTITUDE",
    "MANEUVER_DEFAULTS",
    "MANEUVER_NAMES",
    "CircleParams",
    "CircleReference",
    "HoverParams",
    "HoverReference",
    "Kick",
    "Maneuver",
    "Reference",
    "ReferenceSample",
    "SmoothWaypointParams",
    "SmoothWaypointReference",
    "Task",
    "WaypointParams",
    "WaypointReference",
    "make_maneuver",
]

LOAD_ALTITUDE = 20.0  # [m] E: the paper gives none; with the 14 m line the vehicle is at 34 m

Direction = Literal["clockwise", "counterclockwise"]
DIRECTIONS: tuple[str, ...] = get_args(Direction)


# ----------------------------------------------------------------------------- validation


def _positive(name: str, value: Any) -> float:
    """Return `value` as a float if it is finite and > 0, else raise ValueError naming it."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return v


def _nonnegative(name: str, value: Any) -> float:
    """Return `value` as a float if it is finite and >= 0, else raise ValueError naming it."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
    return v


def _times(t: ArrayLike) -> np.ndarray:
    """Return times `t` as a finite float64 array (any shape), else raise ValueError."""
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"t: must be finite real numbers [s], got {t!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError("t: must be finite real numbers [s], got a non-finite entry")
    return arr


def _values_equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)


def _hashable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return (v.shape, tuple(v.ravel().tolist()))
    return v


class _ValueEquality:
    """Field-wise ==/hash for frozen dataclasses that hold read-only (3,) arrays."""

    __slots__ = ()

    def _compare_key(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in fields(self) if f.compare)  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        mine, theirs = self._compare_key(), other._compare_key()  # type: ignore[attr-defined]
        return all(_values_equal(a, b) for a, b in zip(mine, theirs, strict=True))

    def __hash__(self) -> int:
        return hash((type(self).__qualname__, *(_hashable(v) for v in self._compare_key())))


# ----------------------------------------------------------------------------- references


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
class HoverReference(_ValueEquality, Reference):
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
class WaypointReference(_ValueEquality, Reference):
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
        object.__setattr__(self, "t_start", _nonnegative("t_start", self.t_start))
        v_max = _positive("v_max", self.v_max)
        a_max = _positive("a_max", self.a_max)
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
class SmoothWaypointReference(_ValueEquality, Reference):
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
        object.__setattr__(self, "t_start", _nonnegative("t_start", self.t_start))
        limits = {k: _positive(k, getattr(self, k)) for k in ("v_max", "a_max", "j_max", "s_max")}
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
class CircleReference(_ValueEquality, Reference):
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
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "period", _positive("period", self.period))
        object.__setattr__(self, "t_start", _nonnegative("t_start", self.t_start))
        laps = self.laps
        if isinstance(laps, bool) or not isinstance(laps, int | np.integer) or laps < 1:
            raise ValueError(f"laps: must be an integer >= 1, got {laps!r}")
        object.__setattr__(self, "laps", int(laps))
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


# ----------------------------------------------------------------------------- maneuvers


@dataclass(frozen=True, eq=False)
class Kick(_ValueEquality):
    """At `time` the simulator SETS the load's velocity to `velocity` (Sec. 7.2).

    Parameters
    ----------
    time : float [s], >= 0
    velocity : array_like (3,) [m/s]
        NED load velocity after the kick (stored read-only).
    """

    time: float  # [s] when; Sec. 7.2 (the paper's times are not ours, see HoverParams)
    velocity: np.ndarray  # (3,) [m/s] NED; Sec. 7.2: 5 and 10 ft/s along x

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _nonnegative("time", self.time))
        object.__setattr__(self, "velocity", vector3("velocity", self.velocity))


@dataclass(frozen=True, eq=False)
class Maneuver(_ValueEquality):
    """A reference, how long to fly it, and the load velocity kicks.

    Parameters
    ----------
    name : str
    reference : Reference
        The load reference.
    duration : float [s], > 0
        Episode length.
    kicks : iterable of Kick
        Stored as a tuple sorted by time; times must be distinct and within [0, duration].
    """

    name: str  # maneuver name, e.g. one of MANEUVER_NAMES
    reference: Reference  # load reference; Sec. 7
    duration: float  # [s] episode length
    kicks: tuple[Kick, ...] = ()  # load velocity resets; Sec. 7.2

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: must be a non-empty str, got {self.name!r}")
        if not isinstance(self.reference, Reference):
            raise ValueError(f"reference: expected a Reference, got {type(self.reference)}")
        duration = _positive("duration", self.duration)
        object.__setattr__(self, "duration", duration)
        if not isinstance(self.kicks, Iterable):
            raise ValueError(f"kicks: expected a tuple of Kick, got {self.kicks!r}")
        kicks = tuple(self.kicks)
        for k in kicks:
            if not isinstance(k, Kick):
                raise ValueError(f"kicks: every entry must be a Kick, got {k!r}")
            if k.time > duration:
                raise ValueError(f"kicks: times must lie in [0, duration={duration}], got {k.time}")
        kicks = tuple(sorted(kicks, key=lambda k: k.time))
        times = [k.time for k in kicks]
        if len(set(times)) != len(times):
            raise ValueError(f"kicks: times must be distinct, got {times}")
        object.__setattr__(self, "kicks", kicks)


@dataclass(frozen=True)
class HoverParams:
    """Parameters of Maneuver 1 (hover with load velocity kicks); `make_maneuver` overrides."""

    position: ArrayLike = (0.0, 0.0, -LOAD_ALTITUDE)  # (3,) [m] Sec. 7; altitude E: LOAD_ALTITUDE
    kicks: tuple[Kick, ...] = (
        # Sec. 7.2 uses 5 and 10 ft/s along x; the times are E: 40 s apart so that the 30 s
        # after the second kick of Sec. 7.1 ("12 ft oscillation 30 s after") fit in.
        Kick(10.0, (5.0 * FT, 0.0, 0.0)),
        Kick(50.0, (10.0 * FT, 0.0, 0.0)),
    )
    duration: float = 90.0  # [s] E: 40 s after the second kick


@dataclass(frozen=True)
class WaypointParams:
    """Parameters of Maneuver 2 (way-point); `make_maneuver` overrides."""

    start: ArrayLike = (0.0, 0.0, -LOAD_ALTITUDE)  # (3,) [m] E: origin at LOAD_ALTITUDE
    end: ArrayLike = (46.0 * FT, 115.0 * FT, -LOAD_ALTITUDE)  # (3,) [m] Sec. 7: ~46 ft, ~115 ft
    t_start: float = 5.0  # [s] E: a short hover first, to settle
    v_max: float = 10.0 * FT  # [m/s] Sec. 7: 10 ft/s
    a_max: float = 2.0 * FT  # [m/s^2] Sec. 7: 2 ft/s^2
    duration: float = 45.0  # [s] E: 17.4 s of motion plus ~23 s to settle
    kicks: tuple[Kick, ...] = ()  # Sec. 7: none


@dataclass(frozen=True)
class SmoothWaypointParams(WaypointParams):
    """Maneuver 2 with jerk and snap limits (Sec. 9); `make_maneuver` overrides."""

    j_max: float = 2.0 * FT  # [m/s^3] E: full acceleration in 1 s (Sec. 9 leaves it open)
    s_max: float = 4.0 * FT  # [m/s^4] E: full jerk in 0.5 s (Sec. 9 leaves it open)


@dataclass(frozen=True)
class CircleParams:
    """Parameters of Maneuver 3 (circle); `make_maneuver` overrides."""

    start: ArrayLike = (0.0, 0.0, -LOAD_ALTITUDE)  # (3,) [m] E: origin at LOAD_ALTITUDE
    radius: float = 50.0 * FT  # [m] Sec. 7: 50 ft
    period: float = 75.0  # [s] Sec. 7: one lap per 75 s (4.19 ft/s)
    t_start: float = 5.0  # [s] E: a short hover first, to settle
    laps: int = 1  # [-] Sec. 7: one circle
    direction: Direction = "clockwise"  # E: the paper does not say; starts heading north
    duration: float = 90.0  # [s] E: 75 s lap plus 10 s to settle
    kicks: tuple[Kick, ...] = ()  # Sec. 7: none


def _hover(p: HoverParams) -> Maneuver:
    return Maneuver("hover", HoverReference(p.position), p.duration, p.kicks)


def _waypoint(p: WaypointParams) -> Maneuver:
    ref = WaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max)
    return Maneuver("waypoint", ref, p.duration, p.kicks)


def _waypoint_smooth(p: SmoothWaypointParams) -> Maneuver:
    ref = SmoothWaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max, p.j_max, p.s_max)
    return Maneuver("waypoint_smooth", ref, p.duration, p.kicks)


def _circle(p: CircleParams) -> Maneuver:
    ref = CircleReference(p.start, p.radius, p.period, p.t_start, p.laps, p.direction)
    return Maneuver("circle", ref, p.duration, p.kicks)


_BUILDERS: dict[str, tuple[Any, Callable[[Any], Maneuver]]] = {
    "hover": (HoverParams(), _hover),
    "waypoint": (WaypointParams(), _waypoint),
    "circle": (CircleParams(), _circle),
    "waypoint_smooth": (SmoothWaypointParams(), _waypoint_smooth),
}
MANEUVER_NAMES: tuple[str, ...] = tuple(_BUILDERS)
MANEUVER_DEFAULTS = MappingProxyType({name: p for name, (p, _) in _BUILDERS.items()})


def make_maneuver(name: str, **overrides: Any) -> Maneuver:
    """Build one of the paper's maneuvers (`MANEUVER_NAMES`) with optional field overrides.

    Parameters
    ----------
    name : {"hover", "waypoint", "circle", "waypoint_smooth"}
    **overrides
        Replace fields of the maneuver's parameters (`MANEUVER_DEFAULTS[name]`, e.g.
        ``kicks=()`` or ``radius=20.0``), SI units.

    Returns
    -------
    Maneuver

    Raises
    ------
    ValueError
        For an unknown name or override key (listing the allowed ones) or a bad value.
    """
    if not isinstance(name, str) or name not in _BUILDERS:
        raise ValueError(f"name: unknown maneuver {name!r}; known: {', '.join(MANEUVER_NAMES)}")
    defaults, build = _BUILDERS[name]
    allowed = [f.name for f in fields(defaults)]
    unknown = sorted(set(overrides) - set(allowed))
    if unknown:
        raise ValueError(
            f"{unknown[0]}: not a parameter of maneuver {name!r}; allowed: {', '.join(allowed)}"
        )
    return build(replace(defaults, **overrides))


# ----------------------------------------------------------------------------- task


@dataclass(frozen=True, eq=False)
class Task(_ValueEquality):
    """What a controller may know before it starts (docs/design.md#task); not the kicks.

    Parameters
    ----------
    reference : Reference
        The load reference.
    episode_length : float [s], > 0
    vehicle_mass, load_mass : float [kg], > 0
    cable_length : float [m], > 0
    gravity : float [m/s^2], > 0
    guidance_period : float [s], in (0, episode_length]
    attachment_offset : array_like (3,) [m]
        Body-frame (FRD) vector from the vehicle's centre of mass to the cable hook.
    """

    reference: Reference  # load reference; Sec. 7
    episode_length: float  # [s] the maneuver's duration
    vehicle_mass: float = 64.0  # [kg] Sec. 1
    load_mass: float = 8.4 * LB  # [kg] Sec. 4: 8.4 lb
    cable_length: float = 46.0 * FT  # [m] Sec. 4: 46 ft
    gravity: float = 9.80665  # [m/s^2] standard gravity; E: the paper gives none
    guidance_period: float = 0.1  # [s] Sec. 6.1: dt = 0.1 s
    attachment_offset: np.ndarray = (0.0, 0.0, 0.0)  # (3,) [m] body frame; E: hook at the CoM

    def __post_init__(self) -> None:
        if not isinstance(self.reference, Reference):
            raise ValueError(f"reference: expected a Reference, got {type(self.reference)}")
        for name in ("episode_length", "vehicle_mass", "load_mass", "cable_length", "gravity"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        period = _positive("guidance_period", self.guidance_period)
        if period > self.episode_length:
            raise ValueError(
                f"guidance_period: must lie in (0, episode_length={self.episode_length}], "
                f"got {self.guidance_period!r}"
            )
        object.__setattr__(self, "guidance_period", period)
        offset = vector3("attachment_offset", self.attachment_offset)
        object.__setattr__(self, "attachment_offset", offset)

    @classmethod
    def from_maneuver(cls, maneuver: Maneuver, **nominal: Any) -> Task:
        """Task of `maneuver`: its reference and duration, never its kicks.

        Parameters
        ----------
        maneuver : Maneuver
        **nominal
            Other Task fields (vehicle_mass, load_mass, cable_length, gravity,
            guidance_period, attachment_offset).
        """
        if not isinstance(maneuver, Maneuver):
            raise ValueError(f"maneuver: expected a Maneuver, got {type(maneuver)}")
        allowed = [f.name for f in fields(cls) if f.name not in ("reference", "episode_length")]
        unknown = sorted(set(nominal) - set(allowed))
        if unknown:
            raise ValueError(
                f"{unknown[0]}: not a nominal Task field (reference and episode_length come "
                f"from the maneuver); allowed: {', '.join(allowed)}"
            )
        return cls(reference=maneuver.reference, episode_length=maneuver.duration, **nominal)

    def load_reference(self, t: ArrayLike) -> ReferenceSample:
        """Load reference at times `t` [s]; entries t.shape + (3,) [m, m/s, m/s^2]."""
        return self.reference.load(t)

    def vehicle_reference(self, t: ArrayLike) -> ReferenceSample:
        """Vehicle reference: the load reference raised by the cable length (Sec. 7).

        Position z - cable_length, same velocity and acceleration; entries t.shape + (3,).
        The attachment offset is not applied (the paper's references differ by the altitude
        offset only).
        """
        sample = self.reference.load(t)
        position = sample.position.copy()
        position[..., 2] -= self.cable_length
        return ReferenceSample(position, sample.velocity, sample.acceleration)
