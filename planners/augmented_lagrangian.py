"""Inequality constraints on a plan's knots by the augmented Lagrangian, around the DDP.

For constraints g_k(x_k, u_k) <= 0 with multipliers
lambda >= 0 and a penalty rho > 0, the DDP minimizes the cost plus, per entry,

    phi(g) = ((max(0, lambda + rho g))^2 - lambda^2) / (2 rho)

(the Powell-Hestenes-Rockafellar form; Nocedal and Wright, Sec. 17.4; ALTRO, Howell et al.
2019, uses the same outer loop). Its gradient is nu grad g with nu = max(0, lambda + rho g), its
Gauss-Newton Hessian rho grad g grad g' where nu > 0. After each DDP solve the multipliers take
lambda <- max(0, lambda + rho g) and, while a violation is above its tolerance, the next solve
starts from them; the penalty grows by `penalty_factor` when a solve has not cut the violation
to `progress` of the previous one; up to `max_outer` solves. The tolerance is `tolerance` on
the first `near_knots` knots and `far_tolerance` beyond: a receding horizon flies the near
knots and plans the far ones again every cycle (the guidance holds its first 2 s to 1 mm). An
inner solve that starts with its penalty active also stops once the DDP's expected decrease is
below `inner_decrease` of its cost (ALTRO's looser intermediate tolerance); one that starts
inactive keeps the DDP's own rule.

Inactive constraints (g < 0, lambda = 0) add exact zeros: a plan that never reaches its
limits is bit-identical to the unconstrained one. A receding-horizon planner carries the
multipliers from one cycle to the next (shifted like the controls), so the outer loop rarely
needs more than one or two solves per cycle; the penalty starts afresh (a large one carried
on conditions Q_uu badly).

The constraints are a planners.problem.ShootingProblem's, its models' sets (their protocol is
there): `problem.constraints(xs, us)` -> g (N+1, m), -1 where a knot's model has none, and
`problem.constraint_jacobians` for the active entries only, usually a few of the (N+1) m.
The DDP solves a `PenalizedProblem`: the problem with phi added to its cost.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planners.ddp import DDP, DDPResult, DDPSettings
from planners.problem import CostDerivatives, ShootingProblem


@dataclass(frozen=True)
class ALSettings:
    """Outer-loop settings; the constraints are dimensionless (in units of their limits)."""

    max_outer: int = 8  # DDP solves per call at most
    # [cost units] initial rho: a 1 % violation then costs rho / 2 1e-4 = 0.05 before the
    # multiplier grows; eq. 67 costs of a cycle are 1e2-1e4
    penalty_initial: float = 1e3
    penalty_factor: float = 10.0  # rho *= this after a solve that leaves a violation ...
    progress: float = 0.25  # ... above this fraction of the previous solve's (the usual rule)
    # rho stops growing here: beyond, Q_uu is conditioned so badly that the plans break
    # (1e8 flew 264 cut commands on the slalom, 1e5 none)
    penalty_max: float = 1e5
    tolerance: float = 1e-3  # largest violation [-] accepted as feasible (relative to a limit)
    near_knots: int | None = None  # knots 0 .. near_knots-1 held to `tolerance` (None: all)
    # [-] the rest's: re-planned every cycle before they are flown (planners.guidance)
    far_tolerance: float = 3e-2
    # [-] an inner solve that starts with its penalty active stops also when the expected
    # decrease is below this fraction of its cost (DDPSettings.relative_decrease; ALTRO's
    # looser intermediate cost tolerance): on the slalom the DDP's steps past the first one or
    # two shrink about 2x an iteration at 1e-6-1e-4 of the cost; cutting them flies the
    # slalom (guidance model) for 0.08 % more closed-loop cost, the same clearance, in 0.7x
    # the median cycle (1e-5: 0.92x)
    inner_decrease: float = 1e-4

    def __post_init__(self) -> None:
        if not (isinstance(self.max_outer, int | np.integer) and self.max_outer >= 1):
            raise ValueError(f"max_outer: must be an integer >= 1, got {self.max_outer!r}")
        if self.near_knots is not None and not (
            isinstance(self.near_knots, int | np.integer) and self.near_knots >= 1
        ):
            raise ValueError(
                f"near_knots: must be None or an integer >= 1, got {self.near_knots!r}"
            )
        for name, low in (
            ("penalty_initial", 0.0),
            ("penalty_factor", 1.0),
            ("tolerance", 0.0),
            ("far_tolerance", 0.0),
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > low):
                raise ValueError(f"{name}: must be a finite number > {low:g}, got {value!r}")
        if not (np.isfinite(self.inner_decrease) and self.inner_decrease >= 0):
            raise ValueError(
                f"inner_decrease: must be a finite number >= 0, got {self.inner_decrease!r}"
            )
        if not (0.0 < self.progress < 1.0):
            raise ValueError(f"progress: must lie in (0, 1), got {self.progress!r}")
        if not (np.isfinite(self.penalty_max) and self.penalty_max >= self.penalty_initial):
            raise ValueError(
                f"penalty_max: must be finite and >= penalty_initial={self.penalty_initial}, "
                f"got {self.penalty_max!r}"
            )


class PenalizedProblem:
    """A ShootingProblem whose cost carries sum phi(g) (module docstring) for given multipliers
    (N+1, m) and penalty; the rest is the problem's."""

    def __init__(self, problem: ShootingProblem, multipliers: np.ndarray, penalty: float) -> None:
        self.problem = problem
        self.multipliers = multipliers
        self.penalty = float(penalty)
        self.nx, self.nu, self.horizon = problem.nx, problem.nu, problem.horizon
        self.x0, self.can_rollout_feedback = problem.x0, problem.can_rollout_feedback
        self.rollout = problem.rollout
        self.rollout_feedback = problem.rollout_feedback
        self.linearize = problem.linearize
        self._last: tuple | None = None

    def _phi(self, g: np.ndarray) -> float:
        lam, rho = self.multipliers, self.penalty
        nu = np.maximum(0.0, lam + rho * g)
        return float(np.sum(nu * nu - lam * lam) / (2.0 * rho))

    def constraints(self, xs, us) -> np.ndarray:
        """The problem's g (N+1, m), kept for the last trajectory asked about: the DDP expands
        the cost around the trajectory its line search accepted, the same arrays."""
        last = self._last  # by value: the DDP copies the controls it is given
        if last is None or not (_same(last[0], xs) and _same(last[1], us)):
            self._last = (xs, us, self.problem.constraints(xs, us))
        return self._last[2]

    def cost(self, xs, us) -> float:
        return float(self.problem.cost(xs, us)) + self._phi(self.constraints(xs, us))

    def cost_derivatives(self, xs, us, As, Bs) -> CostDerivatives:
        d = self.problem.cost_derivatives(xs, us)
        rho = self.penalty
        nu = np.maximum(0.0, self.multipliers + rho * self.constraints(xs, us))
        knots, which = np.nonzero(nu)
        if knots.size == 0:  # nothing active: the cost's own expansion, unchanged
            return d
        gx, gu = self.problem.constraint_jacobians(xs, us, As, Bs, knots, which)
        weight = nu[knots, which]
        lx, lxx = d.lx.copy(), d.lxx.copy()
        np.add.at(lx, knots, weight[:, None] * gx)
        np.add.at(lxx, knots, rho * gx[:, :, None] * gx[:, None, :])
        running = knots < us.shape[0]  # knot N has no control
        k, gu, gx_k, weight = knots[running], gu[running], gx[running], weight[running]
        lu, luu, lux = d.lu.copy(), d.luu.copy(), d.lux.copy()
        np.add.at(lu, k, weight[:, None] * gu)
        np.add.at(luu, k, rho * gu[:, :, None] * gu[:, None, :])
        np.add.at(lux, k, rho * gu[:, :, None] * gx_k[:, None, :])
        return CostDerivatives(lx=lx, lu=lu, lxx=lxx, luu=luu, lux=lux)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a is b or np.array_equal(a, b)


