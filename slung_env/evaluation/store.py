"""The run directory: the study, the versions, one row per finished episode, the traces.

    DIR/study.json       the study as run (normalized)
    DIR/plan.json        every episode: its key, seed and spec
    DIR/versions.json    Python, packages, platform and git commit of every session
    DIR/episodes.jsonl   one JSON row per finished episode, appended when it finishes
    DIR/traces/KEY.npz   its per-step trace (columnar, `slung_env.evaluation.trace`)
    DIR/controllers/     what controllers tell about themselves (e.g. a learning curve)
    DIR/report/          `slung-eval report DIR`

Crash safety: a trace is written to a temporary file and renamed; the row, one line written
with a single `write` and fsync'ed, is the commit point. On resume a torn last line is cut
off, and an episode counts as done only if its row is there; its trace may be rewritten.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from importlib import metadata
from pathlib import Path
from typing import Any, BinaryIO, Literal

from slung_env.evaluation.study import Study

STUDY, PLAN, VERSIONS, EPISODES = "study.json", "plan.json", "versions.json", "episodes.jsonl"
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


class RunDirectoryError(ValueError):
    """The directory holds something else than this study's results."""


def atomic_write(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """Call write(file) on a temporary file beside `path`, fsync, then rename it to `path`: a
    kill leaves the old file or the new one, never half of one (leftovers end in .tmp)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write `text` to `path` atomically (`atomic_write`)."""
    atomic_write(path, lambda f: f.write(text.encode()))


def versions() -> dict[str, Any]:
    """What produced the results: interpreter, packages, platform, git commit."""
    packages = {}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    commit = None
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        commit = out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "packages": packages,
        "git_commit": commit,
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
        if not self.exists():
            raise RunDirectoryError(f"{self.path}: not a slung-eval run directory (no {STUDY})")
        return json.loads((self.path / STUDY).read_text())

    def prepare(self, study: Study, existing: ExistingPolicy = "refuse") -> str:
        """Create the directory for `study` or take up the one there.

        Returns "new", "resumed" (the same study) or "resumed with a changed study".
        Another study's results are refused unless `existing` is "resume" (keep its finished
        episodes that belong to the new study) or "overwrite" (delete them).
        """
        new = study.to_dict()
        outcome = "new"
        if self.path.exists() and any(self.path.iterdir()) and not self.exists():
            raise RunDirectoryError(
                f"{self.path}: exists, is not empty and is not a slung-eval run directory; "
                "choose another --out"
            )
        if self.exists():
            old = self.study_dict()
            if old == new and existing != "overwrite":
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
                    f"{self.path}: holds the results of another study ({old.get('name')!r}; "
                    f"differs in: {_differences(old, new)}); pass --resume to keep its finished "
                    "episodes that belong to this study, or --overwrite to delete them"
                )
        self.path.mkdir(parents=True, exist_ok=True)
        (self.path / TRACES).mkdir(exist_ok=True)
        atomic_write_text(self.path / STUDY, json.dumps(new, indent=1))
        plan = [{"key": e.key, **e.to_dict()} for e in study.episodes()]
        atomic_write_text(self.path / PLAN, json.dumps(plan, indent=1))
        sessions = []
        if (self.path / VERSIONS).is_file() and outcome != "new":
            sessions = json.loads((self.path / VERSIONS).read_text())
        atomic_write_text(self.path / VERSIONS, json.dumps([*sessions, versions()], indent=1))
        self.recover()
        return outcome

    def recover(self) -> int:
        """Cut a torn last line off the episodes file and delete half-written traces (a kill
        mid-write); returns the bytes cut."""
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
        fd = os.open(self.episodes_file, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            written = os.write(fd, line)
            if written != len(line):
                raise OSError(f"{self.episodes_file}: short write ({written} of {len(line)})")
            os.fsync(fd)
        finally:
            os.close(fd)

    def rows(self) -> Iterator[dict[str, Any]]:
        """The finished episodes' rows, streamed, first row per key; torn lines skipped."""
        if not self.episodes_file.is_file():
            return
        seen = set()
        with open(self.episodes_file, "rb") as f:
            for line in f:
                if not line.endswith(b"\n"):
                    break
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if row.get("key") not in seen:
                    seen.add(row.get("key"))
                    yield row

    def done_keys(self) -> set[str]:
        return {row["key"] for row in self.rows()}

    def write_controller_info(self, name: str, info: dict[str, Any]) -> None:
        atomic_write_text(self.path / CONTROLLERS / f"{name}.json", json.dumps(info, indent=1))

    def controller_info(self) -> dict[str, dict[str, Any]]:
        folder = self.path / CONTROLLERS
        if not folder.is_dir():
            return {}
        return {p.stem: json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))}
