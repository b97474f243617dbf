"""The world: line and bucket physics, the flight controller with the load, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import eigh

from slung_env.sim.cable import CableParams
from slung_env.sim.load import LoadParams
from slung_env.sim.wind import WindParams
from slung_env.sim.world import SimulationError, World, WorldParams
from slung_env.units import FT

HOVER_LOAD = np.array([0.0, 0.0, -20.0])
# the line integrators the physics tests run with: the explicit reference and the implicit
INTEGRATORS = ("explicit", "implicit")


def held_world(integrator: str | None = None, **cable_changes) -> World:
    """A world with the vehicle held; `integrator` None takes WorldParams' default."""
    cable = dataclasses.replace(CableParams(), **cable_changes)
    line = {} if integrator is None else {"line_integrator": integrator}
    return World(WorldParams(cable=cable, vehicle_mode="held", **line))


def chain_period(world: World) -> float:
    """Exact small-swing period of the discretized line + rigid bucket, hook fixed.

    Lateral coordinates y_1..y_n (internal nodes, then the lid) and the bucket's tilt beta:
    V = sum_s T_s (y_{s+1} - y_s)^2 / (2 l_s) + 1/2 m g h beta^2,
    T = sum 1/2 m_node ydot_i^2 + 1/2 m (ydot_n + h betadot)^2 + 1/2 I betadot^2,
    with the static tensions T_s and stretched lengths l_s of the world's own set-up.
    """
    p = world.params
    cable, g = p.cable, p.gravity
    n = cable.segments
    m_load = p.load.vector(extra_mass=0.5 * cable.node_mass)[0]
    h = p.load.attachment_height
    i_t = p.load.inertia[0]
    tensions = g * (m_load + cable.node_mass * np.arange(n - 1, -1, -1))
    lengths = cable.segment_length + tensions / cable.segment_stiffness()
    size = n + 1
    K = np.zeros((size, size))
    for s in range(n):
        k = tensions[s] / lengths[s]
        a, b = s - 1, s  # coordinates of points s and s + 1 (point 0, the hook, is fixed)
        K[b, b] += k
        if a >= 0:
            K[a, a] += k
            K[a, b] -= k
            K[b, a] -= k
    K[n, n] += m_load * g * h
    M = np.zeros((size, size))
    M[np.arange(n - 1), np.arange(n - 1)] = cable.node_mass
    M[n - 1, n - 1] = m_load
    M[n - 1, n] = M[n, n - 1] = m_load * h
    M[n, n] = m_load * h * h + i_t
    omega = np.sqrt(eigh(K, M, eigvals_only=True)[0])
    return float(2 * np.pi / omega)


