"""Small systems with known solutions that exercise every term of the generic VI path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.special import ellipk

from planners.systems import (
    ConstantMassSystem,
    ForceDerivatives,
    LagrangianDerivatives,
    MechanicalSystem,
)


@dataclass(frozen=True)
class Pendulum(ConstantMassSystem):
    """Planar pendulum in its angle: nonlinear potential (L_qq != 0), torque input."""

    mass: float = 2.0  # [kg]
    length: float = 1.5  # [m]
    gravity: float = 9.81  # [m/s^2]

    nq: ClassVar[int] = 1
    nu: ClassVar[int] = 1

    @property
    def mass_matrix(self) -> np.ndarray:
        return np.array([[self.mass * self.length**2]])

    @property
    def input_matrix(self) -> np.ndarray:
        return np.array([[1.0]])

    def potential(self, q):
        return -self.mass * self.gravity * self.length * np.cos(q[0])

    def potential_gradient(self, q):
        return np.array([self.mass * self.gravity * self.length * np.sin(q[0])])

    def potential_hessian(self, q):
        return np.array([[self.mass * self.gravity * self.length * np.cos(q[0])]])

    def exact_period(self, amplitude: float) -> float:
        """Period [s] of free swings of the given amplitude [rad] (complete elliptic integral)."""
        k = np.sin(amplitude / 2.0)
        return float(4.0 * np.sqrt(self.length / self.gravity) * ellipk(k * k))


@dataclass(frozen=True)
class ChargedParticle(MechanicalSystem):
    """Planar particle in a uniform magnetic field (gyroscopic term, L_qv != 0), with an
    external spring -k q and drag -c v given as forces (F_q, F_v != 0) plus an input force.

    L = 1/2 m |v|^2 + (qB / 2)(x v_y - y v_x);  F = -k q - c v + u.
    """

    mass: float = 1.3  # [kg]
    charge_field: float = 2.0  # qB [kg/s]
    spring: float = 0.0  # k [N/m]
    drag: float = 0.0  # c [kg/s]

    nq: ClassVar[int] = 2
    nu: ClassVar[int] = 2

    def lagrangian_derivatives(self, q, v):
        b = 0.5 * self.charge_field
        return LagrangianDerivatives(
            L_q=b * np.array([v[1], -v[0]]),
            L_v=self.mass * v + b * np.array([-q[1], q[0]]),
            L_qq=np.zeros((2, 2)),
            L_qv=b * np.array([[0.0, 1.0], [-1.0, 0.0]]),
            L_vv=self.mass * np.eye(2),
        )

    def force_derivatives(self, q, v, u):
        eye = np.eye(2)
        return ForceDerivatives(
            F=-self.spring * q - self.drag * v + u,
            F_q=-self.spring * eye,
            F_v=-self.drag * eye,
            F_u=eye,
        )

    def energy(self, q, v):
        return 0.5 * self.mass * float(v @ v) + 0.5 * self.spring * float(q @ q)

    @property
    def cyclotron_frequency(self) -> float:
        """qB / m [rad/s]."""
        return self.charge_field / self.mass
