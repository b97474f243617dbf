"""Obstacles on the ground: vertical poles and walls, with exact distance queries
(docs/obstacles.md).

NED metres: x north, y east, z down; the ground is z = 0 and altitude is -z. Every solid is a
vertical prism over a stadium footprint (the points within `radius` of a ground segment) from
the ground up to `height`: a `Pole` is one of zero length, a `Wall` of thickness 2 radius.

Each query is exact up to round-off (docs/obstacles.md#queries-and-their-exactness):

- `signed_distance(points)`: (..., 3) -> (...,) [m], the Euclidean distance to the solid
  outside, minus the distance to its surface inside (negative inside, 0 on the surface);
- `distance_gradient(points)`: (..., 3) -> (..., 3), its gradient: unit length everywhere, the
  unique gradient outside and on faces, a subgradient of the (convex) signed distance on edges
  and kinks (docs/obstacles.md#sign-convention-and-the-gradient);
- `segment_distance(a, b)`: (..., 3) each -> (...,) [m], the minimum of the signed distance
  over the segment a -> b: the distance between segment and solid when they do not meet,
  <= 0 when they do (minus the deepest penetration along the segment).

The compiled kernels `prism_distance` and `prism_segment_distance` take one row of
`Obstacles.table` (`ROW_FIELDS`), so numba code (planners, the batched env) can call them.

`body_clearance` is the clearance of the whole system: the load (a sphere of `LOAD_RADIUS`
about its centre), the line (the segment hook -> load centre) and the vehicle (a sphere of
`VEHICLE_RADIUS` about its centre), the smallest of the three
(docs/obstacles.md#the-clearance-of-the-vehicle-the-line-and-the-load).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from slung_env._validation import finite_array, nonnegative, positive, vectors
from slung_env.maneuvers.equality import ValueEquality
from slung_env.sim.load import LoadParams

__all__ = [
    "BISECTIONS",
    "BODIES",
    "LOAD_RADIUS",
    "NO_OBSTACLES",
    "ROW_FIELDS",
    "VEHICLE_RADIUS",
    "BodyClearance",
    "Clearance",
    "Obstacle",
    "Obstacles",
    "Pole",
    "Wall",
    "body_clearance",
    "prism_distance",
    "prism_segment_distance",
]

# One obstacle as a row of floats, what the compiled kernels take: the footprint's ground
# segment (north, east) [m] from start to end, its radius [m] and the height [m].
ROW_FIELDS = ("start_north", "start_east", "end_north", "end_east", "radius", "height")
# Bisection steps of `prism_segment_distance`: the minimizer is bracketed to 2^-64 of the
# segment, below a float64 ulp of t in [0.5, 1].
BISECTIONS = 64
# The bodies that must clear the obstacles, as `body_clearance` names them (the order breaks
# ties).
BODIES = ("load", "line", "vehicle")
# [m] the vehicle's sphere about its CoM: the rotor radius, docs/parameters.md#vehicle (R)
VEHICLE_RADIUS = 1.56
# [m] 0.173: the default bucket's bounding sphere, sqrt((D/2)^2 + (H/2)^2) of LoadParams' D, H
LOAD_RADIUS = math.hypot(0.5 * LoadParams().diameter, 0.5 * LoadParams().height)


# ------------------------------------------------------------------------------- kernels


@njit(cache=True)
def _radial(hx, hy, fx, fy):
    """(|h|, h / |h|) of a horizontal offset h [m], the direction (fx, fy) when h = 0."""
    dh = math.hypot(hx, hy)
    if dh > 0.0:
        return dh, hx / dh, hy / dh
    return dh, fx, fy


@njit(cache=True)
def prism_distance(px, py, pz, row):
    """Signed distance [m] of the point (px, py, pz) NED to the solid of `row` (ROW_FIELDS)
    and its gradient: returns (d, gx, gy, gz), |g| = 1."""
    ax, ay, bx, by, radius, height = row[0], row[1], row[2], row[3], row[4], row[5]
    ux = bx - ax
    uy = by - ay
    length2 = ux * ux + uy * uy
    # the horizontal distance dh to the footprint's segment and its direction (nx, ny)
    if length2 > 0.0:
        inv = 1.0 / math.sqrt(length2)
        perp_x = -uy * inv  # to the right of start -> end seen from above (north up, east right)
        perp_y = ux * inv
        s = ((px - ax) * ux + (py - ay) * uy) / length2
        if s <= 0.0 or s >= 1.0:  # nearest to an end
            ex, ey = (ax, ay) if s <= 0.0 else (bx, by)
            dh, nx, ny = _radial(px - ex, py - ey, perp_x, perp_y)
        else:
            # beside the segment the offset is perpendicular by construction, so that the
            # direction stays a subgradient even at round-off distance from the segment
            c = (px - ax) * perp_x + (py - ay) * perp_y
            dh = abs(c)
            if c >= 0.0:
                nx, ny = perp_x, perp_y
            else:
                nx, ny = -perp_x, -perp_y
    else:
        dh, nx, ny = _radial(px - ax, py - ay, 1.0, 0.0)  # on a pole's axis: north
    rho = dh - radius  # signed horizontal distance to the footprint
    altitude = -pz
    # signed vertical distance dv to [0, height] of altitude, and its derivative sv along z
    if altitude >= 0.5 * height:  # at or above mid-height: to the top, up is -z
        dv, sv = altitude - height, -1.0
    else:  # to the ground
        dv, sv = pz, 1.0
    if rho > 0.0 or dv > 0.0:
        oh = max(rho, 0.0)
        ov = max(dv, 0.0)
        d = math.hypot(oh, ov)
        return d, nx * (oh / d), ny * (oh / d), sv * (ov / d)
    if rho >= dv:  # inside (or on the surface): the nearer face, the side on a tie
        return rho, nx, ny, 0.0
    return dv, 0.0, 0.0, sv


@njit(cache=True)
def prism_segment_distance(ax, ay, az, bx, by, bz, row):
    """Minimum [m] of the signed distance to the solid of `row` over the segment a -> b (NED).

    The signed distance of a convex solid is convex, so along the segment its derivative (the
    gradient dotted with b - a, any subgradient at a kink) is non-decreasing: bisection on its
    sign brackets the minimizer to 2^-BISECTIONS of the segment, and the 1-Lipschitz distance
    is then within |b - a| 2^-BISECTIONS of the minimum (plus round-off).
    """
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    f0, gx, gy, gz = prism_distance(ax, ay, az, row)
    slope0 = gx * dx + gy * dy + gz * dz
    f1, gx, gy, gz = prism_distance(bx, by, bz, row)
    # never above an end's own distance, even by round-off: an end inside gives <= 0
    f_ends = min(f0, f1)
    if slope0 >= 0.0 or gx * dx + gy * dy + gz * dz <= 0.0:  # the minimum is at an end
        return f_ends
    lo, hi, f_lo, f_hi = 0.0, 1.0, f0, f1
    for _ in range(BISECTIONS):
        t = 0.5 * (lo + hi)
        if t <= lo or t >= hi:
            break
        f, gx, gy, gz = prism_distance(ax + t * dx, ay + t * dy, az + t * dz, row)
        if gx * dx + gy * dy + gz * dz < 0.0:
            lo, f_lo = t, f
        else:
            hi, f_hi = t, f
    return min(min(f_lo, f_hi), f_ends)


@njit(cache=True)
def _points_kernel(points, table, distance, index, gradient):
    """distance (n,), index (n,), gradient (n, 3) <- the nearest row of table (k, 6) to each of
    points (n, 3); +inf, -1 and 0 when k = 0. Ties go to the lowest index."""
    for i in range(points.shape[0]):
        best, best_j, g0, g1, g2 = np.inf, -1, 0.0, 0.0, 0.0
        for j in range(table.shape[0]):
            d, gx, gy, gz = prism_distance(points[i, 0], points[i, 1], points[i, 2], table[j])
            if d < best:
                best, best_j, g0, g1, g2 = d, j, gx, gy, gz
        distance[i] = best
        index[i] = best_j
        gradient[i, 0] = g0
        gradient[i, 1] = g1
        gradient[i, 2] = g2


@njit(cache=True)
def _segments_kernel(a, b, table, distance, index):
    """distance (n,), index (n,) <- the nearest row of table (k, 6) to each segment
    a[i] -> b[i] (n, 3 each); +inf and -1 when k = 0. Ties go to the lowest index."""
    for i in range(a.shape[0]):
        best, best_j = np.inf, -1
        a0, a1, a2, b0, b1, b2 = a[i, 0], a[i, 1], a[i, 2], b[i, 0], b[i, 1], b[i, 2]
        for j in range(table.shape[0]):
            d = prism_segment_distance(a0, a1, a2, b0, b1, b2, table[j])
            if d < best:
                best, best_j = d, j
        distance[i] = best
        index[i] = best_j


# ------------------------------------------------------------------------------- queries


def _points_query(table: np.ndarray, points: ArrayLike, name: str = "points"):
    """(distance (...,), index (...,), gradient (..., 3)) of points (..., 3) against table."""
    p = vectors(name, points)
    flat = np.ascontiguousarray(p.reshape(-1, 3))
    n = flat.shape[0]
    distance, index, gradient = np.empty(n), np.empty(n, dtype=np.int64), np.empty((n, 3))
    _points_kernel(flat, table, distance, index, gradient)
    lead = p.shape[:-1]
    return distance.reshape(lead), index.reshape(lead), gradient.reshape(p.shape)


def _segments_query(table: np.ndarray, a: ArrayLike, b: ArrayLike):
    """(distance (...,), index (...,)) of segments a -> b ((..., 3) each, broadcast)."""
    a, b = vectors("a", a), vectors("b", b)
    try:
        a, b = np.broadcast_arrays(a, b)
    except ValueError:
        raise ValueError(f"a, b: shapes {a.shape} and {b.shape} do not broadcast") from None
    fa = np.ascontiguousarray(a.reshape(-1, 3))
    fb = np.ascontiguousarray(b.reshape(-1, 3))
    n = fa.shape[0]
    distance, index = np.empty(n), np.empty(n, dtype=np.int64)
    _segments_kernel(fa, fb, table, distance, index)
    lead = a.shape[:-1]
    return distance.reshape(lead), index.reshape(lead)


def _ground_point(name: str, value: Any) -> np.ndarray:
    """`value` as a read-only finite (2,) array (north, east) [m], else ValueError."""
    arr = finite_array(name, value, shape=(2,))
    arr.setflags(write=False)
    return arr


def _name(value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"name: must be a non-empty str, got {value!r}")
    return value


class _Solid(ValueEquality):
    """The queries every obstacle shares; subclasses set `_table` (1, 6) in __post_init__."""

    __slots__ = ()
    _table: np.ndarray

    @property
    def row(self) -> np.ndarray:
        """(6,) read-only: the obstacle as the compiled kernels take it (ROW_FIELDS)."""
        return self._table[0]

    def signed_distance(self, points: ArrayLike) -> np.ndarray:
        """Signed distance (...,) [m] of points (..., 3) NED [m]; negative inside."""
        return _points_query(self._table, points)[0]

    def distance_gradient(self, points: ArrayLike) -> np.ndarray:
        """Gradient (..., 3) of the signed distance at points (..., 3) NED [m]; unit length."""
        return _points_query(self._table, points)[2]

    def segment_distance(self, a: ArrayLike, b: ArrayLike) -> np.ndarray:
        """Minimum signed distance (...,) [m] over the segments a -> b ((..., 3) NED each, [m],
        broadcast): their distance to the solid, <= 0 when they meet it."""
        return _segments_query(self._table, a, b)[0]


def _table(row: tuple[float, ...]) -> np.ndarray:
    table = np.array([row], dtype=np.float64)
    table.setflags(write=False)
    return table


@dataclass(frozen=True, eq=False, repr=False)
class Pole(_Solid):
    """A vertical cylinder standing on the ground (a mast, a tree, a tower).

    Parameters
    ----------
    center : array_like (2,) [m]
        (north, east) of its axis.
    radius : float [m], > 0
    height : float [m], > 0
        Its top is at altitude `height` (z = -height).
    name : str, non-empty
    """

    center: np.ndarray  # (2,) [m] (north, east)
    radius: float  # [m]
    height: float  # [m] top altitude
    name: str
    _table: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _ground_point("center", self.center))
        object.__setattr__(self, "radius", positive("radius", self.radius, "[m]"))
        object.__setattr__(self, "height", positive("height", self.height, "[m]"))
        object.__setattr__(self, "name", _name(self.name))
        n, e = self.center
        object.__setattr__(self, "_table", _table((n, e, n, e, self.radius, self.height)))

    def __repr__(self) -> str:
        return (
            f"Pole(center={tuple(self.center.tolist())}, radius={self.radius}, "
            f"height={self.height}, name={self.name!r})"
        )


@dataclass(frozen=True, eq=False, repr=False)
class Wall(_Solid):
    """A vertical slab standing on the ground (a wall, a ridge) that a load must clear over
    the top: the points within thickness / 2 of the ground segment start -> end horizontally
    (a stadium footprint with round ends), from the ground up to `height`. start == end is a
    pole of radius thickness / 2.

    Parameters
    ----------
    start, end : array_like (2,) [m]
        (north, east) of the segment's ends.
    thickness : float [m], > 0
    height : float [m], > 0
    name : str, non-empty
    """

    start: np.ndarray  # (2,) [m] (north, east)
    end: np.ndarray  # (2,) [m] (north, east)
    thickness: float  # [m] the footprint's width (twice its radius)
    height: float  # [m] top altitude
    name: str
    _table: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _ground_point("start", self.start))
        object.__setattr__(self, "end", _ground_point("end", self.end))
        object.__setattr__(self, "thickness", positive("thickness", self.thickness, "[m]"))
        object.__setattr__(self, "height", positive("height", self.height, "[m]"))
        object.__setattr__(self, "name", _name(self.name))
        (sn, se), (en, ee) = self.start, self.end
        table = _table((sn, se, en, ee, 0.5 * self.thickness, self.height))
        object.__setattr__(self, "_table", table)

    @property
    def length(self) -> float:
        """Length [m] of the ground segment (the footprint is thickness longer)."""
        return float(np.hypot(*(self.end - self.start)))

    def __repr__(self) -> str:
        return (
            f"Wall(start={tuple(self.start.tolist())}, end={tuple(self.end.tolist())}, "
            f"thickness={self.thickness}, height={self.height}, name={self.name!r})"
        )


Obstacle = Pole | Wall


class Clearance(NamedTuple):
    """The nearest obstacle to each query, shapes (...,) each."""

    distance: np.ndarray  # [m] signed distance to it (+inf when there is none)
    index: np.ndarray  # int: its position in Obstacles.items (-1 when there is none)
    name: np.ndarray  # str: its name ("" when there is none)


@dataclass(frozen=True)
class Obstacles:
    """A set of obstacles, queried as one: each query is the minimum over them.

    Parameters
    ----------
    items : iterable of Pole or Wall
        Stored as a tuple; names must be distinct. May be empty (no obstacle: distances are
        +inf).
    """

    items: tuple[Obstacle, ...] = ()
    table: np.ndarray = field(init=False, repr=False, compare=False)  # (k, 6) ROW_FIELDS

    def __post_init__(self) -> None:
        if not isinstance(self.items, Iterable) or isinstance(self.items, str | Pole | Wall):
            raise ValueError(f"items: expected an iterable of Pole or Wall, got {self.items!r}")
        items = tuple(self.items)
        names: set[str] = set()
        for item in items:
            if not isinstance(item, Pole | Wall):
                raise ValueError(f"items: every entry must be a Pole or a Wall, got {item!r}")
            if item.name in names:
                raise ValueError(f"items: names must be distinct, {item.name!r} repeats")
            names.add(item.name)
        table = np.array([item.row for item in items], dtype=np.float64).reshape(-1, 6)
        table.setflags(write=False)
        object.__setattr__(self, "items", items)
        object.__setattr__(self, "table", table)

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self) -> Iterator[Obstacle]:
        return iter(self.items)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(item.name for item in self.items)

    def _names_of(self, index: np.ndarray) -> np.ndarray:
        names = np.array([*self.names, ""])  # index -1 (no obstacle) picks ""
        return names[index]

    def signed_distance(self, points: ArrayLike) -> np.ndarray:
        """Signed distance (...,) [m] of points (..., 3) NED [m] to the nearest obstacle."""
        return _points_query(self.table, points)[0]

    def distance_gradient(self, points: ArrayLike) -> np.ndarray:
        """Gradient (..., 3) of `signed_distance`: the nearest obstacle's (lowest index on a
        tie), zero when there is none."""
        return _points_query(self.table, points)[2]

    def segment_distance(self, a: ArrayLike, b: ArrayLike) -> np.ndarray:
        """Minimum signed distance (...,) [m] over the segments a -> b ((..., 3) NED each,
        broadcast) to the nearest obstacle: <= 0 when a segment meets one."""
        return _segments_query(self.table, a, b)[0]

    def clearance(self, points: ArrayLike) -> Clearance:
        """The nearest obstacle to each of points (..., 3) NED [m]: distance, index, name."""
        distance, index, _ = _points_query(self.table, points)
        return Clearance(distance, index, self._names_of(index))

    def segment_clearance(self, a: ArrayLike, b: ArrayLike) -> Clearance:
        """The nearest obstacle to each segment a -> b ((..., 3) NED each, [m], broadcast): its
        segment distance (<= 0 when the segment meets it), index and name."""
        distance, index = _segments_query(self.table, a, b)
        return Clearance(distance, index, self._names_of(index))

    def check_path(self, points: ArrayLike, margin: float = 0.0, what: str = "path") -> None:
        """Raise ValueError naming `what` and the obstacle if any of points (..., 3) NED [m]
        has a signed distance <= margin [m] (>= 0) to an obstacle: inside it, on it, or
        within the margin. A maneuver calls it on its start and goal."""
        margin = nonnegative("margin", margin, "[m]")
        distance, index, _ = _points_query(self.table, points, what)
        if distance.size == 0:
            return
        k = int(np.argmin(distance))
        d = float(distance.flat[k])
        if d > margin:
            return
        p = vectors(what, points).reshape(-1, 3)[k]
        where = f"point {k} " if distance.ndim > 0 else ""
        if d < 0.0:
            how = f"{-d:.3g} m inside"
        elif d == 0.0:
            how = "on the surface of"
        else:
            how = f"{d:.3g} m from"
        raise ValueError(
            f"{what}: {where}({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m NED is {how} obstacle "
            f"{self.items[int(index.flat[k])].name!r}; it must be more than {margin:g} m clear"
        )


NO_OBSTACLES = Obstacles()  # the empty set: the default of Maneuver and Task (the paper's)


class BodyClearance(NamedTuple):
    """The smallest clearance of the load, the line and the vehicle (`body_clearance`)."""

    clearance: float  # [m] < 0 in contact; +inf without obstacles
    body: str  # which: "load", "line" or "vehicle" ("" without obstacles)
    obstacle: str  # the nearest obstacle's name ("" without obstacles)


def body_clearance(
    obstacles: Obstacles,
    vehicle_position: ArrayLike,
    hook_position: ArrayLike,
    load_position: ArrayLike,
) -> BodyClearance:
    """The clearance [m] of the vehicle, its line and its load from `obstacles`: the smallest of

    - the load's: signed distance of its centre minus `LOAD_RADIUS`,
    - the line's: the segment distance of hook -> load centre,
    - the vehicle's: signed distance of its centre minus `VEHICLE_RADIUS`,

    with which body it is and the obstacle's name; ties go to the first of `BODIES`. Negative
    means contact. (inf, "", "") without obstacles.

    Parameters
    ----------
    obstacles : Obstacles
    vehicle_position, hook_position, load_position : array_like (3,) [m]
        NED: the vehicle's centre of mass, the line's attachment on it, the load's centre of mass.
    """
    if not isinstance(obstacles, Obstacles):
        raise ValueError(f"obstacles: expected an Obstacles, got {type(obstacles).__name__}")
    vehicle = finite_array("vehicle_position", vehicle_position, shape=(3,))
    hook = finite_array("hook_position", hook_position, shape=(3,))
    load = finite_array("load_position", load_position, shape=(3,))
    if len(obstacles) == 0:
        return BodyClearance(math.inf, "", "")
    table = obstacles.table
    points = np.ascontiguousarray(np.stack([load, vehicle]))
    distance, index = np.empty(2), np.empty(2, dtype=np.int64)
    _points_kernel(points, table, distance, index, np.empty((2, 3)))
    line, line_index = np.empty(1), np.empty(1, dtype=np.int64)
    _segments_kernel(hook[None], np.ascontiguousarray(load[None]), table, line, line_index)
    candidates = (
        (float(distance[0]) - LOAD_RADIUS, int(index[0])),
        (float(line[0]), int(line_index[0])),
        (float(distance[1]) - VEHICLE_RADIUS, int(index[1])),
    )
    k = min(range(3), key=lambda i: candidates[i][0])  # the first on a tie
    value, j = candidates[k]
    return BodyClearance(value, BODIES[k], obstacles.items[j].name)
