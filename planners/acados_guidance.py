"""acados NMPC guidance: the paper's guidance problem solved by acados (controller `acados-nmpc`).

The same receding-horizon problem as `planners.guidance`'s DDP controllers (the model, the
horizon and knots, the eq. 67 weights, the observation-to-state projection, the warm start,
the command extraction and the handling of unfit input and failed solves are theirs, from
`RecedingHorizonGuidance`); only the solver differs: acados' SQP with a Gauss-Newton Hessian
and HPIPM on the partially condensed QP (`planners.acados_ocp`), by default in
real-time-iteration mode (one SQP iteration per guidance cycle, warm-started from the
shifted previous solution), or converged SQP. The integrator is a constructor argument:
RK4 (default) or 2-stage Gauss-Legendre on the continuous model in minimal coordinates, or
the project's midpoint VI as discrete dynamics (then acados and VI-DDP solve the same
discrete problem). The model carries the load's drag in the wind estimate as the DDP
controllers' does (`wind_model`, `RecedingHorizonGuidance`): the drag coefficient and the air
velocity are runtime parameters of the compiled solver, set from self.system every cycle.

Constraints (`command_limits`, the task's obstacles; planners.acados_ocp's module docstring):
the command limits DDPGuidance plans to (`planned_limits`; the speed's knot by knot what the
vehicle can slow to when it flies faster, `reachable_speed_limits`, as DDPGuidance's) and the
task's poles and walls at its clearance are soft nonlinear path constraints of the OCP, their
values runtime parameters, so one compiled solver per (command limits or not, number of poles,
number of walls) serves every task. A task without obstacles first solves the unconstrained OCP
(today's solver): a plan that keeps the limits is flown as it is, bit for bit the unconstrained
controller's; only a plan that exceeds one (by more than `LIMIT_TOLERANCE`) is solved again,
from the same warm start, with the constraints. A task with obstacles always solves the
constrained OCP. Every constrained cycle reports, as DDPGuidance does,
`diagnostics["plan_limits_ok"]` (the returned plan's largest violation at most 1e-3 of a squared
limit or 1 mm), `plan_limits_violation` and `plan_limits_message` naming the constraint and the
knot, evaluated on the plan by the project's own kernels (planners.command_constraints,
planners.obstacle_constraints).

A solver status other than success (0) is a failed solve: the last good plan is kept and
`diagnostics["plan_message"]` gives the acados status. Without the extra `.[acados]` the
constructor raises ImportError saying which extra to install.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from planners._validation import in_closed_interval
from planners.acados_ocp import (
    INSTALL_HINT,
    INTEGRATORS,
    NLP_SOLVERS,
    GuidanceOCP,
    Integrator,
    NlpSolver,
    SolverKey,
    acados_available,
)
from planners.augmented_lagrangian import ALSettings, ConstraintStack
from planners.command_constraints import (
    CONSTRAINT_NAMES,
    CommandLimitConstraints,
    reachable_speed_limits,
)
from planners.cost import TrackingWeights
from planners.guidance import (
    COMMAND_LEAD,
    Plan,
    RecedingHorizonGuidance,
    SolveReport,
    limits_message,
    planned_limits,
)
from planners.obstacle_constraints import ObstacleConstraints
from slung_env.maneuvers import Pole, Task

# acados' return codes (acados_c/ocp_nlp_interface.h, ACADOS_* in types.h)
ACADOS_STATUS = {
    0: "success",
    1: "NaN detected",
    2: "maximum number of iterations reached",
    3: "minimum step size in the line search",
    4: "QP solver failed",
    5: "solver created",
}
# [-] or [m]: the largest violation of a returned plan counted as feasible, DDPGuidance's:
# 1e-3 of a squared limit (0.05 % of the limit), 1 mm of clearance
LIMIT_TOLERANCE = ALSettings().tolerance


class AcadosGuidance(RecedingHorizonGuidance):
    """Receding-horizon NMPC with acados on the two-point-mass model (Sec. 6.1).

    Parameters
    ----------
    integrator : {"rk4", "irk", "vi"}
        The OCP's dynamics: one RK4 step per knot (default) or one 2-stage Gauss-Legendre step
        on the continuous model, or the midpoint VI as discrete dynamics.
    solver : {"rti", "sqp"}
        "rti": one SQP iteration per call (real-time iteration, default); "sqp": iterate to
        convergence (at most `max_iterations`).
    horizon, dt, weights, wind_model
        As `DDPGuidance` (12 s, 0.1 s, eq. 67's weights read in feet and pounds, the load's
        drag in the estimated wind).
    alpha
        The VI's quadrature point (integrator "vi" only; 1/2 is the midpoint rule).
    max_iterations
        SQP iterations per call in "sqp" mode.
    command_limits : bool
        Plan inside the flight controller's limits as DDPGuidance does (`planned_limits`,
        module docstring); False: unconstrained, the environment cutting what exceeds them.
        The task's obstacles are constraints whatever this flag.
    """

    name = "acados-nmpc"

    def __init__(
        self,
        *,
        integrator: Integrator = "rk4",
        solver: NlpSolver = "rti",
        horizon: float = 12.0,
        dt: float = 0.1,
        weights: TrackingWeights | None = None,
        alpha: float = 0.5,
        max_iterations: int = 50,
        wind_model: bool = True,
        command_limits: bool = True,
        command_lead: float = COMMAND_LEAD,
        load_allowance: float = 0.0,
    ) -> None:
        if not acados_available():
            raise ImportError(f"controller 'acados-nmpc': {INSTALL_HINT}")
        super().__init__(horizon=horizon, dt=dt, weights=weights, wind_model=wind_model,
                         command_lead=command_lead, load_allowance=load_allowance)  # fmt: skip
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator: must be one of {INTEGRATORS}, got {integrator!r}")
        if solver not in NLP_SOLVERS:
            raise ValueError(f"solver: must be one of {tuple(NLP_SOLVERS)}, got {solver!r}")
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
            raise ValueError(f"max_iterations: must be an int >= 1, got {max_iterations!r}")
        if max_iterations < 1:
            raise ValueError(f"max_iterations: must be an int >= 1, got {max_iterations!r}")
        self.integrator, self.solver = integrator, solver
        self.alpha = in_closed_interval("alpha", alpha, 0.0, 1.0)
        if integrator != "vi" and alpha != 0.5:
            raise ValueError(f"alpha: only the 'vi' integrator has one, got {alpha!r}")
        self.max_iterations = 1 if solver == "rti" else int(max_iterations)
        if not isinstance(command_limits, bool | np.bool_):
            raise ValueError(f"command_limits: must be a bool, got {type(command_limits).__name__}")
        self.command_limits = bool(command_limits)
        self.key = SolverKey(integrator, self.knots, self.dt, self.alpha, solver,
                             self.max_iterations)  # fmt: skip
        self._ocps: dict[SolverKey, GuidanceOCP] = {}  # the compiled solvers, made at resets
        self._ocp = None  # the unconstrained solver of the task (None: it has obstacles)
        self._constrained = None  # the constrained one (None: no constraint)

    @classmethod
    def missing_requirement(cls) -> str:
        return "" if acados_available() else INSTALL_HINT

    # -- RecedingHorizonGuidance hooks ------------------------------------------------------

    def _solver(self, key: SolverKey) -> GuidanceOCP:
        if key not in self._ocps:
            self._ocps[key] = GuidanceOCP(key)
        return self._ocps[key]

    def _setup(self, task: Task) -> None:
        poles = sum(isinstance(o, Pole) for o in task.obstacles)
        walls = len(task.obstacles) - poles
        key = dataclasses.replace(self.key, command_limits=self.command_limits, poles=poles,
                                  walls=walls)  # fmt: skip
        self._ocp = self._solver(self.key) if len(task.obstacles) == 0 else None
        self._constrained = self._solver(key) if key.constrained else None
        for ocp in (self._ocp, self._constrained):
            if ocp is not None:
                ocp.configure(self.system, self.weights)
        if self._constrained is not None:
            limits = planned_limits(task.command_limits)
            table = task.obstacles.table
            is_pole = np.array([isinstance(o, Pole) for o in task.obstacles], dtype=bool)
            rows = np.vstack([table[is_pole], table[~is_pole]]).reshape(-1, 6)
            # the points' margins are the DDP planner's (its radii and allowances)
            obstacles = ObstacleConstraints(task.obstacles, task.clearance, 6, 3,
                                            self.load_allowance)  # fmt: skip
            self._constrained.set_constraints(limits, obstacles.margin, rows)
            self._limits = limits
            self._obstacle_set = obstacles if len(task.obstacles) else None

    def _constraint_stack(self, speeds: np.ndarray) -> ConstraintStack:
        """The plan's constraints as DDPGuidance's, the speed limits (N+1,) [m/s] per knot."""
        sets, trim = [], self.system.trim_force  # (the OCP's velocities take no input)
        if self.command_limits:
            # the plan's velocities are the OCP's (`GuidanceOCP.velocity_trajectory`)
            sets.append(CommandLimitConstraints(self._constrained, speeds, *self._limits[1:], trim))
        if self._obstacle_set is not None:
            sets.append(self._obstacle_set)
        return ConstraintStack(*sets)

    def _limits_report(self, ocp: GuidanceOCP, xs: np.ndarray, speeds) -> dict[str, Any]:
        """DDPGuidance's diagnostics of the plan xs (N+1, nx) with the speed limits (N+1,)
        [m/s]: the largest violation, which constraint and knot, against LIMIT_TOLERANCE."""
        constraints = self._constraint_stack(speeds)
        configurations = ocp.configurations(xs)  # the obstacles' kernels take Cartesian q
        g = np.hstack([
            s.evaluate(xs if isinstance(s, CommandLimitConstraints) else configurations, None)
            for s in constraints.sets
        ])  # fmt: skip
        # knot 0 is the measured state: its speed and clearances are not the plan's to change
        g[0, [name not in CONSTRAINT_NAMES[1:] for name in constraints.names]] = -1.0
        knot, which = np.unravel_index(int(np.argmax(g)), g.shape)
        violation = max(0.0, float(g[knot, which]))
        feasible = violation <= LIMIT_TOLERANCE
        message = "" if feasible else limits_message(
            constraints.names[which], constraints.units[which], violation, int(knot)
        )  # fmt: skip
        return {"plan_limits_ok": feasible, "plan_limits_violation": violation,
                "plan_limits_message": message}  # fmt: skip

    def _solve(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[Plan, SolveReport]:
        n, trim = self.knots, self.system.trim_force
        first = self._ocp if self._ocp is not None else self._constrained
        for ocp in (self._ocp, self._constrained):
            if ocp is not None:
                ocp.set_system(self.system)  # its load drag in the current air velocity
        x0 = first.initial_state(q, v)
        if self.plan is not None:  # the last good plan, shifted to t
            us = self.plan.shifted_controls(t, trim)
            xs = self.plan.shifted_states(t)
            xs[0] = x0
        else:
            us, xs = np.tile(trim, (n, 1)), np.tile(x0, (n + 1, 1))
        q_ref, v_ref = self.references(t)
        ocp = first
        solution = ocp.solve(x0, xs, us, q_ref, v_ref)
        diagnostics: dict[str, Any] = {"acados_status": solution.status}
        if self._constrained is not None:
            # as DDPGuidance's: when the vehicle flies faster than the planned speed, knot k's
            # limit is what it can slow to (`reachable_speed_limits`)
            speed, horizontal, vertical = self._limits
            reachable = reachable_speed_limits(
                speed, horizontal, vertical, self.dt, float(np.linalg.norm(v[:3])), n
            )
            speeds = np.concatenate([[speed], reachable])
            self._constrained.set_speed_limits(speeds)
            limits = self._limits_report(ocp, solution.xs, speeds)
            if ocp is not self._constrained and not limits["plan_limits_ok"]:
                # the free plan exceeds a limit: solve again with the constraints
                ocp = self._constrained
                solution = ocp.solve(x0, xs, us, q_ref, v_ref)
                limits = self._limits_report(ocp, solution.xs, speeds)
            diagnostics.update(limits, acados_status=solution.status,
                               plan_limits_slack=solution.slack,
                               plan_constrained=ocp is self._constrained)  # fmt: skip
        status = solution.status
        # RTI: one iteration is the whole budget, never "maximum iterations reached"
        success = status == 0 or (self.solver == "rti" and status == 2)
        velocities = ocp.velocities(solution.xs)
        plan = Plan(t, self.dt, solution.xs, solution.us, velocities, solution.cost)
        message = "" if success else (
            f"acados status {status} ({ACADOS_STATUS.get(status, 'unknown')})"
        )  # fmt: skip
        report = SolveReport(
            success=success,
            cost=solution.cost,
            iterations=solution.iterations,
            message=message,
            diagnostics=diagnostics,
        )
        return plan, report

    def describe(self) -> dict[str, Any]:
        return {"integrator": self.integrator, "solver": self.solver, "knots": self.knots,
                "dt": self.dt, "max_iterations": self.max_iterations,
                "command_limits": self.command_limits}  # fmt: skip
