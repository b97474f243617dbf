"""Compiled kernels of the slung-load guidance model (paper Sec. 6.1, eqs. 64-66).

Two point masses, the vehicle (mass M) and the load (mass m), joined by the distance
constraint h(q) = |d|^2 - L^2 with d = x_v - x_l, gravity along +z (NED), the input u : (3,)
a force on the vehicle. q = [x_v, y_v, z_v, x_l, y_l, z_l] [m]. Optionally a horizontal
quadratic drag on the load in a uniform air velocity w = (w_x, w_y) [m/s] (north, east):

    F = c |r| r : (2,) [N],   r = w - v_l,xy,   dF/dr = c (|r| I + r r^T / |r|)  (0 at r = 0),

with c [kg/m] (>= 0; 0 switches it off, slung_env.sim.lumped_drag gives the project's value).
It is C^1 but not C^2 at r = 0, where its Jacobian vanishes.

Variational step (forced, constrained midpoint rule, eqs. 20-29). With V linear in q and a
constant mass matrix the DEL equation gives the half-step velocity

    v_{k+1/2} = v_free - M^-1 Dh(q_k)^T lambda_k,   v_free = M^-1 (p_k + (1 - alpha) dt f_k),

with f_k = gravity + G u + F_k, so d_{k+1} = d_free - mu d_k where mu = 2 dt (1/M + 1/m)
lambda_k: |d_{k+1}|^2 = L^2 is a quadratic in mu, solved in closed form (the root that
vanishes with dt, written in the cancellation-free form). Then q_{k+1} = q_k + dt v_{k+1/2}
and p_{k+1} = M v_{k+1/2} + alpha dt (gravity + G u + F_{k+1}).

The drag enters as trapezoidal knot forcing: F_k = F(x_k) is evaluated at the knot
x_k = [q_k, p_k] with the load velocity of the VI's velocity map at alpha = 1/2,
v = P(q_k) M^-1 p_k (P the kinetic-metric projector onto the cable's tangent space,
`vi_velocity_trajectory` with offset 0), and the discrete forces are

    F_d^- = (1 - alpha) dt F(x_k),   F_d^+ = alpha dt F(x_{k+1})

(at alpha = 1/2 the trapezoidal rule for the force's virtual work: second order). F_d^-
depends on x_k only, so q_{k+1} keeps its closed form; p_{k+1} = p_hat + alpha dt
F(q_{k+1}, p_{k+1}) (p_hat without the drag) is implicit in the load's x, y momentum
through the velocity map, two unknowns that Newton's method solves to round-off
(`_implicit_drag`: the fixed-point map's contraction alpha dt |dF/dv| |dv/dp| ~
alpha dt 2 c |r| / m is 1.5 % at 10 m/s and dt = 0.1 s (measured along a 30 s random flight
in 10 m/s of wind: 1.2 % median, 1.7 % at most; 2.7 % at 18 m/s of slip), so from the
predictor p_hat + alpha dt F_k Newton takes 3 drag evaluations; a cap of
DRAG_MAX_ITERATIONS and STATUS_DRAG_NOT_CONVERGED beyond it). The last evaluation is
F(x_{k+1}) at the stored state, bit for bit the next step's F_k: a rollout carries it, so F
is not evaluated again at the knot (the linearization carries dF/dx too). (The first
version took F_d^+ = alpha dt F(x_k), explicit but first order in the forcing: its impulse
missed dt^2/2 dF/dt per step, 10x the VI's drag-free error at dt = 0.1 s.) Measured
end-position errors after 6 s against the continuous model (tests/planners/test_wind_drag.py,
the project's c = 0.0587 kg/m), at dt = 0.1 / 0.05 s:

                              swinging, 10 m/s of wind      gentle, 5 m/s, near the lean
    VI, trapezoidal drag      4.8e-3 / 1.2e-3 m, order 2.00  4.5e-4 / 1.1e-4 m, order 2.00
    VI, drag at q_alpha       4.2e-3 / 1.0e-3 m, order 2.00  4.7e-4 / 1.2e-4 m, order 2.00
      (Newton, reference)
    VI, knot drag (first)     4.6e-2 / 2.2e-2 m, order 1.07  6.9e-3 / 3.3e-3 m, order 1.05
    Euler                     2.0e-1 / 9.5e-2 m, order 1.10  8.5e-2 / 4.3e-2 m, order 1.00
    VI, no drag (its flight)  5.6e-3 / 1.4e-3 m, order 2.00

A steady lean in a steady wind is still an exact fixed point of the map (the knot velocity
is 0 at both knots, so the predictor is the solution). The linearization adds the chain rule
through F_k to A and differentiates p_{k+1}'s implicit equation, which changes A and B
(`vi_linearize_at`).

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
STATUS_DRAG_NOT_CONVERGED = 5  # the implicit drag of p_{k+1} (`_implicit_drag`) did not converge

DRAG_MAX_ITERATIONS = 30  # Newton's cap in `_implicit_drag` (3 evaluations at the planner's dt)
DRAG_TOLERANCE = 8.0 * np.finfo(np.float64).eps  # its residual's relative round-off floor

STATUS_MESSAGES = {
    STATUS_NO_REAL_ROOT: "the cable-length constraint has no real solution for this step "
    "(the motion is too violent for dt)",
    STATUS_WRONG_BRANCH: "the unconstrained motion turned the cable by more than 90 degrees "
    "in one step (dt too large for the motion)",
    STATUS_DEGENERATE: "vehicle and load positions coincide (cable direction undefined)",
    STATUS_SINGULAR: "the constraint block of the linearization is singular",
    STATUS_DRAG_NOT_CONVERGED: "the load's momentum, implicit in its own drag, did not "
    f"converge in {DRAG_MAX_ITERATIONS} Newton iterations (drag too strong for dt)",
}


@kernel
def drag_force(c, rx, ry):
    """F = c |r| r for the air velocity relative to the load r = (rx, ry) [m/s].

    Returns (F_x, F_y, J_xx, J_xy, J_yy) [N, kg/s]: the force and dF/dr =
    c (|r| I + r r^T / |r|), symmetric, taken as 0 at r = 0 (its limit; no division there).
    """
    nr = np.sqrt(rx * rx + ry * ry)
    if nr == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    cn = c * nr
    k = c / nr
    return cn * rx, cn * ry, cn + k * rx * rx, k * rx * ry, cn + k * ry * ry


@kernel
def slip_affine(q, p, M, m, wx, wy):
    """The air velocity relative to the load at the VI knot (q, p), r = w - v_l,xy with
    v = P(q) M^-1 p, as an affine map of the load's x, y momentum P = (p[3], p[4]).

    With w = M^-1 p, e = w_v - w_l, d = x_v - x_l, mu = 1/M + 1/m and
    s = d.e / (mu |d|^2), the load's velocity is v_l = w_l + s d / m (as in
    `vi_velocity_trajectory`), linear in P at fixed q and p's other entries:
    r = a - W P, W = I/m - d_xy d_xy^T / (m^2 mu |d|^2) (symmetric positive definite: its
    eigenvalues are 1/m and >= 1/(M + m)), s = s_o - (d_x P_x + d_y P_y) / (m mu |d|^2).
    Returns (a_x, a_y, W_xx, W_xy, W_yy, s_o, |d|^2); |d| = 0 gives r = 0 (all zero).
    `slip` applies it: one formula, so `_implicit_drag`'s iterates and a fresh evaluation at
    the same knot agree bit for bit.
    """
    d0 = q[0] - q[3]
    d1 = q[1] - q[4]
    d2 = q[2] - q[5]
    dd = d0 * d0 + d1 * d1 + d2 * d2
    if dd == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    iM = 1.0 / M
    im = 1.0 / m
    kd = 1.0 / ((iM + im) * dd)  # 1 / (mu |d|^2)
    so = ((d0 * p[0] + d1 * p[1] + d2 * p[2]) * iM - d2 * p[5] * im) * kd
    kk = im * im * kd
    a0 = wx - d0 * im * so
    a1 = wy - d1 * im * so
    return a0, a1, im - kk * d0 * d0, -kk * d0 * d1, im - kk * d1 * d1, so, dd


@kernel
def slip(a0, a1, w00, w01, w11, P0, P1):
    """r = a - W P : (r_x, r_y) [m/s], `slip_affine`'s map at P = (P0, P1)."""
    return a0 - (w00 * P0 + w01 * P1), a1 - (w01 * P0 + w11 * P1)


