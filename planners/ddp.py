"""Differential dynamic programming with an Armijo line search (paper Sec. 3, Algorithm 2).

The solver sees only a problem (`Problem` below; planners.problem.ShootingProblem, with its
running and terminal models, is the one the planners build): its initial state, horizon,
rollout, linearization and cost expansion. State and input constraints are the augmented
Lagrangian's, around this solver (planners.augmented_lagrangian, a problem whose cost carries
the penalty). One iteration:

1. linearize the model along the nominal (xs, us): A_k, B_k (eq. 46), all knots at once;
2. expand the cost to second order;
3. backward pass (eqs. 49-57): Q-function expansion, regularized Q_uu (Levenberg-Marquardt:
   Q_uu + mu I, mu raised until the Cholesky factorization succeeds), feedforward k and
   feedback K (eq. 52), value-function recursion in the form exact for the regularized gains;
4. expected improvement: the optimal deviations dX*, dU* propagated through the linear model
   from dx_0 = 0 (eqs. 52-53), and the first-order cost change along them,
   D = sum_k (L_x . dx_k + L_u . du_k) + h_x . dx_N (Algorithm 2); stop when -D < tolerance;
5. Armijo search (Algorithm 2): try U_p = U + beta^j dU* (open loop, as in the paper; or the
   closed-loop forward pass of Tassa et al. as an option) for j = 0, 1, ..., accept the first
   with J(U_p) <= J(U) + kappa beta^j D; after `max_line_search` failures keep the nominal and
   end the cycle (Sec. 6.1).

With `control_bounds` the controls are boxed inside the solver (box-DDP, Tassa, Mansard and
Todorov 2014): step 3 solves each knot's box-constrained QP and keeps feedback on the free
entries only, and step 5 projects the tried controls onto the box.

Notes on the paper's text: eqs. 55-57 write Q_u Q_u^-1 Q_u where Q_uu^-1 is meant; Algorithm 2
writes kappa beta where the Armijo rule has kappa beta^j; its stop test "D < 1e-6" is read as
|D| < 1e-6 (D is negative for a descent direction).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
from numba import njit

from planners._validation import as_array
from planners.errors import IntegrationError
from planners.problem import CostDerivatives, check_protocol

LineSearch = Literal["open_loop", "closed_loop"]
StopReason = Literal[
    "expected_decrease", "max_iterations", "line_search_failed", "backward_pass_failed"
]


@dataclass(frozen=True)
class DDPSettings:
    """Solver settings, kept apart from the problem (model + cost)."""

    max_iterations: int = 5  # DDP iterations per call; Sec. 6.1 ("a maximum of 5 iterations")
    min_expected_decrease: float = 1e-6  # stop when -D < this [cost units]; Sec. 6.1
    # [-] stop also when -D < this fraction of the cost (0: the paper's absolute rule alone);
    # the augmented Lagrangian's inner solves use it (planners.augmented_lagrangian)
    relative_decrease: float = 0.0
    armijo_kappa: float = 1e-5  # sufficient-decrease fraction; Sec. 6.1
    armijo_beta: float = 0.7  # step-length factor; Sec. 6.1
    max_line_search: int = 15  # Armijo tries before the cycle ends with the nominal; Sec. 6.1
    line_search: LineSearch = "open_loop"  # "open_loop" = Algorithm 2; "closed_loop" = Tassa
    regularization_min: float = 1e-9  # smallest nonzero mu added to Q_uu [cost/input^2]
    regularization_max: float = 1e9  # give up the backward pass beyond this mu
    regularization_factor: float = 10.0  # mu *= factor on failure, /= factor after success

    def __post_init__(self) -> None:
        for name in ("max_iterations", "max_line_search"):
            value = getattr(self, name)
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")
        checks = {
            "min_expected_decrease": self.min_expected_decrease >= 0,
            "relative_decrease": self.relative_decrease >= 0,
            "armijo_kappa": 0 < self.armijo_kappa < 1,
            "armijo_beta": 0 < self.armijo_beta < 1,
            "regularization_min": self.regularization_min > 0,
            "regularization_max": self.regularization_max > self.regularization_min,
            "regularization_factor": self.regularization_factor > 1,
        }
        ranges = {
            "min_expected_decrease": ">= 0",
            "relative_decrease": ">= 0",
            "armijo_kappa": "in (0, 1)",
            "armijo_beta": "in (0, 1)",
            "regularization_min": "> 0",
            "regularization_max": "> regularization_min",
            "regularization_factor": "> 1",
        }
        for name, ok in checks.items():
            if not (ok and np.isfinite(getattr(self, name))):
                raise ValueError(f"{name}: must be {ranges[name]}, got {getattr(self, name)!r}")
        if self.line_search not in ("open_loop", "closed_loop"):
            raise ValueError(
                f"line_search: must be 'open_loop' or 'closed_loop', got {self.line_search!r}"
            )


class Problem(Protocol):
    """What the solver needs of a problem (checked when a DDP is made). The closed-loop line
    search also calls `rollout_feedback(xs_ref, us_ref, k, K) -> (xs, us)`."""

    nx: int
    nu: int
    horizon: int
    x0: np.ndarray

    def rollout(self, us: np.ndarray) -> np.ndarray: ...

    def linearize(self, xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def cost(self, xs: np.ndarray, us: np.ndarray) -> float: ...

    def cost_derivatives(self, xs, us, As, Bs) -> CostDerivatives: ...


@dataclass
class DDPResult:
    """What a solve produced, iteration by iteration.

    xs : (N+1, nx), us : (N, nu): the returned (accepted) trajectory; k : (N, nu) and
    K : (N, nu, nx): feedforward and feedback of the last backward pass (eq. 52, 54: apply
    u = us + K (x - xs)). costs[i] is the cost before iteration i (costs[-1] = final cost).
    Per iteration: expected_decrease (-D at the accepted step, Algorithm 2), model_decrease
    (the backward pass's quadratic model at that step), actual_decrease, step (beta^j, 0 if
    rejected), line_search_tries, and surprise = actual / model decrease (mjpc's ratio).
    """

    xs: np.ndarray
    us: np.ndarray
    k: np.ndarray
    K: np.ndarray
    costs: list[float]
    expected_decrease: list[float] = field(default_factory=list)
    model_decrease: list[float] = field(default_factory=list)
    actual_decrease: list[float] = field(default_factory=list)
    steps: list[float] = field(default_factory=list)
    line_search_tries: list[int] = field(default_factory=list)
    iterations: int = 0
    stop_reason: StopReason = "max_iterations"
    regularization: float = 0.0
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def cost(self) -> float:
        return self.costs[-1]

    @property
    def surprise(self) -> list[float]:
        return [
            a / m if m > 0 else float("nan")
            for a, m in zip(self.actual_decrease, self.model_decrease, strict=True)
        ]

    @property
    def success(self) -> bool:
        """True unless the backward pass failed outright."""
        return self.stop_reason != "backward_pass_failed"


_PHASES = ("linearize", "cost_derivatives", "backward_pass", "line_search")


class DDP:
    """DDP solver for one problem, optionally with the controls boxed.

    Parameters
    ----------
    problem : Problem
    settings : DDPSettings
    control_bounds : (lower, upper), optional
        Box on the controls, lower <= u_k <= upper, each (nu,) or (N, nu) (per knot);
        -inf / inf leave an entry free. Handled inside the solver as box-DDP (Tassa, Mansard
        and Todorov 2014): the backward pass solves each knot's box QP (`box_qp`) and keeps
        feedback only on the entries not held at a bound, the forward pass projects the
        controls onto the box, and the initial controls are projected first. Needs the
        open-loop line search.
    """

    def __init__(
        self,
        problem: Problem,
        settings: DDPSettings,
        control_bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        check_protocol("problem", problem, Problem)
        if not isinstance(settings, DDPSettings):
            raise ValueError(f"settings: expected DDPSettings, got {type(settings).__name__}")
        self.problem = problem
        self.settings = settings
        self.control_bounds = None
        if control_bounds is not None:
            if settings.line_search != "open_loop":
                raise ValueError(
                    "control_bounds: box-DDP needs settings.line_search = 'open_loop', got "
                    f"{settings.line_search!r}"
                )
            self.control_bounds = tuple(
                _bound(name, b, problem.nu)
                for name, b in zip(("lower", "upper"), control_bounds, strict=True)
            )
            try:
                lower, upper = np.broadcast_arrays(*self.control_bounds)
            except ValueError:
                raise ValueError(
                    f"control_bounds: lower {self.control_bounds[0].shape} and upper "
                    f"{self.control_bounds[1].shape} do not broadcast"
                ) from None
            if np.any(lower > upper):
                i = np.flatnonzero((lower > upper).ravel())[0]
                raise ValueError(
                    f"control_bounds: lower must be <= upper, entry {i}: "
                    f"{lower.ravel()[i]} > {upper.ravel()[i]}"
                )
        if settings.line_search == "closed_loop" and not getattr(
            problem, "can_rollout_feedback", hasattr(problem, "rollout_feedback")
        ):
            raise ValueError(
                "problem: the closed-loop line search needs rollout_feedback, which its "
                "dynamics lack (planners.problem.Dynamics)"
            )

    def solve(self, us_init, xs_init=None) -> DDPResult:
        """Run up to `settings.max_iterations` iterations from the nominal controls us_init.

        us_init : (N, nu); xs_init : (N+1, nx), optional rollout of us_init from the problem's
        x0 (recomputed if not given). Raises IntegrationError if the initial rollout fails.
        """
        s, problem = self.settings, self.problem
        n, nu = problem.horizon, problem.nu
        us = np.array(us_init, dtype=np.float64)
        if us.shape != (n, nu):
            raise ValueError(f"us_init: expected shape ({n}, {nu}) (the horizon), got {us.shape}")
        us = as_array("us_init", us, us.shape)
        if self.control_bounds is not None:
            lower, upper = (np.broadcast_to(b, us.shape) for b in self.control_bounds)
            if lower.shape != (n, nu) or upper.shape != (n, nu):
                raise ValueError(f"control_bounds: per-knot bounds must be ({n}, {nu})")
            self._box = box = (np.ascontiguousarray(lower), np.ascontiguousarray(upper))
            projected = np.clip(us, *box)
            if xs_init is not None and not np.array_equal(projected, us):
                xs_init = None  # the given rollout is of controls outside the box
            us = projected
        else:
            box = (np.full(us.shape, -np.inf), np.full(us.shape, np.inf))
        clock = dict.fromkeys(("rollout", *_PHASES), 0.0)
        t0 = time.perf_counter()
        if xs_init is None:
            xs = problem.rollout(us)
        else:
            xs = as_array("xs_init", xs_init, (n + 1, problem.nx))
        cost = float(problem.cost(xs, us))
        clock["rollout"] += time.perf_counter() - t0
        if not np.isfinite(cost):
            raise IntegrationError("the initial trajectory has a non-finite cost", knot=0)

        result = DDPResult(
            xs=xs,
            us=us,
            k=np.zeros((n, nu)),
            K=np.zeros((n, nu, problem.nx)),
            costs=[cost],
        )
        mu = 0.0
        for _ in range(s.max_iterations):
            t = time.perf_counter()
            As, Bs = problem.linearize(xs, us)
            t1 = time.perf_counter()
            clock["linearize"] += t1 - t
            d = problem.cost_derivatives(xs, us, As, Bs)
            t2 = time.perf_counter()
            clock["cost_derivatives"] += t2 - t1
            k, K, dV1, dV2, mu = self._backward_pass(As, Bs, d, mu, us)
            t3 = time.perf_counter()
            clock["backward_pass"] += t3 - t2
            if k is None:
                result.stop_reason = "backward_pass_failed"
                break
            result.k, result.K = k, K
            _, dus, first_order = _expected_improvement(As, Bs, k, K, d.lx, d.lu, us, *box)
            result.iterations += 1
            if -first_order < max(s.min_expected_decrease, s.relative_decrease * abs(cost)):
                result.stop_reason = "expected_decrease"
                clock["line_search"] += time.perf_counter() - t3
                break
            accepted = self._line_search(xs, us, cost, k, K, dus, first_order)
            clock["line_search"] += time.perf_counter() - t3
            step, tries, xs_new, us_new, cost_new = accepted
            result.line_search_tries.append(tries)
            if xs_new is None:
                result.steps.append(0.0)
                for series in (
                    result.expected_decrease,
                    result.model_decrease,
                    result.actual_decrease,
                ):
                    series.append(0.0)
                result.stop_reason = "line_search_failed"
                break
            result.steps.append(step)
            result.expected_decrease.append(-step * first_order)
            result.model_decrease.append(-(step * dV1 + step * step * dV2))
            result.actual_decrease.append(cost - cost_new)
            xs, us, cost = xs_new, us_new, cost_new
            result.costs.append(cost)
            mu = 0.0 if mu <= s.regularization_min else mu / s.regularization_factor
        result.xs, result.us = xs, us
        result.regularization = mu
        result.seconds = clock
        return result

    # -- phases -----------------------------------------------------------------------------

    def _backward_pass(self, As, Bs, d: CostDerivatives, mu: float, us: np.ndarray):
        """Backward pass, raising mu until Q_uu + mu I is positive definite at every knot.

        Returns (k, K, dV1, dV2, mu) with dV1 = sum k.Q_u, dV2 = 1/2 sum k.Q_uu k (the
        quadratic model of the cost change at a unit step), or k = None on failure.
        """
        s = self.settings
        n, nu, nx = Bs.shape[0], Bs.shape[2], Bs.shape[1]
        k = np.zeros((n, nu))
        K = np.empty((n, nu, nx))
        while True:
            if self.control_bounds is None:
                status, dV1, dV2 = _backward_pass(As, Bs, d.lx, d.lu, d.lxx, d.luu, d.lux, mu, k, K)
            else:
                k[:] = 0.0  # the box QPs start from no step
                status, dV1, dV2 = _backward_pass_box(
                    As, Bs, d.lx, d.lu, d.lxx, d.luu, d.lux, mu, us, *self._box, k, K
                )
            if status == 0:
                return k, K, dV1, dV2, mu
            mu = max(s.regularization_min, mu * s.regularization_factor)
            if mu > s.regularization_max:
                return None, None, 0.0, 0.0, mu

    def _line_search(self, xs, us, cost, k, K, dus, first_order):
        """Armijo search; returns (step, tries, xs, us, cost), xs None if every try failed."""
        s, problem = self.settings, self.problem
        step = 1.0
        for tries in range(1, s.max_line_search + 1):
            try:
                if s.line_search == "open_loop":
                    us_try = us + step * dus
                    if self.control_bounds is not None:
                        us_try = np.clip(us_try, *self._box)
                    xs_try = problem.rollout(us_try)
                else:
                    xs_try, us_try = problem.rollout_feedback(xs, us, step * k, K)
                cost_try = float(problem.cost(xs_try, us_try))
            except (IntegrationError, FloatingPointError):
                cost_try = np.inf
            if np.isfinite(cost_try) and cost_try <= cost + s.armijo_kappa * step * first_order:
                return step, tries, xs_try, us_try, cost_try
            step *= s.armijo_beta
        return 0.0, s.max_line_search, None, None, cost


def _bound(name: str, value, nu: int) -> np.ndarray:
    """A control bound as a float array (nu,) or (N, nu); NaN refused, +-inf allowed."""
    b = np.asarray(value, dtype=np.float64)
    if b.ndim not in (1, 2) or b.shape[-1] != nu:
        raise ValueError(
            f"control_bounds: {name} must have shape ({nu},) or (N, {nu}), got {b.shape}"
        )
    if np.any(np.isnan(b)):
        raise ValueError(f"control_bounds: {name} has NaN entries")
    return b


# -- compiled passes (generic in nx, nu) ------------------------------------------------------


@njit(cache=True)
def _q_expansion(A, B, Vx, Vxx, lx, lu, lxx, luu, lux, VA, VB, Qx, Qu, Qxx, Quu, Qux):
    """Eq. 51 at one knot: the Q-function's expansion from the next value function (Vx, Vxx)
    and the knot's cost terms; writes Qx, Qu, Qxx, Quu, Qux (VA, VB are scratch)."""
    nx, nu = B.shape[0], B.shape[1]
    # V_xx A and V_xx B (row-major inner loops, so they vectorize)
    for i in range(nx):
        for j in range(nx):
            VA[i, j] = 0.0
        for j in range(nu):
            VB[i, j] = 0.0
        for m in range(nx):
            vim = Vxx[i, m]
            for j in range(nx):
                VA[i, j] += vim * A[m, j]
            for j in range(nu):
                VB[i, j] += vim * B[m, j]
    for i in range(nx):
        Qx[i] = lx[i]
        for j in range(nx):
            Qxx[i, j] = lxx[i, j]
    for i in range(nu):
        Qu[i] = lu[i]
        for j in range(nu):
            Quu[i, j] = luu[i, j]
        for j in range(nx):
            Qux[i, j] = lux[i, j]
    for m in range(nx):
        vxm = Vx[m]
        for i in range(nx):
            ami = A[m, i]
            Qx[i] += ami * vxm
            for j in range(nx):
                Qxx[i, j] += ami * VA[m, j]
        for i in range(nu):
            bmi = B[m, i]
            Qu[i] += bmi * vxm
            for j in range(nu):
                Quu[i, j] += bmi * VB[m, j]
            for j in range(nx):
                Qux[i, j] += bmi * VA[m, j]


@njit(cache=True)
def _value_update(Qx, Qu, Qxx, Quu, Qux, kt, Kt, Vx, Vxx, W):
    """The value recursion, exact for any gains (k, K) (the regularized or the box-clamped
    ones): Vx = Qx + K'Quu k + K'Qu + Qux'k; Vxx = Qxx + K'Quu K + K'Qux + Qux'K, symmetrized.
    Returns the knot's (k.Q_u, 1/2 k.Q_uu k). W (nu, nx) is scratch."""
    nx, nu = Qx.shape[0], Qu.shape[0]
    dv1 = 0.0
    dv2 = 0.0
    for i in range(nu):
        dv1 += kt[i] * Qu[i]
        for j in range(nu):
            dv2 += 0.5 * kt[i] * Quu[i, j] * kt[j]
    for i in range(nx):
        acc = Qx[i]
        for a in range(nu):
            quu_k = 0.0
            for b in range(nu):
                quu_k += Quu[a, b] * kt[b]
            acc += Kt[a, i] * (quu_k + Qu[a]) + Qux[a, i] * kt[a]
        Vx[i] = acc
    # W = Quu K + Qux (nu, nx); Vxx = Qxx + K' W + Qux' K
    for a in range(nu):
        for j in range(nx):
            acc = Qux[a, j]
            for b in range(nu):
                acc += Quu[a, b] * Kt[b, j]
            W[a, j] = acc
    for i in range(nx):
        for j in range(nx):
            Vxx[i, j] = Qxx[i, j]
    for a in range(nu):
        for i in range(nx):
            kai = Kt[a, i]
            qai = Qux[a, i]
            for j in range(nx):
                Vxx[i, j] += kai * W[a, j] + qai * Kt[a, j]
    for i in range(nx):
        for j in range(i + 1, nx):
            sym = 0.5 * (Vxx[i, j] + Vxx[j, i])
            Vxx[i, j] = sym
            Vxx[j, i] = sym
    return dv1, dv2


@njit(cache=True)
def _cholesky(H, mu, free, L):
    """L (nu, nu) <- the Cholesky factor of sym(H) + mu I restricted to the rows and columns
    with free[i] (the others untouched). False if that block is not positive definite."""
    nu = H.shape[0]
    for i in range(nu):
        if not free[i]:
            continue
        for j in range(i + 1):
            if not free[j]:
                continue
            acc = 0.5 * (H[i, j] + H[j, i]) + (mu if i == j else 0.0)
            for m in range(j):
                if free[m]:
                    acc -= L[i, m] * L[j, m]
            if i == j:
                if not (acc > 0.0):
                    return False
                L[i, i] = np.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    return True


@njit(cache=True)
def _cholesky_solve(L, free, b, out):
    """out <- -(L L')^-1 b on the free entries (0 on the others); b, out (nu,)."""
    nu = L.shape[0]
    for i in range(nu):
        if not free[i]:
            out[i] = 0.0
            continue
        acc = b[i]
        for m in range(i):
            if free[m]:
                acc -= L[i, m] * out[m]
        out[i] = acc / L[i, i]
    for i in range(nu - 1, -1, -1):
        if not free[i]:
            continue
        acc = out[i]
        for m in range(i + 1, nu):
            if free[m]:
                acc -= L[m, i] * out[m]
        out[i] = acc / L[i, i]
    for i in range(nu):
        out[i] = -out[i]


@njit(cache=True)
def _backward_pass(As, Bs, lx, lu, lxx, luu, lux, mu, k_out, K_out):
    """Eqs. 49-57 with Q_uu + mu I. Writes k_out (N, nu), K_out (N, nu, nx).

    Returns (status, dV1, dV2): status 0 on success, else 1 + the failing knot.
    """
    none = np.empty((0, Bs.shape[2]))
    return _passes(As, Bs, lx, lu, lxx, luu, lux, mu, none, none, none, False, k_out, K_out)


@njit(cache=True)
def box_qp(H, g, lower, upper, x, free, L, mu=0.0, max_iter=100):
    """min 1/2 x'(H + mu I)x + g'x subject to lower <= x <= upper, by projected Newton
    (Tassa, Mansard and Todorov 2014, Algorithm 3). H (n, n) symmetric positive definite
    (with mu) on every face; x (n,) is the start on entry and the solution on exit; writes
    free (n,) (the dimensions not held at a bound) and L, the Cholesky factor of (H + mu I)
    on them. Returns 0 on convergence, 1 if a free block is not positive definite, 2 if
    max_iter is reached (x is then feasible and the best found)."""
    n = g.shape[0]
    grad = np.empty(n)
    step_dir = np.empty(n)
    trial = np.empty(n)
    rhs = np.empty(n)
    for i in range(n):
        x[i] = min(max(x[i], lower[i]), upper[i])
    value = _qp_value(H, g, x, mu)
    moved = np.inf
    for _ in range(max_iter):
        # the free set and its factor belong to the current x: every exit below is here
        for i in range(n):
            acc = g[i] + mu * x[i]
            for j in range(n):
                acc += H[i, j] * x[j]
            grad[i] = acc
        any_free = False
        for i in range(n):
            held = (x[i] <= lower[i] and grad[i] > 0.0) or (x[i] >= upper[i] and grad[i] < 0.0)
            free[i] = not held
            any_free = any_free or free[i]
        if not any_free:
            return 0
        if not _cholesky(H, mu, free, L):
            return 1
        # the Newton step to the minimizer on the current face: solve H_ff dx_f = -grad_f
        gnorm = 0.0
        scale = 1.0
        for i in range(n):
            rhs[i] = grad[i] if free[i] else 0.0
            if free[i]:
                gnorm = max(gnorm, abs(grad[i]))
            scale = max(scale, abs(g[i]))
        if gnorm <= 1e-13 * scale or moved <= 1e-15 * scale:
            return 0
        _cholesky_solve(L, free, rhs, step_dir)
        # projected Armijo search along the step
        slope = 0.0
        for i in range(n):
            slope += grad[i] * step_dir[i]
        step = 1.0
        accepted = False
        while step > 1e-20:
            for i in range(n):
                trial[i] = min(max(x[i] + step * step_dir[i], lower[i]), upper[i])
            trial_value = _qp_value(H, g, trial, mu)
            if trial_value <= value + 0.1 * step * slope:
                accepted = True
                break
            step *= 0.6
        if not accepted:
            return 0  # no further decrease in floating point: x is the minimizer
        moved = 0.0
        for i in range(n):
            moved = max(moved, abs(trial[i] - x[i]))
            x[i] = trial[i]
        value = trial_value
    return 2


@njit(cache=True)
def _qp_value(H, g, x, mu):
    n = g.shape[0]
    total = 0.0
    for i in range(n):
        hx = mu * x[i]
        for j in range(n):
            hx += H[i, j] * x[j]
        total += x[i] * (0.5 * hx + g[i])
    return total


@njit(cache=True)
def _backward_pass_box(As, Bs, lx, lu, lxx, luu, lux, mu, us, lower, upper, k_out, K_out):
    """The backward pass with the controls boxed, lower <= u <= upper (Tassa et al. 2014):
    at each knot k solves the box QP of the Q-function for the step (lower - u <= k <=
    upper - u, warm-started at the previous k) and K is the free rows' -(Q_uu,ff)^-1 Q_ux,f,
    zero on the rows held at a bound. us, lower, upper (N, nu). Status as `_backward_pass`."""
    return _passes(As, Bs, lx, lu, lxx, luu, lux, mu, us, lower, upper, True, k_out, K_out)


@njit(cache=True)
def _passes(As, Bs, lx, lu, lxx, luu, lux, mu, us, lower, upper, boxed, k_out, K_out):
    """Both backward passes: the gains from Q_uu + mu I's Cholesky factor, or (`boxed`) from
    each knot's box QP, feedback on its free entries only."""
    n, nx, nu = Bs.shape[0], Bs.shape[1], Bs.shape[2]
    Vx = lx[n].copy()
    Vxx = lxx[n].copy()
    Qx = np.empty(nx)
    Qu = np.empty(nu)
    Qxx = np.empty((nx, nx))
    Quu = np.empty((nu, nu))
    Qux = np.empty((nu, nx))
    VA = np.empty((nx, nx))
    VB = np.empty((nx, nu))
    L = np.empty((nu, nu))
    W = np.empty((nu, nx))
    free = np.ones(nu, dtype=np.bool_)
    column = np.empty(nu)
    solved = np.empty(nu)
    low = np.empty(nu)
    high = np.empty(nu)
    dV1 = 0.0
    dV2 = 0.0
    for t in range(n - 1, -1, -1):
        _q_expansion(As[t], Bs[t], Vx, Vxx, lx[t], lu[t], lxx[t], luu[t], lux[t], VA, VB,
                     Qx, Qu, Qxx, Quu, Qux)  # fmt: skip
        if boxed:
            for i in range(nu):
                low[i] = lower[t, i] - us[t, i]
                high[i] = upper[t, i] - us[t, i]
            if box_qp(Quu, Qu, low, high, k_out[t], free, L, mu) == 1:
                return 1 + t, 0.0, 0.0
        else:
            if not _cholesky(Quu, mu, free, L):
                return 1 + t, 0.0, 0.0
            # k = -(Q_uu + mu I)^-1 Q_u, K = -(Q_uu + mu I)^-1 Q_ux by triangular solves
            _cholesky_solve(L, free, Qu, k_out[t])
        for c in range(nx):
            for i in range(nu):
                column[i] = Qux[i, c]
            _cholesky_solve(L, free, column, solved)
            for i in range(nu):
                K_out[t, i, c] = solved[i]
        dv1, dv2 = _value_update(Qx, Qu, Qxx, Quu, Qux, k_out[t], K_out[t], Vx, Vxx, W)
        dV1 += dv1
        dV2 += dv2
    return 0, dV1, dV2


@njit(cache=True)
def _expected_improvement(As, Bs, k, K, lx, lu, us, lower, upper):
    """Eqs. 52-53: dx_{t+1} = A dx_t + B du_t, du_t = k_t + K_t dx_t, dx_0 = 0, with du_t
    cut so that us_t + du_t stays in [lower_t, upper_t] (N, nu) (+-inf: no box; then the cut
    is exact identity), so the step is feasible for every step length in [0, 1].

    Returns (dxs : (N+1, nx), dus : (N, nu), D) with D = sum (lx.dx + lu.du) + lx_N.dx_N,
    the first-order cost change along the full step (Algorithm 2's Armijo term).
    """
    n, nx, nu = Bs.shape[0], Bs.shape[1], Bs.shape[2]
    dxs = np.zeros((n + 1, nx))
    dus = np.empty((n, nu))
    D = 0.0
    for t in range(n):
        for i in range(nu):
            acc = k[t, i]
            for j in range(nx):
                acc += K[t, i, j] * dxs[t, j]
            u = min(max(us[t, i] + acc, lower[t, i]), upper[t, i])
            acc = u - us[t, i] if (u != us[t, i] + acc) else acc
            dus[t, i] = acc
            D += lu[t, i] * acc
        for i in range(nx):
            D += lx[t, i] * dxs[t, i]
            acc = 0.0
            for j in range(nx):
                acc += As[t, i, j] * dxs[t, j]
            for j in range(nu):
                acc += Bs[t, i, j] * dus[t, j]
            dxs[t + 1, i] = acc
    for i in range(nx):
        D += lx[n, i] * dxs[n, i]
    return dxs, dus, D
