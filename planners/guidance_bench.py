"""The guidance benchmark (`slung-eval bench guidance`): one receding-horizon cycle per solver.

One guidance cycle (N = 120, dt = 0.1 s) from a load kicked to 10 ft/s, cold started from the
trim, side by side in one process (`planners.integrator_bench.measure`): VI-DDP and Euler-DDP
(up to 5 DDP iterations with the Armijo search, or the paper's stop rule), VI-DDP inside the
command limits (planners.augmented_lagrangian: the default limits, which this plan does not
reach, tight ones that bind, and the default limits with a pole in the load's way, cold and
in the next cycle, warm started as the guidance does), crocoddyl's FDDP on the equivalent
problem (the optional `bench` extra), and acados (the optional `acados` extra): one SQP
real-time iteration and a converged SQP, with RK4 and with the VI as discrete dynamics. Each
row gives its plan's eq. 67 cost, so that time is read beside what it buys.

A cold start is a planner's worst case; what flying costs is the flown rows: VI-DDP through
the slalom's first FLOWN_SECONDS on the guidance model (planners.model_loop, true state),
the median of its cycles (every `act`), beside the same flight with the poles removed, flights
interleaved; their cost is eq. 67's on the flown trajectory.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from tqdm import tqdm

from planners.augmented_lagrangian import ALSettings, solve_constrained, stack_knot_sets
from planners.command_constraints import command_limit_sets
from planners.cost import TrackingWeights, tracking_problem
from planners.ddp import DDP
from planners.euler import EulerDiscretization
from planners.guidance import planned_limits
from planners.integrator_bench import QUICK_REPEATS, REPEATS, BenchRow, measure
from planners.obstacle_constraints import ObstacleConstraints
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.evaluation.benchmarks import BenchmarkTable
from slung_env.maneuvers.obstacles import Obstacles, Pole
from slung_env.sim.command_limits import DEFAULT_COMMAND_LIMITS
from slung_env.units import FT

HORIZON_KNOTS = 120  # N, the paper's 12 s horizon at dt = 0.1 s (Sec. 6.1)
FLOWN_SECONDS = 25.0  # [s] the slalom's hover and its run past the three poles (to 24.7 s)
FLOWN_CASE = f"slalom flown, {FLOWN_SECONDS:g} s, median cycle"
GUIDANCE_DT = 0.1  # [s], Sec. 6.1
# [m/s, m/s^2, m/s^2] the planners' command limits (Task.command_limits with the margins):
# the kicked load's plan stays inside them, so their row is the constraints' overhead ...
DEFAULT_LIMITS = tuple(planned_limits(DEFAULT_COMMAND_LIMITS))
# a pole in the kicked load's way, to keep 1 m from: the free plan's load swings to 3.69 m
# north, 0.81 m from the pole's face, so the constraints bind (cold, this takes all 8 outer
# solves; a pole 1 m nearer cannot be cleared at all: the swinging load cannot stop in time)
POLE_AHEAD = Obstacles((Pole((5.5, 0.0), 1.0, 60.0, "pole"),))
TIGHT_LIMITS = (0.5, 0.4, 0.2)  # ... these bind (the free plan: 0.79 m/s, 0.74, 0.30 m/s^2)


def _problem():
    """(system, q, v, q_ref, v_ref): hover at 34 m with the load kicked to 10 ft/s north."""
    system = SlungLoadPointMass()
    q = system.hanging_configuration([0.0, 0.0, -34.0])
    v = np.array([0.0, 0.0, 0.0, 10.0 * FT, 0.0, 0.0])
    q_ref, v_ref = np.tile(q, (HORIZON_KNOTS + 1, 1)), np.zeros((HORIZON_KNOTS + 1, 6))
    return system, q, v, q_ref, v_ref


def _guidance_cases(exact_iterations: bool):
    """One cycle from a load kicked to 10 ft/s, cold started from the trim (N = 120)."""
    from planners.ddp import DDPSettings

    system, q, v, q_ref, v_ref = _problem()
    trim = system.trim_force
    us0 = np.tile(trim, (HORIZON_KNOTS, 1))
    settings = DDPSettings(min_expected_decrease=0.0 if exact_iterations else 1e-6)
    label = "cycle, 5 iterations" if exact_iterations else "cycle, paper stop rule"
    cases = []
    for name, model in (
        ("VI-DDP", MidpointVI(system, GUIDANCE_DT)),
        ("Euler-DDP", EulerDiscretization(system, GUIDANCE_DT)),
    ):
        x0 = np.concatenate(model.initial_state(q, v, trim))
        problem = _ProblemFactory(model, q_ref, v_ref, trim)
        cases.append((label, name, 1, partial(_ddp_plan, problem, x0, settings, us0)))
        if exact_iterations and name == "VI-DDP":
            pole = ObstacleConstraints(POLE_AHEAD, 1.0, model.nx, model.nu)
            limits = command_limit_sets(model, *DEFAULT_LIMITS, trim)
            for constraints, what in (
                (limits, "limits"),
                (command_limit_sets(model, *TIGHT_LIMITS, trim), "tight limits"),
                (stack_knot_sets(limits, (None, pole, pole)), "limits, a pole ahead"),
            ):
                plan = partial(_limited_plan, problem, x0, constraints, settings, us0)
                cases.append((label, f"VI-DDP, {what}", 1, plan))
            plan = _next_cycle(problem, x0, constraints, settings, us0)
            cases.append((label, "VI-DDP, limits, a pole ahead, the next cycle", 1, plan))
    if exact_iterations:
        cases += _acados_cases(system, q, v, q_ref, v_ref)
    try:
        from planners import crocoddyl_problem as croc
    except ImportError:
        return cases
    if croc.crocoddyl_available() and exact_iterations:
        w = TrackingWeights.paper()
        weights = {
            k: np.asarray(getattr(w, k)) for k in ("position", "velocity", "control", "terminal")
        }
        qp, vp = system.project(q, v)
        problem = croc.build_problem(qp, vp, q_ref, v_ref, weights, dt=GUIDANCE_DT)
        cases.append(
            (
                label,
                "crocoddyl FDDP (Euler)",
                1,
                partial(_fddp_plan, croc, problem, us0),
            )
        )
    return cases


def _acados_cases(system, q, v, q_ref, v_ref):
    """acados on the same problem, cold started from the trim every call: one SQP-RTI
    iteration and a converged SQP, with RK4 and with the VI as discrete dynamics."""
    from planners.acados_ocp import GuidanceOCP, SolverKey, acados_available

    if not acados_available():
        return []
    trim = system.trim_force
    us0 = np.tile(trim, (HORIZON_KNOTS, 1))
    cases = []
    for solver, label in (("rti", "acados RTI iteration"), ("sqp", "acados SQP, converged")):
        for integrator in ("rk4", "vi"):
            iterations = 1 if solver == "rti" else 50
            key = SolverKey(integrator, HORIZON_KNOTS, GUIDANCE_DT, 0.5, solver, iterations)
            ocp = GuidanceOCP(key)
            ocp.configure(system, TrackingWeights.paper())
            x0 = ocp.initial_state(q, v)
            xs0 = np.tile(x0, (HORIZON_KNOTS + 1, 1))
            cycle = partial(_ocp_plan, ocp, x0, xs0, us0, q_ref, v_ref)
            cases.append(("cycle, 5 iterations", f"{label} ({integrator.upper()})", 1, cycle))
    return cases


class _ProblemFactory:
    """The benchmark's eq. 67 problem on a model from a given state, with given constraints."""

    def __init__(self, model, q_ref, v_ref, trim) -> None:
        self.model, self.q_ref, self.v_ref, self.trim = model, q_ref, v_ref, trim

    def __call__(self, x0, constraints=None):
        return tracking_problem(self.model, TrackingWeights.paper(), x0, self.q_ref, self.v_ref,
                                self.trim, constraints)  # fmt: skip