def swing_period(world: World, duration: float, speed: float = 0.3) -> float:
    world.set_load_velocity([speed, 0.0, 0.0])
    xs, ts = [], []
    hold = np.zeros(9)
    hold[:3] = world.truth().vehicle_position
    while world.time < duration:
        truth = world.step(hold, 0.05)
        xs.append(truth.load_position[0] - truth.hook_position[0])
        ts.append(truth.time)
    x, t = np.array(xs), np.array(ts)
    i = np.flatnonzero((x[:-1] > 0) & (x[1:] <= 0))
    crossings = t[i] + (t[i + 1] - t[i]) * x[i] / (x[i] - x[i + 1])
    return float(np.mean(np.diff(crossings)))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_pendulum_period_matches_the_chain(integrator):
    world = held_world(integrator)
    expected = chain_period(world)
    # a rigid point-mass pendulum of the line's length would swing in 7.51 s, 2 pi sqrt(L / g)
    # (docs/parameters.md#derived-figures)
    assert 7.4 < expected < 7.7
    assert swing_period(world, 40.0) == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_static_equilibrium_hook_force_is_the_weight_of_load_and_line(integrator):
    world = held_world(integrator)
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    truth = world.step(hold, 5.0)
    p = world.params
    weight = (p.load.mass + p.cable.mass) * p.gravity
    hook_force = truth.hook_tension + 0.5 * p.cable.node_mass * p.gravity
    assert hook_force == pytest.approx(weight, rel=1e-3)
    assert np.max(np.abs(truth.load_velocity)) < 1e-3
    assert not truth.slack


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_energy_is_conserved_without_damping_drag_or_wind(integrator):
    # measured max drift: explicit (0.56 ms) 6e-4, implicit (5 ms) 4e-6 of the swing's energy
    world = held_world(integrator, damping_ratio=0.0, drag_coefficient=0.0)
    world = World(
        dataclasses.replace(
            world.params,
            load=dataclasses.replace(
                LoadParams(), cross_drag_coefficient=0.0, axial_drag_coefficient=0.0
            ),
        )
    )
    rest = world.mechanical_energy()
    world.set_load_velocity([1.0, 0.5, 0.0])
    start = world.mechanical_energy()
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    energies = []
    while world.time < 100.0:
        world.step(hold, 1.0)
        energies.append(world.mechanical_energy())
    drift = np.max(np.abs(np.array(energies) - start))
    assert drift < 1e-3 * (start - rest)  # 0.1% of the swing's energy


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_load_thrown_upward_goes_slack_then_taut(integrator):
    # Thrown up at 4 m/s the bucket flies ~0.8 s with the lid end of the line slack, then the
    # line takes it up with a jerk (measured 355 N, 9.5x the weight, with either integrator)
    # and the elastic nylon throws it up again.
    world = held_world(integrator)
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    weight = world.params.load.mass * world.params.gravity
    world.set_load_velocity([0.0, 0.0, -4.0])  # upward (z down)
    lid_end = np.array([world.step(hold, 0.02).cable_tension[-1] for _ in range(60)])
    first_taut = int(np.argmax(lid_end > 0.0))
    assert np.all(lid_end[:first_taut] == 0.0)
    assert 0.6 < 0.02 * first_taut < 1.0  # about 2 v / g = 0.82 s of flight
    assert np.max(lid_end[first_taut:]) > 3 * weight


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_the_same_seed_gives_the_same_trajectory_bit_for_bit(integrator):
    params = WorldParams(wind=WindParams(speed=3.0, turbulence="light"), line_integrator=integrator)
    runs = []
    for seed in (7, 7, 8):
        world = World(params, seed=seed)
        command = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
        for _ in range(30):
            truth = world.step(command, 0.1)
        runs.append(np.concatenate([truth.load_position, truth.vehicle_position]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_non_finite_state_raises_naming_time_and_part():
    world = held_world()
    world._xl[3] = np.nan
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    with pytest.raises(SimulationError, match=r"t = 0\.010 s: the load became non-finite"):
        world.step(hold, 0.1)


def test_bad_parameters():
    with pytest.raises(ValueError, match="segments"):
        CableParams(segments=0)
    with pytest.raises(ValueError, match="axial_stiffness"):
        CableParams(axial_stiffness=-1.0)
    with pytest.raises(ValueError, match="mass"):
        LoadParams(mass=0.0)
    with pytest.raises(ValueError, match="vehicle_mode"):
        WorldParams(vehicle_mode="pinned")
    with pytest.raises(ValueError, match="time_step_safety"):
        WorldParams(time_step_safety=2.0)
    world = held_world()
    with pytest.raises(ValueError, match="duration"):
        world.step(np.zeros(9), 0.015)
    with pytest.raises(ValueError, match=r"action: commanded velocity\[1\] is not finite"):
        world.step(np.array([0, 0, 0, 0, np.nan, 0, 0, 0, 0.0]), 0.1)
    with pytest.raises(ValueError, match="load_position"):
        world.reset([0.0, np.inf, 0.0])


@pytest.fixture(scope="module")
def reference_flights():
    """The reference follower (Sec. 7.1) through the three maneuvers in the default world."""
    from slung_env.closed_loop import run_closed_loop
    from slung_env.controllers import ReferenceFollower
    from slung_env.maneuvers import Task, make_maneuver

    flights = {}
    for name in ("hover", "waypoint", "circle"):
        maneuver = make_maneuver(name)
        flights[name] = run_closed_loop(
            ReferenceFollower(), maneuver, World(), Task.from_maneuver(maneuver)
        )
    return flights


def test_flight_controller_with_the_load_is_stable_in_all_maneuvers(reference_flights):
    # Measured max vehicle error from its reference: hover 0.34 m, waypoint 1.2 m, circle
    # 1.5 m (the load pulls; the flight controller does not know it is there).
    for name, trace in reference_flights.items():
        vehicle_error = np.linalg.norm(trace.q[:, :3] - trace.q_ref[:, :3], axis=1)
        assert np.max(vehicle_error) < 2.5, name
        assert np.all(np.isfinite(trace.q))


def test_unoptimized_hover_swing_decays_slowly_after_a_10_fps_kick(reference_flights):
    # Sec. 7.1: "the velocity of the load slowly decays and the load retains a 12 foot
    # oscillation at about 30 seconds after the induced velocity disturbance". Ours, 25-35 s
    # after the 10 ft/s kick at 50 s: 12.6 ft amplitude (25 ft peak to peak) from a 13.4 ft
    # peak; the 0.2 m hook offset below the centre of mass sets how slowly (docs/world.md table).
    trace = reference_flights["hover"]
    x_error = trace.load_error[:, 0] / FT
    peak = np.max(np.abs(x_error[trace.window(50.0, 60.0)]))
    late = np.max(np.abs(x_error[trace.window(75.0, 85.0)]))
    assert 10.0 < peak < 17.0
    assert 0.5 * peak < late < peak
    assert 8.0 < late < 16.0


def test_unoptimized_circle_swings_widely(reference_flights):
    # Figs. 10-11: large oscillations. Measured horizontal load error: RMS 7.5 ft, max 16.5 ft;
    # way-point: RMS 11.6 ft, max 24.5 ft.
    for name, rms_floor in (("circle", 4.0), ("waypoint", 6.0)):
        error = reference_flights[name].horizontal_load_error() / FT
        assert np.sqrt(np.mean(error**2)) > rms_floor, name


def test_vortex_shedding_side_force_alternates_at_the_strouhal_frequency():
    # A free bucket (no line, no gravity) in a 5 m/s cross wind: with shedding on, the side
    # force alternates at f = St U / D = 0.2 * 5 / 0.24 = 4.17 Hz; with it off there is none.
    from slung_env.sim.load import LOAD_STATE_SIZE, load_step

    dt = 1e-3
    for shedding in (True, False):
        params = LoadParams(vortex_shedding=shedding)
        p = params.vector()
        x = np.zeros(LOAD_STATE_SIZE)
        x[6] = 1.0
        wind = np.array([-5.0, 0.0, 0.0])  # air moving south past a bucket at rest
        side = []
        for _ in range(2000):
            vy = x[4]
            load_step(x, np.zeros(3), wind, 0.0, p, dt, np.empty((3, 3)))
            side.append((x[4] - vy) / dt * params.mass)  # [N]
            x[3:6] = 0.0  # keep the bucket still so the relative wind stays 5 m/s
        side = np.array(side)
        if not shedding:
            assert np.max(np.abs(side)) < 1e-12
            continue
        crossings = np.count_nonzero(np.diff(np.sign(side)) != 0)
        assert crossings / 2 / 2.0 == pytest.approx(0.2 * 5.0 / 0.24, rel=0.05)
        amplitude = 0.5 * 1.225 * 0.3 * 0.24 * 0.25 * 25.0
        assert np.max(np.abs(side)) == pytest.approx(amplitude, rel=0.01)


def test_a_push_on_the_vehicle_is_recovered():
    world = World()
    start = world.truth().vehicle_position.copy()
    command = np.concatenate([start, np.zeros(6)])
    world.push_vehicle([2.0, 0.0, 0.0])
    assert world.truth().vehicle_velocity[0] == pytest.approx(2.0, abs=1e-9)
    drift = max(
        np.linalg.norm(world.step(command, 0.1).vehicle_position - start) for _ in range(30)
    )
    assert drift > 0.5
    for _ in range(150):
        truth = world.step(command, 0.1)
    assert np.linalg.norm(truth.vehicle_position - start) < 0.3
    with pytest.raises(ValueError, match="velocity_change"):
        world.push_vehicle([np.nan, 0.0, 0.0])


def test_command_transport_delay_shifts_the_response():
    # A 2 m step north: with a 0.3 s delay the vehicle starts moving 0.3 s later.
    def first_motion(delay):
        world = World(WorldParams(command_delay=delay))
        start = world.truth().vehicle_position.copy()
        command = np.concatenate([start + np.array([2.0, 0.0, 0.0]), np.zeros(6)])
        for _ in range(30):
            truth = world.step(command, 0.05)
            if truth.vehicle_position[0] - start[0] > 0.01:
                return truth.time
        return np.inf

    assert first_motion(0.3) - first_motion(0.0) == pytest.approx(0.3, abs=0.051)
    with pytest.raises(ValueError, match="command_delay"):
        WorldParams(command_delay=-0.1)


def test_swing_angles_and_rates_follow_the_geometry():
    world = held_world()
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    world.set_load_velocity([1.0, 0.6, 0.0])
    previous = None
    for _ in range(40):
        truth = world.step(hold, 0.01)
        d = truth.load_position - truth.hook_position
        theta, phi = truth.swing_angles
        r = np.linalg.norm(d)
        # Sec. 5.1: R_l - R_h = r (sin theta cos phi, sin phi, cos theta cos phi)
        np.testing.assert_allclose(
            d,
            r * np.array([np.sin(theta) * np.cos(phi), np.sin(phi), np.cos(theta) * np.cos(phi)]),
            atol=1e-12,
        )
        if previous is not None:
            rates = (truth.swing_angles - previous[0]) / 0.01
            np.testing.assert_allclose(rates, 0.5 * (truth.swing_rates + previous[1]), atol=2e-3)
        previous = (truth.swing_angles.copy(), truth.swing_rates.copy())
    assert abs(truth.swing_angles[0]) > 0.02 and abs(truth.swing_angles[1]) > 0.01


def test_steady_wind_deflects_the_load_downwind():
    # A 10 m/s wind towards east on a held hook: the line leans downwind until drag balances
    # weight. Bucket drag alone, 1/2 rho C_c D H U^2 = 2.57 N against 37.4 N of weight, gives
    # atan(2.57 / 37.4) = 3.9 degrees. The line's drag area (14 m x 6.4 mm x 1.2) is 2.5 times
    # the bucket's and, spread along the line, adds about half its effect: atan(5.9 / 37.4) =
    # 8.9 degrees expected, 8.45 measured.
    world = World(
        WorldParams(vehicle_mode="held", wind=WindParams(speed=10.0, direction=np.pi / 2))
    )
    hold = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    truth = world.step(hold, 40.0)
    d = truth.load_position - truth.hook_position
    lean = np.degrees(np.arctan2(d[1], d[2]))
    bucket_only = np.degrees(
        np.arctan(0.5 * 1.225 * 0.7 * 0.24 * 0.25 * 100.0 / (world.params.load.mass * 9.80665))
    )
    assert bucket_only < lean < 3.0 * bucket_only
    assert abs(d[0]) < 0.05 * abs(d[1])  # east, not north


@pytest.mark.parametrize("integrator", ["implicit", "explicit"])
def test_an_episode_in_steady_wind_starts_at_the_lines_static_lean(integrator):
    # On a held hook the reset's line is the chain's exact static equilibrium in the wind:
    # nothing moves (a plumb start would swing 2 m at this 8.4 degree lean)
    params = WorldParams(
        vehicle_mode="held",
        line_integrator=integrator,
        wind=WindParams(speed=10.0, direction=np.pi / 2),
    )
    world = World(params)
    start = world.reset(np.array([0.0, 0.0, -20.0]), seed=0)
    assert start.load_position == pytest.approx([0.0, 0.0, -20.0], abs=1e-12)
    d = start.load_position - start.hook_position
    assert 8.0 < np.degrees(np.arctan2(d[1], d[2])) < 9.0 and abs(d[0]) < 1e-12
    hold = np.concatenate([start.vehicle_position, np.zeros(6)])
    truth = world.step(hold, 20.0)
    np.testing.assert_allclose(truth.load_position, start.load_position, rtol=0, atol=1e-9)


def test_a_flown_hover_in_steady_wind_starts_nearly_still():
    # Flown, the vehicle starts tilted into the wind with its disturbance observer at the
    # steady pull; what moves is the flight controller settling 6 cm upwind of its command
    # (its attitude loop has no integral on the hook's moment): the load moves 0.10 m in the
    # first 10 s, against 1.15 m from a plumb start in the same 5 m/s (measured)
    world = World(WorldParams(wind=WindParams(speed=5.0)))
    start = world.reset(np.array([0.0, 0.0, -20.0]), seed=0)
    hold = np.concatenate([start.vehicle_position, np.zeros(6)])
    worst = 0.0
    for _ in range(100):
        truth = world.step(hold, 0.1)
        worst = max(worst, float(np.linalg.norm(truth.load_position - start.load_position)))
    assert worst < 0.12


def test_rotor_force_holds_vehicle_and_load_at_hover():
    world = World()
    command = np.concatenate([world.truth().vehicle_position, np.zeros(6)])
    truth = world.step(command, 2.0)
    p = world.params
    weight = (p.vehicle.mass + p.load.mass + p.cable.mass) * p.gravity
    np.testing.assert_allclose(truth.vehicle_force, [0.0, 0.0, -weight], rtol=2e-3, atol=0.5)


def test_tick_samples_give_the_hook_acceleration_at_the_control_rate():
    world = World()
    start = world.truth()
    command = np.concatenate([start.vehicle_position + np.array([3.0, 0.0, 0.0]), np.zeros(6)])
    truth = world.step(command, 0.5)
    ticks = world.last_ticks
    assert ticks.times.shape == (50,) and ticks.times[-1] == pytest.approx(truth.time)
    np.testing.assert_allclose(ticks.hook_velocity[-1], truth.hook_velocity)
    # the mean accelerations integrate back to the velocity change over the step
    change = np.sum(ticks.hook_acceleration(), axis=0) * world.control_period
    np.testing.assert_allclose(change, truth.hook_velocity - start.hook_velocity, atol=1e-12)
    assert np.max(np.abs(ticks.hook_acceleration()[:, 0])) > 0.5  # it is accelerating north


@pytest.mark.parametrize("length", [1e-6, 0.1, 0.99, 100.5, np.inf])
def test_cable_length_outside_its_physical_range_is_refused(length):
    # 1e-6 m used to hang World.step in compiled code (8e11 substeps per period)
    with pytest.raises(ValueError, match=r"^length: must lie in \[1.0, 100.0\] m"):
        CableParams(length=length)
    assert CableParams(length=1.0).length == 1.0 and CableParams(length=100.0).length == 100.0


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        # explicit: the 200-segment line's stability limit, 25763 steps per period
        ({"line_integrator": "explicit", "cable": CableParams(segments=200)}, "cable.segments"),
        ({"line_integrator": "explicit", "time_step_safety": 1e-4}, "time_step_safety"),
        # implicit: the step asked for, or the transverse limit of a tiny safety factor
        ({"implicit_time_step": 1e-8}, "implicit_time_step"),
        ({"time_step_safety": 1e-6}, "time_step_safety"),
    ],
)
def test_substeps_per_flight_control_period_are_bounded(changes, named):
    with pytest.raises(ValueError, match=r"substeps: .* more than the bound 20000") as info:
        World(WorldParams(**changes))
    message = str(info.value)
    assert named in message and "cable.length" in message
    # the count is in the message and is the one that would have been taken
    count = int(message.split(" physics steps")[0].rsplit(" ", 1)[1])
    assert count > 20000


def test_the_finest_lines_in_use_stay_within_the_substep_bound():
    # the bench's reference, a 40-segment explicit line, and 200 implicit segments
    assert World(WorldParams(line_integrator="explicit", cable=CableParams(segments=40))).substeps
    assert World(WorldParams(cable=CableParams(segments=200, length=1.0))).substeps < 20000
    assert World(WorldParams(line_integrator="explicit", cable=CableParams(length=1.0))).substeps
