"""The implicit line integrator: its solve, its slack handling, and the explicit reference.

The physics tests of tests/slung_env/test_world.py (swing period, static hook force, energy,
slack, determinism) run with both integrators; these check the parts and the convergence.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from slung_env.sim.cable import (
    CableParams,
    _solve_active,
    line_geometry_and_drag,
    solve_tensions,
    tension_system,
)
from slung_env.sim.load import (
    LOAD_STATE_SIZE,
    LoadParams,
    attachment_point,
    lid_impulse,
    lid_inverse_mass,
    load_kick,
)
from slung_env.sim.rigid_body import quat_to_matrix
from slung_env.sim.vehicle import VehicleParams, hook_position, hook_velocity, vehicle_step
from slung_env.sim.world import (
    KernelParams,
    World,
    WorldParams,
    _advance_ticks,
    _hook_inverse_mass,
    _hook_kinematics,
    _vehicle_hook_impulse,
)
from slung_env.sim.world_bench import REFERENCE_SEGMENTS, fly_kick, kicked_world

# ----------------------------------------------------------------------------- helpers


def random_line(rng: np.random.Generator, n: int, taut: bool) -> dict:
    """The inputs of `tension_system` for an arbitrary state of an n-segment line."""
    tangents = rng.normal(size=(n, 3))
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    stretch = rng.uniform(1e-4, 0.05, n) if taut else rng.uniform(-0.05, 0.05, n)
    dt = float(rng.uniform(1e-4, 0.02))
    return {
        "tangents": tangents,
        "stretch": stretch,
        "free_rates": rng.uniform(-3.0, 3.0, n),
        "w_hook": float(rng.choice([0.0, rng.uniform(1e-3, 1.0)])),
        "w_lid": float(rng.uniform(0.05, 2.0)),
        "w_node": 1.0 / float(rng.uniform(0.005, 1.0)),
        "k": float(10 ** rng.uniform(2, 6)),
        "c": float(rng.uniform(0.0, 500.0)),
        "lead": float(rng.uniform(0.0, dt)),
        "dt": dt,
    }


def assembled(line: dict) -> np.ndarray:
    """work (n, 5) of `tension_system` for `line`."""
    work = np.zeros((line["tangents"].shape[0], 5))
    tension_system(*line.values(), work)
    return work


def dense_system(line: dict) -> tuple[np.ndarray, np.ndarray]:
    """M (n, n) and b (n,) from the definition, with dense matrices: the stretch-rate
    Jacobian J (n, 3(n+1)), (J v)_s = t_s . (v_{s+1} - v_s), and the points' inverse masses
    W (isotropic at each point, w along any direction), M = I + (c + k lead) dt J W J^T."""
    t = line["tangents"]
    n = t.shape[0]
    J = np.zeros((n, 3 * (n + 1)))
    for s in range(n):
        J[s, 3 * s : 3 * s + 3] = -t[s]
        J[s, 3 * s + 3 : 3 * s + 6] = t[s]
    w = np.full(n + 1, line["w_node"])
    w[0], w[n] = line["w_hook"], line["w_lid"]
    W = np.diag(np.repeat(w, 3))
    beta = line["c"] + line["k"] * line["lead"]
    M = np.eye(n) + beta * line["dt"] * J @ W @ J.T
    b = line["k"] * line["stretch"] + beta * line["free_rates"]
    return M, b


def brute_force_lcp(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The T >= 0 with M T - b >= 0 and T . (M T - b) = 0, by trying every active set."""
    n = b.size
    scale = 1e-9 * (1.0 + np.max(np.abs(b)))
    for size in range(n + 1):
        for active in itertools.combinations(range(n), size):
            T = np.zeros(n)
            idx = list(active)
            if idx:
                T[idx] = np.linalg.solve(M[np.ix_(idx, idx)], b[idx])
            y = M @ T - b
            if np.all(T >= -scale) and np.all(np.delete(y, idx) >= -scale):
                return T
    raise AssertionError("no solution: M is not a P-matrix")


def solved(line: dict) -> tuple[np.ndarray, int]:
    work = assembled(line)
    n = work.shape[0]
    tensions = np.empty(n)
    passes = solve_tensions(work, tensions, np.empty(n, dtype=np.bool_), 3 * n + 10)
    return tensions, passes


seeds = st.integers(min_value=0, max_value=2**32 - 1)
sizes = st.integers(min_value=1, max_value=7)


# ----------------------------------------------------------------------------- the solve


