"""A maneuver: a load reference, how long to fly it, and the load velocity kicks (Sec. 7.2)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from slung_env._validation import nonnegative, positive, vector3
from slung_env.maneuvers.equality import ValueEquality
from slung_env.maneuvers.references import Reference

__all__ = ["Kick", "Maneuver"]


@dataclass(frozen=True, eq=False)
class Kick(ValueEquality):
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
        object.__setattr__(self, "time", nonnegative("time", self.time))
        object.__setattr__(self, "velocity", vector3("velocity", self.velocity))


@dataclass(frozen=True, eq=False)
class Maneuver(ValueEquality):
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
        duration = positive("duration", self.duration)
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
