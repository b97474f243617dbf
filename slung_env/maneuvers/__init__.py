"""The paper's maneuvers (Sec. 7), their load reference trajectories, and the controller's Task.

A `Reference` gives the LOAD reference (position, velocity, acceleration) at any times; the
vehicle reference is the same raised by the cable length (Sec. 7: "identical except for an
offset in the altitude", so it is not dynamically feasible). A `Maneuver` is a reference, a
duration, the velocity kicks the simulator applies to the load (Sec. 7.2) and the obstacles with
the clearance to keep from them (none in the paper's). A `Task` is what a controller may know
before it starts: the reference, the obstacles and the nominal parameters, never the kicks.

All times are floats or arrays of any shape; every sample has shape ``t.shape + (3,)``, NED
(x north, y east, z down), SI units. Piecewise definitions are right-continuous: at a switching
time the value of the segment that starts there is returned.

The package's modules, one concept each: `references` (the load reference trajectories),
`maneuver` (`Kick`, `Maneuver`), `obstacles` (poles, walls and their distances),
`parameters` (each maneuver's nominal parameters), `registry` (`make_maneuver` and the names),
`task` (`Task`) and `equality` (the value equality of their frozen dataclasses). Every public
name is importable from here.

Examples
--------
>>> m = make_maneuver("waypoint")
>>> task = Task.from_maneuver(m)
>>> task.vehicle_reference(np.linspace(0.0, m.duration, 451)).position.shape
(451, 3)
"""

from slung_env.maneuvers.maneuver import VEHICLE_ABOVE_LOAD, Kick, Maneuver
from slung_env.maneuvers.obstacles import (
    LOAD_RADIUS,
    NO_OBSTACLES,
    VEHICLE_RADIUS,
    BodyClearance,
    Clearance,
    Obstacles,
    Pole,
    Wall,
    body_clearance,
)
from slung_env.maneuvers.parameters import (
    LOAD_ALTITUDE,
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
    Reference,
    ReferenceSample,
    SmoothWaypointReference,
    WaypointReference,
)
from slung_env.maneuvers.registry import MANEUVER_DEFAULTS, MANEUVER_NAMES, make_maneuver
from slung_env.maneuvers.task import Task
from slung_env.units import FT, LB

__all__ = [
    "FT",
    "LB",
    "LOAD_ALTITUDE",
    "LOAD_RADIUS",
    "MANEUVER_DEFAULTS",
    "MANEUVER_NAMES",
    "NO_OBSTACLES",
    "VEHICLE_ABOVE_LOAD",
    "VEHICLE_RADIUS",
    "BodyClearance",
    "CircleParams",
    "CircleReference",
    "Clearance",
    "FastWaypointParams",
    "HoverParams",
    "HoverReference",
    "Kick",
    "Maneuver",
    "Obstacles",
    "Pole",
    "Reference",
    "ReferenceSample",
    "RidgeWaypointParams",
    "SlalomParams",
    "SmoothWaypointParams",
    "SmoothWaypointReference",
    "Task",
    "Wall",
    "WaypointParams",
    "WaypointReference",
    "body_clearance",
    "make_maneuver",
]
