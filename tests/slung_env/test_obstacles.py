"""Obstacles: signed distance, gradient and segment distance against independent references
(a closest-point formula, sampling of the surface, finite differences, golden-section search),
validation and the path check."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from slung_env.maneuvers.obstacles import (
    BISECTIONS,
    ROW_FIELDS,
    Obstacles,
    Pole,
    Wall,
    prism_distance,
    prism_segment_distance,
)

PROPERTY = settings(max_examples=60, deadline=None)
SLOW_PROPERTY = settings(max_examples=20, deadline=None)  # surface sampling: ~20 ms an example

coordinate = st.floats(-8.0, 8.0, allow_subnormal=False)
size = st.floats(0.2, 5.0, allow_subnormal=False)


@st.composite
def poles(draw, max_radius: float = 2.5, max_height: float = 8.0):
    center = (draw(coordinate), draw(coordinate))
    radius = draw(st.floats(0.1, max_radius))
    return Pole(center, radius, draw(st.floats(0.3, max_height)), "pole")


@st.composite
def walls(draw, max_length: float = 8.0, max_height: float = 8.0):
    start = np.array([draw(coordinate), draw(coordinate)])
    if draw(st.booleans()):
        end = start.copy()  # zero length: a pole
    else:
        angle = draw(st.floats(-math.pi, math.pi))
        end = start + draw(st.floats(0.0, max_length)) * np.array([np.cos(angle), np.sin(angle)])
    thickness = draw(st.floats(0.2, 5.0))
    return Wall(start, end, thickness, draw(st.floats(0.3, max_height)), "wall")


obstacles = st.one_of(poles(), walls())


def footprint(obstacle) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(start (2,), end (2,), radius, height) of a Pole or a Wall, from its public fields."""
    if isinstance(obstacle, Pole):
        return obstacle.center, obstacle.center, obstacle.radius, obstacle.height
    return obstacle.start, obstacle.end, 0.5 * obstacle.thickness, obstacle.height


@st.composite
def points_near(draw, obstacle, special: bool = True):
    """A point (3,) around `obstacle`, often on its segment, axis, faces, edges or mid-plane."""
    a, b, r, h = footprint(obstacle)
    s = draw(st.floats(0.0, 1.0))
    angle = draw(st.floats(-math.pi, math.pi))
    radial = [st.floats(0.0, r + 4.0)]
    vertical = [st.floats(-3.0, h + 4.0)]
    if special:
        radial += [st.just(0.0), st.just(r)]
        vertical += [st.just(0.0), st.just(h), st.just(0.5 * h)]
    offset = draw(st.one_of(*radial))
    xy = a + s * (b - a) + offset * np.array([np.cos(angle), np.sin(angle)])
    # ends often overshoot (beyond the caps) via a large offset; the altitude is -z
    return np.array([xy[0], xy[1], -draw(st.one_of(*vertical))])


# ------------------------------------------------------------------------------ references