@settings(max_examples=150, deadline=None)
@given(seed=seeds, n=sizes)
def test_the_tridiagonal_system_is_the_dense_one(seed, n):
    line = random_line(np.random.default_rng(seed), n, taut=False)
    work = assembled(line)
    M, b = dense_system(line)
    np.testing.assert_allclose(np.diag(M), work[:, 0], rtol=1e-12)
    np.testing.assert_allclose(np.diag(M, 1), work[: n - 1, 1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.diag(M, -1), work[: n - 1, 1], rtol=1e-12, atol=1e-12)
    assert np.all(np.triu(M, 2) == 0.0)
    np.testing.assert_allclose(b, work[:, 2], rtol=1e-12, atol=1e-9)


@settings(max_examples=150, deadline=None)
@given(seed=seeds, n=sizes)
def test_the_thomas_solve_matches_numpy_on_the_dense_system(seed, n):
    line = random_line(np.random.default_rng(seed), n, taut=False)
    M, b = dense_system(line)
    work = assembled(line)
    tensions = np.empty(n)
    _solve_active(work, np.ones(n, dtype=np.bool_), tensions)  # every segment taut
    expected = np.linalg.solve(M, b)
    np.testing.assert_allclose(tensions, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(b)))


@settings(max_examples=150, deadline=None)
@given(seed=seeds, n=sizes, taut=st.booleans())
def test_the_tension_only_solve_is_the_brute_force_complementarity_solution(seed, n, taut):
    line = random_line(np.random.default_rng(seed), n, taut=taut)
    M, b = dense_system(line)
    tensions, passes = solved(line)
    assert passes > 0  # the active set converged; no clamping
    tol = 1e-9 * (1.0 + np.max(np.abs(b)))
    np.testing.assert_allclose(tensions, brute_force_lcp(M, b), rtol=1e-9, atol=tol)
    y = M @ tensions - b
    assert np.all(tensions >= 0.0)
    assert np.all(y >= -tol)
    assert abs(tensions @ y) <= tol * (1.0 + np.sum(tensions))


def test_a_slack_segment_carries_nothing_and_the_taut_ones_hold():
    # 4 segments, the third folded 5 cm short: it carries exactly 0, its neighbours split
    # around it (each end holds its own part), and the gap keeps closing under no tension.
    n = 4
    line = {
        "tangents": np.tile([0.0, 0.0, 1.0], (n, 1)),
        "stretch": np.array([0.004, 0.004, -0.05, 0.004]),
        "free_rates": np.zeros(n),
        "w_hook": 0.0,
        "w_lid": 1 / 3.8,
        "w_node": 1 / 0.07,
        "k": 1.07e4,
        "c": 45.0,
        "lead": 0.0025,
        "dt": 0.005,
    }
    tensions, passes = solved(line)
    assert passes > 0
    assert tensions[2] == 0.0
    assert np.all(tensions[[0, 1, 3]] > 0.0)
    M, b = dense_system(line)
    assert (M @ tensions - b)[2] > 0.0  # the slack segment would want to push


def test_an_all_slack_line_carries_nothing():
    line = random_line(np.random.default_rng(3), 5, taut=False)
    line["stretch"] = np.full(5, -0.1)
    line["free_rates"] = np.zeros(5)
    tensions, passes = solved(line)
    assert passes == 1 and np.all(tensions == 0.0)


