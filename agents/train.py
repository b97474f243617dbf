"""slung-train: PPO (or SAC) on the slung-load env, with evaluation, checkpoints and resume.

The agent sees what `slung_env.wrappers.learner_env` gives: the flat learner observation
(positions relative to the load reference, the reference's 12 s preview, the previous action;
VecNormalize scales it and the reward) and acts by a normalized 3-D offset of a base command's
position, the tuned `damping` law by default (`action_base="damping"`: the agent learns a
residual on it; a = 0 is the law) or the reference follower (`"reference"`). The reward is the
env's: minus the paper's eq. 67 cost on the true state, the objective the planners minimize.

The `--num-envs` N training envs (64 by default) run in this one process as one batch,
`make_training_env`: the native `slung_env.vector_env.SlungLoadVectorEnv` (one compiled call
steps all N; `vector_backend="native"`, the default) or a gymnasium SyncVectorEnv of N single
envs (`vector_backend="sync"`), both in SAME_STEP autoreset mode under `learner_vector_env`,
handed to stable-baselines3 through `agents.vec_env.GymnasiumVecEnv` (+ VecMonitor,
VecNormalize).

Settings: every TrainConfig field; the hyperparameters (`HYPERPARAMETERS`: learning rate,
gamma, GAE lambda, rollout, minibatch, epochs, clip range, entropy, gradient norm, network,
initial std, action scale) as flags, or all fields from a JSON file (`--config`, e.g. the
`best.json` of `slung-tune-ppo`), flags overriding the file.

Every `checkpoint_every` steps the model and the normalization statistics are saved; a run
restarted with the same `--out` resumes from the last checkpoint and keeps its step count
(only `--timesteps` and `--vector-backend` may change: another setting is refused, naming the
keys with both values, and so is a checkpoint whose config.json is gone). A run stopped before
its first checkpoint starts again from step 0, and says so. Evaluation at step 0, every
`eval_every` steps and of the final model: the mean eq. 67 cost per maneuver on
`eval_episodes` seeds each (10_000 + i: never training episodes; nominal conditions; one batch
per maneuver), the learning curve; the model with the lowest mean so far is kept in `best/`
(early stopping on these validation seeds; the report's held-out seeds 1000-1009 are others).
On resume the evaluations after the checkpoint are dropped and redone, so each step appears
once. The run directory holds config.json, model.zip, vecnormalize.pkl, evaluations.json,
learning_curve.png and best/ (model.zip, vecnormalize.pkl, best.json), each file written
atomically (temporary file, fsync, rename).

Resuming loads checkpoint/model.zip and vecnormalize.pkl, which are pickles: loading them can
run arbitrary code, so resume only run directories you trust.

    slung-train --out runs/ppo --timesteps 1000000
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

from slung_env.damping import load_gains
from slung_env.env import DomainRandomization, SlungLoadEnv
from slung_env.evaluation.figures import plot_learning_curve
from slung_env.evaluation.store import atomic_write_text
from slung_env.maneuvers import MANEUVER_NAMES
from slung_env.vector_env import SlungLoadVectorEnv
from slung_env.wrappers import OFFSET_SCALE, learner_env, learner_vector_env

Algorithm = Literal["ppo", "sac"]
VectorBackend = Literal["native", "sync"]
VECTOR_BACKENDS = ("native", "sync")
ActionBase = Literal["damping", "reference"]
ACTION_BASES = ("damping", "reference")
EVAL_SEED_OFFSET = 10_000  # held-out seeds: never used for training episodes
RESUMABLE_CHANGES = ("timesteps", "vector_backend")  # what a resumed run may change
LATER_FIELDS = {"wind_estimate": False}  # config fields added after runs were stored


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run depends on (written to config.json)."""

    algorithm: Algorithm = "ppo"
    maneuvers: tuple[str, ...] = ("hover", "waypoint", "circle")  # a mix, one per reset
    observation_mode: str = "synthetic"  # the fast mode of the same pipeline
    num_envs: int = 64  # training envs, stepped as one batch in this process
    vector_backend: VectorBackend = "native"  # the batch: native SlungLoadVectorEnv, or "sync"
    timesteps: int = 10_000_000
    seed: int = 0
    domain_randomization: bool = True
    normalize: bool = True
    # the action's base (`slung_env.wrappers`): "damping", the tuned damping law (the agent
    # learns a residual on it), or "reference", the reference follower
    action_base: ActionBase = "damping"
    action_scale: float = OFFSET_SCALE  # [m] offset per unit action
    # the env's wind estimate in the learner's observation (slung_env.wrappers); off for the
    # shipped policies, which were trained before the key existed
    wind_estimate: bool = False
    eval_every: int = 500_000  # [steps]
    eval_episodes: int = 6  # held-out seeds, one batch, the maneuvers in turn
    checkpoint_every: int = 500_000  # [steps]
    tensorboard: bool = False  # needs `pip install tensorboard`
    learning_rate: float = 3e-4
    n_steps: int = 256  # per env per PPO update
    batch_size: int = 4096
    n_epochs: int = 5
    gamma: float = 0.99  # 10 s horizon at 0.1 s steps, about a swing period
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (128, 128)
    # initial log std of the Gaussian policy: std 0.37 of the [-1, 1] action (about 1.8 m of
    # commanded offset); SB3's default std 1 made a residual policy's first steps worse than
    # the law it offsets (measured)
    log_std_init: float = -1.0
    # [steps] PPO: the actor is frozen for the first critic_warmup steps, so that the critic
    # learns the base law's values before its advantages move the policy (residual RL's
    # burn-in, Johannink et al. 2019); 0: off
    critic_warmup: int = 0

    def __post_init__(self) -> None:
        if self.algorithm not in ("ppo", "sac"):
            raise ValueError(f"algorithm: must be 'ppo' or 'sac', got {self.algorithm!r}")
        if self.vector_backend not in VECTOR_BACKENDS:
            raise ValueError(
                f"vector_backend: must be one of {VECTOR_BACKENDS}, got {self.vector_backend!r}"
            )
        if self.action_base not in ACTION_BASES:
            raise ValueError(
                f"action_base: must be one of {ACTION_BASES}, got {self.action_base!r}"
            )
        for name in self.maneuvers:
            if name not in MANEUVER_NAMES:
                raise ValueError(f"maneuvers: unknown {name!r}; known: {MANEUVER_NAMES}")
        for name in INTEGER_FIELDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")
        for name, (low, high) in REAL_RANGES.items():
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (np.isfinite(value) and low <= value <= high)
            ):
                raise ValueError(f"{name}: must be a number in [{low}, {high}], got {value!r}")
        if (
            isinstance(self.critic_warmup, bool)
            or not isinstance(self.critic_warmup, int)
            or (self.critic_warmup < 0)
        ):
            raise ValueError(f"critic_warmup: must be an integer >= 0, got {self.critic_warmup!r}")
        if not self.net_arch or any(
            isinstance(w, bool) or not isinstance(w, int) or w < 1 for w in self.net_arch
        ):
            raise ValueError(f"net_arch: must be layer widths >= 1, got {self.net_arch!r}")
        if self.algorithm == "ppo" and self.batch_size > self.n_steps * self.num_envs:
            raise ValueError(
                f"batch_size: must be <= n_steps x num_envs = {self.n_steps * self.num_envs} "
                f"(the rollout), got {self.batch_size}"
            )

    @property
    def damping(self):
        """The base law's gains (the shipped `damping_gains.json`) or None."""
        return load_gains() if self.action_base == "damping" else None


