"""slung-train: PPO (or SAC) on the slung-load env, with evaluation, checkpoints and resume.

The agent sees what `slung_env.wrappers.learner_env` gives: a normalized 3-D offset of the
vehicle's reference position (a = 0 is the reference follower) and the flat observation with
positions relative to the load reference (VecNormalize scales both the observation and the
reward). The reward is the env's: minus the paper's eq. 67 cost on the true state, the
objective the planners minimize.

The `--num-envs` N training envs run in this one process as one batch, `make_training_env`:
the native `slung_env.vector_env.SlungLoadVectorEnv` (one compiled call steps all N;
`vector_backend="native"`, the default) or
a gymnasium SyncVectorEnv of N single envs (`vector_backend="sync"`), both in SAME_STEP
autoreset mode under `learner_vector_env`, handed to stable-baselines3 through
`agents.vec_env.GymnasiumVecEnv` (+ VecMonitor, VecNormalize).

Every `checkpoint_every` steps the model and the normalization statistics are saved; a run
restarted with the same `--out` resumes from the last checkpoint and keeps its step count
(only `--timesteps` and `--vector-backend` may change: another setting is refused, naming the
keys with both values, and so is a checkpoint whose config.json is gone). A run stopped before
its first checkpoint starts again from step 0, and says so. Evaluation on held-out seeds
(10_000 + i, single envs) every `eval_every` steps gives the learning curve; on resume the
evaluations after the checkpoint are dropped and redone, so each step appears once. The run
directory holds config.json, model.zip, vecnormalize.pkl, evaluations.json and
learning_curve.png, each written atomically (temporary file, fsync, rename).

Resuming loads checkpoint/model.zip and vecnormalize.pkl, which are pickles: loading them can
run arbitrary code, so resume only run directories you trust.

    slung-train --out runs/ppo --timesteps 400000 --num-envs 8
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv
from tqdm import tqdm

from slung_env.env import DomainRandomization, SlungLoadEnv
from slung_env.evaluation.store import atomic_write_text
from slung_env.maneuvers import MANEUVER_NAMES
from slung_env.vector_env import SlungLoadVectorEnv
from slung_env.wrappers import learner_env, learner_vector_env

Algorithm = Literal["ppo", "sac"]
VectorBackend = Literal["native", "sync"]
VECTOR_BACKENDS = ("native", "sync")
EVAL_SEED_OFFSET = 10_000  # held-out seeds: never used for training episodes
RESUMABLE_CHANGES = ("timesteps", "vector_backend")  # what a resumed run may change


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run depends on (written to config.json)."""

    algorithm: Algorithm = "ppo"
    maneuvers: tuple[str, ...] = ("hover", "waypoint", "circle")  # a mix, one per reset
    observation_mode: str = "synthetic"  # the fast mode of the same pipeline
    num_envs: int = 2  # training envs, stepped as one batch in this process
    vector_backend: VectorBackend = "native"  # the batch: native SlungLoadVectorEnv, or "sync"
    timesteps: int = 400_000
    seed: int = 0
    domain_randomization: bool = True
    normalize: bool = True
    eval_every: int = 20_000  # [steps]
    eval_episodes: int = 3
    checkpoint_every: int = 20_000  # [steps]
    tensorboard: bool = False  # needs `pip install tensorboard`
    learning_rate: float = 3e-4
    n_steps: int = 1024  # per env per PPO update
    batch_size: int = 256
    gamma: float = 0.99  # 10 s horizon at 0.1 s steps, about a swing period
    gae_lambda: float = 0.95
    net_arch: tuple[int, ...] = (128, 128)
    # initial log std of the Gaussian policy: std 0.37 of the [-1, 1] action (about 1.8 m of
    # commanded offset); the default std 1 made the first 80k steps get worse (README)
    log_std_init: float = -1.0

    def __post_init__(self) -> None:
        if self.algorithm not in ("ppo", "sac"):
            raise ValueError(f"algorithm: must be 'ppo' or 'sac', got {self.algorithm!r}")
        if self.vector_backend not in VECTOR_BACKENDS:
            raise ValueError(
                f"vector_backend: must be one of {VECTOR_BACKENDS}, got {self.vector_backend!r}"
            )
        for name in self.maneuvers:
            if name not in MANEUVER_NAMES:
                raise ValueError(f"maneuvers: unknown {name!r}; known: {MANEUVER_NAMES}")
        for name in (
            "num_envs",
            "timesteps",
            "eval_every",
            "eval_episodes",
            "checkpoint_every",
            "n_steps",
            "batch_size",
        ):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {getattr(self, name)}")