# ----------------------------------------------------------------------------- the end bodies


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_the_vehicle_hook_impulse_is_the_step_with_the_force_in_it(seed):
    # vehicle_step is affine in the hook force: its step with F1 followed by the impulse of F2
    # is its step with F1 + F2 (to round-off), whatever the state
    rng = np.random.default_rng(seed)
    p = VehicleParams(hook_offset=tuple(rng.uniform(-0.3, 0.3, 3))).vector()
    x = np.zeros(17)
    x[0:3], x[3:6] = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
    x[6:10], x[10:13] = random_quaternion(rng), rng.uniform(-2, 2, 3)
    x[13], x[14:17] = rng.uniform(300, 900), rng.uniform(-20, 20, 3)
    thrust, moments = rng.uniform(300, 900), rng.uniform(-50, 50, 3)
    f1, f2, wind = rng.uniform(-100, 100, 3), rng.uniform(-100, 100, 3), rng.uniform(-5, 5, 3)
    dt = rng.uniform(1e-4, 0.01)
    expected = x.copy()
    vehicle_step(expected, thrust, moments, f1 + f2, wind, p, dt)
    got = x.copy()
    R0 = np.empty((3, 3))
    quat_to_matrix(x[6:10], R0)
    vehicle_step(got, thrust, moments, f1, wind, p, dt)
    _vehicle_hook_impulse(got, x[6:10].copy(), R0, f2, p, dt)
    np.testing.assert_allclose(got, expected, rtol=1e-11, atol=1e-11)


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_the_lid_impulse_is_the_kick_with_the_force_in_it(seed):
    rng = np.random.default_rng(seed)
    p = LoadParams(vortex_shedding=bool(rng.integers(2))).vector(extra_mass=0.035)
    x = np.zeros(LOAD_STATE_SIZE)
    x[0:3], x[3:6] = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
    x[6:10], x[10:13], x[13] = random_quaternion(rng), rng.uniform(-3, 3, 3), rng.uniform(0, 6)
    f1, f2, wind = rng.uniform(-100, 100, 3), rng.uniform(-100, 100, 3), rng.uniform(-5, 5, 3)
    dt = rng.uniform(1e-4, 0.01)
    R = np.empty((3, 3))
    expected = x.copy()
    load_kick(expected, f1 + f2, wind, 9.8, p, dt, R)
    got = x.copy()
    load_kick(got, f1, wind, 9.8, p, dt, R)
    lid_impulse(got, R, f2, p, dt)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_the_end_masses_are_the_bodies_response_along_the_segment(seed):
    # 1/m_eff = t . dv_point / (dt |F|) for a force along t: the translation and the rotation
    # about the centre of mass, (r x t)^T I^-1 (r x t), both counted
    rng = np.random.default_rng(seed)
    t = rng.normal(size=3)
    t /= np.linalg.norm(t)
    dt = 1e-3
    # the vehicle at its hook
    p = VehicleParams(hook_offset=tuple(rng.uniform(-0.5, 0.5, 3))).vector()
    x = np.zeros(17)
    x[6:10] = random_quaternion(rng)
    R0 = np.empty((3, 3))
    quat_to_matrix(x[6:10], R0)
    moved = x.copy()
    _vehicle_hook_impulse(moved, x[6:10].copy(), R0, t, p, dt)  # F = 1 N along t
    moved[6:10] = x[6:10]  # the lever at the start of the step, as the solve linearizes
    position, velocity = np.empty(3), np.empty(3)
    _hook_kinematics(moved, p, R0, position, velocity)
    assert t @ velocity / dt == pytest.approx(_hook_inverse_mass(p, R0, t), rel=1e-9)
    assert _hook_inverse_mass(p, R0, t) > 1.0 / p[0]
    # the bucket at its lid
    pl = LoadParams().vector()
    xl = np.zeros(LOAD_STATE_SIZE)
    xl[6:10] = random_quaternion(rng)
    quat_to_matrix(xl[6:10], R0)
    lid_impulse(xl, R0, t, pl, dt)
    attachment_point(xl, pl, np.empty((3, 3)), position, velocity)
    assert t @ velocity / dt == pytest.approx(lid_inverse_mass(pl, R0, t), rel=1e-9)


