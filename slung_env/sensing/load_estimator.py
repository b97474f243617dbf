"""The paper's vision-based load estimator (Secs. 5.1-5.2): a UKF on the swing angles, and on
the horizontal air velocity that the load's drag reveals.

State and geometry
------------------
x = [theta_w, phi_w, theta_w_dot, phi_w_dot, w_N, w_E] : (6,) [rad, rad, rad/s, rad/s, m/s,
m/s], or the paper's first four alone with `LoadEstimatorParams(estimate_wind=False)` (then
bit for bit the 4-state filter this module had before the wind states). The load sits
at R_l = R_h + R_ha + L n(theta, phi), n = [sin th cos ph, sin ph, cos th cos ph] (NED, a 2-1
rotation about the hook; hanging straight down is x = 0), R_h the vehicle's centre of mass,
R_ha = C r_ha the hook offset rotated to NED. w = (w_N, w_E) is the horizontal air velocity
at the load, NED (the wind the world blows, steady + gust: one vector for the whole system).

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

Drag (the wind states): the load feels the lumped horizontal drag of `sim.lumped_drag`,
F = c |r| r, r = w - v_load (horizontal), c = 0.0587 kg/m (the bucket plus half the line: the
same swing moment about the hook). A force on the bob acts like the opposite acceleration of
the pivot, so the equations above take a - F / m_e for a, with m_e = m + m_line / 2 = 3.985
kg (the line's weight resists the lean with half of it, as its drag pushes with half: the
lean of the world's flexible line at 3, 5 and 8 m/s is predicted within 1 % with m_e, 5.5 %
too large with m alone; test_wind_estimate.py) and v_load = v_hook + L [n_th n_ph] [th', ph']
(below). The hook's velocity comes from the navigation solution at the step's start and moves
with the held acceleration over the step (v_hook + a t at the RK4 stages). w is held over a
step (dt / tau ~ 2e-5) and then decays as a first-order Gauss-Markov process,
dw = -w / tau dt + noise, discretized exactly: w <- Phi w, Phi = exp(-dt / tau),
Q_w = sigma_w^2 (1 - Phi^2) I.

Wind parameters (E, see `LoadEstimatorParams`): the benchmark flies steady winds of 0-8 m/s
and light Dryden turbulence, whose horizontal gusts at the maneuvers' 34 m have sigma_u =
1.31 m/s and L_u = 164 m (sim.wind), so a correlation time L_u / V = 33 s at 5 m/s airspeed.
- sigma_w = 5 m/s: the stationary spread of each axis covers the steady winds (8 m/s at
  1.6 sigma), so that the covariance stays bounded (at 25 (m/s)^2) where the wind is
  unobservable (calm air: dF/dw = 2 c |r| vanishes).
- tau = 500 s: with sigma_w it gives the increments 2 sigma_w^2 / tau = 0.10 (m/s)^2/s, those
  of the light gusts (2 sigma_u^2 V / L_u = 0.10 at 5 m/s): over seconds the estimate may
  move as much as those gusts do, no more, so it follows the gusts the load feels with a lag
  of about 10 s and nothing faster; the mean reversion is slow beside it (it pulls a steady
  estimate about 2 % towards calm).
- initial sigma 2 m/s (not sigma_w): the drag's information grows with |w|, so strong winds
  are found in 2-6 s from any start, while a wide prior on a quadratic force lets the first
  frames (20 deg, 0.3 rad/s of initial swing spread) throw the estimate several m/s off
  (in calm air up to 2.1-5.2 m/s with 5 m/s, 0.5-0.9 m/s with 2 m/s; test_wind_estimate.py).

Divergence: after every update, and before every predict, a wind estimate that is not finite
or exceeds `wind_bound` (30 m/s, beyond any sling-load operation) is reset to 0 with its
initial covariance, its cross-covariances with the swing zeroed and the swing kept
(`wind_guard`), and counted (`LoadEstimator.wind_resets`, the env's info["wind_resets"]).

Kicks: an impulse the model has not (the maneuvers' kicks set the load's velocity at once)
shows as innovations far beyond the filter's spread, and the wind, the least known state,
would take them: a 10 ft/s kick in calm air read as an 8 m/s wind, decaying over tens of
seconds. An update whose NIS exceeds `wind_gate` (27.6, chi-square 2 dof beyond 1e-6)
therefore leaves the wind states alone (their gain rows zeroed; the Joseph form keeps P right
for the gain applied) and the swing states take it, as in the 4-state filter: the wind then
stays below 1.3 m/s through the hover's kicks, and the lid estimate is the 4-state filter's
within 0.5 % (test_wind_estimate.py).

Navigation errors and the wind: an accelerometer bias b reads as a force, so the estimate
settles where c |w^| w^ = c |w| w + m_e b (for a hovering hook): at 5 m/s a 2 mg bias moves
it by m_e b / (2 c |w|) = 0.13 m/s along the wind, twice that across it; in calm air it reads
as a wind of up to sqrt(m_e |b| / c) = 1.1 m/s per 2 mg (0.4-1.0 m/s after 10 s for the
biases of test_wind_estimate.py's seeds: near calm the drag is barely observable, the
estimate approaches it slowly and, the mean of a wide posterior on a quadratic force, stays
below it). The tilt error rotates the measurement and the gravity compensation together and
leaves the wind alone.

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
  rate wanders 0.01 rad/s in a second (the same with and without the wind states). Bucket
  drag at 3-5 m/s airspeed is 0.2-0.6 N, i.e. 0.004-0.012 rad/s^2 varying with gusts over
  about a second (without the wind states all of it is noise); the lumped flexible line and
  the lid-vs-centre-of-mass length error add ~3e-4 rad/s^2 at a 0.1 rad swing; the navigation
  acceleration noise (0.005 m/s^2/sqrt(Hz) / L) adds 1e-7 rad^2/s^3. Discretized as the
  integrated white acceleration: Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]].
- P0: 20 deg on the angles (at start the load may hang anywhere in a 20 deg cone),
  0.3 rad/s on the rates (a 20 deg swing at omega = sqrt(g/L) = 0.84 rad/s) and 2 m/s on
  each wind axis ("Wind parameters" above).
These defaults pass the Monte Carlo consistency test (NEES, NIS) on truth generated with
the same Q and R, with and without the wind states; against the world simulator the filter
is conservative (docs/sensing.md, "The wind estimate").

Navigation errors bias the estimate (the paper's Fig. 13): a tilt error eps of the attitude
rotates both the measurement's body -> NED conversion and the INS's gravity compensation by
the same eps, so the filter sees a consistent world tilted by eps and the lid estimate moves
by L eps x n (for a hanging load L (eps_y, -eps_x): 7.3 cm = 0.24 ft per 0.3 deg). An
acceleration error b (e.g. accelerometer bias) conflicts with the camera instead and leaves
on average -0.0385 s^2 x b, 0.8 mm for 2 mg: 1/37 of the L b / g the pendulum alone would
settle to (the 4-state filter; with the wind states the bias goes into the wind, above, and
the lid offset vanishes). (In a real aided INS a horizontal accelerometer bias and the tilt
error are coupled, the tilt settling near b / g; `navigation` draws them independently.)
Both are measured in tests/slung_env/test_load_estimator.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from numba import njit

from slung_env._validation import nonnegative, positive, vector3
from slung_env.frames import quaternion_to_matrix
from slung_env.sensing.ukf import MerweSigmaPoints, UnscentedKalmanFilter
from slung_env.sim.cable import CableParams
from slung_env.sim.lumped_drag import LOAD_DRAG
from slung_env.units import FT, LB

SwingModel = Literal["exact", "paper"]
SWING_SIZE = 4  # theta_w, phi_w and their rates
WIND_SIZE = 2  # w_N, w_E
STATE_SIZE = SWING_SIZE  # the 4-state filter's (estimate_wind=False)
WIND_STATE_SIZE = SWING_SIZE + WIND_SIZE  # the default filter's
MEASUREMENT_SIZE = 2


def _model_flag(model: str) -> bool:
    if model not in get_args(SwingModel):
        raise ValueError(f"model: must be one of {get_args(SwingModel)}, got {model!r}")
    return model == "exact"


# -- process model ----------------------------------------------------------------------------


@njit(cache=True)
def _pendulum(st, ct, sp, cp, thd, phd, ax, ay, az, length, g, exact):  # pragma: no cover
    """(theta'', phi'') of the module docstring from the angles' sines and cosines."""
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
def _swing_rhs(th, ph, thd, phd, ax, ay, az, length, g, exact):  # pragma: no cover - numba
    st, ct = np.sin(th), np.cos(th)
    sp, cp = np.sin(ph), np.cos(ph)
    return _pendulum(st, ct, sp, cp, thd, phd, ax, ay, az, length, g, exact)


