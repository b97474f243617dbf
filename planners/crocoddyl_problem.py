"""The slung-load guidance problem (Sec. 6.1) as a crocoddyl shooting problem, for Euler-FDDP.

The benchmark times crocoddyl's FDDP against the project's DDP on the same optimal-control
problem: the same two-point-mass model, the same cost, the same horizon. crocoddyl and
pinocchio are optional (not project dependencies); `crocoddyl_available` says whether they
import, and every other function raises ImportError without them. Tested with crocoddyl 3.2.1
and pinocchio 4.0.0 (with pinocchio 4.1.0 crocoddyl 3.2.1 was reported to return garbage).

Model (NED: x north, y east, z down; gravity +g along z, set as the pinocchio model's gravity
so no conversion is needed). Joints, parent first, with the generalized coordinates::

    PX, PY, PZ       x_v (3,) [m]    vehicle body: point mass M on the PZ joint
    RX(a), RY(b)     cable [rad]     n = R_x(a) R_y(b) e_z = (sin b, -sin a cos b, cos a cos b)
    RY(c), RX(d)     gimbal [rad]    placed at (0, 0, +L) in the RY(b) frame; load body (mass m)
                                     at the gimbal centre

so x_l = x_v + L n, zero angles hang the load straight down, nq = nv = 7 and the crocoddyl
state is x = [q, v] (14,). The default parameters are SlungLoadPointMass's: M = 64 kg,
m = 8.4 lb = 3.810 kg, L = 46 ft = 14.0208 m (the paper's rounded 14.021 m would put a state
projected by SlungLoadPointMass 0.2 mm off the cable), g = 9.80665 m/s^2. The cable joints
are two revolute joints in series (pinocchio 4.0's JointModelUniversal gives wrong ABA and
RNEA derivatives: measured 100 % error against finite differences, so it is not used).

Why the gimbal. The cost needs the load velocity in NED axes. A body that swings with the cable
has a LOCAL linear velocity R^T xdot_l (cable axes) and a WORLD linear velocity
xdot_l - omega x x_l (the velocity of the body point at the world origin): neither is xdot_l.
LOCAL_WORLD_ALIGNED is, but pinocchio 4.0's getFrameVelocityDerivatives, which crocoddyl's
ResidualModelFrameVelocity calls, returns a wrong d/dq for it (measured: errors as large as
the entries). So the load body hangs from the cable through a two-axis gimbal at its centre
and stays world-aligned: on the set c = -b, d = -a, cdot = -bdot, ddot = -adot the load
body's orientation is the identity and its angular velocity zero, its LOCAL frame velocity is
xdot_l in NED axes, and its rotational inertia never enters. The set is invariant: a rigid body
with an isotropic inertia and no torque about its centre keeps omega = 0, the gimbal can hold
that orientation for any cable angles, so the constrained motion is the point-mass motion;
and since the set is linear in the joint coordinates, crocoddyl's semi-implicit Euler step
keeps it exactly too. `cartesian_to_state` puts the initial state on it. The inertia values
are therefore free; they only set the conditioning. A point mass has no inertia and pinocchio
needs a positive one, so both bodies get an isotropic rotational inertia mass * (0.1 m)^2
(0.0381 kg m^2 for the load). A tiny one amplifies round-off: with 1e-9 kg m^2 the gimbal
drifted 5e-7 rad from the set over 120 knots, with 0.0381 kg m^2 it stays at 1e-14. The cost is
the same as with a five-joint model and a Python residual for the LOCAL_WORLD_ALIGNED load
velocity (FDDP reached the same cost to 1e-12 relative), at half the solve time.

Actuation. u (3,) [N] is a force on the vehicle only, tau = [u, 0, 0, 0, 0]. crocoddyl 3.2.1 has
no C++ actuation for this: ActuationModelFloatingBase leaves the *first* nv(root_joint) dofs
unactuated and actuates the rest, and ActuationModelFloatingBaseThrusters does the same for the
non-root joints; pinocchio numbers dofs parent first, and the unactuated cable joints are
children of the vehicle joints. No joint order puts them first while the vehicle force stays
a plain selection, since the vehicle would then move with the cable joints. ActuationModelFull
would actuate the cable. So the actuation is a Python subclass of ActuationModelAbstract
(`tau[:3] = u`, constant dtau/du, a no-op calcDiff). crocoddyl calls it once per node per
calc and per calcDiff, which costs about 1.3 us per call, roughly 10 % of an FDDP solve at
N = 120. Everything else (dynamics, costs, integrator, solver) is C++. Keep
ShootingProblem.nthreads at 1: a Python callback takes the GIL.

Cost mapping. The project's discrete cost (the paper's eq. 67, rectangle rule) is

    J = sum_{k<N} dt [ sum_i wq_i (q_k,i - qref_k,i)^2 + sum_i wv_i (v_k,i - vref_k,i)^2
                       + sum_j wu_j (u_k,j - u_trim_j)^2 ]  +  sum_i wf_i (q_N,i - qref_N,i)^2

with q = [x_v, x_l], v their velocities. crocoddyl's ActivationModelWeightedQuad is
1/2 sum w r^2 and IntegratedActionModelEuler multiplies the running cost by dt (the terminal
model, dt = 0, is called without u and reports its cost unscaled), so every activation gets
the weights 2 w and every cost item weight 1. Residuals: ResidualModelFrameTranslation of
the "vehicle" and "load" frames against qref (running and terminal),
ResidualModelFrameVelocity in the LOCAL frame (both frames are world-aligned) against vref
with zero weights on the angular part, and ResidualModelControl against
u_trim = (0, 0, -(M + m) g).
"""

