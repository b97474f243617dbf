"""The reference-tracking cost of the paper's eq. 67, discretized on the DDP's knots.

    J = sum_{k<N} dt [ e_q,k' W_q e_q,k + e_v,k' W_v e_v,k + e_u,k' W_u e_u,k ] + e_q,N' W_f e_q,N

with e_q = q - q_ref, e_v = qdot - qdot_ref, e_u = u - u_trim and diagonal weights (the paper
writes w (q - q_ref)^2 with no 1/2). qdot is the velocity the model's state stands for,
`model.velocity_trajectory`: for Euler the state itself; for the VI the discrete momentum
projected onto the cable's tangent space (`MidpointVI.velocity`), since p / M carries half a
step of the cable impulse (dt g / 2 = 0.49 m/s on a load at rest at dt = 0.1 s), which would
make the cost push a hanging load upward. The Hessian is the Gauss-Newton one,
2 dt J_v' W_v J_v, exact for Euler, and it drops the curvature of the VI's velocity map.

The weights and the running terms are the environment's objective, in
`slung_env.objective` (where their units are discussed).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numba import njit

from planners._validation import as_array
from planners.discretization import Discretization
from planners.problem import (
    CostDerivatives,
    RunningModel,
    ShootingProblem,
    TerminalModel,
)
from slung_env.objective import TrackingWeights, running_cost_terms

__all__ = [
    "TrackingRunningCost",
    "TrackingTerminalCost",
    "TrackingWeights",
    "running_cost_terms",
    "tracking_problem",
]


def _weights(weights: TrackingWeights, nq: int, nu: int) -> None:
    if not isinstance(weights, TrackingWeights):
        raise ValueError(f"weights: expected TrackingWeights, got {type(weights).__name__}")
    for name, size in (("position", nq), ("velocity", nq), ("control", nu), ("terminal", nq)):
        if len(getattr(weights, name)) != size:
            raise ValueError(
                f"weights.{name}: expected {size} entries for this model, "
                f"got {len(getattr(weights, name))}"
            )


class TrackingRunningCost:
    """Eq. 67's running terms, dt [e_q' W_q e_q + e_v' W_v e_v + e_u' W_u e_u] at each knot,
    with the reference rows "q", "v" (K, nq) [m, m/s] and "u" (K, nu) [N] of its knots.

    The velocity map's O(dt) correction for alpha != 1/2 takes the run's first reference input.
    """

    def __init__(self, model: Discretization, weights: TrackingWeights) -> None:
        _weights(weights, model.nq, model.nu)
        self.model, self.weights = model, weights
        self._wq = np.asarray(weights.position, dtype=np.float64)
        self._wv = np.asarray(weights.velocity, dtype=np.float64)
        self._wu = np.asarray(weights.control, dtype=np.float64)

    def value(self, xs, us, reference: Mapping) -> float:
        """The running terms' sum over xs : (K, nx), us : (K, nu)."""
        nq = self.model.nq
        vs, _ = self.model.velocity_trajectory(xs, reference["u"][0], jacobian=False)
        return _running(xs[:, :nq] - reference["q"], vs - reference["v"], us - reference["u"],
                        self._wq, self._wv, self._wu, self.model.dt)  # fmt: skip

    def derivatives(self, xs, us, reference: Mapping) -> CostDerivatives:
        """Gradient and Gauss-Newton Hessian (exact when the velocity map is linear)."""
        k, nq, nx, nu = us.shape[0], self.model.nq, self.model.nx, self.model.nu
        vs, Jv = self.model.velocity_trajectory(xs, reference["u"][0], jacobian=True)
        lx = np.empty((k, nx))
        lxx = np.empty((k, nx, nx))
        lu = np.empty((k, nu))
        luu = np.empty((k, nu, nu))
        _running_derivatives(
            xs[:, :nq] - reference["q"],
            vs - reference["v"],
            us - reference["u"],
            np.ascontiguousarray(Jv),
            self._wq,
            self._wv,
            self._wu,
            self.model.dt,
            lx,
            lxx,
            lu,
            luu,
        )
        return CostDerivatives(lx=lx, lu=lu, lxx=lxx, luu=luu, lux=np.zeros((k, nu, nx)))


