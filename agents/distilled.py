"""The VI-DDP planner distilled into a network (controller `distilled`), and its policy file.

`MLPPolicy`: a tanh multilayer perceptron, observation features (D,) -> the command's offset
from the vehicle reference (9,) [m, m/s, m/s^2], with the input and output standardization of
its training data. It runs in numpy (no torch at run time) and is stored without pickle: the
weights in `policy.npz` (`numpy.load(allow_pickle=False)`), the architecture, the
standardization and the training record in `policy.json`.

The features are the learner's observation (`slung_env.wrappers.learner_observation`: positions
relative to the load reference, the 12 s reference preview, the previous action, here the
previous position offset / OFFSET_SCALE), flattened. The command is the Task's vehicle
reference at the observation's time plus the network's offset, as the planner's command is a
trajectory point (position, velocity, acceleration) near it.

`DistilledController` loads the shipped policy (`agents/policies/distilled/`) or a directory
written by `slung-distill` (`agents.distill`), which trains it by DAgger from VI-DDP.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from slung_env.controllers import ControllerBase
from slung_env.maneuvers import Task
from slung_env.observation import TIME
from slung_env.wrappers import OFFSET_SCALE, learner_observation

SHIPPED_DISTILLED = Path(__file__).parent / "policies" / "distilled"
COMMAND_SIZE = 9  # position, velocity, acceleration offsets [m, m/s, m/s^2]
FORMAT = 1  # policy.json's format version


@dataclass
class MLPPolicy:
    """features (..., D) -> command offsets (..., 9); tanh hidden layers, linear output.

    weights[k] (in_k, out_k), biases[k] (out_k,); x_mean, x_std (D,) and y_mean, y_std (9,)
    standardize the inputs and un-standardize the outputs; `record` is free-form provenance.
    """

    weights: list[np.ndarray]
    biases: list[np.ndarray]
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray
    record: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.weights) != len(self.biases) or not self.weights:
            raise ValueError(f"weights: expected as many as biases (>= 1), got "
                             f"{len(self.weights)} and {len(self.biases)}")  # fmt: skip
        width = self.x_mean.shape[0]
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.ndim != 2 or w.shape[0] != width or b.shape != (w.shape[1],):
                raise ValueError(f"weights[{k}]: shape {w.shape} does not follow {width} inputs "
                                 f"with bias {b.shape}")  # fmt: skip
            width = w.shape[1]
        if width != COMMAND_SIZE:
            raise ValueError(f"weights: the last layer gives {width} outputs, not {COMMAND_SIZE}")
        arrays = (*self.weights, *self.biases, self.x_mean, self.x_std, self.y_mean, self.y_std)
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise ValueError("weights: a non-finite entry")
        if np.any(self.x_std <= 0) or np.any(self.y_std <= 0):
            raise ValueError("x_std, y_std: the standardization must be > 0")

    @property
    def input_size(self) -> int:
        return int(self.x_mean.shape[0])

    def __call__(self, features: np.ndarray) -> np.ndarray:
        h = (np.asarray(features, dtype=np.float64) - self.x_mean) / self.x_std
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.tanh(h @ w + b)
        return (h @ self.weights[-1] + self.biases[-1]) * self.y_std + self.y_mean

    def save(self, folder: Path) -> None:
        """policy.npz and policy.json in `folder`, each written atomically."""
        from slung_env.evaluation.store import atomic_write_text

        folder.mkdir(parents=True, exist_ok=True)
        arrays = {f"w{k}": w for k, w in enumerate(self.weights)}
        arrays |= {f"b{k}": b for k, b in enumerate(self.biases)}
        arrays |= {"x_mean": self.x_mean, "x_std": self.x_std,
                   "y_mean": self.y_mean, "y_std": self.y_std}  # fmt: skip
        tmp = folder / "policy.tmp.npz"
        np.savez(tmp, **arrays)
        tmp.replace(folder / "policy.npz")
        meta = {"format": FORMAT, "layers": len(self.weights), "record": self.record}
        atomic_write_text(folder / "policy.json", json.dumps(meta, indent=1) + "\n")

    @classmethod
    def load(cls, folder: str | Path) -> MLPPolicy:
        """The policy of a `save`d folder; a missing or damaged file is named."""
        folder = Path(folder)
        meta_path, npz_path = folder / "policy.json", folder / "policy.npz"
        for path in (meta_path, npz_path):
            if not path.is_file():
                raise FileNotFoundError(f"policy: {path} does not exist (train one with "
                                        "slung-distill or pass its directory)")  # fmt: skip
        try:
            meta = json.loads(meta_path.read_text())
            layers = int(meta["layers"])
            if meta.get("format") != FORMAT:
                raise ValueError(f"format {meta.get('format')!r}, expected {FORMAT}")
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ValueError(
                f"policy: {meta_path} is not a readable policy record ({err})"
            ) from None
        try:
            with np.load(npz_path, allow_pickle=False) as data:
                arrays = {k: np.array(data[k], dtype=np.float64) for k in data.files}
            return cls(
                weights=[arrays[f"w{k}"] for k in range(layers)],
                biases=[arrays[f"b{k}"] for k in range(layers)],
                x_mean=arrays["x_mean"], x_std=arrays["x_std"],
                y_mean=arrays["y_mean"], y_std=arrays["y_std"],
                record=meta.get("record", {}),
            )  # fmt: skip
        except (OSError, ValueError, KeyError) as err:
            raise ValueError(f"policy: {npz_path} is not a readable policy ({err})") from None


class LearnerFeatures:
    """The flat learner observation of one env: `features(obs, task, previous)` (D,)."""

    def __init__(self, observation_space: spaces.Dict) -> None:
        from slung_env.wrappers import learner_observation_space

        self.space = learner_observation_space(observation_space)
        self.size = spaces.flatdim(self.space)

    def __call__(self, obs, task: Task, previous_offset: np.ndarray) -> np.ndarray:
        previous = np.clip(np.asarray(previous_offset)[..., :3] / OFFSET_SCALE, -1.0, 1.0)
        return spaces.flatten(self.space, learner_observation(obs, task, previous))


def command_from_offset(obs, task: Task, offset: np.ndarray) -> np.ndarray:
    """The (9,) command: the vehicle reference at obs' time [p, v, a] + offset (9,)."""
    ref = task.vehicle_reference(float(obs[TIME][0]))
    return np.concatenate([ref.position, ref.velocity, ref.acceleration]) + offset


