"""A study: blocks of controllers x maneuvers x seeds x conditions, expanded to episodes.

A study file is TOML (or YAML with PyYAML installed)::

    name = "my-study"
    duration = 30.0            # optional: shorten every maneuver [s]; later kicks are dropped
    camera_scale = 1           # render every n-th pixel in the camera mode

    [controller_options.ppo]   # keyword arguments of a controller's constructor
    policy_dir = "runs/ppo"

    [[block]]
    name = "comparison"
    controllers = ["vi-ddp", "reference"]
    maneuvers = ["hover", "circle"]
    seeds = [0, 1, 2]
    observation_mode = ["camera"]      # the conditions: every list is one axis of the matrix
    navigation_errors = [true, false]

Conditions (`CONDITIONS`): observation_mode, navigation_errors, wind_speed [m/s],
wind_direction [deg] in [0, 360] (the heading the wind blows to, from north to east), turbulence,
planner_dt [s] in [0.01, 1] (the knot spacing of controllers whose constructor takes `dt`;
"default" keeps theirs, and for the others the axis collapses), planner_wind (true: planners
whose constructor takes `wind_model` plan with the load's drag in the estimated wind, their
default; false: in still air, the paper's model; for the others the axis collapses), latency
("off", "measured": the controller's own compute time delays its command, or a fixed number of
seconds),
randomization ("off", or "mass_length": the load's mass and the line's length drawn per
episode, `RANDOMIZATIONS`; the controllers' Task keeps the nominal values).

Each episode has a key: a hash of everything that decides its outcome, so an episode shared
by two blocks runs once and a resumed run finds what is done. The key does not hold the code
version: each row carries it (`store.code_version`), and the run directory refuses to mix
versions unless told to.

Controller options are checked at parse time against the controller's constructor (as
`make_controller` does), so a typo fails before any episode runs.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import inspect
import itertools
import json
import sys
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from slung_env.controllers import available_controllers, missing_requirement
from slung_env.env import DomainRandomization
from slung_env.evaluation._validation import boolean, choice, number_in
from slung_env.maneuvers import MANEUVER_NAMES
from slung_env.sensing.pipeline import SENSING_MODES

OBSERVATION_MODES = SENSING_MODES
TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")
LATENCY_MODES = ("off", "measured")
DEFAULT_DT = "default"
# E: the spread the learners train on (agents.train.RANDOMIZATION, without its wind): the
# nominal 4.4 kg and 14 m inside 2.5-6.0 kg and 12-16 m
RANDOMIZATIONS: dict[str, DomainRandomization | None] = {
    "off": None,
    "mass_length": DomainRandomization(load_mass=(2.5, 6.0), cable_length=(12.0, 16.0)),
}
BUILTIN_STUDIES = ("paper", "quick", "robustness", "obstacles")


def _wind_speed(field_name: str, value: Any) -> float:
    return number_in(field_name, value, 0.0, 30.0)  # [m/s] E: beyond 30 m/s nobody flies a load


def _wind_direction(field_name: str, value: Any) -> float:
    return number_in(field_name, value, 0.0, 360.0)  # [deg] the heading the wind blows to


PLANNER_DT_MIN = 0.01  # [s] 1200 knots over the planners' 12 s horizon


def _planner_dt(field_name: str, value: Any) -> float | str:
    if value is None or (isinstance(value, str) and value == DEFAULT_DT):
        return DEFAULT_DT
    try:  # [s] E: 10 knots/s at least; below 0.01 s the knots exhaust time and memory
        return number_in(field_name, value, PLANNER_DT_MIN, 1.0)
    except ValueError as err:
        raise ValueError(
            f"{err} (the planners' knots are horizon / dt, 1200 over the 12 s horizon at "
            f"{PLANNER_DT_MIN} s; their cycle time and memory grow with the knots, and 1e-6 s "
            "means 12 million knots: out of memory)"
        ) from None


def _latency(field_name: str, value: Any) -> float | str:
    if isinstance(value, str) and value in LATENCY_MODES:
        return value
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ValueError(
                f"{field_name}: expected 'off', 'measured' or seconds in [0, 1], got {value!r}"
            ) from None
    return number_in(field_name, value, 0.0, 1.0)  # [s] at most the env's one-step latency cap


CONDITIONS: dict[str, tuple[Any, Any]] = {  # name -> (default, validator)
    "observation_mode": ("camera", choice(OBSERVATION_MODES)),
    "navigation_errors": (True, boolean),
    "wind_speed": (0.0, _wind_speed),
    "wind_direction": (0.0, _wind_direction),
    "turbulence": ("none", choice(TURBULENCE_LEVELS)),
    "planner_dt": (DEFAULT_DT, _planner_dt),
    "planner_wind": (True, boolean),
    "latency": ("off", _latency),
    "randomization": ("off", choice(tuple(RANDOMIZATIONS))),
}


# EpisodeSpec fields added after runs were stored
LATER_FIELDS = {"wind_direction": 0.0, "planner_wind": True}


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode: everything that decides its outcome (JSON-able)."""

    controller: str
    maneuver: str
    seed: int
    observation_mode: str
    navigation_errors: bool
    wind_speed: float  # [m/s]
    turbulence: str
    planner_dt: float | str  # [s] or "default"
    latency: float | str  # "off", "measured" or [s]
    duration: float | None  # [s] or None: the maneuver's
    camera_scale: int
    controller_options: Mapping[str, Any] = field(default_factory=dict)
    randomization: str = "off"  # a key of RANDOMIZATIONS
    wind_direction: float = 0.0  # [deg] the heading the wind blows to, from north to east
    planner_wind: bool = True  # planners with `wind_model`: plan in the estimated wind

    @property
    def key(self) -> str:
        """A stable identifier: a hash of the canonical JSON of the spec (fields added later
        are left out at their default, so that earlier runs' episodes keep their keys)."""
        spec = self.to_dict()
        for name, default in LATER_FIELDS.items():
            if spec[name] == default:
                del spec[name]
        canonical = json.dumps(spec, sort_keys=True, separators=(",", ":"))
        return "ep-" + hashlib.sha1(canonical.encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["controller_options"] = dict(self.controller_options)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EpisodeSpec:
        return cls(**d)


@dataclass(frozen=True)
class Block:
    """One matrix of the study: the product of its axes."""

    name: str
    controllers: tuple[str, ...]
    maneuvers: tuple[str, ...]
    seeds: tuple[int, ...]
    conditions: Mapping[str, tuple[Any, ...]]  # every name of CONDITIONS -> its values

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "controllers": list(self.controllers),
            "maneuvers": list(self.maneuvers),
            "seeds": list(self.seeds),
            **{k: list(v) for k, v in self.conditions.items()},
        }


