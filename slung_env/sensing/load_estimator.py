"""The paper's vision-based load estimator (Secs. 5.1-5.2): a UKF on the swing angles.

State and geometry
------------------
x = [theta_w, phi_w, theta_w_dot, phi_w_dot] : (4,) [rad, rad, rad/s, rad/s]. The load sits
at R_l = R_h + R_ha + L n(theta, phi), n = [sin th cos ph, sin ph, cos th cos ph] (NED, a 2-1
rotation about the hook; hanging straight down is x = 0), R_h the vehicle's centre of mass,
R_ha = C r_ha the hook offset rotated to NED.

The point L n is the centre of the white lid on top of the bucket: that is what the camera
sees and what the detector returns (Sec. 5.2), and the line ends there, so `length` defaults
to the cable length, 46 ft = 14.021 m (Sec. 4). The dynamics also use it: the bucket's centre
of mass hangs 0.125 m lower, a 0.45 % longer pendulum, one of the unmodelled effects the
process noise covers.

Process model (Sec. 5.1)
------------------------
A point mass on a rigid rod whose pivot (the hook) accelerates with a = (a_x, a_y, a_z) NED,
gravity g along +z. With s = sin, c = cos and L the length, the Lagrangian
    T = 1/2 |v_h + L dn/dt|^2,  V = -g (z_h + L c(th) c(ph))   (per unit mass)
gives (n_th = dn/dth, n_ph = dn/dph are orthogonal, |n_th| = c(ph), |n_ph| = 1)

    L c(ph) th'' = -a_x c(th) + (a_z - g) s(th) + 2 L s(ph) th' ph'                  (exact)
    L ph''       =  a_x s(th) s(ph) - a_y c(ph) + (a_z - g) c(th) s(ph) - L s(ph) c(ph) th'^2

The paper's eqs. 58-59 (`model="paper"`) have the same forcing terms but multiply the first
by c(ph) instead of dividing by it, and drop the velocity products 2 tan(ph) th' ph' and
-s(ph) c(ph) th'^2; they agree with the exact form to first order in the angles only.
The hook acceleration is held constant over each `predict` step (dt = the 0.01 s
flight-control period) and the equations are integrated by RK4 (`substeps` per step),
compiled with numba over the 2n+1 sigma points.

Load velocity (Sec. 5.1): dR_l/dt = dR_h/dt + dR_ha/dt + L [n_th n_ph] [th', ph']^T with
    [n_th n_ph] = [[ c(th) c(ph), -s(th) s(ph)],
                   [ 0,            c(ph)      ],
                   [-s(th) c(ph), -c(th) s(ph)]],
which is the paper's matrix: it is right as printed (checked against finite differences in
the tests).

Measurement model (eq. 60) and residual
---------------------------------------
The camera's unit vector to the lid, body frame: z = d / |d|, d = C^T L n + r_ha - r_hc, C the
body -> NED rotation of the navigation attitude, r_ha and r_hc the hook and camera offsets
from the centre of mass (body). A unit 3-vector has two degrees of freedom, so the update
works in a 2-D chart of the sphere centred on the measured vector u: each predicted unit
vector v is mapped by the logarithm map to its angular offset from u,
    r(v) = atan2(|w|, u.v) / |w| [w.e1, w.e2],  w = v - (u.v) u,
in radians along an orthonormal tangent basis (e1 = body x projected normal to u, e2 = u x e1,
so e1, e2 are the image's forward and right directions for a downward camera). The
measurement is then exactly 0 in this chart, R is a regular 2 x 2 angular covariance
[rad^2], and nothing is singular (a 3-vector residual with a 3 x 3 R singular along u would
need a pseudo-inverse and leaves the normalization constraint in the innovation).

Noise defaults (E, see `LoadEstimatorParams`)
---------------------------------------------
- R: sigma = rho sqrt(e_px^2 + j^2) per axis, rho = 57.5 deg / 1360 px = 0.738 mrad/px,
  e_px = 1 px (the argmax pixel's quantization and calibration), j = 1 px detector jitter:
  1.04 mrad (14.6 mm at the load).
- Q: white noise on the two swing accelerations, PSD q = 1e-4 rad^2/s^3, i.e. the swing
  rate wanders 0.01 rad/s in a second. Bucket drag at 3-5 m/s airspeed is 0.2-0.6 N, i.e.
  0.004-0.012 rad/s^2 varying with gusts over about a second; the lumped flexible line and
  the lid-vs-centre-of-mass length error add ~3e-4 rad/s^2 at a 0.1 rad swing; the navigation
  acceleration noise (0.005 m/s^2/sqrt(Hz) / L) adds 1e-7 rad^2/s^3. Discretized as the
  integrated white acceleration: Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]].
- P0: 20 deg on the angles (at start the load may hang anywhere in a 20 deg cone) and
  0.3 rad/s on the rates (a 20 deg swing at omega = sqrt(g/L) = 0.84 rad/s).
These defaults pass the Monte Carlo consistency test (NEES, NIS) on truth generated with
the same Q and R; against the world simulator they are a starting point to tune.

Navigation errors bias the estimate (the paper's Fig. 13): a tilt error eps of the attitude
rotates both the measurement's body -> NED conversion and the INS's gravity compensation by
the same eps, so the filter sees a consistent world tilted by eps and the lid estimate moves
by L eps x n (for a hanging load L (eps_y, -eps_x): 7.3 cm = 0.24 ft per 0.3 deg). An
acceleration error b (e.g. accelerometer bias) conflicts with the camera instead and leaves
on average -0.0385 s^2 x b, 0.8 mm for 2 mg: 1/37 of the L b / g the pendulum alone would
settle to. (In a real aided INS a horizontal accelerometer bias and the tilt error are
coupled, the tilt settling near b / g; `navigation` draws them independently.) Both are
measured in tests/slung_env/test_load_estimator.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from numba import njit

from slung_env._validation import positive, vector3
from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.ukf import MerweSigmaPoints, UnscentedKalmanFilter
from slung_env.units import FT

SwingModel = Literal["exact", "paper"]
STATE_SIZE = 4
MEASUREMENT_SIZE = 2


def _model_flag(model: str) -> bool:
    if model not in get_args(SwingModel):
        raise ValueError(f"model: must be one of {get_args(SwingModel)}, got {model!r}")
    return model == "exact"


# -- process model ----------------------------------------------------------------------------


@njit(cache=True)
def _swing_rhs(th, ph, thd, phd, ax, ay, az, length, g, exact):  # pragma: no cover - numba
    st, ct = np.sin(th), np.cos(th)
    sp, cp = np.sin(ph), np.cos(ph)
    forcing_th = ((az - g) * st - ax * ct) / length
    forcing_ph = (ax * st * sp - ay * cp + (az - g) * ct * sp) / length
    if exact:
        thdd = forcing_th / cp + 2.0 * (sp / cp) * thd * phd
        phdd = forcing_ph - sp * cp * thd * thd
    else:
        thdd = cp * forcing_th
        phdd = forcing_ph
    return thdd, phdd


@njit(cache=True)
def _rk4(x, a, dt, length, g, exact, substeps):  # pragma: no cover - numba
    out = np.empty_like(x)
    _rk4_into(x, a, dt, length, g, exact, substeps, out)
    return out


@njit(cache=True)
def _rk4_into(x, a, dt, length, g, exact, substeps, out):  # pragma: no cover - numba
    """RK4 of the swing states x (N, 4) over dt [s] with the hook acceleration a (3,) held,
    `substeps` steps; writes out (N, 4)."""
    h = dt / substeps
    ax, ay, az = a[0], a[1], a[2]
    for i in range(x.shape[0]):
        th, ph, thd, phd = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        for _ in range(substeps):
            k1a, k1b = _swing_rhs(th, ph, thd, phd, ax, ay, az, length, g, exact)
            k2a, k2b = _swing_rhs(
                th + 0.5 * h * thd,
                ph + 0.5 * h * phd,
                thd + 0.5 * h * k1a,
                phd + 0.5 * h * k1b,
                ax,
                ay,
                az,
                length,
                g,
                exact,
            )
            k3a, k3b = _swing_rhs(
                th + 0.5 * h * (thd + 0.5 * h * k1a),
                ph + 0.5 * h * (phd + 0.5 * h * k1b),
                thd + 0.5 * h * k2a,
                phd + 0.5 * h * k2b,
                ax,
                ay,
                az,
                length,
                g,
                exact,
            )
            k4a, k4b = _swing_rhs(
                th + h * (thd + 0.5 * h * k2a),
                ph + h * (phd + 0.5 * h * k2b),
                thd + h * k3a,
                phd + h * k3b,
                ax,
                ay,
                az,
                length,
                g,
                exact,
            )
            th_new = th + h * thd + h * h / 6.0 * (k1a + k2a + k3a)
            ph_new = ph + h * phd + h * h / 6.0 * (k1b + k2b + k3b)
            thd += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
            phd += h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
            th, ph = th_new, ph_new
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = th, ph, thd, phd


@njit(cache=True)
def cholesky_lower(P, L):  # pragma: no cover - numba
    """L (n, n) <- the lower Cholesky factor of P (n, n); False (L partial) if P is not
    finite positive definite. No exception, so compiled batch loops can go on."""
    n = P.shape[0]
    for j in range(n):
        total = P[j, j]
        for k in range(j):
            total -= L[j, k] * L[j, k]
        if not total > 0.0:  # also catches NaN
            return False
        L[j, j] = np.sqrt(total)
        for i in range(j + 1, n):
            total = P[i, j]
            for k in range(j):
                total -= L[i, k] * L[j, k]
            L[i, j] = total / L[j, j]
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True)
def _predict_ticks(
    x, chol, accelerations, dt, Q, Wm, Wc, scale, length, g, exact, substeps, xs, Ps
):  # pragma: no cover - numba
    """The UKF predict of `UnscentedKalmanFilter.predict` with the swing model, for every
    row of accelerations (k, 3), compiled. Writes xs (k, 4) and Ps (k, 4, 4); returns False
    if a covariance stops being finite or positive definite (the caller then falls back to
    the checked path, or fails the episode). Allocation-free inside the loop: it runs at the
    flight-control rate for every env."""
    n = x.shape[0]
    points = 2 * n + 1
    sigmas = np.empty((points, n))
    propagated = np.empty((points, n))
    mean = x.copy()
    P = np.empty((n, n))
    factor = chol.copy()
    for k in range(accelerations.shape[0]):
        for j in range(n):
            sigmas[0, j] = mean[j]
        for i in range(n):
            for j in range(n):
                offset = scale * factor[j, i]  # the scaled columns of the factor
                sigmas[1 + i, j] = mean[j] + offset
                sigmas[1 + n + i, j] = mean[j] - offset
        _rk4_into(sigmas, accelerations[k], dt, length, g, exact, substeps, propagated)
        for j in range(n):
            total = 0.0
            for p in range(points):
                total += Wm[p] * propagated[p, j]
            mean[j] = total
        for a in range(n):
            for b in range(a, n):
                total = 0.0
                for p in range(points):
                    total += Wc[p] * (propagated[p, a] - mean[a]) * (propagated[p, b] - mean[b])
                P[a, b] = P[b, a] = total + 0.5 * (Q[a, b] + Q[b, a])
        if not cholesky_lower(P, factor):
            return False
        xs[k] = mean
        Ps[k] = P
    return True


@njit(cache=True)
def _forward(L, b, out):  # pragma: no cover - numba
    """out <- L^-1 b for lower-triangular L (n, n) and b (n, m)."""
    n = L.shape[0]
    for c in range(b.shape[1]):
        for i in range(n):
            total = b[i, c]
            for k in range(i):
                total -= L[i, k] * out[k, c]
            out[i, c] = total / L[i, i]


@njit(cache=True)
def _backward(L, b, out):  # pragma: no cover - numba
    """out <- L^-T b for lower-triangular L (n, n) and b (n, m)."""
    n = L.shape[0]
    for c in range(b.shape[1]):
        for i in range(n - 1, -1, -1):
            total = b[i, c]
            for k in range(i + 1, n):
                total -= L[k, i] * out[k, c]
            out[i, c] = total / L[i, i]


@njit(cache=True)
def swing_update(
    x, P, u, body_to_ned, hook_offset, camera_offset, length, Wm, Wc, scale, R, x_out, P_out
):  # pragma: no cover - numba
    """`LoadEstimator.update` compiled: the UKF update of the swing state with one camera
    unit vector u (3,) (body), eq. 60 in the tangent chart at u, Joseph form.

    x (4,), P (4, 4) the prior; body_to_ned (3, 3) of the navigation attitude; offsets (3,)
    [m] body; Wm, Wc, scale of the sigma points; R (2, 2). Writes x_out, P_out; returns
    (ok, nis); not ok (nothing written) if a covariance is not positive definite or a
    value not finite. Equal to the generic `UnscentedKalmanFilter.update` (tested).
    """
    n, m = 4, 2
    chol = np.empty((n, n))
    if not cholesky_lower(P, chol):
        return False, np.nan
    # tangent basis at u (`tangent_basis`)
    e1 = np.array([1.0 - u[0] * u[0], -u[0] * u[1], -u[0] * u[2]])
    if np.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2) < 0.4:
        e1 = np.array([-u[1] * u[0], 1.0 - u[1] * u[1], -u[1] * u[2]])
    ne = np.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
    e1 /= ne
    e2 = np.array(
        [u[1] * e1[2] - u[2] * e1[1], u[2] * e1[0] - u[0] * e1[2], u[0] * e1[1] - u[1] * e1[0]]
    )
    points = 2 * n + 1
    sigmas = np.empty((points, n))
    for j in range(n):
        sigmas[0, j] = x[j]
    for i in range(n):
        for j in range(n):
            offset = scale * chol[j, i]
            sigmas[1 + i, j] = x[j] + offset
            sigmas[1 + n + i, j] = x[j] - offset
    Z = np.empty((points, m))
    for p in range(points):
        th, ph = sigmas[p, 0], sigmas[p, 1]
        cp = np.cos(ph)
        dn0, dn1, dn2 = length * (np.sin(th) * cp), length * np.sin(ph), length * (np.cos(th) * cp)
        d = np.empty(3)
        for j in range(3):
            d[j] = dn0 * body_to_ned[0, j] + dn1 * body_to_ned[1, j] + dn2 * body_to_ned[2, j]
            d[j] += hook_offset[j] - camera_offset[j]
        nd = np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        v0, v1, v2 = d[0] / nd, d[1] / nd, d[2] / nd
        t0 = v0 * e1[0] + v1 * e1[1] + v2 * e1[2]
        t1 = v0 * e2[0] + v1 * e2[1] + v2 * e2[2]
        s = np.sqrt(t0 * t0 + t1 * t1)
        c = v0 * u[0] + v1 * u[1] + v2 * u[2]
        k = np.arctan2(s, c) / max(s, 1e-300) if s > 1e-12 else 1.0
        Z[p, 0], Z[p, 1] = t0 * k, t1 * k
    z_hat = Wm @ Z
    r = Z - z_hat
    dx = sigmas - x
    S = (r.T * Wc) @ r + R
    S = 0.5 * (S + S.T)
    Pxz = (dx.T * Wc) @ r  # (n, m)
    chol_S = np.empty((m, m))
    if not cholesky_lower(S, chol_S):
        return False, np.nan
    tmp, KT = np.empty((m, n)), np.empty((m, n))
    _forward(chol_S, np.ascontiguousarray(Pxz.T), tmp)
    _backward(chol_S, tmp, KT)
    K = KT.T  # Pxz S^-1
    y = -z_hat
    tmp2, HT = np.empty((n, m)), np.empty((n, m))
    _forward(chol, Pxz, tmp2)
    _backward(chol, tmp2, HT)  # P^-1 Pxz
    H = HT.T
    R_eff = S - Pxz.T @ HT
    R_eff = 0.5 * (R_eff + R_eff.T)
    A = np.eye(n) - K @ H
    P_new = A @ P @ A.T + K @ R_eff @ K.T
    P_new = 0.5 * (P_new + P_new.T)
    if not cholesky_lower(P_new, chol):
        return False, np.nan
    x_new = x + K @ y
    if not np.all(np.isfinite(x_new)):
        return False, np.nan
    w = np.empty((m, 1))
    _forward(chol_S, y.reshape(m, 1), w)
    x_out[:] = x_new
    P_out[:, :] = P_new
    return True, w[0, 0] ** 2 + w[1, 0] ** 2


def swing_dynamics(
    x: Any,
    hook_acceleration: Any,
    length: float,
    gravity: float,
    model: SwingModel = "exact",
) -> np.ndarray:
    """Time derivative (4,) of the swing state x : (4,) (module docstring equations).

    hook_acceleration : (3,) [m/s^2] NED; length [m]; gravity [m/s^2].
    """
    exact = _model_flag(model)
    th, ph, thd, phd = np.asarray(x, dtype=np.float64)
    a = np.asarray(hook_acceleration, dtype=np.float64)
    thdd, phdd = _swing_rhs(th, ph, thd, phd, a[0], a[1], a[2], float(length), gravity, exact)
    return np.array([thd, phd, thdd, phdd])


def propagate_swing(
    x: Any,
    hook_acceleration: Any,
    dt: float,
    length: float,
    gravity: float,
    model: SwingModel = "exact",
    substeps: int = 1,
) -> np.ndarray:
    """RK4 step(s) of the swing states x : (N, 4) or (4,) over dt [s], a held constant.

    This is the filter's process model `fx`; returns the same shape as x.
    """
    exact = _model_flag(model)
    if not (isinstance(substeps, int | np.integer) and substeps >= 1):
        raise ValueError(f"substeps: must be an integer >= 1, got {substeps!r}")
    arr = np.asarray(x, dtype=np.float64)
    batch = np.ascontiguousarray(arr.reshape(-1, STATE_SIZE))
    a = np.ascontiguousarray(hook_acceleration, dtype=np.float64)
    out = _rk4(batch, a, float(dt), float(length), float(gravity), exact, int(substeps))
    return out.reshape(arr.shape)


# -- geometry ---------------------------------------------------------------------------------


def swing_direction(angles: Any) -> np.ndarray:
    """Unit vector n (..., 3) NED from the hook to the load for angles (..., 2) [rad]."""
    a = np.asarray(angles, dtype=np.float64)
    th, ph = a[..., 0], a[..., 1]
    cp = np.cos(ph)
    return np.stack((np.sin(th) * cp, np.sin(ph), np.cos(th) * cp), axis=-1)


def swing_jacobian(angles: Any) -> np.ndarray:
    """dn/d(theta, phi) (3, 2) at angles (2,) [rad]: the matrix of Sec. 5.1's load velocity."""
    th, ph = np.asarray(angles, dtype=np.float64)
    st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    return np.array([[ct * cp, -st * sp], [0.0, cp], [-st * cp, -ct * sp]])


