"""The flexible line: a lumped-mass chain of the 46 ft braided nylon line (Sec. 4).

The line of unstretched length L is cut into n segments of length l0 = L / n joined at n - 1
internal nodes. Each segment is an axial spring-damper acting only in tension (the line can go
slack): with stretch e = |d| - l0 and stretch rate edot,

    T = max(0, k e + c edot) if e > 0 else 0,   k = n EA / L,   c = n c_line,

so that the whole line has stiffness EA / L and damping c_line = 2 zeta sqrt(EA / L * m_load)
(zeta is the damping ratio of the load's bounce mode on the line). Each internal node carries
a segment's mass rho l0; the two half segments at the ends go to the hook (their weight is
added to the force on the vehicle) and to the load. Each segment feels cross-flow drag
1/2 rho_air C_D D l0 |v_n| v_n on its normal relative velocity, half at each end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from slung_env._validation import require_fields
from slung_env.units import FT

AIR_DENSITY = 1.225  # [kg/m^3] ISA sea level


@dataclass(frozen=True)
class CableParams:
    """The line and its discretization."""

    length: float = 46.0 * FT  # L [m] = 14.02; Sec. 4
    segments: int = 5  # n; E: 471x real time, 2.6 cm from a 40-segment line (README study)
    linear_density: float = 0.025  # rho [kg/m]; E: 1/4 in braided nylon, PARAMETERS.md
    axial_stiffness: float = 30e3  # EA [N]; E: 10-50 kN at bucket loads, PARAMETERS.md
    damping_ratio: float = 0.05  # zeta of the bounce mode; E: 0.02-0.1, PARAMETERS.md
    diameter: float = 0.0064  # D [m]; 1/4 in line
    drag_coefficient: float = 1.2  # C_D cross-flow; F: long cylinder at Re ~ 1e3-1e5

    def __post_init__(self) -> None:
        require_fields(
            self,
            positive=("length", "linear_density", "axial_stiffness", "diameter"),
            nonnegative=("damping_ratio", "drag_coefficient"),
        )
        if not (isinstance(self.segments, int | np.integer) and 1 <= self.segments <= 200):
            raise ValueError(f"segments: must be an integer in [1, 200], got {self.segments!r}")

    @property
    def segment_length(self) -> float:
        """l0 [m]."""
        return self.length / self.segments

    @property
    def node_mass(self) -> float:
        """Mass of an internal node, one segment's worth [kg]."""
        return self.linear_density * self.segment_length

    @property
    def mass(self) -> float:
        """Mass of the whole line [kg]."""
        return self.linear_density * self.length

    def segment_stiffness(self) -> float:
        """k = n EA / L [N/m]."""
        return self.axial_stiffness / self.segment_length

    def segment_damping(self, load_mass: float) -> float:
        """c = n 2 zeta sqrt(EA / L m_load) [N s/m]."""
        line = 2.0 * self.damping_ratio * np.sqrt(self.axial_stiffness / self.length * load_mass)
        return self.segments * line

    def stable_time_step(self, load_mass: float) -> float:
        """The explicit step limit of the chain's fastest mode [s].

        For x'' = -w^2 x - 2 zeta w x', semi-implicit Euler is stable for
        dt < 2 (sqrt(1 + zeta^2) - zeta) / w. The fastest axial mode of a chain of internal
        nodes of mass m_node alternates node by node: its stiffness is 4 k and its damping
        4 c, so w = 2 sqrt(k / m_node) and 2 zeta w = 4 c / m_node. The dampers, sized for the
        load's bounce mode, overdamp the light nodes and shorten the limit several times.
        """
        if self.segments == 1:
            return np.inf
        omega = 2.0 * np.sqrt(self.segment_stiffness() / self.node_mass)
        zeta = 2.0 * self.segment_damping(load_mass) / (self.node_mass * omega)
        return float(2.0 * (np.sqrt(1.0 + zeta * zeta) - zeta) / omega)


@njit(cache=True, fastmath=False)
def chain_forces(px, pv, wind, l0, k, c, drag_factor, forces, tensions):
    """Forces on the chain points and the segment tensions.

    px, pv : (n+1, 3) positions and velocities of the points: hook, internal nodes, load
    attachment. wind : (3,) [m/s]. drag_factor = 1/2 rho_air C_D D l0 [kg/m]. Writes
    forces : (n+1, 3) [N] (elastic, damping and drag; no gravity) and tensions : (n,) [N].
    """
    n = px.shape[0] - 1
    forces[:, :] = 0.0
    for s in range(n):
        d0 = px[s + 1, 0] - px[s, 0]
        d1 = px[s + 1, 1] - px[s, 1]
        d2 = px[s + 1, 2] - px[s, 2]
        length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        w0 = pv[s + 1, 0] - pv[s, 0]
        w1 = pv[s + 1, 1] - pv[s, 1]
        w2 = pv[s + 1, 2] - pv[s, 2]
        tension = 0.0
        if length > l0:
            rate = (d0 * w0 + d1 * w1 + d2 * w2) / length
            tension = k * (length - l0) + c * rate
            if tension < 0.0:
                tension = 0.0
        tensions[s] = tension
        if length > 0.0:
            t0, t1, t2 = d0 / length, d1 / length, d2 / length
        else:
            t0, t1, t2 = 0.0, 0.0, 1.0
        forces[s, 0] += tension * t0
        forces[s, 1] += tension * t1
        forces[s, 2] += tension * t2
        forces[s + 1, 0] -= tension * t0
        forces[s + 1, 1] -= tension * t1
        forces[s + 1, 2] -= tension * t2
        if drag_factor > 0.0:
            # cross-flow drag on the segment's normal relative velocity, half at each end
            r0 = 0.5 * (pv[s, 0] + pv[s + 1, 0]) - wind[0]
            r1 = 0.5 * (pv[s, 1] + pv[s + 1, 1]) - wind[1]
            r2 = 0.5 * (pv[s, 2] + pv[s + 1, 2]) - wind[2]
            along = r0 * t0 + r1 * t1 + r2 * t2
            n0, n1, n2 = r0 - along * t0, r1 - along * t1, r2 - along * t2
            speed = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            f = -0.5 * drag_factor * speed
            forces[s, 0] += f * n0
            forces[s, 1] += f * n1
            forces[s, 2] += f * n2
            forces[s + 1, 0] += f * n0
            forces[s + 1, 1] += f * n1
            forces[s + 1, 2] += f * n2
