"""The task's obstacles as inequality constraints on a plan's knots (the slung model).

At every knot k = 1 .. N (x_0 is the measured state) five points of the model keep the task's
clearance c [m] plus their radius r_j: the vehicle point (r = VEHICLE_RADIUS), the load
(r = LOAD_RADIUS) and three points of the line at 1/4, 1/2 and 3/4 of the way from the hook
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

import numpy as np

from slung_env.maneuvers.obstacles import LOAD_RADIUS, VEHICLE_RADIUS, Obstacles, Pole, Wall

LINE_FRACTIONS = (0.25, 0.5, 0.75)  # [-] line points, from the hook
OBSTACLE_CONSTRAINT_NAMES = (
    "vehicle clearance",
    "load clearance",
    *(f"line clearance at {f:g}" for f in LINE_FRACTIONS),
)
FLANK_ROUNDING = 0.25  # eps [m]: the wall profile's rounded edge (module docstring)


class ObstacleConstraints:
    """The module docstring's constraints for `obstacles` with clearance [m] >= 0."""

    names = OBSTACLE_CONSTRAINT_NAMES
    size = len(OBSTACLE_CONSTRAINT_NAMES)
    unit = "m"

    def __init__(self, obstacles: Obstacles, clearance: float, nx: int, nu: int) -> None:
        if not isinstance(obstacles, Obstacles):
            raise ValueError(f"obstacles: expected an Obstacles, got {type(obstacles).__name__}")
        if not (np.isfinite(clearance) and clearance >= 0):
            raise ValueError(f"clearance: must be a finite number >= 0 [m], got {clearance!r}")
        self.poles = Obstacles(tuple(o for o in obstacles if isinstance(o, Pole)))
        walls = [o for o in obstacles if isinstance(o, Wall)]
        # (K, 6): start (2), end (2), half thickness, height [m]
        self._walls = np.array(
            [[*w.start, *w.end, 0.5 * w.thickness, w.height] for w in walls]
        ).reshape(-1, 6)
        self.margin = np.array([VEHICLE_RADIUS, LOAD_RADIUS, 0.0, 0.0, 0.0]) + clearance
        # p_j = W_j q: (5, 3, 6), with q = [x_v, x_l]
        weights = np.array([[1.0, 0.0]] + [[0.0, 1.0]] + [[1.0 - f, f] for f in LINE_FRACTIONS])
        self._W = np.einsum("jv,ab->javb", weights, np.eye(3)).reshape(self.size, 3, 6)
        self.nx, self.nu = nx, nu

    def _point_constraints(self, points, margin) -> tuple[np.ndarray, np.ndarray]:
        """g (P,) [m] and its gradient (P, 3) at points (P, 3) with margins (P,) [m]."""
        g = np.full(len(points), -np.inf)
        grad = np.zeros((len(points), 3))
        if len(self.poles):
            g = margin - self.poles.signed_distance(points)
            grad = -self.poles.distance_gradient(points)
        for a0, a1, b0, b1, half, height in self._walls:
            a, d = np.array([a0, a1]), np.array([b0 - a0, b1 - a1])
            length2 = float(d @ d)
            t = np.zeros(len(points))
            if length2 > 0:
                t = np.clip((points[:, :2] - a) @ d / length2, 0.0, 1.0)
            r = points[:, :2] - (a + t[:, None] * d)
            s = np.hypot(r[:, 0], r[:, 1])
            u = np.divide(r, s[:, None], out=np.tile([1.0, 0.0], (len(s), 1)), where=s[:, None] > 0)
            x = (s - half - margin) / FLANK_ROUNDING
            required = height + margin + FLANK_ROUNDING * (np.log(2.0) - np.logaddexp(0.0, x))
            wall_g = required + points[:, 2]  # altitude = -z
            slope = 0.5 * (1.0 + np.tanh(0.5 * x))  # d softplus / ds, the logistic of x
            wall_grad = np.column_stack([-slope[:, None] * u, np.ones(len(s))])
            larger = wall_g > g
            g = np.where(larger, wall_g, g)
            grad[larger] = wall_grad[larger]
        return g, grad

    def _points(self, xs) -> np.ndarray:
        """(N+1, 5, 3) the points of every knot [m]."""
        return np.einsum("jab,kb->kja", self._W, xs[:, :6])

    def evaluate(self, xs, us) -> np.ndarray:
        """g : (N+1, 5) [m], knot 0's entries -1."""
        points = self._points(xs)
        margin = np.broadcast_to(self.margin, points.shape[:2])
        g, _ = self._point_constraints(points.reshape(-1, 3), margin.reshape(-1))
        g = g.reshape(points.shape[:2])
        g[0] = -1.0
        return g

    def jacobians(self, xs, us, As, Bs, knots, which) -> tuple[np.ndarray, np.ndarray]:
        """dg/dx_k : (P, nx), dg/du_k : (P, nu) (zero) of the entries (knots[i], which[i])."""
        points = np.einsum("pab,pb->pa", self._W[which], xs[knots, :6])
        _, grad = self._point_constraints(points, self.margin[which])
        gx = np.zeros((len(knots), self.nx))
        gx[:, :6] = np.einsum("pa,pab->pb", grad, self._W[which])
        gx[knots == 0] = 0.0
        return gx, np.zeros((len(knots), self.nu))
