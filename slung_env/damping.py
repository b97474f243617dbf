"""A classical swing-damping baseline ("damping") and its gain search (`slung-tune-damping`).

The law, in the learner's own action space (`slung_env.wrappers.offset_command`: an offset of
the vehicle reference position, the reference's velocity and acceleration), with the load's
horizontal errors from its reference now, e_p = (p_L - p_L,ref)_xy [m] and
e_v = (v_L - v_L,ref)_xy [m/s], read from the observation (the load estimate):

    position     = p_V,ref + clip_norm(k_p e_p + k_d e_v, OFFSET_BOUND)    (horizontal only)
    velocity     = v_V,ref - clip_norm(k_c e_v, VELOCITY_OFFSET_BOUND)     (horizontal only)
    acceleration = a_V,ref

p_V,ref, v_V,ref, a_V,ref: the Task's vehicle reference at the observation's time; the
vertical command is the reference's. With zero gains it is the reference follower (Sec. 7.1).

Why it damps: the flight controller's position loop (0.7 rad/s, damping 0.7) lags a command
by about 105 deg at the swing's 0.84 rad/s, so an offset along the load's position error
arrives nearly in phase against the load's velocity (damping); an offset along its velocity
error arrives nearly in phase with its position (little damping). A velocity command enters
the same loop with twice the weight of a position error (2 zeta wn against wn^2), so
+k_c e_v would act as 2 k_c more k_d; the term is therefore subtracted, where it reaches what
k_d >= 0 cannot (measured before the search: k_p = k_d = 0.5 cost 2,041 alone, 3,403 with
+0.25 e_v and 1,808 with -0.25 e_v, 40 s episodes, 8 seeds per maneuver).

`damping_command` is the one implementation, for any leading batch shape and a gain per row:
`DampingController` calls it per observation and `tune_damping` per `SlungLoadVectorEnv` batch.

The search (`tune_damping`, CLI `slung-tune-damping`): a coarse grid of (k_p, k_d, k_c), then a
refinement around its best, scored by the mean eq. 67 cost (minus the env's return) over
training episodes (every seed on every maneuver of hover, waypoint, circle), synthetic sensing
with navigation errors; a candidate with any failed episode is out. All candidates of a stage
fly as one batch per maneuver (a batch step costs about the same for 1 and 32 envs). The
winner and the reference follower are then flown on held-out seeds, full maneuvers. The record
is the shipped `damping_gains.json`.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from slung_env.controllers import ControllerBase
from slung_env.evaluation.store import atomic_write_text
from slung_env.maneuvers import ReferenceSample, Task
from slung_env.observation import LOAD_POSITION, LOAD_VELOCITY, TIME
from slung_env.units import FT

# [m] the learner's offset scale too (`slung_env.wrappers.OFFSET_SCALE` is this), so the law
# lives in the learner's action space; the flight controller's position loop (0.5 1/s x error,
# capped at max_speed 5 m/s) then asks at most 2.5 m/s for the offset, half its cap, leaving
# the rest for the vehicle's own tracking error
OFFSET_BOUND = 5.0
# [m/s] the fastest maneuver reference is 10 ft/s = 3.05 m/s (Sec. 7); 3.05 + 1.5 < 5 m/s,
# the flight controller's max_speed, so the commanded velocity is never saturated by the env
VELOCITY_OFFSET_BOUND = 1.5
# [-] the velocity command opposes the load's velocity error (module docstring: with + it
# would only add to k_d)
VELOCITY_COMMAND_SIGN = -1.0
GAINS_FILE = Path(__file__).with_name("damping_gains.json")
GAIN_FIELDS = ("position_gain", "velocity_gain", "velocity_command_gain")
MANEUVERS = ("hover", "waypoint", "circle")  # the training mix and the held-out maneuvers
TRAINING_SEEDS = tuple(range(32))  # the search's; each flies every maneuver (96 episodes)
HELDOUT_SEEDS = tuple(range(1000, 1010))  # never seen by the search; each flies every maneuver
# [s] tuning episodes: the hover's 5 ft/s kick (10 s) and 30 s of its decay, the way-point's
# whole transit (5-22 s) and 18 s of settling (2.4 swing periods), the circle's entry; the
# hover's second kick (50 s) is left to the held-out evaluation, which flies full maneuvers
TUNING_DURATION = 40.0
# the coarse grid: k_p [-] over [0, 1) (its range), k_d [s] up to 1 s (1.5 s doubled the cost
# in the exploration above), k_c [-] off or on (0.25: the exploration's best)
COARSE_GRID: dict[str, tuple[float, ...]] = {
    "position_gain": (0.0, 0.2, 0.4, 0.6, 0.8),
    "velocity_gain": (0.0, 0.25, 0.5, 1.0),
    "velocity_command_gain": (0.0, 0.25),
}
# refinement steps around the coarse winner: half the coarse spacing near it
REFINE_STEP: dict[str, float] = {
    "position_gain": 0.1,  # [-]
    "velocity_gain": 0.125,  # [s]
    "velocity_command_gain": 0.125,  # [-]
}
# [-] exclusive bound on k_p: a load at rest e off its reference asks for a vehicle offset
# k_p e, under which it then hangs; that static loop converges only for k_p < 1 (k_p = 1
# holds any offset, k_p > 1 runs away)
POSITION_GAIN_MAX = 1.0


@dataclass(frozen=True)
class DampingGains:
    """Gains of the law (module docstring).

    position_gain : k_p [-], in [0, 1) (the vehicle over a load at rest needs k_p < 1)
    velocity_gain : k_d [s], finite >= 0 (position offset per load velocity error)
    velocity_command_gain : k_c [-], finite >= 0 (velocity command against the load velocity
    error)
    """

    position_gain: float
    velocity_gain: float
    velocity_command_gain: float = 0.0

    def __post_init__(self) -> None:
        for name in GAIN_FIELDS:
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = float("nan")
            high = POSITION_GAIN_MAX if name == "position_gain" else np.inf
            if isinstance(value, bool) or not (np.isfinite(number) and 0.0 <= number < high):
                allowed = "[0, 1)" if name == "position_gain" else "[0, inf)"
                raise ValueError(f"{name}: must be a finite number in {allowed}, got {value!r}")
            object.__setattr__(self, name, number)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def as_tuple(self) -> tuple[float, float, float]:
        """(k_p, k_d, k_c): the positional gain arguments of `damping_command`."""
        return (self.position_gain, self.velocity_gain, self.velocity_command_gain)


def _clip_norm(v: np.ndarray, bound: float) -> np.ndarray:
    """v (..., 2) scaled down where its norm exceeds bound (direction kept)."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v * np.minimum(1.0, bound / np.maximum(norm, 1e-300))