INTEGER_FIELDS = ("num_envs", "timesteps", "eval_every", "eval_episodes", "checkpoint_every",
                  "n_steps", "batch_size", "n_epochs")  # fmt: skip
REAL_RANGES = {  # allowed [low, high] of the real-valued settings
    "learning_rate": (1e-7, 1.0),
    "gamma": (0.0, 1.0),
    "gae_lambda": (0.0, 1.0),
    "clip_range": (1e-3, 1.0),
    "ent_coef": (0.0, 1.0),
    "max_grad_norm": (1e-3, 1e3),
    "log_std_init": (-10.0, 2.0),
    "action_scale": (1e-3, 100.0),
}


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
        env = SlungLoadEnv(**_env_kwargs(config, evaluation))
        return learner_env(env, config.action_scale, config.damping, config.wind_estimate)

    return factory


def make_training_env(config: TrainConfig) -> VectorEnv:
    """The `num_envs` training envs as the learner sees them: a gymnasium VectorEnv in SAME_STEP
    autoreset mode, actions (N, 3) in [-1, 1], observations (N, D) float32.

    The one place that picks the batch (`config.vector_backend`): "native" is
    `slung_env.vector_env.SlungLoadVectorEnv` (one compiled call steps all N); "sync" is a
    SyncVectorEnv of N single SlungLoadEnvs, also what "native" means for the camera mode
    (the native batch does not render frames).
    """
    return _learner_batch(config, config.num_envs, _env_kwargs(config), AutoresetMode.SAME_STEP)