@njit(cache=True, inline="always")
def _wind_rhs(
    th, ph, thd, phd, ax, ay, az, vn, ve, wn, we, drag_per_mass, length, inv_length, g, exact
):  # pragma: no cover - numba
    """`_swing_rhs` with the lumped drag: a -> a - F / m, F / m = (c / m) |r| r,
    r = w - v_load (horizontal), v_load = v_hook + L [n_th n_ph] [theta', phi'].
    (One division instead of four: the wind path is new, so it need not repeat the 4-state
    path's rounding, and it is the filter's cost.)"""
    st, ct = np.sin(th), np.cos(th)
    sp, cp = np.sin(ph), np.cos(ph)
    rn = wn - (vn + length * (ct * cp * thd - st * sp * phd))
    re = we - (ve + length * (cp * phd))
    k = drag_per_mass * np.sqrt(rn * rn + re * re)
    ax, ay, azg = ax - k * rn, ay - k * re, az - g
    forcing_th = (azg * st - ax * ct) * inv_length
    forcing_ph = (ax * st * sp - ay * cp + azg * ct * sp) * inv_length
    if exact:
        thdd = (forcing_th + 2.0 * sp * thd * phd) / cp
        phdd = forcing_ph - sp * cp * thd * thd
    else:
        thdd = cp * forcing_th
        phdd = forcing_ph
    return thdd, phdd


