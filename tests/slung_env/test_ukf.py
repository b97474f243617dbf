"""The UKF mechanics: equal to the Kalman filter on a linear-Gaussian system, sigma-point
moments, covariance safety, and input checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from slung_env.sensing.ukf import FilterError, MerweSigmaPoints, UnscentedKalmanFilter


def _random_spd(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    A = rng.standard_normal((n, n))
    return scale * (A @ A.T + n * np.eye(n))


def _linear_system(rng):
    dt = 0.1
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    F[2, 3] = 0.05  # a coupling, so F is not block-diagonal
    H = np.array([[1.0, 0.0, 0.0, 0.0], [0.3, 1.0, 0.0, 0.2]])
    return F, H, _random_spd(rng, 4, 1e-3), _random_spd(rng, 2, 1e-2), _random_spd(rng, 4)


@pytest.mark.parametrize(("alpha", "beta", "kappa"), [(1.0, 2.0, 0.0), (0.5, 2.0, 1.0)])
def test_ukf_equals_kalman_filter_on_linear_gaussian_system(alpha, beta, kappa):
    rng = np.random.default_rng(3)
    F, H, Q, R, P0 = _linear_system(rng)
    x0 = rng.standard_normal(4)
    ukf = UnscentedKalmanFilter(
        fx=lambda s, dt: s @ F.T,
        hx=lambda s: s @ H.T,
        Q=Q,
        R=R,
        x0=x0,
        P0=P0,
        points=MerweSigmaPoints(4, alpha, beta, kappa),
    )
    x, P = x0.copy(), P0.copy()
    for k in range(60):
        x, P = F @ x, F @ P @ F.T + Q
        ukf.predict(0.1)
        np.testing.assert_allclose(ukf.x_prior, x, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ukf.P_prior, P, rtol=0, atol=1e-10 * np.abs(P).max())
        if k % 3 == 2:
            continue  # some steps without a measurement
        z = H @ x + rng.standard_normal(2)
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        y = z - H @ x
        x = x + K @ y
        P = (np.eye(4) - K @ H) @ P
        ukf.update(z)
        np.testing.assert_allclose(ukf.x, x, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ukf.P, P, rtol=0, atol=1e-10 * np.abs(P).max())
        np.testing.assert_allclose(ukf.S, S, rtol=1e-10)
        np.testing.assert_allclose(ukf.K, K, rtol=0, atol=1e-10)
        assert ukf.nis == pytest.approx(float(y @ np.linalg.solve(S, y)), rel=1e-10)
        assert ukf.log_likelihood == pytest.approx(
            multivariate_normal(np.zeros(2), S).logpdf(y), rel=1e-10
        )


@pytest.mark.parametrize(
    ("n", "alpha", "beta", "kappa", "tol"),
    [
        (4, 1.0, 2.0, 0.0, 1e-12),
        (3, 0.5, 0.0, 1.0, 1e-12),
        (1, 1.0, 2.0, 2.0, 1e-12),
        # the textbook alpha = 1e-3 puts Wm_0 = -1e6: moments survive only to ~1e-10
        (4, 1e-3, 2.0, 0.0, 1e-8),
    ],
)
def test_sigma_points_reproduce_mean_and_covariance(n, alpha, beta, kappa, tol):
    rng = np.random.default_rng(n)
    points = MerweSigmaPoints(n, alpha, beta, kappa)
    assert points.num_points == 2 * n + 1
    assert points.Wm.sum() == pytest.approx(1.0, abs=tol)
    lam = alpha**2 * (n + kappa) - n
    assert points.Wc[0] == pytest.approx(lam / (n + lam) + 1 - alpha**2 + beta)
    x, P = rng.standard_normal(n), _random_spd(rng, n)
    X = points.sigma_points(x, P)
    assert X.shape == (2 * n + 1, n)
    mean = points.Wm @ X
    np.testing.assert_allclose(mean, x, atol=1e3 * tol)
    d = X - x
    np.testing.assert_allclose((d.T * points.Wc) @ d, P, atol=1e3 * tol * np.abs(P).max())
    # the unscented transform is exact for a quadratic: E[x0^2] = mu^2 + P00
    assert points.Wm @ X[:, 0] ** 2 == pytest.approx(x[0] ** 2 + P[0, 0], rel=1e3 * tol)


def test_default_points_have_nonnegative_weights():
    points = MerweSigmaPoints(4)
    assert np.all(points.Wm >= 0) and np.all(points.Wc >= 0)


def _make(**overrides):
    kwargs = dict(
        fx=lambda s, dt: s,
        hx=lambda s: s[:, :1],
        Q=np.eye(2),
        R=np.eye(1),
        x0=np.zeros(2),
        P0=np.eye(2),
        points=MerweSigmaPoints(2),
    )
    kwargs.update(overrides)
    return UnscentedKalmanFilter(**kwargs)


_NAN = np.array([[np.nan, 0.0], [0.0, 1.0]])
_BAD_COVARIANCES = [
    ("Q", np.array([[1.0, 0.5], [0.0, 1.0]]), "symmetric"),
    ("P0", np.array([[1.0, 0.5], [0.0, 1.0]]), "symmetric"),
    ("Q", -np.eye(2), "positive definite"),
    ("P0", np.diag([1.0, 0.0]), "positive definite"),
    ("R", -np.eye(1), "positive definite"),
    ("Q", _NAN, "finite"),
    ("P0", _NAN, "finite"),
    ("R", np.array([[np.nan]]), "finite"),
    ("Q", np.eye(3), "shape"),
    ("P0", np.eye(1), "shape"),
    ("R", np.ones((1, 2)), "shape"),
]


@pytest.mark.parametrize(("name", "value", "match"), _BAD_COVARIANCES)
def test_bad_covariances_raise(name, value, match):
    with pytest.raises(ValueError, match=rf"^{name}: .*{match}"):
        _make(**{name: value})


def test_bad_covariance_messages_name_field_and_range():
    with pytest.raises(ValueError, match=r"Q: must be symmetric positive definite"):
        _make(Q=np.diag([1.0, 0.0]))
    with pytest.raises(ValueError, match=r"P0: expected shape \(2, 2\)"):
        _make(P0=np.eye(3))
    with pytest.raises(ValueError, match="R: must be a square"):
        _make(R=np.ones(3))
    with pytest.raises(ValueError, match="x0: expected shape"):
        _make(x0=np.zeros(3))
    with pytest.raises(ValueError, match="points"):
        _make(points="merwe")
    ukf = _make()
    with pytest.raises(ValueError, match="Q: must be symmetric positive definite"):
        ukf.predict(0.1, Q=-np.eye(2))
    with pytest.raises(ValueError, match="z: expected shape"):
        ukf.update(np.zeros(2))
    with pytest.raises(ValueError, match="z: must be finite"):
        ukf.update(np.array([np.nan]))


@pytest.mark.parametrize(
    ("args", "match"),
    [((0,), "n:"), ((2, 0.0), "alpha"), ((2, 1.0, -1.0), "beta"), ((2, 1.0, 2.0, -2.0), "kappa")],
)
def test_bad_sigma_point_parameters_raise(args, match):
    with pytest.raises(ValueError, match=match):
        MerweSigmaPoints(*args)


def test_non_finite_propagation_raises_and_leaves_filter_unchanged():
    ukf = _make(fx=lambda s, dt: s * np.nan)
    x, P = ukf.x, ukf.P
    with pytest.raises(FilterError, match="non-finite"):
        ukf.predict(0.1)
    np.testing.assert_array_equal(ukf.x, x)
    np.testing.assert_array_equal(ukf.P, P)


def test_update_none_does_nothing():
    ukf = _make()
    ukf.predict(0.1)
    x, P = ukf.x, ukf.P
    ukf.update(None)
    np.testing.assert_array_equal(ukf.x, x)
    np.testing.assert_array_equal(ukf.P, P)
    assert np.isnan(ukf.nis)


def test_posterior_stays_symmetric_positive_definite_with_a_very_precise_measurement():
    """P = 1e4 I measured with R = 1e-8 (condition 1e12): P+ stays symmetric and SPD."""
    H = np.array([[1.0, 1e-3, 0.0, 0.0]])
    ukf = UnscentedKalmanFilter(
        fx=lambda s, dt: s,
        hx=lambda s: s @ H.T,
        Q=1e-10 * np.eye(4),
        R=np.array([[1e-8]]),
        x0=np.zeros(4),
        P0=1e4 * np.eye(4),
        points=MerweSigmaPoints(4),
    )
    for _ in range(20):
        ukf.predict(0.1)
        ukf.update(np.array([1.0]))
        P = ukf.P
        np.testing.assert_array_equal(P, P.T)
        np.linalg.cholesky(P)
        assert H[0] @ P @ H[0] < 1e-8
    assert ukf.x @ H[0] == pytest.approx(1.0, abs=1e-6)


def test_residual_and_mean_hooks_handle_a_wrapped_angle():
    """A bearing measured at +pi - 0.01 of a state at -pi + 0.01: with wrapping hooks the
    innovation is -0.02 rad (not 2 pi - 0.02) and the estimate barely moves."""

    def wrap(a, b):
        return (a - b + np.pi) % (2.0 * np.pi) - np.pi

    def circular_mean(Z, Wm):
        return np.array([np.arctan2(Wm @ np.sin(Z[:, 0]), Wm @ np.cos(Z[:, 0]))])

    x0 = np.array([-np.pi + 0.01])
    ukf = UnscentedKalmanFilter(
        fx=lambda s, dt: s,
        hx=lambda s: s,
        Q=np.array([[1e-6]]),
        R=np.array([[1e-4]]),
        x0=x0,
        P0=np.array([[1e-4]]),
        points=MerweSigmaPoints(1),
        residual_z=wrap,
        mean_z=circular_mean,
    )
    ukf.update(np.array([np.pi - 0.01]))
    assert ukf.y[0] == pytest.approx(-0.02, abs=1e-6)
    assert ukf.x[0] == pytest.approx(-np.pi + 0.01 - 0.01, abs=1e-4)  # half-way, wrapped
    assert ukf.nis == pytest.approx(0.02**2 / 2e-4, rel=1e-3)


def test_set_estimate_replaces_the_state_and_keeps_the_update_diagnostics():
    """`set_estimate` (the load UKF's wind reset) swaps x and P, checked as at construction,
    and leaves the last update's y, S, K, NIS and the prior/posterior copies as they were."""
    ukf = _make()
    ukf.predict(0.1)
    ukf.update(np.zeros(ukf.dim_z))
    diagnostics = (ukf.y.copy(), ukf.S.copy(), ukf.K.copy(), ukf.nis, ukf.x_post.copy())
    n = ukf.dim_x
    ukf.set_estimate(np.arange(n, dtype=float), 2.0 * np.eye(n))
    np.testing.assert_array_equal(ukf.x, np.arange(n))
    np.testing.assert_array_equal(ukf.P, 2.0 * np.eye(n))
    for before, after in zip(diagnostics, (ukf.y, ukf.S, ukf.K, ukf.nis, ukf.x_post), strict=True):
        np.testing.assert_array_equal(before, after)
    ukf.predict(0.1)  # the new factor is used: sigma points from 2 I
    with pytest.raises(ValueError, match="P: must be symmetric positive definite"):
        ukf.set_estimate(np.zeros(n), -np.eye(n))
    with pytest.raises(ValueError, match="x: must be finite"):
        ukf.set_estimate(np.full(n, np.nan), np.eye(n))
