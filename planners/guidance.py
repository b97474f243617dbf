"""Receding-horizon guidance (paper Sec. 6): the VI-DDP and the Euler-DDP controllers.

`RecedingHorizonGuidance` holds everything but the solver, shared with the other planners
(`planners.acados_guidance`); `DDPGuidance` adds the DDP. Every guidance period the controller
1. builds the model's initial state from the observation: the vehicle point is the cable
   attachment (centre of mass + attitude * task.attachment_offset), the load point is the
   load estimate; (q, qdot) is projected onto the cable constraint (|x_v - x_l| = L, velocity
   tangent, minimum kinetic-metric correction), since estimates violate it;
2. warm-starts from the previous solution shifted to the new start time, holding the trim at
   the end (Sec. 6.1); the first call starts from the trim;
3. runs the DDP (at most 5 iterations, Armijo search; planners.ddp) on the eq. 67 cost against
   the task's references at the knots;
4. returns the plan at the current time as the vehicle command, converted from the
   attachment point back to the centre of mass: position and velocity of the first knot and,
   in the paper's command (`command_lead = 0`), the mean acceleration over the first interval
   (v_1 - v_0) / dt, so a flight controller that holds the command with constant acceleration
   over the period reproduces the plan's first interval. By default `command_lead` [s]
   (`COMMAND_LEAD`, 0.1) takes the acceleration from the plan that far ahead instead
   (interpolated between the intervals' means), a feedforward for the flight controller's
   lag (its realized acceleration follows the commanded about 0.45 s late in the world,
   measured on training seeds); positions and velocities stay the plan's at t.
   `load_allowance` [m] (0 by default) widens the load's margin from the task's obstacles for
   the load model's error (docs/guidance.md).
If the solve fails or gives non-finite numbers, the last good plan is kept and evaluated at the
current time, and `diagnostics["plan_ok"]` says so. An observation unfit to plan from is treated
the same way, with what was wrong in `diagnostics["plan_message"]`, before any solve:
- a non-finite entry (a non-finite time: the previous one plus a guidance period is used; a
  non-finite or zero attitude: the last good attitude's attachment offset);
- a load estimate that is not physically a load on the line: its distance from the hook off
  the cable length by more than `length_tolerance` (25 %) of it, or not below the hook. Such
  an estimate (a wrong frame, a diverged filter) used to give a confident plan, e.g. a
  9.6 m/s^2 dive towards a load 100 m away, which then became the last good plan.
Wind (`wind_model=True`, the default): the model carries the bucket's and the line's drag
lumped at the load (`Task.load_drag`, slung_env.sim.lumped_drag) in the air velocity of the
observation's `wind_estimate`, the estimate the vehicle's sensing makes (never the truth), so
the plan leans the line into the wind and puts the load, not the line, on its reference. The
estimate is read afresh every cycle; one that is not finite or exceeds `WIND_BOUND` is not
planned on: that cycle plans in still air (drag in calm air only) and
`diagnostics["wind_ok"]` is False with the reason in `diagnostics["wind_message"]`; an
observation without the key (a plant that estimates no wind) plans in still air the same way.
`wind_model=False` plans without aerodynamics, as the paper does.
For the DDP, only the solver's documented failures count as a failed solve: `IntegrationError`
(a step of the model that cannot be taken, also in the initial rollout), a `DDPResult` that is
not `success`, and `FloatingPointError` (under `np.errstate(all="raise")`; the DDP's line
search treats it alike). A `ValueError` from the project's own checks inside the solve is a bug and
propagates.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import partialmethod
from typing import Any, Literal

import numpy as np

from planners._validation import in_closed_interval, positive
from planners.augmented_lagrangian import ALSettings, solve_constrained, stack_knot_sets
from planners.command_constraints import command_limit_sets
from planners.cost import TrackingWeights, tracking_problem
from planners.ddp import DDP, DDPResult, DDPSettings
from planners.discretization import Discretization
from planners.errors import IntegrationError
from planners.euler import EulerDiscretization
from planners.obstacle_constraints import ObstacleConstraints
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.controllers import ControllerBase
from slung_env.frames import quaternion_to_matrix
from slung_env.maneuvers import Task
from slung_env.observation import (
    LOAD_POSITION,
    LOAD_VELOCITY,
    TIME,
    VEHICLE_ATTITUDE,
    VEHICLE_POSITION,
    VEHICLE_VELOCITY,
    WIND_ESTIMATE,
    make_action,
)
from slung_env.sim.command_limits import CommandLimits

DiscretizationName = Literal["vi", "euler"]
# [-] how far the load estimate's distance from the hook may be off the cable length, as a
# fraction of it (3.5 m of the 14.15 m line). Wide enough for a real line and estimate: the
# world's randomized lines (agents/train.py: 12-16 m against the nominal 14 m, 15 %), the
# line's stretch (2 cm static, decimetres in a jerk), a briefly slack line, the estimator's
# centimetres; far from what a wrong frame or a diverged filter gives (0 m, 100 m).
LENGTH_TOLERANCE = 0.25
# [m/s] the largest air velocity planned on: a 60 kt gale, far beyond what a 64 kg helicopter
# carries a slung load in (E); a larger estimate is a diverged filter, not weather
WIND_BOUND = 30.0
# [-] the fraction of each command limit planned to: the outer loop accepts 1e-3 of the
# squared limit (0.05 % of the limit), and the command is the plan's knot 0 exactly; 1 % keeps
# the environment's cut (which counts any excess) from ever seeing a planned command
LIMIT_MARGIN = 0.99
# [-] the same for the speed: the flight controller overshoots a commanded speed (measured up
# to 2.2 %: 5.06 m/s flown after a 4.95 m/s plan on waypoint_ridge), and the command's speed is
# the measured one (knot 0), so the plan keeps 5 % clear
SPEED_MARGIN = 0.95
# [s] the part of a plan held to the outer loop's 1e-3 (1 mm for an obstacle); beyond, 3e-2: a
# knot 2 s ahead is planned again 20 times before it is flown. On the slalom (guidance model,
# true state) one outer solve then suffices in 166 of 250 cycles, against 43 with the whole
# horizon held to 1e-3, for 0.5 % more eq. 67 cost and the same 1.000 m flown clearance (both
# measured with the paper's command, before COMMAND_LEAD)
HELD_AHEAD = 2.0
# [s] the command's default lead, chosen on the slalom's training seeds 0-5 (camera sensing,
# navigation errors): it removed every command the flight controller cut (2 and 7 on two of
# the six without it), every body 1.11 m clear or more, the eq. 67 cost 21,900-37,100 against
# 37,300-44,700 (docs/guidance.md)
COMMAND_LEAD = 0.1


def limits_message(
    name: str, unit: str, violation: float, knot: int, held: float | None = None
) -> str:
    """The planners' `plan_limits_message`: which constraint, by how much, at which knot (and
    the tolerance `held` it was held to, if not the outer loop's)."""
    where = f"at knot {knot}" + ("" if held is None else f" (held to {held:g})")
    if unit == "m":
        return f"{name} short by {violation:.3g} m {where}"
    return f"{name} above its limit by {100 * violation:.2g} % (of the squared limit) {where}"