def predicted_unit_vector(
    x: np.ndarray,
    body_to_ned: np.ndarray,
    hook_offset: np.ndarray,
    camera_offset: np.ndarray,
    length: float,
) -> np.ndarray:
    """Eq. 60: camera -> lid unit vectors (N, 3), body frame, for swing states x : (N, 4).

    body_to_ned : (3, 3) C; hook_offset, camera_offset : (3,) [m] body; length [m].
    """
    d_ned = length * swing_direction(x[:, :2])
    d = d_ned @ body_to_ned + (hook_offset - camera_offset)  # rows: C^T d_ned + r_ha - r_hc
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def tangent_basis(u: np.ndarray) -> np.ndarray:
    """Orthonormal basis (2, 3) of the plane normal to the unit vector u : (3,), body frame.

    e1 is body x projected normal to u (body y if u is within ~25 deg of body x), e2 = u x e1.
    """
    e1 = np.array([1.0, 0.0, 0.0]) - u[0] * u
    if np.linalg.norm(e1) < 0.4:
        e1 = np.array([0.0, 1.0, 0.0]) - u[1] * u
    e1 /= np.linalg.norm(e1)
    e2 = np.array(
        [u[1] * e1[2] - u[2] * e1[1], u[2] * e1[0] - u[0] * e1[2], u[0] * e1[1] - u[1] * e1[0]]
    )
    return np.stack((e1, e2))