def test_the_hook_kinematics_are_the_vehicles():
    rng = np.random.default_rng(0)
    p = VehicleParams(hook_offset=(0.1, -0.2, 0.3)).vector()
    x = np.zeros(17)
    x[0:3], x[3:6], x[6:10], x[10:13] = (
        rng.normal(size=3),
        rng.normal(size=3),
        random_quaternion(rng),
        rng.normal(size=3),
    )
    R = np.empty((3, 3))
    quat_to_matrix(x[6:10], R)
    position, velocity = np.empty(3), np.empty(3)
    _hook_kinematics(x, p, R, position, velocity)
    np.testing.assert_allclose(position, hook_position(x, p), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(velocity, hook_velocity(x, p), rtol=1e-14, atol=1e-14)


def test_the_geometry_and_drag_are_the_explicit_lines_without_tension():
    from slung_env.sim.cable import chain_forces

    rng = np.random.default_rng(1)
    n = 5
    px = np.cumsum(rng.normal(0.0, 1.0, (n + 1, 3)), axis=0)
    pv = rng.normal(0.0, 2.0, (n + 1, 3))
    wind = np.array([2.0, -1.0, 0.5])
    expected, tensions = np.empty((n + 1, 3)), np.empty(n)
    l0 = 10.0  # longer than every segment: the explicit line is slack, drag only
    chain_forces(px, pv, wind, l0, 1e4, 40.0, 0.013, expected, tensions)
    assert np.all(tensions == 0.0)
    forces, tangents, stretch = np.empty((n + 1, 3)), np.empty((n, 3)), np.empty(n)
    line_geometry_and_drag(px, pv, wind, l0, 0.013, forces, tangents, stretch)
    np.testing.assert_array_equal(forces, expected)
    d = np.diff(px, axis=0)
    np.testing.assert_allclose(stretch, np.linalg.norm(d, axis=1) - l0, rtol=1e-14)
    np.testing.assert_allclose(tangents, d / np.linalg.norm(d, axis=1, keepdims=True))


# ----------------------------------------------------------------------------- the world


def kicked_hover(duration: float, **params) -> np.ndarray:
    """Load positions (K, 3) of the bench's kicked hover under the reference follower, one
    per 0.1 s."""
    world, command = kicked_world(WorldParams(**params))
    return np.array([world.step(command, 0.1).load_position for _ in range(round(duration / 0.1))])


def test_the_implicit_converges_to_the_explicit_as_the_step_shrinks():
    # The kicked hover under the reference follower, against the explicit line at 1/8 of its
    # usual step (0.07 ms). Measured max load deviation over 5 s: 0.74, 0.36, 0.18, 0.086 mm
    # at 10, 5, 2.5, 1.25 ms: first order, set by the vehicle's semi-implicit Euler (the
    # explicit line's own at its 0.56 ms: 0.065 mm; over 20 s 4.4 mm at 5 ms).
    reference = kicked_hover(5.0, line_integrator="explicit", time_step_safety=0.1)
    errors = []
    for step in (0.01, 0.005, 0.0025, 0.00125):
        positions = kicked_hover(5.0, line_integrator="implicit", implicit_time_step=step)
        errors.append(float(np.max(np.linalg.norm(positions - reference, axis=1))))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 1.7), errors  # halving the step halves the error
    assert errors[1] < 5e-4 and errors[-1] < 1.2e-4, errors


def test_without_drag_or_damping_the_held_line_is_second_order():
    # The position-form Stormer-Verlet of the line and the bucket: with the vehicle held and
    # nothing velocity-dependent, halving the step quarters the error (measured 1.6, 0.46,
    # 0.11 mm at 10, 5, 2.5 ms over 20 s of a 10 ft/s swing)
    cable = dataclasses.replace(CableParams(), damping_ratio=0.0, drag_coefficient=0.0)
    load = dataclasses.replace(LoadParams(), cross_drag_coefficient=0.0, axial_drag_coefficient=0.0)

    def swing(**params) -> np.ndarray:
        world = World(WorldParams(cable=cable, load=load, vehicle_mode="held", **params))
        world.set_load_velocity([3.048, 0.0, 0.0])
        hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
        return np.array([world.step(hold, 0.1).load_position for _ in range(200)])

    reference = swing(line_integrator="explicit", time_step_safety=0.05)
    errors = [
        float(np.max(np.linalg.norm(swing(implicit_time_step=s) - reference, axis=1)))
        for s in (0.01, 0.005, 0.0025)
    ]
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0, errors


def test_the_kicked_hover_stays_within_2_cm_of_the_40_segment_explicit_line():
    # The world benchmark's case over its full 20 s (bench.py): measured 1.89 cm at the
    # default 5 ms, against 1.59 cm for the 5-segment explicit line (and 2.24 cm at 10 ms).
    reference, _, _ = fly_kick(REFERENCE_SEGMENTS, 20.0, "explicit")
    implicit, _, dt = fly_kick(5, 20.0, "implicit")
    assert dt == WorldParams().implicit_time_step
    assert np.max(np.linalg.norm(implicit - reference, axis=1)) < 0.02


def test_a_line_with_slack_segments_lets_the_bucket_fall_freely():
    # The bucket lifted 0.5 m above its hanging place (the lowest segments folded): the
    # folded segments carry nothing and the bucket falls at g, as with the explicit line
    for integrator in ("explicit", "implicit"):
        world = World(WorldParams(vehicle_mode="held", line_integrator=integrator))
        world._xl[2] -= 0.5  # up (NED)
        hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
        z0 = world.truth().load_position[2]
        truth = world.step(hold, 0.1)
        assert truth.cable_tension[-1] == 0.0, integrator
        fallen = truth.load_position[2] - z0
        assert fallen == pytest.approx(0.5 * 9.80665 * 0.1**2, rel=0.06), integrator
        assert np.all(truth.cable_tension >= 0.0)