@dataclass(frozen=True)
class Study:
    """Blocks and the settings they share; `episodes()` expands it."""

    name: str
    blocks: tuple[Block, ...]
    duration: float | None = None  # [s]
    camera_scale: int = 1
    controller_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "duration": self.duration,
            "camera_scale": self.camera_scale,
            "controller_options": {k: dict(v) for k, v in self.controller_options.items()},
            "block": [b.to_dict() for b in self.blocks],
        }

    def block_episodes(self, block: Block) -> list[EpisodeSpec]:
        """The block's episodes in a fixed order; the dt and wind-model axes collapse for
        controllers without a `dt` or `wind_model` keyword."""
        out, seen = [], set()
        axes = [block.conditions[name] for name in CONDITIONS]
        for controller, maneuver, values, seed in itertools.product(
            block.controllers, block.maneuvers, itertools.product(*axes), block.seeds
        ):
            cond = dict(zip(CONDITIONS, values, strict=True))
            if not _accepts(controller, "dt"):
                cond["planner_dt"] = DEFAULT_DT
            if not _accepts(controller, "wind_model"):
                cond["planner_wind"] = True
            spec = EpisodeSpec(
                controller=controller,
                maneuver=maneuver,
                seed=seed,
                duration=self.duration,
                camera_scale=self.camera_scale,
                controller_options=dict(self.controller_options.get(controller, {})),
                **cond,
            )
            if spec.key not in seen:
                seen.add(spec.key)
                out.append(spec)
        return out

    def episodes(self) -> list[EpisodeSpec]:
        """Every distinct episode of the study, in block order."""
        out, seen = [], set()
        for block in self.blocks:
            for spec in self.block_episodes(block):
                if spec.key not in seen:
                    seen.add(spec.key)
                    out.append(spec)
        return out


