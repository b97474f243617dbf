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

Two ways to integrate the axial spring-damper (`WorldParams.line_integrator`, world.py):

- explicit (`chain_forces`): the tensions from the state at the start of the step. Stable
  only below `stable_time_step`, which the dampers (sized for the load, acting on light
  nodes) make short: 0.72 ms for 5 segments, 0.05 ms for 20.
- implicit (`tension_system`, `solve_tensions`): the tensions that act over a step depend on
  the velocities at its end, linearized along each segment's direction t_s (frozen over the
  step). With g_s = t_s . (v_{s+1} - v_s) the stretch rate at the end of the step,

      T_s = max(0, k (e_s + lead g_s) + c g_s),

  e_s [m] and lead [s] as the caller's scheme takes the stretch (world.py: averaged over the
  step, e_s from the midpoint, lead = theta dt / 2). The end velocities v = v* - dt W J^T T
  (v*: the free velocities, without tensions; J: the stretch-rate Jacobian, (J v)_s = g_s;
  W: the points' inverse masses, the end bodies' with their rotation) make it a linear
  complementarity problem in T with the tridiagonal symmetric positive definite matrix
  M = I + (c + k lead) dt J W J^T: one O(n) solve, a pass or two of an active set for the
  slack segments. Unconditionally stable for the axial modes; what is left explicit (the
  sideways pull of a tension on a turning segment) is slow: `transverse_time_step`.

  Slack: T = max(0, .) (tension only) makes the problem a complementarity one, with one
  solution since M is positive definite. It lets a segment pull once its stretch projected
  c / k + lead ahead is positive, where the explicit law waits for e > 0 (a gate that
  would make the implicit problem discontinuous, without a solution when a segment
  snaps taut inside a step): the tension can rise up to c / k + dt (4.2 ms + the step)
  before the explicit law's onset, about the step's own resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from slung_env._validation import require_fields
from slung_env.units import FT

AIR_DENSITY = 1.225  # [kg/m^3] ISA sea level
# [m] the line lengths the model is meant for. The benchmark's line is 46 ft = 14.02 m and
# helicopter sling lines run from a few metres (short slings) to 60-75 m (long lines); 100 m
# caps that. Below 1 m the model leaves its regime: the bucket (0.25 m tall) is no longer
# small against the line, and the lumped chain's short stiff segments make the explicit step
# collapse as l0^(3/2): 851 steps per 10 ms for a 5-segment 1 m line, 26 746 at 0.1 m and
# 8e11 at 1e-6 m, a World.step that never returns.
CABLE_LENGTH_RANGE = (1.0, 100.0)


