"""A compact unscented Kalman filter (Wan & van der Merwe's scaled sigma points).

Why not filterpy
----------------
filterpy (MIT, R. Labbe) was checked: 1.4.5 (2018) was the last release for eight years and
2.0.0 appeared in October 2026, still declaring Python 2.7-3.6 classifiers and requiring
matplotlib. Its `UnscentedKalmanFilter` (2.0.0, kalman/UKF.py) is clear and its sigma points
are right (an upper Cholesky factor from scipy, used by rows), and it has residual and mean
hooks. It does not fit here because

- it calls `fx` and `hx` once per sigma point in a Python loop; this project predicts every
  flight-control step (100 Hz) and wants the 2n+1 points propagated in one vectorized call;
- the posterior is `P - K S K^T` without symmetrization or any positive-definiteness check,
  so a covariance that drifts indefinite surfaces later as a Cholesky failure somewhere else
  (filterpy issues #62, #172, #218);
- the filter is not valid once constructed (x = 0, P = Q = R = I placeholders), and nothing
  checks shapes, finiteness or definiteness of Q, R, P;
- the residual hook must keep the measurement's dimension, so a 3-vector unit measurement
  cannot be reduced to a 2-D angle residual through it.

The filter below is about 200 lines: `MerweSigmaPoints` and `UnscentedKalmanFilter`.

Conventions
-----------
State x : (n,), covariance P : (n, n). `fx(sigmas, dt, **fx_args)` maps a batch of sigma
points (2n+1, n) to (2n+1, n); `hx(sigmas, **hx_args)` maps (2n+1, n) to (2n+1, m). Both
work on the whole batch at once (numpy or compiled), never point by point.

Update equations (x-, P- the prior, X_i its sigma points, Z_i = h(X_i)):
    z^ = mean_z(Z, Wm),   S = sum Wc_i r_i r_i^T + R,   Pxz = sum Wc_i (X_i - x-) r_i^T,
    with r_i = residual_z(Z_i, z^);  K = Pxz S^-1;  y = residual_z(z, z^);  x+ = x- + K y.
The covariance is updated in Joseph form with the statistically linearized measurement
matrix H = Pxz^T P-^-1 and the effective noise R_eff = S - H P- H^T (= R plus the
linearization error of h):
    P+ = (I - K H) P- (I - K H)^T + K R_eff K^T,
which is algebraically `P- - K S K^T` (so the linear case is the Kalman filter exactly) but
is assembled from symmetric terms, then symmetrized and checked by a Cholesky factorization.
A non-finite or indefinite result raises `FilterError` and leaves the filter as it was.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from slung_env._validation import finite_array

ResidualFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
MeanFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


class FilterError(RuntimeError):
    """The filter produced a non-finite or non-positive-definite quantity."""


def check_spd(name: str, value: Any, n: int) -> np.ndarray:
    """`value` as a symmetric positive-definite float64 (n, n) array, else ValueError.

    Symmetry is checked to a relative 1e-9 of the largest entry; the returned copy is
    exactly symmetric and read-only.
    """
    arr = finite_array(name, value, (n, n))
    scale = max(float(np.max(np.abs(arr))), np.finfo(float).tiny)
    if np.max(np.abs(arr - arr.T)) > 1e-9 * scale:
        raise ValueError(f"{name}: must be symmetric positive definite, got a non-symmetric {arr}")
    arr = 0.5 * (arr + arr.T)
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        raise ValueError(
            f"{name}: must be symmetric positive definite (all eigenvalues > 0), "
            f"eigenvalues {np.linalg.eigvalsh(arr)}"
        ) from None
    arr.setflags(write=False)
    return arr


def _cholesky(name: str, P: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(P)):
        raise FilterError(f"{name}: covariance became non-finite: {P}")
    try:
        return np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        raise FilterError(
            f"{name}: covariance is not positive definite, eigenvalues {np.linalg.eigvalsh(P)}"
        ) from None


class MerweSigmaPoints:
    """Scaled sigma points of van der Merwe (2004): 2n+1 points and their weights.

    With lambda = alpha^2 (n + kappa) - n the points are x and x +- sqrt(n + lambda) L_i,
    L_i the columns of the lower Cholesky factor of P; Wm_0 = lambda / (n + lambda),
    Wc_0 = Wm_0 + 1 - alpha^2 + beta, and 1 / (2 (n + lambda)) for all others.

    Parameters
    ----------
    n : int, >= 1
        State dimension.
    alpha : float, > 0
        Spread of the points. The default 1 with kappa = 0 gives lambda = 0: every mean
        weight is >= 0 (no negative centre weight to spoil positive definiteness), points at
        sqrt(n) standard deviations.
    beta : float, >= 0
        Prior knowledge of the distribution; 2 is optimal for a Gaussian.
    kappa : float, n + kappa > 0
        Secondary scaling.
    """

    def __init__(self, n: int, alpha: float = 1.0, beta: float = 2.0, kappa: float = 0.0):
        if not (isinstance(n, int | np.integer) and n >= 1):
            raise ValueError(f"n: must be an integer >= 1, got {n!r}")
        if not (np.isfinite(alpha) and alpha > 0):
            raise ValueError(f"alpha: must be a finite number > 0, got {alpha!r}")
        if not (np.isfinite(beta) and beta >= 0):
            raise ValueError(f"beta: must be a finite number >= 0, got {beta!r}")
        if not (np.isfinite(kappa) and n + kappa > 0):
            raise ValueError(f"kappa: must be finite with n + kappa > 0, got {kappa!r}")
        self.n, self.alpha, self.beta, self.kappa = int(n), float(alpha), float(beta), float(kappa)
        lam = self.alpha**2 * (self.n + self.kappa) - self.n
        self.lambda_ = lam
        self._scale = np.sqrt(self.n + lam)
        wm = np.full(2 * self.n + 1, 0.5 / (self.n + lam))
        wc = wm.copy()
        wm[0] = lam / (self.n + lam)
        wc[0] = wm[0] + 1.0 - self.alpha**2 + self.beta
        wm.setflags(write=False)
        wc.setflags(write=False)
        self.Wm, self.Wc = wm, wc

    @property
    def num_points(self) -> int:
        """2n + 1."""
        return 2 * self.n + 1

    def sigma_points(self, x: np.ndarray, P: np.ndarray) -> np.ndarray:
        """Sigma points (2n+1, n) of mean x : (n,) and covariance P : (n, n).

        Raises FilterError if P is not positive definite or not finite.
        """
        return self._points(x, _cholesky("P", P))

    def _points(self, x: np.ndarray, chol: np.ndarray) -> np.ndarray:
        offsets = self._scale * chol.T  # rows are the scaled columns of L
        return np.concatenate((x[None, :], x + offsets, x - offsets))


def _default_residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a - b


def _default_mean(sigmas: np.ndarray, weights: np.ndarray) -> np.ndarray:
    return weights @ sigmas


class UnscentedKalmanFilter:
    """Unscented Kalman filter with additive process and measurement noise.

    Parameters
    ----------
    fx : callable(sigmas (2n+1, n), dt [s], **fx_args) -> (2n+1, n)
        Process model, vectorized over the sigma points.
    hx : callable(sigmas (2n+1, n), **hx_args) -> (2n+1, m)
        Measurement model, vectorized over the sigma points.
    Q : (n, n) SPD
        Process noise covariance added per `predict` (a different one can be passed there).
    R : (m, m) SPD
        Measurement noise covariance (a different one can be passed to `update`).
    x0 : (n,)
        Initial mean.
    P0 : (n, n) SPD
        Initial covariance.
    points : MerweSigmaPoints
        Sigma-point scheme with `points.n == n`.
    residual_z : callable(a (..., m), b (m,)) -> (..., m), optional
        Measurement difference a - b (e.g. wrapping angles); default plain subtraction.
    mean_z : callable(Z (2n+1, m), Wm (2n+1,)) -> (m,), optional
        Weighted mean of measurement sigma points; default `Wm @ Z`.

    Attributes
    ----------
    x, P : the current estimate (posterior after `update`, prior after `predict`).
    x_prior, P_prior, x_post, P_post : copies kept by the last predict and update.
    y : (m,) innovation, S : (m, m) innovation covariance, K : (n, m) gain,
    nis : float, y^T S^-1 y, log_likelihood : float, log N(y; 0, S); NaN before any update.
    """

    def __init__(
        self,
        fx: Callable[..., np.ndarray],
        hx: Callable[..., np.ndarray],
        Q: Any,
        R: Any,
        x0: Any,
        P0: Any,
        points: MerweSigmaPoints,
        residual_z: ResidualFn | None = None,
        mean_z: MeanFn | None = None,
    ):
        if not isinstance(points, MerweSigmaPoints):
            raise ValueError(f"points: must be a MerweSigmaPoints, got {type(points).__name__}")
        n = points.n
        self.fx, self.hx, self.points = fx, hx, points
        self._x = finite_array("x0", x0, (n,))
        self._P = check_spd("P0", P0, n).copy()
        self._chol = np.linalg.cholesky(self._P)  # lower factor of _P, kept with it
        self._Q = check_spd("Q", Q, n)
        shape = np.shape(R)
        if len(shape) != 2 or shape[0] != shape[1] or shape[0] < 1:
            raise ValueError(f"R: must be a square (m, m) matrix with m >= 1, got shape {shape}")
        self.dim_z = int(shape[0])
        self._R = check_spd("R", R, self.dim_z)
        self.residual_z: ResidualFn = residual_z or _default_residual
        self.mean_z: MeanFn = mean_z or _default_mean
        self.x_prior, self.P_prior = self._x.copy(), self._P.copy()
        self.x_post, self.P_post = self._x.copy(), self._P.copy()
        self.y = np.full(self.dim_z, np.nan)
        self.S = np.full((self.dim_z, self.dim_z), np.nan)
        self.K = np.full((n, self.dim_z), np.nan)
        self.nis = float("nan")
        self.log_likelihood = float("nan")

    # -- state --------------------------------------------------------------------------

    @property
    def dim_x(self) -> int:
        return self.points.n

    @property
    def x(self) -> np.ndarray:
        """Current mean (n,) (a copy)."""
        return self._x.copy()

    @property
    def P(self) -> np.ndarray:
        """Current covariance (n, n) (a copy)."""
        return self._P.copy()

    @property
    def Q(self) -> np.ndarray:
        return self._Q

    @Q.setter
    def Q(self, value: Any) -> None:
        self._Q = check_spd("Q", value, self.dim_x)

    @property
    def R(self) -> np.ndarray:
        return self._R

    @R.setter
    def R(self, value: Any) -> None:
        self._R = check_spd("R", value, self.dim_z)

    def reset(self, x0: Any, P0: Any) -> None:
        """Restart from mean x0 : (n,) and covariance P0 : (n, n) SPD."""
        n = self.dim_x
        x, P = finite_array("x0", x0, (n,)), check_spd("P0", P0, n).copy()
        self._x, self._P, self._chol = x, P, np.linalg.cholesky(P)
        self.x_prior, self.P_prior = x.copy(), P.copy()
        self.x_post, self.P_post = x.copy(), P.copy()
        self.y[:] = np.nan
        self.S[:] = np.nan
        self.K[:] = np.nan
        self.nis = self.log_likelihood = float("nan")

    def set_estimate(self, x: Any, P: Any) -> None:
        """Replace the mean x : (n,) and covariance P : (n, n) SPD, keeping the last update's
        diagnostics (y, S, K, nis, log_likelihood) and the prior / posterior copies (for a
        correction of part of the state, e.g. a reset of some states)."""
        n = self.dim_x
        x, P = finite_array("x", x, (n,)), check_spd("P", P, n).copy()
        self._x, self._P, self._chol = x, P, np.linalg.cholesky(P)

    # -- filter steps ---------------------------------------------------------------------

    def predict(self, dt: float, Q: Any = None, **fx_args: Any) -> None:
        """Propagate the estimate through `fx` over dt [s] and add Q (or the one given).

        Raises FilterError if the propagated points or the covariance are not finite or the
        covariance is not positive definite; the filter is then left unchanged.
        """
        Qk = self._Q if Q is None else check_spd("Q", Q, self.dim_x)
        sigmas = self.points._points(self._x, self._chol)
        propagated = np.asarray(self.fx(sigmas, dt, **fx_args), dtype=np.float64)
        if propagated.shape != sigmas.shape:
            raise ValueError(f"fx: must return shape {sigmas.shape}, got {propagated.shape}")
        if not np.all(np.isfinite(propagated)):
            raise FilterError(f"predict: fx returned non-finite sigma points\n{propagated}")
        Wm, Wc = self.points.Wm, self.points.Wc
        x = Wm @ propagated
        d = propagated - x
        P = (d.T * Wc) @ d + Qk
        P = 0.5 * (P + P.T)
        chol = _cholesky("predict", P)
        self._x, self._P, self._chol = x, P, chol
        self.x_prior, self.P_prior = x.copy(), P.copy()

    def update(
        self,
        z: Any,
        R: Any = None,
        hold: slice | None = None,
        hold_above: float = np.inf,
        **hx_args: Any,
    ) -> None:
        """Correct the estimate with the measurement z : (m,) (R : (m, m) to override).

        `z=None` does nothing (no measurement this step). `hold` (a slice of the state): if
        the NIS exceeds `hold_above`, those states keep their prior (their gain rows are
        zeroed; the Joseph form keeps P right for the gain applied). Stores y, S, K (the gain
        applied), nis and log_likelihood. Raises FilterError (filter unchanged) on a
        non-finite or indefinite innovation or posterior covariance.
        """
        if z is None:
            return
        m = self.dim_z
        z = finite_array("z", z, (m,))
        Rk = self._R if R is None else check_spd("R", R, m)
        chol = self._chol
        sigmas = self.points._points(self._x, chol)
        Z = np.asarray(self.hx(sigmas, **hx_args), dtype=np.float64)
        if Z.shape != (sigmas.shape[0], m):
            raise ValueError(f"hx: must return shape {(sigmas.shape[0], m)}, got {Z.shape}")
        if not np.all(np.isfinite(Z)):
            raise FilterError(f"update: hx returned non-finite values\n{Z}")
        Wm, Wc = self.points.Wm, self.points.Wc
        z_hat = self.mean_z(Z, Wm)
        r = self.residual_z(Z, z_hat)
        dx = sigmas - self._x
        S = (r.T * Wc) @ r + Rk
        S = 0.5 * (S + S.T)
        Pxz = (dx.T * Wc) @ r
        chol_S = _cholesky("innovation", S)
        # K = Pxz S^-1 through the Cholesky factor of S
        K = np.linalg.solve(chol_S.T, np.linalg.solve(chol_S, Pxz.T)).T
        y = self.residual_z(z, z_hat)
        w = np.linalg.solve(chol_S, y)
        nis = float(w @ w)
        if hold is not None and nis > hold_above:
            K = K.copy()
            K[hold] = 0.0
        # Joseph form with H = Pxz^T P^-1 and R_eff = S - H P H^T (see the module docstring)
        HT = np.linalg.solve(chol.T, np.linalg.solve(chol, Pxz))  # P^-1 Pxz, (n, m)
        H = HT.T
        R_eff = S - Pxz.T @ HT
        R_eff = 0.5 * (R_eff + R_eff.T)
        A = np.eye(self.dim_x) - K @ H
        P = A @ self._P @ A.T + K @ R_eff @ K.T
        P = 0.5 * (P + P.T)
        chol_post = _cholesky("update", P)
        x = self._x + K @ y
        if not np.all(np.isfinite(x)):
            raise FilterError(f"update: the posterior mean became non-finite: {x}")
        self.nis = nis
        log_det = 2.0 * float(np.sum(np.log(np.diag(chol_S))))
        self.log_likelihood = -0.5 * (self.nis + log_det + m * np.log(2.0 * np.pi))
        self._x, self._P, self._chol = x, P, chol_post
        self.x_post, self.P_post = x.copy(), P.copy()
        self.y, self.S, self.K = y, S, K
