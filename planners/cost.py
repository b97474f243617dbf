"""The reference-tracking cost of the paper's eq. 67, discretized on the DDP's knots.

    J = sum_{k<N} dt [ e_q,k' W_q e_q,k + e_v,k' W_v e_v,k + e_u,k' W_u e_u,k ] + e_q,N' W_f e_q,N

with e_q = q - q_ref, e_v = qdot - qdot_ref, e_u = u - u_trim and diagonal weights (the paper
writes w (q - q_ref)^2 with no 1/2). qdot is the velocity the model's state stands for,
`model.velocity_trajectory`: for Euler the state itself; for the VI the discrete momentum
projected onto the cable's tangent space (`MidpointVI.velocity`), since p / M carries half a
step of the cable impulse (dt g / 2 = 0.49 m/s on a load at rest at dt = 0.1 s), which would
make the cost push a hanging load upward. The Hessian is the Gauss-Newton one,
2 dt J_v' W_v J_v, exact for Euler, and it drops the curvature of the VI's velocity map.

Units of the weights. The paper states its weights (Sec. 6.1) without units and works in feet
and pounds. `TrackingWeights.paper("feet_pounds")`, the default, reads them in those units and
converts to SI (positions and velocities in ft, forces in lbf), so that J equals the paper's
number; `TrackingWeights.paper("si_literal")` takes the numbers as SI. See the README for the
closed-loop comparison that chose the default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from planners._validation import as_array
from planners.ddp import CostDerivatives
from planners.discretization import Discretization
from slung_env.units import FT, LBF

WeightUnits = Literal["feet_pounds", "si_literal"]
_PAPER = {  # Sec. 6.1
    "position": (0.5, 0.5, 0.5, 3.0, 3.0, 3.0),  # w_q: vehicle x, y, z, then load x, y, z
    "velocity": (0.5, 0.5, 0.5, 3.0, 3.0, 3.0),  # w_v
    "control": (1.0, 1.0, 1.0),  # w_u
    "terminal": (0.5, 0.5, 0.5, 2.0, 2.0, 2.0),  # w_f
}


@dataclass(frozen=True)
class TrackingWeights:
    """Diagonal weights of eq. 67 in SI.

    position, terminal : (nq,) [1/m^2]; velocity : (nq,) [s^2/m^2]; control : (nu,) [1/N^2]
    (for the slung model nq = 6, vehicle then load, and nu = 3).
    """

    position: tuple[float, ...]
    velocity: tuple[float, ...]
    control: tuple[float, ...]
    terminal: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "control", "terminal"):
            w = np.asarray(getattr(self, name), dtype=np.float64)
            if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(f"{name}: weights must be a 1-D sequence of finite values >= 0")
        if np.any(np.asarray(self.control) <= 0):
            raise ValueError("control: weights must be > 0 (w_u > 0 in eq. 67)")

    @classmethod
    def paper(cls, units: WeightUnits = "feet_pounds") -> TrackingWeights:
        """The weights of Sec. 6.1, read in the given units and converted to SI."""
        if units == "feet_pounds":
            length, force = 1.0 / FT**2, 1.0 / LBF**2
        elif units == "si_literal":
            length, force = 1.0, 1.0
        else:
            raise ValueError(f"units: must be 'feet_pounds' or 'si_literal', got {units!r}")
        return cls(
            position=tuple(w * length for w in _PAPER["position"]),
            velocity=tuple(w * length for w in _PAPER["velocity"]),
            control=tuple(w * force for w in _PAPER["control"]),
            terminal=tuple(w * length for w in _PAPER["terminal"]),
        )


def running_cost_terms(
    weights: TrackingWeights, position_error, velocity_error, control_error
) -> dict[str, np.ndarray]:
    """The three running terms of eq. 67 per sample, before the factor dt.

    position_error, velocity_error : (K, nq) [m], [m/s]; control_error : (K, nu) [N].
    Returns {"position", "velocity", "control"}: arrays (K,), e' W e each.
    """
    return {
        "position": np.sum(np.square(position_error) * np.asarray(weights.position), axis=-1),
        "velocity": np.sum(np.square(velocity_error) * np.asarray(weights.velocity), axis=-1),
        "control": np.sum(np.square(control_error) * np.asarray(weights.control), axis=-1),
    }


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
        n, nq, dt = self.horizon, self.model.nq, self.model.dt
        vs, _ = self.model.velocity_trajectory(xs[:n], self._velocity_input, jacobian=False)
        eq = xs[:, :nq] - self.q_ref
        ev = vs - self.v_ref[:n]
        eu = us - self.u_ref
        running = np.sum(eq[:n] ** 2 * self._wq) + np.sum(ev**2 * self._wv)
        running += np.sum(eu**2 * self._wu)
        return float(dt * running + np.sum(eq[n] ** 2 * self._wf))

    def running_terms(self, xs, us) -> dict[str, np.ndarray]:
        """Each term of the running cost per knot (N,) before the factor dt, for logging."""
        n, nq = self.horizon, self.model.nq
        vs, _ = self.model.velocity_trajectory(xs[:n], self._velocity_input, jacobian=False)
        return running_cost_terms(
            self.weights, xs[:n, :nq] - self.q_ref[:n], vs - self.v_ref[:n], us - self.u_ref
        )

    def derivatives(self, xs, us) -> CostDerivatives:
        """Gradient and Gauss-Newton Hessian of J (exact when the velocity map is linear)."""
        n, nq, nx, dt = self.horizon, self.model.nq, self.model.nx, self.model.dt
        vs, Jv = self.model.velocity_trajectory(xs[:n], self._velocity_input, jacobian=True)
        eq = xs[:, :nq] - self.q_ref
        ev = vs - self.v_ref[:n]
        lx = np.zeros((n + 1, nx))
        lx[:n, :nq] = 2.0 * dt * self._wq * eq[:n]
        JvT_w = np.swapaxes(Jv, 1, 2) * (2.0 * dt * self._wv)  # (N, nx, nq)
        lx[:n] += np.matmul(JvT_w, ev[:, :, None])[:, :, 0]
        lx[n, :nq] = 2.0 * self._wf * eq[n]
        lxx = np.zeros((n + 1, nx, nx))
        np.matmul(JvT_w, Jv, out=lxx[:n])
        idx = np.arange(nq)
        lxx[:n, idx, idx] += 2.0 * dt * self._wq
        lxx[n, idx, idx] += 2.0 * self._wf
        lu = 2.0 * dt * self._wu * (us - self.u_ref)
        luu = np.broadcast_to(2.0 * dt * np.diag(self._wu), (n, self.model.nu, self.model.nu))
        lux = np.zeros((n, self.model.nu, nx))
        return CostDerivatives(lx=lx, lu=lu, lxx=lxx, luu=np.ascontiguousarray(luu), lux=lux)
