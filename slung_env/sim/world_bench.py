"""World benchmark: real-time factor and accuracy against the line's integrator and segments.

For each case (line integrator, segment count, physics step) the world flies the hover
maneuver's 10 ft/s kick under the reference controller (commands at the guidance period,
0.1 s) for `duration` simulated seconds. Reported: the real-time factor (simulated seconds per
wall-clock second, median of repeats, one core) of `World.step` and of its compiled kernel
alone (`_advance_ticks` on the same world, without the Python around each guidance step: what
a batched env pays), the load-position deviation from a finely discretized explicit line (the
accuracy the case costs), and the speed relative to the 5-segment explicit line (the reference
integrator). Measured side by side in one process, round robin; speed is reported, never
asserted. `world_table` is the `world` entry point of `slung_env.benchmarks`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from slung_env import GUIDANCE_PERIOD
from slung_env.evaluation.benchmarks import BenchmarkTable
from slung_env.maneuvers import Task, make_maneuver
from slung_env.sim.cable import CableParams
from slung_env.sim.world import World, WorldParams, _advance_ticks
from slung_env.units import FT

REFERENCE_SEGMENTS = 40  # the "fine" explicit line the others are compared with
DURATION, REPEATS = 20.0, 5  # [s] simulated per run, runs per case (median): full
QUICK_DURATION, QUICK_REPEATS = 5.0, 3  # the same for quick=True
BASELINE = ("explicit", 5, None)  # the ratio column's 1.00: today's reference line
# (integrator, segments, implicit_time_step [s] or None for WorldParams' default)
CASES = (
    ("explicit", 2, None),
    BASELINE,
    ("explicit", 10, None),
    ("explicit", 20, None),
    ("implicit", 5, 0.0025),
    ("implicit", 5, None),
    ("implicit", 5, 0.01),
    ("implicit", 10, None),
    ("implicit", 20, None),
)


@dataclass(frozen=True)
class WorldBenchRow:
    """One case: physics step [s], real-time factors (world, kernel), deviation [m]."""

    integrator: str
    segments: int
    physics_dt: float
    real_time_factor: float
    kernel_real_time_factor: float
    max_deviation: float


def case_params(
    segments: int, integrator: str = "explicit", implicit_time_step: float | None = None
) -> WorldParams:
    """The world of one case: the default one with this line."""
    changes = {"line_integrator": integrator}
    if implicit_time_step is not None:
        changes["implicit_time_step"] = implicit_time_step
    return WorldParams(cable=dataclasses.replace(CableParams(), segments=segments), **changes)


def kicked_world(params: WorldParams) -> tuple[World, np.ndarray]:
    """The hover with the load kicked to 10 ft/s, and the reference follower's command (9,)."""
    world = World(params)
    task = Task.from_maneuver(make_maneuver("hover"))
    world.reset(task.load_reference(0.0).position)
    world.set_load_velocity([10.0 * FT, 0.0, 0.0])
    ref = task.vehicle_reference(0.0)
    return world, np.concatenate([ref.position, ref.velocity, ref.acceleration])


def fly_kick(
    segments: int,
    duration: float,
    integrator: str = "explicit",
    implicit_time_step: float | None = None,
) -> tuple[np.ndarray, float, float]:
    """Load positions (K, 3) [m] of the kicked hover, one per guidance period, the wall time
    [s] and the physics step [s]."""
    world, command = kicked_world(case_params(segments, integrator, implicit_time_step))
    positions = []
    t0 = time.perf_counter()
    for _ in range(round(duration / GUIDANCE_PERIOD)):
        positions.append(world.step(command, GUIDANCE_PERIOD).load_position)
    return np.array(positions), time.perf_counter() - t0, world.physics_dt