@pytest.mark.parametrize("segments", [2, 40])
def test_other_segment_counts_fly_the_kick_with_the_implicit_line(segments):
    # 40 segments: the transverse limit (8.7 ms under the static tension) is above the 5 ms
    # step; the flight stays close to the explicit line of the same count (measured 0.27 and
    # 0.37 mm over 3 s)
    positions, _, dt = fly_kick(segments, 3.0, "implicit")
    reference, _, _ = fly_kick(segments, 3.0, "explicit")
    assert dt == 0.005
    assert np.max(np.linalg.norm(positions - reference, axis=1)) < 0.002


def test_the_physics_step():
    assert WorldParams().line_integrator == "implicit"
    world = World()
    assert world.substeps == 2 and world.physics_dt == pytest.approx(0.005)
    assert World(WorldParams(implicit_time_step=0.004)).substeps == 3  # rounded down to 1/300 s
    assert World(WorldParams(implicit_time_step=0.05)).substeps == 1  # one per period at most
    explicit = World(WorldParams(line_integrator="explicit"))
    assert explicit.substeps == 18 and explicit.physics_dt == pytest.approx(0.01 / 18)
    # 200 segments: the transverse limit (1.7 ms under the static tension) sets the step
    cable = CableParams(segments=200)
    world = World(WorldParams(cable=cable, vehicle_mode="held"))
    tension = (world._pload[0] + cable.node_mass * 199) * world.params.gravity
    assert world.physics_dt <= 0.8 * cable.transverse_time_step(tension)
    assert world.physics_dt > 0.5 * 0.8 * cable.transverse_time_step(tension)


def test_transverse_time_step():
    cable = CableParams()
    tension = (LoadParams().mass + cable.mass) * 9.80665
    w = 2.0 * np.sqrt(tension / (cable.node_mass * cable.segment_length))
    assert cable.transverse_time_step(tension) == pytest.approx(2.0 / w)
    assert 0.06 < cable.transverse_time_step(tension) < 0.08
    assert CableParams(segments=1).transverse_time_step(tension) == np.inf
    assert cable.transverse_time_step(0.0) == np.inf


@njit(cache=False)
def _call_like_the_batch(kp, args):
    # the batch builds the KernelParams in compiled code and passes the state arrays
    params = KernelParams(
        kp.vehicle, kp.controller, kp.load, kp.held, kp.node_mass, kp.segment_length,
        kp.stiffness, kp.damping, kp.drag_factor, kp.half_segment_weight, kp.gravity,
        kp.control_period, kp.substeps, kp.dt, kp.implicit, kp.theta,
    )  # fmt: skip
    return _advance_ticks(
        params,
        args[0],
        args[1],
        args[2],
        args[3],
        args[4],
        args[5],
        args[6],
        args[7],
        args[8],
        args[9],
        args[10],
        args[11],
        args[12],
    )


def test_advance_ticks_from_compiled_code_follows_world_step():
    # a compiled caller (the batch) with a World's KernelParams, which carry WorldParams'
    # integrator (the implicit line, theta 1/2): the same trajectory as World.step
    worlds = [World(), World()]
    command = np.concatenate([worlds[0].truth().vehicle_position + 1.0, np.zeros(6)])
    worlds[0].step(command, 0.1)
    commands = np.ascontiguousarray(np.tile(command, (10, 1)))
    arguments = worlds[1]._kernel_arguments(
        commands, np.zeros((10, 3)), np.empty((10, 3)), np.empty((10, 4))
    )
    kp = arguments[0]
    assert len(arguments) == 14 and kp is worlds[1].kernel_params
    assert (kp.implicit, kp.theta) == (True, 0.5)
    status, _ = _call_like_the_batch(kp, arguments[1:])
    assert status == 0
    np.testing.assert_array_equal(worlds[1]._xv, worlds[0]._xv)
    np.testing.assert_array_equal(worlds[1]._xl, worlds[0]._xl)
    np.testing.assert_array_equal(worlds[1]._px[1:-1], worlds[0]._px[1:-1])


def test_bad_line_integrator_parameters():
    with pytest.raises(
        ValueError, match=r"line_integrator: must be one of 'explicit', 'implicit', got 'rk4'"
    ):
        WorldParams(line_integrator="rk4")
    for bad in (0.0, -0.001, np.nan, np.inf):
        with pytest.raises(ValueError, match="implicit_time_step"):
            WorldParams(implicit_time_step=bad)
    for bad in (0.4, 1.1, np.nan):
        with pytest.raises(ValueError, match=r"implicit_theta: must lie in \[0.5, 1\]"):
            WorldParams(implicit_theta=bad)
