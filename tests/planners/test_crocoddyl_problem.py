"""crocoddyl's version of the slung-load problem: the model, the cost mapping, the derivatives."""

from __future__ import annotations

import numpy as np
import pytest

crocoddyl = pytest.importorskip("crocoddyl")
pin = pytest.importorskip("pinocchio")

from planners import crocoddyl_problem as cp  # noqa: E402
from planners.systems import SlungLoadPointMass  # noqa: E402

SYSTEM = SlungLoadPointMass()
L = SYSTEM.cable_length
U_TRIM = SYSTEM.trim_force
WEIGHT = (SYSTEM.vehicle_mass + SYSTEM.load_mass) * SYSTEM.gravity
PAPER_WEIGHTS = {  # Sec. 6.1
    "position": np.array([0.5, 0.5, 0.5, 3.0, 3.0, 3.0]),
    "velocity": np.array([0.5, 0.5, 0.5, 3.0, 3.0, 3.0]),
    "control": np.ones(3),
    "terminal": np.array([0.5, 0.5, 0.5, 2.0, 2.0, 2.0]),
}


def swung(theta: float, phi: float = 0.0, vehicle=(0.0, 0.0, -50.0)) -> np.ndarray:
    """[x_v, x_l]: the load swung by theta from the vertical at azimuth phi."""
    xv = np.asarray(vehicle, dtype=np.float64)
    n = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    return np.concatenate([xv, xv + L * n])


def random_cartesian_state(rng) -> tuple[np.ndarray, np.ndarray]:
    q = swung(rng.uniform(0.0, 0.8), rng.uniform(-np.pi, np.pi), rng.normal(0.0, 20.0, 3))
    return SYSTEM.project(q, rng.normal(0.0, 2.0, 6))


def hover_problem(theta: float = 0.2, n_steps: int = 120):
    q0 = swung(theta)
    q_ref = np.tile(SYSTEM.hanging_configuration(q0[:3]), (n_steps + 1, 1))
    return cp.build_problem(q0, np.zeros(6), q_ref, np.zeros((n_steps + 1, 6)), PAPER_WEIGHTS)


def continuous_model(problem, k: int = 0):
    return problem.runningModels[k].differential


def test_hanging_at_rest_under_trim_force_is_an_equilibrium():
    problem = hover_problem(theta=0.0, n_steps=3)
    dam = continuous_model(problem)
    data = dam.createData()
    x = cp.cartesian_to_state(SYSTEM.hanging_configuration([3.0, -4.0, -50.0]), np.zeros(6), L)
    dam.calc(data, x, U_TRIM)
    assert np.max(np.abs(data.xout)) < 1e-12
    dam.calc(data, x, U_TRIM + np.array([0.0, 0.0, 1.0]))  # ... and not for any other force
    assert abs(data.xout[2] - 1.0 / (SYSTEM.vehicle_mass + SYSTEM.load_mass)) < 1e-12


def test_accelerations_equal_the_projects_point_mass_model():
    # Cartesian accelerations of the pinocchio model (with its gimbal) against
    # SlungLoadPointMass.acceleration at random swung, moving states and forces.
    rng = np.random.default_rng(0)
    dam = continuous_model(hover_problem(n_steps=2))
    data = dam.createData()
    model = dam.state.pinocchio
    pdata = model.createData()
    ids = [model.getFrameId(cp.VEHICLE_FRAME), model.getFrameId(cp.LOAD_FRAME)]
    for _ in range(20):
        q, v = random_cartesian_state(rng)
        u = U_TRIM + rng.normal(0.0, 0.2 * WEIGHT, 3)
        x = cp.cartesian_to_state(q, v, L)
        dam.calc(data, x, u)
        a = np.array(data.xout)
        np.testing.assert_allclose(a[5:7], -a[[4, 3]], atol=1e-12)  # gimbal stays on its set
        pin.forwardKinematics(model, pdata, x[:7], x[7:], a)
        pin.updateFramePlacements(model, pdata)
        cart = np.concatenate(
            [
                pin.getFrameClassicalAcceleration(model, pdata, i, pin.LOCAL_WORLD_ALIGNED).linear
                for i in ids
            ]
        )
        expected = SYSTEM.acceleration(q, v, u)
        np.testing.assert_allclose(
            cart, expected, rtol=0, atol=1e-10 * (1 + np.abs(expected).max())
        )