from __future__ import annotations

import functools
import importlib
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from planners._validation import as_array, as_vector, positive
from slung_env.units import FT, LB

if TYPE_CHECKING:  # pragma: no cover
    import crocoddyl

VEHICLE_FRAME = "vehicle"
LOAD_FRAME = "load"
WEIGHT_KEYS = {"position": 6, "velocity": 6, "control": 3, "terminal": 6}
VEHICLE_MASS = 64.0  # [kg], as SlungLoadPointMass
LOAD_MASS = 8.4 * LB  # [kg] = 3.8102 (8.4 lb), as SlungLoadPointMass
CABLE_LENGTH = 46.0 * FT  # [m] = 14.0208 (46 ft; the paper rounds to 14.021), as SlungLoadPointMass
GRAVITY = 9.80665  # [m/s^2], as SlungLoadPointMass
RADIUS_OF_GYRATION = 0.1  # [m]; sets the (dynamically inert) rotational inertias, see above
NQ = 7  # PX, PY, PZ, cable RX, RY, gimbal RY, RX
NX = 2 * NQ
_CONSTRAINT_TOL = 1e-6  # relative tolerance on |x_l - x_v| = L and on the radial velocity


def crocoddyl_available() -> bool:
    """Whether crocoddyl and pinocchio can be imported.

    Returns
    -------
    bool
        True if both import; every other function of this module needs them.
    """
    try:
        importlib.import_module("pinocchio")
        importlib.import_module("crocoddyl")
    except ImportError:
        return False
    return True


def _libs():
    try:
        import crocoddyl
        import pinocchio
    except ImportError as exc:  # pragma: no cover - exercised only without crocoddyl
        raise ImportError(
            "planners.crocoddyl_problem needs crocoddyl and pinocchio "
            "(tested: crocoddyl 3.2.1 with pin 4.0.0)"
        ) from exc
    return crocoddyl, pinocchio


@functools.cache
def _actuation_class():
    crocoddyl, _ = _libs()

    class VehicleForceActuation(crocoddyl.ActuationModelAbstract):
        """tau = [u, 0, 0, 0, 0]: the force on the vehicle's three prismatic joints."""

        def __init__(self, state):
            crocoddyl.ActuationModelAbstract.__init__(self, state, 3)

        def calc(self, data, x, u):
            data.tau[:3] = u  # tau[3:] is zero from createData and never written

        def calcDiff(self, data, x, u):  # dtau/du is constant (set once), dtau/dx = 0
            pass

        def commands(self, data, x, tau):
            data.u[:] = tau[:3]

        def createData(self):
            data = crocoddyl.ActuationDataAbstract(self)
            data.dtau_du[:3, :3] = np.eye(3)
            return data

    return VehicleForceActuation


