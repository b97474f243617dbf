"""The task's obstacles as inequality constraints on a plan's knots (the slung model).

At every knot of its window (a problem gives them to knots 1 .. N: x_0 is the measured state)
five points of the model keep the task's clearance c [m] plus their radius r_j: the vehicle
point (r = VEHICLE_RADIUS plus VEHICLE_ALLOWANCE, for what the plan does not model of where the
vehicle flies), the load (r = LOAD_RADIUS plus `load_allowance`, 0 by default, for the load
model's error) and three points of the line at 1/4, 1/2 and 3/4 of the way from the hook
(r = 0). Each constraint is in metres, <= 0 when held, the larger of

- poles (flown around): g = r_j + c - d(p), d the exact signed distance to the nearest pole;
- walls (flown over): g = A(s) - alt(p), the altitude the point must have at a horizontal
  distance s from the wall's ground segment,

      A(s) = h + m + eps ln 2 - softplus_eps(s - w/2 - m),   m = r_j + c,

  the wall's top raised by the margin over its footprint widened by the margin, falling at 45
  degrees beyond it (softplus_eps(x) = eps ln(1 + e^(x / eps)), eps = 0.25 m, rounds the edge
  and lifts it by eps ln 2 to stay above the exact margin there).

Why walls are not signed distances for the planner: a plan that meets a wall's vertical face
is pushed straight back, and the receding horizon parks the load in front of the wall until
it jumps over in one infeasible cycle (seen on `waypoint_ridge`). On the flank a plan pulled
forward by the reference slides up. Between the line's points (3.5 m apart on the 14 m line)
the straight line can pass closer to an edge than they do: the plan keeps the points clear,
the environment checks the whole line. The points are linear in the configuration, so
dg/dq = grad g(p)' dp/dq, and g does not depend on u.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slung_env.maneuvers.obstacles import (
    LOAD_RADIUS,
    VEHICLE_RADIUS,
    Obstacles,
    Pole,
    prism_distance,
)

LINE_FRACTIONS = (0.25, 0.5, 0.75)  # [-] line points, from the hook
OBSTACLE_CONSTRAINT_NAMES = (
    "vehicle clearance",
    "load clearance",
    *(f"line clearance at {f:g}" for f in LINE_FRACTIONS),
)
FLANK_ROUNDING = 0.25  # eps [m]: the wall profile's rounded edge (module docstring)
# [m] added to the vehicle point's radius: 3 sigma of the navigation's horizontal position
# error (0.1 m an axis, a 30 s Gauss-Markov process: constant over a pole's pass) plus the
# flight controller's 0.11 m shortfall while braking at a pole (true state), over the 0.9 m
# of world clearance each planned metre buys; tuned on training seeds 0-5 of the slalom
# (world minimum 0.63-0.97 m without, 1.11-1.38 m with it, camera sensing)
VEHICLE_ALLOWANCE = 0.45


class ObstacleConstraints:
    """The module docstring's constraints for `obstacles` with clearance [m] >= 0; the load's
    radius is widened by load_allowance [m] >= 0 (0 by default: `RecedingHorizonGuidance`)."""

    names = OBSTACLE_CONSTRAINT_NAMES
    size = len(OBSTACLE_CONSTRAINT_NAMES)
    units = ("m",) * len(OBSTACLE_CONSTRAINT_NAMES)

    def __init__(
        self, obstacles: Obstacles, clearance: float, nx: int, nu: int, load_allowance: float = 0.0
    ) -> None:
        if not isinstance(obstacles, Obstacles):
            raise ValueError(f"obstacles: expected an Obstacles, got {type(obstacles).__name__}")
        if not (np.isfinite(clearance) and clearance >= 0):
            raise ValueError(f"clearance: must be a finite number >= 0 [m], got {clearance!r}")
        if not (np.isfinite(load_allowance) and load_allowance >= 0):
            raise ValueError(
                f"load_allowance: must be a finite number >= 0 [m], got {load_allowance!r}"
            )
        self.obstacles = obstacles
        table = obstacles.table
        poles = np.array([isinstance(o, Pole) for o in obstacles], dtype=bool)
        self._poles = np.ascontiguousarray(table[poles]).reshape(-1, 6)
        # (K, 6): start (2), end (2), half thickness, height [m] (the table's row)
        self._walls = np.ascontiguousarray(table[~poles]).reshape(-1, 6)
        vehicle = VEHICLE_RADIUS + VEHICLE_ALLOWANCE
        load = LOAD_RADIUS + load_allowance
        self.margin = np.array([vehicle, load, 0.0, 0.0, 0.0]) + clearance
        # p_j = w_j,v x_v + w_j,l x_l: the vehicle point, the load, the line's points
        self._weights = np.array([[1.0, 0.0], [0.0, 1.0]] + [[1.0 - f, f] for f in LINE_FRACTIONS])
        self.nx, self.nu = nx, nu

    def evaluate(self, xs, us) -> np.ndarray:
        """g : (K+1, 5) [m] of the window xs : (K+1, nx)."""
        g = np.empty((xs.shape[0], self.size))
        _values(np.ascontiguousarray(xs[:, :6]), self._weights, self.margin, self._poles,
                self._walls, FLANK_ROUNDING, g)  # fmt: skip
        return g

    def jacobians(self, xs, us, As, Bs, knots, which) -> tuple[np.ndarray, np.ndarray]:
        """dg/dx_k : (P, nx), dg/du_k : (P, nu) (zero) of the entries (knots[i], which[i])."""
        gx = np.zeros((len(knots), self.nx))
        _gradients(np.ascontiguousarray(xs[:, :6]), np.asarray(knots, np.int64),
                   np.asarray(which, np.int64), self._weights, self.margin, self._poles,
                   self._walls, FLANK_ROUNDING, gx)  # fmt: skip
        return gx, np.zeros((len(knots), self.nu))


@njit(cache=True)
def _point(px, py, pz, margin, poles, walls, eps):
    """(g [m], dg/dp (3)) at one point with its margin [m] (module docstring)."""
    g, gx, gy, gz = -np.inf, 0.0, 0.0, 0.0
    for i in range(poles.shape[0]):
        d, dx, dy, dz = prism_distance(px, py, pz, poles[i])
        if margin - d > g:
            g, gx, gy, gz = margin - d, -dx, -dy, -dz
    for i in range(walls.shape[0]):
        a0, a1, b0, b1, half, height = walls[i]
        d0, d1 = b0 - a0, b1 - a1
        length2 = d0 * d0 + d1 * d1
        t = 0.0
        if length2 > 0.0:
            t = min(max(((px - a0) * d0 + (py - a1) * d1) / length2, 0.0), 1.0)
        r0, r1 = px - (a0 + t * d0), py - (a1 + t * d1)
        s = math.hypot(r0, r1)
        u0, u1 = (r0 / s, r1 / s) if s > 0.0 else (1.0, 0.0)
        x = (s - half - margin) / eps
        softplus = x + math.log1p(math.exp(-x)) if x > 0.0 else math.log1p(math.exp(x))
        value = height + margin + eps * (math.log(2.0) - softplus) + pz  # altitude = -z
        if value > g:
            slope = 1.0 / (1.0 + math.exp(-x))  # d softplus / dx
            g, gx, gy, gz = value, -slope * u0, -slope * u1, 1.0
    return g, gx, gy, gz


@njit(cache=True)
def _at(q, k, j, weights, margins, poles, walls, eps):
    """`_point` at point j of knot k: p_j = w_j,v x_v + w_j,l x_l of q (N+1, 6)."""
    wv, wl = weights[j, 0], weights[j, 1]
    return _point(
        wv * q[k, 0] + wl * q[k, 3],
        wv * q[k, 1] + wl * q[k, 4],
        wv * q[k, 2] + wl * q[k, 5],
        margins[j],
        poles,
        walls,
        eps,
    )


@njit(cache=True)
def _values(q, weights, margins, poles, walls, eps, g):
    """g (N+1, 5) of the configurations q (N+1, 6); weights (5, 2) of [x_v, x_l]."""
    for k in range(q.shape[0]):
        for j in range(weights.shape[0]):
            g[k, j] = _at(q, k, j, weights, margins, poles, walls, eps)[0]


@njit(cache=True)
def _gradients(q, knots, which, weights, margins, poles, walls, eps, gx):
    """gx (P, nx): dg/dq of the entries (knots[i], which[i]) in its first 6 columns."""
    for i in range(knots.shape[0]):
        k, j = knots[i], which[i]
        _, dx, dy, dz = _at(q, k, j, weights, margins, poles, walls, eps)
        wv, wl = weights[j, 0], weights[j, 1]
        for a, d in enumerate((dx, dy, dz)):
            gx[i, a] = wv * d
            gx[i, 3 + a] = wl * d
