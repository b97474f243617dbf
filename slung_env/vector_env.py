"""SlungLoadVectorEnv: N slung-load environments stepped by one compiled call.

`gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)` builds it for
every registered id, with the same keyword arguments as `gym.make(id, **kwargs)`. Env i
behaves as the single env `SlungLoadEnv(**kwargs)` of a `SyncVectorEnv` with seed s + i:
the same observations, rewards, terminations, truncations and `info` (a dict of arrays with
`_key` masks, as `SyncVectorEnv` builds it), to round-off, through autoresets.

How: each env keeps a `SlungLoadEnv` for its resets (its `np_random`, the maneuver drawn,
`DomainRandomization`, the world's and the sensing's initial state and generators); the batch
copies that state into a structure of arrays (`slung_env.batch_kernel.BatchState`) and steps
all envs in one compiled, parallel call (`batch_kernel.step_all`), which draws each env's
random numbers from that env's own generators in the reference's order. Resets (one per
episode) run in Python; steps never do per-env Python.

Modes: "synthetic" and "true" observations. "camera" renders and searches a 1360 x 1024 frame
per env and step and is refused here: use `vectorization_mode="sync"` or "async" for it.
`charge_latency` needs a controller's compute time per call and is refused too.

Obstacles ("waypoint_ridge", "slalom", alone or in a mix): the compiled step measures each
env's clearance from its maneuver's obstacles with `body_clearance`'s kernels in its order
(bit for bit the single env's on the same truth) and terminates on a collision, as the single
env does; `info["clearance"]`, `info["clearance_body"]` and `info["clearance_obstacle"]` are
batched (inf, "" and "" without obstacles).

Autoreset: gymnasium's next-step mode (default) or same-step (`autoreset_mode=
AutoresetMode.SAME_STEP`, with `info["final_obs"]` and `info["final_info"]`).
A non-finite state, a failed load estimator, ground contact or a collision terminates only its
own env, with the reason in `info["failure"]`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numba
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba.typed import List

from slung_env import batch_kernel as bk
from slung_env.env import (
    LOOKAHEAD,
    REFERENCE_POSITION,
    REFERENCE_VELOCITY,
    SWING_ANGLES,
    SWING_RATES,
    SlungLoadEnv,
)
from slung_env.maneuvers.obstacles import BODIES
from slung_env.observation import (
    LOAD_POSITION,
    LOAD_VELOCITY,
    TIME,
    VEHICLE_ACCELERATION,
    VEHICLE_ATTITUDE,
    VEHICLE_POSITION,
    VEHICLE_VELOCITY,
    WIND_ESTIMATE,
    split_action,
)
from slung_env.sensing.load_estimator import LoadEstimator
from slung_env.sensing.navigation import NavigationSolution
from slung_env.sim.world import PART_NAMES, Truth

BATCH_MODES = ("synthetic", "true")
_TRUTH_FIELDS = tuple(f.name for f in dataclasses.fields(Truth))
_COST_TERMS = ("position", "velocity", "control")
_WORLD_ARRAYS = ("xv", "px", "pv", "xl", "fc_state", "pveh", "pfc", "pload", "tensions",
                 "last_acceleration", "pending", "wind_now", "hook_velocity_before")  # fmt: skip
_OBSERVED = (
    "time",
    "vehicle_position",
    "vehicle_velocity",
    "vehicle_acceleration",
    "vehicle_attitude",
    "load_position",
    "load_velocity",
    "swing_angles",
    "swing_rates",
    "wind_estimate",
)  # fmt: skip  (SensedState fields, obs_* in BatchState)
# the keys of a step's info that a reset's info lacks (the truth is in both)
_STEP_KEYS = ("cost", "saturated", "failure", "clearance", "clearance_body",
              "clearance_obstacle", "cable_tension", "slack", "frames", "detections",
              "detection", "compute_time", "wind_resets")  # fmt: skip
_ESTIMATOR_FAILURE = "the load estimator's covariance stopped being positive definite"


class SlungLoadVectorEnv(VectorEnv):
    """N `SlungLoadEnv`s in one structure of arrays; see the module docstring.

    Parameters
    ----------
    num_envs : int, >= 1
    autoreset_mode : AutoresetMode or str
        NEXT_STEP (gymnasium's default) or SAME_STEP.
    max_episode_steps : int or None
        gymnasium's TimeLimit per env (`gym.make_vec` passes the id's).
    num_threads : int or None
        Threads of the compiled step (numba's); None: numba's default, every core. 1 when the
        process's other work keeps the cores busy (numba's threads then wait on each other:
        measured 8 ms stalls per step on 2 busy cores).
    **kwargs
        `SlungLoadEnv`'s keyword arguments; `observation_mode` must be "synthetic" or "true".
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        num_threads: int | None = None,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        first = SlungLoadEnv(**kwargs)  # refuses what the single env refuses, in its words
        mode = first.observation_mode
        if mode not in BATCH_MODES:
            raise ValueError(
                f"observation_mode: the batched env supports {BATCH_MODES}, got {mode!r}; "
                "'camera' renders a frame per env and step: use gym.make_vec(..., "
                "vectorization_mode='sync') or 'async' for it"
            )
        if first.charge_latency:
            raise ValueError(
                "charge_latency: not supported by the batched env (it needs each "
                "controller call's compute time); use the single env"
            )
        if first.render_mode is not None:
            raise ValueError("render_mode: the batched env does not render; must be None")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode: must be one of {[m.value for m in AutoresetMode]} "
                f"(DISABLED is not supported), got {autoreset_mode!r}"
            ) from None
        if self.autoreset_mode == AutoresetMode.DISABLED:
            raise ValueError(
                "autoreset_mode: DISABLED is not supported; use NEXT_STEP or SAME_STEP"
            )
        if max_episode_steps is not None and not (
            isinstance(max_episode_steps, int | np.integer) and max_episode_steps >= 1
        ):
            raise ValueError(
                f"max_episode_steps: must be None or an integer >= 1, got {max_episode_steps!r}"
            )
        limit = numba.config.NUMBA_NUM_THREADS
        if num_threads is not None and not (
            isinstance(num_threads, int | np.integer) and 1 <= num_threads <= limit
        ):
            raise ValueError(
                f"num_threads: must be None or an integer in [1, {limit}], got {num_threads!r}"
            )
        self.num_threads = limit if num_threads is None else int(num_threads)
        self.num_envs = int(num_envs)
        self.envs = [first] + [SlungLoadEnv(**kwargs) for _ in range(self.num_envs - 1)]
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.max_episode_steps = max_episode_steps
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self.config = _config(first)
        # every task's obstacles in one table: task k's rows start at _obstacle_start[k]; their
        # names in the table's order with "" last (index -1: no obstacle)
        counts = np.array([len(t.obstacles) for t in first.tasks], dtype=np.int64)
        self._obstacle_count = counts
        self._obstacle_start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        names = [name for t in first.tasks for name in t.obstacles.names]
        self._obstacle_names = np.array([*names, ""], dtype=object)
        self._body_names = np.array([*BODIES, ""], dtype=object)  # index -1: ""
        n = self.num_envs
        self._obstacles = bk.BatchObstacles(
            table=np.ascontiguousarray(
                np.concatenate([t.obstacles.table for t in first.tasks]), dtype=np.float64
            ),
            start=np.zeros(n, dtype=np.int64),
            count=np.zeros(n, dtype=np.int64),
            clearance=np.full(n, np.inf),
            body=np.full(n, -1, dtype=np.int64),
            obstacle=np.full(n, -1, dtype=np.int64),
        )
        self._state = _allocate(first, self.num_envs, self.config)
        self._wind_rngs = List([np.random.default_rng(0) for _ in range(self.num_envs)])
        self._sensing_rngs = List([np.random.default_rng(0) for _ in range(self.num_envs)])
        self._task_index = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._reset_done = False

    # -- gymnasium API ----------------------------------------------------------------------

    @property
    def tasks(self) -> tuple:
        """The current episode's `Task` of every env (a maneuver mix draws one per reset)."""
        return tuple(env.task for env in self.envs)

    def get_attr(self, name: str) -> tuple:
        """The attribute `name` of every env's `SlungLoadEnv` (e.g. "task", "maneuver")."""
        if name.startswith("_"):
            raise ValueError(f"name: private attributes are not shared, got {name!r}")
        return tuple(getattr(env, name) for env in self.envs)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        """Reset every env: env i with seed + i (an int), seed[i] (a list) or fresh entropy."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"seed: a list must have num_envs={self.num_envs} entries, got {len(seeds)}"
                )
        infos: dict[str, Any] = {}
        for i in range(self.num_envs):
            _, info = self.envs[i].reset(seed=seeds[i], options=options)
            self._load(i)
            infos = self._add_info(infos, info, i)
        self._autoreset[:] = False
        self._reset_done = True
        return self._observations(), infos

    def step(self, actions):
        """Step every env by one guidance period; finished envs autoreset (see the module)."""
        if not self._reset_done:
            raise RuntimeError("step: call reset() first")
        n, s = self.num_envs, self._state
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (n, 9):
            raise ValueError(f"actions: expected shape ({n}, 9), got {actions.shape}")
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        active = ~self._autoreset if next_step else np.ones(n, dtype=bool)
        bad = np.flatnonzero(active & ~np.all(np.isfinite(actions), axis=1))
        if bad.size:
            try:
                split_action(actions[bad[0]])
            except ValueError as err:
                raise ValueError(f"env {bad[0]}: {err}") from None
        infos: dict[str, Any] = {}
        resets = np.flatnonzero(~active)
        for i in resets:
            _, info = self.envs[i].reset()
            self._load(i)
            infos = self._add_info(infos, info, i)
        t_new = (s.ticks + self.config.ticks_per_step) * self.config.control_period
        refs = self._step_references(t_new)
        numba.set_num_threads(self.num_threads)  # this batch's (the setting is per caller)
        bk.step_all(s, self.config, actions, active, *refs, self._wind_rngs, self._sensing_rngs)
        if self._obstacle_names.size > 1:  # some maneuver has obstacles: clearance, collisions
            bk.collide_all(s, self._obstacles, active)
        rewards = np.where(active, s.reward, 0.0)
        terminated = active & s.terminated
        truncated = active & s.truncated
        failures = self._failures(terminated)
        infos = self._merge(infos, self._step_info(active, failures))
        observations = self._observations()
        done = np.flatnonzero(terminated | truncated)
        if not next_step and done.size:
            infos = self._same_step_resets(done, observations, infos, failures)
            observations = self._observations()
        self._autoreset = (terminated | truncated) if next_step else np.zeros(n, dtype=bool)
        return observations, rewards, terminated, truncated, infos

    # -- the state ---------------------------------------------------------------------------

    def _load(self, i: int) -> None:
        """Copy env i's freshly reset `SlungLoadEnv` into the arrays."""
        env, s = self.envs[i], self._state
        world, sensing, truth, sensed = env._world, env._sensing, env._truth, env._sensed
        p = world.params
        for name in _WORLD_ARRAYS:  # the World's private arrays of the same names
            getattr(s, name)[i] = getattr(world, f"_{name}")
        s.node_mass[i] = p.cable.node_mass
        s.l0[i] = p.cable.segment_length
        s.k[i], s.c[i], s.drag[i] = world._k, world._c, world._drag
        s.half_weight[i] = 0.5 * p.cable.node_mass * p.gravity
        s.substeps[i], s.physics_dt[i] = world.substeps, world.physics_dt
        s.ticks[i], s.time[i] = world._ticks, world._time
        turbulence = world._wind.turbulence
        s.steady_wind[i] = world._wind.steady
        s.w20[i] = p.wind.w20_effective
        s.wind_cos[i], s.wind_sin[i] = turbulence._cos, turbulence._sin
        s.gust[i] = turbulence._z
        self._wind_rngs[i] = turbulence._rng
        kicks = env._kicks
        s.kick_count[i], s.kick_next[i] = len(kicks), 0
        for k, kick in enumerate(kicks):
            s.kick_time[i, k] = kick.time
            s.kick_velocity[i, k] = kick.velocity
        for name in _TRUTH_FIELDS:
            target = "truth_time" if name == "time" else name
            getattr(s, target)[i] = getattr(truth, name)
        nav = sensing.navigation
        s.nav_error[i], s.nav_bias[i] = nav.error_state, nav.bias
        s.ukf_x[i], s.ukf_P[i] = sensing.estimator.state, sensing.estimator.covariance
        s.wind_resets[i] = sensing.estimator.wind_resets
        s.snap_start[i] = s.snap_count[i] = s.pend_count[i] = 0
        s.next_capture[i] = 0.0
        s.frames[i] = s.detections[i] = 0
        s.detection[i] = 0.0
        self._sensing_rngs[i] = sensing.rng
        for name in _OBSERVED:
            getattr(s, f"obs_{name}")[i] = getattr(sensed, name)
        cost = env._running_cost(truth)
        s.cost[i] = [cost[k] for k in _COST_TERMS]
        s.elapsed_steps[i] = 0
        s.max_steps[i] = self.max_episode_steps or 0
        s.episode_length[i] = env.task.episode_length
        k = next(k for k, t in enumerate(env.tasks) if t is env.task)
        self._task_index[i] = k
        o = self._obstacles
        o.start[i], o.count[i] = self._obstacle_start[k], self._obstacle_count[k]

    def _groups(self):
        """(task, env indices) for every task in use."""
        for k, task in enumerate(self.envs[0].tasks):
            index = np.flatnonzero(self._task_index == k)
            if index.size:
                yield task, index

    def _step_references(self, t_new: np.ndarray):
        """Vehicle and load reference positions and velocities (N, 3) each at t_new (N,)."""
        out = [np.zeros((self.num_envs, 3)) for _ in range(4)]
        for task, index in self._groups():
            vehicle, load = task.vehicle_reference(t_new[index]), task.load_reference(t_new[index])
            out[0][index], out[1][index] = vehicle.position, vehicle.velocity
            out[2][index], out[3][index] = load.position, load.velocity
        return out

    def _observations(self) -> dict[str, np.ndarray]:
        """The batched observation dict (fresh arrays), as `SlungLoadEnv._observation`."""
        s = self._state
        n, k = self.num_envs, LOOKAHEAD.size
        ref_position, ref_velocity = np.empty((n, k, 3)), np.empty((n, k, 3))
        for task, index in self._groups():
            ref = task.load_reference(s.obs_time[index, None] + LOOKAHEAD)
            ref_position[index], ref_velocity[index] = ref.position, ref.velocity
        return {
            TIME: s.obs_time[:, None].copy(),
            VEHICLE_POSITION: s.obs_vehicle_position.copy(),
            VEHICLE_VELOCITY: s.obs_vehicle_velocity.copy(),
            VEHICLE_ACCELERATION: s.obs_vehicle_acceleration.copy(),
            VEHICLE_ATTITUDE: np.clip(s.obs_vehicle_attitude, -1.0, 1.0),
            LOAD_POSITION: s.obs_load_position.copy(),
            LOAD_VELOCITY: s.obs_load_velocity.copy(),
            SWING_ANGLES: np.clip(s.obs_swing_angles, -np.pi, np.pi),
            SWING_RATES: s.obs_swing_rates.copy(),
            REFERENCE_POSITION: ref_position,
            REFERENCE_VELOCITY: ref_velocity,
            WIND_ESTIMATE: s.obs_wind_estimate.copy(),
        }

    # -- info --------------------------------------------------------------------------------

    def _failures(self, terminated: np.ndarray) -> np.ndarray:
        """Per env the single env's `info["failure"]` text ("" when none), object (N,)."""
        s = self._state
        out = np.full(self.num_envs, "", dtype=object)
        for i in np.flatnonzero(terminated):
            status = int(s.status[i])
            if status == bk.STATUS_GROUND:
                out[i] = "ground contact"
            elif status == bk.STATUS_ESTIMATOR:
                out[i] = _ESTIMATOR_FAILURE
            elif status == bk.STATUS_COLLISION:
                body, obstacle = self._clearance_names(i)
                out[i] = f"collision: {body} with obstacle {obstacle!r}"
            elif status == bk.STATUS_BUFFER:
                raise RuntimeError(f"env {i}: a sensing buffer overflowed (a bug; please report)")
            else:
                out[i] = f"t = {s.time[i]:.3f} s: {PART_NAMES[status - 1]} became non-finite"
        return out

    def _clearance_names(self, i: int) -> tuple[str, str]:
        """Env i's clearance body and obstacle names, as `body_clearance` ("" without)."""
        o = self._obstacles
        local = int(o.obstacle[i])
        row = int(o.start[i]) + local if local >= 0 else -1
        return str(self._body_names[o.body[i]]), str(self._obstacle_names[row])

    def _step_info(self, active: np.ndarray, failures: np.ndarray) -> dict[str, Any]:
        """The stepped envs' info as `SyncVectorEnv` batches it (zeros / None elsewhere)."""
        s = self._state

        def masked(values: np.ndarray) -> np.ndarray:
            out = np.zeros_like(values)
            out[active] = values[active]
            return out

        truth = {}
        for name in _TRUTH_FIELDS:
            values = getattr(s, "truth_time" if name == "time" else name)
            truth[name], truth[f"_{name}"] = masked(values), active.copy()
        cost = {}
        for j, term in enumerate(_COST_TERMS):
            cost[term], cost[f"_{term}"] = masked(s.step_cost[:, j]), active.copy()
        failure = np.full(self.num_envs, None, dtype=object)
        failure[active] = failures[active]
        body = np.full(self.num_envs, None, dtype=object)  # None where not stepped
        obstacle = np.full(self.num_envs, None, dtype=object)
        o = self._obstacles
        if self._obstacle_names.size > 1:  # the names of the bodies and obstacles measured
            rows = np.where(o.obstacle >= 0, o.start + o.obstacle, -1)
            body[active] = self._body_names[o.body[active]]
            obstacle[active] = self._obstacle_names[rows[active]]
        else:  # no maneuver has obstacles: "" as the single env's
            body[active] = obstacle[active] = ""
        fields = {
            "truth": truth,
            "cost": cost,
            "saturated": masked(s.saturated),
            "failure": failure,
            "clearance": masked(o.clearance),  # inf without obstacles
            "clearance_body": body,
            "clearance_obstacle": obstacle,
            "cable_tension": masked(s.cable_tension),
            "slack": masked(np.any(s.cable_tension <= 0.0, axis=1)),
            "frames": masked(s.frames),
            "detections": masked(s.detections),
            "detection": masked(s.detection),
            "compute_time": np.zeros(self.num_envs),
            "wind_resets": masked(s.wind_resets),
        }
        info: dict[str, Any] = {}
        if not active.any():  # SyncVectorEnv makes a key only when some env has it
            return info
        for key, value in fields.items():
            info[key], info[f"_{key}"] = value, active.copy()
        return info

    def _merge(self, infos: dict[str, Any], step: dict[str, Any]) -> dict[str, Any]:
        """Reset envs' infos (already in `infos`) merged with the stepped envs' (`step`)."""
        for key, value in step.items():
            if key not in infos:
                infos[key] = value
            elif isinstance(value, dict):
                infos[key] = self._merge(infos[key], value)
            elif key.startswith("_"):
                infos[key] = infos[key] | value
            else:  # every value has its mask
                mask = step[f"_{key}"]
                infos[key][mask] = value[mask]
        return infos

    def _env_info(self, i: int, failures: np.ndarray) -> dict[str, Any]:
        """Env i's step info in the single env's form (for SAME_STEP's final_info)."""
        s = self._state
        truth = {}
        for name in _TRUTH_FIELDS:
            value = getattr(s, "truth_time" if name == "time" else name)[i]
            truth[name] = float(value) if name == "time" else np.array(value)
        body, obstacle = self._clearance_names(i)
        return {
            "truth": truth,
            "cost": {term: float(s.step_cost[i, j]) for j, term in enumerate(_COST_TERMS)},
            "saturated": int(s.saturated[i]),
            "failure": str(failures[i]),
            "clearance": float(self._obstacles.clearance[i]),
            "clearance_body": body,
            "clearance_obstacle": obstacle,
            "cable_tension": s.cable_tension[i].copy(),
            "slack": bool(np.any(s.cable_tension[i] <= 0.0)),
            "frames": int(s.frames[i]),
            "detections": int(s.detections[i]),
            "detection": s.detection[i].copy(),
            "compute_time": 0.0,
            "wind_resets": int(s.wind_resets[i]),
        }

    def _same_step_resets(self, done, observations, infos, failures) -> dict[str, Any]:
        """SAME_STEP: the finished envs' final obs and info, then their resets' info."""
        for i in done:
            final_obs = {key: value[i].copy() for key, value in observations.items()}
            final = {"final_obs": final_obs, "final_info": self._env_info(i, failures)}
            infos = self._add_info(infos, final, i)
            for key in _STEP_KEYS:  # SyncVectorEnv keeps only the reset's info for env i
                _unset(infos, key, i)
            _, info = self.envs[i].reset()
            self._load(i)
            infos = self._add_info(infos, info, i)
        for key in _STEP_KEYS:  # a key no env has any more is absent, as in SyncVectorEnv
            if key in infos and not infos[f"_{key}"].any():
                del infos[key], infos[f"_{key}"]
        return infos