def slung_load_model(
    *,
    vehicle_mass: float = VEHICLE_MASS,
    load_mass: float = LOAD_MASS,
    cable_length: float = CABLE_LENGTH,
    gravity: float = GRAVITY,
):
    """The pinocchio model of the slung load (joints and frames as in the module docstring).

    Parameters
    ----------
    vehicle_mass, load_mass : float
        M, m [kg].
    cable_length : float
        L [m].
    gravity : float
        g [m/s^2]; the model's gravity is (0, 0, +g) (NED).

    Returns
    -------
    pinocchio.Model
        nq = nv = 7, with OP frames "vehicle" and "load" (both world-aligned on the gimbal set).
    """
    _, pin = _libs()
    M = positive("vehicle_mass", vehicle_mass)
    m = positive("load_mass", load_mass)
    L = positive("cable_length", cable_length)
    g = positive("gravity", gravity)
    model = pin.Model()
    model.name = "slung_load"
    model.gravity = pin.Motion(np.array([0.0, 0.0, g]), np.zeros(3))
    identity = pin.SE3.Identity()
    joint = 0
    for joint_model, name in (
        (pin.JointModelPX(), "vehicle_x"),
        (pin.JointModelPY(), "vehicle_y"),
        (pin.JointModelPZ(), "vehicle_z"),
    ):
        joint = model.addJoint(joint, joint_model, identity, name)
    vehicle_joint = joint
    r2 = RADIUS_OF_GYRATION**2
    model.appendBodyToJoint(
        vehicle_joint, pin.Inertia(M, np.zeros(3), M * r2 * np.eye(3)), identity
    )
    cable_x = model.addJoint(vehicle_joint, pin.JointModelRX(), identity, "cable_x")
    cable_y = model.addJoint(cable_x, pin.JointModelRY(), identity, "cable_y")
    at_load = pin.SE3(np.eye(3), np.array([0.0, 0.0, L]))
    gimbal_y = model.addJoint(cable_y, pin.JointModelRY(), at_load, "gimbal_y")
    gimbal_x = model.addJoint(gimbal_y, pin.JointModelRX(), identity, "gimbal_x")
    model.appendBodyToJoint(gimbal_x, pin.Inertia(m, np.zeros(3), m * r2 * np.eye(3)), identity)
    model.addFrame(pin.Frame(VEHICLE_FRAME, vehicle_joint, 0, identity, pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame(LOAD_FRAME, gimbal_x, 0, identity, pin.FrameType.OP_FRAME))
    return model


def cartesian_to_state(x_q: np.ndarray, x_v: np.ndarray, cable_length: float = CABLE_LENGTH):
    """Map Cartesian positions and velocities to the crocoddyl state, on the gimbal set.

    Parameters
    ----------
    x_q : (6,) array
        [x_v, x_l] [m], NED, with |x_l - x_v| = L (to 1e-6 relative; project first, e.g. with
        `SlungLoadPointMass.project`).
    x_v : (6,) array
        [xdot_v, xdot_l] [m/s]; the radial relative velocity must vanish (to 1e-6 relative).
    cable_length : float
        L [m].

    Returns
    -------
    (14,) array
        x = [x_v, a, b, -b, -a, xdot_v, adot, bdot, -bdot, -adot] (positions [m], angles [rad],
        rates [m/s, rad/s]). Singular for a horizontal cable along x (cos b = 0).
    """
    L = positive("cable_length", cable_length)
    q = as_vector("x0_q", x_q, 6)
    v = as_vector("x0_v", x_v, 6)
    rel = q[3:] - q[:3]
    length = float(np.linalg.norm(rel))
    if abs(length - L) > _CONSTRAINT_TOL * L:
        raise ValueError(
            f"x0_q: |x_l - x_v| = {length!r} m is not the cable length {L!r} m; project first"
        )
    n = rel / length
    rel_v = (v[3:] - v[:3]) / L
    if abs(float(n @ rel_v)) > _CONSTRAINT_TOL * max(1.0, float(np.linalg.norm(rel_v))):
        raise ValueError("x0_v: the relative velocity has a radial part; project first")
    b = float(np.arcsin(np.clip(n[0], -1.0, 1.0)))
    a = float(np.arctan2(-n[1], n[2]))
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    if cb < 1e-9:
        raise ValueError(
            "x0_q: the cable is horizontal along x, where the cable angles are singular"
        )
    dn_da = np.array([0.0, -ca * cb, -sa * cb])  # orthogonal to dn_db, |dn_da| = cos b
    dn_db = np.array([cb, sa * sb, -ca * sb])
    a_dot = float(rel_v @ dn_da) / cb**2
    b_dot = float(rel_v @ dn_db)
    return np.concatenate([q[:3], [a, b, -b, -a], v[:3], [a_dot, b_dot, -b_dot, -a_dot]])


def _weights(weights) -> dict[str, np.ndarray]:
    if not isinstance(weights, dict):
        if not all(hasattr(weights, key) for key in WEIGHT_KEYS):
            raise ValueError(f"weights: expected a dict with keys {sorted(WEIGHT_KEYS)}")
        weights = {key: getattr(weights, key) for key in WEIGHT_KEYS}
    if set(weights) != set(WEIGHT_KEYS):
        raise ValueError(f"weights: expected keys {sorted(WEIGHT_KEYS)}, got {sorted(weights)}")
    out = {}
    for key, size in WEIGHT_KEYS.items():
        w = as_vector(f"weights[{key!r}]", weights[key], size)
        if np.any(w < 0.0):
            raise ValueError(f"weights[{key!r}]: must be >= 0, got {w}")
        out[key] = w
    return out


def build_problem(
    x0_q: np.ndarray,
    x0_v: np.ndarray,
    q_ref: np.ndarray,
    v_ref: np.ndarray,
    weights: dict[str, np.ndarray],
    *,
    vehicle_mass: float = VEHICLE_MASS,
    load_mass: float = LOAD_MASS,
    cable_length: float = CABLE_LENGTH,
    gravity: float = GRAVITY,
    dt: float = 0.1,
) -> crocoddyl.ShootingProblem:
    """Build the Euler shooting problem whose cost equals the project's discrete cost.

    Parameters
    ----------
    x0_q, x0_v : (6,) arrays
        Initial [x_v, x_l] [m] and [xdot_v, xdot_l] [m/s], NED, already on the cable
        constraint (see `cartesian_to_state`).
    q_ref, v_ref : (N+1, 6) arrays
        Reference positions [m] and velocities [m/s] per knot; N = len(q_ref) - 1 >= 1.
        v_ref[N] is not used (no terminal velocity cost).
    weights : dict or planners.cost.TrackingWeights
        "position" wq (6,) [1/m^2], "velocity" wv (6,) [s^2/m^2], "control" wu (3,) [1/N^2]
        and "terminal" wf (6,) [1/m^2], all >= 0, SI, as in `planners.cost.TrackingWeights`
        (whose attributes of the same names are accepted too).
    vehicle_mass, load_mass : float
        M, m [kg].
    cable_length : float
        L [m].
    gravity : float
        g [m/s^2], along +z.
    dt : float
        Knot spacing [s].

    Returns
    -------
    crocoddyl.ShootingProblem
        N running IntegratedActionModelEuler models (dt) and a terminal one (dt = 0); its cost
        for any (xs, us) is J of the module docstring, us[k] (3,) the force on the vehicle [N].
    """
    crocoddyl, pin = _libs()
    dt = positive("dt", dt)
    q_ref = np.asarray(q_ref, dtype=np.float64)
    if q_ref.ndim != 2 or q_ref.shape[0] < 2:
        raise ValueError(f"q_ref: expected shape (N+1, 6) with N >= 1, got {q_ref.shape}")
    n_knots = q_ref.shape[0]
    q_ref = as_array("q_ref", q_ref, (n_knots, 6))
    v_ref = as_array("v_ref", v_ref, (n_knots, 6))
    w = _weights(weights)
    model = slung_load_model(
        vehicle_mass=vehicle_mass, load_mass=load_mass, cable_length=cable_length, gravity=gravity
    )
    x0 = cartesian_to_state(x0_q, x0_v, cable_length)

    state = crocoddyl.StateMultibody(model)
    actuation = _actuation_class()(state)
    nu = actuation.nu
    frames = {
        "vehicle": model.getFrameId(VEHICLE_FRAME),
        "load": model.getFrameId(LOAD_FRAME),
    }
    u_trim = np.array([0.0, 0.0, -(vehicle_mass + load_mass) * gravity])
    angular_off = np.zeros(3)

    def quad(weights_half: np.ndarray):
        # crocoddyl's weighted quadratic is 1/2 sum w r^2: double the weights.
        return crocoddyl.ActivationModelWeightedQuad(2.0 * weights_half)

    def node(k: int, terminal: bool):
        costs = crocoddyl.CostModelSum(state, nu)
        wq = w["terminal"] if terminal else w["position"]
        for i, body in enumerate(("vehicle", "load")):
            sl = slice(3 * i, 3 * i + 3)
            translation = crocoddyl.ResidualModelFrameTranslation(
                state, frames[body], q_ref[k, sl].copy(), nu
            )
            costs.addCost(
                f"{body}_position",
                crocoddyl.CostModelResidual(state, quad(wq[sl]), translation),
                1.0,
            )
            if terminal:
                continue
            velocity = crocoddyl.ResidualModelFrameVelocity(
                state,
                frames[body],
                pin.Motion(v_ref[k, sl].copy(), np.zeros(3)),
                pin.ReferenceFrame.LOCAL,  # world-aligned frames: LOCAL = NED axes
                nu,
            )
            costs.addCost(
                f"{body}_velocity",
                crocoddyl.CostModelResidual(
                    state, quad(np.concatenate([w["velocity"][sl], angular_off])), velocity
                ),
                1.0,
            )
        if not terminal:
            control = crocoddyl.ResidualModelControl(state, u_trim.copy())
            costs.addCost(
                "control", crocoddyl.CostModelResidual(state, quad(w["control"]), control), 1.0
            )
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs)
        return crocoddyl.IntegratedActionModelEuler(dam, 0.0 if terminal else dt)

    n_steps = n_knots - 1
    running = [node(k, terminal=False) for k in range(n_steps)]
    terminal = node(n_steps, terminal=True)
    return crocoddyl.ShootingProblem(x0, running, terminal)


