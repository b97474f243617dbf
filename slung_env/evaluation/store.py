"""The run directory: the study, the versions, one row per finished episode, the traces.

    DIR/study.json       the study as run (normalized)
    DIR/plan.json        every episode: its key, seed and spec
    DIR/versions.json    Python, packages, platform and git commit of every session
    DIR/episodes.jsonl   one JSON row per finished episode, appended when it finishes
    DIR/traces/KEY.npz   its per-step trace (columnar, `slung_env.evaluation.trace`)
    DIR/controllers/     what controllers tell about themselves (e.g. a learning curve)
    DIR/report/          `slung-eval report DIR`

    DIR/.lock            held (flock) by the one process that writes: pid, host, start, command

Provenance: every row carries the code version (`code_version`: package version, git commit,
dirty flag); a directory holding rows of another version is refused unless the caller says
"resume" explicitly, and the report lists the versions it holds. The episode key (the spec's
hash) does not include the version.

Crash safety: a trace is written to a temporary file, fsync'ed and renamed, and the directory
fsync'ed (`atomic_write`); the row, one line written
with a single `write` and fsync'ed, is the commit point. On resume a torn last line is cut
off, and an episode counts as done only if its row is there, it did not fail (unless failed
episodes are kept) and its trace reads back; otherwise it runs again and its new row, appended,
supersedes the old one (the last row of a key wins). A line that is not a row (not a JSON
object with a key, or not UTF-8) is named on stderr and skipped, so its episode runs again.

One writer at a time: `lock()` takes an exclusive `fcntl.flock` on DIR/.lock for the run's
life (the kernel drops it when the process dies, even by SIGKILL); a second writer is refused
with the holder's pid, host, start time and command. Readers (the report) take no lock.
flock is local to one machine: on a network file system two hosts may not see each other's
lock.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import json
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any, BinaryIO, Literal

from slung_env.evaluation.study import Study

STUDY, PLAN, VERSIONS, EPISODES = "study.json", "plan.json", "versions.json", "episodes.jsonl"
LOCK = ".lock"
TRACES, CONTROLLERS, REPORT = "traces", "controllers", "report"
PACKAGES = (
    "slung-load-benchmark",
    "numpy",
    "scipy",
    "numba",
    "gymnasium",
    "stable-baselines3",
    "torch",
    "opencv-python-headless",
    "matplotlib",
    "crocoddyl",
    "ray",
)
ExistingPolicy = Literal["refuse", "resume", "overwrite"]


# how the environment itself ends an episode early (SlungLoadEnv: "Episode End"): outcomes of
# the controller's flying, deterministic for the seed, so results to report, not to rerun
ENVIRONMENT_ENDINGS = ("ground contact", "collision: ")


def ended_by_environment(row: Mapping[str, Any]) -> bool:
    """Whether the episode of `row` was ended by the environment's rules (a collision, ground
    contact), not by an error."""
    failure = str(row.get("failure") or "")
    return bool(failure) and not row.get("error") and failure.startswith(ENVIRONMENT_ENDINGS)


def failed(row: Mapping[str, Any]) -> bool:
    """Whether the episode of `row` failed (an error, a setup failure, a simulator failure):
    it runs again on resume."""
    return bool(row.get("failure")) and not ended_by_environment(row)


class RunDirectoryError(ValueError):
    """The directory holds something else than this study's results (or is in use)."""


_WARNED: set[str] = set()


def warn(message: str) -> None:
    """Print a warning about the run directory to stderr (once per message and process)."""
    if message not in _WARNED:
        _WARNED.add(message)
        print(f"slung-eval: warning: {message}", file=sys.stderr)