@njit(cache=True, inline="always")
def _stage(
    th, ph, thd, phd, ax, ay, az, vn, ve, wn, we, drag_per_mass, wind, length, inv_length, g,
    exact,
):  # fmt: skip  # pragma: no cover - numba
    if wind:
        return _wind_rhs(th, ph, thd, phd, ax, ay, az, vn, ve, wn, we, drag_per_mass, length,
                         inv_length, g, exact)  # fmt: skip
    return _swing_rhs(th, ph, thd, phd, ax, ay, az, length, g, exact)


@njit(cache=True)
def _rk4(x, a, v, dt, length, g, exact, substeps, drag_per_mass, decay):  # pragma: no cover
    out = np.empty_like(x)
    _rk4_into(x, a, v, dt, length, g, exact, substeps, drag_per_mass, decay, out)
    return out


@njit(cache=True)
def _rk4_into(
    x, a, v, dt, length, g, exact, substeps, drag_per_mass, decay, out
):  # pragma: no cover - numba
    """RK4 of the states x (N, 4) or (N, 6) over dt [s]; writes out (same shape).

    The hook acceleration a (3,) [m/s^2] is held, so the hook velocity is v + a t, v (3,)
    [m/s] at the start (used with the wind states only). With 6 states the swing feels the
    drag of the wind w = x[:, 4:6] held over dt (dt / tau ~ 1e-5) and w then decays by the
    Gauss-Markov factor `decay` = exp(-dt / tau); `drag_per_mass` = c / m [1/m]. With 4
    states the arithmetic is that of the pendulum alone (the 4-state filter's, bit for bit).
    """
    h = dt / substeps
    inv_length = 1.0 / length
    ax, ay, az = a[0], a[1], a[2]
    wind = x.shape[1] > 4
    vn0, ve0 = v[0], v[1]
    for i in range(x.shape[0]):
        th, ph, thd, phd = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        wn, we = (x[i, 4], x[i, 5]) if wind else (0.0, 0.0)
        for step in range(substeps):
            t0 = step * h
            v1n, v1e = vn0 + ax * t0, ve0 + ay * t0  # the hook's velocity at the stages
            v2n, v2e = vn0 + ax * (t0 + 0.5 * h), ve0 + ay * (t0 + 0.5 * h)
            v4n, v4e = vn0 + ax * (t0 + h), ve0 + ay * (t0 + h)
            k1a, k1b = _stage(
                th, ph, thd, phd, ax, ay, az, v1n, v1e, wn, we, drag_per_mass, wind, length,
                inv_length, g, exact,
            )  # fmt: skip
            k2a, k2b = _stage(
                th + 0.5 * h * thd,
                ph + 0.5 * h * phd,
                thd + 0.5 * h * k1a,
                phd + 0.5 * h * k1b,
                ax, ay, az, v2n, v2e, wn, we, drag_per_mass, wind, length, inv_length, g,
                exact,
            )  # fmt: skip
            k3a, k3b = _stage(
                th + 0.5 * h * (thd + 0.5 * h * k1a),
                ph + 0.5 * h * (phd + 0.5 * h * k1b),
                thd + 0.5 * h * k2a,
                phd + 0.5 * h * k2b,
                ax, ay, az, v2n, v2e, wn, we, drag_per_mass, wind, length, inv_length, g,
                exact,
            )  # fmt: skip
            k4a, k4b = _stage(
                th + h * (thd + 0.5 * h * k2a),
                ph + h * (phd + 0.5 * h * k2b),
                thd + h * k3a,
                phd + h * k3b,
                ax, ay, az, v4n, v4e, wn, we, drag_per_mass, wind, length, inv_length, g,
                exact,
            )  # fmt: skip
            th_new = th + h * thd + h * h / 6.0 * (k1a + k2a + k3a)
            ph_new = ph + h * phd + h * h / 6.0 * (k1b + k2b + k3b)
            thd += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
            phd += h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
            th, ph = th_new, ph_new
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = th, ph, thd, phd
        if wind:
            out[i, 4], out[i, 5] = decay * wn, decay * we