@dataclass(frozen=True)
class FDDPResult:
    """Outcome of one `solve_fddp` call (arrays are read-only).

    cost, initial_cost : J after and before the solve [cost units].
    iterations : FDDP iterations done; converged : crocoddyl's convergence flag.
    seconds : wall time of solver.solve only [s] (time.perf_counter).
    us : (N, 3) forces on the vehicle [N], NED.  xs : (N+1, 14) crocoddyl states.
    cartesian_positions, cartesian_velocities : (N+1, 6) [x_v, x_l] [m], [m/s], NED.
    """

    cost: float
    initial_cost: float
    iterations: int
    seconds: float
    converged: bool
    us: np.ndarray
    xs: np.ndarray
    cartesian_positions: np.ndarray
    cartesian_velocities: np.ndarray


def _trim_force(problem) -> np.ndarray:
    control = problem.runningModels[0].differential.costs.costs["control"]
    return np.array(control.cost.residual.reference, dtype=np.float64)


def solve_fddp(
    problem: crocoddyl.ShootingProblem,
    max_iterations: int = 5,
    us_init: np.ndarray | None = None,
    *,
    stop_threshold: float | None = None,
) -> FDDPResult:
    """Run crocoddyl's FDDP from the rollout of `us_init` (a feasible initial guess).

    Parameters
    ----------
    problem : crocoddyl.ShootingProblem
        From `build_problem`.
    max_iterations : int
        Iteration cap (the paper's planner does at most 5 per cycle).
    us_init : (N, 3) array, optional
        Initial forces [N]; default all u_trim.
    stop_threshold : float, optional
        crocoddyl's th_stop (default 1e-9). A tiny value such as 1e-300 disables early
        stopping, so exactly `max_iterations` iterations run (for timing per iteration).

    Returns
    -------
    FDDPResult
        `seconds` covers solver.solve only; the rollout of the initial guess and the
        conversion of the result are outside it.
    """
    crocoddyl, _ = _libs()
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError(f"max_iterations: must be an integer >= 1, got {max_iterations!r}")
    n_steps = problem.T
    if us_init is None:
        us = np.tile(_trim_force(problem), (n_steps, 1))
    else:
        us = as_array("us_init", us_init, (n_steps, 3))
    us_list = [u.copy() for u in us]
    xs_list = list(problem.rollout(us_list))
    initial_cost = float(problem.calc(xs_list, us_list))
    solver = crocoddyl.SolverFDDP(problem)
    if stop_threshold is not None:
        solver.th_stop = positive("stop_threshold", stop_threshold)
    start = time.perf_counter()
    converged = solver.solve(xs_list, us_list, int(max_iterations), True)
    seconds = time.perf_counter() - start
    xs = np.array(solver.xs)
    positions, velocities = cartesian_trajectory(problem, xs)
    result_us = np.array(solver.us)
    for arr in (result_us, xs, positions, velocities):
        arr.setflags(write=False)
    return FDDPResult(
        cost=float(solver.cost),
        initial_cost=initial_cost,
        iterations=int(solver.iter),
        seconds=seconds,
        converged=bool(converged),
        us=result_us,
        xs=xs,
        cartesian_positions=positions,
        cartesian_velocities=velocities,
    )


