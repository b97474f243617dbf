"""Training benchmark: `slung-train`'s steps per second, native batch against single envs.

The same PPO (the CLI's defaults: 128 x 128 network, 10 epochs, batch 256) learns for `steps`
environment steps on the default maneuver mix with domain randomization, once on the native
batch (`vector_backend="native"`, N envs in one compiled call) and once on a SyncVectorEnv of
single envs (`vector_backend="sync"`, the single-env path), each with the same rollout size
(N x n_steps = ROLLOUT), so the learning per step is the same and the difference is the env.
Evaluation and checkpoints are pushed beyond the run. Side by side in one process, medians
over repeats. `training_table` is the `training` entry point of `slung_env.benchmarks`.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from agents.train import TrainConfig, train
from slung_env.evaluation.bench import BenchmarkTable

ROLLOUT = 2048  # env steps per PPO update, every case
CASES = (("native", 64), ("native", 16), ("sync", 2))  # (backend, envs); the last: baseline
STEPS, REPEATS = 100_000, 1  # per run, runs per case: full
QUICK_STEPS, QUICK_REPEATS = ROLLOUT, 1  # the same for quick=True: one update


def training_seconds(backend: str, num_envs: int, steps: int) -> float:
    """Wall seconds of a fresh `train` run of `steps` steps (set-up excluded)."""
    config = TrainConfig(
        num_envs=num_envs,
        vector_backend=backend,
        timesteps=steps,
        n_steps=ROLLOUT // num_envs,
        eval_every=10 * steps,
        checkpoint_every=10 * steps,
        eval_episodes=1,
        batch_size=256,  # the minibatch and epochs this benchmark has always measured
        n_epochs=10,
    )
    with tempfile.TemporaryDirectory() as run:
        t0 = time.perf_counter()
        train(config, Path(run), progress=False, evaluations_on=False)
        return time.perf_counter() - t0


def training_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """slung-train steps/s per backend, and the ratio to the single-env path (entry point)."""
    steps, repeats = (QUICK_STEPS, QUICK_REPEATS) if quick else (STEPS, REPEATS)
    if not quick:
        training_seconds("native", 16, ROLLOUT)  # compile and warm up
    walls: dict[tuple[str, int], list[float]] = {case: [] for case in CASES}
    for _ in tqdm(range(repeats), desc="training benchmark", disable=not progress):
        for case in CASES:
            walls[case].append(training_seconds(*case, steps))
    rate = {case: steps / float(np.median(w)) for case, w in walls.items()}
    base = rate[CASES[-1]]
    rows = tuple(
        (backend, str(n), f"{rate[(backend, n)]:,.0f}", f"{rate[(backend, n)] / base:.2f}",
         f"{1e7 / rate[(backend, n)] / 60:.0f}")
        for backend, n in CASES
    )  # fmt: skip
    return BenchmarkTable(
        name="training",
        title="slung-train: PPO steps per second including learning, native batch vs single envs",
        columns=("backend", "envs", "steps/s", "speed / sync's", "10M steps [min]"),
        rows=rows,
        notes=f"{steps:,} steps per run, median of {repeats}, rollout {ROLLOUT} steps per "
        "update in every case, synthetic sensing, maneuver mix, domain randomization.",
    )
