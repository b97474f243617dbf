"""acados NMPC: the same OCP as the DDP guidance, checked against VI-DDP, in closed loop, on
failure and without the extra.

The solvers are compiled into a temporary cache (a few seconds each); tests that need acados
skip, saying why, when the `acados` extra is not installed.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import acados_guidance, acados_ocp
from planners.acados_ocp import GuidanceOCP, SolverKey, cartesian, minimal_state
from planners.cost import TrackingWeights, tracking_problem
from planners.ddp import DDP, DDPSettings
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.controllers import make_controller, missing_requirement
from slung_env.env import SlungLoadEnv, run_controller
from slung_env.evaluation.study import parse_block
from slung_env.sim.lumped_drag import LOAD_DRAG
from slung_env.units import FT

needs_acados = pytest.mark.skipif(
    not acados_ocp.acados_available(), reason="the acados extra is not installed (.[acados])"
)
N, DT = 120, 0.1


@pytest.fixture(scope="module", autouse=True)
def solver_cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(acados_ocp.CACHE_VARIABLE, str(tmp_path_factory.mktemp("acados")))
        yield


def problem():
    """The way-point at 8 s with the load 2 m off its reference and swinging east."""
    env = SlungLoadEnv("waypoint", observation_mode="true")
    task = env.task
    system = SlungLoadPointMass(vehicle_mass=task.vehicle_mass, load_mass=task.load_mass,
                                cable_length=task.cable_length, gravity=task.gravity)  # fmt: skip
    times = 8.0 + DT * np.arange(N + 1)
    vehicle, load = task.vehicle_reference(times), task.load_reference(times)
    q_ref = np.hstack([vehicle.position + task.attachment_offset, load.position])
    v_ref = np.hstack([vehicle.velocity, load.velocity])
    q, v = q_ref[0].copy(), v_ref[0].copy()
    q[3] += 2.0
    v[4] += 0.5
    return system, q, v, q_ref, v_ref


def converged_vi_ddp(system, q, v, q_ref, v_ref):
    model = MidpointVI(system, DT)
    trim = system.trim_force
    x0 = np.concatenate(model.initial_state(q, v, trim))
    problem = tracking_problem(model, TrackingWeights.paper(), x0, q_ref, v_ref, trim)
    settings = DDPSettings(max_iterations=200, min_expected_decrease=1e-12)
    return DDP(problem, settings).solve(np.tile(trim, (N, 1))), problem


def solve_ocp(integrator, solver, system, q, v, q_ref, v_ref, iterations=50):
    ocp = GuidanceOCP(SolverKey(integrator, N, DT, 0.5, solver, iterations))
    ocp.configure(system, TrackingWeights.paper())
    x0 = ocp.initial_state(q, v)
    us0 = np.tile(system.trim_force, (N, 1))
    return ocp, ocp.solve(x0, np.tile(x0, (N + 1, 1)), us0, q_ref, v_ref)


@needs_acados
def test_with_the_vi_as_dynamics_acados_and_vi_ddp_meet_at_the_same_optimum():
    # the same discrete problem solved by two different methods (DDP, and SQP with a
    # Gauss-Newton Hessian on a QP by HPIPM): they must agree to their convergence tolerance
    # (measured: 1e-12 relative in cost, 6e-5 N in controls of a 665 N trim)
    system, q, v, q_ref, v_ref = problem()
    ddp, vi_problem = converged_vi_ddp(system, q, v, q_ref, v_ref)
    _, sol = solve_ocp("vi", "sqp", system, q, v, q_ref, v_ref)
    assert sol.status == 0
    assert sol.cost == pytest.approx(ddp.cost, rel=1e-9)
    # acados' cost is eq. 67 itself (the stage terms scaled by dt, W = 2 diag(w))
    assert vi_problem.cost(sol.xs, sol.us) == pytest.approx(sol.cost, rel=1e-12)
    # [N]: 3x the measured 6e-5, for the two solvers' different paths to the same optimum
    np.testing.assert_allclose(sol.us, ddp.us, atol=2e-4)
    np.testing.assert_allclose(sol.xs, ddp.xs, atol=2e-4)


@needs_acados
@pytest.mark.parametrize("integrator", ["rk4", "irk"])
def test_the_continuous_model_converges_to_the_vi_ddp_plan(integrator):
    # RK4 (or Gauss-Legendre) on the minimal-coordinate model against the VI: the same
    # continuous problem by two discretizations, so the plans agree to the discretization
    # error (measured 0.032 N of 665 N, cost 0.06%)
    system, q, v, q_ref, v_ref = problem()
    ddp, _ = converged_vi_ddp(system, q, v, q_ref, v_ref)
    _, sol = solve_ocp(integrator, "sqp", system, q, v, q_ref, v_ref)
    assert sol.status == 0
    np.testing.assert_allclose(sol.us, ddp.us, atol=0.1)
    assert sol.cost == pytest.approx(ddp.cost, rel=2e-3)
    # the plan's Cartesian velocities are the minimal coordinates' (finite differences of the
    # positions along the plan, to the O(dt^2) of the central difference)
    positions, velocities = cartesian(sol.xs, system.cable_length)
    central = (positions[2:] - positions[:-2]) / (2 * DT)
    np.testing.assert_allclose(velocities[1:-1], central, atol=0.02)
    assert np.allclose(np.linalg.norm(positions[:, :3] - positions[:, 3:], axis=1),
                       system.cable_length)  # fmt: skip


def windy(system):
    """The problem's model with the project's load drag in 6.7 m/s of wind (north-west-ish)."""
    return dataclasses.replace(system, load_drag=LOAD_DRAG, air_velocity=(6.0, -3.0))


@needs_acados
def test_with_drag_acados_on_the_vi_and_vi_ddp_meet_at_the_same_optimum():
    # The trapezoidal drag in casadi (p_{k+1} by unrolled Newton steps), with the drag and the
    # wind as runtime parameters: one solver, first solved in still air, then given the wind
    # (no recompilation), must meet the VI-DDP optimum of the windy model to the no-drag
    # test's tolerances (measured: cost 2e-15 relative, controls 6e-7 N, states 3e-7)
    calm, q, v, q_ref, v_ref = problem()
    system = windy(calm)
    ddp, vi_problem = converged_vi_ddp(system, q, v, q_ref, v_ref)
    ocp, still = solve_ocp("vi", "sqp", calm, q, v, q_ref, v_ref)
    ocp.set_system(system)
    x0 = ocp.initial_state(q, v)
    sol = ocp.solve(x0, np.tile(x0, (N + 1, 1)), np.tile(system.trim_force, (N, 1)), q_ref,
                    v_ref)  # fmt: skip
    assert sol.status == 0 and still.status == 0
    assert sol.cost == pytest.approx(ddp.cost, rel=1e-9)
    assert vi_problem.cost(sol.xs, sol.us) == pytest.approx(sol.cost, rel=1e-12)
    np.testing.assert_allclose(sol.us, ddp.us, atol=2e-4)
    np.testing.assert_allclose(sol.xs, ddp.xs, atol=2e-4)
    # the wind changed the plan: the vehicle leans the line into it
    assert np.max(np.abs(sol.us - still.us)) > 1.0


@needs_acados
@pytest.mark.parametrize("integrator", ["rk4", "irk"])
def test_with_drag_the_continuous_model_converges_to_the_vi_ddp_plan(integrator):
    # the continuous drag-forced model against the VI's trapezoidal drag: the
    # discretizations' difference, second order in the drag as in the rest (measured: 0.015 N
    # of 665 N for RK4 and IRK, cost 0.034%; in still air 0.032 N, 0.057%; at half and twice
    # the drag 0.022 / 0.018 N; the VI's first-order knot drag had 0.146 N, 0.080%)
    calm, q, v, q_ref, v_ref = problem()
    system = windy(calm)
    ddp, _ = converged_vi_ddp(system, q, v, q_ref, v_ref)
    _, sol = solve_ocp(integrator, "sqp", system, q, v, q_ref, v_ref)
    assert sol.status == 0
    np.testing.assert_allclose(sol.us, ddp.us, atol=0.05)
    assert sol.cost == pytest.approx(ddp.cost, rel=1e-3)


@needs_acados
@pytest.mark.parametrize(("dt", "alpha"), [(0.1, 0.5), (0.05, 0.3)])
def test_the_vi_model_is_the_compiled_step_with_its_trapezoidal_drag(dt, alpha):
    # casadi's "vi" dynamics (the drag at both knots, p_{k+1} by DRAG_NEWTON_STEPS unrolled
    # Newton steps) and their Jacobians against the compiled closed form and its
    # linearization (measured, up to 8.5x the project's drag and 25 m/s of slip: 2e-16 of the
    # state, 1e-14 of the Jacobians; with 2 Newton steps 2e-9 / 7e-9)
    import casadi as ca

    x, u, par, dynamics, _, _ = acados_ocp._vi_model(dt, alpha)
    step = dynamics["disc_dyn_expr"]
    f = ca.Function("f", [x, u, par], [step, ca.jacobian(step, ca.vertcat(x, u))])
    rng = np.random.default_rng(3)
    for drag, wind in ((LOAD_DRAG, (6.0, -3.0)), (0.5, (15.0, 10.0)), (0.0, (0.0, 0.0))):
        system = SlungLoadPointMass(load_drag=drag, air_velocity=wind)
        vi = MidpointVI(system, dt, alpha)
        for _ in range(20):
            theta, phi = rng.uniform(0.0, 1.0), rng.uniform(0.0, 2 * np.pi)
            s = [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
            vehicle = np.array([0.0, 0.0, -30.0])
            q = np.concatenate([vehicle, vehicle + system.cable_length * np.array(s)])
            q0, p0 = vi.initial_state(q, rng.normal(0, 4, 6))
            u0 = system.trim_force + rng.normal(0, 100, 3)
            x1 = np.concatenate(vi.step(q0, p0, u0))
            AB = np.hstack(vi.linearize(q0, p0, u0))
            y, J = (np.array(a) for a in f(np.concatenate([q0, p0]), u0,
                                           acados_ocp.parameters(system)))  # fmt: skip
            np.testing.assert_allclose(y.ravel(), x1, rtol=0, atol=1e-13 * np.max(np.abs(x1)))
            np.testing.assert_allclose(J, AB, rtol=0, atol=1e-12 * np.max(np.abs(AB)))


@needs_acados
def test_in_a_steady_wind_acados_settles_where_vi_ddp_does():
    # the guidance model as the plant (planners.model_loop) in 5 m/s: the controllers read
    # the wind every cycle and acados gets it as parameters; the steady load error (mean over
    # 30-40 s) is VI-DDP's (measured 0.068737 m downwind; acados on the VI 0.068737, on RK4
    # 0.068721) and not the still-air planner's (1.197 m)
    from planners.guidance import VIDDPGuidance
    from planners.model_loop import run_on_model
    from slung_env.maneuvers import make_maneuver

    system = SlungLoadPointMass(load_drag=LOAD_DRAG, air_velocity=(5.0, 0.0))
    hover = make_maneuver("hover", kicks=())
    errors = {}
    for name, controller in (
        ("vi-ddp", VIDDPGuidance()),
        ("vi", acados_guidance.AcadosGuidance(integrator="vi")),
        ("rk4", acados_guidance.AcadosGuidance()),
        ("still air", acados_guidance.AcadosGuidance(wind_model=False)),
    ):
        trace = run_on_model(controller, hover, system=system, duration=40.0)
        errors[name] = trace.load_error[trace.window(30.0, 40.0)].mean(axis=0)
        assert controller.diagnostics["plan_ok"], controller.diagnostics
    np.testing.assert_allclose(errors["vi"], errors["vi-ddp"], atol=1e-6)
    np.testing.assert_allclose(errors["rk4"], errors["vi-ddp"], atol=1e-4)
    assert errors["still air"][0] > 10 * errors["vi-ddp"][0] > 0.5


def test_the_solver_digest_carries_the_model_form(monkeypatch):
    # a cached solver of an older model (four parameters, no drag) must never be loaded: the
    # model's form is part of the digest that names the cache directory and the model
    key = SolverKey("vi", N, DT, 0.5, "sqp", 50)
    before = key.digest()
    monkeypatch.setattr(acados_ocp, "MODEL_FORM", "another form")
    assert key.digest() != before
    assert acados_ocp.PARAMETERS[4:] == ("load_drag", "w_x", "w_y")
    # and the installation's location: a solver built in one venv loads that venv's acados
    # libraries, so another venv (CI makes and deletes one a run) must build its own
    import importlib.util

    monkeypatch.undo()
    spec = importlib.util.find_spec("acados")
    moved = type(spec)(spec.name, spec.loader, origin="/elsewhere/acados/__init__.py")
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: moved)
    assert key.digest() != before
    monkeypatch.undo()
    assert key.digest() == before
    system = windy(SlungLoadPointMass())
    np.testing.assert_array_equal(acados_ocp.parameters(system)[4:], [LOAD_DRAG, 6.0, -3.0])


@given(
    theta=st.floats(-1.2, 1.2), phi=st.floats(-1.2, 1.2),
    rates=st.lists(st.floats(-2, 2), min_size=2, max_size=2),
    vehicle_velocity=st.lists(st.floats(-10, 10), min_size=3, max_size=3),
)  # fmt: skip
@settings(max_examples=100, deadline=None)
def test_minimal_coordinates_round_trip(theta, phi, rates, vehicle_velocity):
    length = 14.15
    x = np.concatenate([[1.0, -2.0, -30.0], [theta, phi], vehicle_velocity, rates])
    q, v = cartesian(x[None, :], length)
    np.testing.assert_allclose(minimal_state(q[0], v[0]), x, atol=1e-9)


@needs_acados
@pytest.mark.parametrize("wind_model", [False, True])
def test_acados_nmpc_flies_the_hover_like_vi_ddp_in_closed_loop(wind_model):
    # true state, the kicked hover for 60 s: RTI with RK4 against VI-DDP (measured without
    # the wind model: cost 2,647.0 against 2,644.5; with the load's drag, in the hover's calm
    # air: 2,600.9 against 2,598.0)
    env = SlungLoadEnv("hover", observation_mode="true", duration=60.0)
    costs = {}
    for name in ("vi-ddp", "acados-nmpc"):
        controller = make_controller(name, wind_model=wind_model)
        _, rewards, _ = run_controller(env, controller, seed=0, latency="off")
        assert controller.diagnostics["plan_ok"], controller.diagnostics
        costs[name] = -sum(rewards)
    if not wind_model:
        # docs/guidance.md's figures (the paper's model, no aerodynamics), deterministic in
        # the true state: to their printed rounding
        assert costs["acados-nmpc"] == pytest.approx(2647.0, abs=0.05)
        assert costs["vi-ddp"] == pytest.approx(2644.5, abs=0.05)
    else:
        assert costs["acados-nmpc"] == pytest.approx(costs["vi-ddp"], rel=3e-3)


@needs_acados
def test_a_failed_solve_keeps_the_last_good_plan_and_says_the_status():
    env = SlungLoadEnv("waypoint", observation_mode="true", duration=12.0)
    controller = make_controller("acados-nmpc", solver="sqp", max_iterations=1)
    obs, info = env.reset(seed=0)
    controller.reset(info["task"], obs, info)
    first = controller.act(obs, info)  # from the trim, one SQP iteration: not converged
    d = controller.diagnostics
    assert not d["plan_ok"] and "acados status 2 (maximum number of iterations" in d["plan_message"]
    assert "no plan yet, commanding the reference" in d["plan_message"]
    ref = info["task"].vehicle_reference(0.0)
    np.testing.assert_allclose(first[:3], ref.position)


@needs_acados
def test_bad_options_are_refused_with_the_field_named():
    for options, field in (({"integrator": "euler"}, "integrator"), ({"solver": "ip"}, "solver"),
                           ({"integrator": "rk4", "alpha": 0.3}, "alpha"),
                           ({"max_iterations": 0}, "max_iterations"),
                           ({"max_iterations": 2.5}, "max_iterations"),
                           ({"dt": -0.1}, "dt")):  # fmt: skip
        with pytest.raises(ValueError, match=f"^{field}: "):
            make_controller("acados-nmpc", **options)


def test_without_the_extra_the_error_names_it_and_studies_leave_it_out(monkeypatch, capsys):
    monkeypatch.setattr(acados_guidance, "acados_available", lambda: False)
    with pytest.raises(ImportError, match=r"pip install -e \"\.\[acados\]\""):
        make_controller("acados-nmpc")
    assert "acados" in missing_requirement("acados-nmpc")
    assert missing_requirement("vi-ddp") == ""
    block = parse_block({"controllers": ["vi-ddp", "acados-nmpc"], "maneuvers": ["hover"]})
    assert block.controllers == ("vi-ddp",)
    assert "controller 'acados-nmpc' left out: acados is not installed" in capsys.readouterr().err
    with pytest.raises(ValueError, match="none of them can run here"):
        parse_block({"controllers": ["acados-nmpc"], "maneuvers": ["hover"]})


@needs_acados
def test_rti_is_one_iteration_and_sqp_reaches_the_converged_cost():
    # the guidance benchmark's problem (the kicked hover, cold started from the trim)
    system = SlungLoadPointMass()
    q = system.hanging_configuration([0.0, 0.0, -34.0])
    v = np.array([0.0, 0.0, 0.0, 10.0 * FT, 0.0, 0.0])
    q_ref, v_ref = np.tile(q, (N + 1, 1)), np.zeros((N + 1, 6))
    _, rti = solve_ocp("rk4", "rti", system, q, v, q_ref, v_ref, iterations=1)
    _, sqp = solve_ocp("rk4", "sqp", system, q, v, q_ref, v_ref)
    assert rti.iterations == 1 and sqp.iterations > 1
    assert sqp.cost == pytest.approx(1937.2, abs=0.1)  # measured beside acados' own runs


@needs_acados
def test_acados_and_torch_share_a_process(tmp_path):
    # a study worker flies acados-nmpc and then ppo: with acados' libraries loaded globally
    # (RTLD_GLOBAL) the second crashed with SIGSEGV; a subprocess, so a crash fails this test
    # instead of killing the run
    script = """
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv
env = SlungLoadEnv("hover", observation_mode="synthetic", duration=1.0)
for name in ("acados-nmpc", "ppo"):
    obs, info = env.reset(seed=0)
    controller = make_controller(name)
    controller.reset(info["task"], obs, info)
    controller.act(obs, info)
print("both acted")
"""
    env = {**os.environ, acados_ocp.CACHE_VARIABLE: str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0 and "both acted" in done.stdout, done.stderr[-2000:]