def damping_command(
    obs: Mapping[str, np.ndarray],
    vehicle_reference: ReferenceSample,
    position_gain: ArrayLike,
    velocity_gain: ArrayLike,
    velocity_command_gain: ArrayLike = 0.0,
) -> np.ndarray:
    """The (..., 9) command [m, m/s, m/s^2] of the law for observations with any leading shape.

    obs: "load_position", "load_velocity" (..., 3) [m, m/s], the load estimate;
    "reference_position", "reference_velocity" (..., K, 3), the load reference, entry 0 now.
    vehicle_reference: the Task's vehicle reference at obs["time"], entries (..., 3).
    Gains k_p [-], k_d [s], k_c [-]: scalars or arrays of the leading shape (a gain per row);
    not checked here (`DampingGains` checks them).
    """
    load_ref_p = np.asarray(obs["reference_position"], dtype=np.float64)[..., 0, :2]
    load_ref_v = np.asarray(obs["reference_velocity"], dtype=np.float64)[..., 0, :2]
    e_p = np.asarray(obs[LOAD_POSITION], dtype=np.float64)[..., :2] - load_ref_p
    e_v = np.asarray(obs[LOAD_VELOCITY], dtype=np.float64)[..., :2] - load_ref_v
    k_p, k_d, k_c = (
        np.asarray(k, dtype=np.float64)[..., None]
        for k in (position_gain, velocity_gain, velocity_command_gain)
    )
    offset = _clip_norm(k_p * e_p + k_d * e_v, OFFSET_BOUND)
    velocity_offset = _clip_norm(VELOCITY_COMMAND_SIGN * k_c * e_v, VELOCITY_OFFSET_BOUND)
    position = np.array(vehicle_reference.position, dtype=np.float64)
    velocity = np.array(vehicle_reference.velocity, dtype=np.float64)
    position[..., :2] += offset
    velocity[..., :2] += velocity_offset
    acceleration = np.asarray(vehicle_reference.acceleration, dtype=np.float64)
    return np.concatenate([position, velocity, acceleration], axis=-1)