# Each case returns its plan: (its own cost, its controls (N, 3) [N]). The problem is built
# inside the timed call, as the guidance builds one every cycle.


def _ddp_plan(problem, x0, settings, us0):
    result = DDP(problem(x0), settings).solve(us0)
    return result.cost, result.us


def _limited_plan(problem, x0, constraints, settings, us0):
    result = solve_constrained(problem(x0, constraints), us0, settings, ALSettings())
    return result.cost, result.ddp.us


def _next_cycle(problem, x0, constraints, settings, us0):
    """The receding horizon's next cycle (0.1 s later, the reference constant) after a cold
    solve: warm started from its controls and multipliers shifted by one knot, as the
    guidance does."""
    cold = solve_constrained(problem(x0, constraints), us0, settings, ALSettings())
    x1 = cold.ddp.xs[1]
    us1 = np.vstack([cold.ddp.us[1:], cold.ddp.us[-1:]])
    multipliers = np.vstack([cold.multipliers[1:], cold.multipliers[-1:]])

    def plan():
        result = solve_constrained(
            problem(x1, constraints), us1, settings, ALSettings(), multipliers=multipliers
        )
        return result.cost, None

    return plan


def _fddp_plan(croc, problem, us0):
    result = croc.solve_fddp(problem, max_iterations=5, us_init=us0)
    return result.cost, result.us


def _ocp_plan(ocp, x0, xs0, us0, q_ref, v_ref):
    solution = ocp.solve(x0, xs0, us0, q_ref, v_ref)
    return solution.cost, solution.us


def _cost_on_the_vi(us: np.ndarray) -> float:
    """Eq. 67 of controls us (N, 3) flown from the benchmark's start on the VI model: one
    yardstick for every plan (an RTI iterate's own cost is that of a trajectory that does not
    yet satisfy its dynamics, and each solver's model differs)."""
    system, q, v, q_ref, v_ref = _problem()
    model = MidpointVI(system, GUIDANCE_DT)
    x0 = np.concatenate(model.initial_state(q, v, system.trim_force))
    problem = tracking_problem(model, TrackingWeights.paper(), x0, q_ref, v_ref, system.trim_force)
    return problem.cost(problem.rollout(us), us)