@kernel
def knot_slip(q, p, M, m, wx, wy):
    """The air velocity relative to the load at the VI knot (q, p) (`slip_affine`).

    Returns (r_x, r_y, s, |d|^2) with s = d.e / (mu |d|^2); |d| = 0 gives r = 0.
    """
    a0, a1, w00, w01, w11, so, dd = slip_affine(q, p, M, m, wx, wy)
    if dd == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    rx, ry = slip(a0, a1, w00, w01, w11, p[3], p[4])
    s = so - ((q[0] - q[3]) * p[3] + (q[1] - q[4]) * p[4]) / (m * (1.0 / M + 1.0 / m) * dd)
    return rx, ry, s, dd


@kernel
def knot_drag_force(q, p, M, m, c, wx, wy):
    """(F_x, F_y) [N], the load's drag c |r| r at the VI knot (q, p) (`slip_affine`)."""
    a0, a1, w00, w01, w11, _, _ = slip_affine(q, p, M, m, wx, wy)
    rx, ry = slip(a0, a1, w00, w01, w11, p[3], p[4])
    F0, F1, _, _, _ = drag_force(c, rx, ry)
    return F0, F1


@kernel
def knot_drag_jacobian(q, p, M, m, c, wx, wy, dF):
    """dF : (2, 12), the Jacobian of `knot_drag_force` in x = [q, p]: -(dF/dr)(dv_l/dx).

    With the notation of `knot_slip`: ds/dd_j = e_j / (mu |d|^2) - 2 s d_j / |d|^2,
    ds/de_j = d_j / (mu |d|^2); dv_l,i/dd_j = (s delta_ij + d_i ds/dd_j) / m (and
    d/dq_l = -d/dq_v), dv_l,i/dp_v,j = d_i ds/de_j / (m M), dv_l,i/dp_l,j = delta_ij / m -
    d_i ds/de_j / m^2 (the load rows of `vi_velocity_trajectory`'s Jacobian).
    """
    rx, ry, s, dd = knot_slip(q, p, M, m, wx, wy)
    _, _, Jxx, Jxy, Jyy = drag_force(c, rx, ry)
    if dd == 0.0 or (Jxx == 0.0 and Jxy == 0.0 and Jyy == 0.0):
        dF[:, :] = 0.0
        return
    iM = 1.0 / M
    im = 1.0 / m
    imd = 1.0 / ((iM + im) * dd)  # 1 / (mu |d|^2)
    two_s_dd = 2.0 * s / dd
    d0 = q[0] - q[3]
    d1 = q[1] - q[4]
    # the rows of -dF/dr applied to d_i (i = x, y) and to the unit vectors
    a0 = -(Jxx * d0 + Jxy * d1)
    a1 = -(Jxy * d0 + Jyy * d1)
    for j in range(3):
        dj = q[j] - q[3 + j]
        ej = p[j] * iM - p[3 + j] * im
        s_d = ej * imd - two_s_dd * dj
        s_e = dj * imd
        # -(dF/dr)(dv_l/dd_j) with dv_l,i/dd_j = (s delta_ij + d_i s_d) / m
        b0 = a0 * s_d
        b1 = a1 * s_d
        if j == 0:
            b0 -= Jxx * s
            b1 -= Jxy * s
        elif j == 1:
            b0 -= Jxy * s
            b1 -= Jyy * s
        dF[0, j] = b0 * im
        dF[1, j] = b1 * im
        dF[0, 3 + j] = -dF[0, j]
        dF[1, 3 + j] = -dF[1, j]
        # dv_l,i/dp_v,j = d_i s_e / (m M); dv_l,i/dp_l,j = delta_ij / m - d_i s_e / m^2
        dF[0, 6 + j] = a0 * s_e * im * iM
        dF[1, 6 + j] = a1 * s_e * im * iM
        c0 = -a0 * s_e * im * im
        c1 = -a1 * s_e * im * im
        if j == 0:
            c0 -= Jxx * im
            c1 -= Jxy * im
        elif j == 1:
            c0 -= Jxy * im
            c1 -= Jyy * im
        dF[0, 9 + j] = c0
        dF[1, 9 + j] = c1


