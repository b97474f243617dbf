"""The scene's distractors: bright shapes on the ground that are not the lid (Sec. 5.3).

`Renderer.render` draws them under the lid, in order; the detector must reject them.
Positions are NED [m], gray levels in [0, 255].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slung_env._validation import gray_level, positive, vector3

__all__ = ["BrightLine", "BrightPatch", "Distractor", "Glint"]


def _check_disk(disk: BrightPatch | Glint) -> None:
    """Validate a disk distractor in place: its centre as a float triple, radius, gray."""
    object.__setattr__(disk, "centre_ned", tuple(vector3("centre_ned", disk.centre_ned).tolist()))
    positive("radius", disk.radius)
    gray_level("gray", disk.gray)


@dataclass(frozen=True)
class BrightPatch:
    """A large white disk lying horizontally at centre_ned's altitude (snow, a white roof)."""

    centre_ned: tuple[float, float, float]  # [m] NED
    radius: float  # [m]
    gray: float = 245.0  # [gray] E: as white as the lid

    def __post_init__(self) -> None:
        _check_disk(self)


@dataclass(frozen=True)
class Glint:
    """A small bright spot (a specular reflection): a disk of `radius` facing the camera."""

    centre_ned: tuple[float, float, float]  # [m] NED
    radius: float  # [m]
    gray: float = 255.0  # [gray] E: saturated

    def __post_init__(self) -> None:
        _check_disk(self)


@dataclass(frozen=True)
class BrightLine:
    """A straight painted strip (a road marking) from start_ned to end_ned, `width` wide.

    The strip lies in the plane through the segment that contains the horizontal direction
    across it (the ground plane for a horizontal segment); the segment must not be vertical.
    """

    start_ned: tuple[float, float, float]  # [m] NED
    end_ned: tuple[float, float, float]  # [m] NED
    width: float  # [m]
    gray: float = 235.0  # [gray] E: white paint, a little duller than the lid

    def __post_init__(self) -> None:
        a = vector3("start_ned", self.start_ned)
        b = vector3("end_ned", self.end_ned)
        if np.hypot(*(b - a)[:2]) <= 1e-9:
            raise ValueError("end_ned: the line must have a horizontal extent (not vertical)")
        object.__setattr__(self, "start_ned", tuple(float(v) for v in a))
        object.__setattr__(self, "end_ned", tuple(float(v) for v in b))
        positive("width", self.width)
        gray_level("gray", self.gray)


Distractor = BrightPatch | Glint | BrightLine