def offset_from_command(obs, task: Task, command: np.ndarray) -> np.ndarray:
    """The inverse of `command_from_offset`: command (9,) - the vehicle reference now."""
    ref = task.vehicle_reference(float(obs[TIME][0]))
    return np.asarray(command, dtype=np.float64) - np.concatenate(
        [ref.position, ref.velocity, ref.acceleration]
    )


class DistilledController(ControllerBase):
    """VI-DDP distilled into a network (entry point "distilled"); see the module docstring.

    Parameters
    ----------
    policy_dir : path or None
        A `slung-distill` output directory (policy.npz, policy.json); default the shipped one.
    """

    name = "distilled"

    def __init__(self, policy_dir: str | Path | None = None) -> None:
        super().__init__()
        from slung_env.env import SlungLoadEnv

        self.policy_dir = Path(policy_dir) if policy_dir is not None else SHIPPED_DISTILLED
        self.policy = MLPPolicy.load(self.policy_dir)
        self.features = LearnerFeatures(SlungLoadEnv("hover").observation_space)
        if self.policy.input_size != self.features.size:
            raise ValueError(
                f"policy: {self.policy_dir / 'policy.npz'} takes {self.policy.input_size} "
                f"features, this environment gives {self.features.size}"
            )
        self._previous = np.zeros(COMMAND_SIZE)

    def describe(self) -> dict[str, Any]:
        """What `slung-eval` records about this policy: its training record."""
        record = self.policy.record
        return {"policy_dir": str(self.policy_dir), "record": record,
                "summary": record.get("summary", "")}  # fmt: skip

    def _reset_impl(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        self._previous = np.zeros(COMMAND_SIZE)

    def _act_impl(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        offset = self.policy(self.features(obs, self.task, self._previous))
        self._previous = offset
        return command_from_offset(obs, self.task, offset)
