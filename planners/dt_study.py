"""The paper's central claim, measured: VI-DDP against Euler-DDP as the knot spacing grows.

Secs. 2.3 and 3 argue that the VI stays accurate at large dt, so the DDP needs fewer knots.
For each dt and discretization this study measures, on the guidance model itself:

- prediction error: one guidance cycle (5 DDP iterations from the trim, 12 s horizon) from a
  load kicked to 10 ft/s; the plan's controls are applied to the plant (the VI at 1 ms) from
  the same state, and the largest distance between the plan's load and the plant's over the
  horizon is reported;
- closed loop: `run_on_model` on a hover with that kick, guidance every 0.1 s with the knot
  spacing dt: the eq. 67 cost on the true trajectory, the peak load excursion and the swing
  left 25-35 s after the kick;
- compute: median and maximum guidance-cycle time.

    slung-dt-study --out results
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from planners.cost import TrackingWeights, tracking_problem
from planners.ddp import DDP, DDPSettings
from planners.guidance import DISCRETIZATIONS, DDPGuidance
from planners.model_loop import closed_loop_cost, run_on_model
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.evaluation.figures import plot_model_dt_study
from slung_env.maneuvers import Kick, make_maneuver
from slung_env.units import FT

PAPER_TIME_STEPS = (0.05, 0.1, 0.2, 0.3)  # [s]; the set around the paper's 0.1 s
KICK_SPEED = 10.0 * FT  # [m/s]; the larger kick of Sec. 7
KICK_TIME = 5.0  # [s]
EPISODE = 40.0  # [s]: 35 s after the kick
PLANT_DT = 1e-3  # [s]


@dataclass(frozen=True)
class DtStudyRow:
    """One (discretization, dt) point. Lengths [m], cost in eq. 67 units, times [ms]."""

    discretization: str
    dt: float
    knots: int
    prediction_error: float
    closed_loop_cost: float
    peak_excursion_ft: float
    late_swing_ft: float
    cycle_ms_median: float
    cycle_ms_max: float


def prediction_error(
    discretization: str, dt: float, system: SlungLoadPointMass | None = None
) -> float:
    """Max |x_l(plan) - x_l(plant)| [m] over the 12 s horizon of one cold-started cycle."""
    system = system or SlungLoadPointMass()
    model = DISCRETIZATIONS[discretization](system, dt)
    n = round(12.0 / dt)
    q = system.hanging_configuration([0.0, 0.0, -34.0])
    v = np.array([0.0, 0.0, 0.0, KICK_SPEED, 0.0, 0.0])
    trim = system.trim_force
    x0 = np.concatenate(model.initial_state(q, v, trim))
    problem = tracking_problem(
        model, TrackingWeights.paper(), x0, np.tile(q, (n + 1, 1)), np.zeros((n + 1, 6)), trim
    )
    plan = DDP(problem, DDPSettings()).solve(np.tile(trim, (n, 1)))
    plant = MidpointVI(system, PLANT_DT)
    x = np.concatenate(plant.initial_state(q, v, trim))
    substeps = round(dt / PLANT_DT)
    worst = 0.0
    for k in range(n):
        x = plant.rollout(x, np.tile(plan.us[k], (substeps, 1)))[-1]
        worst = max(worst, float(np.linalg.norm(x[3:6] - plan.xs[k + 1, 3:6])))
    return worst


def closed_loop(discretization: str, dt: float) -> dict[str, float]:
    """Hover with one 10 ft/s kick, guidance knots at dt; see the module docstring."""
    maneuver = make_maneuver(
        "hover", kicks=(Kick(KICK_TIME, (KICK_SPEED, 0.0, 0.0)),), duration=EPISODE
    )
    trace = run_on_model(DDPGuidance(discretization, dt=dt), maneuver, plant_dt=PLANT_DT)
    late = trace.window(KICK_TIME + 25.0, KICK_TIME + 35.0)
    cycles = trace.compute_time[1:]  # the first call may include compilation
    return {
        "closed_loop_cost": closed_loop_cost(
            trace, TrackingWeights.paper(), SlungLoadPointMass().trim_force
        ),
        "peak_excursion_ft": float(np.max(np.abs(trace.load_error[:, 0]))) / FT,
        "late_swing_ft": float(np.max(np.abs(trace.load_error[late, 0]))) / FT,
        "cycle_ms_median": 1e3 * float(np.median(cycles)),
        "cycle_ms_max": 1e3 * float(np.max(cycles)),
    }


def run_study(
    time_steps=PAPER_TIME_STEPS, discretizations=("vi", "euler"), progress: bool = True
) -> list[DtStudyRow]:
    """Every (discretization, dt) point of the study."""
    points = [(d, dt) for dt in time_steps for d in discretizations]
    rows = []
    for name, dt in tqdm(points, desc="dt study", disable=not progress):
        rows.append(
            DtStudyRow(
                discretization=name,
                dt=dt,
                knots=round(12.0 / dt),
                prediction_error=prediction_error(name, dt),
                **closed_loop(name, dt),
            )
        )
    return rows


def format_table(rows: list[DtStudyRow]) -> str:
    lines = [
        "| discretization | dt [s] | N | prediction error [m] | closed-loop cost | "
        "peak [ft] | 25-35 s after kick [ft] | cycle median / max [ms] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.discretization} | {r.dt:g} | {r.knots} | {r.prediction_error:.3f} | "
            f"{r.closed_loop_cost:.0f} | {r.peak_excursion_ft:.2f} | {r.late_swing_ft:.3f} | "
            f"{r.cycle_ms_median:.2f} / {r.cycle_ms_max:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="slung-dt-study", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    parser.add_argument(
        "--dt",
        type=float,
        nargs="+",
        default=list(PAPER_TIME_STEPS),
        help="knot spacings [s] (default 0.05 0.1 0.2 0.3)",
    )
    args = parser.parse_args(argv)
    for dt in args.dt:
        if not 0.001 <= dt <= 1.0 or abs(dt / PLANT_DT - round(dt / PLANT_DT)) > 1e-9:
            parser.error(f"--dt: each step must be a multiple of 1 ms in [0.001, 1], got {dt}")
    rows = run_study(args.dt)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "dt_study.json").write_text(json.dumps([asdict(r) for r in rows], indent=1))
    plot_model_dt_study([asdict(r) for r in rows], args.out / "dt_study.png")
    print(format_table(rows))
    print(f"wrote {args.out / 'dt_study.png'} and {args.out / 'dt_study.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
