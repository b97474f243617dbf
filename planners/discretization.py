"""Discrete-time models of mechanical systems: the interface the DDP solver sees.

A discretization answers two questions (as a Crocoddyl action model does): the next state,
and the first-order linearization of that map. The state is x = [q, s] : (2 nq,), where s is
the discrete momentum p for the variational integrator and the velocity qdot for Euler.

Public methods validate their input and keep the bookkeeping; subclasses provide the private
hooks `_step_impl` and `_linearize_impl`, and may override `_rollout_impl` and
`_linearize_trajectory_impl` with compiled whole-horizon kernels, plus `initial_state` and
`velocity`, which map between (q, qdot) and the discrete state.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from planners._validation import as_array, as_vector, positive
from planners.errors import IntegrationError
from planners.numdiff import central_jacobian
from planners.systems.base import MechanicalSystem


@runtime_checkable
class CompiledMidpointKernels(Protocol):
    """Optional compiled fast path a system may offer the variational integrator.

    `vi_rollout` returns xs : (N+1, 2 nq) and `vi_linearize_trajectory` returns (As, Bs), both
    raising IntegrationError with the failing knot; they include the system's knot force, if
    any (`MechanicalSystem.knot_force`). See SlungLoadPointMass, which also offers
    `vi_velocity_trajectory` and `vi_knot_force_trajectory` (used by `MidpointVI` if present).
    """

    def vi_rollout(self, q0, p0, us, dt: float, alpha: float) -> object: ...

    def vi_linearize_trajectory(self, xs, us, dt: float, alpha: float) -> object: ...


@runtime_checkable
class CompiledEulerKernels(Protocol):
    """Optional compiled fast path a system may offer the Euler discretization (same contract)."""

    def euler_rollout(self, q0, v0, us, dt: float) -> object: ...

    def euler_linearize_trajectory(self, xs, us, dt: float) -> object: ...


class Discretization(ABC):
    """x_{k+1} = g(x_k, u_k) for a `MechanicalSystem` at a fixed time step `dt` [s]."""

    second_name: ClassVar[str]  # the name of s in x = [q, s]: "p" or "qdot"

    def __init__(self, system: MechanicalSystem, dt: float) -> None:
        if not isinstance(system, MechanicalSystem):
            raise ValueError(f"system: expected a MechanicalSystem, got {type(system).__name__}")
        self.system = system
        self.dt = positive("dt", dt)

    @property
    def nq(self) -> int:
        return self.system.nq

    @property
    def nu(self) -> int:
        return self.system.nu

    @property
    def nx(self) -> int:
        return 2 * self.system.nq

    # -- public API -------------------------------------------------------------------------

    def step(self, q, s, u) -> tuple[np.ndarray, np.ndarray]:
        """One step: (q_k, s_k, u_k) -> (q_{k+1}, s_{k+1}), each (nq,)."""
        q, s, u = self._check_point(q, s, u)
        return self._step_impl(q, s, u)

    def linearize(self, q, s, u) -> tuple[np.ndarray, np.ndarray]:
        """A = dx_{k+1}/dx_k : (nx, nx) and B = dx_{k+1}/du_k : (nx, nu) at one point."""
        q, s, u = self._check_point(q, s, u)
        return self._linearize_impl(q, s, u)

    def rollout(self, x0, us) -> np.ndarray:
        """Propagate x0 : (nx,) under us : (N, nu). Returns xs : (N+1, nx).

        Raises IntegrationError (with the failing knot) if a step cannot be taken.
        """
        x0 = as_vector("x0", x0, self.nx)
        us = self._check_controls(us)
        return self._rollout_impl(x0, us)

    def linearize_trajectory(self, xs, us) -> tuple[np.ndarray, np.ndarray]:
        """(A_k, B_k) at every knot k < N: As : (N, nx, nx), Bs : (N, nx, nu).

        xs : (N+1, nx) or (N, nx) (the last state is not needed); us : (N, nu).
        """
        us = self._check_controls(us)
        n = us.shape[0]
        xs = np.asarray(xs, dtype=np.float64)
        if xs.ndim != 2 or xs.shape[0] < n or xs.shape[1] != self.nx:
            raise ValueError(f"xs: expected shape ({n + 1}, {self.nx}), got {xs.shape}")
        xs = as_array("xs", xs[:n], (n, self.nx))
        return self._linearize_trajectory_impl(xs, us)

    def rollout_feedback(self, x0, xs_ref, us_ref, k, K) -> tuple[np.ndarray, np.ndarray]:
        """Closed-loop rollout u_t = us_ref[t] + k[t] + K[t] (x_t - xs_ref[t]) (eq. 54).

        x0 : (nx,), xs_ref : (N+1, nx), us_ref : (N, nu), k : (N, nu), K : (N, nu, nx).
        Returns (xs : (N+1, nx), us : (N, nu)); raises IntegrationError on a failed step.
        """
        nq = self.nq
        n = us_ref.shape[0]
        xs = np.empty((n + 1, self.nx))
        us = np.empty((n, self.nu))
        xs[0] = x0
        for t in range(n):
            us[t] = us_ref[t] + k[t] + K[t] @ (xs[t] - xs_ref[t])
            try:
                q, s = self._step_impl(xs[t, :nq], xs[t, nq:], us[t])
            except IntegrationError as err:
                raise IntegrationError(err.reason, knot=t) from err
            xs[t + 1, :nq], xs[t + 1, nq:] = q, s
        return xs, us

    @abstractmethod
    def initial_state(self, q, qdot, u=None) -> tuple[np.ndarray, np.ndarray]:
        """Discrete state (q_0, s_0) consistent with a continuous position and velocity.

        (q, qdot) are first projected onto the constraints (`MechanicalSystem.project`).
        u : (nu,) is the input at the start (zero if None); it matters only to the discrete
        momentum's component normal to the constraint, which the dynamics ignore.
        """

    @abstractmethod
    def velocity(self, q, s, u=None) -> np.ndarray:
        """qdot : (nq,), the velocity that the discrete state (q, s) stands for."""

    def velocity_trajectory(self, xs, u=None, jacobian: bool = True):
        """Velocities at every knot and, if asked, their Jacobians in x.

        xs : (K, nx); u : (nu,) the input used by `velocity` (zero if None).
        Returns (vs : (K, nq), J : (K, nq, nx) or None). This generic version calls
        `velocity` per knot and differentiates it centrally; subclasses override it exactly.
        """
        nq = self.nq
        xs = np.asarray(xs, dtype=np.float64)
        vs = np.array([self.velocity(x[:nq], x[nq:], u) for x in xs])
        if not jacobian:
            return vs, None
        J = np.array([central_jacobian(lambda y: self.velocity(y[:nq], y[nq:], u), x) for x in xs])
        return vs, J

    # -- hooks ------------------------------------------------------------------------------

    @abstractmethod
    def _step_impl(self, q, s, u) -> tuple[np.ndarray, np.ndarray]: ...

    @abstractmethod
    def _linearize_impl(self, q, s, u) -> tuple[np.ndarray, np.ndarray]: ...

    def _rollout_impl(self, x0: np.ndarray, us: np.ndarray) -> np.ndarray:
        nq = self.nq
        xs = np.empty((us.shape[0] + 1, self.nx))
        xs[0] = x0
        for k, u in enumerate(us):
            try:
                q, s = self._step_impl(xs[k, :nq], xs[k, nq:], u)
            except IntegrationError as err:
                raise IntegrationError(err.reason, knot=k) from err
            xs[k + 1, :nq], xs[k + 1, nq:] = q, s
        return xs

    def _linearize_trajectory_impl(
        self, xs: np.ndarray, us: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        n, nq = us.shape[0], self.nq
        As = np.empty((n, self.nx, self.nx))
        Bs = np.empty((n, self.nx, self.nu))
        for k in range(n):
            try:
                As[k], Bs[k] = self._linearize_impl(xs[k, :nq], xs[k, nq:], us[k])
            except IntegrationError as err:
                raise IntegrationError(err.reason, knot=k) from err
        return As, Bs

    # -- validation -------------------------------------------------------------------------

    def _check_point(self, q, s, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            as_vector("q", q, self.nq),
            as_vector(self.second_name, s, self.nq),
            as_vector("u", u, self.nu),
        )

    def _check_controls(self, us) -> np.ndarray:
        us = np.asarray(us, dtype=np.float64)
        if us.ndim != 2 or us.shape[1] != self.nu or us.shape[0] < 1:
            raise ValueError(f"us: expected shape (N, {self.nu}) with N >= 1, got {us.shape}")
        return as_array("us", us, us.shape)

    def _optional_input(self, u) -> np.ndarray:
        return np.zeros(self.nu) if u is None else as_vector("u", u, self.nu)