class TrackingTerminalCost:
    """Eq. 67's terminal term e_q,N' W_f e_q,N, with the reference row "q" (nq,) [m]."""

    def __init__(self, model: Discretization, weights: TrackingWeights) -> None:
        _weights(weights, model.nq, model.nu)
        self.nq, self.nx = model.nq, model.nx
        self._wf = np.asarray(weights.terminal, dtype=np.float64)

    def value(self, x, reference: Mapping) -> float:
        e = x[: self.nq] - reference["q"]
        return _terminal(e, self._wf)

    def derivatives(self, x, reference: Mapping) -> tuple[np.ndarray, np.ndarray]:
        lx = np.zeros(self.nx)
        lxx = np.zeros((self.nx, self.nx))
        e = x[: self.nq] - reference["q"]
        lx[: self.nq] = 2.0 * self._wf * e
        lxx[np.arange(self.nq), np.arange(self.nq)] = 2.0 * self._wf
        return lx, lxx


def tracking_problem(
    model: Discretization,
    weights: TrackingWeights,
    x0,
    q_ref,
    v_ref,
    u_ref,
    constraints=None,
) -> ShootingProblem:
    """Eq. 67 on a model's knots as a ShootingProblem.

    model : Discretization (dt, the state layout x = [q, s], the velocity map); x0 : (nx,);
    q_ref, v_ref : (N+1, nq) the reference configuration [m] and velocity [m/s] at the knots;
    u_ref : (nu,) or (N, nu) the control the penalty is centred on (the trim force) [N].
    constraints : (first, running, terminal), optional: the constraint sets of knot 0, of
    knots 1 .. N-1 and of knot N (each may be None).
    """
    nq, nu = model.nq, model.nu
    q_ref = np.asarray(q_ref, dtype=np.float64)
    if q_ref.ndim != 2 or q_ref.shape[1] != nq or q_ref.shape[0] < 2:
        raise ValueError(f"q_ref: expected shape (N+1, {nq}) with N >= 1, got {q_ref.shape}")
    n = q_ref.shape[0] - 1
    q_ref = as_array("q_ref", q_ref, (n + 1, nq))
    v_ref = as_array("v_ref", v_ref, (n + 1, nq))
    u_ref = np.asarray(u_ref, dtype=np.float64)
    if u_ref.shape == (nu,):
        u_ref = np.tile(u_ref, (n, 1))
    u_ref = as_array("u_ref", u_ref, (n, nu))
    first, running, terminal = (None, None, None) if constraints is None else constraints
    cost = TrackingRunningCost(model, weights)
    middle = RunningModel(model, cost, running)
    start = middle if first is running else RunningModel(model, cost, first)
    return ShootingProblem(
        x0,
        [start] + [middle] * (n - 1),
        TerminalModel(TrackingTerminalCost(model, weights), terminal),
        {"q": q_ref, "v": v_ref, "u": u_ref},
    )


@njit(cache=True, fastmath=True)
def _running(eq, ev, eu, wq, wv, wu, dt):
    """dt times the running terms' sum from the errors eq, ev (K, nq), eu (K, nu)."""
    running = 0.0
    for k in range(eu.shape[0]):
        for i in range(eq.shape[1]):
            running += wq[i] * eq[k, i] * eq[k, i] + wv[i] * ev[k, i] * ev[k, i]
        for j in range(eu.shape[1]):
            running += wu[j] * eu[k, j] * eu[k, j]
    return dt * running


@njit(cache=True, fastmath=True)
def _terminal(eq, wf):
    """The terminal term from the error eq (nq,)."""
    terminal = 0.0
    for i in range(eq.shape[0]):
        terminal += wf[i] * eq[i] * eq[i]
    return terminal


@njit(cache=True, fastmath=True)
def _running_derivatives(eq, ev, eu, Jv, wq, wv, wu, dt, lx, lxx, lu, luu):
    """lx, lxx, lu, luu (K, ...) of the running terms; Jv : (K, nq, nx) velocity Jacobians.

    lx = 2 dt (W_q e_q + J_v' W_v e_v), lxx = 2 dt (W_q + J_v' W_v J_v) (Gauss-Newton);
    lu = 2 dt W_u e_u, luu = 2 dt W_u.
    """
    n, nq, nx, nu = eu.shape[0], eq.shape[1], Jv.shape[2], eu.shape[1]
    lx[:, :] = 0.0
    lxx[:, :, :] = 0.0
    luu[:, :, :] = 0.0
    for k in range(n):
        for r in range(nq):
            lx[k, r] += 2.0 * dt * wq[r] * eq[k, r]
            lxx[k, r, r] += 2.0 * dt * wq[r]
            c = 2.0 * dt * wv[r]
            cr = c * ev[k, r]
            for a in range(nx):
                jra = Jv[k, r, a]
                lx[k, a] += jra * cr
                cj = c * jra
                for b in range(nx):
                    lxx[k, a, b] += cj * Jv[k, r, b]
        for j in range(nu):
            lu[k, j] = 2.0 * dt * wu[j] * eu[k, j]
            luu[k, j, j] = 2.0 * dt * wu[j]
