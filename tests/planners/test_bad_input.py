"""Bad input fails loudly, naming the argument and the allowed range."""

from __future__ import annotations

import numpy as np
import pytest

from planners.errors import IntegrationError, NewtonConvergenceError
from planners.euler import EulerDiscretization
from planners.systems import MassSpring, SlungLoadPointMass
from planners.variational import MidpointVI

SLUNG = SlungLoadPointMass()
Q_HANG = SLUNG.hanging_configuration([0.0, 0.0, -30.0])


@pytest.mark.parametrize("dt", [0.0, -0.1, np.nan, np.inf])
@pytest.mark.parametrize("model_type", [MidpointVI, EulerDiscretization])
def test_time_step_must_be_positive(model_type, dt):
    with pytest.raises(ValueError, match=r"dt: must be a finite number > 0"):
        model_type(SLUNG, dt)


@pytest.mark.parametrize("alpha", [-0.01, 1.01, np.nan])
def test_alpha_must_lie_in_unit_interval(alpha):
    with pytest.raises(ValueError, match=r"alpha: must lie in \[0.0, 1.0\]"):
        MidpointVI(SLUNG, 0.1, alpha)


def test_unknown_or_unavailable_solver():
    with pytest.raises(ValueError, match="solver: must be one of"):
        MidpointVI(SLUNG, 0.1, solver="rk4")
    with pytest.raises(ValueError, match="solver: 'closed_form' needs a system"):
        MidpointVI(MassSpring(), 0.1, solver="closed_form")
    with pytest.raises(ValueError, match="max_iter"):
        MidpointVI(SLUNG, 0.1, max_iter=0)
    with pytest.raises(ValueError, match="system: expected a MechanicalSystem"):
        MidpointVI("slung", 0.1)


@pytest.mark.parametrize(
    ("model", "name"), [(MidpointVI(SLUNG, 0.1), "p"), (EulerDiscretization(SLUNG, 0.1), "qdot")]
)
def test_non_finite_or_misshapen_states(model, name):
    good_q, good_s, good_u = Q_HANG, np.zeros(6), SLUNG.trim_force
    bad_q = good_q.copy()
    bad_q[4] = np.nan
    with pytest.raises(ValueError, match=r"^q: must be finite"):
        model.step(bad_q, good_s, good_u)
    with pytest.raises(ValueError, match=rf"^{name}: must be finite"):
        model.step(good_q, np.full(6, np.inf), good_u)
    with pytest.raises(ValueError, match=r"^u: expected shape \(3,\)"):
        model.linearize(good_q, good_s, np.zeros(2))
    with pytest.raises(ValueError, match=r"^q: expected shape \(6,\)"):
        model.step(good_q[:5], good_s, good_u)
    with pytest.raises(ValueError, match=r"^x0: expected shape \(12,\)"):
        model.rollout(np.zeros(11), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"^us: expected shape \(N, 3\)"):
        model.rollout(np.concatenate([good_q, good_s]), np.zeros((3, 2)))
    us = np.zeros((3, 3))
    us[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"^us: must be finite, first non-finite entry at"):
        model.rollout(np.concatenate([good_q, good_s]), us)
    with pytest.raises(ValueError, match=r"^xs: expected shape \(4, 12\)"):
        model.linearize_trajectory(np.zeros((2, 12)), np.zeros((3, 3)))


def test_configuration_that_cannot_be_projected():
    collapsed = np.concatenate([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])  # load on the vehicle
    with pytest.raises(ValueError, match=r"^q: configuration .* cannot be projected"):
        SLUNG.project(collapsed, np.zeros(6))
    with pytest.raises(ValueError, match=r"^q: configuration .* cannot be projected"):
        MidpointVI(SLUNG, 0.1).initial_state(collapsed, np.zeros(6))
    with pytest.raises(ValueError, match=r"^q: vehicle and load positions coincide"):
        SLUNG.acceleration(collapsed, np.zeros(6), np.zeros(3))


@pytest.mark.parametrize(
    ("field", "value"),
    [("vehicle_mass", 0.0), ("load_mass", -3.8), ("cable_length", np.nan), ("gravity", -9.8)],
)
def test_slung_parameters_must_be_positive(field, value):
    with pytest.raises(ValueError, match=rf"^{field}: must be a finite number > 0"):
        SlungLoadPointMass(**{field: value})


def test_mass_spring_parameters_must_be_positive():
    with pytest.raises(ValueError, match=r"^stiffness"):
        MassSpring(stiffness=-5.0)
    with pytest.raises(ValueError, match=r"^mass"):
        MassSpring(mass=0.0)


def test_newton_iteration_cap_raises_a_clear_error():
    vi = MidpointVI(SLUNG, 0.1, solver="newton", max_iter=1)
    q0, p0 = MidpointVI(SLUNG, 0.1).initial_state(
        Q_HANG + np.array([0, 0, 0, 3, 0, 0]), np.zeros(6), SLUNG.trim_force
    )
    with pytest.raises(NewtonConvergenceError, match="did not converge in 1 iterations"):
        vi.step(q0, p0, SLUNG.trim_force)


@pytest.mark.parametrize("solver", ["closed_form", "newton"])
def test_impossible_step_reports_its_knot(solver):
    # A 1e6 N kick at knot 4 throws the vehicle ~80 m in one step: no configuration at the
    # cable length satisfies the DEL equation.
    vi = MidpointVI(SLUNG, 0.1, solver=solver)
    x0 = np.concatenate(vi.initial_state(Q_HANG, np.zeros(6), SLUNG.trim_force))
    us = np.tile(SLUNG.trim_force, (8, 1))
    us[4] = [1e6, 0.0, 0.0]
    with pytest.raises(IntegrationError) as info:
        vi.rollout(x0, us)
    assert info.value.knot == 4
    assert str(info.value).startswith("step 4: ")
