"""Maneuvers and references: derivatives, limits, paper numbers, shapes, the Task, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from slung_env.maneuvers import (
    FT,
    LB,
    MANEUVER_DEFAULTS,
    MANEUVER_NAMES,
    CircleReference,
    HoverReference,
    Kick,
    Maneuver,
    SmoothWaypointReference,
    Task,
    WaypointReference,
    make_maneuver,
)

H = 1e-4  # [s] finite-difference step
START = (1.0, -2.0, -20.0)  # [m]

REFERENCES = {
    "hover": make_maneuver("hover").reference,
    "waypoint": make_maneuver("waypoint").reference,
    # D = 5 m < v^2 / a = 15 m: triangle
    "waypoint_triangle": WaypointReference(START, (4.0, 2.0, -20.0), 2.0, 3.0, 0.6),
    "waypoint_climb": WaypointReference(START, (-5.0, 3.0, -28.0), 0.0, 2.0, 0.5),
    "waypoint_fast": make_maneuver("waypoint_fast").reference,
    "waypoint_smooth": make_maneuver("waypoint_smooth").reference,
    # too short for the filters at full a_max: the base profile is lowered
    "waypoint_smooth_short": SmoothWaypointReference(
        START, (2.0, -1.5, -20.0), 1.0, 3.0, 0.6, 0.6, 1.2
    ),
    "circle": make_maneuver("circle").reference,
    "circle_ccw_2laps": CircleReference(START, 7.0, 20.0, 3.0, 2, "counterclockwise"),
}
T_MAX = 100.0  # [s] beyond every reference's end


def near_switch(ref, t: float, margin: float) -> bool:
    return any(abs(t - ts) < margin for ts in ref.switch_times)


def dense(ref, dt: float = 1e-3) -> np.ndarray:
    return np.arange(0.0, ref.t_end + 5.0, dt)


# ----------------------------------------------------------------------------- derivatives


@pytest.mark.parametrize("name", REFERENCES)
@settings(deadline=None, max_examples=60)
@given(t=st.floats(0.0, T_MAX))
def test_velocity_and_acceleration_are_derivatives(name, t):
    ref = REFERENCES[name]
    assume(not near_switch(ref, t, 3 * H))
    s = ref.load(np.array([t - H, t, t + H]))
    np.testing.assert_allclose((s.position[2] - s.position[0]) / (2 * H), s.velocity[1], atol=1e-7)
    np.testing.assert_allclose(
        (s.velocity[2] - s.velocity[0]) / (2 * H), s.acceleration[1], atol=1e-7
    )


@pytest.mark.parametrize("name", ["waypoint_smooth", "waypoint_smooth_short"])
@settings(deadline=None, max_examples=60)
@given(t=st.floats(0.0, 40.0))
def test_smooth_jerk_is_derivative_of_acceleration(name, t):
    ref = REFERENCES[name]
    assume(not near_switch(ref, t, 3 * H))
    a = ref.load(np.array([t - H, t + H])).acceleration
    np.testing.assert_allclose((a[1] - a[0]) / (2 * H), ref.jerk(t), atol=1e-7)


# ----------------------------------------------------------------------------- waypoint


def test_waypoint_distance_matches_paper_in_feet():
    ref = make_maneuver("waypoint").reference
    np.testing.assert_allclose((ref.end - ref.start) / FT, [46.0, 115.0, 0.0], atol=1e-9)
    assert ref.v_max == pytest.approx(10 * FT) and ref.a_max == pytest.approx(2 * FT)


@pytest.mark.parametrize(
    ("name", "shape"),
    [
        ("waypoint", "trapezoid"),
        ("waypoint_climb", "trapezoid"),
        ("waypoint_fast", "trapezoid"),
        ("waypoint_triangle", "triangle"),
    ],
)
def test_waypoint_profile(name, shape):
    ref = REFERENCES[name]
    d, v, a = ref.distance, ref.v_max, ref.a_max
    assert d == pytest.approx(np.linalg.norm(ref.end - ref.start))
    if shape == "trapezoid":
        assert d > v**2 / a
        expected_time, expected_peak = d / v + v / a, v
    else:
        assert d < v**2 / a
        expected_time, expected_peak = 2 * math.sqrt(d / a), math.sqrt(a * d)
    assert ref.travel_time == pytest.approx(expected_time, rel=1e-12)
    assert ref.t_end == pytest.approx(ref.t_start + expected_time, rel=1e-12)

    t = dense(ref)
    s = ref.load(t)
    speed = np.linalg.norm(s.velocity, axis=-1)
    acc = np.linalg.norm(s.acceleration, axis=-1)
    assert speed.max() <= v * (1 + 1e-12)
    assert speed.max() == pytest.approx(expected_peak, rel=1e-3)
    assert acc.max() <= a * (1 + 1e-12)
    assert acc.max() == pytest.approx(a, rel=1e-12)
    # holds at start until t_start, moves until t_end, then holds exactly at end
    before = t < ref.t_start
    np.testing.assert_array_equal(s.position[before], np.broadcast_to(ref.start, (before.sum(), 3)))
    moving = (t > ref.t_start) & (t < ref.t_end)
    assert np.all(speed[moving] > 0)
    after = t >= ref.t_end
    np.testing.assert_array_equal(s.position[after], np.broadcast_to(ref.end, (after.sum(), 3)))
    assert np.all(s.velocity[after] == 0) and np.all(s.acceleration[after] == 0)
    # the motion stays on the segment
    along = (s.position - ref.start) @ (ref.end - ref.start) / d**2
    off = s.position - ref.start - along[:, None] * (ref.end - ref.start)
    assert np.abs(off).max() < 1e-12 and along.min() >= 0 and along.max() <= 1 + 1e-15
    # the position is continuous up to the arrival (no jump at t_end)
    near = ref.load(np.array([ref.t_end - 1e-9, ref.t_end])).position
    assert np.abs(near[1] - near[0]).max() < 1e-8


def test_waypoint_acceleration_is_piecewise_constant():
    ref = REFERENCES["waypoint"]
    a = np.linalg.norm(ref.load(dense(ref)).acceleration, axis=-1)
    np.testing.assert_allclose(np.unique(a.round(12)), [0.0, ref.a_max], rtol=1e-9)


def test_fast_waypoint_is_the_paper_move_at_15_fts_and_6_fts2():
    m = make_maneuver("waypoint_fast")
    ref, plain = m.reference, REFERENCES["waypoint"]
    assert m.name == "waypoint_fast" and type(ref) is WaypointReference
    np.testing.assert_array_equal(ref.start, plain.start)
    np.testing.assert_array_equal(ref.end, plain.end)
    assert ref.t_start == plain.t_start
    # trapezoid over D = hypot(46, 115) = 123.86 ft: D / v + v / a = 8.26 + 2.5 = 10.76 s
    d = math.hypot(46.0, 115.0)
    assert ref.travel_time == pytest.approx(d / 15.0 + 15.0 / 6.0, rel=1e-12)
    assert ref.travel_time == pytest.approx(10.757, abs=1e-3)
    assert m.duration - ref.t_end >= 20.0  # time to settle after the arrival
    # the limits as flown, from central differences of the position samples alone
    dt = 1e-2
    t = dense(ref, dt)
    p = ref.load(t).position
    speed = np.linalg.norm(p[2:] - p[:-2], axis=-1) / (2 * dt)
    acc = np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=-1) / dt**2
    assert speed.max() / FT == pytest.approx(15.0, rel=1e-9)
    assert acc.max() / FT == pytest.approx(6.0, rel=1e-6)
    # arrives at the end point and stays there at rest
    after = t[1:-1] >= ref.t_end + dt
    np.testing.assert_array_equal(p[1:-1][after], np.broadcast_to(ref.end, (after.sum(), 3)))
    assert not speed[after].any() and not acc[after].any()


def test_waypoint_to_itself_holds():
    ref = WaypointReference(START, START, 1.0, 2.0, 1.0)
    s = ref.load(np.linspace(0, 5, 11))
    np.testing.assert_array_equal(s.position, np.broadcast_to(START, (11, 3)))
    assert not s.velocity.any() and not s.acceleration.any()


# ----------------------------------------------------------------------------- smooth waypoint


@pytest.mark.parametrize("name", ["waypoint_smooth", "waypoint_smooth_short"])
def test_smooth_waypoint_limits_and_endpoint(name):
    ref = REFERENCES[name]
    dt = 1e-3
    t = dense(ref, dt)
    s = ref.load(t)
    speed = np.linalg.norm(s.velocity, axis=-1)
    acc = np.linalg.norm(s.acceleration, axis=-1)
    jerk = ref.jerk(t)
    snap = np.linalg.norm(np.diff(jerk, axis=0), axis=-1) / dt
    tol = 1 + 1e-9
    assert speed.max() <= ref.v_max * tol
    assert acc.max() <= ref.a_max * tol
    assert np.linalg.norm(jerk, axis=-1).max() <= ref.j_max * tol
    assert snap.max() <= ref.s_max * tol
    # ends exactly at end and holds there
    after = t >= ref.t_end
    np.testing.assert_array_equal(s.position[after], np.broadcast_to(ref.end, (after.sum(), 3)))
    # starts exactly at t_start (causal filters)
    before = t <= ref.t_start
    np.testing.assert_array_equal(s.position[before], np.broadcast_to(ref.start, (before.sum(), 3)))
    assert np.all(speed[(t > ref.t_start + dt) & (t < ref.t_end - dt)] > 0)


def test_smooth_waypoint_paper_case_reaches_its_limits():
    ref = REFERENCES["waypoint_smooth"]
    assert (ref.base_acceleration, ref.base_speed) == (ref.a_max, ref.v_max)
    assert ref.filter_times == pytest.approx((1.0, 0.5))
    assert ref.j_max == pytest.approx(2 * FT) and ref.s_max == pytest.approx(4 * FT)
    plain = REFERENCES["waypoint"]
    assert ref.travel_time == pytest.approx(plain.travel_time + 1.5)
    t = dense(ref)
    s = ref.load(t)
    jerk = ref.jerk(t)
    snap = np.linalg.norm(np.diff(jerk, axis=0), axis=-1) / 1e-3
    assert np.linalg.norm(s.velocity, axis=-1).max() == pytest.approx(ref.v_max, rel=1e-9)
    assert np.linalg.norm(s.acceleration, axis=-1).max() == pytest.approx(ref.a_max, rel=1e-9)
    assert np.linalg.norm(jerk, axis=-1).max() == pytest.approx(ref.j_max, rel=1e-9)
    assert snap.max() == pytest.approx(ref.s_max, rel=1e-6)


def test_smooth_short_move_lowers_its_base_profile():
    ref = REFERENCES["waypoint_smooth_short"]
    t1, t2 = ref.filter_times
    assert ref.base_acceleration < ref.a_max
    ramp = ref.base_speed / ref.base_acceleration
    assert ramp >= (t1 + t2) * (1 - 1e-12)
    assert ref.distance / ref.base_speed - ramp >= t1 * (1 - 1e-12)


@pytest.mark.parametrize("name", ["waypoint_smooth", "waypoint_smooth_short"])
def test_smooth_waypoint_has_no_jumps(name):
    ref = REFERENCES[name]
    dt = 1e-4
    t = np.arange(0.0, ref.t_end + 1.0, dt)
    # include the instants that bracket the start and the arrival
    t = np.sort(np.concatenate([t, [ref.t_start, ref.t_end - 1e-12, ref.t_end]]))
    s = ref.load(t)
    gaps = np.diff(t)[:, None]
    step = 1 + 1e-6
    assert np.all(np.abs(np.diff(s.position, axis=0)) <= ref.v_max * gaps * step + 1e-12)
    assert np.all(np.abs(np.diff(s.velocity, axis=0)) <= ref.a_max * gaps * step + 1e-12)
    assert np.all(np.abs(np.diff(s.acceleration, axis=0)) <= ref.j_max * gaps * step + 1e-12)


def test_smooth_waypoint_lags_plain_by_half_the_filter_times():
    smooth, plain = REFERENCES["waypoint_smooth"], REFERENCES["waypoint"]
    # in the cruise, once the end of the first ramp has passed through both filters
    t = np.linspace(10.0 + sum(smooth.filter_times), 17.0, 11)
    np.testing.assert_allclose(
        smooth.load(t).position, plain.load(t - smooth.delay).position, rtol=0, atol=1e-12
    )


def test_smooth_waypoint_converges_to_trapezoid():
    plain = REFERENCES["waypoint"]
    t = dense(plain, 1e-2)
    p = plain.load(t)
    errors = []
    for filt in (1e-1, 1e-2, 1e-3):  # T1 = T2 = filt
        j = plain.a_max / filt
        smooth = SmoothWaypointReference(
            plain.start, plain.end, plain.t_start, plain.v_max, plain.a_max, j, j / filt
        )
        s = smooth.load(t)
        errors.append(np.abs(s.position - p.position).max())
        assert errors[-1] <= plain.v_max * 2 * filt
    assert errors[-1] < 5e-3
    assert errors[0] > errors[1] > errors[2]
    # and the speed too (away from the jumps of the plain acceleration)
    np.testing.assert_allclose(s.velocity, p.velocity, atol=plain.a_max * 2e-3)


# ----------------------------------------------------------------------------- circle


def test_circle_matches_paper():
    ref = make_maneuver("circle").reference
    assert ref.radius == pytest.approx(50 * FT)
    assert ref.speed / FT == pytest.approx(4.19, abs=5e-3)
    assert ref.laps == 1 and ref.t_end == pytest.approx(ref.t_start + 75.0)
    np.testing.assert_allclose(ref.centre, ref.start + np.array([0.0, 50 * FT, 0.0]))


@pytest.mark.parametrize("name", ["circle", "circle_ccw_2laps"])
def test_circle_geometry(name):
    ref = REFERENCES[name]
    t = np.linspace(ref.t_start, ref.t_end, 2001)[:-1]
    s = ref.load(t)
    rel = s.position - ref.centre
    np.testing.assert_allclose(np.linalg.norm(rel, axis=-1), ref.radius, rtol=1e-12)
    np.testing.assert_allclose(s.position[:, 2], ref.start[2])
    np.testing.assert_allclose(np.linalg.norm(s.velocity, axis=-1), ref.speed, rtol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", s.velocity, rel), 0.0, atol=1e-9)
    # centripetal: v^2 / r towards the centre
    np.testing.assert_allclose(s.acceleration, -(ref.speed**2 / ref.radius**2) * rel, atol=1e-12)
    # starts heading north, with the centre on the side the direction says
    v0 = ref.load(ref.t_start).velocity
    np.testing.assert_allclose(v0, [ref.speed, 0.0, 0.0], atol=1e-12)
    side = 1.0 if ref.direction == "clockwise" else -1.0
    np.testing.assert_allclose(ref.centre - ref.start, [0.0, side * ref.radius, 0.0])
    # turn sense seen from above (z down): clockwise = positive z component of r x v
    cross_z = rel[:, 0] * s.velocity[:, 1] - rel[:, 1] * s.velocity[:, 0]
    assert np.all(np.sign(cross_z) == side)


@pytest.mark.parametrize("name", ["circle", "circle_ccw_2laps"])
def test_circle_holds_before_and_returns_to_start(name):
    ref = REFERENCES[name]
    before = ref.load(np.linspace(0.0, ref.t_start, 50, endpoint=False))
    np.testing.assert_array_equal(before.position, np.broadcast_to(ref.start, (50, 3)))
    assert not before.velocity.any() and not before.acceleration.any()
    after = ref.load(np.linspace(ref.t_end, ref.t_end + 30.0, 50))
    np.testing.assert_array_equal(after.position, np.broadcast_to(ref.start, (50, 3)))
    assert not after.velocity.any() and not after.acceleration.any()
    # back at start after each lap (and just before the end), velocity jumps at both ends
    laps = ref.t_start + ref.period * np.arange(ref.laps + 1)
    back = ref.load(np.append(laps, ref.t_end - 1e-9)).position
    np.testing.assert_allclose(back, np.broadcast_to(ref.start, (ref.laps + 2, 3)), atol=1e-8)
    assert np.linalg.norm(ref.load(ref.t_end - 1e-9).velocity) == pytest.approx(ref.speed)
    assert np.linalg.norm(ref.load(ref.t_start).velocity) == pytest.approx(ref.speed)
    assert not ref.load(ref.t_end).velocity.any()
    assert not ref.load(ref.t_start - 1e-9).velocity.any()


# ----------------------------------------------------------------------------- hover, kicks


def test_hover_is_constant():
    ref = make_maneuver("hover").reference
    assert isinstance(ref, HoverReference)
    s = ref.load(np.linspace(-5.0, 200.0, 101))
    np.testing.assert_array_equal(s.position, np.broadcast_to([0.0, 0.0, -20.0], (101, 3)))
    assert not s.velocity.any() and not s.acceleration.any()


def test_hover_kicks_as_specified():
    m = make_maneuver("hover")
    assert m.duration == 90.0
    assert [k.time for k in m.kicks] == [10.0, 50.0]
    np.testing.assert_allclose(m.kicks[0].velocity, [5 * FT, 0.0, 0.0])
    np.testing.assert_allclose(m.kicks[1].velocity, [10 * FT, 0.0, 0.0])
    assert m.duration - m.kicks[-1].time >= 30.0  # Sec. 7.1: 30 s after the kick
    assert make_maneuver("hover", kicks=()).kicks == ()


def test_maneuver_sorts_kicks_and_rejects_bad_ones():
    ref = HoverReference(START)
    k1, k2 = Kick(5.0, (1.0, 0.0, 0.0)), Kick(2.0, (0.0, 1.0, 0.0))
    assert Maneuver("x", ref, 10.0, [k1, k2]).kicks == (k2, k1)
    with pytest.raises(ValueError, match="kicks: times must lie in"):
        Maneuver("x", ref, 4.0, (k1,))
    with pytest.raises(ValueError, match="kicks: times must be distinct"):
        Maneuver("x", ref, 10.0, (k1, Kick(5.0, (0.0, 0.0, 0.0))))
    with pytest.raises(ValueError, match="kicks: every entry must be a Kick"):
        Maneuver("x", ref, 10.0, ((5.0, (1.0, 0.0, 0.0)),))
    with pytest.raises(ValueError, match="time: must be a finite number >= 0"):
        Kick(-1.0, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"velocity: expected shape \(3,\)"):
        Kick(1.0, (0.0, 0.0))


@pytest.mark.parametrize("name", MANEUVER_NAMES)
def test_every_maneuver_fits_its_duration(name):
    m = make_maneuver(name)
    assert m.name == name
    assert m.reference.t_end <= m.duration
    assert all(0.0 <= k.time <= m.duration for k in m.kicks)


# ----------------------------------------------------------------------------- shapes


@pytest.mark.parametrize("name", REFERENCES)
def test_vectorized_call_equals_elementwise(name):
    ref = REFERENCES[name]
    rng = np.random.default_rng(0)
    t = rng.uniform(0.0, ref.t_end + 5.0, size=(4, 6))
    t[0, :4] = [0.0, ref.t_end, *ref.switch_times[:2]] if ref.switch_times else [0, 0, 1, 2]
    batch = ref.load(t)
    for field_name, values in batch._asdict().items():
        assert values.shape == (4, 6, 3), field_name
        one_by_one = np.array([[getattr(ref.load(x), field_name) for x in row] for row in t])
        np.testing.assert_allclose(values, one_by_one, rtol=1e-14, atol=1e-13)
    assert ref.load(3.0).position.shape == (3,)
    assert ref.load(np.float64(3.0)).velocity.shape == (3,)
    assert ref.load([1.0, 2.0]).acceleration.shape == (2, 3)
    assert ref.load(np.empty((0,))).position.shape == (0, 3)
    if isinstance(ref, SmoothWaypointReference):
        assert ref.jerk(t).shape == (4, 6, 3)
        np.testing.assert_allclose(ref.jerk(t)[1, 2], ref.jerk(t[1, 2]), rtol=1e-14, atol=1e-13)


# ----------------------------------------------------------------------------- task


def test_task_defaults_come_from_the_paper():
    task = Task.from_maneuver(make_maneuver("hover"))
    assert task.vehicle_mass == 64.0
    assert task.load_mass == pytest.approx(3.810, abs=1e-3) and task.load_mass == 8.4 * LB
    assert task.cable_length == pytest.approx(14.021, abs=1e-3)
    assert task.gravity == 9.80665 and task.guidance_period == 0.1
    np.testing.assert_array_equal(task.attachment_offset, [0.0, 0.0, 0.0])


@pytest.mark.parametrize("name", MANEUVER_NAMES)
def test_vehicle_reference_is_load_raised_by_cable(name):
    task = Task.from_maneuver(make_maneuver(name), cable_length=10.0)
    t = np.linspace(0.0, task.episode_length, 300).reshape(3, -1)
    load, vehicle = task.load_reference(t), task.vehicle_reference(t)
    np.testing.assert_array_equal(vehicle.position[..., :2], load.position[..., :2])
    np.testing.assert_allclose(vehicle.position[..., 2], load.position[..., 2] - 10.0)
    np.testing.assert_array_equal(vehicle.velocity, load.velocity)
    np.testing.assert_array_equal(vehicle.acceleration, load.acceleration)
    np.testing.assert_array_equal(load.position, task.reference.load(t).position)


def test_from_maneuver_copies_reference_and_duration_and_drops_kicks():
    m = make_maneuver("hover")
    task = Task.from_maneuver(m, vehicle_mass=70.0)
    assert task.reference is m.reference and task.episode_length == m.duration
    assert task.vehicle_mass == 70.0
    assert not any("kick" in f.name for f in dataclasses.fields(task))
    assert task == Task.from_maneuver(make_maneuver("hover"), vehicle_mass=70.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        task.cable_length = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        task.attachment_offset[0] = 1.0
    with pytest.raises(ValueError, match=r"kicks: not a nominal Task field.*allowed: vehicle_mass"):
        Task.from_maneuver(m, kicks=())
    with pytest.raises(ValueError, match="episode_length: not a nominal Task field"):
        Task.from_maneuver(m, episode_length=3.0)


@pytest.mark.parametrize(
    ("field_name", "value", "message"),
    [
        ("vehicle_mass", -1.0, "vehicle_mass: must be a finite number > 0, got -1.0"),
        ("load_mass", 0.0, "load_mass: must be a finite number > 0"),
        ("cable_length", math.nan, "cable_length: must be a finite number > 0"),
        ("gravity", "g", "gravity: must be a finite number > 0"),
        ("guidance_period", 0.0, "guidance_period: must be a finite number > 0"),
        ("guidance_period", 100.0, r"guidance_period: must lie in \(0, episode_length=90.0\]"),
        ("episode_length", math.inf, "episode_length: must be a finite number > 0"),
        ("attachment_offset", (0.0, 1.0), r"attachment_offset: expected shape \(3,\)"),
        ("attachment_offset", (0.0, math.nan, 0.0), "attachment_offset: must be finite"),
        ("reference", "hover", "reference: expected a Reference"),
    ],
)
def test_task_rejects_bad_input(field_name, value, message):
    good = {"reference": HoverReference(START), "episode_length": 90.0}
    with pytest.raises(ValueError, match=message):
        Task(**{**good, field_name: value})


def test_unknown_maneuver_lists_the_known_names():
    with pytest.raises(ValueError, match="name: unknown maneuver 'loop'") as info:
        make_maneuver("loop")
    for name in MANEUVER_NAMES:
        assert name in str(info.value)
    known = {"hover", "waypoint", "circle", "waypoint_smooth", "waypoint_fast"}
    known |= {"waypoint_ridge", "slalom"}  # with obstacles (test_obstacle_maneuvers.py)
    assert set(MANEUVER_NAMES) == known


@pytest.mark.parametrize("name", MANEUVER_NAMES)
def test_unknown_override_lists_the_allowed_keys(name):
    with pytest.raises(ValueError, match=f"radiuss: not a parameter of maneuver '{name}'") as info:
        make_maneuver(name, radiuss=3.0)
    for f in dataclasses.fields(MANEUVER_DEFAULTS[name]):
        assert f.name in str(info.value)


def test_overrides_replace_fields():
    assert make_maneuver("circle", radius=20.0).reference.radius == 20.0
    ref = make_maneuver("waypoint_smooth", j_max=1.0).reference
    assert ref.j_max == 1.0 and ref.s_max == pytest.approx(4 * FT)
    assert make_maneuver("waypoint", duration=60.0).duration == 60.0
    fast = make_maneuver("waypoint_fast", v_max=4.0, duration=50.0)
    assert fast.reference.v_max == 4.0 and fast.reference.a_max == pytest.approx(6 * FT)
    assert fast.duration == 50.0 and fast.name == "waypoint_fast"
    assert make_maneuver("waypoint_fast") != fast
    assert make_maneuver("hover") == make_maneuver("hover")
    assert hash(make_maneuver("circle")) == hash(make_maneuver("circle"))
    assert make_maneuver("circle") != make_maneuver("circle", laps=2)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: make_maneuver("waypoint", v_max=-1), "v_max: must be a finite number > 0, got -1"),
        (lambda: make_maneuver("waypoint", a_max=0.0), "a_max: must be a finite number > 0"),
        (lambda: make_maneuver("waypoint", end=(1.0, 2.0)), r"end: expected shape \(3,\)"),
        (lambda: make_maneuver("waypoint", t_start=-1.0), "t_start: must be a finite number >= 0"),
        (lambda: make_maneuver("waypoint_smooth", j_max=0.0), "j_max: must be a finite number > 0"),
        (lambda: make_maneuver("waypoint_fast", v_max=-15.0), "v_max: must be a finite number > 0"),
        (lambda: make_maneuver("waypoint_fast", a_max=-1.0), "a_max: must be a finite number > 0"),
        (lambda: make_maneuver("waypoint_smooth", s_max=-2), "s_max: must be a finite number > 0"),
        (lambda: make_maneuver("circle", radius=-20.0), "radius: must be a finite number > 0"),
        (lambda: make_maneuver("circle", period=math.inf), "period: must be a finite number > 0"),
        (lambda: make_maneuver("circle", laps=0), "laps: must be an integer >= 1"),
        (lambda: make_maneuver("circle", laps=1.5), "laps: must be an integer >= 1"),
        (lambda: make_maneuver("circle", direction="left"), "direction: must be one of"),
        (lambda: make_maneuver("hover", position=(0, 0, math.nan)), "position: must be finite"),
        (lambda: make_maneuver("hover", duration=0.0), "duration: must be a finite number > 0"),
        (lambda: make_maneuver("hover", duration=20.0), "kicks: times must lie in"),
        (lambda: REFERENCES["circle"].load([1.0, math.nan]), "t: must be finite"),
    ],
)
def test_bad_reference_input_names_the_field(build, message):
    with pytest.raises(ValueError, match=message):
        build()