def fly_kick_kernel(
    segments: int,
    duration: float,
    integrator: str = "explicit",
    implicit_time_step: float | None = None,
) -> float:
    """Wall time [s] of the same flight through `_advance_ticks` alone (no wind, a constant
    command: the world's own arrays, one call per guidance period)."""
    world, command = kicked_world(case_params(segments, integrator, implicit_time_step))
    ticks = round(GUIDANCE_PERIOD / world.control_period)
    commands = np.ascontiguousarray(np.tile(command, (ticks, 1)))
    winds = np.zeros((ticks, 3))
    arguments = world._kernel_arguments(commands, winds, np.empty((ticks, 3)), np.empty((ticks, 4)))
    t0 = time.perf_counter()
    for _ in range(round(duration / GUIDANCE_PERIOD)):
        status, _tick = _advance_ticks(*arguments)
        if status:
            raise RuntimeError(f"the kernel failed: part {status - 1}")
    return time.perf_counter() - t0


def world_benchmark(
    cases=CASES,
    duration: float = DURATION,
    repeats: int = REPEATS,
    progress: bool = True,
) -> list[WorldBenchRow]:
    """Real-time factors and the deviation from a 40-segment explicit line per case."""
    for integrator in ("explicit", "implicit"):  # compile
        fly_kick(2, 0.2, integrator)
        fly_kick_kernel(2, 0.2, integrator)
    reference, _, _ = fly_kick(REFERENCE_SEGMENTS, duration)
    walls: dict[tuple, list[float]] = {case: [] for case in cases}
    kernel_walls: dict[tuple, list[float]] = {case: [] for case in cases}
    results = {}
    for _ in tqdm(range(repeats), desc="world benchmark", disable=not progress):
        for case in cases:
            integrator, segments, step = case
            positions, wall, dt = fly_kick(segments, duration, integrator, step)
            walls[case].append(wall)
            kernel_walls[case].append(fly_kick_kernel(segments, duration, integrator, step))
            results[case] = (positions, dt)
    rows = []
    for case in cases:
        positions, dt = results[case]
        deviation = float(np.max(np.linalg.norm(positions - reference, axis=1)))
        rows.append(
            WorldBenchRow(
                case[0],
                case[1],
                dt,
                duration / float(np.median(walls[case])),
                duration / float(np.median(kernel_walls[case])),
                deviation,
            )
        )
    return rows


def world_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Real-time factors, deviation from 40 segments, speed over the 5-segment explicit line's
    (entry point)."""
    duration, repeats = (QUICK_DURATION, QUICK_REPEATS) if quick else (DURATION, REPEATS)
    rows = world_benchmark(duration=duration, repeats=repeats, progress=progress)
    base = rows[CASES.index(BASELINE)].real_time_factor
    kernel_base = rows[CASES.index(BASELINE)].kernel_real_time_factor
    segments = BASELINE[1]
    default = (WorldParams().line_integrator, CableParams().segments, None)
    cells = [
        (
            r.integrator + (" (default)" if case == default else ""),
            str(r.segments),
            f"{1e3 * r.physics_dt:.3f}",
            f"{r.real_time_factor:.0f}x",
            f"{r.kernel_real_time_factor:.0f}x",
            f"{r.max_deviation:.4f}",
            f"{r.real_time_factor / base:.2f}",
            f"{r.kernel_real_time_factor / kernel_base:.2f}",
        )
        for r, case in zip(rows, CASES, strict=True)
    ]
    return BenchmarkTable(
        name="world",
        title="World: real-time factor and accuracy against the line's integrator and segments",
        columns=(
            "line integrator",
            "segments",
            "physics step [ms]",
            "real-time factor",
            "kernel real-time factor",
            f"max deviation from {REFERENCE_SEGMENTS} explicit segments [m]",
            f"speed / {segments} segments'",
            f"kernel speed / {segments} segments'",
        ),
        rows=tuple(cells),
        notes=f"Hover with a 10 ft/s load kick under the reference controller, {duration:g} s "
        f"simulated per run, median of {repeats} runs, one core. The speed ratio is to the "
        f"{segments}-segment explicit line (the reference integrator); the kernel column is "
        "`_advance_ticks` alone, without the Python around each guidance step (what a batched "
        "env pays).",
    )
