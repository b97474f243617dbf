"""A stable-baselines3 VecEnv over a gymnasium VectorEnv in SAME_STEP autoreset mode.

`GymnasiumVecEnv(envs)` lets SB3 (PPO, SAC, VecNormalize, VecMonitor, ...) train on N envs that
one `gymnasium.vector.VectorEnv` steps together in this process, e.g.
`slung_env.wrappers.learner_vector_env` over a SyncVectorEnv or the native batch.

SB3's conventions, as `DummyVecEnv` keeps them:
- `reset()` returns the observations only; the reset infos go to `reset_infos` (a list);
- `step_wait()` returns (obs, rewards (N,) float32, dones (N,) bool, infos: N dicts); an env that
  finished is already reset (its obs is the new episode's), its info is the final step's with
  `terminal_observation` (the final obs) and `TimeLimit.truncated` (truncated and not
  terminated), so that SB3 bootstraps truncated episodes from the terminal value;
- `seed(s)` stores the seeds s + i for the next `reset()`, `set_options` the options;
- `get_attr`, `set_attr` and `env_method` reach the sub-envs (not the vector wrappers): a
  SyncVectorEnv's `envs` directly, a native batch through its `get_attr` / `set_attr` /
  `call`; `render` tiles the rgb_array frames.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

_SB3_KEYS = ("terminal_observation", "TimeLimit.truncated")
_AUTORESET_KEYS = ("final_obs", "final_info")


class GymnasiumVecEnv(VecEnv):
    """SB3 VecEnv over the gymnasium VectorEnv `env` (autoreset_mode SAME_STEP).

    Parameters
    ----------
    env : gymnasium.vector.VectorEnv
        N envs, `metadata["autoreset_mode"]` SAME_STEP (else ValueError). Its single spaces are
        SB3's observation and action spaces.
    info_keys : iterable of str or None
        The env's info keys copied into SB3's per-env infos; None (default) copies all. SB3's
        own keys (`terminal_observation`, `TimeLimit.truncated`) are always there; training
        passes () to skip the per-env copying that SB3 does not read.
    """

    def __init__(self, env: VectorEnv, info_keys: Iterable[str] | None = None) -> None:
        if not isinstance(env, VectorEnv):
            raise ValueError(f"env: expected a gymnasium.vector.VectorEnv, got {type(env)}")
        mode = env.metadata.get("autoreset_mode")
        mode = AutoresetMode(mode) if isinstance(mode, str) else mode
        if mode is not AutoresetMode.SAME_STEP:
            raise ValueError(
                f"env: metadata['autoreset_mode'] must be AutoresetMode.SAME_STEP (SB3 resets "
                f"a finished env within the step), got {mode!r}"
            )
        self.env = env
        self.info_keys = None if info_keys is None else frozenset(info_keys)
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    # -- stepping --------------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        """Reset all envs with the stored seeds and options (then forgotten); obs only."""
        obs, info = self.env.reset(seed=self._reset_seed(), options=self._reset_option())
        self.reset_infos = self._split(info)
        self._reset_seeds()
        self._reset_options()
        return _copy(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait: call step_async(actions) first")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        terminated, truncated = np.asarray(terminated, bool), np.asarray(truncated, bool)
        dones = terminated | truncated
        infos = self._split(info)
        ended = np.flatnonzero(dones)
        if ended.size:
            final_infos = self._split(info.get("final_info", {}))
            final_obs = info["final_obs"]
            for i in ended:
                self.reset_infos[i] = infos[i]  # the top-level info is the reset's
                infos[i] = final_infos[i]
                infos[i]["terminal_observation"] = final_obs[i]
        for i, flag in enumerate(truncated & ~terminated):
            infos[i]["TimeLimit.truncated"] = bool(flag)
        return _copy(obs), np.asarray(rewards, dtype=np.float32), dones, infos

    def close(self) -> None:
        self.env.close()

    # -- sub-env access ----------------------------------------------------------------------

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of each sub-env in `indices` (all by default)."""
        chosen = self._get_indices(indices)
        sub_envs = self._sub_envs()
        if sub_envs is not None:  # not SyncVectorEnv.get_attr: it calls methods
            return [sub_envs[i].get_wrapper_attr(attr_name) for i in chosen]
        values = self.env.unwrapped.get_attr(attr_name)
        return [values[i] for i in chosen]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the attribute of each sub-env in `indices` (all by default) to `value`."""
        chosen = list(self._get_indices(indices))
        sub_envs = self._sub_envs()
        if sub_envs is not None:
            for i in chosen:
                sub_envs[i].set_wrapper_attr(attr_name, value)
            return
        if len(chosen) == self.num_envs:
            values = [value] * self.num_envs
        else:  # a batch sets all envs at once: the others keep their values
            values = list(self.env.unwrapped.get_attr(attr_name))
            for i in chosen:
                values[i] = value
        self.env.unwrapped.set_attr(attr_name, values)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Call the method on each sub-env in `indices`; a batch without separate sub-envs
        (no `envs`) takes only indices=None (all)."""
        chosen = list(self._get_indices(indices))
        if chosen == list(range(self.num_envs)):
            return list(self.env.unwrapped.call(method_name, *method_args, **method_kwargs))
        sub_envs = self._sub_envs()
        if sub_envs is None:
            raise ValueError(
                f"indices: {type(self.env.unwrapped).__name__} calls methods on all "
                f"{self.num_envs} envs at once; pass indices=None, got {indices!r}"
            )
        return [
            sub_envs[i].get_wrapper_attr(method_name)(*method_args, **method_kwargs) for i in chosen
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Whether each sub-env is wrapped in `wrapper_class` (False for a native batch)."""
        from stable_baselines3.common.env_util import is_wrapped

        sub_envs = self._sub_envs()
        chosen = self._get_indices(indices)
        if sub_envs is None:
            return [False for _ in chosen]
        return [is_wrapped(sub_envs[i], wrapper_class) for i in chosen]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """The rgb_array frame of each env (None each unless render_mode is "rgb_array")."""
        if self.render_mode != "rgb_array":
            warnings.warn(
                f"The render mode is {self.render_mode}, but get_images needs 'rgb_array'.",
                stacklevel=2,
            )
            return [None] * self.num_envs
        frames = self.env.render()
        return [None] * self.num_envs if frames is None else list(frames)

    # -- pieces ------------------------------------------------------------------------------

    def _sub_envs(self) -> Sequence[gym.Env] | None:
        envs = getattr(self.env.unwrapped, "envs", None)
        return envs if isinstance(envs, Sequence) and len(envs) == self.num_envs else None

    def _reset_seed(self) -> int | list[int | None] | None:
        seeds = list(self._seeds)
        if all(s is None for s in seeds):
            return None
        first = seeds[0]
        if first is not None and seeds == [first + i for i in range(self.num_envs)]:
            return int(first)  # env i gets first + i, as gymnasium seeds a VectorEnv
        return seeds

    def _reset_option(self) -> dict[str, Any] | None:
        options = self._options
        if all(not o for o in options):
            return None
        if any(o != options[0] for o in options):
            raise ValueError(
                "options: a gymnasium VectorEnv takes one options dict for all envs; "
                f"got different per-env options {options!r}"
            )
        return dict(options[0])

    def _split(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        """gymnasium's batched info (arrays with `_key` masks) -> N per-env dicts."""
        keep = self.info_keys
        if keep is not None:
            info = {k: v for k, v in info.items() if k in keep or k.removeprefix("_") in keep}
        return _split_info(info, self.num_envs)


def _split_info(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, value in info.items():
        if key in _AUTORESET_KEYS or (key.startswith("_") and key[1:] in info):
            continue  # the autoreset entries are handled by step_wait; masks are not data
        mask = info.get(f"_{key}")
        members = range(n) if mask is None else np.flatnonzero(mask)
        if isinstance(value, dict):
            parts = _split_info(value, n)
            for i in members:
                out[i][key] = parts[i]
            continue
        for i in members:
            out[i][key] = _item(value[i])
    return out


def _item(value: Any) -> Any:
    """Numpy scalars as Python scalars (as a single env gives them); arrays copied."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.copy()
    return value


def _copy(obs: VecEnvObs) -> VecEnvObs:
    """Fresh arrays: SB3 keeps the last observation while the env may reuse its buffers."""
    if isinstance(obs, dict):
        return {k: np.array(v) for k, v in obs.items()}
    if isinstance(obs, tuple):
        return tuple(np.array(v) for v in obs)
    return np.array(obs)


__all__ = ["GymnasiumVecEnv"]