class ConstraintStack:
    """Several constraint sets side by side, one model's: columns in order, names joined."""

    def __init__(self, *sets) -> None:
        self.sets = sets
        self.names = tuple(n for s in sets for n in s.names)
        self.units = tuple(u for s in sets for u in s.units)
        self.size = len(self.names)
        self._starts = np.cumsum([0] + [s.size for s in sets])

    def evaluate(self, xs, us) -> np.ndarray:
        return np.hstack([s.evaluate(xs, us) for s in self.sets])

    def jacobians(self, xs, us, As, Bs, knots, which):
        gx = np.zeros((len(knots), xs.shape[1]))
        gu = np.zeros((len(knots), us.shape[1]))
        for s, start, stop in zip(self.sets, self._starts[:-1], self._starts[1:], strict=True):
            mine = (which >= start) & (which < stop)
            if mine.any():
                gx[mine], gu[mine] = s.jacobians(xs, us, As, Bs, knots[mine], which[mine] - start)
        return gx, gu


def stack_knot_sets(*triples):
    """(knot 0's, knots 1 .. N-1's, knot N's) constraints from several such triples (None: a
    set a knot has not), each position stacked: a ConstraintStack, one set, or None; positions
    with the same sets get the same object (a problem evaluates them in one window)."""
    out, made = [], {}
    for sets in zip(*triples, strict=True):
        present = tuple(s for s in sets if s is not None)
        key = tuple(map(id, present))
        if key not in made:
            made[key] = (
                None
                if not present
                else present[0]
                if len(present) == 1
                else ConstraintStack(*present)
            )
        out.append(made[key])
    return tuple(out)


