"""Differential dynamic programming with an Armijo line search (paper Sec. 3, Algorithm 2).

Generic over any discrete model with `nx`, `nu`, `rollout(x0, us)` and
`linearize_trajectory(xs, us)` (planners.discretization.Discretization), and any cost with
`total(xs, us)` and `derivatives(xs, us)` (planners.cost). One iteration:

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

from planners._validation import as_array, as_vector
from planners.errors import IntegrationError

LineSearch = Literal["open_loop", "closed_loop"]
StopReason = Literal[
    "expected_decrease", "max_iterations", "line_search_failed", "backward_pass_failed"
]


@dataclass(frozen=True)
class DDPSettings:
    """Solver settings, kept apart from the problem (model + cost)."""

    max_iterations: int = 5  # DDP iterations per call; Sec. 6.1 ("a maximum of 5 iterations")
    min_expected_decrease: float = 1e-6  # stop when -D < this [cost units]; Sec. 6.1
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
            "armijo_kappa": 0 < self.armijo_kappa < 1,
            "armijo_beta": 0 < self.armijo_beta < 1,
            "regularization_min": self.regularization_min > 0,
            "regularization_max": self.regularization_max > self.regularization_min,
            "regularization_factor": self.regularization_factor > 1,
        }
        ranges = {
            "min_expected_decrease": ">= 0",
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


@dataclass(frozen=True)
class CostDerivatives:
    """Second-order expansion of a trajectory cost.

    lx : (N+1, nx) (row N: terminal);  lu : (N, nu);  lxx : (N+1, nx, nx);
    luu : (N, nu, nu);  lux : (N, nu, nx).
    """

    lx: np.ndarray
    lu: np.ndarray
    lxx: np.ndarray
    luu: np.ndarray
    lux: np.ndarray


class TrajectoryCost(Protocol):
    """What the solver needs of a cost."""

    def total(self, xs: np.ndarray, us: np.ndarray) -> float: ...

    def derivatives(self, xs: np.ndarray, us: np.ndarray) -> CostDerivatives: ...


class DiscreteModel(Protocol):
    """What the solver needs of a model (a planners.discretization.Discretization)."""

    nx: int
    nu: int

    def rollout(self, x0: np.ndarray, us: np.ndarray) -> np.ndarray: ...

    def linearize_trajectory(
        self, xs: np.ndarray, us: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...

    def rollout_feedback(
        self, x0: np.ndarray, xs_ref: np.ndarray, us_ref: np.ndarray, k: np.ndarray, K: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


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
    """DDP solver for one (model, cost) problem.

    Parameters
    ----------
    model : DiscreteModel
    cost : TrajectoryCost
    settings : DDPSettings
    """

    def __init__(self, model: DiscreteModel, cost: TrajectoryCost, settings: DDPSettings) -> None:
        if not isinstance(settings, DDPSettings):
            raise ValueError(f"settings: expected DDPSettings, got {type(settings).__name__}")
        self.model = model
        self.cost = cost
        self.settings = settings

    def solve(self, x0, us_init, xs_init=None) -> DDPResult:
        """Run up to `settings.max_iterations` iterations from the nominal controls us_init.

        x0 : (nx,); us_init : (N, nu); xs_init : (N+1, nx), optional rollout of us_init from
        x0 (recomputed if not given). Raises IntegrationError if the initial rollout fails.
        """
        s, model = self.settings, self.model
        x0 = as_vector("x0", x0, model.nx)
        us = np.array(us_init, dtype=np.float64)
        if us.ndim != 2 or us.shape[1] != model.nu or us.shape[0] < 1:
            raise ValueError(f"us_init: expected shape (N, {model.nu}), got {us.shape}")
        us = as_array("us_init", us, us.shape)
        n = us.shape[0]
        clock = dict.fromkeys(("rollout", *_PHASES), 0.0)
        t0 = time.perf_counter()
        if xs_init is None:
            xs = model.rollout(x0, us)
        else:
            xs = as_array("xs_init", xs_init, (n + 1, model.nx))
        cost = float(self.cost.total(xs, us))
        clock["rollout"] += time.perf_counter() - t0
        if not np.isfinite(cost):
            raise IntegrationError("the initial trajectory has a non-finite cost", knot=0)

        result = DDPResult(
            xs=xs,
            us=us,
            k=np.zeros((n, model.nu)),
            K=np.zeros((n, model.nu, model.nx)),
            costs=[cost],
        )
        mu = 0.0
        for _ in range(s.max_iterations):
            t = time.perf_counter()
            As, Bs = model.linearize_trajectory(xs, us)
            t1 = time.perf_counter()
            clock["linearize"] += t1 - t
            d = self.cost.derivatives(xs, us)
            t2 = time.perf_counter()
            clock["cost_derivatives"] += t2 - t1
            k, K, dV1, dV2, mu = self._backward_pass(As, Bs, d, mu)
            t3 = time.perf_counter()
            clock["backward_pass"] += t3 - t2
            if k is None:
                result.stop_reason = "backward_pass_failed"
                break
            result.k, result.K = k, K
            _, dus, first_order = _expected_improvement(As, Bs, k, K, d.lx, d.lu)
            result.iterations += 1
            if -first_order < s.min_expected_decrease:
                result.stop_reason = "expected_decrease"
                clock["line_search"] += time.perf_counter() - t3
                break
            accepted = self._line_search(x0, xs, us, cost, k, K, dus, first_order)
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

    def _backward_pass(self, As, Bs, d: CostDerivatives, mu: float):
        """Backward pass, raising mu until Q_uu + mu I is positive definite at every knot.

        Returns (k, K, dV1, dV2, mu) with dV1 = sum k.Q_u, dV2 = 1/2 sum k.Q_uu k (the
        quadratic model of the cost change at a unit step), or k = None on failure.
        """
        s = self.settings
        n, nu, nx = Bs.shape[0], Bs.shape[2], Bs.shape[1]
        k = np.empty((n, nu))
        K = np.empty((n, nu, nx))
        while True:
            status, dV1, dV2 = _backward_pass(As, Bs, d.lx, d.lu, d.lxx, d.luu, d.lux, mu, k, K)
            if status == 0:
                return k, K, dV1, dV2, mu
            mu = max(s.regularization_min, mu * s.regularization_factor)
            if mu > s.regularization_max:
                return None, None, 0.0, 0.0, mu

    def _line_search(self, x0, xs, us, cost, k, K, dus, first_order):
        """Armijo search; returns (step, tries, xs, us, cost), xs None if every try failed."""
        s, model = self.settings, self.model
        step = 1.0
        for tries in range(1, s.max_line_search + 1):
            try:
                if s.line_search == "open_loop":
                    us_try = us + step * dus
                    xs_try = model.rollout(x0, us_try)
                else:
                    xs_try, us_try = model.rollout_feedback(x0, xs, us, step * k, K)
                cost_try = float(self.cost.total(xs_try, us_try))
            except (IntegrationError, FloatingPointError):
                cost_try = np.inf
            if np.isfinite(cost_try) and cost_try <= cost + s.armijo_kappa * step * first_order:
                return step, tries, xs_try, us_try, cost_try
            step *= s.armijo_beta
        return 0.0, s.max_line_search, None, None, cost


# -- compiled passes (generic in nx, nu) ------------------------------------------------------


@njit(cache=True, fastmath=True)
def _backward_pass(As, Bs, lx, lu, lxx, luu, lux, mu, k_out, K_out):
    """Eqs. 49-57 with Q_uu + mu I. Writes k_out (N, nu), K_out (N, nu, nx).

    Returns (status, dV1, dV2): status 0 on success, else 1 + the failing knot.
    """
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
    dV1 = 0.0
    dV2 = 0.0
    for t in range(n - 1, -1, -1):
        A = As[t]
        B = Bs[t]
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
        # Q expansion (eq. 51)
        for i in range(nx):
            Qx[i] = lx[t, i]
            for j in range(nx):
                Qxx[i, j] = lxx[t, i, j]
        for i in range(nu):
            Qu[i] = lu[t, i]
            for j in range(nu):
                Quu[i, j] = luu[t, i, j]
            for j in range(nx):
                Qux[i, j] = lux[t, i, j]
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
        # Cholesky of Q_uu + mu I
        for i in range(nu):
            for j in range(i + 1):
                acc = 0.5 * (Quu[i, j] + Quu[j, i]) + (mu if i == j else 0.0)
                for m in range(j):
                    acc -= L[i, m] * L[j, m]
                if i == j:
                    if not (acc > 0.0):
                        return 1 + t, 0.0, 0.0
                    L[i, i] = np.sqrt(acc)
                else:
                    L[i, j] = acc / L[j, j]
        # k = -(Q_uu + mu I)^-1 Q_u, K = -(Q_uu + mu I)^-1 Q_ux by two triangular solves
        for c in range(nx + 1):
            for i in range(nu):
                acc = Qu[i] if c == nx else Qux[i, c]
                for m in range(i):
                    acc -= L[i, m] * (k_out[t, m] if c == nx else K_out[t, m, c])
                if c == nx:
                    k_out[t, i] = acc / L[i, i]
                else:
                    K_out[t, i, c] = acc / L[i, i]
            for i in range(nu - 1, -1, -1):
                if c == nx:
                    acc = k_out[t, i]
                    for m in range(i + 1, nu):
                        acc -= L[m, i] * k_out[t, m]
                    k_out[t, i] = acc / L[i, i]
                else:
                    acc = K_out[t, i, c]
                    for m in range(i + 1, nu):
                        acc -= L[m, i] * K_out[t, m, c]
                    K_out[t, i, c] = acc / L[i, i]
        for i in range(nu):
            k_out[t, i] = -k_out[t, i]
            for c in range(nx):
                K_out[t, i, c] = -K_out[t, i, c]
        kt = k_out[t]
        Kt = K_out[t]
        # expected change at unit step: k.Q_u + 1/2 k.Q_uu k
        for i in range(nu):
            dV1 += kt[i] * Qu[i]
            for j in range(nu):
                dV2 += 0.5 * kt[i] * Quu[i, j] * kt[j]
        # value recursion, exact for the regularized gains:
        # Vx = Qx + K'Quu k + K'Qu + Qux'k ; Vxx = Qxx + K'Quu K + K'Qux + Qux'K
        for i in range(nx):
            acc = Qx[i]
            for a in range(nu):
                quu_k = 0.0
                for b in range(nu):
                    quu_k += Quu[a, b] * kt[b]
                acc += Kt[a, i] * (quu_k + Qu[a]) + Qux[a, i] * kt[a]
            Vx[i] = acc
        # W = Quu K + Qux (nu, nx); Vxx = Qxx + K' W + Qux' K, symmetrized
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
    return 0, dV1, dV2


@njit(cache=True, fastmath=True)
def _expected_improvement(As, Bs, k, K, lx, lu):
    """Eqs. 52-53: dx_{t+1} = A dx_t + B du_t, du_t = k_t + K_t dx_t, dx_0 = 0.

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
