"""Batched-env benchmark: `SlungLoadVectorEnv` against the single env, side by side.

Per observation mode ("true", "synthetic"): the single `SlungLoadEnv`'s steps/s, and the
batch's env-steps/s at N = 1, 16, 64, 256 on one core (`num_threads=1`) and at the largest N
on every core; each as a ratio to the single env measured in the same run (medians over
repeats, cases interleaved). Commands are scattered about each vehicle's position so the
vehicles stay in the air, the maneuver mix of `slung-train` (hover, way-point, circle).
Also: the memory per env in the batch (resident-set growth from N = 16 to N = 256 over the
240 envs, in a fresh process), and numba's first-call compile time of the batched step (in a
fresh process with an empty cache, against the same process's second call). `vector_table` is
the `vector` entry point of `slung_env.benchmarks`.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np
from tqdm import tqdm

from slung_env.env import SlungLoadEnv
from slung_env.evaluation.benchmarks import BenchmarkTable
from slung_env.vector_env import SlungLoadVectorEnv

MANEUVERS = ("hover", "waypoint", "circle")
SIZES = (1, 16, 64, 256)
QUICK_SIZES = (1, 16)
STEPS, REPEATS = 200, 5  # batch steps (single-env steps x 4) per run, runs per case: full
QUICK_STEPS, QUICK_REPEATS = 20, 2  # the same for quick=True
SINGLE_FACTOR = 4  # the single env runs SINGLE_FACTOR x steps per run (it is fast per call)


def _commands(position: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Commands (N, 9) scattered about the vehicles' positions (N, 3) [m]."""
    n = position.shape[0]
    noise = rng.normal(0.0, 1.0, (n, 9)) * np.array([1, 1, 1, 0.5, 0.5, 0.5, 0.3, 0.3, 0.3])
    return np.concatenate([position, np.zeros((n, 6))], axis=1) + noise


def single_steps(env: SlungLoadEnv, steps: int, rng: np.random.Generator) -> float:
    """Wall seconds for `steps` steps of one env (resetting at episode ends)."""
    obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    t0 = time.perf_counter()
    for _ in range(steps):
        action = _commands(obs["vehicle_position"][None], rng)[0]
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    return time.perf_counter() - t0


def batch_steps(envs: SlungLoadVectorEnv, steps: int, rng: np.random.Generator) -> float:
    """Wall seconds for `steps` steps of the batch (its autoresets included)."""
    obs, _ = envs.reset(seed=int(rng.integers(1 << 30)))
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, *_ = envs.step(_commands(obs["vehicle_position"], rng))
    return time.perf_counter() - t0


def speed_rows(
    steps: int, repeats: int, progress: bool, sizes: tuple[int, ...] = SIZES
) -> list[tuple[str, str, int, float]]:
    """(mode, case, threads, env-steps/s) for the single env and every batch size."""
    cores = numba.config.NUMBA_NUM_THREADS
    rng = np.random.default_rng(0)
    cases = []
    for mode in ("true", "synthetic"):
        cases.append((mode, "single", 1, SlungLoadEnv(MANEUVERS, observation_mode=mode)))
        for n in sizes:
            cases.append((mode, f"batch N={n}", 1, None, n))
        cases.append((mode, f"batch N={sizes[-1]}", cores, None, sizes[-1]))
    envs = {}
    for mode, _, threads, single, *size in cases:
        if single is None and (mode, size[0], threads) not in envs:
            envs[(mode, size[0], threads)] = SlungLoadVectorEnv(
                size[0], maneuver=MANEUVERS, observation_mode=mode, num_threads=threads
            )
    walls: dict[int, list[float]] = {k: [] for k in range(len(cases))}

    def run(k: int, n_steps: int) -> float:
        mode, _, threads, single, *size = cases[k]
        if single is not None:
            return single_steps(single, SINGLE_FACTOR * n_steps, rng) / SINGLE_FACTOR
        return batch_steps(envs[(mode, size[0], threads)], n_steps, rng) / size[0]

    for k in range(len(cases)):  # compile, warm up
        run(k, 2)
    for _ in tqdm(range(repeats), desc="vector env benchmark", disable=not progress):
        for k in range(len(cases)):
            walls[k].append(run(k, steps))
    return [(c[0], c[1], c[2], steps / float(np.median(walls[k]))) for k, c in enumerate(cases)]


_MEMORY_PROBE = """
import sys, numpy as np
from slung_env.env_bench import resident_megabytes
from slung_env.vector_bench import MANEUVERS, batch_steps
from slung_env.vector_env import SlungLoadVectorEnv
small, large = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(1)
first = SlungLoadVectorEnv(small, maneuver=MANEUVERS, observation_mode="synthetic")
batch_steps(first, 5, rng)
before = resident_megabytes()
second = SlungLoadVectorEnv(large, maneuver=MANEUVERS, observation_mode="synthetic")
batch_steps(second, 5, rng)
print((resident_megabytes() - before) / (large - small))
"""


def memory_per_env(small: int = 16, large: int = 256) -> float:
    """MB of resident memory per env in the batch: the growth from a batch of `small` envs to
    one of `large` more, in a fresh process (so no freed memory of other cases is reused)."""
    out = subprocess.run(
        [sys.executable, "-c", _MEMORY_PROBE, str(small), str(large)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return float(out.stdout.split()[-1])


_COMPILE_PROBE = """
import time, numpy as np
from slung_env.vector_env import SlungLoadVectorEnv
envs = SlungLoadVectorEnv(4, observation_mode="synthetic")
obs, _ = envs.reset(seed=0)
a = np.concatenate([obs["vehicle_position"], np.zeros((4, 6))], axis=1)
t = time.perf_counter(); envs.step(a); first = time.perf_counter() - t
t = time.perf_counter(); envs.step(a); second = time.perf_counter() - t
print(first, second)
"""


def compile_seconds() -> tuple[float, float]:
    """(first step, second step) [s] in a fresh process with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run(
            [sys.executable, "-c", _COMPILE_PROBE], env=env, capture_output=True, text=True,
            check=True,
        )  # fmt: skip
    first, second = (float(v) for v in out.stdout.split())
    return first, second


def vector_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """Env-steps/s of the batch against the single env, per mode and size (entry point)."""
    steps, repeats = (QUICK_STEPS, QUICK_REPEATS) if quick else (STEPS, REPEATS)
    rows = speed_rows(steps, repeats, progress, QUICK_SIZES if quick else SIZES)
    single = {mode: rate for mode, case, _, rate in rows if case == "single"}
    cells = [
        (mode, case, str(threads), f"{rate:,.0f}", f"{rate / single[mode]:.2f}")
        for mode, case, threads, rate in rows
    ]
    memory = memory_per_env(*QUICK_SIZES) if quick else memory_per_env()
    # the cold compile takes minutes: measured by the full run only
    compiled = "not measured (quick)"
    if not quick:
        first, second = compile_seconds()
        compiled = f"{first:.0f} s; the second step: {second * 1e3:.1f} ms"
    return BenchmarkTable(
        name="vector",
        title="Batched env: env-steps per second against the single env (maneuver mix)",
        columns=("observation mode", "env", "threads", "env-steps/s", "speed / single env's"),
        rows=tuple(cells),
        notes=(
            f"Random commands about each vehicle; {steps} batch steps per run, median of "
            f"{repeats} runs, cases interleaved. Memory in the batch: {memory * 1e3:.0f} kB per "
            f"env. numba's cold first step (empty cache, fresh process): {compiled}."
        ),
    )