@dataclass(frozen=True)
class ALResult:
    """One constrained solve: the last DDP result (its costs include the penalty terms), the
    plan's own cost, the multipliers (N+1, m) to start the next solve from, the last penalty,
    the violation [-] largest against its tolerance (0 if none) and which constraint and knot
    it is at, and whether every violation is within its tolerance."""

    ddp: DDPResult
    cost: float
    multipliers: np.ndarray
    penalty: float
    violation: float
    worst: tuple[int, int]  # (knot, constraint index)
    outer_iterations: int
    feasible: bool
    inner_iterations: int = 0  # DDP iterations over all the outer solves


def solve_constrained(
    problem: ShootingProblem,
    us_init,
    ddp_settings: DDPSettings,
    settings: ALSettings,
    multipliers: np.ndarray | None = None,
    penalty: float | None = None,
    control_bounds=None,
) -> ALResult:
    """Minimize the problem's cost subject to its constraints (module docstring) from
    us_init : (N, nu).

    multipliers : (N+1, m) >= 0 and penalty > 0 to start from (a previous cycle's), zeros and
    `settings.penalty_initial` if None.
    """
    n, m = problem.horizon, problem.constraint_size
    lam = np.zeros((n + 1, m)) if multipliers is None else np.array(multipliers, dtype=float)
    if lam.shape != (n + 1, m) or not np.all(np.isfinite(lam)) or np.any(lam < 0):
        raise ValueError(f"multipliers: expected finite entries >= 0, shape {(n + 1, m)}")
    rho = settings.penalty_initial if penalty is None else float(penalty)
    if not (np.isfinite(rho) and rho > 0):
        raise ValueError(f"penalty: must be a finite number > 0, got {penalty!r}")
    tolerance = np.full((n + 1, 1), settings.tolerance)
    if settings.near_knots is not None:
        tolerance[settings.near_knots :] = settings.far_tolerance
    us, xs, outer, previous, inner_iterations = us_init, None, 0, np.inf, 0
    inner = replace(ddp_settings, relative_decrease=settings.inner_decrease)
    while True:
        outer += 1
        penalized = PenalizedProblem(problem, lam, rho)
        if xs is None and control_bounds is None and np.shape(us) == (n, problem.nu):
            us = np.array(us, dtype=float)
            xs = problem.rollout(us)  # the DDP's own first rollout, here to tell `active`
        # (with control bounds the DDP projects us first: that first solve keeps its own rule)
        # a solve that starts inactive keeps the absolute rule: a plan that never reaches a
        # limit is the unconstrained one, bit for bit
        active = xs is not None and bool(np.any(lam + rho * penalized.constraints(xs, us) > 0))
        result = DDP(penalized, inner if active else ddp_settings, control_bounds).solve(us, xs)
        xs, us, inner_iterations = result.xs, result.us, inner_iterations + result.iterations
        g = penalized.constraints(xs, us)
        lam = np.maximum(0.0, lam + rho * g)
        excess = max(0.0, float((g / tolerance).max()))  # the worst violation / its tolerance
        if excess <= 1.0 or not result.success or outer == settings.max_outer:
            break
        if excess > settings.progress * previous:  # the multipliers alone are too slow
            rho = min(rho * settings.penalty_factor, settings.penalty_max)
        previous = excess
    worst = np.unravel_index(int(np.argmax(g / tolerance)), g.shape)
    return ALResult(
        ddp=result,
        cost=float(problem.cost(xs, us)),
        multipliers=lam,
        penalty=rho,
        violation=max(0.0, float(g[worst])),
        worst=(int(worst[0]), int(worst[1])),
        outer_iterations=outer,
        feasible=excess <= 1.0,
        inner_iterations=inner_iterations,
    )