@njit(cache=True)
def wind_guard(x, P, bound, variance):  # pragma: no cover - numba
    """The wind states' reset rule, in place: if w = x[4:6] or its variances are not finite,
    or |w| > bound [m/s], set w = 0, its covariance block to variance [(m/s)^2] I and its
    cross-covariances to 0 (the swing states are kept). x (n,), P (n, n); returns whether it
    reset (always False for 4 states)."""
    n = x.shape[0]
    if n <= 4:
        return False
    wn, we = x[4], x[5]
    speed = np.sqrt(wn * wn + we * we)
    if speed <= bound and np.isfinite(P[4, 4]) and np.isfinite(P[5, 5]):
        return False  # (also False for a NaN speed, which fails <=)
    x[4] = x[5] = 0.0
    for i in range(4, n):
        for j in range(n):
            P[i, j] = P[j, i] = 0.0
        P[i, i] = variance
    return True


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
    x, chol, accelerations, velocities, dt, Q, Wm, Wc, scale, length, g, exact, substeps,
    drag_per_mass, decay, xs, Ps,
):  # fmt: skip  # pragma: no cover - numba
    """The UKF predict of `UnscentedKalmanFilter.predict` with the process model
    (`_rk4_into`), for every row of accelerations (k, 3) [m/s^2] and hook velocities at the
    tick's start (k, 3) [m/s], compiled, for n = x.shape[0] states (4, or 6 with the wind)
    and 2n + 1 sigma points. Writes xs (k, n) and Ps (k, n, n); returns False if a
    covariance stops being finite or positive definite (the caller then falls back to the
    checked path, or fails the episode). Allocation-free inside the loop: it runs at the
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
        _rk4_into(sigmas, accelerations[k], velocities[k], dt, length, g, exact, substeps,
                  drag_per_mass, decay, propagated)  # fmt: skip
        for j in range(n):
            total = 0.0
            for p in range(points):
                total += Wm[p] * propagated[p, j]
            mean[j] = total
        for p in range(points):  # the deviations, in place
            for j in range(n):
                propagated[p, j] -= mean[j]
        for a in range(n):
            for b in range(a, n):
                total = 0.0
                for p in range(points):
                    total += Wc[p] * propagated[p, a] * propagated[p, b]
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
    x, P, u, body_to_ned, hook_offset, camera_offset, length, Wm, Wc, scale, R, gate, x_out,
    P_out,
):  # fmt: skip  # pragma: no cover - numba
    """`LoadEstimator.update` compiled: the UKF update of the swing state with one camera
    unit vector u (3,) (body), eq. 60 in the tangent chart at u, Joseph form.

    x (n,), P (n, n) the prior (n = 4, or 6 with the wind states, which the camera sees only
    through their correlation with the swing); body_to_ned (3, 3) of the navigation
    attitude; offsets (3,) [m] body; Wm, Wc (2n+1,), scale of the sigma points; R (2, 2);
    gate: with 6 states an update whose NIS exceeds it leaves the wind alone (its gain rows
    zeroed, `LoadEstimatorParams.wind_gate`). Writes x_out, P_out; returns (ok, nis); not ok
    (nothing written) if a covariance is not positive definite or a value not finite. Equal
    to the generic `UnscentedKalmanFilter.update` (tested).
    """
    n, m = x.shape[0], 2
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
    w = np.empty((m, 1))
    _forward(chol_S, y.reshape(m, 1), w)
    nis = w[0, 0] ** 2 + w[1, 0] ** 2
    if n > 4 and nis > gate:  # an impulse the model has not: the wind keeps its prior
        for i in range(4, n):
            for j in range(m):
                K[i, j] = 0.0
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
    x_out[:] = x_new
    P_out[:, :] = P_new
    return True, nis


def swing_dynamics(
    x: Any,
    hook_acceleration: Any,
    length: float,
    gravity: float,
    model: SwingModel = "exact",
    hook_velocity: Any = (0.0, 0.0, 0.0),
    drag_per_mass: float = 0.0,
    wind_time_constant: float = np.inf,
) -> np.ndarray:
    """Time derivative of the state x : (4,) or (6,) (module docstring equations).

    hook_acceleration : (3,) [m/s^2] NED; length [m]; gravity [m/s^2]. With 6 states (the
    wind w = x[4:6] [m/s]): hook_velocity (3,) [m/s] NED, drag_per_mass c / m [1/m] and the
    Gauss-Markov time constant [s] (dw/dt = -w / tau, its mean).
    """
    exact = _model_flag(model)
    x = np.asarray(x, dtype=np.float64)
    a = np.asarray(hook_acceleration, dtype=np.float64)
    th, ph, thd, phd = x[:4]
    if x.shape == (SWING_SIZE,):
        thdd, phdd = _swing_rhs(th, ph, thd, phd, a[0], a[1], a[2], float(length), gravity, exact)
        return np.array([thd, phd, thdd, phdd])
    if x.shape != (WIND_STATE_SIZE,):
        raise ValueError(f"x: expected shape (4,) or (6,), got {x.shape}")
    v = np.asarray(hook_velocity, dtype=np.float64)
    thdd, phdd = _wind_rhs(
        th, ph, thd, phd, a[0], a[1], a[2], v[0], v[1], x[4], x[5], float(drag_per_mass),
        float(length), 1.0 / float(length), gravity, exact,
    )  # fmt: skip
    return np.array([thd, phd, thdd, phdd, -x[4] / wind_time_constant, -x[5] / wind_time_constant])


def propagate_swing(
    x: Any,
    hook_acceleration: Any,
    dt: float,
    length: float,
    gravity: float,
    model: SwingModel = "exact",
    substeps: int = 1,
    hook_velocity: Any = (0.0, 0.0, 0.0),
    drag_per_mass: float = 0.0,
    wind_decay: float = 1.0,
) -> np.ndarray:
    """RK4 step(s) of the states x : (N, 4), (4,), (N, 6) or (6,) over dt [s], a held.

    This is the filter's process model `fx`; returns the same shape as x. With 6 states:
    hook_velocity (3,) [m/s] NED at the step's start, drag_per_mass c / m [1/m], and the
    wind's Gauss-Markov factor exp(-dt / tau) (`_rk4_into`).
    """
    exact = _model_flag(model)
    if not (isinstance(substeps, int | np.integer) and substeps >= 1):
        raise ValueError(f"substeps: must be an integer >= 1, got {substeps!r}")
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape[-1:] not in ((SWING_SIZE,), (WIND_STATE_SIZE,)):
        raise ValueError(f"x: expected shape (..., 4) or (..., 6), got {arr.shape}")
    batch = np.ascontiguousarray(arr.reshape(-1, arr.shape[-1]))
    a = np.ascontiguousarray(hook_acceleration, dtype=np.float64)
    v = np.ascontiguousarray(hook_velocity, dtype=np.float64)
    out = _rk4(batch, a, v, float(dt), float(length), float(gravity), exact, int(substeps),
               float(drag_per_mass), float(wind_decay))  # fmt: skip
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
    # the horizontal air velocity w = (w_N, w_E) as states 5-6 (module docstring); False: the
    # 4-state filter of the paper, bit for bit
    estimate_wind: bool = True
    # [kg/m] c of the lumped horizontal drag F = c |r| r at the load; F: sim.lumped_drag
    # (the bucket plus half the line, 0.0587 kg/m with the defaults)
    drag: float = LOAD_DRAG
    # [kg] m, the load's mass; F: 8.4 lb, Sec. 4
    load_mass: float = 8.4 * LB
    # [kg] the line's mass; F: 0.025 kg/m x 14.02 m (sim.cable.CableParams). Half its weight
    # resists the lean as half its drag drives it, so the drag is divided by m + line_mass / 2
    line_mass: float = CableParams().mass
    # [s] tau of the Gauss-Markov wind; E: its PSD 2 sigma^2 / tau then matches the increments
    # of light Dryden turbulence's horizontal gusts (module docstring, "Wind")
    wind_time_constant: float = 500.0
    # [m/s] stationary 1 sigma of each wind axis; E: the benchmark's steady winds, 0-8 m/s in
    # any direction (RMS per axis 3.3 m/s, 8 m/s at 1.6 sigma)
    wind_sigma: float = 5.0
    # [m/s] initial 1 sigma of each wind axis; E: = wind_sigma, nothing is known at start
    initial_wind_sigma: float = 2.0
    # [m/s] |w| beyond which the wind states are taken as diverged and reset; E: 30 m/s
    # (58 kn) is far beyond any wind sling loads are flown in (the vehicle's speed limit is 5)
    wind_bound: float = 30.0
    # NIS (2 dof) above which an update leaves the wind states alone (an impulse the model
    # has not, e.g. a kick, is not read as wind); E: chi-square 2 dof beyond 1e-6 (a frame in
    # a million of the model's own), while a 5 ft/s kick moves the lid up to 14 mrad in a
    # frame (NIS ~90); inf: no gate (module docstring, "Kicks")
    wind_gate: float = float(-2.0 * np.log(1e-6))

    def __post_init__(self) -> None:
        _model_flag(self.model)
        if not isinstance(self.estimate_wind, bool | np.bool_):
            raise ValueError(f"estimate_wind: must be a bool, got {self.estimate_wind!r}")
        try:
            MerweSigmaPoints(self.state_size, self.sigma_alpha, self.sigma_beta, self.sigma_kappa)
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
        for name, unit in (
            ("load_mass", "[kg]"),
            ("wind_time_constant", "[s]"),
            ("wind_sigma", "[m/s]"),
            ("initial_wind_sigma", "[m/s]"),
            ("wind_bound", "[m/s]"),
        ):
            positive(name, getattr(self, name), unit)
        if not (isinstance(self.wind_gate, int | float | np.number) and self.wind_gate > 0):
            raise ValueError(
                f"wind_gate: must be a number > 0 (inf: no gate), got {self.wind_gate!r}"
            )
        nonnegative("drag", self.drag, "[kg/m]")
        nonnegative("line_mass", self.line_mass, "[kg]")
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
    def state_size(self) -> int:
        """n: 6 with the wind states, else 4."""
        return WIND_STATE_SIZE if self.estimate_wind else SWING_SIZE

    @property
    def drag_per_mass(self) -> float:
        """c / (m + m_line / 2) [1/m]: the drag's pivot acceleration per |r| r."""
        return float(self.drag / (self.load_mass + 0.5 * self.line_mass))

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
        """P0 (n, n)."""
        s = [self.initial_angle_sigma] * 2 + [self.initial_rate_sigma] * 2
        if self.estimate_wind:
            s += [self.initial_wind_sigma] * 2
        return np.diag(np.square(s))

    def wind_decay(self, dt: float) -> float:
        """Phi = exp(-dt / tau) of the Gauss-Markov wind over dt [s]."""
        return float(np.exp(-positive("dt", dt) / self.wind_time_constant))

    def process_covariance(self, dt: float) -> np.ndarray:
        """Q (n, n) over dt [s] > 0: white swing-acceleration noise of PSD q, and the wind's
        exact Gauss-Markov noise sigma_w^2 (1 - Phi^2) I."""
        dt = positive("dt", dt)
        q = self.swing_acceleration_psd
        block = q * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
        swing = np.kron(block, np.eye(2))
        if not self.estimate_wind:
            return swing
        Q = np.zeros((WIND_STATE_SIZE, WIND_STATE_SIZE))
        Q[:SWING_SIZE, :SWING_SIZE] = swing
        variance = self.wind_sigma**2 * -np.expm1(-2.0 * dt / self.wind_time_constant)
        Q[SWING_SIZE:, SWING_SIZE:] = variance * np.eye(2)  # sigma_w^2 (1 - Phi^2)
        return Q


