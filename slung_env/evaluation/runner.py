"""Runs a study's episodes on a backend and writes each one the moment it finishes.

Backends: "process" (default: local worker processes), "serial" (this process), "ray" (a Ray
cluster, `pip install -e ".[ray]"`). Workers only compute: an episode comes back as its row
and its trace columns, and this process writes both (`RunDirectory`), so a cluster needs no
shared disk and the results are the same on every backend for the same seeds (wall-clock
figures aside, `metrics.TIMING_METRICS`; and with latency "measured", whose trajectories
depend on the measured compute time).

Memory stays flat in the study's size: at most one episode per worker is in flight (two per
worker on Ray), and nothing keeps a finished one.

The process backend runs its own spawned workers (one BLAS/OpenMP thread each, set in their
environment before they start, so before numpy loads). A worker that dies mid-episode (killed,
out of memory) fails that episode, with the signal in its row, and is replaced; the study goes
on. Each worker polls its parent pid and exits when the main process is gone, so a killed run
leaves no workers (nor, once they are gone, multiprocessing's resource tracker).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing import connection as mp_connection
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv
from slung_env.episode import fly_episode
from slung_env.evaluation import store
from slung_env.evaluation.metrics import episode_metrics
from slung_env.evaluation.store import ExistingPolicy, RunDirectory, ended_by_environment
from slung_env.evaluation.store import failed as failed_row
from slung_env.evaluation.study import DEFAULT_DT, RANDOMIZATIONS, EpisodeSpec, Study
from slung_env.evaluation.trace import TraceRecorder, write_trace

BACKENDS = ("process", "serial", "ray")
Result = tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any] | None]


def make_env(spec: EpisodeSpec) -> SlungLoadEnv:
    """The environment of an episode."""
    return SlungLoadEnv(
        spec.maneuver,
        duration=spec.duration,
        wind_speed=spec.wind_speed,
        wind_direction=float(np.deg2rad(spec.wind_direction)),
        turbulence=spec.turbulence,
        observation_mode=spec.observation_mode,
        navigation_errors=spec.navigation_errors,
        camera_scale=spec.camera_scale,
        charge_latency=spec.latency != "off",
        randomization=RANDOMIZATIONS[spec.randomization],
    )


def _controller_options(spec: EpisodeSpec) -> dict[str, Any]:
    options = dict(spec.controller_options)
    if spec.planner_dt != DEFAULT_DT:
        options["dt"] = float(spec.planner_dt)
    if not spec.planner_wind:
        options["wind_model"] = False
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
    row: dict[str, Any] = {"key": spec.key, **spec.to_dict(), "code_version": store.code_version()}
    failure, error = "", ""
    t_start = time.perf_counter()
    try:
        _warm_up(spec)
        env = make_env(spec)
        controller = make_controller(spec.controller, **_controller_options(spec))
    except Exception as err:  # an episode that cannot start is a failed episode
        row.update(failure=f"setup: {type(err).__name__}: {err}", error=traceback.format_exc())
        row["trace"] = False
        return row, {}, None
    task = env.task
    recorder = TraceRecorder(env.episode_steps)  # the env truncates at that step
    t0 = time.perf_counter()

    def step(action, compute, reward, obs, info):
        recorder.record_step(action, compute, reward, info)
        recorder.record_state(obs, info, task)

    try:
        end = fly_episode(
            env,
            controller,
            seed=spec.seed,
            latency=spec.latency,
            on_reset=lambda obs, info: recorder.record_state(obs, info, task),
            on_step=step,
        )
        failure = end.info["failure"]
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
    row.update(metrics, failure=failure, error=error, setup_s=t0 - t_start, trace=True)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    describe = getattr(controller, "describe", None)
    return row, columns, describe() if callable(describe) else None


# ------------------------------------------------------------------------ backends


THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
WATCHDOG_PERIOD = 0.25  # [s] how often a worker checks that the main process still lives


@contextlib.contextmanager
def _one_thread_each() -> Iterator[None]:
    """Set the BLAS/OpenMP thread variables to 1 while workers are spawned: a spawned process
    inherits the environment at exec, before it imports numpy (setting them in the worker is
    too late: unpickling its target imports numpy first)."""
    saved = {v: os.environ.get(v) for v in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        yield
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


def _watch_parent(parent: int) -> None:
    """Exit this worker when the main process is gone (its parent pid changes)."""
    while os.getppid() == parent:
        time.sleep(WATCHDOG_PERIOD)
    os._exit(1)


def _worker_main(conn, parent: int) -> None:
    """A spawned worker: run the episodes that come through `conn` and send back their
    results, until None, the pipe closes or the main process dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        conn.send(run_episode(spec))


