"""The linear mass-spring of the paper's Sec. 2.3 (eq. 30), with a force input on the mass."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from planners._validation import positive
from planners.systems.base import ConstantMassSystem


@dataclass(frozen=True)
class MassSpring(ConstantMassSystem):
    """L = 1/2 m qdot^2 - 1/2 k q^2, force u on the mass. q : (1,) [m], u : (1,) [N]."""

    mass: float = 1.0  # m [kg]; "unity mass", Sec. 2.3
    stiffness: float = 5.0  # k [N/m]; Sec. 2.3, eq. 30

    nq: ClassVar[int] = 1
    nu: ClassVar[int] = 1
    nc: ClassVar[int] = 0

    def __post_init__(self) -> None:
        positive("mass", self.mass)
        positive("stiffness", self.stiffness)

    @property
    def omega(self) -> float:
        """Natural angular frequency sqrt(k / m) [rad/s]."""
        return float(np.sqrt(self.stiffness / self.mass))

    @property
    def mass_matrix(self) -> np.ndarray:
        return np.array([[self.mass]])

    @property
    def input_matrix(self) -> np.ndarray:
        return np.array([[1.0]])

    def potential(self, q: np.ndarray) -> float:
        return 0.5 * self.stiffness * float(q[0]) ** 2

    def potential_gradient(self, q: np.ndarray) -> np.ndarray:
        return self.stiffness * np.asarray(q, dtype=np.float64)

    def potential_hessian(self, q: np.ndarray) -> np.ndarray:
        return np.array([[self.stiffness]])

    def analytic_solution(
        self, t: np.ndarray, q0: float, v0: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Free response from q(0) = q0, qdot(0) = v0: (q(t), qdot(t)), each shaped like t.

        With q0 = 0, v0 = 1 and the paper's k = 5 this is sin(sqrt(5) t) / sqrt(5) (Fig. 1).
        """
        w = self.omega
        t = np.asarray(t, dtype=np.float64)
        q = q0 * np.cos(w * t) + v0 / w * np.sin(w * t)
        v = -q0 * w * np.sin(w * t) + v0 * np.cos(w * t)
        return q, v