class LoadEstimator:
    """The load UKF of Secs. 5.1-5.2, driven by the navigation solution; with
    `params.estimate_wind` (the default) it also estimates the horizontal air velocity.

    The caller feeds what the vehicle knows: the hook's NED acceleration and velocity from the
    navigation solution at every flight-control step (`predict`), and each processed camera
    frame with the navigation attitude at that time (`update`). It never sees the truth.

    Parameters
    ----------
    params : LoadEstimatorParams
    x0 : (n,), optional
        Initial [theta_w, phi_w, theta_w_dot, phi_w_dot] (and [w_N, w_E] with the wind
        states); default hanging at rest in calm air (zeros).
    P0 : (n, n) SPD, optional
        Initial covariance; default `params.initial_covariance`.

    `wind_resets` counts the wind states' resets since `reset` (the rule of the module
    docstring, "Divergence"): non-zero flags an estimate that left its physical bound.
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
        self._wind = bool(params.estimate_wind)
        self.size = n = params.state_size
        self._Q_dt = 0.01  # [s] the dt of filter.Q and _decay, recomputed when dt changes
        self._decay = params.wind_decay(self._Q_dt)
        self.filter = UnscentedKalmanFilter(
            fx=self._fx,
            hx=self._hx,
            Q=params.process_covariance(self._Q_dt),
            R=params.measurement_covariance,
            x0=np.zeros(n) if x0 is None else x0,
            P0=params.initial_covariance if P0 is None else P0,
            points=MerweSigmaPoints(n, params.sigma_alpha, params.sigma_beta, params.sigma_kappa),
        )
        self.updates = 0  # number of camera updates applied since reset
        self.wind_resets = 0  # resets of the wind states since reset

    def reset(self, x0: Any = None, P0: Any = None) -> None:
        """Restart from x0 : (n,) (default zeros) and P0 : (n, n) (default the params').

        A diverged wind in x0 is reset (and counted) at the next filter step."""
        self.filter.reset(
            np.zeros(self.size) if x0 is None else x0,
            self.params.initial_covariance if P0 is None else P0,
        )
        self.updates = 0
        self.wind_resets = 0

    # -- models handed to the UKF ---------------------------------------------------------

    def _fx(
        self,
        sigmas: np.ndarray,
        dt: float,
        hook_acceleration: np.ndarray,
        hook_velocity: np.ndarray,
    ) -> np.ndarray:
        p = self.params
        return _rk4(sigmas, hook_acceleration, hook_velocity, dt, p.length, p.gravity,
                    self._exact, p.substeps, p.drag_per_mass, self._decay)  # fmt: skip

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

    def _set_period(self, dt: float) -> None:
        if dt != self._Q_dt:
            self.filter.Q = self.params.process_covariance(dt)
            self._decay = self.params.wind_decay(dt)
            self._Q_dt = dt

    def _guard_wind(self) -> None:
        """The reset rule (`wind_guard`) on the filter's estimate; counts a reset."""
        if not self._wind:
            return
        f = self.filter
        x, P = f.x, f.P
        if wind_guard(x, P, self.params.wind_bound, self.params.initial_wind_sigma**2):
            f.set_estimate(x, P)
            self.wind_resets += 1

    def predict(self, acceleration_hook_ned: Any, dt: float, velocity_hook_ned: Any = None) -> None:
        """Propagate over dt [s] > 0 with the hook's acceleration (3,) [m/s^2] NED held.

        velocity_hook_ned : (3,) [m/s] NED, the hook's velocity at the step's start (the
        drag's relative wind; the wind states only); None: at rest (a hover).
        The hook's acceleration is the navigation acceleration of the centre of mass plus
        C (w' x r_ha + w x (w x r_ha)); with the 0.2 m hook offset the rotational part is
        usually below the navigation noise and the caller may pass the former alone.
        """
        a = np.ascontiguousarray(vector3("acceleration_hook_ned", acceleration_hook_ned))
        v = np.zeros(3) if velocity_hook_ned is None else velocity_hook_ned
        v = np.ascontiguousarray(vector3("velocity_hook_ned", v))
        dt = positive("dt", dt)
        self._set_period(dt)
        self._guard_wind()
        self.filter.predict(dt, hook_acceleration=a, hook_velocity=v)

    def predict_ticks(
        self, accelerations: Any, dt: float, velocities: Any = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """`predict` for each row of accelerations (k, 3) [m/s^2] and hook velocities at each
        tick's start (k, 3) [m/s] (None: at rest) over dt [s] each, compiled.

        Returns the state (k, n) and covariance (k, n, n) after every tick; the filter ends
        at the last. Identical to k calls of `predict` (tested); falls back to them if the
        compiled path meets a non-finite covariance, so the same errors are raised.
        """
        a = np.ascontiguousarray(accelerations, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
            raise ValueError(f"accelerations: expected a finite (k, 3) array, got {a.shape}")
        v = np.zeros_like(a) if velocities is None else velocities
        v = np.ascontiguousarray(v, dtype=np.float64)
        if v.shape != a.shape or not np.all(np.isfinite(v)):
            raise ValueError(f"velocities: expected a finite {a.shape} array, got {v.shape}")
        dt = positive("dt", dt)
        self._set_period(dt)
        self._guard_wind()
        f, p, n = self.filter, self.params, self.size
        xs = np.empty((a.shape[0], n))
        Ps = np.empty((a.shape[0], n, n))
        ok = _predict_ticks(
            f.x, np.linalg.cholesky(f.P), a, v, dt, f.Q, f.points.Wm, f.points.Wc,
            f.points._scale, p.length, p.gravity, self._exact, p.substeps, p.drag_per_mass,
            self._decay, xs, Ps,
        )  # fmt: skip
        if not ok:
            for k, row in enumerate(a):
                self.predict(row, dt, v[k])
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
        bool : whether an update was applied. Its NIS above `params.wind_gate` leaves the
        wind states alone (a kick is not wind); a wind estimate it takes beyond
        `params.wind_bound` is reset (and counted in `wind_resets`).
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
            hold=slice(SWING_SIZE, WIND_STATE_SIZE) if self._wind else None,
            hold_above=self.params.wind_gate,
            body_to_ned=C,
            hook_offset=r_ha,
            camera_offset=r_hc,
            measured=u,
            basis=tangent_basis(u),
        )
        self.updates += 1
        self._guard_wind()
        return True

    # -- outputs --------------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """[theta_w, phi_w, theta_w_dot, phi_w_dot] (4,), then [w_N, w_E] with the wind."""
        return self.filter.x

    @property
    def swing_angles(self) -> np.ndarray:
        """(theta_w, phi_w) (2,) [rad]."""
        return self.filter.x[:2]

    @property
    def swing_rates(self) -> np.ndarray:
        """(theta_w_dot, phi_w_dot) (2,) [rad/s]."""
        return self.filter.x[2:4]

    @property
    def wind(self) -> np.ndarray:
        """(w_N, w_E) (2,) [m/s] NED, the horizontal air velocity; zeros without the wind."""
        return self.filter.x[4:6] if self._wind else np.zeros(2)

    @property
    def wind_covariance(self) -> np.ndarray:
        """(2, 2) [(m/s)^2] of the wind; zeros without the wind states."""
        return self.filter.P[4:6, 4:6] if self._wind else np.zeros((2, 2))

    @property
    def covariance(self) -> np.ndarray:
        """P (n, n) of the state."""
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
        return v_h + C @ np.cross(w, r_ha) + self.params.length * swing_jacobian(x[:2]) @ x[2:4]
