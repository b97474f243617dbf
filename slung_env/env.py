"""SlungLoadEnv: the slung-load benchmark as a Gymnasium environment.

The environment's spec is the class docstring (`help(SlungLoadEnv)`); the registered ids
and the TimeLimit that `gym.make` adds are in `make_time_limited`; `run_controller` flies a
`slung_env.controllers` controller through the shared episode loop (`slung_env.episode`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from slung_env.controllers import ControllerBase
from slung_env.episode import Latency, fly_episode
from slung_env.maneuvers import (
    MANEUVER_DEFAULTS,
    MANEUVER_NAMES,
    Kick,
    Task,
    body_clearance,
    make_maneuver,
)
from slung_env.objective import TrackingWeights, running_cost_terms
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
from slung_env.scene import camera_panel, render_scene
from slung_env.sensing.camera_sensor import CameraSensor
from slung_env.sensing.navigation import NavigationErrorParams
from slung_env.sensing.pipeline import LoadSensing, SensedState, SensingParams
from slung_env.sensing.wind_prior import line_pull_drag, wind_from_disturbance
from slung_env.sim.cable import CABLE_LENGTH_RANGE
from slung_env.sim.command_limits import command_limits
from slung_env.sim.lumped_drag import lumped_load_drag
from slung_env.sim.wind import WindParams
from slung_env.sim.world import SimulationError, Truth, World, WorldParams, physics_substeps

ObservationMode = Literal["true", "synthetic", "camera"]
OBSERVATION_MODES = ("camera", "synthetic", "true")
LOOKAHEAD = np.array([0.0, 1.0, 2.0, 4.0])  # [s] reference samples in the observation
SWING_ANGLES = "swing_angles"
SWING_RATES = "swing_rates"
REFERENCE_POSITION = "reference_position"
REFERENCE_VELOCITY = "reference_velocity"
POSITION_BOUND = 1e4  # [m] the commanded-position box; far beyond any maneuver
RESET_OPTIONS: tuple[str, ...] = ()  # the keys `reset(options=...)` accepts: none yet


@dataclass(frozen=True)
class DomainRandomization:
    """Uniform ranges (low, high) drawn at every reset for learners; None keeps the nominal.

    The Task (what a controller knows) keeps the nominal values: the controller must cope.
    """

    load_mass: tuple[float, float] | None = None  # [kg]
    cable_length: tuple[float, float] | None = None  # [m]
    wind_speed: tuple[float, float] | None = None  # [m/s], direction uniform in [0, 2 pi)

    def __post_init__(self) -> None:
        for name in ("load_mass", "cable_length", "wind_speed"):
            r = getattr(self, name)
            if r is None:
                continue
            low, high = (float(v) for v in r)
            if name == "cable_length":
                # CableParams' range: shorter lines leave the model (a 1e-6 m one hung the
                # world's step), see slung_env.sim.cable.CABLE_LENGTH_RANGE
                lo, hi = CABLE_LENGTH_RANGE
                if not (lo <= low <= high <= hi):
                    raise ValueError(
                        f"cable_length: expected a range (low, high) within [{lo}, {hi}] m "
                        f"(CableParams.length's) with low <= high, got {r!r}"
                    )
                continue
            minimum = 0.0 if name == "wind_speed" else 1e-9
            if not (np.isfinite(low) and np.isfinite(high) and minimum <= low <= high):
                raise ValueError(
                    f"{name}: expected a range (low, high) with {minimum} <= low <= high, got {r!r}"
                )

    def sample(self, rng: np.random.Generator, params: WorldParams) -> tuple[WorldParams, dict]:
        drawn: dict[str, float] = {}
        if self.load_mass is not None:
            drawn["load_mass"] = float(rng.uniform(*self.load_mass))
            params = dataclasses.replace(
                params, load=dataclasses.replace(params.load, mass=drawn["load_mass"])
            )
        if self.cable_length is not None:
            drawn["cable_length"] = float(rng.uniform(*self.cable_length))
            params = dataclasses.replace(
                params, cable=dataclasses.replace(params.cable, length=drawn["cable_length"])
            )
        if self.wind_speed is not None:
            drawn["wind_speed"] = float(rng.uniform(*self.wind_speed))
            drawn["wind_direction"] = float(rng.uniform(0.0, 2.0 * np.pi))
            wind = dataclasses.replace(
                params.wind, speed=drawn["wind_speed"], direction=drawn["wind_direction"]
            )
            params = dataclasses.replace(params, wind=wind)
        return params, drawn


class SlungLoadEnv(gym.Env):
    """SlungLoadEnv: the slung-load benchmark as a Gymnasium environment.

    A GTMax-class helicopter carries a 3.81 kg bucket on a 14 m nylon line (De La Torre,
    Theodorou and Johnson, Secs. 4, 7). Each step is one guidance period (0.1 s): the agent
    commands the vehicle trajectory that the vehicle's flight controller tracks (the paper's
    Fig. 7 architecture), and the world advances its 6-DOF vehicle, flexible line, rigid bucket
    and wind (`slung_env.sim`). Some maneuvers place obstacles (poles, walls) that the load, the
    line and the vehicle must not touch (`Task.obstacles`, docs/obstacles.md).

    ## Action Space
    `Box(9,)` float64: the vehicle's commanded position [m], velocity [m/s] and acceleration
    [m/s^2], NED, valid at the observation's time (the flight controller holds it over the step
    with its acceleration). Velocity and acceleration beyond the flight controller's limits
    (`Task.command_limits`: speed 5 m/s, horizontal acceleration 4.57 m/s^2, vertical 3.72 m/s^2;
    `slung_env.sim.command_limits`) are saturated, each limit hit counted in
    `info["saturated"]`; a non-finite entry raises ValueError.

    ## Observation Space
    `Dict` of float64 Boxes (see `slung_env.observation` for the keys controllers share):

    | key | shape | Type (Unit) | frame |
    |---|---|---|---|
    | time | (1,) | time since reset (s) | - |
    | vehicle_position | (3,) | navigation solution (m) | NED |
    | vehicle_velocity | (3,) | navigation solution (m/s) | NED |
    | vehicle_acceleration | (3,) | navigation solution (m/s^2) | NED |
    | vehicle_attitude | (4,) | unit quaternion body -> NED (-) | - |
    | load_position, load_velocity | (3,) | load estimate (m, m/s) | NED |
    | swing_angles, swing_rates | (2,) | theta_w, phi_w of Sec. 5.1 (rad, rad/s) | - |
    | wind_estimate | (3,) | horizontal air velocity at the load, z = 0 (m/s) | NED |
    | reference_position | (4, 3) | load reference now, 1, 2, 4 s ahead (m) | NED |
    | reference_velocity | (4, 3) | the same (m/s) | NED |

    `observation_mode`: "camera" (default, the paper's pipeline): the navigation solution with its
    errors and the load UKF fed by the white-disk detector on rendered frames (1360 x 1024, or
    smaller with `camera_scale`), one frame per 0.133 s with that latency
    (`slung_env.sensing.pipeline`); "synthetic": the same without rendering, the detector's
    geometric output plus pixel noise and drop-outs (fast, for training); "true": the truth (the
    paper's error-free Sec. 7.3). The truth is always in `info["truth"]`, never in the
    observation otherwise. `wind_estimate` is the load UKF's wind states (estimated from the
    load's drag, `slung_env.sensing.load_estimator`; zeros with
    `LoadEstimatorParams(estimate_wind=False)`), in "true" mode the true air velocity at the
    load (steady + gust; the steady wind at reset).

    ## Rewards
    reward = -(l(t) + l(t + dt)) / 2 * dt with l the running cost of eq. 67 on the TRUE state,
    `slung_env.objective`, paper weights read in ft and lbf; the terms are in `info["cost"]`.
    A failed step (the episode terminates) carries no extra penalty: its reward is minus the
    step's cost, or -1e6 if that cost is not finite (a simulator failure).

    ## Starting State
    Hovering with the load at rest at the maneuver's first reference point. In a steady wind
    the line starts at its static lean (the vehicle upwind, tilted into the wind, its
    disturbance observer at the steady pull), and the load filter's wind states start from
    the wind that observer implies (`slung_env.sensing.wind_prior`), as after a hover in that
    wind.

    ## Episode End
    Termination: ground contact of the vehicle or the load (z >= 0), a collision with one of
    the maneuver's obstacles (the load, the line or the vehicle in contact: `info["clearance"]`
    < 0; the maneuver's `clearance` margin is for the planners, not a failure), or a
    non-finite state (`info["failure"]` says which). Truncation: the env truncates itself at the
    first step at or after the maneuver's end (`episode_steps` steps, whatever `guidance_period`
    and `duration`); `gym.make` of a registered id adds a TimeLimit at that same step, so that
    `env.spec.max_episode_steps` tells it (the registered specs carry none). After either,
    `step` raises RuntimeError until `reset()`.

    `reset(seed=..., options=...)`: `options` must be None or a dict of `RESET_OPTIONS` keys
    (none yet, so {}); an unknown key raises ValueError naming it.

    ## Arguments
    Every argument but `maneuver` is keyword-only. Each is type-checked: a flag must be a bool
    (numpy's too; "off" is refused, not truthy), a name a str, a number a number; a wrong one
    raises ValueError naming the argument.

    | name | type | default | meaning |
    |---|---|---|---|
    | maneuver | str or tuple | "hover" | "hover", "waypoint", "circle", "waypoint_smooth", |
    | | | | "waypoint_fast", "waypoint_ridge" (over a wall), "slalom" (around poles); |
    | | | | a tuple of names: one is drawn at every reset |
    | kicks | tuple of Kick / None | None | override the maneuver's load kicks |
    | duration | float [s] / None | None | the episode's length; later kicks are dropped |
    | wind_speed | float [m/s] | 0.0 | steady wind speed |
    | wind_direction | float [rad] | 0.0 | the heading the wind blows TO, from north to east |
    | turbulence | str | "none" | Dryden level: "none", "light", "moderate", "severe" |
    | observation_mode | str | "camera" | "camera", "synthetic", "true" (see Observation Space) |
    | navigation_errors | bool | True | the navigation solution's errors; False: error-free |
    | camera_scale | int | 1 | render every n-th pixel (camera mode) |
    | guidance_period | float [s] | 0.1 | one step; a multiple of the flight controller's period |
    | world | WorldParams / None | None | the world's parameters (`slung_env.sim.world`) |
    | sensing | SensingParams / None | None | sensing parameters (`slung_env.sensing.pipeline`) |
    | randomization | DomainRandomization | None | ranges drawn at every reset: load mass, |
    | | | | line length, wind speed (None: nominal) |
    | charge_latency | bool | False | `charge_compute_time(s)` delays the next command by s |
    | render_mode | str or None | None | "rgb_array": the scene (top, side) and camera frame |

    ## info
    `reset` returns {"task": the Task (references, masses, line length: what a controller may
    know), "truth": the true state (`Truth` as a dict), "randomized": the values drawn by
    `randomization` ({} without)}. `step` returns:

    | key | meaning |
    |---|---|
    | truth | the true state after the step (`Truth` as a dict) |
    | cost | the step's eq. 67 terms, each integrated over the step: position, velocity, control |
    | saturated | the command limits hit (0-3): speed, horizontal, vertical acceleration |
    | failure | "" or why the episode terminated ("ground contact", "collision: load with |
    | | obstacle 'ridge'", the simulator's error) |
    | clearance | [m] the smallest clearance of load, line and vehicle from the obstacles (< 0: |
    | | contact; inf without obstacles; `slung_env.maneuvers.obstacles.body_clearance`) |
    | clearance_body | which has it: "load", "line" or "vehicle" ("" without obstacles) |
    | clearance_obstacle | the nearest obstacle's name ("" without obstacles) |
    | cable_tension | (segments,) [N] the line's segment tensions, hook first |
    | slack | whether a line segment is slack |
    | frames | camera frames processed since reset (count) |
    | detections | of them, those with a detection (count) |
    | detection | (3,) the last applied camera-to-lid unit vector (body frame); zeros before any |
    | compute_time | [s] the compute time charged for this step (`charge_compute_time`) |
    | wind_resets | resets of the diverged wind estimate since reset (count; 0 in "true" mode) |

    ## Version History
    - v0: first version. Since its release the vertical acceleration is limited too (3.72 m/s^2,
      counted in `saturated`, now 0-3); no shipped controller commands that much, so their
      results are unchanged and the version was kept.
    - v0, since: obstacles (docs/obstacles.md): the maneuvers "waypoint_ridge" and "slalom", the
      collision termination and the `clearance` info keys; the other maneuvers have none, so
      their episodes are unchanged.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        maneuver: str | tuple[str, ...] = "hover",
        *,
        kicks: tuple[Kick, ...] | None = None,
        duration: float | None = None,
        wind_speed: float = 0.0,
        wind_direction: float = 0.0,
        turbulence: str = "none",
        observation_mode: ObservationMode = "camera",
        navigation_errors: bool = True,
        camera_scale: int = 1,
        guidance_period: float = 0.1,
        world: WorldParams | None = None,
        sensing: SensingParams | None = None,
        randomization: DomainRandomization | None = None,
        charge_latency: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if isinstance(maneuver, str):
            names: tuple = (maneuver,)
        elif isinstance(maneuver, tuple | list):
            names = tuple(maneuver)
        else:
            raise ValueError(
                f"maneuver: must be a name or a tuple of names, got {type(maneuver).__name__} "
                f"{maneuver!r}"
            )
        for name in names or ("",):
            if not isinstance(name, str) or name not in MANEUVER_NAMES:
                raise ValueError(f"maneuver: unknown {name!r}; known: {', '.join(MANEUVER_NAMES)}")
        for flag, value in (
            ("navigation_errors", navigation_errors),
            ("charge_latency", charge_latency),
        ):
            # a truthy string ("off") would silently mean True
            if not isinstance(value, bool | np.bool_):
                raise ValueError(f"{flag}: must be a bool, got {type(value).__name__} {value!r}")
        for number, value in (("guidance_period", guidance_period), ("duration", duration)):
            if number == "duration" and value is None:
                continue
            if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
                raise ValueError(
                    f"{number}: must be a number of seconds, got {type(value).__name__} {value!r}"
                )
        for name, value, kind in (
            ("world", world, WorldParams),
            ("sensing", sensing, SensingParams),
            ("randomization", randomization, DomainRandomization),
        ):
            if value is not None and not isinstance(value, kind):
                raise ValueError(f"{name}: expected a {kind.__name__} or None, got {type(value)}")
        if not isinstance(observation_mode, str) or observation_mode not in OBSERVATION_MODES:
            raise ValueError(
                f"observation_mode: must be one of {OBSERVATION_MODES}, got {observation_mode!r}"
            )
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode: must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        if duration is not None and not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration: must be a finite number of seconds > 0, got {duration!r}")
        # several maneuvers: one is drawn at every reset (a training mix)
        self.maneuvers = tuple(_maneuver(name, kicks, duration) for name in names)
        self.maneuver = self.maneuvers[0]
        base = world or WorldParams()
        wind = WindParams(speed=wind_speed, direction=wind_direction, turbulence=turbulence)
        self.world_params = dataclasses.replace(base, wind=wind)
        physics_substeps(self.world_params)  # a world too fine to step: refused here already
        ticks = guidance_period * self.world_params.controller.rate
        if not (
            np.isfinite(guidance_period)
            and guidance_period > 0
            and abs(ticks - round(ticks)) < 1e-9
            and round(ticks) >= 1
        ):
            raise ValueError(
                f"guidance_period: must be a positive multiple of the flight controller's "
                f"period {1 / self.world_params.controller.rate} s, got {guidance_period!r}"
            )
        self.guidance_period = float(guidance_period)
        self.randomization = randomization
        sensing = sensing or SensingParams()
        navigation = sensing.navigation if navigation_errors else NavigationErrorParams.error_free()
        self.sensing_params = dataclasses.replace(
            sensing,
            camera=dataclasses.replace(sensing.camera, scale=camera_scale),
            navigation=navigation,
        )
        self.charge_latency = bool(charge_latency)
        self._compute_time = 0.0
        self._previous_command: np.ndarray | None = None
        self.observation_mode = observation_mode
        self.render_mode = render_mode
        p = self.world_params
        self.command_limits = command_limits(p.vehicle, p.controller, p.load, p.cable, p.gravity)
        self.tasks = tuple(
            Task.from_maneuver(
                m,
                vehicle_mass=p.vehicle.mass,
                load_mass=p.load.mass,
                # the guidance model's load point is the bucket's centre of mass
                cable_length=p.cable.length + p.load.attachment_height,
                gravity=p.gravity,
                guidance_period=self.guidance_period,
                attachment_offset=p.vehicle.hook_offset,
                load_drag=lumped_load_drag(p.load, p.cable),
                command_limits=self.command_limits,
            )
            for m in self.maneuvers
        )
        self.task = self.tasks[0]
        self.weights = TrackingWeights.paper()
        self._trim = np.array([0.0, 0.0, -(p.vehicle.mass + p.load.mass) * p.gravity])
        box3 = spaces.Box(-np.inf, np.inf, (3,), np.float64)
        self.observation_space = spaces.Dict(
            {
                TIME: spaces.Box(0.0, np.inf, (1,), np.float64),
                VEHICLE_POSITION: box3,
                VEHICLE_VELOCITY: box3,
                VEHICLE_ACCELERATION: box3,
                VEHICLE_ATTITUDE: spaces.Box(-1.0, 1.0, (4,), np.float64),
                LOAD_POSITION: box3,
                LOAD_VELOCITY: box3,
                SWING_ANGLES: spaces.Box(-np.pi, np.pi, (2,), np.float64),
                SWING_RATES: spaces.Box(-np.inf, np.inf, (2,), np.float64),
                REFERENCE_POSITION: spaces.Box(-np.inf, np.inf, (LOOKAHEAD.size, 3), np.float64),
                REFERENCE_VELOCITY: spaces.Box(-np.inf, np.inf, (LOOKAHEAD.size, 3), np.float64),
                WIND_ESTIMATE: box3,
            }
        )
        high = np.concatenate(
            [
                np.full(3, POSITION_BOUND),
                np.full(3, 3 * self.command_limits.speed),
                np.full(3, 3 * self.command_limits.horizontal_acceleration),
            ]
        )
        self.action_space = spaces.Box(-high, high, (9,), np.float64)
        self._world: World | None = None
        self._truth: Truth | None = None
        self._kicks: list[Kick] = []
        # "terminated" or "truncated" once the episode has ended: step refuses until reset
        self._ended = ""

    @property
    def dt(self) -> float:
        """The control step [s] (one guidance period)."""
        return self.guidance_period

    @property
    def episode_steps(self) -> int:
        """The steps of the longest episode: `step` truncates at the first time >= the
        maneuver's end (the longest maneuver of a mix)."""
        return max(
            int(np.ceil((t.episode_length - 1e-9) / self.guidance_period)) for t in self.tasks
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. `options`: None or a dict of RESET_OPTIONS (none yet: {})."""
        if options is not None:
            if not isinstance(options, dict):
                raise ValueError(f"options: must be None or a dict, got {type(options).__name__}")
            unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
            if unknown:
                allowed = ", ".join(RESET_OPTIONS) or "none (pass None or {})"
                raise ValueError(f"options: unknown key(s) {unknown}; allowed: {allowed}")
        super().reset(seed=seed)
        if len(self.maneuvers) > 1:
            choice = int(self.np_random.integers(len(self.maneuvers)))
            self.maneuver, self.task = self.maneuvers[choice], self.tasks[choice]
        world_seed = int(self.np_random.integers(0, 2**31 - 1))
        params, drawn = self.world_params, {}
        if self.randomization is not None:
            params, drawn = self.randomization.sample(self.np_random, params)
        self._world = World(params, seed=world_seed)
        sp = dataclasses.replace(self.sensing_params, mode=self.observation_mode)
        self._camera = None
        if self.observation_mode == "camera":
            self._camera = CameraSensor(
                sp.camera,
                sp.detector,
                params.vehicle.camera_offset,
                np.random.default_rng(world_seed + 2),
            )
        self._sensing = LoadSensing(
            sp,
            params.vehicle.hook_offset,
            params.vehicle.camera_offset,
            np.random.default_rng(world_seed + 1),
            camera_measure=self._camera,
        )
        self._previous_command = None
        self._compute_time = 0.0
        self._truth = self._world.reset(self.task.load_reference(0.0).position, seed=world_seed)
        self._kicks = list(self.maneuver.kicks)
        self._apply_kicks()
        self._sensed = self._sensing.reset(self._truth, self._true_wind(), self._wind_prior())
        self._ended = ""
        info = {"task": self.task, "truth": dataclasses.asdict(self._truth), "randomized": drawn}
        return self._observation(self._sensed), info

    def step(self, action):
        if self._world is None:
            raise RuntimeError("step: call reset() first")
        if self._ended:
            raise RuntimeError(
                f"step: the episode has ended ({self._ended}) at t = {self._truth.time:.3f} s; "
                "call reset() to start a new one"
            )
        command, saturated = self.command_limits.saturate(
            np.concatenate(split_action(action)), POSITION_BOUND
        )
        before = self._running_cost(self._truth)
        failure = ""
        try:
            truth = self._advance(command)
        except SimulationError as err:
            failure = str(err)
            truth = self._truth
        self._truth = truth
        if not failure:
            self._sensed = self._sensing.after_step(
                truth, self._world.last_ticks, self._true_wind()
            )
        self._apply_kicks()
        after = self._running_cost(self._truth)
        terms = {k: 0.5 * (before[k] + after[k]) * self.guidance_period for k in before}
        reward = -float(sum(terms.values()))
        ground = bool(self._truth.vehicle_position[2] >= 0 or self._truth.load_position[2] >= 0)
        truth = self._truth
        clearance, body, obstacle = body_clearance(
            self.task.obstacles, truth.vehicle_position, truth.hook_position, truth.load_position
        )
        collision = clearance < 0.0
        terminated = bool(failure) or ground or collision
        if ground and not failure:
            failure = "ground contact"
        if collision and not failure:
            failure = f"collision: {body} with obstacle {obstacle!r}"
        if failure:
            reward = -float(np.abs(reward)) if np.isfinite(reward) else -1e6
        info = {
            "truth": dataclasses.asdict(self._truth),
            "cost": terms,
            "saturated": saturated,
            "failure": failure,
            "cable_tension": self._truth.cable_tension,
            "slack": self._truth.slack,
            "clearance": float(clearance),
            "clearance_body": body,
            "clearance_obstacle": obstacle,
        }
        truncated = not terminated and self._truth.time >= self.task.episode_length - 1e-9
        self._ended = "terminated" if terminated else "truncated" if truncated else ""
        info["frames"], info["detections"] = self._sensed.frames, self._sensed.detections
        # the last applied measurement, camera -> lid unit vector (body); zeros before any
        detection = self._sensed.detection
        info["detection"] = np.zeros(3) if detection is None else np.array(detection)
        info["compute_time"] = self._compute_time  # charged for this step (charge_latency)
        info["wind_resets"] = self._sensed.wind_resets  # diverged wind estimates reset
        return self._observation(self._sensed), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """rgb_array: the scene view (top and side), `slung_env.scene`."""
        if self.render_mode is None or self._truth is None:
            return None
        t = self._truth.time
        scene = render_scene(
            self._truth,
            self.task.load_reference(t).position,
            self.task.vehicle_reference(t).position,
            t,
            self.task.obstacles,
        )
        if self._camera is None or self._camera.last_frame is None:
            return scene
        return np.hstack([scene, camera_panel(self._camera, scene.shape[0])])

    def charge_compute_time(self, seconds: float) -> None:
        """With `charge_latency`, the next command starts `seconds` late (rounded up to the
        flight controller's period, at most one step): meanwhile the previous one runs on."""
        if not (np.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds: must be a finite number >= 0, got {seconds!r}")
        self._compute_time = float(seconds)

    def _advance(self, command: np.ndarray) -> Truth:
        period, tick = self.guidance_period, 1.0 / self.world_params.controller.rate
        late = 0.0
        if self.charge_latency and self._previous_command is not None:
            late = min(np.ceil(self._compute_time / tick - 1e-9) * tick, period)
        if late > 0:
            self._world.step(_advanced(self._previous_command, period), late)
        truth = (
            self._world.step(_advanced(command, late), period - late)
            if late < period
            else (self._world.truth())
        )
        self._previous_command = command
        return truth

    # -- pieces -----------------------------------------------------------------------------

    def _wind_prior(self) -> np.ndarray:
        """The wind (2,) [m/s] the vehicle's own disturbance observer implies at the reset
        (`slung_env.sensing.wind_prior`): the load filter's first wind estimate."""
        p = self.world_params
        return wind_from_disturbance(
            self._world.disturbance_estimate(), p.vehicle, line_pull_drag(p.load, p.cable)
        )

    def _true_wind(self) -> np.ndarray | None:
        """The true air velocity (3,) [m/s] NED at the load, for the "true" mode's wind
        estimate: the world's last tick's wind (steady + gust, one vector for the whole
        system), the steady wind before the first step; None in the other modes."""
        if self.observation_mode != "true":
            return None
        world = self._world
        return world._wind.steady if world.last_ticks is None else world._wind_now

    def _apply_kicks(self) -> None:
        while self._kicks and self._kicks[0].time <= self._truth.time + 1e-9:
            self._world.set_load_velocity(self._kicks.pop(0).velocity)
            self._truth = self._world.truth()

    def _running_cost(self, truth: Truth) -> dict[str, float]:
        ref_v, ref_l = self.task.vehicle_reference(truth.time), self.task.load_reference(truth.time)
        q = np.concatenate([truth.vehicle_position, truth.load_position])
        v = np.concatenate([truth.vehicle_velocity, truth.load_velocity])
        q_ref = np.concatenate([ref_v.position, ref_l.position])
        v_ref = np.concatenate([ref_v.velocity, ref_l.velocity])
        terms = running_cost_terms(
            self.weights, q - q_ref, v - v_ref, truth.vehicle_force - self._trim
        )
        return {k: float(val) for k, val in terms.items()}

    def _observation(self, sensed: SensedState) -> dict[str, np.ndarray]:
        ref = self.task.load_reference(sensed.time + LOOKAHEAD)
        return {
            TIME: np.array([sensed.time]),
            VEHICLE_POSITION: np.array(sensed.vehicle_position, dtype=np.float64),
            VEHICLE_VELOCITY: np.array(sensed.vehicle_velocity, dtype=np.float64),
            VEHICLE_ACCELERATION: np.array(sensed.vehicle_acceleration, dtype=np.float64),
            VEHICLE_ATTITUDE: np.clip(sensed.vehicle_attitude, -1.0, 1.0),
            LOAD_POSITION: np.array(sensed.load_position, dtype=np.float64),
            LOAD_VELOCITY: np.array(sensed.load_velocity, dtype=np.float64),
            SWING_ANGLES: np.clip(sensed.swing_angles, -np.pi, np.pi),
            SWING_RATES: np.array(sensed.swing_rates, dtype=np.float64),
            REFERENCE_POSITION: np.asarray(ref.position, dtype=np.float64),
            REFERENCE_VELOCITY: np.asarray(ref.velocity, dtype=np.float64),
            WIND_ESTIMATE: np.array(sensed.wind_estimate, dtype=np.float64),
        }


def make_time_limited(**kwargs: Any) -> gym.Env:
    """The registered ids' entry point: `SlungLoadEnv(**kwargs)` in gymnasium's TimeLimit at
    `episode_steps`, the step at which the env truncates itself at the maneuver's end.

    Why not a `max_episode_steps` in the registration: a fixed count cannot follow the
    `guidance_period` and `duration` given to `gym.make` (0.05 s stopped the hover at 45 s of
    90, duration=120 was cut at 900 steps). Built here, the TimeLimit never cuts an episode
    short and `env.spec.max_episode_steps` tells the true length. The registered spec has no
    `max_episode_steps`, so `gym.make_vec(..., vectorization_mode="vector_entry_point")` gives
    the batch none: it truncates at the maneuver's end by itself, as the single env does.
    """
    env = SlungLoadEnv(**kwargs)
    return gym.wrappers.TimeLimit(env, env.episode_steps)


def _maneuver(name: str, kicks: tuple[Kick, ...] | None, duration: float | None):
    """The named maneuver with optional kicks and duration [s]; a shorter duration drops the
    kicks after it."""
    overrides: dict[str, Any] = {} if kicks is None else {"kicks": tuple(kicks)}
    if duration is not None:
        chosen = overrides.get("kicks", MANEUVER_DEFAULTS[name].kicks)
        overrides.update(
            duration=float(duration), kicks=tuple(k for k in chosen if k.time <= duration)
        )
    return make_maneuver(name, **overrides)


def _advanced(command: np.ndarray, tau: float) -> np.ndarray:
    """A held command (9,) advanced by tau [s] along its own constant-acceleration motion."""
    p, v, a = command[:3], command[3:6], command[6:]
    return np.concatenate([p + v * tau + 0.5 * a * tau * tau, v + a * tau, a])


def run_controller(
    env: SlungLoadEnv, controller: ControllerBase, seed: int = 0, latency: Latency = "measured"
):
    """One episode of `controller` in `env`; returns (observations, rewards, infos) lists.

    `latency` as in `slung_env.episode` (the one episode loop): by default each call's
    measured compute time is charged, which delays the command if the env has
    `charge_latency`.
    """
    observations, rewards, infos = [], [], []

    def first(obs, info):
        observations.append(obs)
        infos.append(info)

    def step(action, compute, reward, obs, info):
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)

    fly_episode(env, controller, seed=seed, latency=latency, on_reset=first, on_step=step)
    return observations, rewards, infos