def _flown_rows(repeats: int, progress: bool) -> tuple[list[BenchRow], dict]:
    """The flown rows (module docstring): (rows, their costs as guidance_benchmark's)."""
    from planners.guidance import VIDDPGuidance
    from planners.model_loop import closed_loop_cost, run_on_model
    from slung_env.maneuvers import make_maneuver

    flights = (("VI-DDP", make_maneuver("slalom")), ("VI-DDP, poles removed",
               make_maneuver("slalom", poles=())))  # fmt: skip
    cycles: dict[str, list[np.ndarray]] = {name: [] for name, _ in flights}
    costs = {}
    trim = SlungLoadPointMass().trim_force
    for _ in tqdm(range(max(1, repeats // 5)), desc="flown", disable=not progress):
        for name, maneuver in flights:
            trace = run_on_model(VIDDPGuidance(), maneuver, duration=FLOWN_SECONDS)
            cycles[name].append(trace.compute_time)
            costs[FLOWN_CASE, name] = (
                closed_loop_cost(trace, TrackingWeights.paper(), trim),
                float("nan"),
            )
    rows = [
        BenchRow(FLOWN_CASE, name, 1, float(np.median(np.concatenate(cycles[name]))))
        for name, _ in flights
    ]
    return rows, costs


def guidance_benchmark(
    repeats: int = REPEATS, progress: bool = True
) -> tuple[list[BenchRow], dict[tuple[str, str], float]]:
    """One guidance cycle per model (module docstring): the timings, and each case's plan
    costs by (case, model): eq. 67 on its own model and its controls' on the VI model (NaN for
    a next-cycle row; every call starts from the same state, so every call's are the same)."""
    cases = _guidance_cases(True) + _guidance_cases(False)
    rows = measure(cases, repeats, min_time=0.0, progress=progress)
    flown, costs = _flown_rows(repeats, progress)
    rows += flown
    for case, model, _, fn in cases:
        own, us = fn()
        # a next-cycle row starts elsewhere: its controls flown from the benchmark's start
        # would mean nothing
        on_vi = float("nan") if us is None else _cost_on_the_vi(us)
        costs[case, model] = (float(own), on_vi)
    return rows, costs


def guidance_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Cycle times, their share of the 0.1 s period, over VI-DDP's and crocoddyl's (entry point).

    crocoddyl is optional (the `bench` extra): without it its rows are missing, its ratio column
    reads "-" and the notes say so. It runs the 5-iteration case only.
    """
    repeats = QUICK_REPEATS if quick else REPEATS
    rows, costs = guidance_benchmark(repeats=repeats, progress=progress)
    croc = {r.case: r.seconds_per_call for r in rows if r.model.startswith("crocoddyl")}
    ours = {r.case: r.seconds_per_call for r in rows if r.model == "VI-DDP"}

    vi_cost = {case: c[1] for (case, model), c in costs.items() if model == "VI-DDP"}

    def ratio(r: BenchRow, base: dict[str, float]) -> str:
        return f"{r.seconds_per_call / base[r.case]:.2f}" if r.case in base else "-"

    def number(value: float, digits: str) -> str:
        return "-" if np.isnan(value) else format(value, digits)

    cells = [
        (
            r.case,
            r.model,
            f"{1e3 * r.seconds_per_call:.3f}",
            f"{100 * r.seconds_per_call / GUIDANCE_DT:.2f}%",
            ratio(r, ours),
            ratio(r, croc),
            number(costs[r.case, r.model][0], ",.1f"),
            number(costs[r.case, r.model][1], ",.1f"),
            number(costs[r.case, r.model][1] / vi_cost[r.case], ".3f")
            if r.case in vi_cost
            else "-",
        )
        for r in rows
    ]
    notes = (
        f"Median of {repeats} repeats, cases interleaved; the flown rows: median of every cycle "
        f"of {max(1, repeats // 5)} flights each, interleaved, their cost eq. 67 of the flight."
    )
    if not croc:
        notes += " crocoddyl not installed (pip install -e '.[bench]'): its rows are missing."
    if not any(r.model.startswith("acados") for r in rows):
        notes += " acados not installed (pip install -e '.[acados]'): its rows are missing."
    return BenchmarkTable(
        name="guidance",
        title=f"Guidance: one cycle (N = {HORIZON_KNOTS}, dt = {GUIDANCE_DT} s, "
        "up to 5 DDP iterations), cold started from a kicked load",
        columns=(
            "case",
            "planner",
            "cycle [ms]",
            f"share of the {GUIDANCE_DT} s period",
            "time / VI-DDP's",
            "time / crocoddyl's",
            "cost, own model",
            "cost of its controls on the VI",
            "that / VI-DDP's",
        ),
        rows=tuple(cells),
        notes=notes,
    )