@kernel
def knot_drag_trajectory(xs, M, m, c, wx, wy, F, dF):
    """`knot_drag_force` and `knot_drag_jacobian` at every VI state of xs : (K, 12), as
    generalized forces: writes F : (K, 6) and dF : (K, 6, 12) (zero but the load's x, y rows).
    """
    J = np.empty((2, 12))
    F[:, :] = 0.0
    dF[:, :, :] = 0.0
    for t in range(xs.shape[0]):
        F[t, 3], F[t, 4] = knot_drag_force(xs[t, :6], xs[t, 6:], M, m, c, wx, wy)
        knot_drag_jacobian(xs[t, :6], xs[t, 6:], M, m, c, wx, wy, J)
        dF[t, 3:5, :] = J


@kernel
def vi_step_forced(q, p, u, dt, alpha, M, m, L, g, c, wx, wy, F0, F1, q1, p1):
    """One constrained midpoint step with the trapezoidal drag; writes q1, p1 : (6,).

    (F0, F1) [N] is the drag at the knot x_k = [q, p] (`knot_drag_force`; 0 if c = 0), the
    F_d^- = (1 - alpha) dt F_k part, which leaves q_{k+1} in closed form. p_{k+1} is then
    implicit in its own knot's drag, p_{k+1} = p_hat + alpha dt F(q_{k+1}, p_{k+1}) on the
    load's x, y entries (p_hat the momentum without it), solved by Newton's method in those
    two unknowns (`_implicit_drag`). Returns (status, lambda_k, F_{k+1,x}, F_{k+1,y}): the
    drag at the new knot, evaluated there at the stored p1, which is bit for bit what the
    next step computes from it (a rollout carries it: one drag evaluation per knot).
    c [kg/m], (wx, wy) [m/s]: the load's drag and the air velocity (c = 0: no drag).
    Scalar code on purpose: no temporary arrays, so a rollout allocates nothing per step.
    """
    w = (1.0 - alpha) * dt
    # free half-step velocities (before the constraint impulse)
    vv0 = (p[0] + w * u[0]) / M
    vv1 = (p[1] + w * u[1]) / M
    vv2 = (p[2] + w * u[2]) / M + w * g
    vl0 = (p[3] + w * F0) / m
    vl1 = (p[4] + w * F1) / m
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
        return STATUS_DEGENERATE, 0.0, 0.0, 0.0
    e = f0 * f0 + f1 * f1 + f2 * f2 - L * L
    disc = ddf * ddf - dd * e
    if disc < 0.0:
        return STATUS_NO_REAL_ROOT, 0.0, 0.0, 0.0
    den = ddf + np.sqrt(disc)
    if den <= 0.0:
        return STATUS_WRONG_BRANCH, 0.0, 0.0, 0.0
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
    p1[5] = m * vl2 + a * m * g
    if c == 0.0:
        p1[3] = m * vl0
        p1[4] = m * vl1
        return STATUS_OK, lam, 0.0, 0.0
    status, G0, G1 = _implicit_drag(q1, p1, m * vl0, m * vl1, a, M, m, c, wx, wy, F0, F1)
    return status, lam, G0, G1


