"""Benchmark of the discretizations of the slung model: the VI against Euler, side by side.

Times what the DDP calls per plan (paper horizon N = 120 knots): the whole-horizon rollout
and linearization, the single-point public calls, and the generic Newton path of the VI as a
reference for the compiled closed form. Cases run interleaved in one process (round robin,
so machine load hits all alike); each figure is the median over repeats. Speed is reported,
never asserted.

    slung-bench-integrators --repeats 30
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from planners.euler import EulerDiscretization
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI

HORIZON_KNOTS = 120  # N, the paper's 12 s horizon at dt = 0.1 s (Sec. 6.1)
GUIDANCE_DT = 0.1  # [s], Sec. 6.1


@dataclass(frozen=True)
class BenchRow:
    """One measured case: `units` operations per call, median seconds per call."""

    case: str
    model: str
    units: int
    seconds_per_call: float

    @property
    def rate(self) -> float:
        """Operations (steps or linearizations) per second."""
        return self.units / self.seconds_per_call


def _cases(rng: np.random.Generator) -> list[tuple[str, str, int, Callable[[], object]]]:
    """A swinging load under random forces around the trim, for each model and call."""
    system = SlungLoadPointMass()
    q = system.hanging_configuration([0.0, 0.0, -30.0])
    q[3:5] += [2.0, -1.0]
    qdot = np.array([1.0, 0.0, 0.0, -0.5, 0.5, 0.0])
    us = system.trim_force + rng.normal(0.0, 30.0, (HORIZON_KNOTS, 3))
    models = {
        "VI closed form": MidpointVI(system, GUIDANCE_DT),
        "VI Newton": MidpointVI(system, GUIDANCE_DT, solver="newton"),
        "Euler": EulerDiscretization(system, GUIDANCE_DT),
    }
    cases = []
    for name, model in models.items():
        x0 = np.concatenate(model.initial_state(q, qdot, system.trim_force))
        xs = model.rollout(x0, us)
        u0 = us[0]  # the same input for every model
        q, s = xs[0, :6], xs[0, 6:]
        cases += [
            ("rollout N=120", name, HORIZON_KNOTS, lambda m=model, x=x0: m.rollout(x, us)),
            (
                "linearize_trajectory N=120",
                name,
                HORIZON_KNOTS,
                lambda m=model, x=xs: m.linearize_trajectory(x, us),
            ),
            ("step (one call)", name, 1, lambda m=model, q=q, s=s, u=u0: m.step(q, s, u)),
            ("linearize (one call)", name, 1, lambda m=model, q=q, s=s, u=u0: m.linearize(q, s, u)),
        ]
    return cases


def integrator_benchmark(
    repeats: int = 30, min_time: float = 0.02, seed: int = 0, progress: bool = True
) -> list[BenchRow]:
    """Measure every case; returns one BenchRow per (case, model)."""
    cases = _cases(np.random.default_rng(seed))
    inner = []
    for _, _, _, fn in cases:  # warm up (compiles) and size each sample to ~min_time
        fn()
        t0 = time.perf_counter()
        fn()
        inner.append(max(1, int(min_time / max(time.perf_counter() - t0, 1e-9))))
    samples: list[list[float]] = [[] for _ in cases]
    for _ in tqdm(range(repeats), desc="integrator benchmark", disable=not progress):
        for i, (_, _, _, fn) in enumerate(cases):
            t0 = time.perf_counter()
            for _ in range(inner[i]):
                fn()
            samples[i].append((time.perf_counter() - t0) / inner[i])
    return [
        BenchRow(case, model, units, float(np.median(samples[i])))
        for i, (case, model, units, _) in enumerate(cases)
    ]


def format_table(rows: list[BenchRow]) -> str:
    """Markdown table with the rate of each model and its ratio to Euler's on the same case."""
    euler = {r.case: r for r in rows if r.model == "Euler"}
    lines = [
        "| case | model | per call [us] | per knot [us] | rate [1/s] | time / Euler's |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio = r.seconds_per_call / euler[r.case].seconds_per_call
        lines.append(
            f"| {r.case} | {r.model} | {1e6 * r.seconds_per_call:.2f} | "
            f"{1e6 * r.seconds_per_call / r.units:.3f} | {r.rate:,.0f} | {ratio:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="slung-bench-integrators", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--repeats", type=int, default=30, help="samples per case (median)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: must be >= 1, got {args.repeats}")
    print(format_table(integrator_benchmark(repeats=args.repeats)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
