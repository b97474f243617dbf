"""Training benchmark: `slung-train`'s steps per second, native batch against single envs.

Two groups of cases, each measured against a SyncVectorEnv of single envs (`vector_backend=
"sync"`, the single-env path) with the same learning, so that the ratio is the env's:
- "fixed": every case learns the same per step (rollout of 2048 steps per update, 10 epochs of
  minibatches of 256, the settings this benchmark has always measured), native at N = 64 and
  16 against sync at N = 2;
- "defaults": `slung-train`'s own defaults (`TrainConfig()`: 64 envs x 256 steps per update,
  5 epochs of minibatches of 4096), native against sync at N = 2 with the same rollout size.
Every run learns on the default maneuver mix with domain randomization; evaluation and
checkpoints are pushed beyond the run. Side by side in one process, medians over repeats.
`training_table` is the `training` entry point of `slung_env.benchmarks`.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from agents.train import TrainConfig, train
from slung_env.evaluation.benchmarks import BenchmarkTable

FIXED_ROLLOUT = 2048  # env steps per PPO update in the "fixed" group
LEARNING = {
    "fixed": dict(batch_size=256, n_epochs=10),
    "defaults": {},  # TrainConfig's own
}
CASES = (  # (learning, backend, envs); the last of each group is its baseline
    ("fixed", "native", 64),
    ("fixed", "native", 16),
    ("fixed", "sync", 2),
    ("defaults", "native", 64),
    ("defaults", "sync", 2),
)
COLUMNS = ("learning", "backend", "envs", "rollout", "epochs x minibatch", "steps/s",
           "speed / sync's", "10M steps [min]")  # fmt: skip
STEPS, REPEATS = 100_000, 1  # per run (at least one update), runs per case: full
QUICK_STEPS, QUICK_REPEATS = 0, 1  # quick=True: one update per case


def case_config(
    learning: str, backend: str, num_envs: int, steps: int, quick: bool = False
) -> TrainConfig:
    """The `TrainConfig` of one case: `steps` rounded up to whole updates (at least one).

    quick: a smoke run, every case with the fixed group's small rollout (the single-env path
    would take half a minute for one update of the defaults' 16,384 steps).
    """
    defaults = TrainConfig()
    rollout = defaults.n_steps * defaults.num_envs
    if learning == "fixed" or quick:
        rollout = FIXED_ROLLOUT
    steps = max(1, -(-steps // rollout)) * rollout  # PPO learns in whole rollouts
    learning_options = {"batch_size": min(defaults.batch_size, rollout)} | LEARNING[learning]
    return replace(
        defaults,
        num_envs=num_envs,
        vector_backend=backend,
        timesteps=steps,
        n_steps=rollout // num_envs,
        eval_every=10 * steps,
        checkpoint_every=10 * steps,
        eval_episodes=1,
        **learning_options,
    )


def training_seconds(config: TrainConfig) -> float:
    """Wall seconds of a fresh `train` run of `config` (set-up excluded)."""
    with tempfile.TemporaryDirectory() as run:
        t0 = time.perf_counter()
        train(config, Path(run), progress=False, evaluations_on=False)
        return time.perf_counter() - t0


def training_table(quick: bool = False, progress: bool = True) -> BenchmarkTable:
    """slung-train steps/s per case, and the ratio to its group's single-env path (entry point)."""
    steps, repeats = (QUICK_STEPS, QUICK_REPEATS) if quick else (STEPS, REPEATS)
    configs = {case: case_config(*case, steps, quick) for case in CASES}
    if not quick:
        training_seconds(case_config("fixed", "native", 16, 0))  # compile and warm up
    walls: dict[tuple[str, str, int], list[float]] = {case: [] for case in CASES}
    for _ in tqdm(range(repeats), desc="training benchmark", disable=not progress):
        for case in CASES:
            walls[case].append(training_seconds(configs[case]))
    rate = {case: configs[case].timesteps / float(np.median(w)) for case, w in walls.items()}
    base = {case[0]: rate[case] for case in CASES if case[1] == "sync"}
    rows = []
    for case in CASES:
        learning, backend, n = case
        config = configs[case]
        rows.append((
            learning, backend, str(n), str(config.n_steps * n),
            f"{config.n_epochs} x {config.batch_size}", f"{rate[case]:,.0f}",
            f"{rate[case] / base[learning]:.2f}", f"{1e7 / rate[case] / 60:.0f}",
        ))  # fmt: skip
    return BenchmarkTable(
        name="training",
        title="slung-train: PPO steps per second including learning, native batch vs single envs",
        columns=COLUMNS,
        rows=tuple(rows),
        notes=(
            "one update of 2,048 steps per case (quick)"
            if quick
            else f"about {steps:,} steps per run (whole updates)"
        )
        + f", median of {repeats}; "
        "each group against sync with its own learning; synthetic sensing, maneuver mix, "
        "domain randomization.",
    )
