"""The flight controller's command limits as inequality constraints on a plan's knots.

The guidance flies the plan's first knot: the attachment point's velocity v_0 and the mean
acceleration of the first interval, (v_1 - v_0) / dt (planners.guidance). So the plan respects
the command limits (slung_env.sim.command_limits) when, at every knot, in units of the limit
(dimensionless, <= 0 when satisfied):

    g_speed,k = |v_k|^2 / s^2 - 1                          k = 1 .. N (v_0 is the measured state)
    g_horizontal,k = |a_k,NE|^2 / a_h^2 - 1                 k = 0 .. N-1
    g_vertical,k = a_k,D^2 / a_v^2 - 1                     k = 0 .. N-1
    a_k = (v_{k+1} - v_k) / dt,  v_k = the model's velocity map of x_k (its vehicle part)

A set evaluates a window of knots (planners.problem's `Constraints`); `entries` picks the
ones a model has, so a problem gives knot 0 the accelerations and knots 1 .. N all three, of
which knot N has the speed only (`command_limit_sets`). A window's last knot has no next one: its
accelerations are -1, never active. The acceleration couples knots k and k+1; through the
dynamics x_{k+1} = f(x_k, u_k) its Jacobians are da_k/dx_k = (J_{k+1} A_k - J_k) / dt and
da_k/du_k = J_{k+1} B_k / dt, with J the velocity map's Jacobian and A_k, B_k the model's
linearization at the knot.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners._validation import positive

CONSTRAINT_NAMES = ("speed", "horizontal_acceleration", "vertical_acceleration")


class CommandLimitConstraints:
    """The module docstring's constraints for a slung-load model (vehicle point first).

    Parameters
    ----------
    model : Discretization
        Supplies dt [s], nx, nu and `velocity_trajectory`.
    speed, horizontal_acceleration, vertical_acceleration : float, > 0
        The limits [m/s, m/s^2, m/s^2]; speed may be (K+1,), one for each row of the window
        the set is evaluated on (`reachable_speed_limits`).
    velocity_input : (nu,)
        The input the velocity map is evaluated with, as the cost's (the trim force) [N].
    entries : the names of the constraints this set has, a subset of CONSTRAINT_NAMES
    """

    def __init__(
        self,
        model,
        speed,
        horizontal_acceleration,
        vertical_acceleration,
        velocity_input,
        entries: tuple[str, ...] = CONSTRAINT_NAMES,
    ) -> None:
        unknown = [e for e in entries if e not in CONSTRAINT_NAMES]
        if unknown or not entries:
            raise ValueError(f"entries: must be some of {CONSTRAINT_NAMES}, got {entries!r}")
        self.names = tuple(e for e in CONSTRAINT_NAMES if e in entries)  # the canonical order
        self._columns = np.array([CONSTRAINT_NAMES.index(e) for e in self.names])
        self.units = ("of the squared limit",) * len(self.names)
        self.size = len(self.names)
        self.model = model
        speeds = np.atleast_1d(np.asarray(speed, dtype=np.float64))
        if speeds.ndim != 1 or not np.all(np.isfinite(speeds) & (speeds > 0)):
            raise ValueError(f"speed: must be a finite number > 0 or (K+1,) of them, got {speed!r}")
        self.speeds = speeds
        self.accelerations = np.array(
            [
                positive("horizontal_acceleration", horizontal_acceleration),
                positive("vertical_acceleration", vertical_acceleration),
            ]
        )
        self.velocity_input = np.asarray(velocity_input, dtype=np.float64)

    def _speeds_squared(self, rows: int) -> np.ndarray:
        if self.speeds.size == 1:
            return np.full(rows, self.speeds[0] ** 2)
        if self.speeds.size != rows:
            raise ValueError(
                f"speed: {self.speeds.size} limits for a window of {rows} knots (one a row)"
            )
        return self.speeds**2

    def evaluate(self, xs, us) -> np.ndarray:
        """g : (K+1, m) of the window xs : (K+1, nx), us : (K, nu)."""
        vs, _ = self.model.velocity_trajectory(xs, self.velocity_input, jacobian=False)
        g = np.empty((vs.shape[0], len(CONSTRAINT_NAMES)))
        _limit_values(vs, self.model.dt, self._speeds_squared(vs.shape[0]), self.accelerations, g)
        return g if self.size == len(CONSTRAINT_NAMES) else g[:, self._columns]

    def jacobians(self, xs, us, As, Bs, knots, which) -> tuple[np.ndarray, np.ndarray]:
        """dg/dx_k : (P, nx) and dg/du_k : (P, nu) of the window's entries (knots[i],
        which[i]), with its linearization As : (K, nx, nx), Bs : (K, nx, nu) (module
        docstring)."""
        which = self._columns[which]
        vs, J = self.model.velocity_trajectory(xs, self.velocity_input, jacobian=True)
        v, Jv, dt = vs[:, :3], J[:, :3, :], self.model.dt
        s2, (h2, z2) = self._speeds_squared(vs.shape[0]), self.accelerations**2
        gx = np.zeros((len(knots), Jv.shape[2]))
        gu = np.zeros((len(knots), Bs.shape[2]))
        n = Bs.shape[0]
        speed = which == 0
        k = knots[speed]
        gx[speed] = 2.0 * np.einsum("pi,pia->pa", v[k], Jv[k]) / s2[k, None]
        acc = (which != 0) & (knots < n)  # the window's last knot has no acceleration
        k = knots[acc]
        a = (v[k + 1] - v[k]) / dt  # (P, 3)
        ax = (np.einsum("pib,pba->pia", Jv[k + 1], As[k]) - Jv[k]) / dt  # (P, 3, nx)
        au = np.einsum("pib,pbj->pij", Jv[k + 1], Bs[k]) / dt  # (P, 3, nu)
        # d|a_NE|^2 / h^2 (horizontal) or d a_D^2 / v^2 (vertical): weights on a's rows
        rows = np.where(
            (which[acc] == 1)[:, None],
            np.column_stack([a[:, 0], a[:, 1], np.zeros(len(k))]) * (2.0 / h2),
            np.column_stack([np.zeros(len(k)), np.zeros(len(k)), a[:, 2]]) * (2.0 / z2),
        )
        gx[acc] = np.einsum("pi,pia->pa", rows, ax)
        gu[acc] = np.einsum("pi,pij->pj", rows, au)
        return gx, gu


@njit(cache=True)
def _limit_values(vs, dt, s2, accelerations, g):
    """g (K+1, 3) of the module docstring from the velocities vs (K+1, nq) [m/s], with the
    squared speed limit s2 (K+1,) of each row and the acceleration limits (2,) [m/s^2]."""
    n = vs.shape[0] - 1
    h2, z2 = accelerations[0] ** 2, accelerations[1] ** 2
    g[n, 1] = -1.0
    g[n, 2] = -1.0
    for k in range(n + 1):
        g[k, 0] = (vs[k, 0] ** 2 + vs[k, 1] ** 2 + vs[k, 2] ** 2) / s2[k] - 1.0
        if k < n:
            ax = (vs[k + 1, 0] - vs[k, 0]) / dt
            ay = (vs[k + 1, 1] - vs[k, 1]) / dt
            az = (vs[k + 1, 2] - vs[k, 2]) / dt
            g[k, 1] = (ax * ax + ay * ay) / h2 - 1.0
            g[k, 2] = az * az / z2 - 1.0


def reachable_speed_limits(speed, horizontal_acceleration, vertical_acceleration, dt, v0, n):
    """(n,) speed limits [m/s] of knots 1 .. n from a measured speed v0 [m/s]: the limit, or
    what the vehicle can slow to by then at the smaller acceleration limit, max(s, v0 - k dt a),
    if it flies faster (its flight controller overshoots a commanded speed). Without this the
    speed at knot 1 and the acceleration at knot 0 cannot both hold, and the violation the
    least-violating plan keeps may land on the command's acceleration, which the flight
    controller cuts."""
    slowest = min(horizontal_acceleration, vertical_acceleration)
    return np.maximum(speed, v0 - dt * slowest * np.arange(1, n + 1))


def command_limit_sets(
    model, speed, horizontal_acceleration, vertical_acceleration, velocity_input, v0=None, n=None
):
    """(knot 0's, knots 1 .. N-1's, knot N's) sets (arguments as CommandLimitConstraints): the
    accelerations; all three; the same set as knots 1 .. N-1's, whose accelerations at the last
    knot are -1 (no next knot), so that knot has the speed only, in one window with the others.
    With the measured speed v0 [m/s] and the horizon n, the speed limits of knots 1 .. n are
    `reachable_speed_limits`.
    """
    accelerations = (horizontal_acceleration, vertical_acceleration)
    first = CommandLimitConstraints(model, speed, *accelerations, velocity_input,
                                    entries=CONSTRAINT_NAMES[1:])  # fmt: skip
    if v0 is not None:
        speed = reachable_speed_limits(speed, *accelerations, model.dt, v0, n)
    every = CommandLimitConstraints(model, speed, *accelerations, velocity_input)
    return first, every, every