def _unset(infos: dict[str, Any], key: str, i: int) -> None:
    """Remove env i's entry of infos[key] (a batched value or a batched dict of them)."""
    if key not in infos:
        return
    value = infos[key]
    if isinstance(value, dict):
        for inner in [k for k in value if not k.startswith("_")]:
            _unset(value, inner, i)
    else:
        value[i] = None if value.dtype == object else 0
    infos[f"_{key}"][i] = False


def _config(env: SlungLoadEnv) -> bk.BatchConfig:
    """What the envs share, from one configured single env."""
    wp, sp = env.world_params, env.sensing_params
    nav = sp.navigation
    cp = 1.0 / wp.controller.rate
    estimator = sp.estimator
    navigation = NavigationSolution(nav, np.random.default_rng(0))
    f = LoadEstimator(estimator).filter
    w = env.weights
    return bk.BatchConfig(
        guidance_period=env.guidance_period,
        control_period=cp,
        ticks_per_step=round(env.guidance_period / cp),
        delay_ticks=round(wp.command_delay / cp),
        held=wp.vehicle_mode == "held",
        gravity=wp.gravity,
        line_implicit=wp.line_integrator == "implicit",
        line_theta=float(wp.implicit_theta),
        sensing=env.observation_mode != "true",
        navigation_errors=bool(nav.enabled),
        nav_sigma=navigation.sigma,
        nav_tau=navigation.tau,
        nav_noise_density=nav.acceleration_noise_density,
        nav_gravity=nav.gravity,
        frame_period=sp.frame_period,
        latency=sp.latency,
        history=2.0 * (sp.latency + sp.frame_period),
        half_diagonal=float(
            0.5 * sp.radians_per_pixel * np.hypot(sp.camera.width, sp.camera.height)
        ),
        dropout=float(sp.dropout),
        noise_angle=float(sp.pixel_noise * sp.radians_per_pixel),
        hook_offset=np.asarray(wp.vehicle.hook_offset, dtype=np.float64),
        camera_offset=np.asarray(wp.vehicle.camera_offset, dtype=np.float64),
        ukf_Q=estimator.process_covariance(cp),
        ukf_R=np.array(f.R),
        ukf_Wm=np.array(f.points.Wm),
        ukf_Wc=np.array(f.points.Wc),
        ukf_scale=float(f.points._scale),
        ukf_length=estimator.length,
        ukf_gravity=estimator.gravity,
        ukf_exact=estimator.model == "exact",
        ukf_substeps=int(estimator.substeps),
        ukf_drag_per_mass=estimator.drag_per_mass,
        ukf_wind_decay=estimator.wind_decay(cp),
        ukf_wind_bound=float(estimator.wind_bound),
        ukf_wind_variance=float(estimator.initial_wind_sigma**2),
        ukf_wind_gate=float(estimator.wind_gate),
        weight_position=np.asarray(w.position, dtype=np.float64),
        weight_velocity=np.asarray(w.velocity, dtype=np.float64),
        weight_control=np.asarray(w.control, dtype=np.float64),
        trim=env._trim.copy(),
        speed_limit=env.command_limits.speed,
        horizontal_acceleration_limit=env.command_limits.horizontal_acceleration,
        vertical_acceleration_limit=env.command_limits.vertical_acceleration,
        position_bound=float(env.action_space.high[0]),
    )


