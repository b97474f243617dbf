"""slung-tune-ppo: PPO's hyperparameters searched with Optuna on training seeds only.

Each trial trains a fresh `slung-train` run (`agents.train.train`) of `timesteps` steps with
the trial's settings and is scored by the mean eq. 67 cost of its final policy over the run's
maneuvers on the tuning seeds (TUNING_SEED_OFFSET + i: never the held-out seeds of the
evaluation, 1000-1009, nor the training evaluations' 10_000 + i). Lower is better. The trials'
runs are evaluated every `timesteps / 3` steps on the same seeds, and Optuna's median pruner
stops those that trail the median of the trials before them.

The study lives in `out/study.db` (SQLite through Optuna's storage): a study killed and
started again with the same `--out` continues with the trials still to run; a trial that was
running when it was killed is marked failed and run anew. `out/best.json` records the best
trial's settings (atomic write), a JSON file of TrainConfig fields that `slung-train --config`
takes.

    slung-tune-ppo --out runs/tune --trials 12 --timesteps 300000
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from agents.train import TrainConfig, fly_policy, model_policy, train
from slung_env.evaluation.store import atomic_write_text

TUNING_SEED_OFFSET = 20_000  # tuning seeds: not the held-out 1000-1009, not the evals' 10_000
TUNING_EPISODES = 4  # per maneuver
# The search space: (low, high) log-uniform for the learning rate, choices for the rest.
# log_std_init: std 0.05-0.37 of the [-1, 1] action (0.25-1.8 m of offset); 0.37 (the old
# default) moved the damping residual's mean away from the law within 100k steps.
SPACE: dict[str, Any] = {
    "learning_rate": (3e-5, 1e-3),
    "log_std_init": (-3.0, -1.0),
    "n_epochs": (3, 5, 10),
    "batch_size": (2048, 4096, 8192),
    "gamma": (0.98, 0.99, 0.995),
    "net_arch": ((64, 64), (128, 128), (256, 256)),
}


def suggest(trial, base: TrainConfig) -> TrainConfig:
    """The trial's TrainConfig: `base` with the SPACE's settings drawn by Optuna."""
    low, high = SPACE["learning_rate"]
    arch = trial.suggest_categorical("net_arch", [str(list(a)) for a in SPACE["net_arch"]])
    return replace(
        base,
        learning_rate=trial.suggest_float("learning_rate", low, high, log=True),
        log_std_init=trial.suggest_float("log_std_init", *SPACE["log_std_init"]),
        n_epochs=trial.suggest_categorical("n_epochs", list(SPACE["n_epochs"])),
        batch_size=min(  # at most the rollout (a small run's)
            trial.suggest_categorical("batch_size", list(SPACE["batch_size"])),
            base.n_steps * base.num_envs,
        ),
        gamma=trial.suggest_categorical("gamma", list(SPACE["gamma"])),
        net_arch=tuple(json.loads(arch)),
    )


def tuning_cost(policy, config: TrainConfig, episodes: int = TUNING_EPISODES) -> float:
    """Mean eq. 67 cost of `policy` (`agents.train.model_policy`) over the run's maneuvers on
    the tuning seeds (failed episodes count with their cost and the env's failure penalty)."""
    costs = [
        fly_policy(policy, config, m, episodes, TUNING_SEED_OFFSET)["cost"]
        for m in config.maneuvers
    ]
    return float(np.mean(costs))


def run_policy(run: Path, config: TrainConfig):
    """The deterministic policy of a finished `slung-train` run directory (its model.zip with
    its vecnormalize.pkl when `config.normalize`)."""
    import pickle

    from stable_baselines3 import PPO

    model = PPO.load(str(run / "model.zip"), device="cpu")
    normalizer = None
    if config.normalize:
        with open(run / "vecnormalize.pkl", "rb") as f:
            normalizer = pickle.load(f)
    return model_policy(model, normalizer)


def run_study(out: Path, trials: int, base: TrainConfig, seed: int = 0, progress: bool = True):
    """Run (or continue) the study in `out`; returns the Optuna study."""
    import optuna

    out.mkdir(parents=True, exist_ok=True)
    pruner = optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=0)
    study = optuna.create_study(
        study_name="ppo",
        storage=f"sqlite:///{out / 'study.db'}",
        load_if_exists=True,
        direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=seed),
        pruner=pruner,
    )
    for stale in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(stale.number, state=optuna.trial.TrialState.FAIL)  # killed mid-trial

    def objective(trial) -> float:
        config = suggest(trial, base)
        work = Path(tempfile.mkdtemp(prefix=f"trial{trial.number}-", dir=out))
        try:
            stage = max(config.timesteps // 3, 1)
            done = 0
            for k in range(1, 4):
                done = config.timesteps if k == 3 else k * stage
                staged = replace(config, timesteps=done)
                # scored on the tuning seeds below, not by train's own evaluations
                train(staged, work, progress=False, evaluations_on=False)
                cost = tuning_cost(run_policy(work, staged), staged)
                trial.report(cost, k)
                if k < 3 and trial.should_prune():
                    raise optuna.TrialPruned()
            return cost
        finally:
            shutil.rmtree(work, ignore_errors=True)

    remaining = trials - len(
        [t for t in study.trials if t.state.is_finished() and t.state.name != "FAIL"]
    )
    if remaining > 0:
        study.optimize(objective, n_trials=remaining, show_progress_bar=progress)
    best = {**_config_fields(suggest(optuna.trial.FixedTrial(study.best_params), base)),
            "tuning_cost": study.best_value, "trial": study.best_trial.number}  # fmt: skip
    atomic_write_text(out / "best.json", json.dumps(best, indent=1) + "\n")
    return study


def _config_fields(config: TrainConfig) -> dict[str, Any]:
    keys = ("learning_rate", "log_std_init", "n_epochs", "batch_size", "gamma", "net_arch")
    return {k: list(v) if isinstance(v, tuple) else v for k, v in
            ((k, getattr(config, k)) for k in keys)}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="slung-tune-ppo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="study directory (resumable)")
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--timesteps", type=int, default=300_000, help="per trial")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0, help="the sampler's and the runs' seed")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error(f"trials: must be an integer >= 1, got {args.trials}")
    try:
        base = TrainConfig(
            timesteps=args.timesteps,
            num_envs=args.num_envs,
            seed=args.seed,
            n_steps=256,
            eval_every=10 * args.timesteps,  # the trial evaluates on tuning seeds itself
            eval_episodes=1,
            checkpoint_every=10 * args.timesteps,
            batch_size=min(2048, 256 * args.num_envs),
        )
    except ValueError as err:
        parser.error(str(err))
    study = run_study(args.out, args.trials, base, seed=args.seed)
    print(f"best trial {study.best_trial.number}: cost {study.best_value:.0f}, "
          f"{study.best_params}; wrote {args.out / 'best.json'}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