def segment_offset(xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Horizontal distance (...,) of xy (..., 2) to the segment a-b: the smaller of the
    distances to the ends and, where the foot lies inside, to the line."""
    u = b - a
    ends = np.minimum(np.linalg.norm(xy - a, axis=-1), np.linalg.norm(xy - b, axis=-1))
    length = np.linalg.norm(u)
    if length == 0.0:
        return ends
    along = (xy - a) @ u / length
    across = np.abs((xy - a) @ np.array([-u[1], u[0]]) / length)
    return np.where((along > 0.0) & (along < length), np.minimum(across, ends), ends)


def reference_distance(obstacle, points: np.ndarray) -> np.ndarray:
    """Signed distance (...,) by a closest-point construction: outside, the distance to the
    solid's projection, the footprint's and the altitude's projections together (the solid is
    their product); inside, minus the smallest distance to the side, the top and the ground."""
    a, b, r, h = footprint(obstacle)
    points = np.asarray(points, dtype=float)
    offset = segment_offset(points[..., :2], a, b)
    altitude = -points[..., 2]
    inside = (offset <= r) & (altitude >= 0.0) & (altitude <= h)
    outside_h = np.maximum(offset - r, 0.0)
    outside_v = np.maximum(altitude - h, 0.0) + np.maximum(-altitude, 0.0)
    depth = np.minimum(r - offset, np.minimum(altitude, h - altitude))
    return np.where(inside, -depth, np.hypot(outside_h, outside_v))


def surface_samples(obstacle, spacing: float) -> np.ndarray:
    """Points (n, 3) on the solid's surface, every surface point within 1.5 spacing of one."""
    a, b, r, h = footprint(obstacle)
    u = b - a
    length = np.linalg.norm(u)
    rim = []
    for end in (a, b):  # full circles, the halves inside the footprint dropped below
        angle = np.linspace(0.0, 2.0 * np.pi, max(8, math.ceil(2 * np.pi * r / spacing)) + 1)
        rim.append(end + r * np.stack([np.cos(angle), np.sin(angle)], axis=-1))
    if length > 0.0:
        normal = np.array([-u[1], u[0]]) / length
        s = np.linspace(0.0, 1.0, math.ceil(length / spacing) + 1)[:, None]
        rim += [a + s * u + r * normal, a + s * u - r * normal]
    rim = np.concatenate(rim)
    rim = rim[segment_offset(rim, a, b) >= r * (1.0 - 1e-9)]
    altitude = np.linspace(0.0, h, math.ceil(h / spacing) + 1)
    side = np.concatenate(
        [np.repeat(rim, altitude.size, axis=0), np.tile(-altitude, rim.shape[0])[:, None]], axis=1
    )
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    grid = np.stack(
        np.meshgrid(*(np.arange(lo[i], hi[i] + spacing, spacing) for i in range(2))), axis=-1
    ).reshape(-1, 2)
    grid = grid[segment_offset(grid, a, b) <= r]
    faces = [np.column_stack([grid, np.full(grid.shape[0], z)]) for z in (0.0, -h)]
    return np.concatenate([side, *faces])


