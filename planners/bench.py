"""Benchmarks, each measured side by side in one process and reported as ratios.

`integrators`: what the DDP calls per plan on the slung model (N = 120 knots): the whole-
horizon rollout and linearization, the single-point public calls, and the generic Newton path
of the VI as a reference for the compiled closed form, VI against Euler.

`guidance`: one guidance cycle (N = 120, dt = 0.1 s, up to 5 DDP iterations with the Armijo
search) for VI-DDP and Euler-DDP, and crocoddyl's FDDP on the equivalent problem when the
optional `bench` extra is installed.

`world` (slung_env.sim.bench), `detector` (slung_env.sensing.bench) and `env`
(slung_env.env_bench) are the others that `slung-bench` runs.

Cases run interleaved (round robin, so machine load hits all alike); each figure is the median
over repeats. Speed is reported, never asserted. Each benchmark is an entry point of the
`slung_env.benchmarks` group returning a BenchmarkTable (slung_env.evaluation.bench), run here
and by `slung-eval bench`:

    slung-bench integrators
    slung-bench all --quick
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
from slung_env.evaluation.bench import BenchmarkTable, run_benchmarks

HORIZON_KNOTS = 120  # N, the paper's 12 s horizon at dt = 0.1 s (Sec. 6.1)
GUIDANCE_DT = 0.1  # [s], Sec. 6.1
REPEATS, QUICK_REPEATS = 20, 5  # samples per case (the median is reported): full, --quick
BENCHMARKS = ("integrators", "guidance", "world", "detector", "env")  # slung-bench's order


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
    repeats: int = REPEATS, seed: int = 0, progress: bool = True
) -> list[BenchRow]:
    """The integrator cases; one BenchRow per (case, model)."""
    return measure(_cases(np.random.default_rng(seed)), repeats, progress=progress)


def measure(
    cases: list[tuple[str, str, int, Callable[[], object]]],
    repeats: int,
    min_time: float = 0.02,
    progress: bool = True,
) -> list[BenchRow]:
    """Median seconds per call of each (case, model, units, fn), run round robin."""
    inner = []
    for _, _, _, fn in cases:  # warm up (compiles) and size each sample to ~min_time
        fn()
        t0 = time.perf_counter()
        fn()
        inner.append(max(1, int(min_time / max(time.perf_counter() - t0, 1e-9))))
    samples: list[list[float]] = [[] for _ in cases]
    for _ in tqdm(range(repeats), desc="benchmark", disable=not progress):
        for i, (_, _, _, fn) in enumerate(cases):
            t0 = time.perf_counter()
            for _ in range(inner[i]):
                fn()
            samples[i].append((time.perf_counter() - t0) / inner[i])
    return [
        BenchRow(case, model, units, float(np.median(samples[i])))
        for i, (case, model, units, _) in enumerate(cases)
    ]


def integrator_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """The integrator cases with each model's time per call over Euler's (the entry point)."""
    repeats = QUICK_REPEATS if quick else REPEATS
    rows = integrator_benchmark(repeats=repeats, progress=progress)
    baseline = "Euler"
    base = {r.case: r.seconds_per_call for r in rows if r.model == baseline}
    cells = [
        (
            r.case,
            r.model,
            f"{1e6 * r.seconds_per_call:.2f}",
            f"{1e6 * r.seconds_per_call / r.units:.3f}",
            f"{r.rate:,.0f}",
            f"{r.seconds_per_call / base[r.case]:.2f}",
        )
        for r in rows
    ]
    return BenchmarkTable(
        name="integrators",
        title=f"Integrators: the DDP's calls on the slung model (N = {HORIZON_KNOTS}, "
        f"dt = {GUIDANCE_DT} s), VI against Euler",
        columns=(
            "case",
            "model",
            "per call [us]",
            "per unit [us]",
            "rate [1/s]",
            f"time / {baseline}'s",
        ),
        rows=tuple(cells),
        notes=f"Median of {repeats} repeats, cases interleaved.",
    )


def _guidance_cases(exact_iterations: bool):
    """One cycle from a load kicked to 10 ft/s, cold started from the trim (N = 120)."""
    from planners.cost import TrackingCost, TrackingWeights
    from planners.ddp import DDP, DDPSettings
    from slung_env.units import FT

    system = SlungLoadPointMass()
    trim = system.trim_force
    q = system.hanging_configuration([0.0, 0.0, -34.0])
    v = np.array([0.0, 0.0, 0.0, 10.0 * FT, 0.0, 0.0])
    q_ref, v_ref = np.tile(q, (HORIZON_KNOTS + 1, 1)), np.zeros((HORIZON_KNOTS + 1, 6))
    us0 = np.tile(trim, (HORIZON_KNOTS, 1))
    settings = DDPSettings(min_expected_decrease=0.0 if exact_iterations else 1e-6)
    label = "cycle, 5 iterations" if exact_iterations else "cycle, paper stop rule"
    cases = []
    for name, model in (
        ("VI-DDP", MidpointVI(system, GUIDANCE_DT)),
        ("Euler-DDP", EulerDiscretization(system, GUIDANCE_DT)),
    ):
        x0 = np.concatenate(model.initial_state(q, v, trim))
        ddp = DDP(model, TrackingCost(model, TrackingWeights.paper(), q_ref, v_ref, trim), settings)
        cases.append((label, name, 1, lambda d=ddp, x=x0: d.solve(x, us0)))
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
                lambda: croc.solve_fddp(problem, max_iterations=5, us_init=us0),
            )
        )
    return cases


def guidance_benchmark(repeats: int = REPEATS, progress: bool = True) -> list[BenchRow]:
    """One guidance cycle per model; see the module docstring."""
    cases = _guidance_cases(True) + _guidance_cases(False)
    return measure(cases, repeats, min_time=0.0, progress=progress)


def guidance_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Cycle times, their share of the 0.1 s period, over VI-DDP's and crocoddyl's (entry point).

    crocoddyl is optional (the `bench` extra): without it its rows are missing, its ratio column
    reads "-" and the notes say so. It runs the 5-iteration case only.
    """
    repeats = QUICK_REPEATS if quick else REPEATS
    rows = guidance_benchmark(repeats=repeats, progress=progress)
    croc = {r.case: r.seconds_per_call for r in rows if r.model.startswith("crocoddyl")}
    ours = {r.case: r.seconds_per_call for r in rows if r.model == "VI-DDP"}

    def ratio(r: BenchRow, base: dict[str, float]) -> str:
        return f"{r.seconds_per_call / base[r.case]:.2f}" if r.case in base else "-"

    cells = [
        (
            r.case,
            r.model,
            f"{1e3 * r.seconds_per_call:.3f}",
            f"{100 * r.seconds_per_call / GUIDANCE_DT:.2f}%",
            ratio(r, ours),
            ratio(r, croc),
        )
        for r in rows
    ]
    notes = f"Median of {repeats} repeats, cases interleaved."
    if not croc:
        notes += " crocoddyl not installed (pip install -e '.[bench]'): its rows are missing."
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
        ),
        rows=tuple(cells),
        notes=notes,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="slung-bench", description=__doc__.splitlines()[0])
    parser.add_argument(
        "which",
        nargs="?",
        choices=(*BENCHMARKS, "all"),
        default="all",
        help="which benchmark (default: all)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="a few repeats and short runs (seconds each)"
    )
    args = parser.parse_args(argv)
    names = BENCHMARKS if args.which == "all" else (args.which,)
    for i, name in enumerate(names):  # one at a time, each printed when it is done
        (table,) = run_benchmarks([name], quick=args.quick, progress=True)
        print(("\n" if i else "") + table.to_markdown(), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