def _allocate(env: SlungLoadEnv, n: int, c: bk.BatchConfig) -> bk.BatchState:
    """Zeroed arrays for n envs shaped after `env`'s configuration."""
    segments = env.world_params.cable.segments
    T, D = c.ticks_per_step, c.delay_ticks
    kicks = max(1, max(len(m.kicks) for m in env.maneuvers))
    history = int(np.ceil(c.history / c.control_period)) + T + 4
    m = c.ukf_Q.shape[0]  # the UKF's states: 4, or 6 with the wind
    pending = int(np.ceil((c.latency + c.guidance_period) / c.frame_period)) + 2
    shapes: dict[str, tuple] = {
        "xv": (17,), "px": (segments + 1, 3), "pv": (segments + 1, 3), "xl": (14,),
        "fc_state": (3,), "pveh": (26,), "pfc": (12,), "pload": (9,), "node_mass": (),
        "l0": (), "k": (), "c": (), "drag": (), "half_weight": (), "physics_dt": (),
        "forces": (segments + 1, 3), "tensions": (segments,), "R": (3, 3),
        "last_acceleration": (3,), "pending": (D, 9), "time": (), "steady_wind": (3,),
        "w20": (), "wind_cos": (), "wind_sin": (), "gust": (5,), "wind_now": (3,),
        "hook_velocity_before": (3,), "tick_hook_velocity": (T, 3), "tick_attitude": (T, 4),
        "winds": (T, 3), "commands": (T, 9), "queue": (T + D, 9), "kick_time": (kicks,),
        "kick_velocity": (kicks, 3), "truth_time": (), "vehicle_position": (3,),
        "vehicle_velocity": (3,), "vehicle_acceleration": (3,), "vehicle_attitude": (4,),
        "vehicle_rates": (3,), "hook_position": (3,), "hook_velocity": (3,),
        "load_position": (3,), "load_velocity": (3,), "load_attitude": (4,),
        "load_rates": (3,), "attachment_position": (3,), "cable_points": (segments + 1, 3),
        "cable_tension": (segments,), "swing_angles": (2,), "swing_rates": (2,),
        "vehicle_force": (3,), "nav_error": (3, 3), "nav_bias": (3,), "ukf_x": (m,),
        "ukf_P": (m, m), "snap_time": (history,), "snap_x": (history, m),
        "snap_P": (history, m, m), "snap_acceleration": (history, 3),
        "snap_velocity": (history, 3), "obs_wind_estimate": (3,),
        "pend_capture": (pending,), "pend_ready": (pending,), "pend_u": (pending, 3),
        "pend_attitude": (pending, 4), "next_capture": (), "detection": (3,),
        "obs_time": (), "obs_vehicle_position": (3,), "obs_vehicle_velocity": (3,),
        "obs_vehicle_acceleration": (3,), "obs_vehicle_attitude": (4,),
        "obs_load_position": (3,), "obs_load_velocity": (3,), "obs_swing_angles": (2,),
        "obs_swing_rates": (2,), "cost": (3,), "step_cost": (3,), "reward": (),
        "episode_length": (),
    }  # fmt: skip
    integers = (
        "substeps", "ticks", "kick_count", "kick_next", "snap_start", "snap_count",
        "pend_count", "frames", "detections", "saturated", "status", "elapsed_steps",
        "max_steps", "wind_resets",
    )  # fmt: skip
    booleans = ("pend_detected", "terminated", "truncated")
    arrays = {}
    for name in bk.BatchState._fields:
        if name in integers:
            arrays[name] = np.zeros(n, dtype=np.int64)
        elif name in booleans:
            shape = (pending,) if name == "pend_detected" else ()
            arrays[name] = np.zeros((n, *shape), dtype=np.bool_)
        else:
            arrays[name] = np.zeros((n, *shapes[name]))
    arrays["xv"][:, 6] = arrays["xl"][:, 6] = 1.0  # unit quaternions until the first reset
    return bk.BatchState(**arrays)
