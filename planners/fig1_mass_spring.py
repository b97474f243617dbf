"""The paper's Fig. 1: mass-spring propagated by the variational integrator and by Euler.

Mass-spring of Sec. 2.3 (m = 1 kg, k = 5 N/m) from q(0) = 0, qdot(0) = 1 m/s, at
dt = 0.005 s and dt = 0.05 s, against the analytic solution sin(sqrt(5) t) / sqrt(5).
Solid: VI; dotted: Euler; dashed: analytic (the paper's line styles). Prints the maximum
error of each method and writes the figure as a PNG (drawn by
`slung_env.evaluation.figures.mass_spring`).

    slung-fig1 --out results
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planners.euler import EulerDiscretization
from planners.systems import MassSpring
from planners.variational import MidpointVI
from slung_env.evaluation.figures import plot_mass_spring

PAPER_TIME_STEPS = (0.005, 0.05)  # [s], Fig. 1 (a) and (b)


@dataclass(frozen=True)
class Fig1Run:
    """One panel of Fig. 1. t, q_vi, q_euler, q_exact : (N+1,) [s], [m]."""

    dt: float
    t: np.ndarray
    q_vi: np.ndarray
    q_euler: np.ndarray
    q_exact: np.ndarray

    @property
    def max_error_vi(self) -> float:
        return float(np.max(np.abs(self.q_vi - self.q_exact)))

    @property
    def max_error_euler(self) -> float:
        return float(np.max(np.abs(self.q_euler - self.q_exact)))


def simulate(dt: float, t_end: float, system: MassSpring | None = None) -> Fig1Run:
    """Propagate the free mass-spring from q = 0, qdot = 1 with both discretizations."""
    system = system or MassSpring()
    n = round(t_end / dt)
    t = dt * np.arange(n + 1)
    us = np.zeros((n, 1))
    q0, v0 = np.zeros(1), np.ones(1)
    vi = MidpointVI(system, dt)
    euler = EulerDiscretization(system, dt)
    xs_vi = vi.rollout(np.concatenate(vi.initial_state(q0, v0)), us)
    xs_eu = euler.rollout(np.concatenate(euler.initial_state(q0, v0)), us)
    q_exact, _ = system.analytic_solution(t, 0.0, 1.0)
    return Fig1Run(dt, t, xs_vi[:, 0], xs_eu[:, 0], q_exact)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="slung-fig1", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    parser.add_argument("--t-end", type=float, default=10.0, help="duration [s] (default 10)")
    parser.add_argument(
        "--dt",
        type=float,
        nargs="+",
        default=list(PAPER_TIME_STEPS),
        help="time steps [s] (default: the paper's 0.005 0.05)",
    )
    args = parser.parse_args(argv)
    if not args.t_end > 0:
        parser.error(f"--t-end: must be > 0, got {args.t_end}")
    for dt in args.dt:
        if not 0 < dt <= args.t_end:
            parser.error(f"--dt: each step must lie in (0, t_end], got {dt}")
    runs = [simulate(dt, args.t_end) for dt in args.dt]
    path = args.out / "fig1_mass_spring.png"
    plot_mass_spring(runs, path)
    print(f"{'dt [s]':>8}  {'max |q - q_exact| VI [m]':>26}  {'Euler [m]':>12}")
    for run in runs:
        print(f"{run.dt:8g}  {run.max_error_vi:26.3e}  {run.max_error_euler:12.3e}")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
