"""The registry of the maneuvers: their names, nominal parameters and `make_maneuver`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from slung_env.maneuvers.maneuver import Maneuver
from slung_env.maneuvers.obstacles import Obstacles, Pole, Wall
from slung_env.maneuvers.parameters import (
    CircleParams,
    FastWaypointParams,
    HoverParams,
    RidgeWaypointParams,
    SlalomParams,
    SmoothWaypointParams,
    WaypointParams,
)
from slung_env.maneuvers.references import (
    CircleReference,
    HoverReference,
    SmoothWaypointReference,
    WaypointReference,
)

__all__ = ["MANEUVER_DEFAULTS", "MANEUVER_NAMES", "make_maneuver"]


def _hover(p: HoverParams) -> Maneuver:
    return Maneuver("hover", HoverReference(p.position), p.duration, p.kicks)


def _waypoint(p: WaypointParams) -> Maneuver:
    ref = WaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max)
    return Maneuver("waypoint", ref, p.duration, p.kicks)


def _waypoint_smooth(p: SmoothWaypointParams) -> Maneuver:
    ref = SmoothWaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max, p.j_max, p.s_max)
    return Maneuver("waypoint_smooth", ref, p.duration, p.kicks)


def _waypoint_fast(p: FastWaypointParams) -> Maneuver:
    ref = WaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max)
    return Maneuver("waypoint_fast", ref, p.duration, p.kicks)


def _waypoint_ridge(p: RidgeWaypointParams) -> Maneuver:
    ref = WaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max)
    along = ref.end[:2] - ref.start[:2]
    if not np.any(along):
        raise ValueError(
            f"end: must differ from start horizontally (the wall stands across the path), got "
            f"start {tuple(ref.start.tolist())} and end {tuple(ref.end.tolist())}"
        )
    along /= np.linalg.norm(along)
    middle = 0.5 * (ref.start[:2] + ref.end[:2])
    half = 0.5 * p.wall_length * np.array([-along[1], along[0]])  # perpendicular, horizontal
    wall = Wall(middle - half, middle + half, p.wall_thickness, p.wall_height, "ridge")
    return Maneuver("waypoint_ridge", ref, p.duration, p.kicks, Obstacles((wall,)), p.clearance)


def _slalom(p: SlalomParams) -> Maneuver:
    ref = WaypointReference(p.start, p.end, p.t_start, p.v_max, p.a_max)
    poles = tuple(
        Pole(center, p.pole_radius, p.pole_height, f"pole {i}")
        for i, center in enumerate(p.poles, start=1)
    )
    return Maneuver("slalom", ref, p.duration, p.kicks, Obstacles(poles), p.clearance)


def _circle(p: CircleParams) -> Maneuver:
    ref = CircleReference(p.start, p.radius, p.period, p.t_start, p.laps, p.direction)
    return Maneuver("circle", ref, p.duration, p.kicks)


_BUILDERS: dict[str, tuple[Any, Callable[[Any], Maneuver]]] = {
    "hover": (HoverParams(), _hover),
    "waypoint": (WaypointParams(), _waypoint),
    "circle": (CircleParams(), _circle),
    "waypoint_smooth": (SmoothWaypointParams(), _waypoint_smooth),
    "waypoint_fast": (FastWaypointParams(), _waypoint_fast),
    "waypoint_ridge": (RidgeWaypointParams(), _waypoint_ridge),
    "slalom": (SlalomParams(), _slalom),
}
MANEUVER_NAMES: tuple[str, ...] = tuple(_BUILDERS)
MANEUVER_DEFAULTS = MappingProxyType({name: p for name, (p, _) in _BUILDERS.items()})


def make_maneuver(name: str, **overrides: Any) -> Maneuver:
    """Build one of the maneuvers (`MANEUVER_NAMES`) with optional field overrides.

    Parameters
    ----------
    name : {"hover", "waypoint", "circle", "waypoint_smooth", "waypoint_fast", "waypoint_ridge",
            "slalom"}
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