RANDOMIZATION = DomainRandomization(
    load_mass=(2.5, 6.0), cable_length=(12.0, 16.0), wind_speed=(0.0, 3.0)
)  # E: a broad, plausible spread


def _env_kwargs(config: TrainConfig, evaluation: bool = False) -> dict[str, Any]:
    """The SlungLoadEnv keywords of a run (the native batch takes the same)."""
    return {
        "maneuver": config.maneuvers,
        "observation_mode": config.observation_mode,
        "randomization": RANDOMIZATION if config.domain_randomization and not evaluation else None,
    }


def make_env(config: TrainConfig, evaluation: bool = False):
    """A factory of the single learner env (evaluation runs on these)."""

    def factory():
        return learner_env(SlungLoadEnv(**_env_kwargs(config, evaluation)))

    return factory


def make_training_env(config: TrainConfig) -> VectorEnv:
    """The `num_envs` training envs as the learner sees them: a gymnasium VectorEnv in SAME_STEP
    autoreset mode, actions (N, 3) in [-1, 1], observations (N, D) float32.

    The one place that picks the batch (`config.vector_backend`): "native" is
    `slung_env.vector_env.SlungLoadVectorEnv` (one compiled call steps all N); "sync" is a
    SyncVectorEnv of N single SlungLoadEnvs, also what "native" means for the camera mode
    (the native batch does not render frames).
    """
    kwargs = _env_kwargs(config)
    same_step = AutoresetMode.SAME_STEP
    if config.vector_backend == "native" and config.observation_mode != "camera":
        batch: VectorEnv = SlungLoadVectorEnv(config.num_envs, autoreset_mode=same_step, **kwargs)
    else:
        factory = functools.partial(SlungLoadEnv, **kwargs)
        batch = SyncVectorEnv([factory] * config.num_envs, autoreset_mode=same_step)
    return learner_vector_env(batch)


def _vec_env(config: TrainConfig):
    """The training envs for stable-baselines3: GymnasiumVecEnv + VecMonitor (episode stats)."""
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.vec_env import GymnasiumVecEnv

    return VecMonitor(GymnasiumVecEnv(make_training_env(config), info_keys=()))


def _algorithm(config: TrainConfig, env, run: Path):
    from stable_baselines3 import PPO, SAC

    common = {
        "learning_rate": config.learning_rate,
        "gamma": config.gamma,
        "seed": config.seed,
        "verbose": 0,
        "tensorboard_log": str(run / "tb") if config.tensorboard else None,
        "policy_kwargs": {"net_arch": list(config.net_arch)}
        | ({"log_std_init": config.log_std_init} if config.algorithm == "ppo" else {}),
        "device": "cpu",
    }
    if config.algorithm == "ppo":
        return PPO(
            "MlpPolicy",
            env,
            n_steps=config.n_steps,
            batch_size=config.batch_size,
            gae_lambda=config.gae_lambda,
            **common,
        )
    return SAC("MlpPolicy", env, batch_size=config.batch_size, **common)