def read_json(path: Path) -> Any:
    """A JSON file of the run directory; a corrupt one is an error that names it."""
    try:
        return json.loads(Path(path).read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RunDirectoryError(
            f"{path}: not valid JSON ({err}); restore it, or pass --overwrite to start anew"
        ) from None


def atomic_write(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """Call write(file) on a temporary file beside `path`, fsync, then rename it to `path`: a
    kill leaves the old file or the new one, never half of one (leftovers end in .tmp)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o666 & ~umask)  # mkstemp's 0600 would hide the file from others
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)  # the rename itself survives a power loss


def fsync_directory(path: Path) -> None:
    """fsync a directory, so that the names created or renamed in it are on disk."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_text(path: Path, text: str) -> None:
    """Write `text` to `path` atomically (`atomic_write`)."""
    atomic_write(path, lambda f: f.write(text.encode()))


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def _code_version() -> tuple[str | None, str | None, bool | None]:
    try:
        package = metadata.version("slung-load-benchmark")
    except metadata.PackageNotFoundError:
        package = None
    commit = (_git("rev-parse", "HEAD") or "").strip() or None
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return package, commit, (bool(status.strip()) if status is not None else None)


def code_version() -> dict[str, Any]:
    """The code that produces results: package version, git commit and whether tracked files
    differ from it (dirty); computed once per process. Every row carries it."""
    package, commit, dirty = _code_version()
    return {"package": package, "commit": commit, "dirty": dirty}


def version_label(version: Any) -> str:
    """'slung-load-benchmark 0.1.0, git 941fad9c0e (dirty)'; rows from before code versions
    were recorded are 'unknown'."""
    if not isinstance(version, dict):
        return "unknown (not recorded)"
    label = f"slung-load-benchmark {version.get('package')}"
    if version.get("commit"):
        state = {True: "dirty", False: "clean"}.get(version.get("dirty"), "state unknown")
        label += f", git {version['commit'][:10]} ({state})"
    return label


def versions() -> dict[str, Any]:
    """What produced the results: interpreter, packages, platform, git commit."""
    packages = {}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    version = code_version()
    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "packages": packages,
        "git_commit": version["commit"],
        "git_dirty": version["dirty"],
    }


def _differences(old: dict, new: dict) -> str:
    keys = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    if "block" in keys:
        ob, nb = old.get("block", []), new.get("block", [])
        for i in range(max(len(ob), len(nb))):
            a = ob[i] if i < len(ob) else {}
            b = nb[i] if i < len(nb) else {}
            diff = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
            if diff:
                keys[keys.index("block")] = f"block {i + 1} ({', '.join(diff)})"
                break
    return ", ".join(keys)


class RunDirectory:
    """One study's results on disk; see the module docstring."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    @property
    def episodes_file(self) -> Path:
        return self.path / EPISODES

    def trace_path(self, key: str) -> Path:
        return self.path / TRACES / f"{key}.npz"

    def exists(self) -> bool:
        return (self.path / STUDY).is_file()

    def study_dict(self) -> dict[str, Any]:
        if self.path.exists() and not self.path.is_dir():
            raise RunDirectoryError(f"{self.path}: exists and is not a directory")
        if not self.exists():
            raise RunDirectoryError(f"{self.path}: not a slung-eval run directory (no {STUDY})")
        study = read_json(self.path / STUDY)
        if not isinstance(study, dict) or not isinstance(study.get("block"), list):
            raise RunDirectoryError(
                f"{self.path / STUDY}: not a study (expected an object with a 'block' list); "
                "restore it, or pass --overwrite to start anew"
            )
        return study

    def _check_usable(self) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise RunDirectoryError(
                f"{self.path}: exists and is not a directory; --out must be a directory"
            )
        if self.path.is_dir() and not self.exists():
            others = [p.name for p in self.path.iterdir() if p.name != LOCK]
            if others:
                raise RunDirectoryError(
                    f"{self.path}: exists, is not empty and is not a slung-eval run directory; "
                    "choose another --out"
                )

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the directory's write lock (exclusive flock on DIR/.lock) for the block; a
        directory held by another process is refused with who holds it."""
        self._check_usable()
        path = self.path / LOCK
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise RunDirectoryError(
                f"{self.path}: cannot write there ({err.strerror}); choose another --out"
            ) from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RunDirectoryError(
                    f"{self.path}: in use by another slung-eval run ({_holder(path)}); wait for "
                    "it to finish (or stop it), or choose another --out"
                ) from None
            holder = {
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "command": " ".join(sys.argv),
            }
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(holder).encode(), 0)
            yield
        finally:
            os.close(fd)  # releases the flock

    def prepare(self, study: Study, existing: ExistingPolicy = "refuse") -> str:
        """Create the directory for `study` or take up the one there (call under `lock()`).

        Returns "new", "resumed" (the same study) or "resumed with a changed study".
        Another study's results are refused unless `existing` is "resume" (keep its finished
        episodes that belong to the new study) or "overwrite" (delete them).
        """
        new = study.to_dict()
        outcome = "new"
        self._check_usable()
        try:
            if self.exists():
                old = self.study_dict() if existing != "overwrite" else None
                if existing == "refuse":
                    self._refuse_other_code()
                if old == new:
                    outcome = "resumed"
                elif existing == "resume":
                    outcome = "resumed with a changed study"
                elif existing == "overwrite":
                    for name in (EPISODES, PLAN, STUDY):
                        (self.path / name).unlink(missing_ok=True)
                    for name in (TRACES, CONTROLLERS, REPORT):
                        shutil.rmtree(self.path / name, ignore_errors=True)
                else:
                    raise RunDirectoryError(
                        f"{self.path}: holds the results of another study "
                        f"({old.get('name')!r}; differs in: {_differences(old, new)}); pass "
                        "--resume to keep its finished episodes that belong to this study, or "
                        "--overwrite to delete them"
                    )
            self.path.mkdir(parents=True, exist_ok=True)
            (self.path / TRACES).mkdir(exist_ok=True)
            atomic_write_text(self.path / STUDY, json.dumps(new, indent=1))
            plan = [{"key": e.key, **e.to_dict()} for e in study.episodes()]
            atomic_write_text(self.path / PLAN, json.dumps(plan, indent=1))
            sessions = []
            if (self.path / VERSIONS).is_file() and outcome != "new":
                sessions = read_json(self.path / VERSIONS)
                sessions = sessions if isinstance(sessions, list) else []
            atomic_write_text(self.path / VERSIONS, json.dumps([*sessions, versions()], indent=1))
            self.recover()
        except PermissionError as err:
            raise RunDirectoryError(
                f"{self.path}: cannot write there ({err.strerror}: {err.filename}); "
                "choose another --out"
            ) from None
        return outcome

    def _refuse_other_code(self) -> None:
        here = version_label(code_version())
        held = set(self.code_versions()) - {here}
        if held:
            raise RunDirectoryError(
                f"{self.path}: holds results of other code ({'; '.join(sorted(held))}) and "
                f"this is {here}; pass --resume to add this version's episodes to them (each "
                "row keeps its version), or --overwrite to delete them"
            )

    def recover(self) -> int:
        """Cut a torn last line off the episodes file and delete half-written traces (a kill
        mid-write; only under `lock()`, so no other process is writing them); returns the
        bytes cut."""
        for tmp in (self.path / TRACES).glob("*.tmp"):
            tmp.unlink(missing_ok=True)
        f = self.episodes_file
        if not f.is_file():
            return 0
        data = f.read_bytes()
        good = data.rfind(b"\n") + 1
        if good == len(data):
            return 0
        with open(f, "r+b") as fh:
            fh.truncate(good)
        return len(data) - good

    def append_row(self, row: dict[str, Any]) -> None:
        """Append one finished episode's row: one write, then fsync (the commit point)."""
        line = (json.dumps(row, allow_nan=True, separators=(",", ":")) + "\n").encode()
        created = not self.episodes_file.exists()
        fd = os.open(self.episodes_file, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            written = os.write(fd, line)
            if written != len(line):
                raise OSError(f"{self.episodes_file}: short write ({written} of {len(line)})")
            os.fsync(fd)
        finally:
            os.close(fd)
        if created:
            fsync_directory(self.path)

    def _lines(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """(line number, row) of every complete line that is a row; bad lines are named."""
        if not self.episodes_file.is_file():
            return
        with open(self.episodes_file, "rb") as f:
            for number, line in enumerate(f, 1):
                if not line.endswith(b"\n"):
                    break  # a torn last line: cut off on the next run
                try:
                    row = json.loads(line)
                    problem = "" if isinstance(row, dict) else f"a JSON {type(row).__name__}"
                except UnicodeDecodeError:
                    row, problem = None, "not UTF-8"
                except json.JSONDecodeError as err:
                    row, problem = None, f"not JSON ({err.msg})"
                if not problem and not isinstance(row.get("key"), str):
                    problem = "an object without a string 'key'"
                if problem:
                    warn(
                        f"{self.episodes_file}: line {number} is not an episode row ({problem}; "
                        "each line is one JSON object with a 'key'); skipped, so its episode "
                        "runs again"
                    )
                    continue
                yield number, row

    def rows(self) -> Iterator[dict[str, Any]]:
        """The finished episodes' rows, streamed: the last row per key (a rerun of a failed
        or unreadable episode supersedes the old row); torn and bad lines skipped."""
        last = {row["key"]: number for number, row in self._lines()}
        for number, row in self._lines():
            if last[row["key"]] == number:
                yield row

    def code_versions(self) -> dict[str, int]:
        """The code versions of the rows (`version_label`), with their number of rows."""
        counts: dict[str, int] = {}
        for row in self.rows():
            label = version_label(row.get("code_version"))
            counts[label] = counts.get(label, 0) + 1
        return counts

    def done_keys(self, keep_failed: bool = False) -> set[str]:
        """Keys of the episodes that need not run again: a row, not failed (unless
        `keep_failed`; an episode the environment ended, `ended_by_environment`, is a result,
        not a failure), and, if it has a trace, a trace that reads back."""
        from slung_env.evaluation.trace import trace_problem

        done = set()
        for row in self.rows():
            if failed(row) and not keep_failed:
                continue
            if row.get("trace", not str(row.get("failure", "")).startswith("setup:")):
                problem = trace_problem(self.trace_path(row["key"]))
                if problem:
                    warn(f"{problem}; the episode runs again")
                    continue
            done.add(row["key"])
        return done

    def write_controller_info(self, name: str, info: dict[str, Any]) -> None:
        atomic_write_text(self.path / CONTROLLERS / f"{name}.json", json.dumps(info, indent=1))

    def controller_info(self) -> dict[str, dict[str, Any]]:
        folder = self.path / CONTROLLERS
        if not folder.is_dir():
            return {}
        return {p.stem: read_json(p) for p in sorted(folder.glob("*.json"))}


def _holder(path: Path) -> str:
    """Who holds the lock file at `path`, as its holder wrote it."""
    try:
        h = json.loads(path.read_text())
        return f"pid {h['pid']} on {h['host']}, started {h['started']}: {h['command']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "its holder did not say who it is"
