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

import numpy as np
from numba import njit

from planners._validation import as_array
from planners.ddp import CostDerivatives
from planners.discretization import Discretization
from slung_env.objective import TrackingWeights, running_cost_terms

__all__ = ["TrackingCost", "TrackingWeights", "running_cost_terms"]


class TrackingCost:
    """Eq. 67 on a model's knots.

    Parameters
    ----------
    model : Discretization
        Supplies dt, the state layout x = [q, s] and the velocity map.
    weights : TrackingWeights
    q_ref, v_ref : ndarray, shape (N+1, nq)
        Reference configuration [m] and velocity [m/s] at the knots.
    u_ref : ndarray, shape (nu,) or (N, nu)
        The control the penalty is centred on (the trim force for the slung model) [N].
    """

    def __init__(
        self,
        model: Discretization,
        weights: TrackingWeights,
        q_ref,
        v_ref,
        u_ref,
    ) -> None:
        nq, nu = model.nq, model.nu
        q_ref = np.asarray(q_ref, dtype=np.float64)
        if q_ref.ndim != 2 or q_ref.shape[1] != nq or q_ref.shape[0] < 2:
            raise ValueError(f"q_ref: expected shape (N+1, {nq}) with N >= 1, got {q_ref.shape}")
        n = q_ref.shape[0] - 1
        self.model = model
        self.q_ref = as_array("q_ref", q_ref, (n + 1, nq))
        self.v_ref = as_array("v_ref", v_ref, (n + 1, nq))
        u_ref = np.asarray(u_ref, dtype=np.float64)
        if u_ref.shape == (nu,):
            u_ref = np.tile(u_ref, (n, 1))
        self.u_ref = as_array("u_ref", u_ref, (n, nu))
        for name, size in (("position", nq), ("velocity", nq), ("control", nu), ("terminal", nq)):
            if len(getattr(weights, name)) != size:
                raise ValueError(
                    f"weights.{name}: expected {size} entries for this model, "
                    f"got {len(getattr(weights, name))}"
                )
        self.weights = weights
        self._wq = np.asarray(weights.position, dtype=np.float64)
        self._wv = np.asarray(weights.velocity, dtype=np.float64)
        self._wu = np.asarray(weights.control, dtype=np.float64)
        self._wf = np.asarray(weights.terminal, dtype=np.float64)
        # the velocity map's O(dt) correction for alpha != 1/2 uses the reference input
        self._velocity_input = self.u_ref[0]

    @property
    def horizon(self) -> int:
        """N, the number of control intervals."""
        return self.u_ref.shape[0]

    def total(self, xs, us) -> float:
        """J of eq. 67 for xs : (N+1, nx), us : (N, nu)."""
        n, nq = self.horizon, self.model.nq
        vs, _ = self.model.velocity_trajectory(xs[:n], self._velocity_input, jacobian=False)
        return _total(
            xs[:, :nq] - self.q_ref,
            vs - self.v_ref[:n],
            us - self.u_ref,
            self._wq,
            self._wv,
            self._wu,
            self._wf,
            self.model.dt,
        )

    def running_terms(self, xs, us) -> dict[str, np.ndarray]:
        """Each term of the running cost per knot (N,) before the factor dt, for logging."""
        n, nq = self.horizon, self.model.nq
        vs, _ = self.model.velocity_trajectory(xs[:n], self._velocity_input, jacobian=False)
        return running_cost_terms(
            self.weights, xs[:n, :nq] - self.q_ref[:n], vs - self.v_ref[:n], us - self.u_ref
        )

    def derivatives(self, xs, us) -> CostDerivatives:
        """Gradient and Gauss-Newton Hessian of J (exact when the velocity map is linear)."""
        n, nq, nx, nu = self.horizon, self.model.nq, self.model.nx, self.model.nu
        vs, Jv = self.model.velocity_trajectory(xs[:n], self._velocity_input, jacobian=True)
        lx = np.empty((n + 1, nx))
        lxx = np.empty((n + 1, nx, nx))
        lu = np.empty((n, nu))
        luu = np.empty((n, nu, nu))
        _derivatives(
            xs[:, :nq] - self.q_ref,
            vs - self.v_ref[:n],
            us - self.u_ref,
            np.ascontiguousarray(Jv),
            self._wq,
            self._wv,
            self._wu,
            self._wf,
            self.model.dt,
            lx,
            lxx,
            lu,
            luu,
        )
        return CostDerivatives(lx=lx, lu=lu, lxx=lxx, luu=luu, lux=np.zeros((n, nu, nx)))


@njit(cache=True, fastmath=True)
def _total(eq, ev, eu, wq, wv, wu, wf, dt):
    """Eq. 67 from the errors: eq (N+1, nq), ev (N, nq), eu (N, nu)."""
    n = eu.shape[0]
    running = 0.0
    for k in range(n):
        for i in range(eq.shape[1]):
            running += wq[i] * eq[k, i] * eq[k, i] + wv[i] * ev[k, i] * ev[k, i]
        for j in range(eu.shape[1]):
            running += wu[j] * eu[k, j] * eu[k, j]
    terminal = 0.0
    for i in range(eq.shape[1]):
        terminal += wf[i] * eq[n, i] * eq[n, i]
    return dt * running + terminal


@njit(cache=True, fastmath=True)
def _derivatives(eq, ev, eu, Jv, wq, wv, wu, wf, dt, lx, lxx, lu, luu):
    """lx, lxx (N+1, ...) and lu, luu (N, ...) of eq. 67; Jv : (N, nq, nx) velocity Jacobians.

    lx = 2 dt (W_q e_q + J_v' W_v e_v), lxx = 2 dt (W_q + J_v' W_v J_v) (Gauss-Newton),
    terminal 2 W_f e_q; lu = 2 dt W_u e_u, luu = 2 dt W_u.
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
    for r in range(nq):
        lx[n, r] = 2.0 * wf[r] * eq[n, r]
        lxx[n, r, r] = 2.0 * wf[r]
