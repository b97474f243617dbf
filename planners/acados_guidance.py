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

A solver status other than success (0) is a failed solve: the last good plan is kept and
`diagnostics["plan_message"]` gives the acados status. Without the extra `.[acados]` the
constructor raises ImportError saying which extra to install.
"""

from __future__ import annotations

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
from planners.cost import TrackingWeights
from planners.guidance import Plan, RecedingHorizonGuidance, SolveReport
from slung_env.maneuvers import Task

# acados' return codes (acados_c/ocp_nlp_interface.h, ACADOS_* in types.h)
ACADOS_STATUS = {
    0: "success",
    1: "NaN detected",
    2: "maximum number of iterations reached",
    3: "minimum step size in the line search",
    4: "QP solver failed",
    5: "solver created",
}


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
    ) -> None:
        if not acados_available():
            raise ImportError(f"controller 'acados-nmpc': {INSTALL_HINT}")
        super().__init__(horizon=horizon, dt=dt, weights=weights, wind_model=wind_model)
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
        self.key = SolverKey(integrator, self.knots, self.dt, self.alpha, solver,
                             self.max_iterations)  # fmt: skip
        self._ocp = None  # the compiled solver, made at the first reset

    @classmethod
    def missing_requirement(cls) -> str:
        return "" if acados_available() else INSTALL_HINT

    # -- RecedingHorizonGuidance hooks ------------------------------------------------------

    def _setup(self, task: Task) -> None:
        if self._ocp is None:
            self._ocp = GuidanceOCP(self.key)
        self._ocp.configure(self.system, self.weights)

    def _solve(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[Plan, SolveReport]:
        ocp, n, trim = self._ocp, self.knots, self.system.trim_force
        ocp.set_system(self.system)  # its load drag in the current air velocity
        x0 = ocp.initial_state(q, v)
        if self.plan is not None:  # the last good plan, shifted to t
            us = self.plan.shifted_controls(t, trim)
            xs = self.plan.shifted_states(t)
            xs[0] = x0
        else:
            us, xs = np.tile(trim, (n, 1)), np.tile(x0, (n + 1, 1))
        q_ref, v_ref = self.references(t)
        solution = ocp.solve(x0, xs, us, q_ref, v_ref)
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
            diagnostics={"acados_status": status},
        )
        return plan, report

    def describe(self) -> dict[str, Any]:
        return {"integrator": self.integrator, "solver": self.solver, "knots": self.knots,
                "dt": self.dt, "max_iterations": self.max_iterations}  # fmt: skip
