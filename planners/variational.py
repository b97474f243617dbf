"""The generalized-midpoint variational integrator of the paper's Sec. 2, and its linearization.

Discrete Lagrangian (eq. 4, with the paper's slip corrected: the configuration is
(1 - alpha) q_k + alpha q_{k+1})

    L_d(q_k, q_{k+1}) = L(q_alpha, (q_{k+1} - q_k) / dt) dt,

discrete forces F_d^- = (1 - alpha) dt F, F_d^+ = alpha dt F evaluated at (q_alpha, v, u_k)
(eqs. 17-18: the paper writes 1/2 F and drops dt; these weights are the quadrature of eq. 4
applied to the virtual work, and equal the paper's eq. 66 at its alpha = 1/2), and the
constrained position-momentum map (eqs. 20-21, 25-27)

    p_k + D1 L_d(q_k, q_{k+1}) + F_d^- - Dh(q_k)^T lambda_k = 0,   h(q_{k+1}) = 0,
    p_{k+1} = D2 L_d(q_k, q_{k+1}) + F_d^+.

The implicit equation is solved by Newton's method (Algorithm 1, with the Jacobian of eq. 28),
or by a system's compiled closed form when it offers one (the slung model does). The
linearization (eqs. 34-42) differentiates the whole implicit system in (q_{k+1}, lambda_k),
which extends the paper's unconstrained formulas to the constrained case.

Knot forces (`MechanicalSystem.knot_force`, the slung model's wind drag on the load): a force
evaluated at the knots, at the velocity of the velocity map with alpha = 1/2,
v_k = P(q_k) L_vv^-1 (p_k - L_v(q_k, 0)) (whatever alpha, so that it depends on x_k alone,
not on u_k), and taken by the trapezoidal rule:

    F_d^- = (1 - alpha) dt F(x_k),   F_d^+ = alpha dt F(x_{k+1}).

F_d^- is known at x_k, so the implicit equation for q_{k+1} is as implicit as without it
(the slung model's closed form stays closed); F_d^+ makes p_{k+1} = p_hat + alpha dt
F(q_{k+1}, p_{k+1}) implicit in p_{k+1} alone (p_hat: eq. 21 without it), which Newton's
method solves (`_momentum`; the slung model's kernel in its two unknowns, the load's x, y
momentum). At alpha = 1/2 the map is second order in the force, as in the rest (the
momentum-free form gets dt F(x_k) at every knot); evaluating the force at x_k in both
F_d^-, F_d^+ (the first version) kept p_{k+1} explicit but made the map first order: its
impulse missed dt^2/2 dF/dt per step, 10x the VI's drag-free error at dt = 0.1 s. Measured
end-position errors after 6 s against the continuous model, at dt = 0.1 / 0.05 s
(tests/planners/test_wind_drag.py; planners.systems.slung_kernels has the whole table):

                                     swinging, 10 m/s of wind   gentle, 5 m/s
    trapezoidal knot force           4.8e-3 / 1.2e-3 m (2.00)   4.5e-4 / 1.1e-4 m (2.00)
    the force at q_alpha (Newton)    4.2e-3 / 1.0e-3 m (2.00)   4.7e-4 / 1.2e-4 m (2.00)
    knot force at x_k (first form)   4.6e-2 / 2.2e-2 m (1.07)   6.9e-3 / 3.3e-3 m (1.05)
    Euler                            2.0e-1 / 9.5e-2 m (1.10)   8.5e-2 / 4.3e-2 m (1.00)

The linearization adds (dx_{k+1}/dF_k)(dF_k/dx_k) and differentiates p_{k+1}'s implicit
equation, (I - alpha dt F_p) dp_{k+1} = dp_hat + alpha dt F_q dq_{k+1} with [F_q, F_p] =
dF/dx at x_{k+1} (through the velocity map's Jacobian): A and B both change.
`initial_state` and `velocity` stay as they are: at alpha = 1/2 the velocity map is
P(q) L_vv^-1 (p - L_v(q, 0)) whatever the forces, and the O(dt) correction for alpha != 1/2
takes the whole force (the knot force at the knot velocity).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from planners._validation import as_vector, in_closed_interval, positive
from planners.discretization import CompiledMidpointKernels, Discretization
from planners.errors import NewtonConvergenceError
from planners.numdiff import central_jacobian
from planners.systems.base import MechanicalSystem

Solver = Literal["auto", "newton", "closed_form"]
_SOLVERS = ("auto", "newton", "closed_form")


class MidpointVI(Discretization):
    """Forced, constrained midpoint variational integrator on x = [q, p].

    Parameters
    ----------
    system : MechanicalSystem
    dt : float
        Time step [s], > 0.
    alpha : float
        Quadrature point of eq. 4 in [0, 1]; 1/2 (the default) is second-order accurate.
    solver : {"auto", "newton", "closed_form"}
        "auto" uses the system's compiled closed form if it has one, else Newton.
    tol : float
        Newton stops when the residual's max-norm is <= tol (Algorithm 1) or the Newton step
        is below round-off relative to q.
    max_iter : int
        Newton iteration cap; exceeding it raises NewtonConvergenceError.
    """

    second_name = "p"

    def __init__(
        self,
        system: MechanicalSystem,
        dt: float,
        alpha: float = 0.5,
        *,
        solver: Solver = "auto",
        tol: float = 1e-10,
        max_iter: int = 50,
    ) -> None:
        super().__init__(system, dt)
        self.alpha = in_closed_interval("alpha", alpha, 0.0, 1.0)
        if solver not in _SOLVERS:
            raise ValueError(f"solver: must be one of {_SOLVERS}, got {solver!r}")
        has_closed_form = isinstance(system, CompiledMidpointKernels)
        if solver == "closed_form" and not has_closed_form:
            raise ValueError(
                f"solver: 'closed_form' needs a system with compiled kernels; "
                f"{type(system).__name__} has none (use 'newton' or 'auto')"
            )
        self.solver: Solver = solver
        self.uses_closed_form = solver != "newton" and has_closed_form
        self.tol = positive("tol", tol)
        if int(max_iter) < 1:
            raise ValueError(f"max_iter: must be an integer >= 1, got {max_iter!r}")
        self.max_iter = int(max_iter)

    def __repr__(self) -> str:
        return (
            f"MidpointVI({self.system!r}, dt={self.dt}, alpha={self.alpha}, solver={self.solver!r})"
        )

    # -- consistent initial state and velocity ----------------------------------------------

    def initial_state(self, q, qdot, u=None) -> tuple[np.ndarray, np.ndarray]:
        """(q_0, p_0) whose discrete trajectory matches the continuous one to O(dt^2).

        p_0 = L_v + (alpha - 1/2) dt (L_q + F - (dL_v/dq) qdot) + dt/2 Dh^T Lambda, the Taylor
        expansion of p_k = D2 L_d(q_{k-1}, q_k) + F_d^+ along the exact solution; Lambda is the
        continuous constraint multiplier. (The paper's Sec. 2.3 instead takes q_0, q_1 =
        -/+ qdot dt / 2, which starts the discrete trajectory half a step early.) F is the
        whole force, a knot force included, so a static equilibrium (the slung load leaning in
        a steady wind) starts on the discrete map's fixed point for any alpha.
        """
        sys = self.system
        q, qdot = sys.project(as_vector("q", q, self.nq), as_vector("qdot", qdot, self.nq))
        u = self._optional_input(u)
        d = sys.lagrangian_derivatives(q, qdot)
        F = sys.force_derivatives(q, qdot, u).F
        p = d.L_v + (self.alpha - 0.5) * self.dt * (d.L_q + F - d.L_qv.T @ qdot)
        if sys.nc:
            _, Lam = sys.constrained_dynamics(q, qdot, u)
            p = p + 0.5 * self.dt * sys.constraint_jacobian(q).T @ Lam
        return q, p

    def velocity(self, q, p, u=None) -> np.ndarray:
        """qdot = P(q) L_vv^-1 (p - L_v(q, 0) - (alpha - 1/2) dt (L_q + F)) : (nq,).

        P is the kinetic-metric projector onto the constraint's tangent space. This inverts
        `initial_state` exactly for Lagrangians with T = 1/2 v^T M v + a(q) . v and constant
        M and forces that do not depend on v (all systems here without a knot force), and to
        O(dt^2) otherwise. It ignores p's component along Dh^T (the half constraint impulse
        dt/2 Dh^T Lambda that the discrete momentum carries), which the dynamics ignore too.
        p / M is not the velocity: for a load hanging at rest it is dt g / 2 (about 0.5 m/s at
        dt = 0.1 s) along the cable. At alpha = 1/2 it is the map the knot force is evaluated
        at; otherwise F is the quadrature point's force at L_vv^-1 (p - L_v(q, 0)) plus the
        knot force at its knot velocity (`_knot_velocity`), the same as the step's.
        """
        sys = self.system
        q, p = as_vector("q", q, self.nq), as_vector("p", p, self.nq)
        rest = sys.lagrangian_derivatives(q, np.zeros(self.nq))
        w = np.linalg.solve(rest.L_vv, p - rest.L_v)
        if self.alpha != 0.5:
            d = sys.lagrangian_derivatives(q, w)
            F = sys.quadrature_force_derivatives(q, w, self._optional_input(u)).F
            knot = sys.knot_force(q, sys.tangent_projector(q, w) @ w)
            if knot is not None:
                F = F + knot.F
            correction = (self.alpha - 0.5) * self.dt * (d.L_q + F - d.L_qv.T @ w)
            w = np.linalg.solve(rest.L_vv, p - rest.L_v - correction)
        return sys.tangent_projector(q, w) @ w

    def velocity_trajectory(self, xs, u=None, jacobian: bool = True):
        """`velocity` at every knot, compiled with its exact Jacobian for the slung model.

        For alpha != 1/2 the correction's knot force differs from knot to knot: it is taken
        off the momenta (p - (alpha - 1/2) dt F_k) before the compiled map, and its Jacobian
        chained in, J = J_shifted (I - (alpha - 1/2) dt dF_k/dx).
        """
        if self.uses_closed_form and hasattr(self.system, "vi_velocity_trajectory"):
            sys, nq = self.system, self.nq
            zero = np.zeros(nq)
            offset = np.zeros(nq)
            knots = None
            if self.alpha != 0.5:
                d = sys.lagrangian_derivatives(zero, zero)
                F = sys.quadrature_force_derivatives(zero, zero, self._optional_input(u)).F
                offset = (self.alpha - 0.5) * self.dt * (d.L_q + F)
                if hasattr(sys, "vi_knot_force_trajectory"):
                    knots = sys.vi_knot_force_trajectory(xs)
            if knots is None:
                vs, J = sys.vi_velocity_trajectory(xs, offset)
                return vs, (J if jacobian else None)
            weight = (self.alpha - 0.5) * self.dt
            shifted = np.array(xs, dtype=np.float64)
            shifted[:, nq:] -= weight * knots[0]
            vs, J = sys.vi_velocity_trajectory(shifted, offset)
            if not jacobian:
                return vs, None
            return vs, J - weight * np.einsum("kij,kjl->kil", J[:, :, nq:], knots[1])
        return super().velocity_trajectory(xs, u, jacobian)

    # -- hooks ------------------------------------------------------------------------------

    def _step_impl(self, q, p, u) -> tuple[np.ndarray, np.ndarray]:
        if self.uses_closed_form:
            xs = self._compiled_rollout(np.concatenate([q, p]), u[None, :])
            return xs[1, : self.nq], xs[1, self.nq :]
        knot = self._knot_forcing(q, p)
        q1, _ = self._newton(q, p, u, knot)
        return q1, self._momentum(q, q1, u, knot)[0]

    def _linearize_impl(self, q, p, u) -> tuple[np.ndarray, np.ndarray]:
        if self.uses_closed_form:
            As, Bs = self._linearize_trajectory_impl(np.concatenate([q, p])[None, :], u[None, :])
            return As[0], Bs[0]
        knot = self._knot_forcing(q, p)
        q1, lam = self._newton(q, p, u, knot)
        _, knot1 = self._momentum(q, q1, u, knot)
        return self._implicit_linearization(q, q1, lam, u, knot, knot1)

    def _rollout_impl(self, x0: np.ndarray, us: np.ndarray) -> np.ndarray:
        if self.uses_closed_form:
            return self._compiled_rollout(x0, us)
        return super()._rollout_impl(x0, us)

    def _linearize_trajectory_impl(self, xs, us) -> tuple[np.ndarray, np.ndarray]:
        if self.uses_closed_form:
            return self.system.vi_linearize_trajectory(xs, us, self.dt, self.alpha)
        return super()._linearize_trajectory_impl(xs, us)

    def _compiled_rollout(self, x0: np.ndarray, us: np.ndarray) -> np.ndarray:
        nq = self.nq
        return self.system.vi_rollout(x0[:nq], x0[nq:], us, self.dt, self.alpha)

    # -- the generic (Newton) path ----------------------------------------------------------

    def _midpoint(self, q0, q1, u):
        """Lagrangian and (quadrature-point) force derivatives at (q_alpha, v, u)."""
        a, dt = self.alpha, self.dt
        qa = (1.0 - a) * q0 + a * q1
        v = (q1 - q0) / dt
        sys = self.system
        return sys.lagrangian_derivatives(qa, v), sys.quadrature_force_derivatives(qa, v, u)

    def _knot_velocity(self, q, p) -> np.ndarray:
        """v = P(q) L_vv^-1 (p - L_v(q, 0)) : (nq,), the velocity map at alpha = 1/2 (the
        velocity a knot force is evaluated at, whatever alpha)."""
        sys = self.system
        rest = sys.lagrangian_derivatives(q, np.zeros(self.nq))
        w = np.linalg.solve(rest.L_vv, p - rest.L_v)
        return sys.tangent_projector(q, w) @ w

    def _knot_forcing(self, q, p) -> tuple[np.ndarray, np.ndarray] | None:
        """The knot force F_k : (nq,) at x_k = [q, p] and dF_k/dx_k : (nq, 2 nq), or None.

        The velocity map's Jacobian is the system's compiled exact one if it offers
        `vi_velocity_trajectory`, else central differences.
        """
        sys, nq = self.system, self.nq
        k = sys.knot_force(q, self._knot_velocity(q, p))
        if k is None:
            return None
        x = np.concatenate([q, p])
        if hasattr(sys, "vi_velocity_trajectory"):
            J = sys.vi_velocity_trajectory(x[None, :], np.zeros(nq))[1][0]
        else:
            J = central_jacobian(lambda y: self._knot_velocity(y[:nq], y[nq:]), x)
        F_x = k.F_v @ J
        F_x[:, :nq] += k.F_q
        return k.F, F_x

    def _second_derivatives(self, d, f):
        """D_iD_j L_d and D_i F_d^-/+ (eqs. 13-14 and their force counterparts)."""
        a, dt = self.alpha, self.dt
        b = 1.0 - a
        qv, qvT = d.L_qv, d.L_qv.T
        D11 = b * b * dt * d.L_qq - b * (qv + qvT) + d.L_vv / dt
        D21 = a * b * dt * d.L_qq + b * qv - a * qvT - d.L_vv / dt  # d(D1 L_d)/dq_{k+1}
        D12 = D21.T
        D22 = a * a * dt * d.L_qq + a * (qv + qvT) + d.L_vv / dt
        Fm_1 = b * b * dt * f.F_q - b * f.F_v
        Fm_2 = a * b * dt * f.F_q + b * f.F_v
        Fp_1 = a * b * dt * f.F_q - a * f.F_v
        Fp_2 = a * a * dt * f.F_q + a * f.F_v
        return D11, D21, D12, D22, Fm_1, Fm_2, Fp_1, Fp_2

    def _newton(self, q0, p0, u, knot=None) -> tuple[np.ndarray, np.ndarray]:
        """Solve eq. 27 for (q_{k+1}, lambda_k) by Newton iterations (Algorithm 1, eq. 29).

        knot: `_knot_forcing` at (q0, p0), or None; its F_d^- is constant in the iterations.
        """
        sys, a, dt = self.system, self.alpha, self.dt
        nq, nc = sys.nq, sys.nc
        H0 = sys.constraint_jacobian(q0)
        L_vv0 = sys.lagrangian_derivatives(q0, np.zeros(nq)).L_vv
        q1 = q0 + dt * np.linalg.solve(L_vv0, p0)
        lam = np.zeros(nc)
        p_forced = p0 if knot is None else p0 + (1.0 - a) * dt * knot[0]
        K = np.zeros((nq + nc, nq + nc))
        residual = np.inf
        for _ in range(self.max_iter):
            d, f = self._midpoint(q0, q1, u)
            G1 = p_forced + (1.0 - a) * dt * (d.L_q + f.F) - d.L_v - H0.T @ lam
            G2 = sys.constraint(q1)
            res = np.concatenate([G1, G2])
            residual = float(np.max(np.abs(res))) if res.size else 0.0
            if not np.isfinite(residual):
                break
            if residual <= self.tol:
                return q1, lam
            _, D21, _, _, _, Fm_2, _, _ = self._second_derivatives(d, f)
            K[:nq, :nq] = D21 + Fm_2
            K[:nq, nq:] = -H0.T
            K[nq:, :nq] = sys.constraint_jacobian(q1)
            try:
                dz = np.linalg.solve(K, -res)
            except np.linalg.LinAlgError:
                break
            q1 = q1 + dz[:nq]
            lam = lam + dz[nq:]
            if np.max(np.abs(dz[:nq])) <= 1e-14 * (1.0 + np.max(np.abs(q1))):
                return q1, lam
        raise NewtonConvergenceError(
            f"Newton's method did not converge in {self.max_iter} iterations "
            f"(residual {residual:.3e} > tol {self.tol:.1e}); reduce dt or raise max_iter"
        )

    def _momentum(self, q0, q1, u, knot=None):
        """p_{k+1} = D2 L_d(q_k, q_{k+1}) + F_d^+ (eq. 21), and the knot force at x_{k+1}.

        With a knot force F_d^+ has alpha dt F(q_{k+1}, p_{k+1}), so p_{k+1} is implicit:
        p = p_hat + alpha dt F(q_{k+1}, p) with p_hat the rest of eq. 21, solved by Newton's
        method in p (Jacobian I - alpha dt dF/dp) from the predictor p_hat + alpha dt F_k, to
        `tol` or round-off. Returns (p_{k+1}, `_knot_forcing` at x_{k+1} or None).
        """
        a, dt = self.alpha, self.dt
        d, f = self._midpoint(q0, q1, u)
        p_hat = a * dt * (d.L_q + f.F) + d.L_v
        if knot is None:
            return p_hat, None
        nq = self.nq
        p1 = p_hat + a * dt * knot[0]
        residual = np.inf
        for _ in range(self.max_iter):
            knot1 = self._knot_forcing(q1, p1)
            res = p1 - p_hat - a * dt * knot1[0]
            residual = float(np.max(np.abs(res)))
            if not np.isfinite(residual):
                break
            if residual <= self.tol:
                return p1, knot1
            dp = np.linalg.solve(np.eye(nq) - a * dt * knot1[1][:, nq:], -res)
            if np.max(np.abs(dp)) <= 1e-15 * (1.0 + np.max(np.abs(p1))):
                return p1, knot1
            p1 = p1 + dp
        raise NewtonConvergenceError(
            f"the momentum's Newton iterations (implicit in the knot force) did not converge in "
            f"{self.max_iter} iterations (residual {residual:.3e} > tol {self.tol:.1e}); reduce "
            "dt or raise max_iter"
        )

    def _implicit_linearization(
        self, q0, q1, lam, u, knot=None, knot1=None
    ) -> tuple[np.ndarray, np.ndarray]:
        """A, B by implicit differentiation of eq. 27 in (q_{k+1}, lambda_k), then eq. 21.

        knot, knot1: `_knot_forcing` at x_k and at x_{k+1} (or None). F_d^-'s knot force adds
        (1 - alpha) dt dF_k/dx_k to the residual's x_k derivative; F_d^+'s makes p_{k+1}
        implicit, (I - alpha dt F_p) dp_{k+1} = dp_hat + alpha dt F_q dq_{k+1}, with
        [F_q, F_p] = dF/dx at x_{k+1} and p_hat the rest of eq. 21.
        """
        sys, a, dt = self.system, self.alpha, self.dt
        nq, nc, nu = sys.nq, sys.nc, sys.nu
        d, f = self._midpoint(q0, q1, u)
        D11, D21, D12, D22, Fm_1, Fm_2, Fp_1, Fp_2 = self._second_derivatives(d, f)
        H0 = sys.constraint_jacobian(q0)
        K = np.zeros((nq + nc, nq + nc))
        K[:nq, :nq] = D21 + Fm_2
        K[:nq, nq:] = -H0.T
        K[nq:, :nq] = sys.constraint_jacobian(q1)
        # right-hand sides: derivatives of the residual w.r.t. q_k, p_k, u_k
        G_q = D11 + Fm_1
        if nc:
            G_q = G_q - np.einsum("k,kij->ij", lam, sys.constraint_hessian(q0))
        rhs = np.zeros((nq + nc, 2 * nq + nu))
        rhs[:nq, :nq] = G_q
        rhs[:nq, nq : 2 * nq] = np.eye(nq)
        rhs[:nq, 2 * nq :] = (1.0 - a) * dt * f.F_u
        if knot is not None:
            rhs[:nq, : 2 * nq] += (1.0 - a) * dt * knot[1]
        dz = -np.linalg.solve(K, rhs)
        dq1 = dz[:nq]  # (nq, 2 nq + nu): d q_{k+1} / d(q_k, p_k, u_k)
        dp1 = (D22 + Fp_2) @ dq1
        dp1[:, :nq] += D12 + Fp_1
        dp1[:, 2 * nq :] += a * dt * f.F_u
        if knot1 is not None:
            F_q, F_p = knot1[1][:, :nq], knot1[1][:, nq:]
            dp1 = np.linalg.solve(np.eye(nq) - a * dt * F_p, dp1 + a * dt * F_q @ dq1)
        A = np.vstack([dq1[:, : 2 * nq], dp1[:, : 2 * nq]])
        B = np.vstack([dq1[:, 2 * nq :], dp1[:, 2 * nq :]])
        return A, B