def _learner_batch(config: TrainConfig, n: int, kwargs: dict, mode: AutoresetMode) -> VectorEnv:
    if config.vector_backend == "native" and config.observation_mode != "camera":
        batch: VectorEnv = SlungLoadVectorEnv(n, autoreset_mode=mode, **kwargs)
    else:
        factory = functools.partial(SlungLoadEnv, **kwargs)
        batch = SyncVectorEnv([factory] * n, autoreset_mode=mode)
    return learner_vector_env(batch, config.action_scale, config.damping, config.wind_estimate)


def fly_policy(policy, config: TrainConfig, maneuver: str, seeds: int, first_seed: int,
               **env_kwargs: Any) -> dict[str, np.ndarray]:  # fmt: skip
    """One episode of `maneuver` per seed first_seed, ..., first_seed + seeds - 1, all in one
    batch, acting with `policy(obs (N, D) float32) -> actions (N, 3)`.

    env_kwargs override the evaluation env's (`randomization`, `wind`, ...; default nominal).
    Returns per episode "cost" (N,), eq. 67 on the true state (minus the env's return), and
    "failed" (N,) bool (terminated before the maneuver's end).
    """
    kwargs = {**_env_kwargs(config, evaluation=True), "maneuver": maneuver, **env_kwargs}
    envs = _learner_batch(config, seeds, kwargs, AutoresetMode.NEXT_STEP)
    obs, _ = envs.reset(seed=first_seed)
    cost, failed = np.zeros(seeds), np.zeros(seeds, dtype=bool)
    done = np.zeros(seeds, dtype=bool)
    while not done.all():
        obs, reward, terminated, truncated, _ = envs.step(policy(obs))
        live = ~done
        cost[live] -= reward[live]
        failed |= live & terminated
        done |= terminated | truncated
    envs.close()
    return {"cost": cost, "failed": failed}


def model_policy(model, normalizer):
    """The deterministic policy of an SB3 model with frozen observation normalization."""

    def act(obs: np.ndarray) -> np.ndarray:
        x = normalizer.normalize_obs(obs) if normalizer is not None else obs
        return model.predict(x, deterministic=True)[0]

    return act


