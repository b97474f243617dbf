"""The generic (Newton) VI path on user-written systems with known solutions."""

from __future__ import annotations

import numpy as np
import pytest

from planners.variational import MidpointVI
from tests.planners.toy_systems import ChargedParticle, Pendulum


def test_large_amplitude_pendulum_period_and_bounded_energy():
    # Nonlinear potential: the period of a 2.5 rad swing is 1.64x the small-swing one
    # (complete elliptic integral). Measured at dt = 0.01: period error -1.7e-5 relative,
    # energy error 8.8e-5 of the well depth, the same in the first and the last third.
    pendulum = Pendulum()
    dt, amplitude = 0.01, 2.5
    vi = MidpointVI(pendulum, dt)
    period = pendulum.exact_period(amplitude)
    n = round(6 * period / dt)
    xs = vi.rollout(np.concatenate(vi.initial_state([amplitude], [0.0])), np.zeros((n, 1)))
    theta = xs[:, 0]
    t = dt * np.arange(n + 1)
    i = np.flatnonzero((theta[:-1] > 0) & (theta[1:] <= 0))
    crossings = t[i] + dt * theta[i] / (theta[i] - theta[i + 1])
    assert abs(np.mean(np.diff(crossings)) - period) / period < 1e-4
    assert period > 1.6 * 2 * np.pi * np.sqrt(pendulum.length / pendulum.gravity)
    velocities = np.array([vi.velocity(x[:1], x[1:]) for x in xs])
    energy = np.array([pendulum.energy(x[:1], w) for x, w in zip(xs, velocities, strict=True)])
    depth = pendulum.mass * pendulum.gravity * pendulum.length
    error = np.abs(energy - energy[0])
    assert np.max(error) < 1e-3 * depth
    third = len(error) // 3
    assert np.max(error[-third:]) < 1.5 * np.max(error[:third])


def test_cyclotron_orbit():
    # Gyroscopic Lagrangian (L_qv != 0). Its Euler-Lagrange equation is m a = qB (v_y, -v_x):
    # circles of radius m |v| / (qB) at angular frequency qB / m. Started at (-r, 0) with
    # v = (0, |v|) the orbit centres on the origin: q(t) = r (-cos wt, sin wt). Measured at
    # dt = 0.01 over 5 turns: speed kept to 3e-13, radius and phase to ~1e-3 r.
    particle = ChargedParticle()
    dt = 0.01
    vi = MidpointVI(particle, dt)
    omega = particle.cyclotron_frequency
    speed = 1.5
    radius = particle.mass * speed / particle.charge_field
    n = round(5 * 2 * np.pi / omega / dt)
    xs = vi.rollout(
        np.concatenate(vi.initial_state([-radius, 0.0], [0.0, speed])), np.zeros((n, 2))
    )
    speeds = np.array([np.linalg.norm(vi.velocity(x[:2], x[2:])) for x in xs])
    np.testing.assert_allclose(speeds, speed, rtol=1e-11)
    t = dt * np.arange(n + 1)
    exact = radius * np.stack([-np.cos(omega * t), np.sin(omega * t)], axis=1)
    assert np.max(np.linalg.norm(xs[:, :2] - exact, axis=1)) < 3e-3 * radius
    assert np.max(np.abs(np.linalg.norm(xs[:, :2], axis=1) - radius)) < 1e-4 * radius


def test_drag_dissipates_energy_monotonically_at_the_right_rate():
    # dE/dt = -c |v|^2 (the magnetic force does no work): E falls at every step, and the
    # energy left after 20 s matches a 50x finer run to O(dt^2) (measured 11% of E0 left).
    particle = ChargedParticle(spring=2.0, drag=0.3)

    def energies(dt):
        vi = MidpointVI(particle, dt)
        x0 = np.concatenate(vi.initial_state([1.0, 0.5], [0.0, 1.0]))
        xs = vi.rollout(x0, np.zeros((round(20.0 / dt), 2)))
        return np.array([particle.energy(x[:2], vi.velocity(x[:2], x[2:])) for x in xs])

    coarse, fine = energies(0.05), energies(0.001)
    assert np.all(np.diff(coarse) < 0)
    assert 0.05 < coarse[-1] / coarse[0] < 0.2
    assert abs(coarse[-1] - fine[-1]) < 0.01 * fine[-1]


@pytest.mark.parametrize("alpha", [0.0, 0.25, 1.0])
def test_initial_state_correction_makes_any_alpha_second_order(alpha):
    # For alpha != 1/2 the discrete momentum is shifted by (alpha - 1/2) dt (L_q + F) from
    # the continuous one. `initial_state` and `velocity` account for it, and then positions
    # and velocities converge at second order (measured 2.00); starting from the naive
    # p0 = M qdot0 instead drops both to first order (measured 0.97-1.01).
    pendulum = Pendulum()
    reference = MidpointVI(pendulum, 0.0002)
    x_ref = reference.rollout(
        np.concatenate(reference.initial_state([1.0], [0.5])), np.zeros((15_000, 1))
    )[-1]
    v_ref = reference.velocity(x_ref[:1], x_ref[1:])[0]
    for corrected, order in ((True, 2.0), (False, 1.0)):
        errors_q, errors_v = [], []
        for dt in (0.02, 0.01, 0.005):
            vi = MidpointVI(pendulum, dt, alpha)
            q0, p0 = vi.initial_state([1.0], [0.5])
            if not corrected:
                p0 = pendulum.mass_matrix @ np.array([0.5])
            xs = vi.rollout(np.concatenate([q0, p0]), np.zeros((round(3.0 / dt), 1)))
            errors_q.append(abs(xs[-1, 0] - x_ref[0]))
            errors_v.append(abs(vi.velocity(xs[-1, :1], xs[-1, 1:])[0] - v_ref))
        for errors in (errors_q, errors_v):
            observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
            assert np.all(np.abs(observed - order) < 0.15), (corrected, observed)