class _Worker:
    """One spawned worker process and the episode it is flying (None: idle)."""

    def __init__(self, context) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, os.getpid()), daemon=True)
        with _one_thread_each():
            self.process.start()
        child.close()
        self.spec: dict[str, Any] | None = None

    def result(self) -> Result | None:
        """The finished episode's result, or None if the worker died."""
        try:
            return self.conn.recv()
        except (EOFError, OSError):
            return None

    def death(self) -> str:
        self.process.join(timeout=5)
        code = self.process.exitcode
        if code is not None and code < 0:
            name = signal.Signals(-code).name
            why = " (out of memory? the kernel's OOM killer sends SIGKILL)" if code == -9 else ""
            return f"worker died: killed by {name}{why}"
        return f"worker died: exit code {code}"

    def stop(self) -> None:
        self.conn.close()
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)


def _dead_worker_row(spec_dict: dict[str, Any], failure: str, pid: int | None) -> Result:
    spec = EpisodeSpec.from_dict(spec_dict)
    row = {"key": spec.key, **spec.to_dict(), "code_version": store.code_version(),
           "failure": failure, "error": "", "trace": False,
           "worker": f"{socket.gethostname()}:{pid}"}  # fmt: skip
    return row, {}, None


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
    """Spawned worker processes, one episode each at a time. A worker that dies (killed, out
    of memory) fails its episode and is replaced; workers exit when this process dies."""
    context = multiprocessing.get_context("spawn")  # no forked torch or numba threads
    items = iter(items)
    pool: list[_Worker] = []

    def assign(worker: _Worker) -> None:
        worker.spec = next(items, None)
        if worker.spec is not None:
            worker.conn.send(worker.spec)

    try:
        for _ in range(workers):
            pool.append(_Worker(context))
            assign(pool[-1])
        while busy := [w for w in pool if w.spec is not None]:
            ready = set(mp_connection.wait([w.conn for w in busy]))
            for i, worker in enumerate(pool):
                if worker.spec is None or worker.conn not in ready:
                    continue
                result = worker.result()
                if result is None:  # the worker died: its episode failed, a new one goes on
                    failure = worker.death()
                    result = _dead_worker_row(worker.spec, failure, worker.process.pid)
                    worker.stop()
                    pool[i] = worker = _Worker(context)
                yield result
                assign(worker)
    finally:  # on Ctrl-C too: drop what has not finished; the finished episodes are saved
        for worker in pool:
            worker.stop()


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
    env = {"env_vars": dict.fromkeys(THREAD_VARIABLES, "1")}  # set before the worker starts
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
    failed: int  # of those that ran
    kept_failed: int = 0  # failed in an earlier session and kept (`keep_failed`)
    # of the study's episodes, those the environment ended early (collisions, ground contact):
    # results, not failures (store.ended_by_environment)
    ended_by_environment: int = 0

    @property
    def failed_total(self) -> int:
        return self.failed + self.kept_failed


def run_study(
    study: Study,
    out: str | Path,
    *,
    backend: str = "process",
    workers: int | None = None,
    existing: ExistingPolicy = "refuse",
    ray_address: str | None = None,
    progress: bool = True,
    keep_failed: bool = False,
) -> RunSummary:
    """Run every episode of `study` that `out` does not hold yet; see the module docstring.

    Holds the run directory's lock throughout (a second writer is refused). Failed episodes,
    and those whose trace is missing or unreadable, run again unless `keep_failed` (which
    keeps the failed ones); an episode the environment ended (a collision, ground contact) is
    a result and does not. `failed` counts the failed episodes of the study after the run
    (the kept ones included)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: unknown {backend!r}; allowed: {', '.join(BACKENDS)}")
    if workers is None:
        workers = max(1, len(os.sched_getaffinity(0)))
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    run = RunDirectory(out)
    with run.lock():
        outcome = run.prepare(study, existing)
        return _run_locked(study, run, outcome, backend, workers, ray_address, progress,
                           keep_failed)  # fmt: skip


def _run_locked(study, run, outcome, backend, workers, ray_address, progress, keep_failed):
    plan = study.episodes()
    done = run.done_keys(keep_failed=keep_failed)
    todo = [e.to_dict() for e in plan if e.key not in done]
    already = len(plan) - len(todo)
    kept_failed = sum(failed_row(r) for r in run.rows() if r["key"] in done)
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
            failed += failed_row(row)
            bar.set_postfix(failed=failed, refresh=False)
            bar.update()
    keys = {e.key for e in plan}
    ended = sum(ended_by_environment(r) for r in run.rows() if r["key"] in keys)
    return RunSummary(run.path, outcome, len(plan), already, len(todo), failed, kept_failed, ended)
