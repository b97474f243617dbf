"""Explicit-Euler discretization, the baseline the paper compares the VI against (Sec. 3).

x = [q, qdot], x_{k+1} = x_k + dt [qdot_k; a(q_k, qdot_k, u_k)], with a the continuous
constrained acceleration (the cable force found at acceleration level), and the linearization
A = I + f_x dt, B = f_u dt. For the mass-spring this is eq. 33 (whose matrix entry "-5 q_k dt"
is a slip for -5 dt). Nothing holds the state on the constraint: Euler drifts off it, which is
part of what the benchmark compares. Velocity-dependent forces (the slung model's load drag in
a wind, F(v_l) = c |r| r) are part of the continuous acceleration, evaluated at the knot like
everything else: Euler has no quadrature point to distinguish, so a system's knot force is
simply part of its force. For the slung model the cable force then carries the drag too,
Lambda = (d.(u/M - F/m) + |ddot|^2) / (2 (1/M + 1/m) |d|^2), and f_x gets dF/dv_l
(planners.systems.slung_kernels.acceleration_jacobians).
"""

from __future__ import annotations

import numpy as np

from planners._validation import as_vector
from planners.discretization import CompiledEulerKernels, Discretization
from planners.systems.base import MechanicalSystem


class EulerDiscretization(Discretization):
    """Explicit Euler on x = [q, qdot] for a `MechanicalSystem` at step `dt` [s]."""

    second_name = "qdot"

    def __init__(self, system: MechanicalSystem, dt: float) -> None:
        super().__init__(system, dt)
        self.uses_compiled = isinstance(system, CompiledEulerKernels)

    def __repr__(self) -> str:
        return f"EulerDiscretization({self.system!r}, dt={self.dt})"

    def initial_state(self, q, qdot, u=None) -> tuple[np.ndarray, np.ndarray]:
        """(q, qdot) projected onto the constraints; u is not needed."""
        return self.system.project(as_vector("q", q, self.nq), as_vector("qdot", qdot, self.nq))

    def velocity(self, q, qdot, u=None) -> np.ndarray:
        """The velocity is part of the state: returns a copy of qdot."""
        return as_vector("qdot", qdot, self.nq).copy()

    def velocity_trajectory(self, xs, u=None, jacobian: bool = True):
        """Velocities xs[:, nq:] and their constant Jacobian [0, I]."""
        xs = np.asarray(xs, dtype=np.float64)
        vs = xs[:, self.nq :].copy()
        if not jacobian:
            return vs, None
        J = np.zeros((xs.shape[0], self.nq, self.nx))
        J[:, :, self.nq :] = np.eye(self.nq)
        return vs, J

    def _step_impl(self, q, v, u) -> tuple[np.ndarray, np.ndarray]:
        a = self.system.acceleration(q, v, u)
        return q + self.dt * v, v + self.dt * a

    def _linearize_impl(self, q, v, u) -> tuple[np.ndarray, np.ndarray]:
        nq, dt = self.nq, self.dt
        a_q, a_v, a_u = self.system.acceleration_jacobians(q, v, u)
        A = np.eye(2 * nq)
        A[:nq, nq:] += dt * np.eye(nq)
        A[nq:, :nq] = dt * a_q
        A[nq:, nq:] += dt * a_v
        B = np.vstack([np.zeros((nq, self.nu)), dt * a_u])
        return A, B

    def _rollout_impl(self, x0: np.ndarray, us: np.ndarray) -> np.ndarray:
        if self.uses_compiled:
            return self.system.euler_rollout(x0[: self.nq], x0[self.nq :], us, self.dt)
        return super()._rollout_impl(x0, us)

    def _linearize_trajectory_impl(self, xs, us) -> tuple[np.ndarray, np.ndarray]:
        if self.uses_compiled:
            return self.system.euler_linearize_trajectory(xs, us, self.dt)
        return super()._linearize_trajectory_impl(xs, us)
