"""World benchmark: real-time factor, and the line's accuracy/speed trade-off in segments.

For each segment count the world flies the hover maneuver's 10 ft/s kick under the reference
controller (commands at the guidance period, 0.1 s) for `duration` simulated seconds. Reported:
the real-time factor (simulated seconds per wall-clock second, median of repeats, one core),
and the load-position deviation from a finely discretized line (the accuracy the segment
count costs), and the speed relative to the default segment count. Measured side by side in
one process; speed is reported, never asserted. `world_table` is the `world` entry point of
`slung_env.benchmarks`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from slung_env.evaluation.bench import BenchmarkTable
from slung_env.maneuvers import Task, make_maneuver
from slung_env.sim.cable import CableParams
from slung_env.sim.world import World, WorldParams
from slung_env.units import FT

GUIDANCE_PERIOD = 0.1  # [s]
REFERENCE_SEGMENTS = 40  # the "fine" line the others are compared with
DURATION, REPEATS = 20.0, 5  # [s] simulated per run, runs per segment count (median): full
QUICK_DURATION, QUICK_REPEATS = 5.0, 3  # the same for quick=True


@dataclass(frozen=True)
class WorldBenchRow:
    """One segment count: physics step [s], real-time factor, deviation [m]."""

    segments: int
    physics_dt: float
    real_time_factor: float
    max_deviation: float


def fly_kick(segments: int, duration: float) -> tuple[np.ndarray, float, float]:
    """Load positions (K, 3) of a kicked hover under the reference controller, wall time."""
    params = WorldParams(cable=dataclasses.replace(CableParams(), segments=segments))
    task = Task.from_maneuver(make_maneuver("hover"))
    world = World(params)
    world.reset(task.load_reference(0.0).position)
    world.set_load_velocity([10.0 * FT, 0.0, 0.0])
    ref = task.vehicle_reference(0.0)
    command = np.concatenate([ref.position, ref.velocity, ref.acceleration])
    positions = []
    t0 = time.perf_counter()
    for _ in range(round(duration / GUIDANCE_PERIOD)):
        positions.append(world.step(command, GUIDANCE_PERIOD).load_position)
    return np.array(positions), time.perf_counter() - t0, world.physics_dt


def world_benchmark(
    segment_counts=(2, 5, 10, 20),
    duration: float = DURATION,
    repeats: int = REPEATS,
    progress: bool = True,
) -> list[WorldBenchRow]:
    """The real-time factor and the deviation from a 40-segment line per segment count."""
    fly_kick(2, 0.2)  # compile
    reference, _, _ = fly_kick(REFERENCE_SEGMENTS, duration)
    walls: dict[int, list[float]] = {n: [] for n in segment_counts}
    results = {}
    for _ in tqdm(range(repeats), desc="world benchmark", disable=not progress):
        for n in segment_counts:
            positions, wall, dt = fly_kick(n, duration)
            walls[n].append(wall)
            results[n] = (positions, dt)
    rows = []
    for n in segment_counts:
        positions, dt = results[n]
        deviation = float(np.max(np.linalg.norm(positions - reference, axis=1)))
        rows.append(WorldBenchRow(n, dt, duration / float(np.median(walls[n])), deviation))
    return rows


def world_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Real-time factor, deviation from 40 segments, speed over the default's (entry point)."""
    duration, repeats = (QUICK_DURATION, QUICK_REPEATS) if quick else (DURATION, REPEATS)
    rows = world_benchmark(duration=duration, repeats=repeats, progress=progress)
    default = CableParams().segments
    (base,) = [r.real_time_factor for r in rows if r.segments == default]
    cells = [
        (
            str(r.segments),
            f"{1e3 * r.physics_dt:.3f}",
            f"{r.real_time_factor:.0f}x",
            f"{r.max_deviation:.4f}",
            f"{r.real_time_factor / base:.2f}",
        )
        for r in rows
    ]
    return BenchmarkTable(
        name="world",
        title="World: real-time factor and accuracy against the cable's segment count",
        columns=(
            "segments",
            "physics step [ms]",
            "real-time factor",
            f"max deviation from {REFERENCE_SEGMENTS} segments [m]",
            f"speed / {default} segments'",
        ),
        rows=tuple(cells),
        notes=f"Hover with a 10 ft/s load kick under the reference controller, {duration:g} s "
        f"simulated per run, median of {repeats} runs, one core; {default} segments is the "
        "default line.",
    )