def evaluate(model, normalizer, config: TrainConfig, episodes: int) -> dict[str, float]:
    """Mean eq. 67 cost per maneuver of the run on `episodes` held-out seeds each
    (EVAL_SEED_OFFSET + i; deterministic policy, frozen normalization), one batch each."""
    policy = model_policy(model, normalizer)
    return {
        m: float(np.mean(fly_policy(policy, config, m, episodes, EVAL_SEED_OFFSET)["cost"]))
        for m in config.maneuvers
    }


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
            n_epochs=config.n_epochs,
            gae_lambda=config.gae_lambda,
            clip_range=config.clip_range,
            ent_coef=config.ent_coef,
            max_grad_norm=config.max_grad_norm,
            **common,
        )
    return SAC("MlpPolicy", env, batch_size=config.batch_size, **common)


def train(
    config: TrainConfig, run: Path, progress: bool = True, evaluations_on: bool = True
) -> Path:
    """Train (or resume) into `run`; returns the path of the final model.

    evaluations_on=False skips the evaluations at step 0 and of the final model (the periodic
    ones follow `eval_every`): what `agents.training_bench` uses to time the training alone.
    """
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
        stored = {**LATER_FIELDS, **_read_json(saved)}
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
    if not config.tensorboard:
        # SB3's default logger makes an empty SB3-<time> folder in the temp directory per learn()
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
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

        def _on_rollout_end(self) -> None:  # before the update that this rollout feeds
            if config.algorithm == "ppo":
                frozen = self.model.num_timesteps <= config.critic_warmup
                policy = self.model.policy
                actor = [*policy.mlp_extractor.policy_net.parameters(),
                         *policy.action_net.parameters(), policy.log_std]  # fmt: skip
                for parameter in actor:
                    parameter.requires_grad_(not frozen)

        def _on_step(self) -> bool:
            bar.update(self.model.num_timesteps - bar.n)
            steps = self.model.num_timesteps
            if steps - self.last_checkpoint >= config.checkpoint_every:
                self.last_checkpoint = steps
                _save(self.model, checkpoint)
            if steps - self.last_eval >= config.eval_every:
                self.last_eval = steps
                record_evaluation(self.model, steps, time.perf_counter() - self.t0)
            return True

    def record_evaluation(model, steps: int, wall: float | None) -> None:
        costs = evaluate(model, model.get_vec_normalize_env(), config, config.eval_episodes)
        evaluations[:] = [e for e in evaluations if e["timesteps"] != steps]
        mean = float(np.mean(list(costs.values())))
        evaluations.append({"timesteps": steps, "cost": costs, "mean_cost": mean,
                            "wall_seconds": wall})  # fmt: skip
        atomic_write_text(log_path, json.dumps(evaluations, indent=1))
        best_file = run / "best" / "best.json"
        best = _read_json(best_file)["mean_cost"] if best_file.exists() else np.inf
        if mean < best:  # early stopping's model: the lowest evaluation cost so far
            _save(model, run / "best")
            record = {"timesteps": steps, "mean_cost": mean, "cost": costs}
            atomic_write_text(best_file, json.dumps(record, indent=1))

    if done == 0 and evaluations_on:  # the initial policy (with the damping base: the law itself)
        record_evaluation(model, 0, 0.0)
    remaining = config.timesteps - done
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=Bookkeeping(), reset_num_timesteps=False)
    bar.close()
    _save(model, checkpoint)
    _save(model, run)
    final = model.num_timesteps
    if evaluations_on and not any(e["timesteps"] == final for e in evaluations):  # final model
        record_evaluation(model, model.num_timesteps, None)
    plot_learning_curve(evaluations, run / "learning_curve.png", label=config.algorithm)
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


HYPERPARAMETERS = (  # (TrainConfig field, type, help): CLI flags and config-file keys
    ("learning_rate", float, "Adam learning rate"),
    ("gamma", float, "discount per 0.1 s step"),
    ("gae_lambda", float, "GAE lambda (PPO)"),
    ("n_steps", int, "steps per env per PPO update"),
    ("batch_size", int, "minibatch size"),
    ("n_epochs", int, "PPO epochs per update"),
    ("clip_range", float, "PPO clip range"),
    ("ent_coef", float, "entropy coefficient"),
    ("max_grad_norm", float, "gradient clipping norm"),
    ("net_arch", int, "hidden layer widths, e.g. --net-arch 128 128"),
    ("log_std_init", float, "initial log std of the Gaussian policy (PPO)"),
    ("action_scale", float, "offset per unit action [m]"),
    ("critic_warmup", int, "PPO: steps with the actor frozen while the critic learns"),
)


