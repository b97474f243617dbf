"""Environment benchmark: steps per second per observation mode, and memory.

A random controller (commands scattered about the current position, so the vehicle stays in
the air) drives each mode for `steps` steps on one core; figures are medians over repeats,
modes interleaved. Memory: the resident-set growth of the process for one more env, and over
a long episode (the pipeline's history is bounded, nothing grows with the episode).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from slung_env.env import SlungLoadEnv


@dataclass(frozen=True)
class EnvBenchRow:
    mode: str
    camera_scale: int
    steps_per_second: float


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


def env_benchmark(steps: int = 300, repeats: int = 3, progress: bool = True) -> list[EnvBenchRow]:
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
    return [EnvBenchRow(m, s, steps / float(np.median(walls[(m, s)]))) for m, s in cases]


def memory_figures(long_steps: int = 20_000) -> dict[str, float]:
    """MB added by one env (after a reset), and the growth over `long_steps` steps."""
    base = resident_megabytes()
    env = SlungLoadEnv("hover", observation_mode="synthetic")
    env.reset(seed=0)
    one_env = resident_megabytes() - base
    rng = np.random.default_rng(1)
    random_steps(env, 1000, rng)
    before = resident_megabytes()
    random_steps(env, long_steps, rng)
    return {
        "one_env_mb": one_env,
        "growth_mb": resident_megabytes() - before,
        "steps": float(long_steps),
    }


def format_env_table(rows: list[EnvBenchRow]) -> str:
    lines = ["| observation mode | image | steps/s | real-time factor |", "|---|---|---:|---:|"]
    for r in rows:
        image = (
            f"{1360 // r.camera_scale} x {1024 // r.camera_scale}" if r.mode == "camera" else "-"
        )
        lines.append(
            f"| {r.mode} | {image} | {r.steps_per_second:.0f} | {r.steps_per_second * 0.1:.0f}x |"
        )
    return "\n".join(lines)