@kernel
def _implicit_drag(q1, p1, ph0, ph1, a, M, m, c, wx, wy, F0, F1):
    """Solve P = p_hat + a F(q1, P) for the load's x, y momentum P = (p1[3], p1[4]).

    a = alpha dt; (ph0, ph1) = p_hat's load x, y entries; p1's other entries are final;
    (F0, F1) is the drag at the previous knot, whose predictor P = p_hat + a F_k (the old
    knot-forcing step) is off by about a dt dF/dt. The slip is affine in P, r = r_a - W P
    (`slip_affine`, W symmetric positive definite), and dF/dr (`drag_force`) is positive
    semidefinite, so the residual's Jacobian S = I + a (dF/dr) W has real eigenvalues >= 1
    (never singular). The fixed-point map's contraction a |dF/dv| |W| ~ alpha dt 2 c |r| / m
    is 1.5 % at 10 m/s (alpha dt = 0.05 s, the project's c), so the correction is small and
    Newton's method takes 3 drag evaluations to round-off (measured at 5-18 m/s of slip,
    contractions 1.2-2.7 %). Writes p1[3], p1[4]; returns (status, F_x, F_y) with F the drag
    at the stored p1 (the last evaluation), or STATUS_DRAG_NOT_CONVERGED after
    DRAG_MAX_ITERATIONS (a non-finite residual ends there too).
    """
    a0, a1, w00, w01, w11, _, _ = slip_affine(q1, p1, M, m, wx, wy)
    P0 = ph0 + a * F0  # the predictor
    P1 = ph1 + a * F1
    scale = max(abs(ph0), abs(ph1))
    for _ in range(DRAG_MAX_ITERATIONS):
        p1[3] = P0
        p1[4] = P1
        rx, ry = slip(a0, a1, w00, w01, w11, P0, P1)
        G0, G1, Jxx, Jxy, Jyy = drag_force(c, rx, ry)
        R0 = P0 - ph0 - a * G0
        R1 = P1 - ph1 - a * G1
        tol = DRAG_TOLERANCE * (scale + a * max(abs(G0), abs(G1)))
        if abs(R0) <= tol and abs(R1) <= tol:
            return STATUS_OK, G0, G1
        # S = I + a (dF/dr) W, dF/dr = [[Jxx, Jxy], [Jxy, Jyy]]
        S00 = 1.0 + a * (Jxx * w00 + Jxy * w01)
        S01 = a * (Jxx * w01 + Jxy * w11)
        S10 = a * (Jxy * w00 + Jyy * w01)
        S11 = 1.0 + a * (Jxy * w01 + Jyy * w11)
        inv = 1.0 / (S00 * S11 - S01 * S10)
        dP0 = (S01 * R1 - S11 * R0) * inv
        dP1 = (S10 * R0 - S00 * R1) * inv
        if max(abs(dP0), abs(dP1)) <= DRAG_TOLERANCE * max(abs(P0), abs(P1)):
            return STATUS_OK, G0, G1  # below round-off: keep p1 (F is its drag)
        P0 += dP0
        P1 += dP1
    return STATUS_DRAG_NOT_CONVERGED, 0.0, 0.0