def golden_minimum(f, iterations: int = 200) -> float:
    """min of a convex (unimodal) f over [0, 1] by golden-section search, ends included."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    lo, hi = 0.0, 1.0
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - ratio * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + ratio * (hi - lo)
            f2 = f(x2)
    return min(f1, f2, f(0.0), f(1.0))


# --------------------------------------------------------------------------- signed distance


@PROPERTY
@given(data=st.data(), obstacle=obstacles)
def test_signed_distance_matches_the_closest_point_formula(data, obstacle):
    points = np.stack([data.draw(points_near(obstacle)) for _ in range(8)])
    got = obstacle.signed_distance(points)
    assert got.shape == (8,)
    np.testing.assert_allclose(got, reference_distance(obstacle, points), rtol=0, atol=1e-12)


@SLOW_PROPERTY
@given(data=st.data(), obstacle=st.one_of(poles(2.0, 5.0), walls(5.0, 5.0)))
def test_signed_distance_matches_sampling_of_the_surface(data, obstacle):
    spacing = 0.04
    surface = surface_samples(obstacle, spacing)
    points = np.stack([data.draw(points_near(obstacle)) for _ in range(6)])
    nearest = np.min(np.linalg.norm(points[:, None, :] - surface[None], axis=-1), axis=1)
    a, b, r, h = footprint(obstacle)
    offset = segment_offset(points[:, :2], a, b)
    inside = (offset <= r) & (-points[:, 2] >= 0.0) & (-points[:, 2] <= h)
    got = obstacle.signed_distance(points)
    # |d| is the distance to the surface: never more than to a sample of it, at most the
    # samples' covering radius less
    assert np.all(np.abs(got) <= nearest + 1e-9)
    assert np.all(nearest - np.abs(got) <= 1.5 * spacing)
    assert np.all(np.where(inside, got <= 1e-12, got >= -1e-12))  # round-off on the surface


@PROPERTY
@given(data=st.data(), pole=poles())
def test_pole_is_a_wall_of_zero_length(data, pole):
    wall = Wall(pole.center, pole.center, 2.0 * pole.radius, pole.height, "wall")
    points = np.stack([data.draw(points_near(pole)) for _ in range(6)])
    np.testing.assert_array_equal(wall.signed_distance(points), pole.signed_distance(points))
    np.testing.assert_array_equal(wall.distance_gradient(points), pole.distance_gradient(points))
    b = points[::-1] + 1.0
    np.testing.assert_array_equal(
        wall.segment_distance(points, b), pole.segment_distance(points, b)
    )


def test_signed_distance_known_values():
    pole = Pole((1.0, 2.0), 1.0, 10.0, "mast")
    points = [
        [5.0, 2.0, -5.0],  # beside: 3 m from the side
        [1.0, 2.0, -5.0],  # on the axis at mid-height: 1 m deep (the side is nearest)
        [1.0, 2.0, -13.0],  # above: 3 m over the top
        [5.0, 2.0, -14.0],  # beyond the rim: (3, 4) -> 5 m
        [1.0, 2.0, 2.0],  # below the ground: 2 m under the base
        [2.0, 2.0, -10.0],  # on the rim
    ]
    np.testing.assert_allclose(pole.signed_distance(points), [3, -1, 3, 5, 2, 0], atol=1e-15)
    wall = Wall((0.0, 0.0), (10.0, 0.0), 2.0, 5.0, "ridge")
    points = [[5.0, 4.0, -1.0], [13.0, 0.0, -1.0], [5.0, 0.0, -7.0], [5.0, 0.5, -4.5]]
    np.testing.assert_allclose(wall.signed_distance(points), [3, 2, 2, -0.5], atol=1e-15)


@pytest.mark.parametrize("lead", [(), (1,), (4,), (2, 3)])
def test_queries_keep_the_leading_shape(lead):
    rng = np.random.default_rng(0)
    points = rng.uniform(-10.0, 10.0, (*lead, 3))
    wall = Wall((0.0, 0.0), (3.0, 4.0), 1.0, 5.0, "w")
    group = Obstacles((wall, Pole((5.0, 5.0), 1.0, 3.0, "p")))
    for solid in (wall, group):
        assert solid.signed_distance(points).shape == lead
        assert solid.distance_gradient(points).shape == (*lead, 3)
        assert solid.segment_distance(points, points[..., ::-1]).shape == lead
    assert group.clearance(points).name.shape == lead
    # a single end broadcasts against many
    assert wall.segment_distance(points, [0.0, 0.0, -20.0]).shape == lead


# ------------------------------------------------------------------------------- gradient


def kink_distance(obstacle, p: np.ndarray) -> float:
    """How far p is from where the signed distance or its curvature breaks (faces' planes
    extended, the mid-plane and the medial surface inside, the segment)."""
    a, b, r, h = footprint(obstacle)
    offset = float(segment_offset(p[:2], a, b))
    altitude = -p[2]
    rho, dz = offset - r, max(altitude - h, -altitude)
    kinks = [abs(rho), abs(dz), offset]
    length = float(np.linalg.norm(b - a))
    if length > 0.0:  # the planes between the sides and the round ends
        along = float((p[:2] - a) @ (b - a)) / length
        kinks += [abs(along), abs(along - length)]
    if rho < 0.0 and dz < 0.0:
        kinks += [abs(rho - dz) / 2.0, abs(altitude - h / 2.0)]
    return min(kinks)


@PROPERTY
@given(data=st.data(), obstacle=obstacles)
def test_gradient_matches_central_differences_away_from_kinks(data, obstacle):
    p = data.draw(points_near(obstacle, special=False))
    assume(kink_distance(obstacle, p) > 1e-2)
    step = 1e-6
    shifts = step * np.eye(3)
    plus, minus = obstacle.signed_distance(p + shifts), obstacle.signed_distance(p - shifts)
    np.testing.assert_allclose(
        obstacle.distance_gradient(p), (plus - minus) / (2 * step), rtol=0, atol=1e-6
    )


@PROPERTY
@given(data=st.data(), obstacle=obstacles)
def test_gradient_is_a_unit_subgradient_of_the_convex_distance(data, obstacle):
    # the signed distance of a convex solid is convex: d(q) >= d(p) + g(p).(q - p) for every
    # q, with the chosen g on edges, axes and mid-planes too
    p = data.draw(points_near(obstacle))
    q = np.stack([data.draw(points_near(obstacle)) for _ in range(8)])
    g = obstacle.distance_gradient(p)
    np.testing.assert_allclose(np.linalg.norm(g), 1.0, rtol=0, atol=1e-12)
    assert np.all(obstacle.signed_distance(q) >= obstacle.signed_distance(p) + (q - p) @ g - 1e-9)


def test_gradient_choices_on_kinks():
    pole = Pole((0.0, 0.0), 1.0, 10.0, "mast")
    # on the axis: north; at mid-height the side is nearer than top and ground
    np.testing.assert_array_equal(pole.distance_gradient([0.0, 0.0, -5.0]), [1.0, 0.0, 0.0])
    # on a tie of side and top (the medial surface): the side
    np.testing.assert_array_equal(pole.distance_gradient([0.0, 0.0, -9.0]), [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(pole.distance_gradient([0.5, 0.0, -9.5]), [1.0, 0.0, 0.0])
    # nearer the top than the side: up (-z), nearer the ground: down
    np.testing.assert_array_equal(pole.distance_gradient([0.0, 0.0, -9.9]), [0.0, 0.0, -1.0])
    np.testing.assert_array_equal(pole.distance_gradient([0.0, 0.0, -0.1]), [0.0, 0.0, 1.0])
    # on the wall's segment: to the right of start -> end seen from above (east of a wall
    # running north)
    wall = Wall((0.0, 0.0), (10.0, 0.0), 4.0, 10.0, "ridge")
    np.testing.assert_array_equal(wall.distance_gradient([5.0, 0.0, -5.0]), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(wall.distance_gradient([5.0, 1.0, -20.0]), [0, 0, -1], atol=0)


# ------------------------------------------------------------------------- segment distance


@PROPERTY
@given(data=st.data(), obstacle=obstacles)
def test_segment_distance_against_points_along_it(data, obstacle):
    a, b = data.draw(points_near(obstacle)), data.draw(points_near(obstacle))
    got = float(obstacle.segment_distance(a, b))
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    along = reference_distance(obstacle, a + t * (b - a))
    # never above a point's distance; the 1-Lipschitz distance is within half a spacing's
    # worth of the sampled minimum
    assert got <= along.min() + 1e-12
    assert along.min() - got <= np.linalg.norm(b - a) / 4000 + 1e-12
    # golden-section search on the independent formula: the same minimum to 1e-9 m
    ref = golden_minimum(lambda s: float(reference_distance(obstacle, a + s * (b - a))))
    assert abs(got - ref) <= 1e-9
    assert float(obstacle.segment_distance(b, a)) == pytest.approx(got, abs=1e-12)


@PROPERTY
@given(data=st.data(), obstacle=obstacles)
def test_segment_distance_is_nonpositive_when_an_end_is_inside(data, obstacle):
    a, b = data.draw(points_near(obstacle)), data.draw(points_near(obstacle))
    assume(obstacle.signed_distance(a) <= 0.0)  # inside or on the surface
    assert obstacle.segment_distance(a, b) <= 0.0
    assert obstacle.segment_distance(b, a) <= 0.0


@PROPERTY
@given(data=st.data(), obstacle=obstacles)
def test_segment_of_zero_length_is_its_point(data, obstacle):
    p = data.draw(points_near(obstacle))
    assert obstacle.segment_distance(p, p) == obstacle.signed_distance(p)


def test_segment_distance_known_values():
    pole = Pole((0.0, 0.0), 1.0, 10.0, "mast")
    # beside at mid-height, over the top, tangent to the rim (nearest point (1, 0, -10))
    assert pole.segment_distance([-5.0, 2.0, -5.0], [5.0, 2.0, -5.0]) == pytest.approx(1, abs=1e-15)
    assert pole.segment_distance([-5.0, 0.0, -12.0], [5.0, 0.0, -12.0]) == pytest.approx(2)
    rim, out, tangent = np.array([1.0, 0.0, -10.0]), np.array([3.0, 0, -4]), np.array([4.0, 0, 3])
    a, b = rim + out - 0.3 * tangent, rim + out + 0.2 * tangent
    assert abs(pole.segment_distance(a, b) - 5.0) <= 1e-12
    # a line through the pole: as deep as the axis at that height
    assert pole.segment_distance([-5.0, 0.0, -5.0], [5.0, 0.0, -5.0]) == pytest.approx(-1.0)
    # over a ridge: a swung hook-to-load line, its load 1.5 m above the top
    wall = Wall((0.0, -10.0), (0.0, 10.0), 1.0, 20.0, "ridge")
    hook, load = [-3.0, 0.0, -35.5], [0.3, 0.0, -21.5]
    assert wall.segment_distance(hook, load) == pytest.approx(1.5, abs=1e-12)


def test_kernels_take_a_row_of_the_table():
    wall = Wall((0.0, 0.0), (10.0, 0.0), 2.0, 5.0, "ridge")
    group = Obstacles((wall,))
    assert len(ROW_FIELDS) == group.table.shape[1] == 6
    np.testing.assert_array_equal(group.table[0], wall.row)
    d, gx, gy, gz = prism_distance(5.0, 4.0, -1.0, wall.row)
    assert (d, gx, gy, gz) == (3.0, 0.0, 1.0, 0.0)
    assert prism_segment_distance(5.0, 4.0, -1.0, 5.0, 4.0, -9.0, wall.row) == 3.0
    assert BISECTIONS >= 53


# ----------------------------------------------------------------------------- collections


@PROPERTY
@given(data=st.data(), items=st.lists(obstacles, min_size=1, max_size=4))
def test_clearance_is_the_nearest_obstacle(data, items):
    items = [dataclasses.replace(o, name=f"o{i}") for i, o in enumerate(items)]
    group = Obstacles(items)
    points = np.stack([data.draw(points_near(items[0])) for _ in range(5)])
    each = np.stack([o.signed_distance(points) for o in items])
    got = group.clearance(points)
    np.testing.assert_array_equal(got.distance, each.min(axis=0))
    np.testing.assert_array_equal(got.index, each.argmin(axis=0))
    assert list(got.name) == [f"o{i}" for i in each.argmin(axis=0)]
    np.testing.assert_array_equal(group.signed_distance(points), got.distance)
    nearest_gradient = [
        items[k].distance_gradient(p) for k, p in zip(got.index, points, strict=True)
    ]
    np.testing.assert_array_equal(group.distance_gradient(points), nearest_gradient)
    b = points[::-1]
    seg = np.stack([o.segment_distance(points, b) for o in items])
    np.testing.assert_array_equal(group.segment_clearance(points, b).distance, seg.min(axis=0))


def test_no_obstacles():
    group = Obstacles()
    got = group.clearance(np.zeros((2, 3)))
    assert np.all(got.distance == np.inf) and np.all(got.index == -1) and list(got.name) == ["", ""]
    np.testing.assert_array_equal(group.distance_gradient([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0])
    group.check_path([[0.0, 0.0, -1.0]], margin=100.0, what="start")


def test_check_path_refuses_a_start_inside_an_obstacle():
    group = Obstacles((Pole((0.0, 0.0), 2.0, 30.0, "tower"), Wall((20, -5), (20, 5), 1, 8, "wall")))
    with pytest.raises(ValueError, match=r"^start: .* inside obstacle 'tower'"):
        group.check_path([0.5, 0.0, -20.0], what="start")
    with pytest.raises(ValueError, match=r"^goal: point 1 .* from obstacle 'wall'.* 3 m clear"):
        group.check_path([[0.0, 10.0, -20.0], [20.0, 0.0, -10.0]], margin=3.0, what="goal")
    group.check_path([[0.0, 10.0, -20.0], [20.0, 0.0, -11.5]], margin=3.0, what="goal")
    with pytest.raises(ValueError, match=r"on the surface of obstacle 'wall'"):
        group.check_path([20.5, 0.0, -4.0], what="goal")


@PROPERTY
@given(data=st.data(), items=st.lists(obstacles, min_size=1, max_size=3))
def test_check_path_names_the_obstacle_a_point_is_inside(data, items):
    items = [dataclasses.replace(o, name=f"obstacle-{i}") for i, o in enumerate(items)]
    k = data.draw(st.integers(0, len(items) - 1))
    p = data.draw(points_near(items[k]))
    assume(items[k].signed_distance(p) <= 0.0)
    group = Obstacles(items)
    nearest = str(group.clearance(p).name)
    with pytest.raises(ValueError, match=f"^start: .* obstacle '{nearest}'"):
        group.check_path(p, what="start")


# ------------------------------------------------------------------------------ validation


GOOD_POLE = {"center": (0.0, 0.0), "radius": 1.0, "height": 5.0, "name": "mast"}
GOOD_WALL = {"start": (0.0, 0.0), "end": (5.0, 0.0), "thickness": 1.0, "height": 5.0, "name": "w"}
BAD_NUMBERS = [0.0, -1.0, math.nan, math.inf, True, "1", None]
BAD_POINTS = [(1.0, 2.0, 3.0), (1.0,), (math.nan, 0.0), "ab", None]


@pytest.mark.parametrize(
    ("cls", "good", "field", "bad"),
    [(Pole, GOOD_POLE, f, v) for f in ("radius", "height") for v in BAD_NUMBERS]
    + [(Wall, GOOD_WALL, f, v) for f in ("thickness", "height") for v in BAD_NUMBERS]
    + [(Pole, GOOD_POLE, "center", v) for v in BAD_POINTS]
    + [(Wall, GOOD_WALL, f, v) for f in ("start", "end") for v in BAD_POINTS]
    + [(c, g, "name", v) for c, g in ((Pole, GOOD_POLE), (Wall, GOOD_WALL)) for v in ("", 3)],
)
def test_bad_fields_raise_naming_the_field(cls, good, field, bad):
    with pytest.raises(ValueError, match=f"^{field}: "):
        cls(**{**good, field: bad})


def test_fields_are_stored_frozen_and_compared_by_value():
    pole = Pole([1, 2], 1, 5, "mast")
    assert pole.center.dtype == np.float64 and not pole.center.flags.writeable
    assert isinstance(pole.radius, float)
    assert pole == Pole((1.0, 2.0), 1.0, 5.0, "mast") and hash(pole) == hash(
        Pole([1, 2], 1, 5, "mast")
    )
    assert pole != Pole((1.0, 2.0), 1.0, 5.0, "other")
    with pytest.raises(AttributeError):
        pole.radius = 2.0
    wall = Wall(**GOOD_WALL)
    assert wall.length == 5.0 and not wall.row.flags.writeable
    assert Obstacles([pole, wall]) == Obstacles((pole, wall))


def test_bad_queries_and_collections_raise():
    pole = Pole(**GOOD_POLE)
    with pytest.raises(ValueError, match=r"^points: "):
        pole.signed_distance([0.0, 0.0])
    with pytest.raises(ValueError, match=r"^points: "):
        pole.distance_gradient([0.0, math.nan, 0.0])
    with pytest.raises(ValueError, match=r"^b: "):
        pole.segment_distance([0.0, 0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match=r"^a, b: "):
        pole.segment_distance(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"^items: .* Pole or a Wall"):
        Obstacles((pole, "wall"))
    with pytest.raises(ValueError, match=r"^items: names must be distinct, 'mast'"):
        Obstacles((pole, Wall(**{**GOOD_WALL, "name": "mast"})))
    with pytest.raises(ValueError, match=r"^items: "):
        Obstacles(pole)
    group = Obstacles((pole,))
    with pytest.raises(ValueError, match=r"^margin: .* >= 0"):
        group.check_path([10.0, 0.0, -1.0], margin=-1.0)
    with pytest.raises(ValueError, match=r"^goal: "):
        group.check_path([10.0, 0.0], what="goal")