def test_state_conversion_round_trips_and_checks_the_constraint():
    rng = np.random.default_rng(1)
    problem = hover_problem(n_steps=2)
    for _ in range(10):
        q, v = random_cartesian_state(rng)
        x = cp.cartesian_to_state(q, v, L)
        q_back, v_back = cp.cartesian_trajectory(problem, x[None, :])
        np.testing.assert_allclose(q_back[0], q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(v_back[0], v, rtol=0, atol=1e-10)
    q, v = random_cartesian_state(rng)
    with pytest.raises(ValueError, match="cable length"):
        cp.cartesian_to_state(q + np.array([0, 0, 0, 0, 0, 0.01]), v, L)
    with pytest.raises(ValueError, match="radial"):
        cp.cartesian_to_state(q, v + np.concatenate([np.zeros(3), q[3:] - q[:3]]), L)


def test_cost_reported_by_crocoddyl_equals_the_discrete_cost_formula():
    rng = np.random.default_rng(2)
    n_steps, dt = 40, 0.1
    q0, v0 = random_cartesian_state(rng)
    q_ref = q0 + rng.normal(0.0, 5.0, (n_steps + 1, 6))
    v_ref = rng.normal(0.0, 2.0, (n_steps + 1, 6))
    w = {
        "position": rng.uniform(0.1, 3.0, 6),
        "velocity": rng.uniform(0.1, 3.0, 6),
        "control": rng.uniform(0.1, 3.0, 3),
        "terminal": rng.uniform(0.1, 3.0, 6),
    }
    problem = cp.build_problem(q0, v0, q_ref, v_ref, w, dt=dt)
    us = U_TRIM + rng.normal(0.0, 0.1 * WEIGHT, (n_steps, 3))
    xs = problem.rollout(list(us))
    reported = problem.calc(xs, list(us))

    q, v = cp.cartesian_trajectory(problem, np.array(xs))
    d = q[:, :3] - q[:, 3:]
    np.testing.assert_allclose(np.sum(d * d, axis=1), L**2, rtol=1e-12)  # on the cable
    running = (
        np.sum(w["position"] * (q[:-1] - q_ref[:-1]) ** 2)
        + np.sum(w["velocity"] * (v[:-1] - v_ref[:-1]) ** 2)
        + np.sum(w["control"] * (us - U_TRIM) ** 2)
    )
    expected = dt * running + np.sum(w["terminal"] * (q[-1] - q_ref[-1]) ** 2)
    assert reported == pytest.approx(expected, rel=1e-8)


def _check_against_numdiff(model, x, u=None):
    numdiff = crocoddyl.ActionModelNumDiff(model)
    data, ndata = model.createData(), numdiff.createData()
    args = (x,) if u is None else (x, u)
    model.calc(data, *args)
    model.calcDiff(data, *args)
    numdiff.calc(ndata, *args)
    numdiff.calcDiff(ndata, *args)
    pairs = [("Lx", data.Lx, ndata.Lx)]
    if u is not None:
        pairs += [("Fx", data.Fx, ndata.Fx), ("Fu", data.Fu, ndata.Fu), ("Lu", data.Lu, ndata.Lu)]
    for name, analytic, numeric in pairs:
        analytic, numeric = np.asarray(analytic), np.asarray(numeric)
        scale = max(1.0, float(np.abs(analytic).max()))
        err = float(np.abs(analytic - numeric).max())
        assert err < 1e-5 * scale, (
            f"{name}: max |analytic - numdiff| = {err:.3g} (scale {scale:.3g})"
        )


def test_analytic_derivatives_agree_with_numdiff():
    rng = np.random.default_rng(3)
    n_steps = 4
    q0, v0 = random_cartesian_state(rng)
    q_ref = q0 + rng.normal(0.0, 5.0, (n_steps + 1, 6))
    v_ref = rng.normal(0.0, 2.0, (n_steps + 1, 6))
    w = {k: rng.uniform(0.1, 3.0, size) for k, size in cp.WEIGHT_KEYS.items()}
    problem = cp.build_problem(q0, v0, q_ref, v_ref, w)
    for k in range(5):
        if k < 3:  # on the gimbal set, as in every solve
            x = cp.cartesian_to_state(*random_cartesian_state(rng), L)
        else:  # anywhere in the state space
            x = np.concatenate(
                [rng.normal(0.0, 20.0, 3), rng.normal(0.0, 0.5, 4), rng.normal(0, 2, 7)]
            )
        u = U_TRIM + rng.normal(0.0, 0.2 * WEIGHT, 3)
        _check_against_numdiff(problem.runningModels[k % n_steps], x, u)
        _check_against_numdiff(problem.terminalModel, x)


def test_fddp_from_trim_reduces_the_cost_of_a_swung_hover():
    problem = hover_problem(theta=0.2)
    result = cp.solve_fddp(problem, max_iterations=5)
    print(
        f"\nFDDP N=120: {result.iterations} iterations, {1e3 * result.seconds:.2f} ms, "
        f"cost {result.initial_cost:.6g} -> {result.cost:.6g}, converged={result.converged}"
    )
    assert 1 <= result.iterations <= 5
    assert result.cost < 0.99 * result.initial_cost
    assert result.us.shape == (120, 3) and result.cartesian_positions.shape == (121, 6)
    for arr in (result.us, result.xs, result.cartesian_positions, result.cartesian_velocities):
        assert np.all(np.isfinite(arr))
    assert result.seconds > 0.0
    # The reported cost is the problem's cost of the returned trajectory.
    assert problem.calc(list(result.xs), list(result.us)) == pytest.approx(result.cost, rel=1e-12)


def test_bad_input_is_rejected():
    q0 = swung(0.1)
    q_ref = np.tile(q0, (3, 1))
    with pytest.raises(ValueError, match="keys"):
        cp.build_problem(q0, np.zeros(6), q_ref, np.zeros((3, 6)), {"position": np.ones(6)})
    bad = dict(PAPER_WEIGHTS, control=-np.ones(3))
    with pytest.raises(ValueError, match="control"):
        cp.build_problem(q0, np.zeros(6), q_ref, np.zeros((3, 6)), bad)
    with pytest.raises(ValueError, match="v_ref"):
        cp.build_problem(q0, np.zeros(6), q_ref, np.zeros((4, 6)), PAPER_WEIGHTS)


def test_tracking_weights_object_gives_the_same_problem_as_the_dict():
    from planners.cost import TrackingWeights

    tw = TrackingWeights.paper()
    as_dict = {key: np.asarray(getattr(tw, key)) for key in cp.WEIGHT_KEYS}
    q0 = swung(0.3)
    q_ref = np.tile(SYSTEM.hanging_configuration(q0[:3]), (11, 1))
    v_ref = np.zeros((11, 6))
    us = list(U_TRIM + np.random.default_rng(4).normal(0.0, 50.0, (10, 3)))
    costs = []
    for w in (tw, as_dict):
        problem = cp.build_problem(q0, np.zeros(6), q_ref, v_ref, w)
        costs.append(problem.calc(problem.rollout(us), us))
    assert costs[0] == costs[1] > 0.0
