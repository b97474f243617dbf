"""Runs a study's episodes on a backend and writes each one the moment it finishes.

Backends: "process" (default: local worker processes), "serial" (this process), "ray" (a Ray
cluster, `pip install -e ".[ray]"`). Workers only compute: an episode comes back as its row
and its trace columns, and this process writes both (`RunDirectory`), so a cluster needs no
shared disk and the results are the same on every backend for the same seeds (wall-clock
figures aside, `metrics.TIMING_METRICS`; and with latency "measured", whose trajectories
depend on the measured compute time).

Memory stays flat in the study's size: at most `2 x workers` episodes are in flight, and
nothing keeps a finished one.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv
from slung_env.evaluation.metrics import episode_metrics
from slung_env.evaluation.store import ExistingPolicy, RunDirectory
from slung_env.evaluation.study import DEFAULT_DT, EpisodeSpec, Study
from slung_env.evaluation.trace import TraceRecorder, write_trace

BACKENDS = ("process", "serial", "ray")
Result = tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any] | None]


def make_env(spec: EpisodeSpec) -> SlungLoadEnv:
    """The environment of an episode."""
    return SlungLoadEnv(
        spec.maneuver,
        duration=spec.duration,
        wind_speed=spec.wind_speed,
        turbulence=spec.turbulence,
        observation_mode=spec.observation_mode,
        navigation_errors=spec.navigation_errors,
        camera_scale=spec.camera_scale,
        charge_latency=spec.latency != "off",
    )


def _controller_options(spec: EpisodeSpec) -> dict[str, Any]:
    options = dict(spec.controller_options)
    if spec.planner_dt != DEFAULT_DT:
        options["dt"] = float(spec.planner_dt)
    return options


_WARM: set[tuple[str, str]] = set()


def _warm_up(spec: EpisodeSpec) -> None:
    """Load a controller's compiled code once per process, off the clock (first-call JIT
    and cache loading are not the controller's per-call compute time)."""
    tag = (spec.controller, repr(sorted(_controller_options(spec).items())))
    if tag in _WARM:
        return
    env = SlungLoadEnv(spec.maneuver, observation_mode="true", duration=spec.duration)
    controller = make_controller(spec.controller, **_controller_options(spec))
    obs, info = env.reset(seed=0)
    controller.reset(info["task"], obs, info)
    controller.act(obs, info)
    _WARM.add(tag)


def run_episode(spec_dict: dict[str, Any]) -> Result:
    """Fly one episode; returns (row, trace columns, controller description or None).

    A controller or simulator exception ends the episode with `failure` set (and its
    traceback in `error`), so one broken episode never stops a study.
    """
    spec = EpisodeSpec.from_dict(spec_dict)
    row: dict[str, Any] = {"key": spec.key, **spec.to_dict()}
    failure, error = "", ""
    t_start = time.perf_counter()
    try:
        _warm_up(spec)
        env = make_env(spec)
        controller = make_controller(spec.controller, **_controller_options(spec))
    except Exception as err:  # an episode that cannot start is a failed episode
        row.update(failure=f"setup: {type(err).__name__}: {err}", error=traceback.format_exc())
        return row, {}, None
    task = env.task
    steps = int(np.ceil(task.episode_length / env.dt - 1e-9))
    recorder = TraceRecorder(steps)
    t0 = time.perf_counter()
    try:
        obs, info = env.reset(seed=spec.seed)
        controller.reset(info["task"], obs, info)
        recorder.record_state(obs, info, task)
        for _ in range(steps):
            action = controller.act(obs, info)
            compute = controller.compute_time.samples[-1]
            if spec.latency != "off":
                env.charge_compute_time(compute if spec.latency == "measured" else spec.latency)
            obs, reward, terminated, truncated, info = env.step(action)
            recorder.record_step(action, compute, reward, info)
            recorder.record_state(obs, info, task)
            if terminated or truncated:
                failure = info["failure"]
                break
    except Exception as err:
        failure = f"{type(err).__name__}: {err}"
        error = traceback.format_exc()
    wall = time.perf_counter() - t0
    columns = recorder.columns()
    trim = (task.vehicle_mass + task.load_mass) * task.gravity
    kicks = [k.time for k in env.maneuver.kicks]
    metrics = episode_metrics(columns, kick_times=kicks, trim_force=trim)
    metrics["completed"] = not failure and metrics["duration_s"] >= task.episode_length - 1e-6
    metrics["wall_s"] = wall
    metrics["real_time_factor"] = metrics["duration_s"] / wall if wall > 0 else float("nan")
    mean_ms = metrics["compute_mean_ms"]
    metrics["controller_real_time_factor"] = 1e3 * env.dt / mean_ms if mean_ms > 0 else np.nan
    row.update(metrics, failure=failure, error=error, setup_s=t0 - t_start)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    describe = getattr(controller, "describe", None)
    return row, columns, describe() if callable(describe) else None


