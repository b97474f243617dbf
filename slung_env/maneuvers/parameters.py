"""The nominal parameters of the paper's maneuvers (Sec. 7, Sec. 9) and of ours (the fast, the
obstacle ones: docs/obstacles.md#the-obstacle-maneuvers); `make_maneuver` overrides."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import ArrayLike

from slung_env.maneuvers.maneuver import Kick
from slung_env.maneuvers.references import Direction
from slung_env.units import FT

__all__ = [
    "LOAD_ALTITUDE",
    "CircleParams",
    "FastWaypointParams",
    "HoverParams",
    "RidgeWaypointParams",
    "SlalomParams",
    "SmoothWaypointParams",
    "WaypointParams",
]

LOAD_ALTITUDE = 20.0  # [m] E: the paper gives none; with the 14 m line the vehicle is at 34 m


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
class FastWaypointParams(WaypointParams):
    """Maneuver 2 flown aggressively (ours, not the paper's); `make_maneuver` overrides."""

    v_max: float = 15.0 * FT  # [m/s] E: largest round speed below the 5 m/s (16.4 ft/s) max_speed
    a_max: float = 6.0 * FT  # [m/s^2] E: 3x Sec. 7's 2 ft/s^2: the load leans 10.6 deg (paper 3.6)
    duration: float = 40.0  # [s] E: 10.8 s of motion (D = 123.9 ft) plus ~24 s to settle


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


@dataclass(frozen=True)
class RidgeWaypointParams(WaypointParams):
    """Maneuver 2 over a wall (ours): a `Wall` across the straight path at its midpoint,
    perpendicular to it, higher than the load flies; `make_maneuver` overrides."""

    wall_length: float = 20.0  # [m] E: 10 m each side of the path, too wide to fly around
    wall_thickness: float = 1.0  # [m] E: a thin ridge, crossed in ~0.3 s at 10 ft/s
    wall_height: float = 23.0  # [m] E: 3 m above the 20 m load: it must climb (plus clearance)
    clearance: float = 1.0  # [m] E: the margin load, line and vehicle keep from the wall


@dataclass(frozen=True)
class SlalomParams(WaypointParams):
    """A straight line north past three poles standing on it, staggered east and west (ours);
    `make_maneuver` overrides."""

    end: ArrayLike = (60.0, 0.0, -LOAD_ALTITUDE)  # (3,) [m] E: 60 m north, room for 3 poles
    duration: float = 55.0  # [s] E: 5 s hover, 24.7 s of motion plus ~25 s to settle
    poles: tuple[tuple[float, float], ...] = (  # (north, east) [m] of each pole's axis; E: every
        (15.0, 1.0),  # 15 m, a quarter of the line; each overlaps the straight reference,
        (30.0, -1.0),  # 1 m east or west of it, so the load must weave: first west of the
        (45.0, 1.0),  # first pole, then east of the second, then west of the third
    )
    pole_radius: float = 1.5  # [m] E: a mast or a tree trunk with its branches
    pole_height: float = 60.0  # [m] E: above the vehicle's 34 m: the only way is around
    clearance: float = 1.0  # [m] E: the margin load, line and vehicle keep from the poles