def _pinocchio_model(obj: Any):
    crocoddyl, pin = _libs()
    if isinstance(obj, pin.Model):
        return obj
    if isinstance(obj, crocoddyl.ShootingProblem):
        obj = obj.terminalModel
    obj = getattr(obj, "differential", obj)  # integrated -> differential action model
    state = getattr(obj, "state", obj)
    model = getattr(state, "pinocchio", None)
    if not isinstance(model, pin.Model):
        raise TypeError(
            "problem_or_model: expected a ShootingProblem, an action model, a StateMultibody "
            f"or a pinocchio.Model, got {type(obj).__name__}"
        )
    return model


def cartesian_trajectory(problem_or_model, xs) -> tuple[np.ndarray, np.ndarray]:
    """Map crocoddyl states back to Cartesian vehicle and load positions and velocities.

    Parameters
    ----------
    problem_or_model : ShootingProblem, action model, StateMultibody or pinocchio.Model
        Anything that carries the model of `slung_load_model`.
    xs : (K, 14) array or sequence of K (14,) states
        E.g. a rollout, K = N + 1.

    Returns
    -------
    q : (K, 6) array
        [x_v, x_l] [m], NED (pinocchio frame placements).
    v : (K, 6) array
        [xdot_v, xdot_l] [m/s], NED axes (frame-origin velocities, LOCAL_WORLD_ALIGNED).
    """
    _, pin = _libs()
    model = _pinocchio_model(problem_or_model)
    states = np.atleast_2d(np.asarray(xs, dtype=np.float64))
    nq, nv = model.nq, model.nv
    if states.ndim != 2 or states.shape[1] != nq + nv:
        raise ValueError(f"xs: expected shape (K, {nq + nv}), got {states.shape}")
    data = model.createData()
    ids = [model.getFrameId(VEHICLE_FRAME), model.getFrameId(LOAD_FRAME)]
    positions = np.empty((states.shape[0], 6))
    velocities = np.empty((states.shape[0], 6))
    for k, x in enumerate(states):
        pin.forwardKinematics(model, data, x[:nq], x[nq:])
        pin.updateFramePlacements(model, data)
        for i, fid in enumerate(ids):
            positions[k, 3 * i : 3 * i + 3] = data.oMf[fid].translation
            velocity = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            velocities[k, 3 * i : 3 * i + 3] = velocity.linear
    return positions, velocities