def load_gains(path: str | Path = GAINS_FILE) -> DampingGains:
    """The tuned gains of a `tune_damping` record (default: the shipped damping_gains.json)."""
    path = Path(path)
    try:
        record = json.loads(path.read_text())
        return DampingGains(**{k: record["gains"][k] for k in GAIN_FIELDS})
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"gains: {path} is not a readable gains record ({err!r})") from err


class DampingController(ControllerBase):
    """The swing-damping law as a controller (entry point "damping").

    Parameters
    ----------
    position_gain : k_p [-] in [0, 1); velocity_gain : k_d [s] >= 0;
    velocity_command_gain : k_c [-] >= 0. None: the tuned value of damping_gains.json.
    """

    name = "damping"

    def __init__(
        self,
        position_gain: float | None = None,
        velocity_gain: float | None = None,
        velocity_command_gain: float | None = None,
    ) -> None:
        super().__init__()
        given = dict(
            zip(GAIN_FIELDS, (position_gain, velocity_gain, velocity_command_gain), strict=True)
        )
        if any(v is None for v in given.values()):
            tuned = load_gains().as_dict()
            given = {k: tuned[k] if v is None else v for k, v in given.items()}
        self.gains = DampingGains(**given)

    def describe(self) -> dict[str, Any]:
        """What `slung-eval` records about this controller: its gains."""
        g = self.gains
        summary = (
            f"k_p {g.position_gain:g}, k_d {g.velocity_gain:g} s, k_c {g.velocity_command_gain:g}"
        )
        return {"gains": g.as_dict(), "summary": summary}

    def _reset_impl(self, task: Task, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        pass

    def _act_impl(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> np.ndarray:
        ref = self.task.vehicle_reference(float(obs[TIME][0]))
        return damping_command(obs, ref, *self.gains.as_tuple())


# -- the gain search -------------------------------------------------------------------------


def fly_batch(
    env,
    seeds: Sequence[int],
    gains: DampingGains | Sequence[DampingGains],
    step_callback: Callable[[], Any] | None = None,
) -> dict[str, np.ndarray]:
    """One episode per env of a `SlungLoadVectorEnv` under the law, env i with seeds[i] and
    gains[i] (or one DampingGains for all).

    Returns per env: "cost" (N,) eq. 67 (minus the return), "rms_xy" (N,) [m] horizontal load
    error from its reference on the truth (reset sample included, as slung-eval's rmse_xy_m),
    "failure" (N,) object ("" when none), "maneuver" (N,) object.
    """
    n = env.num_envs
    rows = [gains] * n if isinstance(gains, DampingGains) else list(gains)
    if len(seeds) != n or len(rows) != n:
        raise ValueError(
            f"seeds, gains: expected {n} each (one per env), got {len(seeds)}, {len(rows)}"
        )
    k = np.array([g.as_tuple() for g in rows], dtype=np.float64).T  # (3, N)
    obs, info = env.reset(seed=[int(s) for s in seeds])
    distinct: list[Task] = []  # equal Tasks (one per maneuver) share one reference call
    index = np.empty(n, dtype=np.intp)
    for i, task in enumerate(env.tasks):
        j = next((j for j, d in enumerate(distinct) if d is task or d == task), len(distinct))
        if j == len(distinct):
            distinct.append(task)
        index[i] = j
    groups_ = [(task, np.flatnonzero(index == j)) for j, task in enumerate(distinct)]

    def load_error_sq(truth: Mapping[str, np.ndarray]) -> np.ndarray:
        out = np.empty(n)
        for task, index in groups_:
            ref = task.load_reference(np.asarray(truth["time"])[index]).position
            out[index] = np.sum(np.square((truth["load_position"][index] - ref)[:, :2]), axis=1)
        return out

    cost, failure = np.zeros(n), np.full(n, "", dtype=object)
    squares, samples = load_error_sq(info["truth"]), np.ones(n)
    done = np.zeros(n, dtype=bool)
    position, velocity, acceleration = (np.zeros((n, 3)) for _ in range(3))
    while not done.all():
        t = obs[TIME][:, 0]
        for task, index in groups_:
            ref = task.vehicle_reference(t[index])
            position[index], velocity[index] = ref.position, ref.velocity
            acceleration[index] = ref.acceleration
        reference = ReferenceSample(position, velocity, acceleration)
        actions = damping_command(obs, reference, *k)
        obs, reward, terminated, truncated, info = env.step(actions)
        live = ~done
        cost[live] -= reward[live]
        squares[live] += load_error_sq(info["truth"])[live]
        samples[live] += 1
        ended = live & terminated
        failure[ended] = info["failure"][ended]
        done |= terminated | truncated
        if step_callback is not None:
            step_callback()
    maneuvers = np.array([m.name for m in env.get_attr("maneuver")], dtype=object)
    return {
        "cost": cost,
        "rms_xy": np.sqrt(squares / samples),
        "failure": failure,
        "maneuver": maneuvers,
    }


def _grid(axes: Mapping[str, Sequence[float]]) -> list[DampingGains]:
    """The Cartesian product of the per-gain value lists (a missing gain: 0)."""
    unknown = sorted(set(axes) - set(GAIN_FIELDS))
    if unknown:
        raise ValueError(f"grid: unknown gain {unknown[0]!r}; allowed: {', '.join(GAIN_FIELDS)}")
    values = [tuple(axes.get(name, (0.0,))) for name in GAIN_FIELDS]
    for name, v in zip(GAIN_FIELDS, values, strict=True):
        if not v:
            raise ValueError(f"grid: {name} has no values")
    return list(dict.fromkeys(DampingGains(*combo) for combo in itertools.product(*values)))


def _refinement(best: DampingGains, step: Mapping[str, float]) -> list[DampingGains]:
    """A 3 x 3 (k_p, k_d) patch at the best k_c, and k_c +- its step at the best (k_p, k_d),
    without the centre; points outside the gains' ranges are dropped."""
    b = best.as_dict()
    points = [
        {**b, "position_gain": b["position_gain"] + i * step["position_gain"],
         "velocity_gain": b["velocity_gain"] + j * step["velocity_gain"]}
        for i, j in itertools.product((-1, 0, 1), repeat=2) if (i, j) != (0, 0)
    ]  # fmt: skip
    name = "velocity_command_gain"
    points += [{**b, name: b[name] + i * step[name]} for i in (-1, 1)]
    out = []
    for point in points:
        try:
            out.append(DampingGains(**{k: round(v, 9) for k, v in point.items()}))
        except ValueError:
            continue  # outside the allowed range (a negative gain, k_p >= 1)
    return out


def _write_atomic(path: Path, record: dict) -> None:
    """Write the JSON beside its destination, fsync, then rename: never half a file."""
    atomic_write_text(path, json.dumps(record, indent=1) + "\n")


def _fly_candidates(
    candidates: Sequence[DampingGains],
    seeds: Sequence[int],
    maneuvers: Sequence[str],
    env_kwargs: Mapping[str, Any],
    desc: str,
    progress: bool,
) -> list[dict[str, Any]]:
    """Every candidate on every seed x maneuver: one `SlungLoadVectorEnv` batch per maneuver
    holding all candidates (row c * len(seeds) + j: candidate c, seed j, so every candidate
    meets the same noise). Per candidate: {maneuver: (cost (S,), rms_xy (S,) [m], failures)}."""
    from slung_env.vector_env import SlungLoadVectorEnv  # compiled kernels: only when flying

    n_seeds = len(seeds)
    out: list[dict[str, Any]] = [{} for _ in candidates]
    envs = {
        m: SlungLoadVectorEnv(len(candidates) * n_seeds, maneuver=m, **env_kwargs)
        for m in maneuvers
    }
    steps = sum(
        int(np.ceil(env.envs[0].task.episode_length / env.envs[0].dt - 1e-9))
        for env in envs.values()
    )
    with tqdm(total=steps, desc=desc, unit="step", disable=not progress) as bar:
        for m, env in envs.items():
            gains = [g for g in candidates for _ in range(n_seeds)]
            r = fly_batch(env, list(seeds) * len(candidates), gains, step_callback=bar.update)
            for c in range(len(candidates)):
                rows = slice(c * n_seeds, (c + 1) * n_seeds)
                failures = [
                    f"{m} seed {s}: {f}"
                    for s, f in zip(seeds, r["failure"][rows], strict=True) if f
                ]  # fmt: skip
                out[c][m] = (r["cost"][rows], r["rms_xy"][rows], failures)
    return out


def _score(candidates, flown, stage: str) -> list[dict[str, Any]]:
    """The search record's rows: gains, mean cost (None with any failed episode), per maneuver."""
    rows = []
    for gains, by in zip(candidates, flown, strict=True):
        failures = [f for _, _, fs in by.values() for f in fs]
        costs = np.concatenate([c for c, _, _ in by.values()])
        rows.append(
            {
                **gains.as_dict(),
                "stage": stage,
                "mean_cost": None if failures else round(float(np.mean(costs)), 3),
                "cost_by_maneuver": {m: round(float(np.mean(c)), 3) for m, (c, _, _) in by.items()},
                "failures": failures,
            }
        )
    return rows


def _best(rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    feasible = [r for r in rows if r["mean_cost"] is not None]
    return min(feasible, key=lambda r: r["mean_cost"]) if feasible else None


def _gains(row: Mapping[str, Any]) -> DampingGains:
    return DampingGains(**{k: row[k] for k in GAIN_FIELDS})


def tune_damping(
    out: str | Path | None = None,
    *,
    grid: Mapping[str, Sequence[float]] | None = None,
    refine: bool = True,
    seeds: Sequence[int] = TRAINING_SEEDS,
    heldout_seeds: Sequence[int] = HELDOUT_SEEDS,
    maneuvers: Sequence[str] = MANEUVERS,
    duration: float | None = TUNING_DURATION,
    observation_mode: str = "synthetic",
    navigation_errors: bool = True,
    progress: bool = True,
) -> dict[str, Any]:
    """Search the gains on training seeds, then fly the winner on held-out seeds (module doc).

    grid: per gain its coarse values (default COARSE_GRID; a missing gain is 0); refine: then
    a refinement around the coarse best (REFINE_STEP). Every seed flies every maneuver;
    duration [s] of the training episodes (None: the maneuvers' own); held-out episodes fly
    full maneuvers. Writes the record to `out` (atomically) if given and returns it.
    """
    seeds = [int(s) for s in seeds]
    heldout = [int(s) for s in heldout_seeds]
    if not seeds:
        raise ValueError("seeds: need at least one training seed")
    overlap = sorted(set(seeds) & set(heldout))
    if overlap:
        raise ValueError(f"heldout_seeds: must not overlap the training seeds; shared: {overlap}")
    maneuvers = tuple(maneuvers)
    if not maneuvers:
        raise ValueError("maneuvers: need at least one")
    grid = {
        k: [float(v) for v in vals] for k, vals in (COARSE_GRID if grid is None else grid).items()
    }
    candidates = _grid(grid)
    sensing = {"observation_mode": observation_mode, "navigation_errors": bool(navigation_errors)}
    train = {**sensing, "duration": duration}
    cpu0, wall0 = time.process_time(), time.perf_counter()
    flown = _fly_candidates(candidates, seeds, maneuvers, train, "coarse grid", progress)
    rows = _score(candidates, flown, "coarse")
    best = _best(rows)
    if best is None:
        raise RuntimeError("tune_damping: every candidate had a failed episode; see the grid")
    if refine:
        known = {_gains(r) for r in rows}
        patch = [g for g in _refinement(_gains(best), REFINE_STEP) if g not in known]
        if patch:
            flown = _fly_candidates(patch, seeds, maneuvers, train, "refinement", progress)
            rows += _score(patch, flown, "refinement")
        best = _best(rows)
    winner = _gains(best)
    record: dict[str, Any] = {
        "gains": winner.as_dict(),
        "training_cost": best["mean_cost"],
        "search": {
            "method": "coarse grid, then a refinement around its best" if refine else "grid",
            "grid": grid,
            "refinement_step": dict(REFINE_STEP) if refine else None,
            "score": "mean eq. 67 cost (minus the env's return) over the training episodes, "
            "every seed on every maneuver; a candidate with a failed episode is out",
            "seeds": seeds,
            "maneuvers": list(maneuvers),
            "duration_s": duration,
            **sensing,
            "velocity_command_sign": VELOCITY_COMMAND_SIGN,
            "cpu_s": round(time.process_time() - cpu0, 1),
            "wall_s": round(time.perf_counter() - wall0, 1),
        },
        "candidates": rows,
    }
    if heldout:
        cpu1 = time.process_time()
        record["heldout"] = heldout_evaluation(winner, heldout, maneuvers, sensing, progress)
        record["heldout"]["cpu_s"] = round(time.process_time() - cpu1, 1)
    if out is not None:
        _write_atomic(Path(out), record)
    return record


def heldout_evaluation(
    gains: DampingGains,
    seeds: Sequence[int],
    maneuvers: Sequence[str] = MANEUVERS,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """The law and the reference follower (zero gains: the same commands) on every seed x
    maneuver, full length, one batch per maneuver.

    Returns {"seeds", "maneuvers": {m: {"damping" | "reference": {"mean_cost", "rms_xy_ft"
    (mean over seeds of the episode RMS), "failures"}}}}.
    """
    kwargs = {"observation_mode": "synthetic", "navigation_errors": True, **(env_kwargs or {})}
    seeds = [int(s) for s in seeds]
    names = ("damping", "reference")
    both = [gains, DampingGains(0.0, 0.0, 0.0)]
    flown = _fly_candidates(both, seeds, maneuvers, kwargs, "held-out evaluation", progress)
    result: dict[str, Any] = {"seeds": seeds, "duration_s": "full maneuvers", **kwargs}
    result["maneuvers"] = {
        m: {
            name: {
                "mean_cost": round(float(np.mean(by[m][0])), 3),
                "rms_xy_ft": round(float(np.mean(by[m][1]) / FT), 4),
                "failures": by[m][2],
            }
            for name, by in zip(names, flown, strict=True)
        }
        for m in maneuvers
    }
    return result


# -- the CLI ---------------------------------------------------------------------------------


def _seeds(values: Sequence[str]) -> list[int]:
    """Integers and inclusive ranges like 0-31."""
    out: list[int] = []
    for v in values:
        low, sep, high = v.partition("-")
        try:
            out += list(range(int(low), int(high) + 1)) if sep and low else [int(v)]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"seeds: expected integers or a-b, got {v!r}"
            ) from None
    return out


def main(argv: list[str] | None = None) -> int:
    """slung-tune-damping: search the damping law's gains and write the record (JSON)."""
    parser = argparse.ArgumentParser(
        prog="slung-tune-damping",
        description="Grid-search the swing-damping law's gains on training seeds, evaluate the "
        "winner on held-out seeds, write the record (slung_env/damping_gains.json is the "
        "shipped one).",
    )
    parser.add_argument("--out", type=Path, required=True, help="the JSON record to write")
    parser.add_argument("--seeds", nargs="+", default=["0-31"], help="training seeds")
    parser.add_argument("--heldout-seeds", nargs="*", default=["1000-1009"])
    parser.add_argument("--maneuvers", nargs="+", default=list(MANEUVERS))
    parser.add_argument("--duration", type=float, default=TUNING_DURATION, help="[s] tuning")
    for name in GAIN_FIELDS:
        flag = "--" + name.replace("_", "-") + "s"
        parser.add_argument(flag, nargs="+", type=float, default=list(COARSE_GRID[name]))
    parser.add_argument("--no-refine", action="store_true", help="the coarse grid only")
    parser.add_argument("--observation-mode", choices=("synthetic", "true"), default="synthetic")
    parser.add_argument("--no-navigation-errors", action="store_true")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        seeds, heldout = _seeds(args.seeds), _seeds(args.heldout_seeds)
        grid = {name: getattr(args, name + "s") for name in GAIN_FIELDS}
        record = tune_damping(
            args.out,
            grid=grid,
            refine=not args.no_refine,
            seeds=seeds,
            heldout_seeds=heldout,
            maneuvers=args.maneuvers,
            duration=args.duration,
            observation_mode=args.observation_mode,
            navigation_errors=not args.no_navigation_errors,
            progress=not args.no_progress,
        )
    except (ValueError, argparse.ArgumentTypeError) as err:
        print(f"slung-tune-damping: error: {err}", file=sys.stderr)
        return 2
    g = record["gains"]
    print(
        f"gains: k_p {g['position_gain']:g}, k_d {g['velocity_gain']:g} s, "
        f"k_c {g['velocity_command_gain']:g}; training cost {record['training_cost']:.1f} "
        f"({len(record['candidates'])} candidates, {record['search']['cpu_s']} s CPU)"
    )
    for m, by in record.get("heldout", {}).get("maneuvers", {}).items():
        d, r = by["damping"], by["reference"]
        print(
            f"held-out {m}: cost {d['mean_cost']:.0f} vs reference {r['mean_cost']:.0f}, "
            f"load RMS {d['rms_xy_ft']:.2f} vs {r['rms_xy_ft']:.2f} ft"
        )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
