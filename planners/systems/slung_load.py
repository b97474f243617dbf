"""The slung-load guidance model of the paper's Sec. 6.1: two point masses and a rigid cable.

q = [x_v, y_v, z_v, x_l, y_l, z_l] : (6,) [m], NED (z down), vehicle then load; the vehicle
point is the cable attachment. u : (3,) [N], the force on the vehicle (eq. 66). Lagrangian
(eq. 64, with the paper's slip corrected: the vehicle's potential carries M, and with z down
the potential is V = -g (M z_v + m z_l)):

    L = 1/2 M |xdot_v|^2 + 1/2 m |xdot_l|^2 + g (M z_v + m z_l),
    h(q) = |x_v - x_l|^2 - L_c^2 = 0  (eq. 65; slack lines not modelled).

Wind (not in the paper): a horizontal quadratic drag on the load in a uniform air velocity,

    F_load = c |r| r : (2,) [N] (x, y NED; no z component),   r = w - v_load,xy [m/s],

with c = `load_drag` [kg/m] (0, the default, is the paper's model; the project's value is
slung_env.sim.lumped_drag.LOAD_DRAG, the bucket's and half the line's drag) and w =
`air_velocity` (north, east) [m/s]. A controller re-plans in the current wind estimate with
dataclasses.replace(system, air_velocity=...). `force_derivatives` is the whole external
force (input plus drag: what the Euler baseline and the continuous dynamics use);
`knot_force` is its drag, which the variational integrator evaluates at both knots of a step
(trapezoidal: second order, q_{k+1} still in closed form, p_{k+1} implicit in the load's
x, y momentum; planners.systems.slung_kernels' docstring has the scheme and its errors).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from planners._validation import positive
from planners.errors import IntegrationError
from planners.systems import slung_kernels as kern
from planners.systems.base import ConstantMassSystem, ForceDerivatives
from slung_env.units import FT, LB


@dataclass(frozen=True)
class SlungLoadPointMass(ConstantMassSystem):
    """Vehicle and load as point masses on a cable of fixed length, force input on the vehicle,
    optionally with the load's drag in a uniform wind (module docstring)."""

    vehicle_mass: float = 64.0  # M [kg]; GTMax, Sec. 1
    load_mass: float = 8.4 * LB  # m [kg] = 3.810; the 8.4 lb bucket, Sec. 4
    cable_length: float = 46.0 * FT  # L [m] = 14.021; 46 ft braided nylon line, Sec. 4
    gravity: float = 9.80665  # g [m/s^2]; standard gravity (the paper gives no value)
    load_drag: float = 0.0  # c [kg/m] >= 0 of F = c |r| r on the load; 0: no aerodynamics
    air_velocity: tuple[float, float] = (0.0, 0.0)  # w [m/s] (north, east), uniform

    nq: ClassVar[int] = 6
    nu: ClassVar[int] = 3
    nc: ClassVar[int] = 1

    def __post_init__(self) -> None:
        positive("vehicle_mass", self.vehicle_mass)
        positive("load_mass", self.load_mass)
        positive("cable_length", self.cable_length)
        positive("gravity", self.gravity)
        try:
            drag = float(self.load_drag)
        except (TypeError, ValueError):
            drag = np.nan
        if isinstance(self.load_drag, bool) or not (np.isfinite(drag) and drag >= 0.0):
            raise ValueError(
                f"load_drag: must be a finite number >= 0 [kg/m], got {self.load_drag!r}"
            )
        object.__setattr__(self, "load_drag", drag)
        try:
            air = np.asarray(self.air_velocity, dtype=np.float64)
        except (TypeError, ValueError):
            air = None
        if air is None or air.shape != (2,) or not np.all(np.isfinite(air)):
            raise ValueError(
                "air_velocity: must be 2 finite numbers [m/s] (north, east), "
                f"got {self.air_velocity!r}"
            )
        object.__setattr__(self, "air_velocity", (float(air[0]), float(air[1])))

    # -- ConstantMassSystem pieces ----------------------------------------------------------

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        return np.diag([self.vehicle_mass] * 3 + [self.load_mass] * 3)

    @cached_property
    def input_matrix(self) -> np.ndarray:
        return np.vstack([np.eye(3), np.zeros((3, 3))])

    @cached_property
    def _gravity_gradient(self) -> np.ndarray:
        return -self.gravity * np.array([0, 0, self.vehicle_mass, 0, 0, self.load_mass], float)

    def potential(self, q: np.ndarray) -> float:
        return -self.gravity * (self.vehicle_mass * q[2] + self.load_mass * q[5])

    def potential_gradient(self, q: np.ndarray) -> np.ndarray:
        return self._gravity_gradient

    def potential_hessian(self, q: np.ndarray) -> np.ndarray:
        return self._zeros_qq

    def force_derivatives(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> ForceDerivatives:
        """F = G u + [0, 0, 0, F_x, F_y, 0] : (6,) [N], the input and the load's drag, and its
        Jacobians (F_v: the drag's, on the load's horizontal velocity; F_q = 0; F_u = G)."""
        f = super().force_derivatives(q, v, u)
        if self.load_drag == 0.0:
            return f
        F, F_v = self._drag(v)
        return ForceDerivatives(F=f.F + F, F_q=f.F_q, F_v=F_v, F_u=f.F_u)

    def quadrature_force_derivatives(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> ForceDerivatives:
        """The input force G u alone: the drag is the knot force."""
        return super().force_derivatives(q, v, u)

    def knot_force(self, q: np.ndarray, v: np.ndarray) -> ForceDerivatives | None:
        """The load's drag [N] at velocity v (6,) as (F, F_q, F_v, F_u = 0); None with no drag."""
        if self.load_drag == 0.0:
            return None
        F, F_v = self._drag(v)
        return ForceDerivatives(F=F, F_q=self._zeros_qq, F_v=F_v, F_u=np.zeros((6, 3)))

    def load_drag_force(self, load_velocity) -> np.ndarray:
        """F_load : (3,) [N], the drag c |r| r on a load moving at load_velocity (3,) [m/s]
        (only its horizontal part counts; the force's z component is 0)."""
        v = np.asarray(load_velocity, dtype=np.float64)
        fx, fy, *_ = kern.drag_force(
            self.load_drag, self.air_velocity[0] - v[0], self.air_velocity[1] - v[1]
        )
        return np.array([fx, fy, 0.0])

    def _drag(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The drag as a generalized force F : (6,) and F_v : (6, 6) at velocity v (6,)."""
        wx, wy = self.air_velocity
        fx, fy, jxx, jxy, jyy = kern.drag_force(self.load_drag, wx - v[3], wy - v[4])
        F = np.zeros(6)
        F[3:5] = fx, fy
        F_v = np.zeros((6, 6))
        F_v[3:5, 3:5] = -np.array([[jxx, jxy], [jxy, jyy]])  # dF/dv_l = -dF/dr
        return F, F_v

    def constraint(self, q: np.ndarray) -> np.ndarray:
        d = q[:3] - q[3:]
        return np.array([d @ d - self.cable_length**2])

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        d = q[:3] - q[3:]
        return 2.0 * np.concatenate([d, -d])[None, :]

    def constraint_hessian(self, q: np.ndarray) -> np.ndarray:
        eye = np.eye(3)
        return 2.0 * np.block([[eye, -eye], [-eye, eye]])[None, :, :]

    # -- continuous dynamics (compiled) -----------------------------------------------------

    def constrained_dynamics(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        a = np.empty(6)
        status, lam = kern.constrained_acceleration(_c(q), _c(v), _c(u), *self._euler_params, a)
        _raise_on_bad_point(status)
        return a, np.array([lam])

    def acceleration_jacobians(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a_q, a_v, a_u = np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 3))
        status = kern.acceleration_jacobians(
            _c(q), _c(v), _c(u), *self._euler_params, a_q, a_v, a_u, np.empty((5, 3))
        )
        _raise_on_bad_point(status)
        return a_q, a_v, a_u

    # -- helpers ----------------------------------------------------------------------------

    @property
    def trim_force(self) -> np.ndarray:
        """u_trim : (3,) [N], the force that holds vehicle and hanging load still: -(M + m) g z.

        In still air only: in a wind the force that holds the pair still is
        trim_force - load_drag_force(0) (the line then leans by tan theta = |F| / (m g)).
        """
        return np.array([0.0, 0.0, -(self.vehicle_mass + self.load_mass) * self.gravity])

    @property
    def swing_period(self) -> float:
        """Small-swing period [s] with the trim force on the vehicle: 2 pi sqrt(L M / (g (M+m))).

        With the centre of mass held, the two bodies swing about it; the reduced length is
        L M / (M + m).
        """
        M, m = self.vehicle_mass, self.load_mass
        return float(2.0 * np.pi * np.sqrt(self.cable_length * M / (self.gravity * (M + m))))

    def hanging_configuration(self, vehicle_position: np.ndarray) -> np.ndarray:
        """q : (6,), the load hanging straight below the vehicle at the cable length."""
        xv = np.asarray(vehicle_position, dtype=np.float64)
        return np.concatenate([xv, xv + np.array([0.0, 0.0, self.cable_length])])

    # -- compiled discrete kernels used by the discretizations' fast paths ------------------
    # Each returns its arrays and raises IntegrationError (with the failing knot) on failure.

    def vi_rollout(self, q0, p0, us, dt: float, alpha: float) -> np.ndarray:
        """Closed-form constrained midpoint rollout: xs : (N+1, 12), x = [q, p]."""
        xs, _, status, k = kern.vi_rollout(_c(q0), _c(p0), _c(us), dt, alpha, *self._params)
        _raise_on_status(status, k)
        return xs

    def vi_linearize_trajectory(self, xs, us, dt: float, alpha: float):
        """Structured linearization at every knot: As : (N, 12, 12), Bs : (N, 12, 3)."""
        As, Bs, status, k = kern.vi_linearize_trajectory(_c(xs), _c(us), dt, alpha, *self._params)
        _raise_on_status(status, k)
        return As, Bs

    def vi_velocity_trajectory(self, xs, offset) -> tuple[np.ndarray, np.ndarray]:
        """Velocities (K, 6) and their Jacobians (K, 6, 12) of VI states xs : (K, 12)."""
        xs = _c(xs)
        vs = np.empty((xs.shape[0], 6))
        J = np.empty((xs.shape[0], 6, 12))
        status, k = kern.vi_velocity_trajectory(xs, _c(offset), *self._params[:2], vs, J)
        _raise_on_status(status, k)
        return vs, J

    def vi_knot_force_trajectory(self, xs) -> tuple[np.ndarray, np.ndarray] | None:
        """The drag at the VI knots xs : (K, 12) as generalized forces F : (K, 6) [N] and
        their Jacobians dF/dx : (K, 6, 12) (`knot_force` at the knot velocity); None if no drag.
        """
        if self.load_drag == 0.0:
            return None
        xs = _c(xs)
        F, dF = np.empty((xs.shape[0], 6)), np.empty((xs.shape[0], 6, 12))
        kern.knot_drag_trajectory(xs, *self._params[:2], *self._params[4:], F, dF)
        return F, dF

    def euler_rollout(self, q0, v0, us, dt: float) -> np.ndarray:
        """Explicit-Euler rollout: xs : (N+1, 12), x = [q, qdot]."""
        xs, status, k = kern.euler_rollout(_c(q0), _c(v0), _c(us), dt, *self._euler_params)
        _raise_on_status(status, k)
        return xs

    def euler_linearize_trajectory(self, xs, us, dt: float):
        """Euler linearization A = I + f_x dt, B = f_u dt at every knot."""
        As, Bs, status, k = kern.euler_linearize_trajectory(_c(xs), _c(us), dt, *self._euler_params)
        _raise_on_status(status, k)
        return As, Bs

    @cached_property
    def _params(self) -> tuple[float, ...]:
        """(M, m, L, g, c, w_x, w_y): the VI kernels' parameters."""
        return (self.vehicle_mass, self.load_mass, self.cable_length, self.gravity,
                self.load_drag, *self.air_velocity)  # fmt: skip

    @cached_property
    def _euler_params(self) -> tuple[float, ...]:
        """(M, m, g, c, w_x, w_y): the continuous dynamics' parameters."""
        return (self.vehicle_mass, self.load_mass, self.gravity, self.load_drag,
                *self.air_velocity)  # fmt: skip


def _c(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _raise_on_status(status: int, knot: int = 0) -> None:
    if status != kern.STATUS_OK:
        raise IntegrationError(kern.STATUS_MESSAGES[int(status)], knot=max(int(knot), 0))


def _raise_on_bad_point(status: int) -> None:
    if status != kern.STATUS_OK:
        raise ValueError(f"q: {kern.STATUS_MESSAGES[int(status)]}")
