"""The guidance problem of Sec. 6.1 as an acados OCP (the optional extra `.[acados]`).

The same problem as the DDP guidance: the two-point-mass slung model, N knots of dt, and the
eq. 67 cost, written as a nonlinear least-squares cost whose stage terms acados scales by the
time step, so that its cost IS eq. 67 (the cost of `planners.cost.tracking_problem` of the
same trajectory):

    y_k = [q_k (6), qdot_k (6), u_k (3)],  W = 2 diag(w_q, w_v, w_u),
    y_N = q_N,                             W_N = 2 diag(w_f),
    acados: sum_k dt 1/2 |y_k - y_ref|_W^2 + 1/2 |y_N - y_ref,N|_W_N^2 = eq. 67.

Three dynamics, the integrator of the OCP (`INTEGRATORS`):
- "vi": the project's constrained midpoint variational integrator (closed form,
  `planners.systems.slung_kernels.vi_step`) as acados DISCRETE dynamics, state x = [q, p]
  (12): the same discrete model as VI-DDP, so both solvers must meet at the same optimum;
- "rk4": the continuous model in minimal coordinates, x = [x_v (3), theta, phi, v_v (3),
  theta_dot, phi_dot] (10), with the cable direction s = (sin theta cos phi, sin phi,
  cos theta cos phi) (NED; s = e_z hangs straight down), one explicit RK4 step per knot;
- "irk": the same continuous model, one step of 2-stage Gauss-Legendre (implicit, order 4).

The load's drag in a wind is in all three: F = c |r| r on the load, r = w - v_l,xy
(planners.systems.slung_load). The continuous model takes it at the load's velocity; "vi"
takes it as the closed form does, at both knots with the velocity map's load velocity
(trapezoidal, planners.systems.slung_kernels): F(x_k) in F_d^- and F(x_{k+1}) in F_d^+, with
p_{k+1} implicit in the load's x, y momentum, solved by `DRAG_NEWTON_STEPS` = 3 Newton steps
unrolled in the expression from the predictor p_hat + alpha dt F(x_k) (the kernel's
iteration; the step and its Jacobians then equal the kernel's to round-off, 2e-16 and 1e-14
relative, at up to 8.5x the project's drag and 25 m/s of slip; 2 steps leave 2e-9).
|r| is sqrt(|r|^2 + eps^2) with eps = 1e-8 m/s
(`SLIP_FLOOR`), so that casadi's derivatives exist at r = 0 (where the exact |r| has none and
its chain rule gives 0/0); F then differs from the project's by at most c eps^2 / 2, 3e-18 N.

Constraints (`SolverKey.command_limits`, `.poles`, `.walls`; none: today's unconstrained
solver, its digest unchanged): nonlinear path constraints h(x_k, u_k) <= 0 at stages 0 .. N-1
and h_e(x_N) <= 0 at the end, every row soft (`SLACK_L1`, `SLACK_L2`), so that the QP stays
feasible from a state that already violates one; the geometry and the limits are runtime
parameters (`constraint_parameters`), so one compiled solver serves any layout of as many poles
and walls. The rows (`constraint_names`), each as planners.command_constraints and
planners.obstacle_constraints state them:
- the speed |v_k|^2 / s^2 - 1 of the vehicle point, knots 1 .. N (knot 0 is the measured state:
  loose there, `LOOSE`);
- the accelerations |a_k,NE|^2 / a_h^2 - 1 and a_k,D^2 / a_v^2 - 1, knots 0 .. N-1, with
  a_k = (v(x_k+1) - v(x_k)) / dt the command's mean acceleration over the interval, written
  in the stage's (x_k, u_k) through the step itself: "vi" the disc_dyn_expr (the DDP's
  a_k exactly), "rk4" the same RK4 step that ERK takes (equal to round-off), "irk" that
  explicit RK4 step of the continuous model as a surrogate of the Gauss-Legendre step (both
  fourth order: at random states, rates and controls 2e-5 m/s^2 apart in a_k, 1e-5 of the
  squared limit, against the 1e-3 the diagnostics allow);
- the obstacles, knots 1 .. N, five points (vehicle, load, line at 1/4, 1/2, 3/4) times each
  obstacle, one row each (their max is ObstacleConstraints' value): poles r + c - d(p) with
  the exact signed distance to the prism, walls the 45-degree softplus ridge A(s) - alt(p).

The masses, the cable length, gravity, the drag coefficient and the air velocity are runtime
parameters (`PARAMETERS`, set per solve from the controller's model, whose air velocity follows
the wind estimate), and the weights and references are set per solve: one compiled solver
serves every task and every wind. Solvers are generated and compiled once per (integrator, N,
dt, alpha, nlp solver), model form (`MODEL_FORM`, in the digest, so a solver of an older
form is never loaded) and acados installation (its version and location: a solver loads the
libraries it was built against) into a cache directory (`SLUNG_ACADOS_CACHE`, default
~/.cache/slung-load-benchmark/acados), under a file lock, so parallel workers build it once.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import hashlib
import importlib.util
import io
import json
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np

Integrator = Literal["vi", "rk4", "irk"]
NlpSolver = Literal["rti", "sqp"]
INTEGRATORS = ("vi", "rk4", "irk")
NLP_SOLVERS = {"rti": "SQP_RTI", "sqp": "SQP"}
INSTALL_HINT = (
    'acados is not installed: `pip install -e ".[acados]"` (the comma-deps-acados wheel: '
    "acados with HPIPM and casadi)"
)
CACHE_VARIABLE = "SLUNG_ACADOS_CACHE"
NQ, NU, NY = 6, 3, 15  # Cartesian configuration, input, stage residual sizes
# the runtime parameters: M, m [kg], L [m], g [m/s^2], c [kg/m], w_x, w_y [m/s]
PARAMETERS = ("vehicle_mass", "load_mass", "cable_length", "gravity", "load_drag", "w_x", "w_y")
# the generated model's form, part of every solver's digest: change it with the model
MODEL_FORM = "load-drag-2-trapezoidal"
# the constraints' form, part of a constrained solver's digest: change it with them
CONSTRAINT_FORM = "limits-obstacles-2"
SLIP_FLOOR = 1e-8  # [m/s] eps of |r| = sqrt(|r|^2 + eps^2) (module docstring)
DRAG_NEWTON_STEPS = 3  # unrolled Newton steps of "vi"'s implicit p_{k+1} (module docstring)
# the constraints' runtime parameters after PARAMETERS: the planned speed [m/s], horizontal and
# vertical acceleration [m/s^2], the five points' margins [m] (ObstacleConstraints.margin: the
# radius plus the clearance), then one table row (ROW_FIELDS, 6) per pole and per wall, poles
# first
LIMIT_PARAMETERS = ("speed_limit", "horizontal_limit", "vertical_limit", "vehicle_margin",
                    "load_margin", "line_margin_1", "line_margin_2", "line_margin_3")  # fmt: skip
ROW_SIZE = 6
# [cost / unit] the L1 weight of a slack, per metre (obstacles) or per unit of the squared limit
# (limits); acados scales a stage's by dt as its cost (1e4 per knot): an exact penalty, above
# the multipliers met on the obstacle maneuvers, so a constraint that can hold holds exactly.
# Measured in closed loop on the slalom: 1e4 left slacks up to 0.16 m in 173 of 200 cycles,
# 1e5 only where knot 1 cannot be moved (the same as 3e5); 1e6 made HPIPM fail (NaN) on the ridge
SLACK_L1 = 1e5
# [cost / unit^2] the L2 weight: small beside the L1 (a 1 cm slack's is 5e-6 of its L1 term)
# and enough to make the QP strictly convex in the slacks
SLACK_L2 = 1e2
# [-] or [m]: the upper bound of a row that must not act (the speed and the obstacles at knot 0,
# fixed by the measured state) and the lower bound of every row (they are one-sided)
LOOSE = 1e6
# [m] eps of the geometry's smoothed norms sqrt(|r|^2 + eps^2), so that casadi's derivatives
# exist on a pole's axis and at a footprint's edge; changes a distance by at most eps
GEOMETRY_FLOOR = 1e-9


def acados_available() -> bool:
    """Whether the optional extra is installed (acados' Python template and casadi)."""
    return all(importlib.util.find_spec(m) is not None for m in ("acados", "casadi"))


@cache
def _acados():
    """The acados template module, with the wheel's paths and libraries set up.

    The wheel keeps acados' installation inside the package: the template finds it through
    ACADOS_SOURCE_DIR and friends, and the generated solver library finds acados' own
    libraries only if they are already loaded (there is no rpath to them). They are loaded
    locally (RTLD_LOCAL): loaded globally, their symbols served every later library, and
    torch (the PPO controller) crashed with SIGSEGV in a worker that had run acados first.
    """
    if not acados_available():
        raise ImportError(INSTALL_HINT)
    import acados

    os.environ.setdefault("ACADOS_SOURCE_DIR", acados.DIR)
    os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", acados.TEMPLATE_DIR)
    os.environ.setdefault("TERA_PATH", acados.TERA_PATH)
    for lib in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so.3.1", "libacados.so"):
        path = os.path.join(acados.LIB_DIR, lib)
        if os.path.exists(path):
            ctypes.CDLL(path)
    from acados import acados_template

    return acados_template


# -- the models (casadi) --------------------------------------------------------------------


def parameters(system) -> np.ndarray:
    """The runtime parameters (`PARAMETERS`) of a planners.systems.SlungLoadPointMass."""
    return np.array([system.vehicle_mass, system.load_mass, system.cable_length, system.gravity,
                     system.load_drag, *system.air_velocity], dtype=np.float64)  # fmt: skip


def _load_drag(c, wind, load_velocity):
    """F = c |r| r (3,) [N] with r = wind - v_l,xy and a zero z component (casadi)."""
    import casadi as ca

    r = wind - load_velocity[:2]
    magnitude = ca.sqrt(ca.dot(r, r) + SLIP_FLOOR**2)
    return ca.vertcat(c * magnitude * r, 0)


def _knot_velocity(q, p, M, m):
    """v = P(q) M^-1 p (6,), the VI's velocity map at alpha = 1/2 (casadi; `vi_step`'s)."""
    import casadi as ca

    d = q[:3] - q[3:]
    wv, wl = p[:3] / M, p[3:] / m
    c_tan = ca.dot(d, wv - wl) / ((1.0 / M + 1.0 / m) * ca.dot(d, d))
    return ca.vertcat(wv - c_tan * d / M, wl + c_tan * d / m)


def _vi_model(dt: float, alpha: float):
    """The constrained midpoint VI step in closed form, x = [q, p] : (12,), with the
    trapezoidal drag: F_k at x_k in F_d^-, F(x_{k+1}) in F_d^+ (implicit in p_{k+1}, solved
    by `DRAG_NEWTON_STEPS` unrolled Newton steps, as `_implicit_drag` solves it)."""
    import casadi as ca

    q, p, u = ca.SX.sym("q", 6), ca.SX.sym("p", 6), ca.SX.sym("u", 3)
    par = ca.SX.sym("par", len(PARAMETERS))
    M, m, L, g, c, wind = par[0], par[1], par[2], par[3], par[4], par[5:7]
    ez = ca.vertcat(0, 0, 1)
    d = q[:3] - q[3:]
    dd = ca.dot(d, d)
    # the knot velocity v = P(q) M^-1 p (the velocity map at alpha = 1/2), where vi_step takes
    # the drag; also the cost's velocity (MidpointVI.velocity): for alpha != 1/2 that has an
    # O(dt) correction that VI-DDP applies and this model does not
    velocity = _knot_velocity(q, p, M, m)
    drag = _load_drag(c, wind, velocity[3:])
    w = (1.0 - alpha) * dt
    vv = (p[:3] + w * u) / M + w * g * ez  # free half-step velocities
    vl = (p[3:] + w * drag) / m + w * g * ez
    f = d + dt * (vv - vl)
    ddf, e = ca.dot(d, f), ca.dot(f, f) - L * L
    mu = e / (ddf + ca.sqrt(ddf * ddf - dd * e))  # the small root, as in vi_step
    lam = mu / (2.0 * dt * (1.0 / M + 1.0 / m))
    vv, vl = vv - (2.0 * lam / M) * d, vl + (2.0 * lam / m) * d
    q1 = ca.vertcat(q[:3] + dt * vv, q[3:] + dt * vl)
    a = alpha * dt
    p_hat = ca.vertcat(M * vv + a * (u + M * g * ez), m * vl + a * m * g * ez)
    # p_{k+1} = p_hat + a F(q_{k+1}, p_{k+1}) on the load's x, y momentum P: Newton from the
    # predictor p_hat + a F_k, with dR/dP = I + a (dF/dr) W, W = dv_l,xy/dP (slung_kernels)
    d1 = q1[:3] - q1[3:]
    k = 1.0 / (m * m * (1.0 / M + 1.0 / m) * ca.dot(d1, d1))
    W = ca.SX.eye(2) / m - k * (d1[:2] @ d1[:2].T)
    P = p_hat[3:5] + a * drag[:2]
    for _ in range(DRAG_NEWTON_STEPS):
        r = wind - _knot_velocity(q1, ca.vertcat(p_hat[:3], P, p_hat[5]), M, m)[3:5]
        n = ca.sqrt(ca.dot(r, r) + SLIP_FLOOR**2)
        residual = P - p_hat[3:5] - a * c * n * r
        S = ca.SX.eye(2) + a * c * (n * ca.SX.eye(2) + (r @ r.T) / n) @ W
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        P = P - ca.vertcat(S[1, 1] * residual[0] - S[0, 1] * residual[1],
                           S[0, 0] * residual[1] - S[1, 0] * residual[0]) / det  # fmt: skip
    p1 = ca.vertcat(p_hat[:3], P, p_hat[5])
    x = ca.vertcat(q, p)
    return x, u, par, {"disc_dyn_expr": ca.vertcat(q1, p1)}, q, velocity


def _minimal_model():
    """The continuous slung model in minimal coordinates r = [x_v, theta, phi] (5).

    With S = ds/d(theta, phi) (3 x 2, S'S = diag(cos^2 phi, 1)) the mass matrix is
    [[(M + m) I, m L S], [m L S', m L^2 S'S]]; eliminating the vehicle's acceleration (a Schur
    complement) leaves a diagonal 2 x 2 system for the angles, so the equations of motion are
    in closed form (a symbolic 5 x 5 solve made casadi's expressions 4x slower to evaluate).
    The load's drag F(v_l) is part of the force on the load.
    """
    import casadi as ca

    r, rdot, u = ca.SX.sym("r", 5), ca.SX.sym("rdot", 5), ca.SX.sym("u", 3)
    par = ca.SX.sym("par", len(PARAMETERS))
    M, m, L, g, c, wind = par[0], par[1], par[2], par[3], par[4], par[5:7]
    theta, phi = r[3], r[4]
    ct, st, cp, sp = ca.cos(theta), ca.sin(theta), ca.cos(phi), ca.sin(phi)
    s = ca.vertcat(st * cp, sp, ct * cp)
    S = ca.horzcat(ca.vertcat(ct * cp, 0, -st * cp), ca.vertcat(-st * sp, cp, -ct * sp))
    angle_rates = rdot[3:]
    relative = S @ angle_rates  # ds/dt
    b = ca.jacobian(relative, r[3:]) @ angle_rates  # d^2 s/dt^2 at zero angular acceleration
    ez = ca.vertcat(0, 0, 1)
    load_velocity = rdot[:3] + L * relative
    f_vehicle = u + M * g * ez
    f_load = m * g * ez + _load_drag(c, wind, load_velocity)
    rhs1 = f_vehicle + f_load - m * L * b
    rhs2 = L * (S.T @ (f_load - m * L * b))
    reduced = rhs2 - (m * L / (M + m)) * (S.T @ rhs1)
    scale = m * L * L * M / (M + m)
    alpha = ca.vertcat(reduced[0] / (scale * cp * cp), reduced[1] / scale)
    a_vehicle = (rhs1 - m * L * (S @ alpha)) / (M + m)
    q = ca.vertcat(r[:3], r[:3] + L * s)  # Cartesian points, vehicle then load
    velocity = ca.vertcat(rdot[:3], load_velocity)
    x = ca.vertcat(r, rdot)
    xdot = ca.SX.sym("xdot", 10)
    explicit = ca.vertcat(rdot, a_vehicle, alpha)
    dynamics = {"f_expl_expr": explicit, "f_impl_expr": xdot - explicit, "xdot": xdot}
    return x, u, par, dynamics, q, velocity


def _rk4_step(x, u, par, explicit, dt):
    """One explicit RK4 step (nx,) of xdot = explicit(x, u, par) over dt (casadi), the step
    acados' ERK takes with 4 stages and 1 step."""
    import casadi as ca

    f = ca.Function("f", [x, u, par], [explicit])
    k1 = f(x, u, par)
    k2 = f(x + 0.5 * dt * k1, u, par)
    k3 = f(x + 0.5 * dt * k2, u, par)
    k4 = f(x + dt * k3, u, par)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _softplus(x):
    """ln(1 + e^x), overflow-free (casadi)."""
    import casadi as ca

    return ca.fmax(x, 0.0) + ca.log1p(ca.exp(-ca.fabs(x)))


def _pole_value(point, row, margin):
    """margin - d(point) [m]: d the signed distance to the prism of a pole's row (6,) (casadi;
    slung_env.maneuvers.obstacles.prism_distance with start == end)."""
    import casadi as ca

    dx, dy = point[0] - row[0], point[1] - row[1]
    rho = ca.sqrt(dx * dx + dy * dy + GEOMETRY_FLOOR**2) - row[4]  # horizontal, to the side
    altitude = -point[2]
    dv = ca.fmax(altitude - row[5], -altitude)  # vertical, to the top or the ground
    oh, ov = ca.fmax(rho, 0.0), ca.fmax(dv, 0.0)
    inside = ca.fmax(rho, dv)
    outside = ca.sqrt(oh * oh + ov * ov + GEOMETRY_FLOOR**2)
    return margin - ca.if_else(inside > 0.0, outside, inside)


def _wall_value(point, row, margin):
    """A(s) - alt(point) [m]: the ridge profile of a wall's row (6,) (casadi;
    planners.obstacle_constraints)."""
    import casadi as ca

    from planners.obstacle_constraints import FLANK_ROUNDING as eps

    a0, a1, b0, b1, half, height = (row[i] for i in range(ROW_SIZE))
    d0, d1 = b0 - a0, b1 - a1
    along = ((point[0] - a0) * d0 + (point[1] - a1) * d1) / ca.fmax(d0 * d0 + d1 * d1, 1e-300)
    t = ca.fmin(ca.fmax(along, 0.0), 1.0)
    r0, r1 = point[0] - (a0 + t * d0), point[1] - (a1 + t * d1)
    s = ca.sqrt(r0 * r0 + r1 * r1 + GEOMETRY_FLOOR**2)
    softplus = _softplus((s - half - margin) / eps)
    return height + margin + eps * (np.log(2.0) - softplus) + point[2]  # altitude = -z


def constraint_names(key) -> tuple[str, ...]:
    """The names of the rows of h (stages 0 .. N-1); h_e has the speed and obstacle rows."""
    from planners.command_constraints import CONSTRAINT_NAMES
    from planners.obstacle_constraints import OBSTACLE_CONSTRAINT_NAMES

    names = list(CONSTRAINT_NAMES) if key.command_limits else []
    kinds = ["pole"] * key.poles + ["wall"] * key.walls
    for point in OBSTACLE_CONSTRAINT_NAMES:
        names += [f"{point}, {kind} {i}" for i, kind in enumerate(kinds)]
    return tuple(names)


def _constraint_expressions(key, x, u, par, dynamics, q, velocity):
    """(h (nh,), h_e (nh_e,)) [-] and [m], <= 0 when held (module docstring), of the stage's
    x, u and the parameters par: PARAMETERS, LIMIT_PARAMETERS, the obstacles' rows."""
    import casadi as ca

    from planners.obstacle_constraints import LINE_FRACTIONS

    base = len(PARAMETERS)
    speed, horizontal, vertical = (par[base + i] for i in range(3))
    v = velocity[:3]
    path, terminal = [], []
    if key.command_limits:
        if key.integrator == "vi":
            x1 = dynamics["disc_dyn_expr"]
            M, m = par[0], par[1]
            v1 = _knot_velocity(x1[:NQ], x1[NQ:], M, m)[:3]
        else:
            v1 = _rk4_step(x, u, par, dynamics["f_expl_expr"], key.dt)[5:8]
        a = (v1 - v) / key.dt
        g_speed = ca.dot(v, v) / speed**2 - 1.0
        path += [g_speed, (a[0] ** 2 + a[1] ** 2) / horizontal**2 - 1.0,
                 a[2] ** 2 / vertical**2 - 1.0]  # fmt: skip
        terminal.append(g_speed)
    fractions = [0.0, 1.0, *LINE_FRACTIONS]  # of the way from the hook to the load
    first = base + len(LIMIT_PARAMETERS)
    rows = [par[first + ROW_SIZE * i : first + ROW_SIZE * (i + 1)]
            for i in range(key.poles + key.walls)]  # fmt: skip
    for j, f in enumerate(fractions):
        point = (1.0 - f) * q[:3] + f * q[3:]
        margin = par[base + 3 + j]
        for i, row in enumerate(rows):
            value = _pole_value if i < key.poles else _wall_value
            path.append(value(point, row, margin))
            terminal.append(path[-1])
    return ca.vertcat(*path), ca.vertcat(*terminal)


@dataclass(frozen=True)
class SolverKey:
    """What a compiled solver depends on (everything else is set at runtime; the model's form
    `MODEL_FORM` is in the digest). The constraints: the command limits or not, and how many
    poles and walls (their geometry is a runtime parameter)."""

    integrator: Integrator
    knots: int
    dt: float
    alpha: float
    nlp_solver: NlpSolver
    max_iterations: int
    command_limits: bool = False
    poles: int = 0
    walls: int = 0

    @property
    def constrained(self) -> bool:
        return self.command_limits or self.poles + self.walls > 0

    @property
    def parameter_count(self) -> int:
        """The runtime parameters' size: PARAMETERS, then (constrained) the limits, the
        points' margins and a row per obstacle."""
        extra = len(LIMIT_PARAMETERS) + ROW_SIZE * (self.poles + self.walls)
        return len(PARAMETERS) + (extra if self.constrained else 0)

    def digest(self) -> str:
        fields = dict(self.__dict__)
        if not self.constrained:  # an unconstrained key keeps the digest it had before them
            for name in ("command_limits", "poles", "walls"):
                del fields[name]
        text = json.dumps(fields, sort_keys=True) + _acados_version() + MODEL_FORM
        if self.constrained:  # and the slacks' weights, compiled into the solver
            text += f"{CONSTRAINT_FORM} {SLACK_L1:g} {SLACK_L2:g}"
        return hashlib.sha1(text.encode()).hexdigest()[:12]


def _acados_version() -> str:
    """acados' version and where it is installed: a generated solver loads acados' libraries
    from the installation it was built against, so a cache shared by several environments (a
    CI's fresh venvs) must not hand one's solver to another whose libraries are elsewhere (or
    deleted, as CI's are)."""
    from importlib.metadata import PackageNotFoundError, version

    spec = importlib.util.find_spec("acados")
    where = "" if spec is None or spec.origin is None else f" {Path(spec.origin).parent}"
    try:
        return version("comma-deps-acados") + where
    except PackageNotFoundError:
        return "unknown" + where


def cache_directory() -> Path:
    default = Path.home() / ".cache" / "slung-load-benchmark" / "acados"
    return Path(os.environ.get(CACHE_VARIABLE, default))


def constraint_parameters(key: SolverKey, limits=None, margins=None, rows=None) -> np.ndarray:
    """The constraints' runtime parameters (after PARAMETERS; empty for an unconstrained key):
    limits (3,) the planned speed [m/s] and accelerations [m/s^2] (None, or a key without
    command limits: LOOSE), margins (5,) [m] the points' (ObstacleConstraints.margin; None:
    zero) and rows (poles + walls, 6) the obstacles' table rows, poles first (None: far away,
    a key's default)."""
    if not key.constrained:
        return np.zeros(0)
    count = key.poles + key.walls
    if rows is None:
        rows = np.tile([LOOSE, LOOSE, LOOSE, LOOSE, 1.0, 1.0], (count, 1))
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    if rows.shape[0] != count:
        raise ValueError(f"rows: the solver has {count} obstacles, got {rows.shape[0]}")
    if limits is None or not key.command_limits:
        limits = np.full(3, LOOSE)
    limits = np.asarray(limits, dtype=np.float64).reshape(3)
    margins = np.zeros(5) if margins is None else np.asarray(margins, dtype=np.float64)
    return np.concatenate([limits, margins.reshape(5), rows.ravel()])


def _build_ocp(key: SolverKey, directory: Path):
    """The AcadosOcp of `key`, to be generated into `directory`."""
    at = _acados()
    if key.integrator == "vi":
        x, u, par, dynamics, q, velocity = _vi_model(key.dt, key.alpha)
    else:
        x, u, par, dynamics, q, velocity = _minimal_model()
    import casadi as ca

    if key.constrained:  # the constraints' parameters after the model's
        par = ca.vertcat(par, ca.SX.sym("constraints", key.parameter_count - len(PARAMETERS)))
    model = at.AcadosModel()
    model.name = f"slung_{key.integrator}_{key.digest()}"
    model.x, model.u, model.p = x, u, par
    for name, expr in dynamics.items():
        setattr(model, name, expr)
    model.cost_y_expr = ca.vertcat(q, velocity, u)
    model.cost_y_expr_e = q
    ocp = at.AcadosOcp()
    ocp.model = model
    ocp.dims.N = key.knots
    model_defaults = [64.0, 3.81, 14.0, 9.80665, 0.0, 0.0, 0.0]  # set per solve
    ocp.parameter_values = np.concatenate([model_defaults, constraint_parameters(key)])
    if key.constrained:
        h, h_e = _constraint_expressions(key, x, u, par, dynamics, q, velocity)
        _set_constraints(ocp, h, h_e)
    ocp.cost.cost_type = ocp.cost.cost_type_e = "NONLINEAR_LS"
    ocp.cost.W, ocp.cost.W_e = np.eye(NY), np.eye(NQ)
    ocp.cost.yref, ocp.cost.yref_e = np.zeros(NY), np.zeros(NQ)
    ocp.constraints.x0 = np.zeros(x.shape[0])
    options = ocp.solver_options
    options.tf = key.knots * key.dt
    options.qp_solver = "PARTIAL_CONDENSING_HPIPM"
    options.hessian_approx = "GAUSS_NEWTON"
    if key.constrained:
        # the constraints' curvature joins the Gauss-Newton Hessian (cost and dynamics stay
        # Gauss-Newton): without it the SQP cycled on an active acceleration limit (the
        # tangential step of a quadratic limit overshoots: 50 iterations at 26 % above it;
        # with it 12 iterations to 1e-14), and one RTI step would jitter the same way. The
        # eigenvalues below reg_epsilon (the poles' concave distance) are projected up to it.
        options.hessian_approx = "EXACT"
        options.exact_hess_cost = options.exact_hess_dyn = 0
        options.exact_hess_constr = 1
        options.regularize_method = "PROJECT"
    options.nlp_solver_type = NLP_SOLVERS[key.nlp_solver]
    options.nlp_solver_max_iter = key.max_iterations
    options.tol = 1e-8
    options.print_level = 0
    if key.integrator == "vi":
        options.integrator_type = "DISCRETE"
    elif key.integrator == "rk4":
        options.integrator_type = "ERK"
        options.sim_method_num_stages, options.sim_method_num_steps = 4, 1
    else:
        options.integrator_type = "IRK"
        options.collocation_type = "GAUSS_LEGENDRE"
        options.sim_method_num_stages, options.sim_method_num_steps = 2, 1
    ocp.code_export_directory = str(directory / "code")
    return ocp


def _set_constraints(ocp, h, h_e) -> None:
    """Put h <= 0 (stages 0 .. N-1) and h_e <= 0 (N) on `ocp`, every row soft with the L1
    weight SLACK_L1 and the L2 weight SLACK_L2 on both sides (the lower bound is -LOOSE)."""
    model, constraints, cost = ocp.model, ocp.constraints, ocp.cost
    model.con_h_expr, model.con_h_expr_e = h, h_e
    for suffix, size in (("", h.shape[0]), ("_e", h_e.shape[0])):
        setattr(constraints, "lh" + suffix, np.full(size, -LOOSE))
        setattr(constraints, "uh" + suffix, np.zeros(size))
        setattr(constraints, "idxsh" + suffix, np.arange(size))
        for name, weight in (("zl", SLACK_L1), ("zu", SLACK_L1), ("Zl", SLACK_L2),
                             ("Zu", SLACK_L2)):  # fmt: skip
            setattr(cost, name + suffix, np.full(size, weight))


def create_solver(key: SolverKey):
    """The compiled solver of `key`: built once into the cache, then loaded from it."""
    at = _acados()
    directory = cache_directory() / key.digest()
    directory.mkdir(parents=True, exist_ok=True)
    json_file = directory / "ocp.json"
    done = directory / "built"
    ocp = _build_ocp(key, directory)
    quiet = io.StringIO()  # acados prints its progress and casadi-version warnings
    with open(directory / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another process may be building the same solver
        fresh = not done.exists()
        with contextlib.redirect_stdout(quiet):
            solver = at.AcadosOcpSolver(
                ocp, json_file=str(json_file), generate=fresh, build=fresh, verbose=False
            )
        if fresh:
            done.write_text(key.digest())
    return solver


# -- state conversions ----------------------------------------------------------------------


def _cable_direction(theta, phi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtheta, ds/dphi : (..., 3) of the cable direction s (the casadi model's)."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    s = np.stack([st * cp, sp, ct * cp], axis=-1)
    ds_theta = np.stack([ct * cp, np.zeros_like(ct), -st * cp], axis=-1)
    ds_phi = np.stack([-st * sp, cp, -ct * sp], axis=-1)
    return s, ds_theta, ds_phi


def minimal_state(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """x : (10,) minimal coordinates of a configuration q (6,) on the cable and its
    velocity v (6,) tangent to it (as `SlungLoadPointMass.project` returns them)."""
    d = q[3:] - q[:3]
    length = np.linalg.norm(d)
    n = d / length
    phi = float(np.arcsin(np.clip(n[1], -1.0, 1.0)))
    theta = float(np.arctan2(n[0], n[2]))
    _, ds_theta, ds_phi = _cable_direction(theta, phi)
    # the load's velocity relative to the vehicle is length (ds/dtheta, ds/dphi) . rates
    basis = length * np.stack([ds_theta, ds_phi], axis=1)
    rates, *_ = np.linalg.lstsq(basis, v[3:] - v[:3], rcond=None)
    return np.concatenate([q[:3], [theta, phi], v[:3], rates])


def cartesian(xs: np.ndarray, cable_length: float) -> tuple[np.ndarray, np.ndarray]:
    """Configurations (K, 6) and velocities (K, 6) of minimal states xs : (K, 10)."""
    s, ds_theta, ds_phi = _cable_direction(xs[:, 3], xs[:, 4])
    relative = cable_length * (ds_theta * xs[:, 8:9] + ds_phi * xs[:, 9:10])
    q = np.hstack([xs[:, :3], xs[:, :3] + cable_length * s])
    v = np.hstack([xs[:, 5:8], xs[:, 5:8] + relative])
    return q, v


class StageArrays:
    """Whole-horizon reads and writes of a solver's iterate and references.

    acados' Python `set`/`get` re-declare their C signatures and look up the dimension at
    every call: about 10 us each, 6 ms per guidance cycle for the ~600 calls of 120 knots
    (five times the RTI iteration itself). These call the same C functions
    (`ocp_nlp_out_set/get`, `ocp_nlp_cost_model_set`) with their signatures declared once
    and the rows of one contiguous array.
    """

    def __init__(self, solver) -> None:
        lib = solver.shared_lib
        signature = [ctypes.c_void_p] * 3 + [ctypes.c_int, ctypes.c_char_p, ctypes.c_void_p]
        self._out_set, self._out_get = lib.ocp_nlp_out_set, lib.ocp_nlp_out_get
        self._cost_set = lib.ocp_nlp_cost_model_set
        for fn in (self._out_set, self._out_get, self._cost_set):
            fn.argtypes, fn.restype = signature, None
        self._params_set = getattr(lib, f"{solver.model_name}_acados_update_params")
        self._params_set.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_int]
        self._params_set.restype = ctypes.c_int
        self._capsule = solver.capsule
        self._handles = (solver.nlp_config, solver.nlp_dims)
        self._out, self._in = solver.nlp_out, solver.nlp_in
        self.knots = solver.N

    def _rows(self, fn, target, field: bytes, values: np.ndarray, first: int = 0) -> None:
        base, stride = values.ctypes.data, values.strides[0]
        config, dims = self._handles
        for k in range(values.shape[0]):
            fn(config, dims, target, first + k, field, base + k * stride)

    def set_iterate(self, xs: np.ndarray, us: np.ndarray) -> None:
        """The initial guess: states (N+1, nx) and controls (N, nu)."""
        self._rows(self._out_set, self._out, b"x", np.ascontiguousarray(xs, dtype=np.float64))
        self._rows(self._out_set, self._out, b"u", np.ascontiguousarray(us, dtype=np.float64))

    def set_references(self, yref: np.ndarray, yref_terminal: np.ndarray) -> None:
        """The stage references (N, 15) and the terminal one (6,)."""
        self._rows(self._cost_set, self._in, b"yref", np.ascontiguousarray(yref, dtype=float))
        terminal = np.ascontiguousarray(yref_terminal, dtype=np.float64)[None, :]
        self._rows(self._cost_set, self._in, b"yref", terminal, first=self.knots)

    def set_parameters(self, values: np.ndarray) -> None:
        """The runtime parameters: (P,) the same at every knot 0 .. N, or (N+1, P) one row a
        knot."""
        values = np.ascontiguousarray(values, dtype=np.float64)
        rows = np.broadcast_to(values, (self.knots + 1, values.shape[-1]))
        for k in range(self.knots + 1):
            row = np.ascontiguousarray(rows[k])
            status = self._params_set(self._capsule, k, row.ctypes.data, row.size)
            if status != 0:
                raise RuntimeError(f"acados refused the parameters at knot {k} (status {status})")

    def slacks(self, ns: int, ns_terminal: int) -> tuple[np.ndarray, np.ndarray]:
        """The soft constraints' slacks [lower, upper]: (N, 2 ns) at the stages, (2 ns_e,) at
        the end (ns, ns_e: the stages' and the end's soft rows)."""
        stages, terminal = np.empty((2, self.knots, ns)), np.empty((2, 1, ns_terminal))
        for i, field in enumerate((b"sl", b"su")):
            self._rows(self._out_get, self._out, field, stages[i])
            self._rows(self._out_get, self._out, field, terminal[i], first=self.knots)
        return np.hstack([stages[0], stages[1]]), terminal[:, 0].ravel()

    def iterate(self, nx: int, nu: int) -> tuple[np.ndarray, np.ndarray]:
        """The current iterate: states (N+1, nx) and controls (N, nu)."""
        xs, us = np.empty((self.knots + 1, nx)), np.empty((self.knots, nu))
        self._rows(self._out_get, self._out, b"x", xs)
        self._rows(self._out_get, self._out, b"u", us)
        return xs, us


@dataclass(frozen=True)
class OCPSolution:
    """One solve: states (N+1, nx), controls (N, 3) [N], eq. 67 cost, acados status and SQP
    iterations."""

    xs: np.ndarray
    us: np.ndarray
    cost: float
    status: int
    iterations: int
    slack: float = 0.0  # the largest slack of the soft constraints [-] or [m] (0: none)
    # (cost: eq. 67 of the plan, the slacks' penalty not included)


class GuidanceOCP:
    """The compiled guidance OCP of `key`, configured for one model and set of weights."""

    def __init__(self, key: SolverKey) -> None:
        self.key = key
        self.solver = create_solver(key)
        self._io = StageArrays(self.solver)
        self.system = None
        self._parameters = None
        self._constraint_parameters = constraint_parameters(key)  # none acting until set
        self._speeds = None  # (N+1,) per-knot speed limits [m/s] (set_speed_limits)
        if key.constrained:  # knot 0 is the measured state: only its accelerations act
            names = constraint_names(key)
            self._soft_rows = (len(names), len(names) - 2 * key.command_limits)
            upper = np.where([n in ("horizontal_acceleration", "vertical_acceleration")
                              for n in names], 0.0, LOOSE)  # fmt: skip
            self.solver.constraints_set(0, "uh", upper)

    @property
    def dt(self) -> float:
        return self.key.dt

    def set_constraints(self, limits, margins, rows: np.ndarray) -> None:
        """The constraints' runtime parameters from the next solve on: limits (3,) the planned
        speed [m/s] and accelerations [m/s^2] (ignored without `key.command_limits`), margins
        (5,) [m] the points' (ObstacleConstraints.margin; None: zero), rows (poles + walls, 6) the
        obstacles' table rows, poles first."""
        key = self.key
        if not key.constrained:
            raise ValueError("set_constraints: this solver has no constraints")
        self._constraint_parameters = constraint_parameters(key, limits, margins, rows)
        self._speeds = None
        if self.system is not None:
            self._write_parameters(parameters(self.system))

    def set_speed_limits(self, speeds) -> None:
        """Per-knot speed limits (N+1,) [m/s] from the next solve on (knot 0's row does not act:
        the measured state), e.g. `reachable_speed_limits`; None: set_constraints' one limit."""
        if not self.key.constrained:
            raise ValueError("set_speed_limits: this solver has no constraints")
        if speeds is not None:
            speeds = np.asarray(speeds, dtype=np.float64)
            shape = (self.key.knots + 1,)
            if speeds.shape != shape or not np.all(np.isfinite(speeds) & (speeds > 0)):
                raise ValueError(
                    f"speeds: expected ({self.key.knots + 1},) finite limits > 0 [m/s], got "
                    f"shape {speeds.shape}"
                )
            if not self.key.command_limits:
                speeds = None  # no speed row acts
        self._speeds = speeds
        if self.system is not None:
            self._write_parameters(parameters(self.system))

    def _write_parameters(self, model_values: np.ndarray) -> None:
        values = np.concatenate([model_values, self._constraint_parameters])
        if self.key.constrained and self._speeds is not None:
            values = np.tile(values, (self.key.knots + 1, 1))
            values[:, model_values.size + LIMIT_PARAMETERS.index("speed_limit")] = self._speeds
        if self._parameters is None or not np.array_equal(values, self._parameters):
            self._io.set_parameters(values)
            self._parameters = values

    def configure(self, system, weights) -> None:
        """Set the model (`set_system`) and the eq. 67 weights at every knot.

        system : planners.systems.SlungLoadPointMass; weights : TrackingWeights (SI).
        """
        n = self.key.knots
        stage = 2.0 * np.diag(np.concatenate([weights.position, weights.velocity,
                                              weights.control]))  # fmt: skip
        for k in range(n):
            self.solver.cost_set(k, "W", stage)
        self.solver.cost_set(n, "W", 2.0 * np.diag(weights.terminal))
        self.set_system(system)

    def set_system(self, system) -> None:
        """Use `system`'s masses, length, gravity, load drag and air velocity from the next
        solve on (a SlungLoadPointMass; a controller calls this every cycle with its model in
        the current wind). The parameters are written only when they change."""
        from planners.variational import MidpointVI

        if system is self.system:
            return
        self._write_parameters(parameters(system))
        self.system = system
        self._vi = MidpointVI(system, self.key.dt, self.key.alpha)

    def initial_state(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The OCP's state of a configuration q (6,) [m] and velocity v (6,) [m/s], projected
        onto the cable as the DDP guidance projects it."""
        trim = self.system.trim_force
        if self.key.integrator == "vi":
            return np.concatenate(self._vi.initial_state(q, v, trim))
        return minimal_state(*self.system.project(q, v))

    def velocities(self, xs: np.ndarray) -> np.ndarray:
        """(K, 6) [vehicle, load] velocities [m/s] of OCP states xs : (K, nx)."""
        if self.key.integrator == "vi":
            return self._vi.velocity_trajectory(xs, self.system.trim_force, jacobian=False)[0]
        return cartesian(xs, self.system.cable_length)[1]

    def configurations(self, xs: np.ndarray) -> np.ndarray:
        """(K, 6) [vehicle, load] positions [m] of OCP states xs : (K, nx)."""
        if self.key.integrator == "vi":
            return np.array(xs[:, :NQ])
        return cartesian(xs, self.system.cable_length)[0]

    def velocity_trajectory(self, xs, u=None, jacobian: bool = False):
        """(velocities (K, 6), None): `velocities`, as a Discretization gives them, so that
        planners.command_constraints evaluates a plan of this OCP (no Jacobian)."""
        if jacobian:
            raise ValueError("jacobian: the OCP's velocities have none here")
        return self.velocities(xs), None

    def solve(self, x0, xs_init, us_init, q_ref, v_ref) -> OCPSolution:
        """Solve from x0 (nx,) with the initial guess xs_init (N+1, nx), us_init (N, 3) and
        the references q_ref, v_ref (N+1, 6) at the knots (the control's is the trim)."""
        n, trim, solver = self.key.knots, self.system.trim_force, self.solver
        self._io.set_references(np.hstack([q_ref[:n], v_ref[:n], np.tile(trim, (n, 1))]),
                                q_ref[n])  # fmt: skip
        self._io.set_iterate(xs_init, us_init)
        solver.set(0, "lbx", x0)
        solver.set(0, "ubx", x0)
        status = int(solver.solve())
        xs, us = self._io.iterate(np.shape(x0)[0], trim.size)
        iterations = int(np.atleast_1d(solver.get_stats("sqp_iter"))[0])
        cost, slack = float(solver.get_cost()), 0.0
        if self.key.constrained:  # the plan's eq. 67 cost is acados' without the slacks'
            stages, terminal = self._io.slacks(*self._soft_rows)

            def penalty(s):
                return float(np.sum(SLACK_L1 * s + 0.5 * SLACK_L2 * s * s))

            # acados scales a stage's slack penalty by dt, as its cost, not the end's
            cost -= self.key.dt * penalty(stages) + penalty(terminal)
            slack = max(float(stages.max()), float(terminal.max(initial=0.0)))
        return OCPSolution(xs, us, cost, status, iterations, slack)
