"""Mechanical systems given by their Lagrangian, external forces and holonomic constraints.

A system answers questions about the continuous dynamics at one point; the discretizations
(`planners.variational.MidpointVI`, `planners.euler.EulerDiscretization`) turn it into a
discrete-time model. Conventions (paper Sec. 2): L(q, v) = T(q, v) - V(q); the forced,
constrained Euler-Lagrange equation is

    d/dt dL/dv - dL/dq = F(q, v, u) - Dh(q)^T Lambda,      h(q) = 0,

so a positive multiplier Lambda pulls along -Dh^T; the discrete multiplier of eq. 25 is
lambda_k ~ Lambda(t_k) dt.

Writing a new system
--------------------
Subclass `MechanicalSystem` and provide `nq`, `nu`, `nc`, `lagrangian_derivatives`,
`force_derivatives` and `energy`; if `nc > 0` also `constraint`, `constraint_jacobian` and
`constraint_hessian`. That is all the variational integrator needs. The Euler baseline also
needs `acceleration_jacobians` (the Jacobians of the continuous acceleration). A system with a
constant mass matrix and forces linear in the input (F = G u) can subclass
`ConstantMassSystem` and give only the mass matrix, the input matrix and the potential with its
gradient and Hessian.

Knot forces (optional): a system may name a part of its force, `knot_force(q, v)`, that the
variational integrator evaluates at the knots x_k and x_{k+1} (at the velocity of its
velocity map) instead of at the quadrature point, by the trapezoidal rule F_d^- =
(1 - alpha) dt F(x_k), F_d^+ = alpha dt F(x_{k+1}); `force_derivatives` stays the whole force
(the continuous dynamics and Euler use it) and `quadrature_force_derivatives` is the rest.
Such a force keeps q_{k+1}'s equation as it is (a closed-form step stays closed: the slung
model's wind drag) and makes p_{k+1} implicit in its own knot's force, a small Newton solve,
second order at alpha = 1/2 (planners.variational). The default: no knot force.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import cached_property
from typing import ClassVar, NamedTuple

import numpy as np


class LagrangianDerivatives(NamedTuple):
    """Partial derivatives of L(q, v) at one point.

    L_q : (nq,) dL/dq;  L_v : (nq,) dL/dv;  L_qq : (nq, nq);
    L_qv : (nq, nq) with L_qv[i, j] = d2L / dq_i dv_j;  L_vv : (nq, nq).
    """

    L_q: np.ndarray
    L_v: np.ndarray
    L_qq: np.ndarray
    L_qv: np.ndarray
    L_vv: np.ndarray


class ForceDerivatives(NamedTuple):
    """External generalized force F(q, v, u) and its Jacobians.

    F : (nq,);  F_q, F_v : (nq, nq);  F_u : (nq, nu)  (F_x[i, j] = dF_i / dx_j).
    """

    F: np.ndarray
    F_q: np.ndarray
    F_v: np.ndarray
    F_u: np.ndarray


class MechanicalSystem(ABC):
    """Base class: what a subclass must provide is listed in the module docstring."""

    nq: ClassVar[int]  # number of generalized coordinates
    nu: ClassVar[int]  # number of inputs
    nc: ClassVar[int] = 0  # number of holonomic constraints h(q) = 0

    @abstractmethod
    def lagrangian_derivatives(self, q: np.ndarray, v: np.ndarray) -> LagrangianDerivatives:
        """Derivatives of the Lagrangian at (q, v)."""

    @abstractmethod
    def force_derivatives(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> ForceDerivatives:
        """External force and its Jacobians at (q, v, u)."""

    @abstractmethod
    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Total mechanical energy T + V [J]."""

    def knot_force(self, q: np.ndarray, v: np.ndarray) -> ForceDerivatives | None:
        """The part of `force_derivatives` the VI evaluates at the knots, or None.

        The VI takes it at both ends of a step, at each knot's velocity-map velocity (the
        trapezoidal rule, planners.variational). It may depend on q and v only (never on u),
        so it returns (F (nq,), F_q, F_v (nq, nq), F_u = 0 (nq, nu)). None (the default)
        means the system has none.
        """
        return None

    def quadrature_force_derivatives(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> ForceDerivatives:
        """`force_derivatives` less the knot force: what the VI evaluates at q_alpha.

        The default subtracts `knot_force`; a system with one may override this with an exact
        expression of the remainder.
        """
        f = self.force_derivatives(q, v, u)
        k = self.knot_force(q, v)
        if k is None:
            return f
        return ForceDerivatives(F=f.F - k.F, F_q=f.F_q - k.F_q, F_v=f.F_v - k.F_v, F_u=f.F_u)

    def constraint(self, q: np.ndarray) -> np.ndarray:
        """h(q) : (nc,). Zero on the admissible configurations."""
        return np.zeros(0)

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Dh(q) : (nc, nq)."""
        return np.zeros((0, self.nq))

    def constraint_hessian(self, q: np.ndarray) -> np.ndarray:
        """D^2 h(q) : (nc, nq, nq), one Hessian per constraint."""
        return np.zeros((0, self.nq, self.nq))

    def acceleration_jacobians(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Jacobians (a_q, a_v, a_u) of the continuous acceleration; needed by Euler only."""
        raise NotImplementedError(
            f"{type(self).__name__} does not provide acceleration_jacobians, which the Euler "
            "discretization needs (the variational integrator does not)"
        )

    # -- derived quantities -----------------------------------------------------------------

    def constrained_dynamics(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Continuous acceleration and constraint multiplier at (q, v, u).

        Solves L_vv a = L_q + F - (dL_v/dq) v - Dh^T Lambda with the constraint at acceleration
        level, Dh a + v^T D^2h v = 0.

        Returns
        -------
        a : ndarray, shape (nq,)
        Lambda : ndarray, shape (nc,)   (force Dh^T Lambda; N/m for the cable constraint)
        """
        d = self.lagrangian_derivatives(q, v)
        F = self.force_derivatives(q, v, u).F
        rhs = d.L_q + F - d.L_qv.T @ v
        free = np.linalg.solve(d.L_vv, rhs)
        if self.nc == 0:
            return free, np.zeros(0)
        H = self.constraint_jacobian(q)
        hvv = np.einsum("kij,i,j->k", self.constraint_hessian(q), v, v)
        W_HT = np.linalg.solve(d.L_vv, H.T)
        Lam = np.linalg.solve(H @ W_HT, H @ free + hvv)
        return free - W_HT @ Lam, Lam

    def acceleration(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Continuous constrained acceleration qddot : (nq,)."""
        return self.constrained_dynamics(q, v, u)[0]

    def project(
        self, q: np.ndarray, v: np.ndarray, *, max_iter: int = 30
    ) -> tuple[np.ndarray, np.ndarray]:
        """Closest admissible (q, v) in the kinetic-energy metric.

        q is moved onto h(q) = 0 by Gauss-Newton steps dq = -W Dh^T (Dh W Dh^T)^-1 h with
        W = L_vv^-1 (the minimum-kinetic-metric correction: for the slung model the centre of
        mass stays put and the light load moves most); v is then projected onto the tangent
        space Dh(q) v = 0 in the same metric, which preserves the total linear momentum.
        Raises ValueError (naming q) when the configuration cannot be projected.
        """
        q = np.array(q, dtype=np.float64)
        v = np.array(v, dtype=np.float64)
        if self.nc == 0:
            return q, v
        for _ in range(max_iter):
            h = self.constraint(q)
            H = self.constraint_jacobian(q)
            L_vv = self.lagrangian_derivatives(q, v).L_vv
            W_HT = np.linalg.solve(L_vv, H.T)
            S = H @ W_HT
            if not np.all(np.isfinite(S)) or np.linalg.cond(S) > 1e12:
                raise ValueError(
                    f"q: configuration {q} cannot be projected onto the constraint "
                    "(its Jacobian is singular there)"
                )
            dq = -W_HT @ np.linalg.solve(S, h)
            q = q + dq
            if np.max(np.abs(dq)) <= 1e-14 * (1.0 + np.max(np.abs(q))):
                break
        else:
            raise ValueError(
                f"q: projection onto the constraint did not converge in {max_iter} iterations "
                f"(|h| = {np.max(np.abs(self.constraint(q))):.3e})"
            )
        H = self.constraint_jacobian(q)
        W_HT = np.linalg.solve(self.lagrangian_derivatives(q, v).L_vv, H.T)
        v = v - W_HT @ np.linalg.solve(H @ W_HT, H @ v)
        return q, v

    def tangent_projector(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """P : (nq, nq), the L_vv-orthogonal projector onto {w : Dh(q) w = 0}."""
        P = np.eye(self.nq)
        if self.nc == 0:
            return P
        H = self.constraint_jacobian(q)
        W_HT = np.linalg.solve(self.lagrangian_derivatives(q, v).L_vv, H.T)
        return P - W_HT @ np.linalg.solve(H @ W_HT, H)


class ConstantMassSystem(MechanicalSystem):
    """L = 1/2 v^T M v - V(q) with constant M, and forces F = G u (G constant).

    Subclasses provide `mass_matrix` (nq, nq), `input_matrix` G (nq, nu), `potential`,
    `potential_gradient` and `potential_hessian`, plus the constraint methods if nc > 0.
    """

    @property
    @abstractmethod
    def mass_matrix(self) -> np.ndarray:
        """M : (nq, nq) [kg]."""

    @property
    @abstractmethod
    def input_matrix(self) -> np.ndarray:
        """G : (nq, nu), generalized force per unit input."""

    @abstractmethod
    def potential(self, q: np.ndarray) -> float:
        """V(q) [J]."""

    @abstractmethod
    def potential_gradient(self, q: np.ndarray) -> np.ndarray:
        """dV/dq : (nq,)."""

    @abstractmethod
    def potential_hessian(self, q: np.ndarray) -> np.ndarray:
        """d2V/dq2 : (nq, nq)."""

    @cached_property
    def _zeros_qq(self) -> np.ndarray:
        return np.zeros((self.nq, self.nq))

    def lagrangian_derivatives(self, q: np.ndarray, v: np.ndarray) -> LagrangianDerivatives:
        M = self.mass_matrix
        return LagrangianDerivatives(
            L_q=-self.potential_gradient(q),
            L_v=M @ v,
            L_qq=-self.potential_hessian(q),
            L_qv=self._zeros_qq,
            L_vv=M,
        )

    def force_derivatives(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> ForceDerivatives:
        G = self.input_matrix
        return ForceDerivatives(F=G @ u, F_q=self._zeros_qq, F_v=self._zeros_qq, F_u=G)

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        return 0.5 * float(v @ self.mass_matrix @ v) + self.potential(q)

    def acceleration_jacobians(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a_q, a_v, a_u) of a = M^-1 (G u - dV/dq); unconstrained systems only.

        A constrained subclass must override this (the multiplier's derivatives depend on
        the constraint's third derivatives).
        """
        if self.nc:
            return super().acceleration_jacobians(q, v, u)
        M = self.mass_matrix
        return (
            -np.linalg.solve(M, self.potential_hessian(q)),
            np.zeros((self.nq, self.nq)),
            np.linalg.solve(M, self.input_matrix),
        )