def planned_limits(limits: CommandLimits) -> np.ndarray:
    """(3,) the speed [m/s] and horizontal and vertical acceleration [m/s^2] planned to."""
    return np.array(
        [
            SPEED_MARGIN * limits.speed,
            LIMIT_MARGIN * limits.horizontal_acceleration,
            LIMIT_MARGIN * limits.vertical_acceleration,
        ]
    )


DISCRETIZATIONS: dict[str, type[Discretization]] = {
    "vi": MidpointVI,
    "euler": EulerDiscretization,
}


@dataclass(frozen=True)
class Plan:
    """One solution: knots at t0 + k dt. xs : (N+1, 12), us : (N, 3), velocities : (N+1, 6)."""

    t0: float
    dt: float
    xs: np.ndarray
    us: np.ndarray
    velocities: np.ndarray
    cost: float
    # (N+1, m) the command limits' multipliers, the next cycle's start (None: no limits)
    multipliers: np.ndarray | None = None

    @property
    def horizon(self) -> int:
        return self.us.shape[0]

    def vehicle_command(
        self, t: float, lead: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Attachment-point position, velocity and acceleration (3,) each at time t.

        Linear interpolation of the knots. The acceleration is the mean of the interval holding
        t with no lead (the paper's command); with a lead [s] > 0 (`command_lead`) it is the
        intervals' mean accelerations, placed at their midpoints, interpolated linearly at
        t + lead (held at the first and last midpoints). Beyond the horizon the last interval is
        extrapolated with zero acceleration.
        """
        s, n = (t - self.t0) / self.dt, self.horizon
        j = int(np.clip(np.floor(s + 1e-9), 0, n - 1))
        frac = float(np.clip(s - j, 0.0, 1.0))
        x0, x1 = self.xs[j, :3], self.xs[j + 1, :3]
        v0, v1 = self.velocities[j, :3], self.velocities[j + 1, :3]
        if s > n:
            return x1 + v1 * (t - self.t0 - n * self.dt), v1, np.zeros(3)
        if lead == 0.0 or n == 1:
            acceleration = (v1 - v0) / self.dt
        else:
            # an interval's mean acceleration is its midpoint's to second order: a lead shorter
            # than dt then moves the command by lead / dt of the way to the next interval's
            u = float(np.clip(s + lead / self.dt - 0.5, 0.0, n - 1))
            k = min(int(u), n - 2)
            w = u - k
            a = self.velocities[k : k + 3, :3]
            acceleration = ((1.0 - w) * (a[1] - a[0]) + w * (a[2] - a[1])) / self.dt
        return x0 + frac * (x1 - x0), v0 + frac * (v1 - v0), acceleration

    def _knots_from(self, t: float, count: int) -> np.ndarray:
        """(count,) indices of this plan's knots at or before t + k dt, k = 0 .. count - 1."""
        return np.floor((t - self.t0) / self.dt + 1e-9).astype(int) + np.arange(count)

    def shifted_controls(self, t: float, trim: np.ndarray) -> np.ndarray:
        """The controls at knots t + k dt from this plan (zero-order hold), trim past its end."""
        n = self.horizon
        idx = self._knots_from(t, n)
        us = np.tile(trim, (n, 1))
        inside = (idx >= 0) & (idx < n)
        us[inside] = self.us[idx[inside]]
        return us

    def shifted_multipliers(self, t: float) -> np.ndarray | None:
        """The multipliers at knots t + k dt (N+1 of them), the last knot's past the plan's end
        (the new end knot meets what the old one did, e.g. an obstacle the terminal cost
        pulls it into)."""
        if self.multipliers is None:
            return None
        return self.multipliers[np.clip(self._knots_from(t, self.horizon + 1), 0, self.horizon)]

    def shifted_states(self, t: float) -> np.ndarray:
        """The states at knots t + k dt (N+1 of them) from this plan, its last past its end:
        the state warm start that matches `shifted_controls`."""
        n = self.horizon
        return self.xs[np.clip(self._knots_from(t, n + 1), 0, n)].copy()


@dataclass(frozen=True)
class SolveReport:
    """What a solver says of one solve: success, eq. 67 cost, iterations, why it failed ("" if
    it did not), and solver-specific diagnostics (merged into the controller's)."""

    success: bool
    cost: float
    iterations: int
    message: str = ""
    diagnostics: dict[str, Any] = field(default_factory=dict)


class RecedingHorizonGuidance(ControllerBase):
    """Receding-horizon guidance on the two-point-mass model (Sec. 6.1), for any solver.

    Everything but the solve is here, the same for every planner: the horizon and knots, the
    eq. 67 weights, the input checks, the observation-to-state projection, the references at
    the knots, the command extraction and the handling of failed solves (module docstring).
    A subclass sets itself up per task in `_setup(task)` and solves one cycle in
    `_solve(t, q, v) -> (Plan, SolveReport)` from the projected configuration q (6,) [m] and
    velocity v (6,) [m/s] (the vehicle point is the attachment point); the exceptions in
    `solve_errors` count as a failed solve, any other propagates.

    Parameters
    ----------
    horizon : float
        Planning horizon [s]; 12 s in Sec. 6.1.
    dt : float
        Knot spacing [s]; 0.1 s in Sec. 6.1.
    weights : TrackingWeights
        Eq. 67 weights in SI; default the paper's read in feet and pounds.
    wind_model : bool
        Plan with the load's drag in the estimated wind (module docstring); False: no
        aerodynamics, the paper's model.
    """

    length_tolerance: float = LENGTH_TOLERANCE  # see LENGTH_TOLERANCE
    solve_errors: tuple[type[Exception], ...] = ()

    def __init__(
        self,
        *,
        horizon: float = 12.0,
        dt: float = 0.1,
        weights: TrackingWeights | None = None,
        wind_model: bool = True,
        command_lead: float = COMMAND_LEAD,
        load_allowance: float = 0.0,
    ) -> None:
        super().__init__()
        if not isinstance(wind_model, bool | np.bool_):
            raise ValueError(f"wind_model: must be a bool, got {type(wind_model).__name__}")
        self.wind_model = bool(wind_model)
        self.horizon = positive("horizon", horizon)
        self.dt = positive("dt", dt)
        self.knots = round(self.horizon / self.dt)
        if self.knots < 1:
            raise ValueError(f"horizon: must be at least one dt ({self.dt} s), got {horizon}")
        # [s] the command's acceleration is the plan's this far ahead (module docstring); at
        # most 1 s, twice the flight controller's lag: further ahead it is not the vehicle's
        self.command_lead = in_closed_interval("command_lead", command_lead, 0.0, 1.0)
        # [m] added to the load's radius in the obstacles' constraints (module docstring): the
        # load model's error, at most 1 m (the task's clearance itself)
        self.load_allowance = in_closed_interval("load_allowance", load_allowance, 0.0, 1.0)
        self.weights = weights if weights is not None else TrackingWeights.paper()
        for field_name, size in (("position", 6), ("velocity", 6), ("control", 3), ("terminal", 6)):
            if len(getattr(self.weights, field_name)) != size:
                raise ValueError(
                    f"weights.{field_name}: the slung model needs {size} entries, "
                    f"got {len(getattr(self.weights, field_name))}"
                )
        self.system: SlungLoadPointMass | None = None
        self.plan: Plan | None = None

    # -- the solver's hooks -----------------------------------------------------------------

    def _setup(self, task: Task) -> None:
        """Prepare the solver for `task` (self.system is its model)."""
        raise NotImplementedError

    def _solve(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[Plan, SolveReport]:
        """One cycle from the projected state at time t [s]."""
        raise NotImplementedError

    # -- Controller hooks -------------------------------------------------------------------

    def _reset_impl(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self.system = SlungLoadPointMass(
            vehicle_mass=task.vehicle_mass,
            load_mass=task.load_mass,
            cable_length=task.cable_length,
            gravity=task.gravity,
            load_drag=task.load_drag if self.wind_model else 0.0,
        )
        self.plan = None
        self._setup(task)
        # what a non-finite time or attitude falls back on: the previous time + one period
        # (the reset's time first) and the last good attachment offset (level first)
        t0 = float(np.asarray(obs[TIME], dtype=np.float64).reshape(-1)[0])
        self._next_time = t0 if np.isfinite(t0) else 0.0
        self._offset = np.asarray(task.attachment_offset, dtype=np.float64).copy()

    def _act_impl(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        problem, t, offset = self._read_input(obs)
        self._next_time = t + self.task.guidance_period
        self.diagnostics = {"plan_ok": True, "plan_message": ""}
        if self.wind_model:
            self._read_wind(obs)
        plan, report = None, None
        if problem:
            self.diagnostics.update(plan_ok=False, plan_message=problem)
        else:
            q = np.concatenate([obs[VEHICLE_POSITION] + offset, obs[LOAD_POSITION]])
            v = np.concatenate([obs[VEHICLE_VELOCITY], obs[LOAD_VELOCITY]])
            try:
                plan, report = self._solve(t, q, v)
            except self.solve_errors as err:
                # the solver's documented failures only (module docstring): a ValueError from
                # the project's own checks is a bug and must surface
                self.diagnostics.update(plan_ok=False, plan_message=str(err))
        if plan is not None and not (
            np.all(np.isfinite(plan.xs)) and np.all(np.isfinite(plan.us)) and report.success
        ):
            message = report.message or "non-finite or failed solve"
            self.diagnostics.update(plan_ok=False, plan_message=message, **report.diagnostics)
            plan = None
        if plan is not None:
            self.plan = plan
            self.diagnostics.update(
                plan_cost=report.cost, plan_iterations=report.iterations, **report.diagnostics
            )
        if self.plan is None:  # nothing good yet: hold the reference
            ref = self.task.vehicle_reference(t)
            self.diagnostics["plan_message"] += "; no plan yet, commanding the reference"
            return make_action(ref.position, ref.velocity, ref.acceleration)
        position, velocity, acceleration = self.plan.vehicle_command(t, self.command_lead)
        return make_action(position - offset, velocity, acceleration)

    # -- input ------------------------------------------------------------------------------

    def _read_input(self, obs: dict[str, np.ndarray]) -> tuple[str, float, np.ndarray]:
        """(problem, t, offset): what makes `obs` unfit to plan from ("" if nothing), the time
        [s] and the attachment offset (3,) NED [m] to command with (the fallbacks when the
        observation's are not finite)."""
        problems = []
        t = float(np.asarray(obs[TIME], dtype=np.float64).reshape(-1)[0])
        if not np.isfinite(t):
            problems.append(f"{TIME}: not finite ({t!r}); using the previous time + one period")
            t = self._next_time
        q = np.asarray(obs[VEHICLE_ATTITUDE], dtype=np.float64)
        if q.shape == (4,) and np.all(np.isfinite(q)) and np.linalg.norm(q) > 0.0:
            self._offset = quaternion_to_matrix(q) @ np.asarray(
                self.task.attachment_offset, dtype=np.float64
            )
        else:
            problems.append(
                f"{VEHICLE_ATTITUDE}: not a finite nonzero quaternion ({q}); using the last good "
                "attitude's attachment offset"
            )
        offset = self._offset
        values = {}
        for key in (VEHICLE_POSITION, VEHICLE_VELOCITY, LOAD_POSITION, LOAD_VELOCITY):
            values[key] = np.asarray(obs[key], dtype=np.float64)
            if not np.all(np.isfinite(values[key])):
                problems.append(f"{key}: not finite ({values[key]})")
        if not problems:
            # physical consistency: the load estimate hangs on the line below the hook
            d = values[LOAD_POSITION] - (values[VEHICLE_POSITION] + offset)
            distance, length = float(np.linalg.norm(d)), self.task.cable_length
            allowed = self.length_tolerance * length
            if abs(distance - length) > allowed:
                problems.append(
                    f"load estimate: hook-to-load distance {distance:.3f} m is not within "
                    f"{allowed:.2f} m ({self.length_tolerance:.0%}) of the cable length "
                    f"{length:.3f} m; it cannot be projected onto the cable consistently"
                )
            if d[2] <= 0.0:
                problems.append(
                    f"load estimate: not below the hook ({-d[2]:.3f} m above it, NED down "
                    "positive); the model's pendulum would hang inverted"
                )
        return "; ".join(problems), t, offset

    def _read_wind(self, obs: dict[str, np.ndarray]) -> None:
        """Set self.system's air velocity from obs[WIND_ESTIMATE] (still air if it is absent
        or unfit, module docstring) and say which in the diagnostics."""
        message = ""
        wind = np.zeros(2)
        if WIND_ESTIMATE not in obs:
            message = f"{WIND_ESTIMATE}: not in the observation; planning in still air"
        else:
            value = np.asarray(obs[WIND_ESTIMATE], dtype=np.float64).reshape(-1)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                message = f"{WIND_ESTIMATE}: not a finite (3,) vector ({value}); still air"
            elif np.hypot(value[0], value[1]) > WIND_BOUND:
                message = (
                    f"{WIND_ESTIMATE}: {np.hypot(value[0], value[1]):.1f} m/s is beyond "
                    f"{WIND_BOUND} m/s (a diverged estimate); planning in still air"
                )
            else:
                wind = value[:2]
        air = (float(wind[0]), float(wind[1]))
        if air != self.system.air_velocity:
            self.system = dataclasses.replace(self.system, air_velocity=air)
        self.diagnostics.update(wind_ok=not message, wind_message=message, wind_used=list(air))

    def references(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """q_ref, v_ref : (N+1, 6) the [vehicle, load] references at the knots t + k dt.

        The model's vehicle point is the attachment point: its reference is shifted by the
        offset (the nominal attitude is level, so the body offset is taken as the NED one).
        """
        times = t + self.dt * np.arange(self.knots + 1)
        vehicle, load = self.task.vehicle_reference(times), self.task.load_reference(times)
        q_ref = np.hstack([vehicle.position + self.task.attachment_offset, load.position])
        v_ref = np.hstack([vehicle.velocity, load.velocity])
        return q_ref, v_ref


class DDPGuidance(RecedingHorizonGuidance):
    """Receding-horizon DDP guidance on the two-point-mass model (Sec. 6.1).

    The registered controllers are its subclasses, which fix the discretization and keep
    this constructor's keywords: `VIDDPGuidance` ("vi-ddp") and `EulerDDPGuidance`
    ("euler-ddp"). This class has no `name` of its own.

    Parameters
    ----------
    discretization : {"vi", "euler"}
        The model the DDP propagates and linearizes: the midpoint variational integrator
        (the paper's) or explicit Euler (the baseline).
    horizon, dt, weights, wind_model
        As `RecedingHorizonGuidance` (12 s, 0.1 s, the paper's weights, the wind model on).
    alpha : float
        The VI's quadrature point; Euler has none (anything but the default is refused).
    ddp : DDPSettings
        Solver settings; default the paper's (5 iterations, Armijo kappa 1e-5, beta 0.7, 15).
    command_limits : bool
        Plan inside the flight controller's limits (`Task.command_limits` shrunk by
        `SPEED_MARGIN` and `LIMIT_MARGIN`: `planned_limits`): the speed and the horizontal and
        vertical acceleration of every knot the command is taken from
        (planners.command_constraints), by the augmented Lagrangian around the DDP
        (planners.augmented_lagrangian). Its multipliers carry from cycle to cycle; its
        penalty starts afresh each cycle (carried, the large one conditions Q_uu badly: 14
        commands cut on two training seeds of the slalom). The first `HELD_AHEAD` seconds of
        the plan are held to the outer loop's tolerance, the rest to its `far_tolerance`. A
        plan that never reaches a limit is the unconstrained plan, bit for bit. A plan left
        above a limit (they cannot all hold, e.g. the vehicle already flies faster) is
        flown, the least violating found, with `diagnostics["plan_limits_ok"]` False and the
        worst entry in `diagnostics["plan_limits_message"]`. False: the paper's
        unconstrained DDP, the environment cutting what exceeds the limits. The task's
        obstacles are constraints too, whatever this flag (planners.obstacle_constraints).
    limits : ALSettings
        The outer loop's settings (planners.augmented_lagrangian); default ALSettings with
        `near_knots` the knots of the first `HELD_AHEAD` seconds.
    """

    solve_errors = (IntegrationError, FloatingPointError)

    def __init__(
        self,
        discretization: DiscretizationName = "vi",
        *,
        horizon: float = 12.0,
        dt: float = 0.1,
        alpha: float = 0.5,
        weights: TrackingWeights | None = None,
        ddp: DDPSettings | None = None,
        wind_model: bool = True,
        command_limits: bool = True,
        limits: ALSettings | None = None,
        command_lead: float = COMMAND_LEAD,
        load_allowance: float = 0.0,
    ) -> None:
        if discretization not in DISCRETIZATIONS:
            raise ValueError(
                f"discretization: must be one of {sorted(DISCRETIZATIONS)}, got {discretization!r}"
            )
        super().__init__(horizon=horizon, dt=dt, weights=weights, wind_model=wind_model,
                         command_lead=command_lead, load_allowance=load_allowance)  # fmt: skip
        self.discretization: DiscretizationName = discretization
        self.alpha = in_closed_interval("alpha", alpha, 0.0, 1.0)
        if discretization == "euler" and self.alpha != 0.5:
            raise ValueError(f"alpha: the Euler discretization has none, got {alpha!r}")
        self.ddp_settings = ddp if ddp is not None else DDPSettings()
        if not isinstance(command_limits, bool | np.bool_):
            raise ValueError(f"command_limits: must be a bool, got {type(command_limits).__name__}")
        self.command_limits = bool(command_limits)
        self.limit_settings = (
            limits if limits is not None else ALSettings(near_knots=round(HELD_AHEAD / self.dt))
        )
        self.model: Discretization | None = None
        self.last_result: DDPResult | None = None

    def _setup(self, task: Task) -> None:
        self.model = self._model()
        self.last_result = None
        self._limits = planned_limits(task.command_limits)
        # the obstacles' constraints depend on the task alone (the limits' on the model, which
        # the wind estimate changes every cycle)
        self._obstacles = None
        if len(task.obstacles):
            self._obstacles = ObstacleConstraints(
                task.obstacles, task.clearance, self.model.nx, self.model.nu, self.load_allowance
            )

    def _model(self) -> Discretization:
        """The discretization of the current self.system (its air velocity changes)."""
        if self.discretization == "vi":
            return MidpointVI(self.system, self.dt, self.alpha)
        return EulerDiscretization(self.system, self.dt)

    def _constraints(self, model: Discretization, trim: np.ndarray, v: np.ndarray) -> tuple | None:
        """The plan's constraints, (knot 0's, knots 1 .. N-1's, knot N's): the command limits
        (if asked; the speed's reachable from the measured velocity v (6,) [m/s]) and the task's
        obstacles (not at knot 0: it is the measured state)."""
        triples = []
        if self.command_limits:
            speed = float(np.linalg.norm(v[:3]))  # the measured one: the command's
            triples.append(command_limit_sets(model, *self._limits, trim, speed, self.knots))
        if self._obstacles is not None:
            triples.append((None, self._obstacles, self._obstacles))
        return stack_knot_sets(*triples) if triples else None

    def _solve(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[Plan, SolveReport]:
        if self.model.system is not self.system:
            self.model = self._model()
        model, trim = self.model, self.system.trim_force
        us_init = (
            self.plan.shifted_controls(t, trim)
            if self.plan is not None
            else np.tile(trim, (self.knots, 1))
        )
        x0 = np.concatenate(model.initial_state(q, v, us_init[0]))
        q_ref, v_ref = self.references(t)
        constraints = self._constraints(model, trim, v)
        problem = tracking_problem(model, self.weights, x0, q_ref, v_ref, trim, constraints)
        diagnostics: dict[str, Any] = {}
        multipliers = None
        if constraints is not None:
            constrained = solve_constrained(
                problem,
                us_init,
                self.ddp_settings,
                self.limit_settings,
                multipliers=None if self.plan is None else self.plan.shifted_multipliers(t),
            )
            result, plan_cost = constrained.ddp, constrained.cost
            iterations = constrained.inner_iterations
            multipliers = constrained.multipliers
            knot, which = constrained.worst
            near = self.limit_settings.near_knots
            held = None if near is None or knot < near else self.limit_settings.far_tolerance
            message = "" if constrained.feasible else limits_message(
                problem.constraint_names[which], problem.constraint_units[which],
                constrained.violation, knot, held,
            )  # fmt: skip
            diagnostics.update(
                plan_limits_ok=constrained.feasible,
                plan_limits_violation=constrained.violation,
                plan_limits_outer=constrained.outer_iterations,
                plan_limits_message=message,
            )
        else:
            result = DDP(problem, self.ddp_settings).solve(us_init)
            plan_cost, iterations = result.cost, result.iterations
        velocities, _ = model.velocity_trajectory(result.xs, trim, jacobian=False)
        plan = Plan(t, self.dt, result.xs, result.us, velocities, plan_cost, multipliers)
        if result.success:
            self.last_result = result
        diagnostics.update(
            plan_stop_reason=result.stop_reason,
            plan_line_search_tries=list(result.line_search_tries),
            plan_surprise=result.surprise,
        )
        report = SolveReport(
            success=result.success,
            cost=plan_cost,
            iterations=iterations,  # the DDP's, over all outer solves
            diagnostics=diagnostics,
        )
        return plan, report


class VIDDPGuidance(DDPGuidance):
    """VI-DDP: the paper's planner (entry point `vi-ddp`). Keywords as DDPGuidance."""

    name = "vi-ddp"
    __init__ = partialmethod(DDPGuidance.__init__, "vi")


class EulerDDPGuidance(DDPGuidance):
    """Euler-DDP: the planner on the Euler discretization (entry point `euler-ddp`). Keywords as
    DDPGuidance (`alpha` is ignored)."""

    name = "euler-ddp"
    __init__ = partialmethod(DDPGuidance.__init__, "euler")
