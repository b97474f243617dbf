"""The load: the 8.4 lb bucket with its white lid, a rigid body hanging from its top (Sec. 4).

State (LOAD_STATE_SIZE = 14): centre-of-mass position (3) and velocity (3) NED, attitude
quaternion (4, body -> NED; body z along the bucket's axis, pointing down out of the lid when
it hangs), body rates (3), and the vortex-shedding phase (1).

Aerodynamics (ref. 56's quasi-steady part, plus its vortex-shedding part as an option), with
the relative air velocity v_r = v - wind resolved in the body frame:
- axial drag 1/2 rho C_a (pi D^2 / 4) |v_rz| v_rz along the axis,
- cross-flow drag 1/2 rho C_c (D H) |v_rxy| v_rxy across it,
- optional shedding side force 1/2 rho C_L (D H) |v_rxy|^2 sin(phase), perpendicular to the
  cross-flow in the body xy-plane, with dphase/dt = 2 pi St |v_rxy| / D,
all applied at the centre of mass. The line pulls at the lid centre, `attachment_height`
above the centre of mass, so the bucket swings and spins as a body, not a point.

`load_step` (semi-implicit Euler) is `load_kick` (velocities) then `load_drift` (position,
attitude); the world's implicit line uses the two halves apart, with `lid_inverse_mass` and
`lid_impulse` for the line's pull at the lid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from slung_env._validation import require_fields
from slung_env.sim.rigid_body import quat_to_matrix, rotate_quaternion
from slung_env.units import LB

LOAD_STATE_SIZE = 14
AIR_DENSITY = 1.225  # [kg/m^3] ISA sea level


@dataclass(frozen=True)
class LoadParams:
    """The bucket."""

    mass: float = 8.4 * LB  # [kg] = 3.810; Sec. 4
    diameter: float = 0.24  # D [m]; E: 2 gal bucket scaled from 5 gal, docs/parameters.md#load
    height: float = 0.25  # H [m]; E: as above
    attachment_height: float = 0.125  # [m] lid centre above the centre of mass; E: uniform
    cross_drag_coefficient: float = 0.7  # C_c; E: short cylinder L/D ~ 1 (Hoerner, R)
    axial_drag_coefficient: float = 1.0  # C_a; E: lidded flat face 0.9-1.15 (Hoerner, R)
    strouhal: float = 0.2  # St; F: subcritical cylinder; sources in docs/parameters.md#load
    shedding_lift_coefficient: float = 0.3  # C_L amplitude; E: a typical bluff-body value
    vortex_shedding: bool = False  # the unsteady side force of Sec. 4 (ref. 56), off by default

    def __post_init__(self) -> None:
        require_fields(
            self,
            positive=("mass", "diameter", "height"),
            nonnegative=(
                "attachment_height",
                "cross_drag_coefficient",
                "axial_drag_coefficient",
                "strouhal",
                "shedding_lift_coefficient",
            ),
        )

    @property
    def inertia(self) -> np.ndarray:
        """(Ixx, Iyy, Izz) [kg m^2] of a uniform solid cylinder about its centre of mass."""
        r = 0.5 * self.diameter
        transverse = self.mass * (3 * r * r + self.height**2) / 12.0
        return np.array([transverse, transverse, 0.5 * self.mass * r * r])

    def vector(self, extra_mass: float = 0.0) -> np.ndarray:
        """Parameters for the kernels; extra_mass [kg] (the line's end half-segment) is added."""
        ix, iy, iz = self.inertia
        return np.array(
            [
                self.mass + extra_mass,
                ix,
                iy,
                iz,
                self.attachment_height,
                0.5 * AIR_DENSITY * self.axial_drag_coefficient * np.pi * self.diameter**2 / 4,
                0.5 * AIR_DENSITY * self.cross_drag_coefficient * self.diameter * self.height,
                (
                    0.5 * AIR_DENSITY * self.shedding_lift_coefficient * self.diameter * self.height
                    if self.vortex_shedding
                    else 0.0
                ),
                2.0 * np.pi * self.strouhal / self.diameter,
            ]
        )


# indices into LoadParams.vector()
P_MASS, P_IXX, P_IYY, P_IZZ, P_ATTACH, P_AXIAL, P_CROSS, P_LIFT, P_SHED = range(9)


@njit(cache=True)
def attachment_point(xl, p, R, out_pos, out_vel):
    """Lid centre position and velocity (3,) each, NED; R (3, 3) is scratch (filled)."""
    quat_to_matrix(xl[6:10], R)
    h = p[P_ATTACH]
    # r = (0, 0, -h) in the body frame; omega x r = (-w1 h * -1 ...) computed explicitly
    w0, w1 = xl[10], xl[11]
    cr0, cr1, cr2 = -w1 * h, w0 * h, 0.0  # omega x (0, 0, -h)
    for i in range(3):
        out_pos[i] = xl[i] - R[i, 2] * h
        out_vel[i] = xl[3 + i] + R[i, 0] * cr0 + R[i, 1] * cr1 + R[i, 2] * cr2


@njit(cache=True)
def load_step(xl, attach_force, wind, gravity, p, dt, R):
    """Advance the bucket one semi-implicit Euler step under the line's pull at the lid:
    `load_kick` then `load_drift` over dt.

    attach_force : (3,) NED [N], the force of the line on the lid centre. R : (3, 3) scratch.
    """
    load_kick(xl, attach_force, wind, gravity, p, dt, R)
    load_drift(xl, dt)


@njit(cache=True)
def load_kick(xl, attach_force, wind, gravity, p, dt, R):
    """The velocity half of `load_step`: velocity and body rates (and the shedding phase)
    over dt from the forces at the current state; the position and attitude stay.

    attach_force : (3,) NED [N] at the lid. R : (3, 3) scratch, left holding the rotation.
    """
    quat_to_matrix(xl[6:10], R)
    m = p[P_MASS]
    # relative air velocity in the body frame
    rv0 = xl[3] - wind[0]
    rv1 = xl[4] - wind[1]
    rv2 = xl[5] - wind[2]
    b0 = R[0, 0] * rv0 + R[1, 0] * rv1 + R[2, 0] * rv2
    b1 = R[0, 1] * rv0 + R[1, 1] * rv1 + R[2, 1] * rv2
    b2 = R[0, 2] * rv0 + R[1, 2] * rv1 + R[2, 2] * rv2
    cross = np.sqrt(b0 * b0 + b1 * b1)
    f0 = -p[P_CROSS] * cross * b0
    f1 = -p[P_CROSS] * cross * b1
    f2 = -p[P_AXIAL] * abs(b2) * b2
    if p[P_LIFT] > 0.0 and cross > 1e-9:
        lift = p[P_LIFT] * cross * cross * np.sin(xl[13])
        f0 += lift * (-b1 / cross)
        f1 += lift * (b0 / cross)
        xl[13] += p[P_SHED] * cross * dt
    # torque of the line's pull about the centre of mass, body frame: r x F_b, r = (0, 0, -h)
    h = p[P_ATTACH]
    fb0 = R[0, 0] * attach_force[0] + R[1, 0] * attach_force[1] + R[2, 0] * attach_force[2]
    fb1 = R[0, 1] * attach_force[0] + R[1, 1] * attach_force[1] + R[2, 1] * attach_force[2]
    t0 = h * fb1
    t1 = -h * fb0
    w0, w1, w2 = xl[10], xl[11], xl[12]
    ix, iy, iz = p[P_IXX], p[P_IYY], p[P_IZZ]
    # Euler's equations
    xl[10] = w0 + dt * (t0 - (iz - iy) * w1 * w2) / ix
    xl[11] = w1 + dt * (t1 - (ix - iz) * w2 * w0) / iy
    xl[12] = w2 + dt * (-(iy - ix) * w0 * w1) / iz
    for i in range(3):
        aero = R[i, 0] * f0 + R[i, 1] * f1 + R[i, 2] * f2
        xl[3 + i] += dt * (attach_force[i] + aero) / m
    xl[5] += dt * gravity


@njit(cache=True)
def load_drift(xl, dt):
    """The position half of `load_step`: position and attitude over dt at the current
    velocity and body rates (the attitude rotated exactly)."""
    for i in range(3):
        xl[i] += dt * xl[3 + i]
    rotate_quaternion(xl[6:10], xl[10], xl[11], xl[12], dt)


@njit(cache=True)
def lid_inverse_mass(p, R, t):
    """Inverse mass [1/kg] of the bucket at its lid centre along the unit vector t (3,) NED:
    1/m + (r x a)^T I^-1 (r x a), r = (0, 0, -h) and a = R^T t in the body frame, R (3, 3)
    the bucket's rotation (body -> NED). The implicit line's end mass."""
    a0 = R[0, 0] * t[0] + R[1, 0] * t[1] + R[2, 0] * t[2]
    a1 = R[0, 1] * t[0] + R[1, 1] * t[1] + R[2, 1] * t[2]
    h = p[P_ATTACH]
    return 1.0 / p[P_MASS] + h * h * (a1 * a1 / p[P_IXX] + a0 * a0 / p[P_IYY])


@njit(cache=True)
def lid_impulse(xl, R, force, p, dt):
    """Add to the bucket's velocity and body rates the change a force (3,) [N] NED at the lid
    makes over dt (the `load_kick` part that is linear in the lid force): dt F / m and
    dt I^-1 (r x R^T F). R (3, 3): the rotation the kick resolved the force with."""
    m = p[P_MASS]
    for i in range(3):
        xl[3 + i] += dt * force[i] / m
    h = p[P_ATTACH]
    fb0 = R[0, 0] * force[0] + R[1, 0] * force[1] + R[2, 0] * force[2]
    fb1 = R[0, 1] * force[0] + R[1, 1] * force[1] + R[2, 1] * force[2]
    xl[10] += dt * h * fb1 / p[P_IXX]
    xl[11] += dt * (-h * fb0) / p[P_IYY]