# ------------------------------------------------------------------------ backends


def _worker_init() -> None:
    # one core per worker: several torch or BLAS thread pools would fight over the cores
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"


def _bounded(
    items: Iterable[dict[str, Any]], submit: Callable, wait_one: Callable, window: int
) -> Iterator[Result]:
    """Keep at most `window` episodes in flight; yield results as they finish."""
    pending: list = []
    for item in items:
        pending.append(submit(item))
        if len(pending) >= window:
            result, pending = wait_one(pending)
            yield result
    while pending:
        result, pending = wait_one(pending)
        yield result


def _serial(items: Iterable[dict[str, Any]], workers: int, address: str | None):
    for item in items:
        yield run_episode(item)


def _process(items: Iterable[dict[str, Any]], workers: int, address: str | None):
    context = multiprocessing.get_context("spawn")  # no forked torch or numba threads

    def wait_one(pending):
        done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
        first = next(iter(done))
        return first.result(), [f for f in pending if f is not first]

    pool = cf.ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_init)
    try:
        yield from _bounded(items, lambda s: pool.submit(run_episode, s), wait_one, 2 * workers)
    finally:  # on Ctrl-C too: drop what has not started; the finished episodes are saved
        pool.shutdown(wait=True, cancel_futures=True)


def _ray(items: Iterable[dict[str, Any]], workers: int, address: str | None):
    try:
        import ray
    except ImportError:
        raise ValueError(
            'backend: "ray" needs Ray: pip install -e ".[ray]" (or pip install ray)'
        ) from None
    started = not ray.is_initialized()
    if started:
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address is None:
            kwargs["num_cpus"] = workers
        ray.init(address=address, **kwargs)
    remote = ray.remote(num_cpus=1, max_retries=1)(run_episode)
    env = {"env_vars": {v: "1" for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}}
    window = 2 * (workers if address is None else int(ray.cluster_resources().get("CPU", 1)))

    def wait_one(pending):
        done, rest = ray.wait(pending, num_returns=1)
        return ray.get(done[0]), rest

    try:
        submit = lambda s: remote.options(runtime_env=env).remote(s)  # noqa: E731
        yield from _bounded(items, submit, wait_one, window)
    finally:
        if started:
            ray.shutdown()


_BACKENDS = {"process": _process, "serial": _serial, "ray": _ray}


@dataclass(frozen=True)
class RunSummary:
    directory: Path
    outcome: str  # "new", "resumed", ...
    planned: int
    already_done: int
    ran: int
    failed: int


def run_study(
    study: Study,
    out: str | Path,
    *,
    backend: str = "process",
    workers: int | None = None,
    existing: ExistingPolicy = "refuse",
    ray_address: str | None = None,
    progress: bool = True,
) -> RunSummary:
    """Run every episode of `study` that `out` does not hold yet; see the module docstring."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: unknown {backend!r}; allowed: {', '.join(BACKENDS)}")
    if workers is None:
        workers = max(1, len(os.sched_getaffinity(0)))
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    run = RunDirectory(out)
    outcome = run.prepare(study, existing)
    plan = study.episodes()
    done = run.done_keys()
    todo = [e.to_dict() for e in plan if e.key not in done]
    already = len(plan) - len(todo)
    failed = 0
    described = set(run.controller_info())
    bar = tqdm(
        total=len(plan),
        initial=already,
        desc=f"slung-eval {study.name}",
        unit="episode",
        disable=not progress,
    )
    with bar:
        if todo and backend != "serial":
            workers = min(workers, len(todo))
        for row, columns, description in _BACKENDS[backend](iter(todo), workers, ray_address):
            if columns:
                write_trace(run.trace_path(row["key"]), columns)
            run.append_row(row)  # the commit point: after the trace is on disk
            if description is not None and row["controller"] not in described:
                run.write_controller_info(row["controller"], description)
                described.add(row["controller"])
            failed += bool(row.get("failure"))
            bar.set_postfix(failed=failed, refresh=False)
            bar.update()
    return RunSummary(run.path, outcome, len(plan), already, len(todo), failed)
