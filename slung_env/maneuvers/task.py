"""`Task`: what a controller may know before it starts (docs/design.md#task)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from slung_env import GUIDANCE_PERIOD
from slung_env._validation import nonnegative, positive, vector3
from slung_env.maneuvers.equality import ValueEquality
from slung_env.maneuvers.maneuver import Maneuver
from slung_env.maneuvers.obstacles import NO_OBSTACLES, Obstacles
from slung_env.maneuvers.references import Reference, ReferenceSample
from slung_env.sim.command_limits import DEFAULT_COMMAND_LIMITS, CommandLimits
from slung_env.sim.lumped_drag import LOAD_DRAG
from slung_env.units import FT, LB

__all__ = ["Task"]


@dataclass(frozen=True, eq=False)
class Task(ValueEquality):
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
    load_drag : float [kg/m], >= 0
        c of the bucket's and the line's horizontal drag lumped at the load, F = c |r| r with
        r the air velocity relative to the load (slung_env.sim.lumped_drag).
    command_limits : CommandLimits
        What the vehicle's flight controller can fly: the environment saturates commands
        beyond them (slung_env.sim.command_limits); planners plan inside them.
    obstacles : Obstacles
        The maneuver's obstacles (none by default; docs/obstacles.md).
    clearance : float [m], >= 0
        The margin the load, the line and the vehicle should keep from them (the maneuver's).
    """

    reference: Reference  # load reference; Sec. 7
    episode_length: float  # [s] the maneuver's duration
    vehicle_mass: float = 64.0  # [kg] Sec. 1
    load_mass: float = 8.4 * LB  # [kg] Sec. 4: 8.4 lb
    cable_length: float = 46.0 * FT  # [m] Sec. 4: 46 ft
    gravity: float = 9.80665  # [m/s^2] standard gravity; E: the paper gives none
    guidance_period: float = GUIDANCE_PERIOD  # [s] Sec. 6.1: dt = 0.1 s
    attachment_offset: np.ndarray = (0.0, 0.0, 0.0)  # (3,) [m] body frame; E: hook at the CoM
    load_drag: float = LOAD_DRAG  # [kg/m] bucket + half the line (sim.lumped_drag); E
    command_limits: CommandLimits = DEFAULT_COMMAND_LIMITS  # the default vehicle's
    obstacles: Obstacles = NO_OBSTACLES  # the maneuver's; none in the paper
    clearance: float = 0.0  # [m] the maneuver's margin from the obstacles

    def __post_init__(self) -> None:
        if not isinstance(self.reference, Reference):
            raise ValueError(f"reference: expected a Reference, got {type(self.reference)}")
        for name in ("episode_length", "vehicle_mass", "load_mass", "cable_length", "gravity"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        period = positive("guidance_period", self.guidance_period)
        if period > self.episode_length:
            raise ValueError(
                f"guidance_period: must lie in (0, episode_length={self.episode_length}], "
                f"got {self.guidance_period!r}"
            )
        object.__setattr__(self, "guidance_period", period)
        drag = self.load_drag
        if not (isinstance(drag, int | float | np.floating) and np.isfinite(drag) and drag >= 0):
            raise ValueError(f"load_drag: must be a finite number >= 0 [kg/m], got {drag!r}")
        object.__setattr__(self, "load_drag", float(drag))
        if not isinstance(self.command_limits, CommandLimits):
            raise ValueError(
                f"command_limits: expected a CommandLimits, got {type(self.command_limits)}"
            )
        offset = vector3("attachment_offset", self.attachment_offset)
        object.__setattr__(self, "attachment_offset", offset)
        if not isinstance(self.obstacles, Obstacles):
            raise ValueError(
                f"obstacles: expected an Obstacles, got {type(self.obstacles).__name__} "
                f"{self.obstacles!r}"
            )
        object.__setattr__(self, "clearance", nonnegative("clearance", self.clearance, "[m]"))

    @classmethod
    def from_maneuver(cls, maneuver: Maneuver, **nominal: Any) -> Task:
        """Task of `maneuver`: its reference, duration, obstacles and clearance, never its kicks.

        Parameters
        ----------
        maneuver : Maneuver
        **nominal
            Other Task fields (vehicle_mass, load_mass, cable_length, gravity,
            guidance_period, attachment_offset, load_drag, command_limits).
        """
        if not isinstance(maneuver, Maneuver):
            raise ValueError(f"maneuver: expected a Maneuver, got {type(maneuver)}")
        own = ("reference", "episode_length", "obstacles", "clearance")
        allowed = [f.name for f in fields(cls) if f.name not in own]
        unknown = sorted(set(nominal) - set(allowed))
        if unknown:
            raise ValueError(
                f"{unknown[0]}: not a nominal Task field (reference, episode_length, obstacles "
                f"and clearance come from the maneuver); allowed: {', '.join(allowed)}"
            )
        return cls(
            reference=maneuver.reference,
            episode_length=maneuver.duration,
            obstacles=maneuver.obstacles,
            clearance=maneuver.clearance,
            **nominal,
        )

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