def angular_offset(v: np.ndarray, u: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Logarithm map (N, 2) [rad] of unit vectors v : (N, 3) at u : (3,) in `basis` (2, 3).

    The components of the rotation vector that takes u to v, along the basis vectors.
    """
    t = v @ basis.T  # (N, 2): w . e_i, since e_i is normal to u
    s = np.sqrt(np.sum(t * t, axis=1))
    c = v @ u
    angle = np.arctan2(s, c)
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 1.0)
    return t * scale[:, None]


# -- the estimator ----------------------------------------------------------------------------


@dataclass(frozen=True)
class LoadEstimatorParams:
    """The load UKF (Secs. 5.1-5.2); noise reasoning in the module docstring."""

    # [m] hook to the lid centre the camera sees = the line length, 46 ft; Sec. 4
    length: float = 46.0 * FT
    # [m/s^2] standard gravity, as the world (sim.world.WorldParams)
    gravity: float = 9.80665
    # process model: the exact pendulum, or the paper's eqs. 58-59
    model: SwingModel = "exact"
    # RK4 sub-steps per predict; E: at dt = 0.01 s one step errs < 1e-9 rad over 20 s
    substeps: int = 1
    # [rad^2/s^3] white swing-acceleration noise PSD q; E: drag, line flexibility, nav noise
    swing_acceleration_psd: float = 1.0e-4
    # [rad] horizontal field of view; E: 8 mm lens on the GC1380's 2/3 in sensor
    # (docs/parameters.md#camera)
    field_of_view: float = float(np.radians(57.5))
    # [px] image width; F: Prosilica GC1380, 1360 x 1024 (Sec. 4; docs/parameters.md#camera)
    image_width: int = 1360
    # [px] 1 sigma of the detected pixel itself (quantization, calibration); E
    pixel_error: float = 1.0
    # [px] 1 sigma jitter of the disk detector's peak (eqs. 61-62) frame to frame; E
    detector_jitter: float = 1.0
    # [rad] = 20 deg, initial 1 sigma of each swing angle; E (the load may hang anywhere)
    initial_angle_sigma: float = float(np.radians(20.0))
    # [rad/s] initial 1 sigma of each swing rate; E: a 20 deg swing at sqrt(g/L) = 0.84 rad/s
    initial_rate_sigma: float = 0.3
    # sigma-point spread; E: alpha = 1, kappa = 0 keep every weight >= 0 (ukf.MerweSigmaPoints)
    sigma_alpha: float = 1.0
    # E: 2 is optimal for Gaussian priors
    sigma_beta: float = 2.0
    # E: see sigma_alpha
    sigma_kappa: float = 0.0

    def __post_init__(self) -> None:
        _model_flag(self.model)
        try:
            MerweSigmaPoints(STATE_SIZE, self.sigma_alpha, self.sigma_beta, self.sigma_kappa)
        except ValueError as error:  # name the field: "alpha: ..." -> "sigma_alpha: ..."
            raise ValueError(f"sigma_{error}") from None
        for name in (
            "length",
            "gravity",
            "swing_acceleration_psd",
            "field_of_view",
            "initial_angle_sigma",
            "initial_rate_sigma",
        ):
            positive(name, getattr(self, name))
        for name in ("pixel_error", "detector_jitter"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0 [px], got {value!r}")
        if self.pixel_error == 0 and self.detector_jitter == 0:
            raise ValueError("pixel_error, detector_jitter: at least one must be > 0 [px]")
        for name in ("substeps", "image_width"):
            value = getattr(self, name)
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")

    @property
    def measurement_sigma(self) -> float:
        """[rad] 1 sigma of the measured direction per image axis."""
        rho = self.field_of_view / self.image_width
        return float(rho * np.hypot(self.pixel_error, self.detector_jitter))

    @property
    def measurement_covariance(self) -> np.ndarray:
        """R (2, 2) [rad^2] of the angular residual."""
        return self.measurement_sigma**2 * np.eye(MEASUREMENT_SIZE)

    @property
    def initial_covariance(self) -> np.ndarray:
        """P0 (4, 4)."""
        s = [self.initial_angle_sigma] * 2 + [self.initial_rate_sigma] * 2
        return np.diag(np.square(s))

    def process_covariance(self, dt: float) -> np.ndarray:
        """Q (4, 4) over dt [s] > 0 for white swing-acceleration noise of PSD q."""
        dt = positive("dt", dt)
        q = self.swing_acceleration_psd
        block = q * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
        return np.kron(block, np.eye(2))


class LoadEstimator:
    """The load UKF of Secs. 5.1-5.2, driven by the navigation solution.

    The caller feeds what the vehicle knows: the hook's NED acceleration from the navigation
    solution at every flight-control step (`predict`), and each processed camera frame with
    the navigation attitude at that time (`update`). It never sees the truth.

    Parameters
    ----------
    params : LoadEstimatorParams
    x0 : (4,), optional
        Initial [theta_w, phi_w, theta_w_dot, phi_w_dot]; default hanging at rest (zeros).
    P0 : (4, 4) SPD, optional
        Initial covariance; default `params.initial_covariance`.
    """

    def __init__(
        self,
        params: LoadEstimatorParams | None = None,
        x0: Any = None,
        P0: Any = None,
    ):
        self.params = params = LoadEstimatorParams() if params is None else params
        if not isinstance(params, LoadEstimatorParams):
            raise ValueError(f"params: must be a LoadEstimatorParams, got {params!r}")
        self._exact = _model_flag(params.model)
        self._Q_dt = 0.01  # [s] the dt of filter.Q, recomputed when predict's dt changes
        self.filter = UnscentedKalmanFilter(
            fx=self._fx,
            hx=self._hx,
            Q=params.process_covariance(self._Q_dt),
            R=params.measurement_covariance,
            x0=np.zeros(STATE_SIZE) if x0 is None else x0,
            P0=params.initial_covariance if P0 is None else P0,
            points=MerweSigmaPoints(
                STATE_SIZE, params.sigma_alpha, params.sigma_beta, params.sigma_kappa
            ),
        )
        self.updates = 0  # number of camera updates applied since reset

    def reset(self, x0: Any = None, P0: Any = None) -> None:
        """Restart from x0 : (4,) (default zeros) and P0 : (4, 4) (default the params')."""
        self.filter.reset(
            np.zeros(STATE_SIZE) if x0 is None else x0,
            self.params.initial_covariance if P0 is None else P0,
        )
        self.updates = 0

    # -- models handed to the UKF ---------------------------------------------------------

    def _fx(self, sigmas: np.ndarray, dt: float, hook_acceleration: np.ndarray) -> np.ndarray:
        p = self.params
        return _rk4(sigmas, hook_acceleration, dt, p.length, p.gravity, self._exact, p.substeps)

    def _hx(
        self,
        sigmas: np.ndarray,
        body_to_ned: np.ndarray,
        hook_offset: np.ndarray,
        camera_offset: np.ndarray,
        measured: np.ndarray,
        basis: np.ndarray,
    ) -> np.ndarray:
        p = self.params
        v = predicted_unit_vector(sigmas, body_to_ned, hook_offset, camera_offset, p.length)
        return angular_offset(v, measured, basis)

    # -- filter steps ---------------------------------------------------------------------

    def predict(self, acceleration_hook_ned: Any, dt: float) -> None:
        """Propagate over dt [s] > 0 with the hook's acceleration (3,) [m/s^2] NED held.

        The hook's acceleration is the navigation acceleration of the centre of mass plus
        C (w' x r_ha + w x (w x r_ha)); with the 0.2 m hook offset the rotational part is
        usually below the navigation noise and the caller may pass the former alone.
        """
        a = np.ascontiguousarray(vector3("acceleration_hook_ned", acceleration_hook_ned))
        dt = positive("dt", dt)
        if dt != self._Q_dt:
            self.filter.Q = self.params.process_covariance(dt)
            self._Q_dt = dt
        self.filter.predict(dt, hook_acceleration=a)

    def predict_ticks(self, accelerations: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """`predict` for each row of accelerations (k, 3) [m/s^2] over dt [s] each, compiled.

        Returns the state (k, 4) and covariance (k, 4, 4) after every tick; the filter ends
        at the last. Identical to k calls of `predict` (tested); falls back to them if the
        compiled path meets a non-finite covariance, so the same errors are raised.
        """
        a = np.ascontiguousarray(accelerations, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
            raise ValueError(f"accelerations: expected a finite (k, 3) array, got {a.shape}")
        dt = positive("dt", dt)
        if dt != self._Q_dt:
            self.filter.Q = self.params.process_covariance(dt)
            self._Q_dt = dt
        f, p = self.filter, self.params
        xs = np.empty((a.shape[0], STATE_SIZE))
        Ps = np.empty((a.shape[0], STATE_SIZE, STATE_SIZE))
        ok = _predict_ticks(
            f.x,
            np.linalg.cholesky(f.P),
            a,
            dt,
            f.Q,
            f.points.Wm,
            f.points.Wc,
            f.points._scale,
            p.length,
            p.gravity,
            self._exact,
            p.substeps,
            xs,
            Ps,
        )
        if not ok:
            for k, row in enumerate(a):
                self.predict(row, dt)
                xs[k], Ps[k] = self.filter.x, self.filter.P
            return xs, Ps
        self.filter.reset(xs[-1], Ps[-1])
        return xs, Ps

    def update(
        self,
        unit_vector_body: Any,
        attitude: Any,
        hook_offset: Any,
        camera_offset: Any,
    ) -> bool:
        """Correct with one camera measurement (eq. 60); `None` (no detection) does nothing.

        Parameters
        ----------
        unit_vector_body : (3,) or None
            Unit vector from the camera to the lid, body frame (|z| = 1 within 1e-6).
        attitude : (4,) quaternion, scalar first, body -> NED (the navigation solution's)
        hook_offset : (3,) [m] centre of mass -> hook, body frame (r_ha)
        camera_offset : (3,) [m] centre of mass -> camera, body frame (r_hc)

        Returns
        -------
        bool : whether an update was applied.
        """
        if unit_vector_body is None:
            return False
        u = vector3("unit_vector_body", unit_vector_body, read_only=False)
        norm = float(np.linalg.norm(u))
        if abs(norm - 1.0) > 1e-6:
            raise ValueError(f"unit_vector_body: must have norm 1 (within 1e-6), got {norm}")
        u /= norm
        try:
            C = quaternion_to_matrix(attitude)
        except ValueError:
            raise ValueError(
                f"attitude: must be a finite nonzero (4,) quaternion, got {attitude!r}"
            ) from None
        r_ha = vector3("hook_offset", hook_offset)
        r_hc = vector3("camera_offset", camera_offset)
        self.filter.update(
            np.zeros(MEASUREMENT_SIZE),
            body_to_ned=C,
            hook_offset=r_ha,
            camera_offset=r_hc,
            measured=u,
            basis=tangent_basis(u),
        )
        self.updates += 1
        return True

    # -- outputs --------------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """[theta_w, phi_w, theta_w_dot, phi_w_dot] (4,)."""
        return self.filter.x

    @property
    def swing_angles(self) -> np.ndarray:
        """(theta_w, phi_w) (2,) [rad]."""
        return self.filter.x[:2]

    @property
    def swing_rates(self) -> np.ndarray:
        """(theta_w_dot, phi_w_dot) (2,) [rad/s]."""
        return self.filter.x[2:]

    @property
    def covariance(self) -> np.ndarray:
        """P (4, 4) of the state."""
        return self.filter.P

    @property
    def nis(self) -> float:
        """Normalized innovation squared of the last update (2 dof); NaN before any."""
        return self.filter.nis

    def load_position(self, vehicle_position: Any, attitude: Any, hook_offset: Any) -> np.ndarray:
        """R_l = R_h + C r_ha + L n (3,) [m] NED: the lid centre the estimate implies.

        vehicle_position : (3,) [m] NED; attitude : (4,) body -> NED; hook_offset : (3,) body.
        """
        R_h = vector3("vehicle_position", vehicle_position)
        C = quaternion_to_matrix(attitude)
        r_ha = vector3("hook_offset", hook_offset)
        return R_h + C @ r_ha + self.params.length * swing_direction(self.swing_angles)

    def load_velocity(
        self,
        vehicle_velocity: Any,
        attitude: Any,
        hook_offset: Any,
        body_rates: Any = (0.0, 0.0, 0.0),
    ) -> np.ndarray:
        """dR_l/dt = dR_h/dt + C (w x r_ha) + L [n_th n_ph] [th', ph'] (3,) [m/s] NED.

        vehicle_velocity : (3,) [m/s] NED; attitude : (4,) body -> NED; hook_offset : (3,) [m]
        body; body_rates : (3,) [rad/s] body (zero if the caller has none).
        """
        v_h = vector3("vehicle_velocity", vehicle_velocity)
        C = quaternion_to_matrix(attitude)
        r_ha = vector3("hook_offset", hook_offset)
        w = vector3("body_rates", body_rates)
        x = self.filter.x
        return v_h + C @ np.cross(w, r_ha) + self.params.length * swing_jacobian(x[:2]) @ x[2:]
