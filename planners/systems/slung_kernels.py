"""Compiled kernels of the slung-load guidance model (paper Sec. 6.1, eqs. 64-66).

Two point masses, the vehicle (mass M) and the load (mass m), joined by the distance
constraint h(q) = |d|^2 - L^2 with d = x_v - x_l, gravity along +z (NED), the input u : (3,)
a force on the vehicle. q = [x_v, y_v, z_v, x_l, y_l, z_l] [m].

Variational step (forced, constrained midpoint rule, eqs. 20-29). With V linear in q and a
constant mass matrix the DEL equation gives the half-step velocity

    v_{k+1/2} = v_free - M^-1 Dh(q_k)^T lambda_k,   v_free = M^-1 (p_k + (1 - alpha) dt f),

with f = gravity + G u, so d_{k+1} = d_free - mu d_k where mu = 2 dt (1/M + 1/m) lambda_k:
|d_{k+1}|^2 = L^2 is a quadratic in mu, solved in closed form (the root that vanishes with
dt, written in the cancellation-free form). Then q_{k+1} = q_k + dt v_{k+1/2} and
p_{k+1} = M v_{k+1/2} + alpha dt f.

Every kernel returns a status: 0 = success, otherwise one of the STATUS_* codes below.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Every denominator below is a validated positive parameter (M, m, dt) or is checked before
# the division, so numpy's error model (no zero-division checks, 2x faster here) is safe.
kernel = njit(cache=True, error_model="numpy")

STATUS_OK = 0
STATUS_NO_REAL_ROOT = 1  # the cable length cannot be met this step (motion too violent for dt)
STATUS_WRONG_BRANCH = 2  # the free motion turned the cable by more than 90 degrees in one step
STATUS_DEGENERATE = 3  # vehicle and load coincide: the constraint direction is undefined
STATUS_SINGULAR = 4  # the linearization's constraint block is singular

STATUS_MESSAGES = {
    STATUS_NO_REAL_ROOT: "the cable-length constraint has no real solution for this step "
    "(the motion is too violent for dt)",
    STATUS_WRONG_BRANCH: "the unconstrained motion turned the cable by more than 90 degrees "
    "in one step (dt too large for the motion)",
    STATUS_DEGENERATE: "vehicle and load positions coincide (cable direction undefined)",
    STATUS_SINGULAR: "the constraint block of the linearization is singular",
}


@kernel
def vi_step(q, p, u, dt, alpha, M, m, L, g, q1, p1):
    """One constrained midpoint step; writes q1, p1 : (6,). Returns (status, lambda_k).

    Scalar code on purpose: no temporary arrays, so a rollout allocates nothing per step.
    """
    w = (1.0 - alpha) * dt
    # free half-step velocities (before the constraint impulse)
    vv0 = (p[0] + w * u[0]) / M
    vv1 = (p[1] + w * u[1]) / M
    vv2 = (p[2] + w * u[2]) / M + w * g
    vl0 = p[3] / m
    vl1 = p[4] / m
    vl2 = p[5] / m + w * g
    d0 = q[0] - q[3]
    d1 = q[1] - q[4]
    d2 = q[2] - q[5]
    f0 = d0 + dt * (vv0 - vl0)
    f1 = d1 + dt * (vv1 - vl1)
    f2 = d2 + dt * (vv2 - vl2)
    dd = d0 * d0 + d1 * d1 + d2 * d2
    ddf = d0 * f0 + d1 * f1 + d2 * f2
    if dd == 0.0:
        return STATUS_DEGENERATE, 0.0
    e = f0 * f0 + f1 * f1 + f2 * f2 - L * L
    disc = ddf * ddf - dd * e
    if disc < 0.0:
        return STATUS_NO_REAL_ROOT, 0.0
    den = ddf + np.sqrt(disc)
    if den <= 0.0:
        return STATUS_WRONG_BRANCH, 0.0
    mu = e / den  # the small root of dd mu^2 - 2 ddf mu + e = 0
    lam = mu / (2.0 * dt * (1.0 / M + 1.0 / m))
    cv = 2.0 * lam / M
    cl = 2.0 * lam / m
    vv0 -= cv * d0
    vv1 -= cv * d1
    vv2 -= cv * d2
    vl0 += cl * d0
    vl1 += cl * d1
    vl2 += cl * d2
    q1[0] = q[0] + dt * vv0
    q1[1] = q[1] + dt * vv1
    q1[2] = q[2] + dt * vv2
    q1[3] = q[3] + dt * vl0
    q1[4] = q[4] + dt * vl1
    q1[5] = q[5] + dt * vl2
    a = alpha * dt
    p1[0] = M * vv0 + a * u[0]
    p1[1] = M * vv1 + a * u[1]
    p1[2] = M * vv2 + a * (u[2] + M * g)
    p1[3] = m * vl0
    p1[4] = m * vl1
    p1[5] = m * vl2 + a * m * g
    return STATUS_OK, lam


@kernel
def vi_linearize_at(q, q1, lam, dt, alpha, M, m, A, B, Qp):
    """Structured linearization of the constrained step (q_k, p_k, u_k) -> (q_{k+1}, p_{k+1}).

    Implicit differentiation of [DEL residual; h(q_{k+1})] = 0 in (q_{k+1}, lambda_k):
    dq_{k+1}/dp_k = dt M^-1 P with the oblique projector P = I - Dh_k^T Dh_{k+1} M^-1 / s,
    s = Dh_{k+1} M^-1 Dh_k^T; dq_{k+1}/dq_k = (dq_{k+1}/dp_k)(M/dt - lambda D^2h);
    dq_{k+1}/du_k = (1 - alpha) dt (dq_{k+1}/dp_k) G; and p_{k+1} = M (q_{k+1} - q_k)/dt +
    alpha dt f differentiated explicitly (eqs. 40-42). Writes A : (12, 12), B : (12, 3);
    Qp : (6, 6) is scratch. With Dh = 2 [d, -d], Dh_k^T Dh_{k+1} is 4 [[D, -D], [-D, D]] with
    D = d_k d_{k+1}^T, and s = 4 (1/M + 1/m) d_{k+1} . d_k.
    """
    s = 0.0
    for i in range(3):
        s += (q1[i] - q1[3 + i]) * (q[i] - q[3 + i])
    s *= 4.0 * (1.0 / M + 1.0 / m)
    if not (abs(s) > 1e-300):
        return STATUS_SINGULAR
    for i in range(6):
        inv_i = 1.0 / M if i < 3 else 1.0 / m
        hk_i = 2.0 * (q[i % 3] - q[3 + i % 3]) * (1.0 if i < 3 else -1.0)
        for j in range(6):
            inv_j = 1.0 / M if j < 3 else 1.0 / m
            h1_j = 2.0 * (q1[j % 3] - q1[3 + j % 3]) * (1.0 if j < 3 else -1.0)
            Qp[i, j] = dt * inv_i * ((1.0 if i == j else 0.0) - hk_i * h1_j * inv_j / s)
    for i in range(6):
        mass_i = M if i < 3 else m
        for j in range(6):
            mass_j = M if j < 3 else m
            # column j of D^2h / 2 = [[I, -I], [-I, I]]
            jj = j + 3 if j < 3 else j - 3
            qq = Qp[i, j] * mass_j / dt - 2.0 * lam * (Qp[i, j] - Qp[i, jj])
            A[i, j] = qq
            A[i, 6 + j] = Qp[i, j]
            A[6 + i, j] = mass_i / dt * (qq - (1.0 if i == j else 0.0))
            A[6 + i, 6 + j] = mass_i / dt * Qp[i, j]
        for j in range(3):
            qu = (1.0 - alpha) * dt * Qp[i, j]
            B[i, j] = qu
            B[6 + i, j] = mass_i / dt * qu + (alpha * dt if i == j else 0.0)
    return STATUS_OK


@kernel
def vi_rollout(q0, p0, us, dt, alpha, M, m, L, g):
    """Propagate N steps from (q0, p0) under us : (N, 3).

    Returns (xs : (N+1, 12) with x = [q, p], lams : (N,), status, knot of the failure or -1).
    """
    n = us.shape[0]
    xs = np.full((n + 1, 12), np.nan)
    lams = np.full(n, np.nan)
    xs[0, :6] = q0
    xs[0, 6:] = p0
    for k in range(n):
        status, lam = vi_step(
            xs[k, :6], xs[k, 6:], us[k], dt, alpha, M, m, L, g, xs[k + 1, :6], xs[k + 1, 6:]
        )
        if status != STATUS_OK:
            return xs, lams, status, k
        lams[k] = lam
    return xs, lams, STATUS_OK, -1


@kernel
def vi_linearize_trajectory(xs, us, dt, alpha, M, m, L, g):
    """(A_k, B_k) at every knot of xs : (N+1, 12) under us : (N, 3).

    Returns (As : (N, 12, 12), Bs : (N, 12, 3), status, failing knot or -1).
    """
    n = us.shape[0]
    As = np.zeros((n, 12, 12))
    Bs = np.zeros((n, 12, 3))
    q1 = np.empty(6)
    p1 = np.empty(6)
    Qp = np.empty((6, 6))
    for k in range(n):
        status, lam = vi_step(xs[k, :6], xs[k, 6:], us[k], dt, alpha, M, m, L, g, q1, p1)
        if status == STATUS_OK:
            status = vi_linearize_at(xs[k, :6], q1, lam, dt, alpha, M, m, As[k], Bs[k], Qp)
        if status != STATUS_OK:
            return As, Bs, status, k
    return As, Bs, STATUS_OK, -1


@kernel
def constrained_acceleration(q, v, u, M, m, g, a):
    """Continuous dynamics with the cable force found at acceleration level.

    M a = f_gravity + G u - Dh^T Lambda with Dh a + 2 |ddot|^2 = 0, which gives
    Lambda = (d.u / M + |ddot|^2) / (2 (1/M + 1/m) |d|^2). Writes a : (6,).
    Returns (status, Lambda); Lambda > 0 means the cable pulls (tension 2 Lambda |d| [N]).
    """
    dd = 0.0
    du = 0.0
    dvdv = 0.0
    for i in range(3):
        di = q[i] - q[3 + i]
        dvi = v[i] - v[3 + i]
        dd += di * di
        du += di * u[i]
        dvdv += dvi * dvi
    if dd == 0.0:
        return STATUS_DEGENERATE, 0.0
    lam = (du / M + dvdv) / (2.0 * (1.0 / M + 1.0 / m) * dd)
    for i in range(3):
        di = q[i] - q[3 + i]
        a[i] = u[i] / M - 2.0 * lam * di / M
        a[3 + i] = 2.0 * lam * di / m
    a[2] += g
    a[5] += g
    return STATUS_OK, lam


@kernel
def acceleration_jacobians(q, v, u, M, m, g, a_q, a_v, a_u, work):
    """Jacobians of `constrained_acceleration`: a_q, a_v : (6, 6), a_u : (6, 3).

    work : (5, 3) is scratch (so a trajectory's linearization allocates it once).
    """
    d, dv, g_d, g_dv, g_u = work[0], work[1], work[2], work[3], work[4]
    dd = 0.0
    du = 0.0
    dvdv = 0.0
    for i in range(3):
        d[i] = q[i] - q[3 + i]
        dv[i] = v[i] - v[3 + i]
        dd += d[i] * d[i]
        du += d[i] * u[i]
        dvdv += dv[i] * dv[i]
    if dd == 0.0:
        return STATUS_DEGENERATE
    den = 2.0 * (1.0 / M + 1.0 / m) * dd
    num = du / M + dvdv
    lam = num / den
    # gradients of Lambda with respect to d, ddot and u
    for i in range(3):
        g_d[i] = u[i] / (M * den) - num * 4.0 * (1.0 / M + 1.0 / m) * d[i] / (den * den)
        g_dv[i] = 2.0 * dv[i] / den
        g_u[i] = d[i] / (M * den)
    for i in range(3):
        for j in range(3):
            eye = 1.0 if i == j else 0.0
            # d(2 Lambda d_i)/d d_j and its velocity / input counterparts
            c_d = 2.0 * (lam * eye + d[i] * g_d[j])
            c_dv = 2.0 * d[i] * g_dv[j]
            c_u = 2.0 * d[i] * g_u[j]
            a_q[i, j] = -c_d / M
            a_q[i, 3 + j] = c_d / M
            a_q[3 + i, j] = c_d / m
            a_q[3 + i, 3 + j] = -c_d / m
            a_v[i, j] = -c_dv / M
            a_v[i, 3 + j] = c_dv / M
            a_v[3 + i, j] = c_dv / m
            a_v[3 + i, 3 + j] = -c_dv / m
            a_u[i, j] = eye / M - c_u / M
            a_u[3 + i, j] = c_u / m
    return STATUS_OK


@kernel
def euler_rollout(q0, v0, us, dt, M, m, g):
    """Explicit Euler on x = [q, qdot] : (12,). Returns (xs : (N+1, 12), status, knot or -1)."""
    n = us.shape[0]
    xs = np.full((n + 1, 12), np.nan)
    xs[0, :6] = q0
    xs[0, 6:] = v0
    a = np.empty(6)
    for k in range(n):
        status, _ = constrained_acceleration(xs[k, :6], xs[k, 6:], us[k], M, m, g, a)
        if status != STATUS_OK:
            return xs, status, k
        for i in range(6):
            xs[k + 1, i] = xs[k, i] + dt * xs[k, 6 + i]
            xs[k + 1, 6 + i] = xs[k, 6 + i] + dt * a[i]
    return xs, STATUS_OK, -1


@kernel
def euler_linearize_at(q, v, u, dt, M, m, g, A, B, a_q, a_v, a_u, work):
    """A = I + dt f_x, B = dt f_u of the Euler step at one knot; A : (12, 12), B : (12, 3).

    a_q, a_v : (6, 6), a_u : (6, 3) and work : (5, 3) are scratch.
    """
    status = acceleration_jacobians(q, v, u, M, m, g, a_q, a_v, a_u, work)
    if status != STATUS_OK:
        return status
    A[:, :] = 0.0
    B[:, :] = 0.0
    for i in range(12):
        A[i, i] = 1.0
    for i in range(6):
        A[i, 6 + i] = dt
        for j in range(6):
            A[6 + i, j] = dt * a_q[i, j]
            A[6 + i, 6 + j] += dt * a_v[i, j]
        for j in range(3):
            B[6 + i, j] = dt * a_u[i, j]
    return STATUS_OK


@kernel
def euler_linearize_trajectory(xs, us, dt, M, m, g):
    """Euler (A_k, B_k) at every knot. Returns (As, Bs, status, failing knot or -1)."""
    n = us.shape[0]
    As = np.empty((n, 12, 12))
    Bs = np.empty((n, 12, 3))
    a_q = np.empty((6, 6))
    a_v = np.empty((6, 6))
    a_u = np.empty((6, 3))
    work = np.empty((5, 3))
    for k in range(n):
        status = euler_linearize_at(
            xs[k, :6], xs[k, 6:], us[k], dt, M, m, g, As[k], Bs[k], a_q, a_v, a_u, work
        )
        if status != STATUS_OK:
            return As, Bs, status, k
    return As, Bs, STATUS_OK, -1


@kernel
def vi_velocity_trajectory(xs, offset, M, m, vs, J):
    """Velocity qdot = P(q) M^-1 (p - offset) at every knot, and its Jacobian in x = [q, p].

    P is the mass-weighted projector onto the cable's tangent space: with w = M^-1 (p - offset),
    d = x_v - x_l and c = d.(w_v - w_l) / ((1/M + 1/m) |d|^2), qdot_v = w_v - c d / M and
    qdot_l = w_l + c d / m. xs : (K, 12); offset : (6,); writes vs : (K, 6), J : (K, 6, 12).
    Returns (status, failing knot or -1).
    """
    mu = 1.0 / M + 1.0 / m
    d = np.empty(3)
    dw = np.empty(3)
    c_d = np.empty(3)
    c_w = np.empty(3)
    for t in range(xs.shape[0]):
        dd = 0.0
        ddw = 0.0
        for i in range(3):
            d[i] = xs[t, i] - xs[t, 3 + i]
            dw[i] = (xs[t, 6 + i] - offset[i]) / M - (xs[t, 9 + i] - offset[3 + i]) / m
            dd += d[i] * d[i]
            ddw += d[i] * dw[i]
        if dd == 0.0:
            return STATUS_DEGENERATE, t
        c = ddw / (mu * dd)
        for i in range(3):
            c_d[i] = dw[i] / (mu * dd) - 2.0 * c * d[i] / dd
            c_w[i] = d[i] / (mu * dd)
        for i in range(3):
            vs[t, i] = (xs[t, 6 + i] - offset[i]) / M - c * d[i] / M
            vs[t, 3 + i] = (xs[t, 9 + i] - offset[3 + i]) / m + c * d[i] / m
            for j in range(3):
                eye = 1.0 if i == j else 0.0
                g = c * eye + d[i] * c_d[j]  # d(c d_i) / d d_j
                J[t, i, j] = -g / M
                J[t, i, 3 + j] = g / M
                J[t, 3 + i, j] = g / m
                J[t, 3 + i, 3 + j] = -g / m
                # d(c d_i)/dp_v,j = d_i c_w_j / M and d/dp_l,j = -d_i c_w_j / m
                J[t, i, 6 + j] = eye / M - d[i] * c_w[j] / (M * M)
                J[t, i, 9 + j] = d[i] * c_w[j] / (M * m)
                J[t, 3 + i, 6 + j] = d[i] * c_w[j] / (m * M)
                J[t, 3 + i, 9 + j] = eye / m - d[i] * c_w[j] / (m * m)
    return STATUS_OK, -1
