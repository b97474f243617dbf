"""The mass-spring of Sec. 2.3 against its analytic solution (the paper's Fig. 1 claims)."""

from __future__ import annotations

import numpy as np
import pytest

from planners.euler import EulerDiscretization
from planners.fig1_mass_spring import main as fig1_main
from planners.fig1_mass_spring import simulate
from planners.systems import MassSpring
from planners.variational import MidpointVI

SYSTEM = MassSpring()


def final_error(model, t_end: float = 10.0) -> float:
    """|q_N - q(t_end)| from q(0) = 0, qdot(0) = 1 with no input."""
    n = round(t_end / model.dt)
    x0 = np.concatenate(model.initial_state(np.zeros(1), np.ones(1)))
    xs = model.rollout(x0, np.zeros((n, 1)))
    q_exact, _ = SYSTEM.analytic_solution(n * model.dt, 0.0, 1.0)
    return abs(xs[-1, 0] - float(q_exact))


def test_vi_is_accurate_at_large_step_and_euler_is_not():
    # Measured over 10 s at dt = 0.05: VI 1.02e-2 m, Euler 0.957 m (amplitude 0.447 m).
    run = simulate(0.05, 10.0)
    assert run.max_error_vi < 0.015
    assert run.max_error_euler > 0.5
    assert run.max_error_euler > 50 * run.max_error_vi


def test_vi_energy_is_conserved_over_1e5_steps():
    # The midpoint VI of a linear system conserves the quadratic energy exactly, so the
    # error is round-off only (measured 1.8e-13 relative); a drift would show in the tail.
    vi = MidpointVI(SYSTEM, 0.05)
    xs = vi.rollout(np.array([0.0, 1.0]), np.zeros((100_000, 1)))
    energy = 0.5 * xs[:, 1] ** 2 / SYSTEM.mass + 0.5 * SYSTEM.stiffness * xs[:, 0] ** 2
    assert np.max(np.abs(energy - 0.5)) < 1e-11


@pytest.mark.parametrize(("model_type", "order"), [(MidpointVI, 2.0), (EulerDiscretization, 1.0)])
def test_convergence_order(model_type, order):
    # Measured orders: VI 2.0005, 2.0001; Euler 1.11, 1.06.
    errors = [final_error(model_type(SYSTEM, dt)) for dt in (0.02, 0.01, 0.005)]
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(observed - order) < 0.15), observed


def test_vi_matches_the_paper_example_equations():
    # Eqs. 31-32 with alpha = 1/2: p_k - 5 (q_{k+1} + q_k) dt / 4 - (q_{k+1} - q_k) / dt = 0,
    # p_{k+1} = -5 (q_{k+1} + q_k) dt / 4 + (q_{k+1} - q_k) / dt.
    dt, q0, p0 = 0.05, 0.3, -0.7
    q1 = (p0 - 5 * q0 * dt / 4 + q0 / dt) / (5 * dt / 4 + 1 / dt)
    p1 = -5 * (q1 + q0) * dt / 4 + (q1 - q0) / dt
    vi = MidpointVI(SYSTEM, dt)
    q_next, p_next = vi.step([q0], [p0], [0.0])
    assert q_next[0] == pytest.approx(q1, abs=1e-14)
    assert p_next[0] == pytest.approx(p1, abs=1e-14)
    A, _ = vi.linearize([q0], [p0], [0.0])
    # eq. 37-38: dq1/dp0 = -1 / Df with Df = -5 dt / 4 - 1 / dt
    assert A[0, 1] == pytest.approx(1.0 / (5 * dt / 4 + 1 / dt), rel=1e-12)


def test_fig1_command_writes_the_png_and_prints_errors(tmp_path, capsys):
    assert fig1_main(["--out", str(tmp_path), "--t-end", "2"]) == 0
    png = tmp_path / "fig1_mass_spring.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert "0.005" in out and "0.05" in out


def test_fig1_command_rejects_bad_arguments(tmp_path):
    with pytest.raises(SystemExit):
        fig1_main(["--out", str(tmp_path), "--dt", "-0.1"])
    with pytest.raises(SystemExit):
        fig1_main(["--out", str(tmp_path), "--t-end", "0"])
