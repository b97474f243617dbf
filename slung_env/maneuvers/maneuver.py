"""A maneuver: a load reference, how long to fly it, the load velocity kicks (Sec. 7.2), and
the obstacles to fly around (docs/obstacles.md#obstacles-in-maneuvers)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from slung_env._validation import nonnegative, positive, vector3
from slung_env.maneuvers.equality import ValueEquality
from slung_env.maneuvers.obstacles import (
    LOAD_RADIUS,
    NO_OBSTACLES,
    VEHICLE_RADIUS,
    Obstacles,
)
from slung_env.maneuvers.references import Reference
from slung_env.sim.cable import CableParams
from slung_env.sim.load import LoadParams

__all__ = ["VEHICLE_ABOVE_LOAD", "Kick", "Maneuver"]

# [m] 14.15: the vehicle above the load in the start and goal checks, the default line plus the
# bucket's lid-to-CoM (the env's Task.cable_length, the vehicle reference's offset)
VEHICLE_ABOVE_LOAD = CableParams().length + LoadParams().attachment_height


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
    obstacles : Obstacles
        What stands in the way (none by default). The start (the load reference at t = 0) and
        the goal (at min(reference.t_end, duration)) must be clear: the load there by more than
        `clearance` + LOAD_RADIUS, the vehicle VEHICLE_ABOVE_LOAD above it by more than
        `clearance` + VEHICLE_RADIUS; else ValueError naming the point and the obstacle.
    clearance : float [m], >= 0
        The margin the load, the line and the vehicle must keep from the obstacles: a target
        for the planners, not a failure (the env terminates on contact, clearance < 0).
    """

    name: str  # maneuver name, e.g. one of MANEUVER_NAMES
    reference: Reference  # load reference; Sec. 7
    duration: float  # [s] episode length
    kicks: tuple[Kick, ...] = ()  # load velocity resets; Sec. 7.2
    obstacles: Obstacles = NO_OBSTACLES  # poles and walls on the ground; none in the paper
    clearance: float = 0.0  # [m] the margin to keep from them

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
        if not isinstance(self.obstacles, Obstacles):
            raise ValueError(
                f"obstacles: expected an Obstacles, got {type(self.obstacles).__name__} "
                f"{self.obstacles!r}"
            )
        object.__setattr__(self, "clearance", nonnegative("clearance", self.clearance, "[m]"))
        if len(self.obstacles):
            self._check_ends()

    def _check_ends(self) -> None:
        """ValueError if an obstacle overlaps the start or the goal (see the class docstring)."""
        t_goal = min(self.reference.t_end, self.duration)
        for what, t in (("start", 0.0), ("goal", t_goal)):
            load = self.reference.load(t).position
            vehicle = load - np.array([0.0, 0.0, VEHICLE_ABOVE_LOAD])
            where = f"at t = {t:g} s"
            self.obstacles.check_path(
                load, self.clearance + LOAD_RADIUS, f"obstacles: the {what}'s load {where}"
            )
            self.obstacles.check_path(
                vehicle, self.clearance + VEHICLE_RADIUS, f"obstacles: the {what}'s vehicle {where}"
            )