def _accepts(controller: str, keyword: str) -> bool:
    """Whether the controller's constructor takes `keyword`."""
    cls = available_controllers()[controller].load()
    try:
        return keyword in inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return False


def check_controller_options(name: str, options: Mapping[str, Any]) -> None:
    """Refuse keywords that the controller's constructor does not take, as
    `slung_env.controllers.make_controller` does, without building the controller."""
    cls = available_controllers()[name].load()
    try:
        parameters = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return  # no signature to check against: the episode's set-up will tell
    if any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        return
    unknown = sorted(set(options) - set(parameters))
    if unknown:
        close = difflib.get_close_matches(unknown[0], list(parameters), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(
            f"{unknown[0]}: not an option of controller {name!r}{hint}; "
            f"allowed: {', '.join(parameters) or 'none'}"
        )


# ------------------------------------------------------------------------ parsing

STUDY_KEYS = ("name", "duration", "camera_scale", "controller_options", "block")
BLOCK_KEYS = ("name", "controllers", "maneuvers", "seeds", *CONDITIONS)


def _unknown_key(key: str, allowed: Sequence[str], where: str) -> ValueError:
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ValueError(f"{where}: unknown key {key!r}{hint}; allowed: {', '.join(allowed)}")


def _as_list(value: Any) -> list:
    return list(value) if isinstance(value, list | tuple) else [value]


def _names(values: Any, field_name: str) -> tuple[str, ...]:
    names = _as_list(values)
    for v in names:
        if not isinstance(v, str):
            raise ValueError(f"{field_name}: expected names (strings), got {v!r}")
    return tuple(dict.fromkeys(names))


def _seeds(values: Any, where: str) -> tuple[int, ...]:
    seeds = []
    for v in _as_list(values):
        if isinstance(v, str) and "-" in v.strip("-"):
            low, high = v.split("-", 1)
            try:
                span = range(int(low), int(high) + 1)
            except ValueError:
                span = None
            if span is not None:
                if not span:
                    raise ValueError(f"{where}seeds: the range {v!r} is empty ('a-b' needs a <= b)")
                if span.start < 0:
                    raise ValueError(f"{where}seeds: must be >= 0, got {v!r}")
                seeds.extend(span)
                continue
        if isinstance(v, bool) or not isinstance(v, int | str):
            raise ValueError(f"{where}seeds: expected integers >= 0 or ranges 'a-b', got {v!r}")
        try:
            s = int(v)
        except ValueError:
            raise ValueError(f"{where}seeds: expected integers >= 0 or 'a-b', got {v!r}") from None
        if s < 0:
            raise ValueError(f"{where}seeds: must be >= 0, got {s}")
        seeds.append(s)
    if not seeds:
        raise ValueError(f"{where}seeds: at least one seed is needed")
    return tuple(dict.fromkeys(seeds))


def parse_block(d: Mapping[str, Any], index: int = 0) -> Block:
    """A Block from a mapping (a study file's [[block]] table or the CLI's flags)."""
    if not isinstance(d, Mapping):
        raise ValueError(f"block {index + 1}: expected a table of keys, got {d!r}")
    where = f"block {index + 1} ({d.get('name', 'unnamed')!r}): "
    for key in d:
        if key not in BLOCK_KEYS:
            raise _unknown_key(key, BLOCK_KEYS, where.rstrip(": "))
    known = available_controllers()
    for required in ("controllers", "maneuvers"):
        if not _as_list(d.get(required, [])):
            raise ValueError(f"{where}{required}: at least one is needed")
    controllers = _names(d["controllers"], f"{where}controllers")
    for c in controllers:
        if c not in known:
            raise ValueError(
                f"{where}controllers: unknown {c!r}; registered: {', '.join(sorted(known))}"
            )
    missing = {c: missing_requirement(c) for c in controllers}
    missing = {c: why for c, why in missing.items() if why}
    if missing and len(missing) == len(controllers):
        reasons = "; ".join(f"{c}: {why}" for c, why in missing.items())
        raise ValueError(f"{where}controllers: none of them can run here ({reasons})")
    for c, why in missing.items():
        print(f"{where}controller {c!r} left out: {why}", file=sys.stderr)
    controllers = tuple(c for c in controllers if c not in missing)
    maneuvers = _names(d["maneuvers"], f"{where}maneuvers")
    for m in maneuvers:
        if m not in MANEUVER_NAMES:
            raise ValueError(f"{where}maneuvers: unknown {m!r}; known: {', '.join(MANEUVER_NAMES)}")
    conditions = {}
    for name, (default, check) in CONDITIONS.items():
        values = _as_list(d.get(name, [default]))
        if not values:
            raise ValueError(f"{where}{name}: at least one value is needed")
        conditions[name] = tuple(dict.fromkeys(check(where + name, v) for v in values))
    return Block(
        name=str(d.get("name", f"block{index + 1}")),
        controllers=controllers,
        maneuvers=maneuvers,
        seeds=_seeds(d.get("seeds", [0]), where),
        conditions=conditions,
    )


def parse_study(d: Mapping[str, Any], source: str = "study") -> Study:
    """A Study from a mapping (a parsed study file); errors name the key and the file."""
    try:
        for key in d:
            if key not in STUDY_KEYS:
                raise _unknown_key(key, STUDY_KEYS, "top level")
        blocks = d.get("block", [])
        if isinstance(blocks, Mapping):
            blocks = [blocks]
        if not isinstance(blocks, list | tuple):
            raise ValueError(f"block: expected [[block]] tables, got {blocks!r}")
        if not blocks:
            raise ValueError("block: a study needs at least one [[block]]")
        duration = d.get("duration")
        if duration is not None:
            duration = number_in("duration", duration, 0.0, 3600.0, open_low=True)
        scale = d.get("camera_scale", 1)
        if isinstance(scale, bool) or not isinstance(scale, int) or not 1 <= scale <= 8:
            raise ValueError(f"camera_scale: must be an integer in [1, 8], got {scale!r}")
        options = d.get("controller_options", {})
        if not isinstance(options, Mapping) or not all(
            isinstance(v, Mapping) for v in options.values()
        ):
            raise ValueError("controller_options: expected tables [controller_options.<name>]")
        known = available_controllers()
        for name in options:
            if name not in known:
                raise ValueError(
                    f"controller_options: unknown controller {name!r}; "
                    f"registered: {', '.join(sorted(known))}"
                )
            try:
                check_controller_options(name, options[name])
            except ValueError as err:
                raise ValueError(f"controller_options.{name}: {err}") from None
        return Study(
            name=str(d.get("name", "study")),
            blocks=tuple(parse_block(b, i) for i, b in enumerate(blocks)),
            duration=duration,
            camera_scale=scale,
            controller_options={k: dict(v) for k, v in options.items()},
        )
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None


def load_study(source: str | Path) -> Study:
    """A built-in study by name (`BUILTIN_STUDIES`) or a TOML/YAML study file."""
    if isinstance(source, str) and source in BUILTIN_STUDIES:
        text = resources.files("slung_env.evaluation").joinpath(f"studies/{source}.toml")
        return parse_study(tomllib.loads(text.read_text()), f"built-in study {source!r}")
    path = Path(source)
    if not path.is_file():
        raise ValueError(
            f"study: {str(source)!r} is neither a file nor a built-in study "
            f"({', '.join(BUILTIN_STUDIES)})"
        )
    text = path.read_text()
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            import yaml
        except ImportError:
            raise ValueError(
                f"{path.name}: YAML study files need PyYAML (pip install pyyaml); "
                "TOML needs nothing"
            ) from None
        data = yaml.safe_load(text)
    elif path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"{path.name}: not valid TOML: {err}") from None
    else:
        raise ValueError(f"{path.name}: a study file ends in .toml, .yaml or .yml")
    if not isinstance(data, Mapping):
        raise ValueError(f"{path.name}: expected a table of keys at the top level")
    return parse_study(data, path.name)
