"""Environment benchmark: steps per second per observation mode, and memory.

A random controller (commands scattered about the current position, so the vehicle stays in
the air) drives each mode for `steps` steps on one core; figures are medians over repeats,
modes interleaved. Memory: the resident-set growth of the process for one more env, and over
a long episode (the pipeline's history is bounded, nothing grows with the episode).
`env_table` is the `env` entry point of `slung_env.benchmarks` (speed only).
"""

from __future__ import annotations

import gc
import os
import time
import tracemalloc
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from slung_env.env import SlungLoadEnv
from slung_env.evaluation.benchmarks import BenchmarkTable
from slung_env.sensing.camera import CameraParams

STEPS, REPEATS = 300, 5  # steps per run, runs per mode (median): full
QUICK_STEPS, QUICK_REPEATS = 50, 3  # the same for quick=True


@dataclass(frozen=True)
class EnvBenchRow:
    """One observation mode: steps per wall second, and the env's step period [s]."""

    mode: str
    camera_scale: int
    steps_per_second: float
    step_period: float

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.steps_per_second * self.step_period


def resident_megabytes() -> float:
    """The process's resident set size [MB] (Linux /proc)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def random_steps(env: SlungLoadEnv, steps: int, rng: np.random.Generator) -> float:
    """Wall seconds for `steps` random-command steps (resetting when an episode ends)."""
    obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    t0 = time.perf_counter()
    for _ in range(steps):
        action = np.concatenate(
            [
                obs["vehicle_position"] + rng.normal(0, 1.0, 3),
                rng.normal(0, 0.5, 3),
                rng.normal(0, 0.3, 3),
            ]
        )
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    return time.perf_counter() - t0


def env_benchmark(
    steps: int = STEPS, repeats: int = REPEATS, progress: bool = True
) -> list[EnvBenchRow]:
    """Steps/s of the true, synthetic and camera (full size and 1/2) modes."""
    cases = [("true", 1), ("synthetic", 1), ("camera", 1), ("camera", 2)]
    envs = {c: SlungLoadEnv("circle", observation_mode=c[0], camera_scale=c[1]) for c in cases}
    rng = np.random.default_rng(0)
    for env in envs.values():  # compile, warm up
        random_steps(env, 5, rng)
    walls: dict = {c: [] for c in cases}
    for _ in tqdm(range(repeats), desc="env benchmark", disable=not progress):
        for c, env in envs.items():
            walls[c].append(random_steps(env, steps, rng))
    return [
        EnvBenchRow(m, s, steps / float(np.median(walls[(m, s)])), envs[(m, s)].dt)
        for m, s in cases
    ]


def memory_figures(
    long_steps: int = 20_000, observation_mode: str = "synthetic", warm_steps: int = 1000
) -> dict[str, float]:
    """MB added by one env of `observation_mode` (after a reset), and the growth over
    `long_steps` steps after `warm_steps` (random commands, resetting at an episode's end).

    Two growths, each over its own `long_steps`: `growth_mb`, the resident set's (everything,
    native allocations included, but it moves in malloc's chunks); then `traced_growth_mb`,
    the change of the Python and numpy memory held from the run's half to its end
    (`tracemalloc`: exact, but blind to native allocations; it slows the run about 15x).
    Both halves hold the current episode's objects (a camera env's renderer is 6 MB), so
    only what accumulates counts.

    A first env of the mode is made and stepped (and kept) before the base is read, so that
    the one-off costs (numba loading its compiled functions, the modules' first allocations)
    are not charged to the env measured. The resident set is the whole process's: run it in
    a fresh process (other objects freed meanwhile would count).
    """
    rng = np.random.default_rng(1)
    warm = SlungLoadEnv("hover", observation_mode=observation_mode)
    random_steps(warm, 5, rng)
    gc.collect()  # earlier garbage freed now, not during the measurement
    base = resident_megabytes()
    env = SlungLoadEnv("hover", observation_mode=observation_mode)
    env.reset(seed=0)
    one_env = resident_megabytes() - base
    random_steps(env, warm_steps, rng)
    gc.collect()
    before = resident_megabytes()
    random_steps(env, long_steps, rng)
    gc.collect()
    growth = resident_megabytes() - before
    tracemalloc.start()  # after the resident set's window: its own records take memory
    try:
        random_steps(env, long_steps // 2, rng)  # resets made the current episode's objects
        gc.collect()
        halfway, _ = tracemalloc.get_traced_memory()
        random_steps(env, long_steps - long_steps // 2, rng)
        gc.collect()
        traced = tracemalloc.get_traced_memory()[0] - halfway
    finally:
        tracemalloc.stop()
    del warm
    return {
        "one_env_mb": one_env,
        "growth_mb": growth,
        "traced_growth_mb": traced / 1e6,
        "steps": float(long_steps),
    }


def env_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Steps/s, real-time factor and speed over the true mode's, per mode (entry point)."""
    steps, repeats = (QUICK_STEPS, QUICK_REPEATS) if quick else (STEPS, REPEATS)
    rows = env_benchmark(steps=steps, repeats=repeats, progress=progress)
    (base,) = [r.steps_per_second for r in rows if r.mode == "true"]
    camera = CameraParams()  # the env's default camera, rendered at 1/camera_scale
    cells = [
        (
            r.mode,
            f"{camera.width // r.camera_scale} x {camera.height // r.camera_scale}"
            if r.mode == "camera"
            else "-",
            f"{r.steps_per_second:.0f}",
            f"{r.real_time_factor:.0f}x",
            f"{r.steps_per_second / base:.2f}",
        )
        for r in rows
    ]
    return BenchmarkTable(
        name="env",
        title="Environment: steps per second per observation mode (circle maneuver)",
        columns=("observation mode", "image", "steps/s", "real-time factor", "speed / true's"),
        rows=tuple(cells),
        notes=f"Random commands, {steps} steps per run, median of {repeats} runs, modes "
        f"interleaved, one core; a step is one guidance period ({rows[0].step_period:g} s).",
    )
