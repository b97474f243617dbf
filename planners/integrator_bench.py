"""The integrator benchmark (`slung-eval bench integrators`), and the round-robin timer.

What the DDP calls per plan on the slung model (N = 120 knots): the whole-horizon rollout and
linearization, the single-point public calls, and the generic Newton path of the VI as a
reference for the compiled closed form, VI against Euler.

Cases run interleaved (round robin, so machine load hits all alike); each figure is the median
over repeats (`measure`, which `planners.guidance_bench` uses too). Speed is reported, never
asserted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from planners.euler import EulerDiscretization
from planners.systems import SlungLoadPointMass
from planners.variational import MidpointVI
from slung_env.evaluation.benchmarks import BenchmarkTable

HORIZON_KNOTS = 120  # N, the paper's 12 s horizon at dt = 0.1 s (Sec. 6.1)
GUIDANCE_DT = 0.1  # [s], Sec. 6.1
REPEATS, QUICK_REPEATS = 20, 5  # samples per case (the median is reported): full, --quick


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