@kernel
def vi_step(q, p, u, dt, alpha, M, m, L, g, c, wx, wy, q1, p1):
    """One constrained midpoint step from (q, p) (`vi_step_forced` with the knot's drag
    evaluated here); writes q1, p1 : (6,). Returns (status, lambda_k)."""
    F0 = 0.0
    F1 = 0.0
    if c != 0.0:
        F0, F1 = knot_drag_force(q, p, M, m, c, wx, wy)
    status, lam, _, _ = vi_step_forced(q, p, u, dt, alpha, M, m, L, g, c, wx, wy, F0, F1, q1, p1)
    return status, lam


@kernel
def vi_linearize_at(q, q1, lam, dt, alpha, M, m, A, B, Qp, dF0, dF1, work, drag):
    """Structured linearization of the constrained step (q_k, p_k, u_k) -> (q_{k+1}, p_{k+1}).

    Implicit differentiation of [DEL residual; h(q_{k+1})] = 0 in (q_{k+1}, lambda_k):
    dq_{k+1}/dp_k = dt M^-1 P with the oblique projector P = I - Dh_k^T Dh_{k+1} M^-1 / s,
    s = Dh_{k+1} M^-1 Dh_k^T; dq_{k+1}/dq_k = (dq_{k+1}/dp_k)(M/dt - lambda D^2h);
    dq_{k+1}/du_k = (1 - alpha) dt (dq_{k+1}/dp_k) G; and p_hat = M (q_{k+1} - q_k)/dt +
    alpha dt (gravity + G u) differentiated explicitly (eqs. 40-42). Writes A : (12, 12),
    B : (12, 3); Qp : (6, 6) = dq_{k+1}/dp_k; work : (2, 6) is scratch. With Dh = 2 [d, -d],
    Dh_k^T Dh_{k+1} is 4 [[D, -D], [-D, D]] with D = d_k d_{k+1}^T, and
    s = 4 (1/M + 1/m) d_{k+1} . d_k.

    If `drag`, the trapezoidal drag's two terms, with dF0 = dF_k/dx_k and dF1 =
    dF_{k+1}/dx_{k+1} : (2, 12) (`knot_drag_jacobian` at x_k and at x_{k+1}):
    - F_d^- = (1 - alpha) dt F_k enters the step as the load's momentum does, so
      dq_{k+1}/dF_j = (1 - alpha) dt Qp[:, 3 + j] and dp_hat/dF_j = M (dq_{k+1}/dF_j) / dt:
      A += (dx_{k+1}/dF_k) dF0;
    - F_d^+ = alpha dt F(x_{k+1}), implicit in p_{k+1} = p_hat + alpha dt G_l F(x_{k+1}):
      (I - alpha dt G_l F_v J_p) dp_{k+1} = dp_hat + alpha dt G_l F_v J_q dq_{k+1}, with
      F_v J_q, F_v J_p = dF1's q and p halves. Only the load's x, y rows (9, 10) change:
      dp_{k+1} = dp_hat + alpha dt G_l y with (I2 - alpha dt dF1[:, 9:11]) y = dF1 [dq_{k+1};
      dp_hat], one 2 x 2 solve for all 15 columns of [A, B] (A and B both change).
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
    w = (1.0 - alpha) * dt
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
    if not drag:
        return STATUS_OK
    # F_d^-: the q rows get (dq_{k+1}/dF_k) dF0; the p rows follow from them (p_hat's
    # derivative is M/dt (dq_{k+1} - dq_k) + alpha dt G du, B's p rows are unchanged)
    for i in range(6):
        x0 = w * Qp[i, 3]
        x1 = w * Qp[i, 4]
        for j in range(12):
            A[i, j] += x0 * dF0[0, j] + x1 * dF0[1, j]
        mass_i = M if i < 3 else m
        for j in range(12):
            A[6 + i, j] = mass_i / dt * (A[i, j] - (1.0 if i == j else 0.0))
    # F_d^+: rows 9, 10 += alpha dt S^-1 z with z = dF1 [dq_{k+1}; dp_hat] = E dq_{k+1}
    # - dF1_p M/dt [I, 0 | 0] + alpha dt dF1_p [0, 0 | G], E = dF1_q + dF1_p M/dt : (2, 6)
    a = alpha * dt
    S00 = 1.0 - a * dF1[0, 9]
    S01 = -a * dF1[0, 10]
    S10 = -a * dF1[1, 9]
    S11 = 1.0 - a * dF1[1, 10]
    det = S00 * S11 - S01 * S10
    if not (abs(det) > 1e-300):
        return STATUS_SINGULAR
    T00 = a * S11 / det  # alpha dt S^-1
    T01 = -a * S01 / det
    T10 = -a * S10 / det
    T11 = a * S00 / det
    E = work
    for i in range(6):
        mass_i = M if i < 3 else m
        E[0, i] = dF1[0, i] + dF1[0, 6 + i] * mass_i / dt
        E[1, i] = dF1[1, i] + dF1[1, 6 + i] * mass_i / dt
    for j in range(12):
        z0 = (E[0, 0] * A[0, j] + E[0, 1] * A[1, j]) + (E[0, 2] * A[2, j] + E[0, 3] * A[3, j])
        z0 += E[0, 4] * A[4, j] + E[0, 5] * A[5, j]
        z1 = (E[1, 0] * A[0, j] + E[1, 1] * A[1, j]) + (E[1, 2] * A[2, j] + E[1, 3] * A[3, j])
        z1 += E[1, 4] * A[4, j] + E[1, 5] * A[5, j]
        if j < 6:
            mass_j = M if j < 3 else m
            z0 -= dF1[0, 6 + j] * mass_j / dt
            z1 -= dF1[1, 6 + j] * mass_j / dt
        A[9, j] += T00 * z0 + T01 * z1
        A[10, j] += T10 * z0 + T11 * z1
    for j in range(3):
        z0 = (E[0, 0] * B[0, j] + E[0, 1] * B[1, j]) + (E[0, 2] * B[2, j] + E[0, 3] * B[3, j])
        z0 += E[0, 4] * B[4, j] + E[0, 5] * B[5, j] + a * dF1[0, 6 + j]
        z1 = (E[1, 0] * B[0, j] + E[1, 1] * B[1, j]) + (E[1, 2] * B[2, j] + E[1, 3] * B[3, j])
        z1 += E[1, 4] * B[4, j] + E[1, 5] * B[5, j] + a * dF1[1, 6 + j]
        B[9, j] += T00 * z0 + T01 * z1
        B[10, j] += T10 * z0 + T11 * z1
    return STATUS_OK


@kernel
def vi_rollout(q0, p0, us, dt, alpha, M, m, L, g, c, wx, wy):
    """Propagate N steps from (q0, p0) under us : (N, 3), with the load's drag c, (wx, wy).

    The drag at each knot is evaluated once, by the step that ends there, and carried.
    Returns (xs : (N+1, 12) with x = [q, p], lams : (N,), status, knot of the failure or -1).
    """
    n = us.shape[0]
    xs = np.full((n + 1, 12), np.nan)
    lams = np.full(n, np.nan)
    xs[0, :6] = q0
    xs[0, 6:] = p0
    F0 = 0.0
    F1 = 0.0
    if c != 0.0:
        F0, F1 = knot_drag_force(xs[0, :6], xs[0, 6:], M, m, c, wx, wy)
    for k in range(n):
        status, lam, F0, F1 = vi_step_forced(
            xs[k, :6], xs[k, 6:], us[k], dt, alpha, M, m, L, g, c, wx, wy, F0, F1,
            xs[k + 1, :6], xs[k + 1, 6:],
        )  # fmt: skip
        if status != STATUS_OK:
            return xs, lams, status, k
        lams[k] = lam
    return xs, lams, STATUS_OK, -1


@kernel
def vi_linearize_trajectory(xs, us, dt, alpha, M, m, L, g, c, wx, wy):
    """(A_k, B_k) at every knot of xs : (N+1, 12) or (N, 12) under us : (N, 3).

    Each knot's step is taken again (its q_{k+1}, lambda_k and p_{k+1}); with drag, the drag
    and its Jacobian at x_{k+1} are carried to the next knot when xs[k+1] is that x_{k+1}
    bit for bit (xs a rollout of us), else evaluated at xs[k+1]: the result is the same.
    Returns (As : (N, 12, 12), Bs : (N, 12, 3), status, failing knot or -1).
    """
    n = us.shape[0]
    As = np.zeros((n, 12, 12))
    Bs = np.zeros((n, 12, 3))
    x1 = np.empty(12)
    Qp = np.empty((6, 6))
    dF0 = np.zeros((2, 12))
    dF1 = np.zeros((2, 12))
    work = np.empty((2, 6))
    drag = c != 0.0
    F0 = 0.0
    F1 = 0.0
    carried = False
    for k in range(n):
        q = xs[k, :6]
        p = xs[k, 6:]
        if drag:
            if carried:
                for i in range(12):
                    if xs[k, i] != x1[i]:
                        carried = False
                        break
            if carried:
                dF0[:, :] = dF1
            else:
                F0, F1 = knot_drag_force(q, p, M, m, c, wx, wy)
                knot_drag_jacobian(q, p, M, m, c, wx, wy, dF0)
        status, lam, F0, F1 = vi_step_forced(
            q, p, us[k], dt, alpha, M, m, L, g, c, wx, wy, F0, F1, x1[:6], x1[6:]
        )
        if status == STATUS_OK:
            if drag:
                knot_drag_jacobian(x1[:6], x1[6:], M, m, c, wx, wy, dF1)
                carried = True
            status = vi_linearize_at(q, x1[:6], lam, dt, alpha, M, m, As[k], Bs[k], Qp, dF0,
                                     dF1, work, drag)  # fmt: skip
        if status != STATUS_OK:
            return As, Bs, status, k
    return As, Bs, STATUS_OK, -1


@kernel
def constrained_acceleration(q, v, u, M, m, g, c, wx, wy, a):
    """Continuous dynamics with the cable force found at acceleration level.

    M a = f_gravity + G u + F_load - Dh^T Lambda with Dh a + 2 |ddot|^2 = 0, which gives
    Lambda = (d.(u / M - F / m) + |ddot|^2) / (2 (1/M + 1/m) |d|^2), F = [F_x, F_y, 0] the
    load's drag c |r| r, r = (wx, wy) - v_l,xy. Writes a : (6,).
    Returns (status, Lambda); Lambda > 0 means the cable pulls (tension 2 Lambda |d| [N]).
    """
    F0 = 0.0
    F1 = 0.0
    if c != 0.0:
        F0, F1, _, _, _ = drag_force(c, wx - v[3], wy - v[4])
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
    dF = (q[0] - q[3]) * F0 + (q[1] - q[4]) * F1
    lam = (du / M - dF / m + dvdv) / (2.0 * (1.0 / M + 1.0 / m) * dd)
    for i in range(3):
        di = q[i] - q[3 + i]
        a[i] = u[i] / M - 2.0 * lam * di / M
        a[3 + i] = 2.0 * lam * di / m
    a[3] += F0 / m
    a[4] += F1 / m
    a[2] += g
    a[5] += g
    return STATUS_OK, lam


@kernel
def acceleration_jacobians(q, v, u, M, m, g, c, wx, wy, a_q, a_v, a_u, work):
    """Jacobians of `constrained_acceleration`: a_q, a_v : (6, 6), a_u : (6, 3).

    The drag F(v_l) adds, with G = dF/dv_l = -dF/dr (2 x 2): its own G / m on the load and
    Lambda's dependence through F, dLambda/dv_l = -(d_xy . G) / (m den).
    work : (5, 3) is scratch (so a trajectory's linearization allocates it once).
    """
    F0 = 0.0
    F1 = 0.0
    G00 = 0.0
    G01 = 0.0
    G11 = 0.0
    if c != 0.0:
        F0, F1, G00, G01, G11 = drag_force(c, wx - v[3], wy - v[4])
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
    num = du / M - (d[0] * F0 + d[1] * F1) / m + dvdv
    lam = num / den
    # gradients of Lambda with respect to d, ddot and u
    for i in range(3):
        Fi = F0 if i == 0 else (F1 if i == 1 else 0.0)
        g_d[i] = (
            u[i] / (M * den) - Fi / (m * den) - num * 4.0 * (1.0 / M + 1.0 / m) * d[i] / (den * den)
        )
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
    if c != 0.0:
        # dF/dv_l = -dF/dr, and Lambda's part dLambda/dv_l,k = -(d_xy . dF/dv_l,k) / (m den)
        for k in range(2):
            G0k = -(G00 if k == 0 else G01)
            G1k = -(G01 if k == 0 else G11)
            lam_k = -(d[0] * G0k + d[1] * G1k) / (m * den)
            for i in range(3):
                a_v[i, 3 + k] -= 2.0 * d[i] * lam_k / M
                a_v[3 + i, 3 + k] += 2.0 * d[i] * lam_k / m
            a_v[3, 3 + k] += G0k / m
            a_v[4, 3 + k] += G1k / m
    return STATUS_OK


@kernel
def euler_rollout(q0, v0, us, dt, M, m, g, c, wx, wy):
    """Explicit Euler on x = [q, qdot] : (12,). Returns (xs : (N+1, 12), status, knot or -1)."""
    n = us.shape[0]
    xs = np.full((n + 1, 12), np.nan)
    xs[0, :6] = q0
    xs[0, 6:] = v0
    a = np.empty(6)
    for k in range(n):
        status, _ = constrained_acceleration(xs[k, :6], xs[k, 6:], us[k], M, m, g, c, wx, wy, a)
        if status != STATUS_OK:
            return xs, status, k
        for i in range(6):
            xs[k + 1, i] = xs[k, i] + dt * xs[k, 6 + i]
            xs[k + 1, 6 + i] = xs[k, 6 + i] + dt * a[i]
    return xs, STATUS_OK, -1


@kernel
def euler_linearize_at(q, v, u, dt, M, m, g, c, wx, wy, A, B, a_q, a_v, a_u, work):
    """A = I + dt f_x, B = dt f_u of the Euler step at one knot; A : (12, 12), B : (12, 3).

    a_q, a_v : (6, 6), a_u : (6, 3) and work : (5, 3) are scratch.
    """
    status = acceleration_jacobians(q, v, u, M, m, g, c, wx, wy, a_q, a_v, a_u, work)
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
def euler_linearize_trajectory(xs, us, dt, M, m, g, c, wx, wy):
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
            xs[k, :6], xs[k, 6:], us[k], dt, M, m, g, c, wx, wy, As[k], Bs[k], a_q, a_v, a_u,
            work,
        )  # fmt: skip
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
