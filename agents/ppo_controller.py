"""PPOController: a trained policy driven through the Controller contract (entry point `ppo`).

The policy sees what it saw in training (`slung_env.wrappers.learner_env`): the learner
observation (positions relative to the load reference, the 12 s reference preview, its own
previous action), flattened, normalized with the run's VecNormalize statistics; its action, a
normalized offset on the base command that the run's config.json names (`action_base`: the
`damping` law or the reference) with its `action_scale`, becomes the 9-number command through
the same function the training wrapper uses (`offset_command`). The algorithm (PPO or SAC) is
read from config.json too; a policy trained on normalized observations whose
vecnormalize.pkl is missing is refused, naming the file.

By default it loads the policy shipped in `agents/policies/ppo/` (model.zip,
vecnormalize.pkl, config.json); `PPOController(policy_dir)` loads another run directory, or
its best/ (the early-stopping model; config.json is then the run's).

Security: a policy directory is trusted code. vecnormalize.pkl is a pickle and
stable-baselines3's model.zip holds pickled objects; loading either can run arbitrary code.
Load only policies you trained or whose source you trust.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from slung_env.controllers import ControllerBase
from slung_env.damping import load_gains
from slung_env.env import SlungLoadEnv
from slung_env.maneuvers import Task
from slung_env.wrappers import (
    OFFSET_SCALE,
    LearnerObservation,
    ReferenceOffsetAction,
    damping_gains,
    learner_observation,
    offset_command,
)

SHIPPED_POLICY = Path(__file__).parent / "policies" / "ppo"
TRUSTED = "(a policy directory is trusted code: its files are unpickled; load only your own)"
ALGORITHMS = ("ppo", "sac")


def learner_spaces(wind_estimate: bool = False) -> tuple[spaces.Dict, spaces.Box]:
    """The learner's observation Dict (before flattening) and action Box."""
    env = LearnerObservation(
        ReferenceOffsetAction(SlungLoadEnv("hover", observation_mode="true")), wind_estimate
    )
    return env.observation_space, env.action_space


def read_run_config(policy_dir: Path) -> dict[str, Any]:
    """config.json of a `slung-train` run directory (for a run's best/, the run's), checked
    for what acting needs."""
    path = policy_dir / "config.json"
    if not path.exists() and policy_dir.name == "best":
        path = policy_dir.parent / "config.json"
    try:
        config = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(
            f"policy: {path} does not exist: the run's settings (algorithm, action, "
            f"normalization) are unknown {TRUSTED}"
        ) from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"policy: {path} is not a readable run config ({err})") from None
    if not isinstance(config, dict) or config.get("algorithm") not in ALGORITHMS:
        got = config.get("algorithm") if isinstance(config, dict) else config
        raise ValueError(f"policy: {path}: algorithm must be one of {ALGORITHMS}, got {got!r}")
    return config


class PPOController(ControllerBase):
    """Acts with a trained stable-baselines3 policy; see the module docstring.

    A policy directory is trusted code: its vecnormalize.pkl and model.zip are loaded with
    pickle, which can run arbitrary code; load only policies you trust.

    Parameters
    ----------
    policy_dir : path or None
        A `slung-train` run directory (default: the shipped policy): model.zip, config.json
        (the algorithm, the action's base and scale, whether observations were normalized)
        and vecnormalize.pkl when they were.
    deterministic : bool
        Use the policy's mean action (default) rather than sampling.
    """

    name = "ppo"

    def __init__(self, policy_dir: str | Path | None = None, deterministic: bool = True) -> None:
        super().__init__()
        from stable_baselines3 import PPO, SAC

        self.policy_dir = Path(policy_dir) if policy_dir is not None else SHIPPED_POLICY
        model_path = self.policy_dir / "model.zip"
        if not model_path.is_file():
            raise FileNotFoundError(
                f"policy: {model_path} does not exist (train one with "
                f"slung-train or pass a run directory) {TRUSTED}"
            )
        self.config = read_run_config(self.policy_dir)
        algorithm = {"ppo": PPO, "sac": SAC}[self.config["algorithm"]]
        try:
            self.model = algorithm.load(str(model_path), device="cpu")
        except Exception as err:
            raise ValueError(
                f"policy: {model_path} is not a readable {self.config['algorithm'].upper()} "
                f"policy ({err}) {TRUSTED}"
            ) from err
        self._dict_space, action_space = learner_spaces(self.config.get("wind_estimate", False))
        expected = spaces.flatdim(self._dict_space)
        got = self.model.observation_space.shape
        if got != (expected,):
            raise ValueError(
                f"policy: {model_path} was trained for observations of shape {got}, "
                f"this environment gives ({expected},)"
            )
        if self.model.action_space.shape != action_space.shape:
            raise ValueError(
                f"policy: {model_path} acts in shape "
                f"{self.model.action_space.shape}, expected {action_space.shape}"
            )
        self.normalizer = None
        stats = self.policy_dir / "vecnormalize.pkl"
        if self.config.get("normalize", False):
            if not stats.is_file():
                raise FileNotFoundError(
                    f"policy: {stats} does not exist, but {self.policy_dir / 'config.json'} "
                    "says the policy was trained on normalized observations (normalize: "
                    "true): without its statistics it would act on unscaled inputs"
                )
            try:
                with open(stats, "rb") as f:
                    self.normalizer = pickle.load(f)
            except Exception as err:
                raise ValueError(f"policy: {stats} is not readable ({err}) {TRUSTED}") from err
        base = self.config.get("action_base", "reference")
        self.damping = damping_gains(load_gains() if base == "damping" else None)
        self.scale = float(self.config.get("action_scale", OFFSET_SCALE))
        self.deterministic = bool(deterministic)
        self._previous = np.zeros(3)

    def describe(self) -> dict[str, Any]:
        """What `slung-eval report` shows about this policy: its training configuration and
        learning curve (evaluations.json of the run directory, if present)."""
        info: dict[str, Any] = {"policy_dir": str(self.policy_dir)}
        for name, key in (("config.json", "config"), ("evaluations.json", "evaluations"),
                          ("best.json", "best")):  # fmt: skip
            path = self.policy_dir / name
            if path.is_file():
                info[key] = json.loads(path.read_text())
        config = info.get("config", {})
        if config:
            randomized = "on" if config.get("domain_randomization") else "off"
            info["summary"] = (
                f"{config.get('algorithm', '?').upper()}, {config.get('timesteps', 0):,} steps "
                f"on {', '.join(config.get('maneuvers', []))} ({config.get('observation_mode')} "
                f"sensing, domain randomization {randomized}, action: an offset on "
                f"{config.get('action_base', 'reference')})"
            )
            if "best" in info:  # an early-stopped model: the best evaluation of the run
                info["summary"] += (f"; early-stopped at step {info['best']['timesteps']:,} "
                                    "(its lowest validation cost)")  # fmt: skip
        return info

    def _reset_impl(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self._previous = np.zeros(3)

    def _act_impl(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        learner = learner_observation(obs, self.task, self._previous)
        x = spaces.flatten(self._dict_space, learner).astype(np.float32)[None, :]
        if self.normalizer is not None:
            x = self.normalizer.normalize_obs(x)
        action, _ = self.model.predict(x, deterministic=self.deterministic)
        a = np.asarray(action[0], dtype=np.float64)
        self._previous = np.clip(a, -1.0, 1.0)
        return offset_command(obs, self.task, a, self.scale, self.damping)
