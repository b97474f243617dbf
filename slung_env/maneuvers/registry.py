"""The registry of the maneuvers: their names, nominal parameters and `make_maneuver`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, replace
from types import MappingProxyType
from typing import Any

from slung_env.maneuvers.maneuver import Maneuver
from slung_env.maneuvers.parameters import (
    CircleParams,
    FastWaypointParams,
    HoverParams,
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


def _circle(p: CircleParams) -> Maneuver:
    ref = CircleReference(p.start, p.radius, p.period, p.t_start, p.laps, p.direction)
    return Maneuver("circle", ref, p.duration, p.kicks)


_BUILDERS: dict[str, tuple[Any, Callable[[Any], Maneuver]]] = {
    "hover": (HoverParams(), _hover),
    "waypoint": (WaypointParams(), _waypoint),
    "circle": (CircleParams(), _circle),
    "waypoint_smooth": (SmoothWaypointParams(), _waypoint_smooth),
    "waypoint_fast": (FastWaypointParams(), _waypoint_fast),
}
MANEUVER_NAMES: tuple[str, ...] = tuple(_BUILDERS)
MANEUVER_DEFAULTS = MappingProxyType({name: p for name, (p, _) in _BUILDERS.items()})


def make_maneuver(name: str, **overrides: Any) -> Maneuver:
    """Build one of the maneuvers (`MANEUVER_NAMES`) with optional field overrides.

    Parameters
    ----------
    name : {"hover", "waypoint", "circle", "waypoint_smooth", "waypoint_fast"}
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