@dataclass(frozen=True)
class CableParams:
    """The line and its discretization."""

    length: float = 46.0 * FT  # L [m] = 14.02; Sec. 4; within CABLE_LENGTH_RANGE (why there)
    # n; E: the kicked hover's load 1.6 cm (explicit) or 1.9 cm (implicit, 5 ms) from a
    # 40-segment line's, at 400x or 940x real time (docs/world.md, `slung-eval bench world`)
    segments: int = 5
    # rho [kg/m]; E: 1/4 in braided nylon (docs/parameters.md#line, the density row)
    linear_density: float = 0.025
    # EA [N]; E: 10-50 kN at bucket loads, from UFC 4-159-03 Table 6-8 (docs/parameters.md#line)
    axial_stiffness: float = 30e3
    damping_ratio: float = 0.05  # zeta of the bounce mode; E: 0.02-0.1, docs/parameters.md#line
    diameter: float = 0.0064  # D [m]; 1/4 in line
    drag_coefficient: float = 1.2  # C_D cross-flow; F: long cylinder at Re ~ 1e3-1e5

    def __post_init__(self) -> None:
        low, high = CABLE_LENGTH_RANGE
        try:
            inside = bool(low <= self.length <= high)
        except TypeError:
            inside = False
        if not inside:
            raise ValueError(
                f"length: must lie in [{low}, {high}] m (the sling lines the model is for; the "
                f"benchmark's is 14.02 m), got {self.length!r}"
            )
        require_fields(
            self,
            positive=("linear_density", "axial_stiffness", "diameter"),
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

    def transverse_time_step(self, tension: float) -> float:
        """The step limit [s] of what the implicit integrator leaves explicit: the chain's
        fastest sideways mode at a uniform `tension` [N].

        A taut segment resists a sideways offset with T / l0; the fastest mode alternates
        node by node, w = 2 sqrt(T / (m_node l0)), and the half-step (position Verlet)
        scheme is stable for dt < 2 / w: 69 ms for 5 segments under the weight of the
        bucket and the line, 8.7 ms for 40.
        """
        if self.segments == 1 or tension <= 0.0:
            return np.inf
        omega = 2.0 * np.sqrt(tension / (self.node_mass * self.segment_length))
        return float(2.0 / omega)


@njit(cache=True, fastmath=False)
def segment_drag(pv, s, t0, t1, t2, wind, drag_factor, forces):
    """Add segment s's cross-flow drag, 1/2 rho C_D D l0 |v_n| v_n on its normal relative
    velocity (unit direction t), half to each end: forces (n+1, 3) [N]."""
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
            segment_drag(pv, s, t0, t1, t2, wind, drag_factor, forces)


@njit(cache=True, fastmath=False)
def line_geometry_and_drag(px, pv, wind, l0, drag_factor, forces, tangents, stretch):
    """The explicit part of the line for the implicit integrator: geometry and drag.

    px, pv : (n+1, 3) points (hook, internal nodes, lid) [m], [m/s]. wind : (3,) [m/s].
    Writes forces : (n+1, 3) [N] the cross-flow drag only (as `chain_forces`, no tension),
    tangents : (n, 3) each segment's unit vector from point s to s+1 ((0, 0, 1) if it has no
    length) and stretch : (n,) e_s = |d_s| - l0 [m] (negative when slack).
    """
    n = px.shape[0] - 1
    forces[:, :] = 0.0
    for s in range(n):
        d0 = px[s + 1, 0] - px[s, 0]
        d1 = px[s + 1, 1] - px[s, 1]
        d2 = px[s + 1, 2] - px[s, 2]
        length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        stretch[s] = length - l0
        if length > 0.0:
            t0, t1, t2 = d0 / length, d1 / length, d2 / length
        else:
            t0, t1, t2 = 0.0, 0.0, 1.0
        tangents[s, 0] = t0
        tangents[s, 1] = t1
        tangents[s, 2] = t2
        if drag_factor > 0.0:
            segment_drag(pv, s, t0, t1, t2, wind, drag_factor, forces)


@njit(cache=True)
def tension_system(tangents, stretch, free_rates, w_hook, w_lid, w_node, k, c, lead, dt, work):
    """The tridiagonal system M T = b of the implicit tensions (module docstring).

    The taut law T_s = k (e_s + lead g_s) + c g_s, with g_s = t_s . (v_{s+1} - v_s) the
    segment's stretch rate at the end of the step, and the end velocities
    v = v* - dt W J^T T (the free velocities v* less the tensions' impulses), gives
    (I + (c + k lead) dt A) T = k e + (c + k lead) g*, A = J W J^T.

    tangents : (n, 3) unit segment vectors t_s (frozen over the step); stretch : (n,) e [m];
    free_rates : (n,) g*_s = t_s . (v*_{s+1} - v*_s) [m/s]; w_hook, w_lid : the end bodies'
    inverse masses along t_0 and t_{n-1} [1/kg] (0 for a held hook); w_node = 1 / m_node
    [1/kg]; lead [s]: how far ahead the stretch is taken; dt [s]. Writes work[:, 0] the
    diagonal of M, work[:n-1, 1] its super-diagonal (M is symmetric), work[:, 2] b [N].
    """
    n = tangents.shape[0]
    beta = c + k * lead
    h = beta * dt
    for s in range(n):
        w_left = w_hook if s == 0 else w_node
        w_right = w_lid if s == n - 1 else w_node
        work[s, 0] = 1.0 + h * (w_left + w_right)
        work[s, 2] = k * stretch[s] + beta * free_rates[s]
        if s < n - 1:
            dot = (
                tangents[s, 0] * tangents[s + 1, 0]
                + tangents[s, 1] * tangents[s + 1, 1]
                + tangents[s, 2] * tangents[s + 1, 2]
            )
            work[s, 1] = -h * w_node * dot
        else:
            work[s, 1] = 0.0


@njit(cache=True)
def _solve_active(work, active, tensions):
    """Thomas solve of M restricted to the active rows (T_s = 0 on the others), in place.

    Uses work[:, 0:3] (diagonal, super-diagonal, rhs) and work[:, 3:5] as scratch.
    """
    n = work.shape[0]
    for i in range(n):
        diag = work[i, 0] if active[i] else 1.0
        rhs = work[i, 2] if active[i] else 0.0
        sub = 0.0
        if i > 0 and active[i] and active[i - 1]:
            sub = work[i - 1, 1]
        sup = 0.0
        if i < n - 1 and active[i] and active[i + 1]:
            sup = work[i, 1]
        if i > 0:
            m = diag - sub * work[i - 1, 3]
            work[i, 4] = (rhs - sub * work[i - 1, 4]) / m
        else:
            m = diag
            work[i, 4] = rhs / m
        work[i, 3] = sup / m
    tensions[n - 1] = work[n - 1, 4]
    for i in range(n - 2, -1, -1):
        tensions[i] = work[i, 4] - work[i, 3] * tensions[i + 1]


@njit(cache=True)
def solve_tensions(work, tensions, active, max_iterations):
    """The tension-only LCP: T >= 0, y = M T - b >= 0, T . y = 0, for the system in
    `work` (from `tension_system`). M is symmetric positive definite (a P-matrix), so the
    solution is unique.

    Active set: start from the segments with b_s > 0, flip every violator at once for the
    first n passes, then one at a time, the lowest index first (Murty's rule, finite on a
    P-matrix). Writes tensions : (n,) [N]; active : (n,) bool scratch. Returns the number of
    passes, or -1 if `max_iterations` ran out (then the negative tensions are clamped to 0).
    """
    n = work.shape[0]
    scale = 0.0
    for s in range(n):
        active[s] = work[s, 2] > 0.0
        scale = max(scale, abs(work[s, 2]))
    tol = 1e-12 * (1.0 + scale)  # round-off: a tie at 0 must not flip back and forth
    for it in range(max_iterations):
        _solve_active(work, active, tensions)
        first = -1
        flipped = False
        for s in range(n):
            if active[s]:
                violated = tensions[s] < -tol
            else:
                y = work[s, 0] * tensions[s] - work[s, 2]  # tensions[s] == 0 here
                if s > 0:
                    y += work[s - 1, 1] * tensions[s - 1]
                if s < n - 1:
                    y += work[s, 1] * tensions[s + 1]
                violated = y < -tol
            if violated:
                if it < n:
                    active[s] = not active[s]
                    flipped = True
                elif first < 0:
                    first = s
        if first >= 0:
            active[first] = not active[first]
            flipped = True
        if not flipped:
            return it + 1
    for s in range(n):
        if tensions[s] < 0.0:
            tensions[s] = 0.0
    return -1
