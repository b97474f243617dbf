"""Per-step traces of an episode: what is recorded, and how it is stored (columnar, atomic).

One `.npz` file per episode, one named array per column (`numpy.load(path)` reads it). Rows
are the env's steps: samples at t_k = k * period for k = 0..K (states, K+1 rows) and the K
steps between them (commands, rewards, compute times).

| column | shape | unit | what |
|---|---|---|---|
| time | (K+1,) | s | sample times |
| load_position, load_velocity | (K+1, 3) | m, m/s | TRUE load centre of mass, NED |
| load_reference_position, _velocity | (K+1, 3) | m, m/s | the maneuver's load reference |
| load_estimate_position, _velocity | (K+1, 3) | m, m/s | what the controller observed |
| vehicle_position, vehicle_velocity | (K+1, 3) | m, m/s | TRUE vehicle centre of mass |
| vehicle_reference_position | (K+1, 3) | m | the vehicle reference (load reference raised by L) |
| hook_position | (K+1, 3) | m | TRUE cable attachment on the vehicle |
| vehicle_force | (K+1, 3) | N | TRUE rotor thrust vector, NED |
| hook_tension | (K+1,) | N | top segment of the line |
| slack | (K+1,) | bool | some line segment carries no tension |
| command | (K, 9) | m, m/s, m/s^2 | the controller's command (position, velocity, acceleration) |
| compute_time | (K,) | s | wall time of each `act` call |
| reward | (K,) | - | the env's reward (minus the eq. 67 running cost over the step) |
| cost_position, cost_velocity, cost_control | (K,) | - | the eq. 67 terms over the step |
| saturated | (K,) | - | command entries the env saturated |
| clearance | (K,) | m | info["clearance"]: load, line, vehicle from obstacles (inf: none) |

A trace that cannot be read (not a zip, truncated, a column missing, a bad checksum) raises
`TraceError`, which names the file; `trace_problem` says what is wrong without raising.

Columns added after traces were first stored (`ADDED_COLUMNS`: "clearance") may be missing
from an older file: it stays valid, and `read_trace` fills them with the value they had then
(inf: no obstacles), so old run directories resume and report without re-running an episode.
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

STATE_COLUMNS = {  # name -> trailing shape, sampled at t_0..t_K
    "time": (),
    "load_position": (3,),
    "load_velocity": (3,),
    "load_reference_position": (3,),
    "load_reference_velocity": (3,),
    "load_estimate_position": (3,),
    "load_estimate_velocity": (3,),
    "vehicle_position": (3,),
    "vehicle_velocity": (3,),
    "vehicle_reference_position": (3,),
    "hook_position": (3,),
    "vehicle_force": (3,),
    "hook_tension": (),
    "slack": (),
}
STEP_COLUMNS = {  # name -> trailing shape, one per step between samples
    "command": (9,),
    "compute_time": (),
    "reward": (),
    "cost_position": (),
    "cost_velocity": (),
    "cost_control": (),
    "saturated": (),
    "clearance": (),
}
COST_TERMS = ("position", "velocity", "control")
# step columns that traces stored before them lack -> the value they stand for there
ADDED_COLUMNS = {"clearance": np.inf}  # no obstacle maneuver existed: nothing to clear


class TraceRecorder:
    """Fills preallocated columns for at most `max_steps` steps (no per-step allocation).

    record_state(obs, info, task) at t_0 and after every step; record_step(...) per step.
    """

    def __init__(self, max_steps: int) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {max_steps}")
        self._states = {k: np.full((max_steps + 1, *s), np.nan) for k, s in STATE_COLUMNS.items()}
        self._steps = {k: np.full((max_steps, *s), np.nan) for k, s in STEP_COLUMNS.items()}
        self.samples = 0
        self.steps = 0

    def record_state(self, obs: dict[str, np.ndarray], info: dict[str, Any], task) -> None:
        if self.samples >= self._states["time"].shape[0]:
            raise RuntimeError("TraceRecorder: more samples than max_steps + 1")
        k, s, truth = self.samples, self._states, info["truth"]
        t = float(truth["time"])
        load_ref, vehicle_ref = task.load_reference(t), task.vehicle_reference(t)
        s["time"][k] = t
        s["load_position"][k] = truth["load_position"]
        s["load_velocity"][k] = truth["load_velocity"]
        s["load_reference_position"][k] = load_ref.position
        s["load_reference_velocity"][k] = load_ref.velocity
        s["load_estimate_position"][k] = obs["load_position"]
        s["load_estimate_velocity"][k] = obs["load_velocity"]
        s["vehicle_position"][k] = truth["vehicle_position"]
        s["vehicle_velocity"][k] = truth["vehicle_velocity"]
        s["vehicle_reference_position"][k] = vehicle_ref.position
        s["hook_position"][k] = truth["hook_position"]
        s["vehicle_force"][k] = truth["vehicle_force"]
        tension = np.asarray(truth["cable_tension"])
        s["hook_tension"][k] = tension[0]
        s["slack"][k] = float(np.any(tension <= 0.0))
        self.samples += 1

    def record_step(
        self, command: np.ndarray, compute_time: float, reward: float, info: dict[str, Any]
    ) -> None:
        k, s = self.steps, self._steps
        s["command"][k] = command
        s["compute_time"][k] = compute_time
        s["reward"][k] = reward
        for term in COST_TERMS:
            s[f"cost_{term}"][k] = info["cost"][term]
        s["saturated"][k] = info["saturated"]
        s["clearance"][k] = info["clearance"]
        self.steps += 1

    def columns(self) -> dict[str, np.ndarray]:
        """The recorded part of every column (copies are not made)."""
        out = {k: v[: self.samples] for k, v in self._states.items()}
        out.update({k: v[: self.steps] for k, v in self._steps.items()})
        out["slack"] = out["slack"].astype(bool)
        out["saturated"] = out["saturated"].astype(np.int64)
        return out


def write_trace(path: Path, columns: dict[str, np.ndarray]) -> None:
    """Write the columns to `path` (.npz) atomically: a kill leaves the old file or none."""
    from slung_env.evaluation.store import atomic_write

    atomic_write(Path(path), lambda f: np.savez_compressed(f, **columns))


class TraceError(ValueError):
    """A trace file that cannot be read; the message names the file."""


_READ_ERRORS = (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile, zlib.error)


def trace_problem(path: Path) -> str | None:
    """None if the trace at `path` holds every column with good checksums, else what is wrong
    (naming the file). Reads the whole file once; loads no arrays."""
    path = Path(path)
    if not path.is_file():
        return f"{path}: trace missing"
    try:
        with zipfile.ZipFile(path) as archive:
            names = {n.removesuffix(".npy") for n in archive.namelist()}
            missing = sorted((set(STATE_COLUMNS) | set(STEP_COLUMNS)) - names - set(ADDED_COLUMNS))
            if missing:
                return f"{path}: unreadable trace (columns missing: {', '.join(missing)})"
            bad = archive.testzip()
            if bad is not None:
                return f"{path}: unreadable trace (bad checksum in {bad})"
    except _READ_ERRORS as err:
        return f"{path}: unreadable trace ({type(err).__name__}: {err})"
    return None


def read_trace(path: Path, columns: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The columns (default: all) of a trace file, loaded into memory (one episode); a file
    that cannot be read raises `TraceError` naming it. An `ADDED_COLUMNS` column an older file
    lacks is filled with its value, one per step."""
    path = Path(path)
    try:
        with np.load(path) as data:
            names = data.files
            wanted = [*names, *(k for k in ADDED_COLUMNS if k not in names)]
            out = {}
            for k in wanted if columns is None else columns:
                if k in ADDED_COLUMNS and k not in names:  # an older trace: its value then
                    out[k] = np.full(data["reward"].shape[0], ADDED_COLUMNS[k])
                else:
                    out[k] = data[k]
            return out
    except _READ_ERRORS as err:
        raise TraceError(f"{path}: unreadable trace ({type(err).__name__}: {err})") from None