def _config_file(path: Path) -> dict[str, Any]:
    """The TrainConfig fields of a JSON file (an object of field: value), checked by name."""
    try:
        fields = _read_json(path)
    except OSError as err:
        raise ValueError(f"config: {path} cannot be read ({err.strerror})") from None
    if not isinstance(fields, dict):
        raise ValueError(f"config: {path} must hold a JSON object of TrainConfig fields")
    known = set(TrainConfig.__dataclass_fields__)
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ValueError(f"config: {path}: unknown field {unknown[0]!r}; known: {sorted(known)}")
    return fields


def _given(argv: list[str] | None, field: str) -> bool:
    """Whether the command line names the flag of `field` (it then overrides --config)."""
    import sys

    words = sys.argv[1:] if argv is None else argv
    flag = {"domain_randomization": "--no-randomization", "normalize": "--no-normalize"}.get(
        field, "--" + field.replace("_", "-")
    )
    return any(w == flag or w.startswith(flag + "=") for w in words)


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
    parser.add_argument(
        "--action-base",
        choices=ACTION_BASES,
        default=defaults.action_base,
        help="what the action offsets: the damping law (a residual) or the reference",
    )
    parser.add_argument("--tensorboard", action="store_true")
    parser.add_argument(
        "--wind-estimate", action="store_true", help="the env's wind estimate in the observation"
    )
    for name, kind, help_ in HYPERPARAMETERS:
        parser.add_argument(
            "--" + name.replace("_", "-"), type=kind, default=None, help=f"{help_} "
            f"(default {getattr(defaults, name)})", nargs="+" if name == "net_arch" else None,
        )  # fmt: skip
    parser.add_argument(
        "--config",
        type=Path,
        help="a JSON file of TrainConfig fields (flags given on the command line override it)",
    )
    args = parser.parse_args(argv)
    try:
        fields = _config_file(args.config) if args.config is not None else {}
        given = {
            "algorithm": args.algorithm, "maneuvers": tuple(args.maneuvers),
            "observation_mode": args.observation_mode, "num_envs": args.num_envs,
            "vector_backend": args.vector_backend, "timesteps": args.timesteps,
            "seed": args.seed, "domain_randomization": not args.no_randomization,
            "normalize": not args.no_normalize, "eval_every": args.eval_every,
            "eval_episodes": args.eval_episodes, "checkpoint_every": args.checkpoint_every,
            "tensorboard": args.tensorboard, "action_base": args.action_base,
            "wind_estimate": args.wind_estimate,
        }  # fmt: skip
        explicit = {k: v for k, v in given.items() if _given(argv, k)}
        tuned = {n: getattr(args, n) for n, _, _ in HYPERPARAMETERS if getattr(args, n) is not None}
        merged = {**given, **fields, **explicit, **tuned}
        if "net_arch" in merged:
            merged["net_arch"] = tuple(merged["net_arch"])
        merged["maneuvers"] = tuple(merged["maneuvers"])
        if "batch_size" not in {**fields, **tuned}:  # the default, within a small rollout
            rollout = merged.get("n_steps", TrainConfig.n_steps) * merged["num_envs"]
            merged["batch_size"] = min(TrainConfig.batch_size, rollout)
        config = TrainConfig(**merged)
    except (ValueError, TypeError) as err:
        parser.error(str(err))
    t0 = time.perf_counter()
    path = train(config, args.out)
    print(f"wrote {path} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["TrainConfig", "evaluate", "main", "make_env", "make_training_env", "train"]
