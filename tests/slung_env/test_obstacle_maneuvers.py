"""Obstacles in maneuvers, tasks and the environment: the body clearance against a brute-force
recomputation, the two obstacle maneuvers' geometry, the start and goal refusals, the env's
collision termination and info keys, the batched env's refusal, the render, the trace column
and the metrics."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv, run_controller
from slung_env.evaluation.metrics import episode_metrics
from slung_env.evaluation.trace import (
    ADDED_COLUMNS,
    STEP_COLUMNS,
    read_trace,
    trace_problem,
    write_trace,
)
from slung_env.maneuvers import (
    LOAD_ALTITUDE,
    LOAD_RADIUS,
    MANEUVER_DEFAULTS,
    NO_OBSTACLES,
    VEHICLE_ABOVE_LOAD,
    VEHICLE_RADIUS,
    Maneuver,
    Obstacles,
    Pole,
    Task,
    Wall,
    WaypointReference,
    body_clearance,
    make_maneuver,
)
from slung_env.maneuvers.obstacles import BODIES
from slung_env.scene import OBSTACLE_FILL
from slung_env.sim.cable import CableParams
from slung_env.sim.load import LoadParams
from slung_env.units import FT
from tests.slung_env.evaluation.synthetic_trace import WEIGHT, synthetic_trace
from tests.slung_env.test_obstacles import golden_minimum, poles, reference_distance, walls

PROPERTY = settings(max_examples=40, deadline=None)
UP = np.array([0.0, 0.0, -VEHICLE_ABOVE_LOAD])  # load -> vehicle at rest, as the checks take it


def each_body(obstacle, vehicle, hook, load) -> tuple[float, float, float]:
    """The clearances of load, line and vehicle (BODIES' order) from one obstacle, from the
    closest-point formula and a golden-section search along the line: independent of the
    compiled kernels."""
    vehicle, hook, load = (np.asarray(p, dtype=float) for p in (vehicle, hook, load))
    return (
        float(reference_distance(obstacle, load)) - LOAD_RADIUS,
        golden_minimum(lambda s: float(reference_distance(obstacle, hook + s * (load - hook)))),
        float(reference_distance(obstacle, vehicle)) - VEHICLE_RADIUS,
    )


def brute_force_clearance(obstacles: Obstacles, vehicle, hook, load) -> tuple[float, str, str]:
    """(clearance, body, obstacle): the smallest of `each_body` over the obstacles."""
    best = (math.inf, "", "")
    for obstacle in obstacles:
        values = each_body(obstacle, vehicle, hook, load)
        for body, value in zip(BODIES, values, strict=True):
            if value < best[0]:
                best = (value, body, obstacle.name)
    return best


def reference_positions(maneuver: Maneuver, samples: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    """(load (n, 3), vehicle (n, 3)) [m] along the maneuver's straight reference."""
    load = maneuver.reference.load(np.linspace(0.0, maneuver.duration, samples)).position
    return load, load + UP


# ------------------------------------------------------------------------- the constants


def test_radii_and_the_vehicle_height_come_from_the_defaults():
    assert VEHICLE_RADIUS == 1.56  # docs/parameters.md: the rotor radius, 3.115 m diameter
    p = LoadParams()
    assert LOAD_RADIUS == pytest.approx(math.sqrt((p.diameter / 2) ** 2 + (p.height / 2) ** 2))
    assert LOAD_RADIUS == pytest.approx(0.173, abs=5e-4)
    assert VEHICLE_ABOVE_LOAD == pytest.approx(CableParams().length + p.attachment_height)
    assert VEHICLE_ABOVE_LOAD == pytest.approx(14.15, abs=5e-3)
    # the env's Task carries the same offset: its vehicle reference is the checks' vehicle
    assert SlungLoadEnv("hover", observation_mode="true").task.cable_length == VEHICLE_ABOVE_LOAD


# --------------------------------------------------------------------- body_clearance


position = st.lists(st.floats(-10.0, 10.0, allow_subnormal=False), min_size=3, max_size=3)


@PROPERTY
@given(
    items=st.lists(st.one_of(poles(), walls()), min_size=1, max_size=3),
    vehicle=position,
    load=position,
    hook_offset=st.floats(0.0, 0.5),
)
def test_body_clearance_matches_a_brute_force_recomputation(items, vehicle, load, hook_offset):
    obstacles = Obstacles([renamed(o, f"o{i}") for i, o in enumerate(items)])
    vehicle = np.array(vehicle)
    hook = vehicle + np.array([0.0, 0.0, hook_offset])
    got = body_clearance(obstacles, vehicle, hook, load)
    want = brute_force_clearance(obstacles, vehicle, hook, load)
    assert got.clearance == pytest.approx(want[0], abs=1e-9)
    # the body and the obstacle: one within round-off of the smallest
    near = {
        (body, o.name)
        for o in obstacles
        for body, value in zip(BODIES, each_body(o, vehicle, hook, load), strict=True)
        if value <= want[0] + 1e-9
    }
    assert (got.body, got.obstacle) in near


def renamed(obstacle, name: str):
    """The obstacle with another name (the strategies name them all alike)."""
    if isinstance(obstacle, Pole):
        return Pole(obstacle.center, obstacle.radius, obstacle.height, name)
    return Wall(obstacle.start, obstacle.end, obstacle.thickness, obstacle.height, name)


def test_body_clearance_known_values():
    pole = Pole((0.0, 0.0), 1.0, 30.0, "mast")
    obstacles = Obstacles((pole,))
    # the load 3 m east of the axis, the vehicle 5 m: the load's 2 - 0.173
    got = body_clearance(obstacles, [0.0, 5.0, -34.0], [0.0, 5.0, -34.0], [0.0, 3.0, -20.0])
    assert got == (pytest.approx(2.0 - LOAD_RADIUS), "load", "mast")
    # the line swung through the pole, both ends outside it: the line touches
    got = body_clearance(obstacles, [0.0, 6.0, -34.0], [0.0, 6.0, -34.0], [0.0, -6.0, -25.0])
    assert got.body == "line" and got.clearance < 0.0
    # above the top: the vehicle and the load 2 and 4 m above it, on its axis
    got = body_clearance(obstacles, [0.0, 0.0, -36.0], [0.0, 0.0, -36.0], [0.0, 0.0, -34.0])
    assert got == (pytest.approx(4.0 - LOAD_RADIUS), "load", "mast")
    got = body_clearance(obstacles, [0.0, 0.0, -31.0], [0.0, 0.0, -31.0], [0.0, 0.0, -45.0])
    assert got == (pytest.approx(1.0 - VEHICLE_RADIUS), "vehicle", "mast")
    assert body_clearance(NO_OBSTACLES, [0, 0, -34], [0, 0, -34], [0, 0, -20]) == (math.inf, "", "")


def test_body_clearance_rejects_bad_input():
    o = Obstacles((Pole((0.0, 0.0), 1.0, 10.0, "mast"),))
    good = np.array([0.0, 5.0, -20.0])
    with pytest.raises(ValueError, match="obstacles: expected an Obstacles, got tuple"):
        body_clearance(tuple(o), good, good, good)
    with pytest.raises(ValueError, match="hook_position"):
        body_clearance(o, good, [0.0, np.nan, 0.0], good)
    with pytest.raises(ValueError, match="load_position"):
        body_clearance(o, good, good, [1.0, 2.0])


# ------------------------------------------------------------------ the obstacle maneuvers


def test_waypoint_ridge_is_the_waypoint_with_a_wall_across_its_middle():
    m, waypoint = make_maneuver("waypoint_ridge"), make_maneuver("waypoint")
    assert m.name == "waypoint_ridge"
    assert m.reference == waypoint.reference and m.duration == waypoint.duration == 45.0
    assert m.kicks == () and m.clearance == 1.0
    (wall,) = m.obstacles
    assert isinstance(wall, Wall) and wall.name == "ridge"
    assert (wall.length, wall.thickness, wall.height) == (pytest.approx(20.0), 1.0, 23.0)
    start, end = m.reference.start, m.reference.end
    np.testing.assert_allclose(end, (46.0 * FT, 115.0 * FT, -20.0))
    np.testing.assert_allclose(0.5 * (wall.start + wall.end), 0.5 * (start[:2] + end[:2]))
    assert np.dot(wall.end - wall.start, end[:2] - start[:2]) == pytest.approx(0.0, abs=1e-9)
    # the load, flown at 20 m, must climb 3 m plus its radius and the margin to pass over
    assert wall.height - LOAD_ALTITUDE == 3.0
    load, vehicle = reference_positions(m)
    load_clear = m.obstacles.signed_distance(load) - LOAD_RADIUS
    vehicle_clear = m.obstacles.signed_distance(vehicle) - VEHICLE_RADIUS
    assert load_clear.min() < -0.6  # the straight reference runs through the wall: a real test
    assert vehicle_clear.min() > 9.0  # the vehicle passes 34 m up, over the 23 m wall
    for k in (0, -1):  # start and goal clear by more than the margin
        assert load_clear[k] > m.clearance and vehicle_clear[k] > m.clearance


def test_slalom_poles_stand_on_the_straight_line():
    m = make_maneuver("slalom")
    assert m.name == "slalom" and m.clearance == 1.0 and m.kicks == ()
    ref = m.reference
    assert ref == WaypointReference((0, 0, -20), (60, 0, -20), 5.0, 10.0 * FT, 2.0 * FT)
    # the travel time plus ~25 s to settle after the 5 s hover
    assert m.duration == 55.0 and m.duration - ref.t_end == pytest.approx(25.3, abs=0.05)
    assert [p.name for p in m.obstacles] == ["pole 1", "pole 2", "pole 3"]
    np.testing.assert_array_equal(
        [p.center for p in m.obstacles], [[15.0, 1.0], [30.0, -1.0], [45.0, 1.0]]
    )
    for pole in m.obstacles:
        assert pole.radius == 1.5 and pole.height == 60.0
        assert pole.height > -(ref.start[2] - VEHICLE_ABOVE_LOAD)  # taller than the vehicle flies
        assert abs(pole.center[1]) < pole.radius  # overlaps the straight reference
    load, vehicle = reference_positions(m)
    for pole in m.obstacles:  # each pole stops the straight reference, load and vehicle
        assert (pole.signed_distance(load) - LOAD_RADIUS).min() < -0.6
        assert (pole.signed_distance(vehicle) - VEHICLE_RADIUS).min() < -2.0
    for k in (0, -1):
        assert m.obstacles.signed_distance(load[k]) - LOAD_RADIUS > m.clearance
        assert m.obstacles.signed_distance(vehicle[k]) - VEHICLE_RADIUS > m.clearance


def test_obstacle_maneuvers_take_overrides():
    high = make_maneuver("waypoint_ridge", wall_height=30.0, wall_length=8.0, clearance=0.5)
    (wall,) = high.obstacles
    assert (wall.height, wall.length, high.clearance) == (30.0, pytest.approx(8.0), 0.5)
    moved = make_maneuver("waypoint_ridge", end=(40.0, 0.0, -20.0))
    np.testing.assert_allclose(moved.obstacles.items[0].start, (20.0, -10.0))
    two = make_maneuver("slalom", poles=((20.0, 0.0), (40.0, 0.5)), pole_radius=1.0)
    assert [p.radius for p in two.obstacles] == [1.0, 1.0] and len(two.obstacles) == 2
    assert set(MANEUVER_DEFAULTS["slalom"].__dataclass_fields__) >= {"poles", "clearance"}


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (
            lambda: make_maneuver("slalom", clearance=-1.0),
            "clearance: must be a finite number >= 0",
        ),
        (lambda: make_maneuver("slalom", pole_radius=0.0), "radius: must be a finite number > 0"),
        (lambda: make_maneuver("waypoint_ridge", wall_height=-2.0), "height: must be a finite"),
        (lambda: make_maneuver("waypoint_ridge", wall_thickness=math.nan), "thickness: must be"),
        (
            lambda: make_maneuver("waypoint_ridge", end=(0.0, 0.0, -30.0)),
            "end: must differ from start horizontally",
        ),
    ],
)
def test_bad_obstacle_parameters_raise_naming_the_field(build, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        build()


# ------------------------------------------------------------------ start and goal refusals


def _line(**kw) -> Maneuver:
    ref = WaypointReference((0.0, 0.0, -20.0), (30.0, 0.0, -20.0), 2.0, 3.0, 0.6)
    return Maneuver("line", ref, 30.0, **kw)


@pytest.mark.parametrize(("where", "centre"), [("start", (0.5, 0.0)), ("goal", (30.0, -0.4))])
def test_an_obstacle_on_the_start_or_the_goal_is_refused_by_name(where, centre):
    tower = Obstacles((Pole(centre, 1.0, 25.0, "tower"),))
    with pytest.raises(ValueError, match=rf"the {where}'s load .* obstacle 'tower'"):
        _line(obstacles=tower)
    slalom = r"the start's load .* obstacle 'pole 1'"
    with pytest.raises(ValueError, match=slalom):
        make_maneuver("slalom", poles=((0.0, 0.5), (30.0, 0.0)))
    with pytest.raises(ValueError, match=r"the goal's load .* obstacle 'pole 2'"):
        make_maneuver("slalom", poles=((30.0, 0.0), (60.0, 2.0)))


@PROPERTY
@given(
    gap=st.floats(0.0, 6.0),
    radius=st.floats(0.2, 3.0),
    clearance=st.floats(0.0, 2.0),
    angle=st.floats(-math.pi, math.pi),
)
def test_a_tall_pole_beside_the_start_is_refused_within_the_vehicles_margin(
    gap, radius, clearance, angle
):
    """A pole taller than the vehicle `gap` m beside the start: the vehicle must clear it by
    `clearance` + VEHICLE_RADIUS, which is more than the load's."""
    centre = (radius + gap) * np.array([np.cos(angle), np.sin(angle)])
    obstacles = Obstacles((Pole(centre, radius, 50.0, "mast"),))
    if gap <= clearance + VEHICLE_RADIUS:
        what = "load" if gap <= clearance + LOAD_RADIUS else "vehicle"
        with pytest.raises(ValueError, match=rf"the start's {what} .* obstacle 'mast'"):
            _line(obstacles=obstacles, clearance=clearance)
    else:
        assert _line(obstacles=obstacles, clearance=clearance).obstacles == obstacles


@PROPERTY
@given(height=st.floats(5.0, 19.9), clearance=st.floats(0.0, 3.0))
def test_a_low_wall_under_the_start_is_refused_within_the_loads_margin(height, clearance):
    """A wall below the load at the start: the load must be clearance + LOAD_RADIUS above it."""
    obstacles = Obstacles((Wall((0.0, -5.0), (0.0, 5.0), 2.0, height, "hedge"),))
    above = LOAD_ALTITUDE - height
    if above <= clearance + LOAD_RADIUS:
        with pytest.raises(ValueError, match=r"the start's load .* obstacle 'hedge'"):
            _line(obstacles=obstacles, clearance=clearance)
    else:
        _line(obstacles=obstacles, clearance=clearance)


def test_maneuver_and_task_validate_the_obstacle_fields():
    pole = Pole((10.0, 10.0), 1.0, 5.0, "mast")
    with pytest.raises(ValueError, match="obstacles: expected an Obstacles, got tuple"):
        _line(obstacles=(pole,))
    with pytest.raises(ValueError, match=r"clearance: must be a finite number >= 0 \[m\]"):
        _line(clearance=-0.5)
    assert _line().obstacles == NO_OBSTACLES and _line().clearance == 0.0
    m = make_maneuver("slalom")
    task = Task.from_maneuver(m, vehicle_mass=70.0)
    assert task.obstacles == m.obstacles and task.clearance == m.clearance == 1.0
    assert Task.from_maneuver(make_maneuver("hover")).obstacles == NO_OBSTACLES
    assert hash(task) == hash(Task.from_maneuver(m, vehicle_mass=70.0))
    with pytest.raises(ValueError, match="clearance: not a nominal Task field"):
        Task.from_maneuver(m, clearance=2.0)
    with pytest.raises(ValueError, match="obstacles: not a nominal Task field"):
        Task.from_maneuver(m, obstacles=NO_OBSTACLES)
    with pytest.raises(ValueError, match="obstacles: expected an Obstacles, got list"):
        Task(m.reference, 10.0, obstacles=[pole])
    with pytest.raises(ValueError, match="clearance: must be a finite number >= 0"):
        Task(m.reference, 10.0, clearance=math.inf)


# ------------------------------------------------------------------------------ the env


def _check_clearance_against_truth(env, infos) -> None:
    for info in infos[1:]:
        truth = info["truth"]
        want = brute_force_clearance(
            env.task.obstacles,
            truth["vehicle_position"],
            truth["hook_position"],
            truth["load_position"],
        )
        assert info["clearance"] == pytest.approx(want[0], abs=1e-9)
        assert (info["clearance_body"], info["clearance_obstacle"]) == want[1:]


def test_the_reference_follower_hits_the_ridge_and_the_episode_ends_there():
    env = SlungLoadEnv("waypoint_ridge", observation_mode="true")
    _, rewards, infos = run_controller(env, make_controller("reference"), seed=0)
    last = infos[-1]
    assert re.fullmatch(r"collision: (load|line) with obstacle 'ridge'", last["failure"])
    assert last["clearance"] < 0.0 and last["clearance_obstacle"] == "ridge"
    assert all(info["clearance"] >= 0.0 for info in infos[1:-1])  # contact ends it at once
    assert all(info["failure"] == "" for info in infos[1:-1])
    assert len(rewards) < env.episode_steps  # stopped in the middle, at the wall
    assert 10.0 < last["truth"]["time"] < 16.0  # the wall is 18.4 m out of 37.7
    with pytest.raises(RuntimeError, match="the episode has ended"):
        env.step(np.zeros(9))
    _check_clearance_against_truth(env, infos)


def test_the_reference_follower_hits_the_first_slalom_pole():
    env = SlungLoadEnv("slalom", observation_mode="true")
    _, _, infos = run_controller(env, make_controller("reference"), seed=0)
    assert re.fullmatch(
        r"collision: (load|line|vehicle) with obstacle 'pole 1'", infos[-1]["failure"]
    )
    _check_clearance_against_truth(env, infos)


def test_flying_over_the_ridge_clears_it():
    """The vehicle reference raised 8 m: the load passes ~5 m above the wall's top."""
    env = SlungLoadEnv("waypoint_ridge", observation_mode="true")
    obs, info = env.reset(seed=0)
    infos = [info]
    raise_by = np.array([0.0, 0.0, -(env.task.cable_length + 8.0)])
    for _ in range(env.episode_steps):
        command = np.concatenate(
            [obs["reference_position"][0] + raise_by, obs["reference_velocity"][0], np.zeros(3)]
        )
        obs, _, terminated, truncated, info = env.step(command)
        infos.append(info)
        if terminated or truncated:
            break
    assert truncated and not terminated and info["failure"] == ""
    clearance = np.array([i["clearance"] for i in infos[1:]])
    # 28 m load altitude over the 23 m wall, less the bucket's radius and its swing
    assert 3.0 < clearance.min() < 5.0
    assert {i["clearance_obstacle"] for i in infos[1:]} == {"ridge"}
    _check_clearance_against_truth(env, infos[::25])


def test_without_obstacles_the_clearance_is_inf():
    env = SlungLoadEnv("waypoint", observation_mode="true", duration=1.0)
    obs, _ = env.reset(seed=0)
    _, _, _, _, info = env.step(np.concatenate([obs["vehicle_position"], np.zeros(6)]))
    assert info["clearance"] == math.inf and isinstance(info["clearance"], float)
    assert info["clearance_body"] == "" and info["clearance_obstacle"] == ""


@pytest.mark.parametrize("name", ["waypoint_ridge", "slalom"])
def test_render_draws_the_obstacles_in_both_views(name):
    def grey_pixels(maneuver: str) -> tuple[int, int]:
        env = SlungLoadEnv(maneuver, observation_mode="true", render_mode="rgb_array")
        env.reset(seed=0)
        image = env.render()
        grey = np.all(image == OBSTACLE_FILL, axis=-1)
        half = image.shape[1] // 2
        return int(grey[:, :half].sum()), int(grey[:, half:].sum())

    top, side = grey_pixels(name)
    plain_top, plain_side = grey_pixels("waypoint")  # the same grey only where lines blend
    assert top > plain_top + 500 and side > plain_side + 500


# ------------------------------------------------------------------- trace and metrics


def _metrics(trace):
    return episode_metrics(trace, kick_times=(), trim_force=WEIGHT)


def test_clearance_metrics_on_a_synthetic_trace():
    trace = synthetic_trace(lambda t: np.zeros_like(t), duration=10.0)
    m = _metrics(trace)
    assert math.isnan(m["min_clearance_m"]) and m["collisions"] == 0  # no obstacles
    trace["clearance"] = np.linspace(5.0, 0.5, trace["reward"].size)  # a near miss
    m = _metrics(trace)
    assert m["min_clearance_m"] == 0.5 and m["collisions"] == 0
    trace["clearance"][-1] = -0.25  # it ended in contact (the env terminates there)
    m = _metrics(trace)
    assert m["min_clearance_m"] == -0.25 and m["collisions"] == 1
    empty = {k: v[:0] for k, v in trace.items()}
    m = _metrics(empty)
    assert math.isnan(m["min_clearance_m"]) and m["collisions"] == 0


def test_a_trace_stored_before_the_clearance_column_still_reads(tmp_path):
    assert "clearance" in STEP_COLUMNS and ADDED_COLUMNS == {"clearance": math.inf}
    trace = synthetic_trace(lambda t: np.zeros_like(t), duration=2.0)
    old = {k: v for k, v in trace.items() if k != "clearance"}
    path = tmp_path / "old.npz"
    write_trace(path, old)
    assert trace_problem(path) is None
    columns = read_trace(path)
    assert set(columns) == set(trace)
    np.testing.assert_array_equal(columns["clearance"], np.full(trace["reward"].size, np.inf))
    np.testing.assert_array_equal(
        read_trace(path, ("clearance",))["clearance"], columns["clearance"]
    )
    m = _metrics(columns)
    assert math.isnan(m["min_clearance_m"]) and m["collisions"] == 0
    del old["saturated"]  # a column that was always there is still required
    write_trace(path, old)
    assert "columns missing: saturated" in trace_problem(path)