def evaluate(model, normalizer, config: TrainConfig, episodes: int) -> float:
    """Mean episode return on held-out seeds (deterministic policy, frozen normalization)."""
    returns = []
    for i in range(episodes):
        env = make_env(config, evaluation=True)()
        obs, _ = env.reset(seed=EVAL_SEED_OFFSET + i)
        total, done = 0.0, False
        while not done:
            x = normalizer.normalize_obs(obs[None, :]) if normalizer is not None else obs[None]
            action, _ = model.predict(x, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action[0])
            total += reward
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def train(config: TrainConfig, run: Path, progress: bool = True) -> Path:
    """Train (or resume) into `run`; returns the path of the final model."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    run.mkdir(parents=True, exist_ok=True)
    checkpoint = run / "checkpoint"
    log_path = run / "evaluations.json"
    saved = run / "config.json"
    resuming = (checkpoint / "model.zip").exists()
    saved_before = saved.exists()
    now = _config_json(config)
    if saved.exists():
        stored = _read_json(saved)
        changed = [
            k
            for k in sorted(set(stored) | set(now))
            if k not in RESUMABLE_CHANGES and stored.get(k) != now.get(k)
        ]
        if changed:  # only the budget (and the backend) may change when resuming
            diff = "; ".join(
                f"{k}: {stored.get(k)!r} in the run, {now.get(k)!r} now" for k in changed
            )
            raise ValueError(
                f"config: {saved} holds a different configuration ({diff}); only "
                f"{', '.join(RESUMABLE_CHANGES)} may change when resuming: rerun with the run's "
                "settings or use another --out"
            )
    elif resuming:
        raise ValueError(
            f"config: {checkpoint / 'model.zip'} exists but {saved} does not: the settings it "
            "was trained with are unknown; restore config.json or use another --out"
        )
    atomic_write_text(saved, json.dumps(now, indent=1))
    env = _vec_env(config)
    if (checkpoint / "model.zip").exists():  # resume where the last checkpoint stopped
        from stable_baselines3 import PPO, SAC

        env = VecNormalize.load(str(checkpoint / "vecnormalize.pkl"), env)
        algorithm = PPO if config.algorithm == "ppo" else SAC
        model = algorithm.load(str(checkpoint / "model.zip"), env=env, device="cpu")
    else:
        if config.normalize:
            env = VecNormalize(env, norm_obs=True, norm_reward=True, gamma=config.gamma)
        model = _algorithm(config, env, run)
    done = model.num_timesteps
    every = config.checkpoint_every
    if resuming:
        print(f"{run}: resuming from the checkpoint at step {done:,}")
    elif saved_before:
        print(
            f"{run}: no checkpoint yet: starting from step 0 (the last run stopped before its "
            f"first checkpoint at step {every:,}; --checkpoint-every sets how often)"
        )
    else:
        print(f"{run}: checkpoints every {every:,} steps; a run stopped before step {every:,} "
              "restarts from 0")  # fmt: skip
    # evaluations after the checkpoint belong to steps that are run again: drop them (the new
    # ones replace them), so that each step is evaluated once
    evaluations = [e for e in _read_json(log_path) if e["timesteps"] <= done] if (
        log_path.exists()) else []  # fmt: skip
    bar = tqdm(total=config.timesteps, initial=done, desc="training", disable=not progress)

    class Bookkeeping(BaseCallback):
        def __init__(self):
            super().__init__()
            self.t0 = time.perf_counter()
            self.last_eval = done - done % config.eval_every
            self.last_checkpoint = done - done % config.checkpoint_every

        def _on_step(self) -> bool:
            bar.update(self.model.num_timesteps - bar.n)
            steps = self.model.num_timesteps
            if steps - self.last_checkpoint >= config.checkpoint_every:
                self.last_checkpoint = steps
                _save(self.model, checkpoint)
            if steps - self.last_eval >= config.eval_every:
                self.last_eval = steps
                normalizer = self.model.get_vec_normalize_env()
                score = evaluate(self.model, normalizer, config, config.eval_episodes)
                evaluations[:] = [e for e in evaluations if e["timesteps"] != steps]
                evaluations.append(
                    {
                        "timesteps": steps,
                        "mean_return": score,
                        "wall_seconds": time.perf_counter() - self.t0,
                    }
                )
                atomic_write_text(log_path, json.dumps(evaluations, indent=1))
            return True

    remaining = config.timesteps - done
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=Bookkeeping(), reset_num_timesteps=False)
    bar.close()
    _save(model, checkpoint)
    _save(model, run)
    plot_learning_curve(evaluations, run / "learning_curve.png")
    env.close()
    return run / "model.zip"


def _save(model, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / "model.tmp.zip"
    model.save(str(tmp))
    tmp.replace(folder / "model.zip")  # atomic: a kill never leaves a half-written model
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        normalizer.save(str(folder / "vecnormalize.tmp.pkl"))
        (folder / "vecnormalize.tmp.pkl").replace(folder / "vecnormalize.pkl")


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(
            f"{path.name}: {path} is not valid JSON ({err}); restore it or use another --out"
        ) from None


def _config_json(config: TrainConfig) -> dict:
    return json.loads(json.dumps(asdict(config)))


def plot_learning_curve(evaluations: list[dict], path: Path) -> None:
    from slung_env.plotting import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    if evaluations:
        steps = [e["timesteps"] for e in evaluations]
        ax.plot(steps, [e["mean_return"] for e in evaluations], "o-")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean return on held-out seeds (= -eq. 67 cost)")
    ax.set_title("PPO learning curve")
    ax.grid(alpha=0.3)
    save_figure(fig, path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="slung-train",
        description=__doc__.splitlines()[0],
        epilog="Resuming loads the run's checkpoint (model.zip, vecnormalize.pkl), which are "
        "pickles and can run arbitrary code: resume only run directories you trust.",
    )
    defaults = TrainConfig()
    parser.add_argument(
        "--out", type=Path, required=True, help="run directory (resumable; trusted: see below)"
    )
    parser.add_argument("--algorithm", choices=("ppo", "sac"), default=defaults.algorithm)
    parser.add_argument("--maneuvers", nargs="+", default=list(defaults.maneuvers))
    parser.add_argument(
        "--observation-mode",
        default=defaults.observation_mode,
        choices=("synthetic", "true", "camera"),
    )
    parser.add_argument(
        "--num-envs", type=int, default=defaults.num_envs, help="envs stepped as one batch"
    )
    parser.add_argument(
        "--vector-backend",
        choices=VECTOR_BACKENDS,
        default=defaults.vector_backend,
        help="native: SlungLoadVectorEnv (one compiled batch); sync: SyncVectorEnv",
    )
    parser.add_argument("--timesteps", type=int, default=defaults.timesteps)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--no-randomization", action="store_true")
    parser.add_argument("--no-normalize", action="store_true")
    parser.add_argument("--eval-every", type=int, default=defaults.eval_every)
    parser.add_argument("--eval-episodes", type=int, default=defaults.eval_episodes)
    parser.add_argument("--checkpoint-every", type=int, default=defaults.checkpoint_every)
    parser.add_argument("--n-steps", type=int, default=defaults.n_steps)
    parser.add_argument("--tensorboard", action="store_true")
    args = parser.parse_args(argv)
    try:
        config = TrainConfig(
            algorithm=args.algorithm,
            maneuvers=tuple(args.maneuvers),
            observation_mode=args.observation_mode,
            num_envs=args.num_envs,
            vector_backend=args.vector_backend,
            timesteps=args.timesteps,
            seed=args.seed,
            domain_randomization=not args.no_randomization,
            normalize=not args.no_normalize,
            eval_every=args.eval_every,
            eval_episodes=args.eval_episodes,
            checkpoint_every=args.checkpoint_every,
            n_steps=args.n_steps,
            tensorboard=args.tensorboard,
            batch_size=min(defaults.batch_size, args.n_steps * args.num_envs),
        )
    except ValueError as err:
        parser.error(str(err))
    t0 = time.perf_counter()
    path = train(config, args.out)
    print(f"wrote {path} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["TrainConfig", "evaluate", "main", "make_env", "make_training_env", "train"]
