"""The run directory under stress: concurrent writers, failed and dead episodes, corrupt files,
bad input, provenance."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from slung_env.evaluation.cli import main
from slung_env.evaluation.runner import run_study
from slung_env.evaluation.store import EPISODES, RunDirectory, RunDirectoryError
from slung_env.evaluation.study import parse_study

CLI = [sys.executable, "-m", "slung_env.evaluation.cli"]


def _study(**block):
    base = {"controllers": ["reference"], "maneuvers": ["hover"], "seeds": [0],
            "observation_mode": ["true"]}  # fmt: skip
    return parse_study({"name": "t", "duration": 1.0, "block": [{**base, **block}]})


def _slow_study_file(path: Path, seeds: str, delay: float, pid_dir: Path | None = None) -> Path:
    options = f"delay = {delay}\n" + (f'pid_dir = "{pid_dir}"\n' if pid_dir else "")
    path.write_text(
        f'name = "slow"\nduration = 1.0\n[controller_options.slow]\n{options}'
        f'[[block]]\ncontrollers = ["slow"]\nmaneuvers = ["hover"]\nseeds = ["{seeds}"]\n'
        'observation_mode = ["true"]\n'
    )
    return path


def _rows(directory: Path) -> list[dict]:
    return [json.loads(line) for line in (directory / EPISODES).read_text().splitlines()]


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


# ------------------------------------------------------------------------ 1: the lock


def test_a_second_writer_is_refused_while_a_run_holds_the_directory(
    tmp_path, test_controllers, capsys
):
    """Two real processes: B (this one) cannot overwrite, rerun or clean up A's directory."""
    study = _slow_study_file(tmp_path / "slow.toml", "0-9", delay=0.06)
    out = tmp_path / "run"
    args = ["run", "--study", str(study), "--backend", "serial", "--no-report", "--no-progress",
            "--out", str(out)]  # fmt: skip
    a = subprocess.Popen([*CLI, *args], env=test_controllers, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        _wait_for(lambda: (out / EPISODES).is_file() or a.poll() is not None, 120, "A's 1st row")
        assert a.poll() is None, a.communicate()
        planted = out / "traces" / "ep-in-flight.npz.tmp"  # what A could be writing now
        planted.write_bytes(b"A's half-written trace")
        for extra in (["--overwrite"], [], ["--resume"]):
            with pytest.raises(SystemExit) as exit_info:
                main([*args, *extra])
            assert exit_info.value.code == 2
            err = capsys.readouterr().err
            assert f"pid {a.pid}" in err and "in use by another slung-eval run" in err, err
            assert "started" in err and "cli.py run --study" in err, err
        assert planted.is_file(), "the refused process cleaned up A's temporary file"
        # a reader needs no lock
        assert main(["report", str(out), "--no-html"]) == 0
        stdout, stderr = a.communicate(timeout=120)
    finally:
        a.kill() if a.poll() is None else None
    assert a.returncode == 0, stderr
    assert "ran 10, 0 failed" in stdout
    rows = _rows(out)
    assert len(rows) == 10 and len({r["key"] for r in rows}) == 10
    # once A is done, the directory is free again (and A's lock left nothing to clean)
    assert main([*args]) == 0
    assert "resumed; 10 episodes, 10 were done, ran 0" in capsys.readouterr().out


def test_the_lock_is_released_when_the_holder_dies(tmp_path):
    run = RunDirectory(tmp_path / "run")
    code = (
        "import time, sys\nfrom slung_env.evaluation.store import RunDirectory\n"
        f"lock = RunDirectory({str(run.path)!r}).lock()\nlock.__enter__()\n"
        "print('locked', flush=True)\ntime.sleep(60)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(RunDirectoryError, match=f"pid {holder.pid} on "):
            with run.lock():
                pass
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    with run.lock():  # SIGKILL released it
        pass


# ------------------------------------------------------------------------ 2: failed episodes


def test_a_collision_is_a_result_not_a_failure(tmp_path, capsys):
    # the reference follower flies into the slalom's first pole: the environment ends the
    # episode, which is reported and not run again, and the run succeeds
    path = tmp_path / "c.toml"
    path.write_text(
        'name = "c"\nduration = 14.0\n[[block]]\ncontrollers = ["reference"]\n'
        'maneuvers = ["slalom"]\nobservation_mode = ["true"]\nnavigation_errors = [false]\n'
    )
    args = ["run", "--study", str(path), "--backend", "serial", "--no-report", "--no-progress",
            "--out", str(tmp_path / "run")]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "ran 1, 0 failed" in out and "1 of the study's episodes were ended by the" in out
    (row,) = RunDirectory(tmp_path / "run").rows()
    assert row["failure"].startswith("collision: ") and row["collisions"] == 1
    assert row["min_clearance_m"] < 0 and not row["completed"]
    assert main(args) == 0
    assert "1 were done, ran 0" in capsys.readouterr().out


def test_failed_episodes_rerun_on_resume_unless_kept(tmp_path, test_controllers, capsys):
    path = tmp_path / "s.toml"
    path.write_text(
        'name = "f"\nduration = 1.0\n[[block]]\ncontrollers = ["broken", "reference"]\n'
        'maneuvers = ["hover"]\nobservation_mode = ["true"]\n'
    )
    args = ["run", "--study", str(path), "--backend", "serial", "--no-report", "--no-progress",
            "--out", str(tmp_path / "run")]  # fmt: skip
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "ran 2, 1 failed" in out and "1 episode failed" in out
    assert main([*args, "--keep-failed"]) == 1  # kept: nothing runs, still one failed
    assert "2 were done, ran 0" in capsys.readouterr().out
    assert main(args) == 1  # by default the failed one runs again
    assert "1 were done, ran 1, 1 failed" in capsys.readouterr().out
    rows = list(RunDirectory(tmp_path / "run").rows())
    assert len(rows) == 2  # the last attempt of each episode


def test_a_controller_option_typo_is_refused_at_parse_time():
    study = {"name": "t", "controller_options": {"vi-ddp": {"horizn": 5.0}},
             "block": [{"controllers": ["vi-ddp"], "maneuvers": ["hover"]}]}  # fmt: skip
    message = (r"controller_options.vi-ddp: horizn: not an option of controller 'vi-ddp' "
               r"\(did you mean 'horizon'\?\); allowed: horizon, dt, alpha")  # fmt: skip
    with pytest.raises(ValueError, match=message):
        parse_study(study)
    study["controller_options"] = {"reference": {"gain": 1}}
    with pytest.raises(ValueError, match=r"gain: not an option .*allowed: none"):
        parse_study(study)


# ------------------------------------------------------------------------ 4: corrupt traces


def test_corrupt_or_missing_traces_are_named_by_the_report_and_rerun(tmp_path, capsys):
    from slung_env.evaluation.report import write_report

    study = _study(seeds=[0, 1, 2, 3, 4])
    run_study(study, tmp_path, backend="serial", progress=False)
    run = RunDirectory(tmp_path)
    keys = [r["key"] for r in run.rows()]
    bad = [run.trace_path(k) for k in keys[:4]]
    bad[0].write_bytes(b"garbage, not a zip")  # BadZipFile
    bad[1].write_bytes(bad[1].read_bytes()[:-200])  # truncated: EOF / bad zip
    with np.load(bad[2]) as data:  # a column missing: KeyError
        columns = {k: data[k] for k in data.files if k != "compute_time"}
    np.savez_compressed(bad[2], **columns)
    bad[3].unlink()  # missing
    report = write_report(tmp_path).read_text()
    err = capsys.readouterr().err
    for path in bad[:3]:
        assert path.name in report and str(path) in err
    assert "Unreadable traces" in report
    summary = run_study(study, tmp_path, backend="serial", progress=False)
    assert (summary.already_done, summary.ran, summary.failed) == (1, 4, 0)
    write_report(tmp_path)
    assert "Unreadable traces" not in (tmp_path / "report" / "report.md").read_text()


# ------------------------------------------------------------------------ 5: bad input


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('name = "s"\nblock = 3\n', "block: expected [[block]] tables"),
        ('name = "s"\n[[block]]\ncontrollers = [["reference"]]\nmaneuvers = ["hover"]\n',
         "controllers: expected names (strings), got ['reference']"),
        ('name = "s"\n[[block]]\ncontrollers = ["reference"]\nmaneuvers = [1]\n',
         "maneuvers: expected names (strings), got 1"),
        ('name = "s"\n[[block]]\ncontrollers = ["reference"]\nmaneuvers = ["hover"]\n'
         'seeds = ["5-2"]\n', "seeds: the range '5-2' is empty"),
        ('name = "s"\n[[block]]\ncontrollers = ["vi-ddp"]\nmaneuvers = ["hover"]\n'
         'planner_dt = [1e-6]\n', "planner_dt: must lie in [0.01, 1.0]"),
        ('name = "s"\nblock = [3]\n', "block 1: expected a table"),
    ],
)  # fmt: skip
def test_bad_study_files_get_a_message(tmp_path, capsys, text, message):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--study", str(path), "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "s.toml" in err and "Traceback" not in err, err


def test_planner_dt_flag_is_bounded_with_the_reason(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["run", "--controllers", "vi-ddp", "--maneuvers", "hover", "--planner-dt", "1e-6",
              "--out", str(tmp_path / "x")])  # fmt: skip
    err = capsys.readouterr().err
    assert "planner_dt: must lie in [0.01, 1.0]" in err and "knots" in err


def _run_and_expect(capsys, out: Path, message: str, code: int = 2) -> None:
    flags = ["run", "--controllers", "reference", "--maneuvers", "hover", "--duration", "1",
             "--observation-mode", "true", "--backend", "serial", "--no-progress",
             "--no-report", "--out", str(out)]  # fmt: skip
    with pytest.raises(SystemExit) as exit_info:
        main(flags)
    assert exit_info.value.code == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err


def test_an_out_that_is_a_file_or_not_writable_is_refused(tmp_path, capsys, monkeypatch):
    (tmp_path / "file").write_text("x")
    _run_and_expect(capsys, tmp_path / "file", "file: exists and is not a directory")
    locked = tmp_path / "readonly"
    locked.mkdir()
    real_open = os.open

    def deny(path, *args, **kwargs):  # what a read-only directory does (root ignores chmod)
        if str(path).startswith(str(locked)):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", deny)
    _run_and_expect(capsys, locked, "readonly: cannot write there (Permission denied)")


@pytest.mark.parametrize(
    "bad_line", [b"[1, 2]\n", b'"text"\n', b'{"no key": 1}\n', b'{"key": "\xff\xfe"}\n']
)
def test_bad_lines_in_episodes_jsonl_are_named_and_their_episodes_rerun(tmp_path, capsys, bad_line):
    study = _study(seeds=[0, 1])
    run_study(study, tmp_path, backend="serial", progress=False)
    lines = (tmp_path / EPISODES).read_bytes().splitlines(keepends=True)
    (tmp_path / EPISODES).write_bytes(bad_line + lines[1])
    summary = run_study(study, tmp_path, backend="serial", progress=False)
    assert (summary.already_done, summary.ran) == (1, 1)
    assert f"{tmp_path / EPISODES}: line 1" in capsys.readouterr().err


def test_a_corrupt_study_json_is_named(tmp_path, capsys):
    run_study(_study(), tmp_path, backend="serial", progress=False)
    (tmp_path / "study.json").write_text('{"name": ')
    _run_and_expect(capsys, tmp_path, f"{tmp_path / 'study.json'}: not valid JSON")
    with pytest.raises(SystemExit):
        main(["report", str(tmp_path)])
    assert f"{tmp_path / 'study.json'}: not valid JSON" in capsys.readouterr().err
    (tmp_path / "study.json").write_text("[1]")
    _run_and_expect(capsys, tmp_path, f"{tmp_path / 'study.json'}: not a study")


# ------------------------------------------------------------------------ 3: dead workers


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")  # a zombie waits for a reaper; it holds no memory


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


needs_proc = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="Linux /proc")


@needs_proc
def test_a_killed_worker_fails_its_episode_and_the_study_goes_on(tmp_path, test_controllers):
    pids = tmp_path / "pids"
    pids.mkdir()
    path = _slow_study_file(tmp_path / "slow.toml", "0-3", delay=0.2, pid_dir=pids)
    from slung_env.evaluation.study import load_study

    study = load_study(path)
    result = {}
    thread = threading.Thread(
        target=lambda: result.update(
            summary=run_study(study, tmp_path / "run", workers=2, progress=False)
        )
    )
    thread.start()
    _wait_for(lambda: any(pids.iterdir()) or not thread.is_alive(), 120, "a worker's episode")
    victim = int(next(pids.iterdir()).name)
    os.kill(victim, signal.SIGKILL)  # mid-episode: its 10 calls take 2 s
    thread.join(timeout=180)
    assert not thread.is_alive() and "summary" in result, "the study did not finish"
    summary = result["summary"]
    assert (summary.ran, summary.failed) == (4, 1)
    rows = list(RunDirectory(tmp_path / "run").rows())
    (dead,) = [r for r in rows if r.get("failure")]
    assert "worker died" in dead["failure"] and "SIGKILL" in dead["failure"], dead["failure"]
    assert all(r["completed"] for r in rows if r is not dead)
    # the next run reruns the failed episode (on a new worker)
    again = run_study(study, tmp_path / "run", workers=2, progress=False)
    assert (again.already_done, again.ran, again.failed) == (3, 1, 0)


@needs_proc
def test_workers_exit_when_the_main_process_is_killed(tmp_path, test_controllers):
    pids = tmp_path / "pids"
    pids.mkdir()
    path = _slow_study_file(tmp_path / "slow.toml", "0-5", delay=0.5, pid_dir=pids)
    args = ["run", "--study", str(path), "--workers", "2", "--no-report", "--no-progress",
            "--out", str(tmp_path / "run")]  # fmt: skip
    main_proc = subprocess.Popen([*CLI, *args], env=test_controllers, stderr=subprocess.PIPE)
    try:
        _wait_for(lambda: len(list(pids.iterdir())) >= 2 or main_proc.poll() is not None, 120,
                  "two workers")  # fmt: skip
        assert main_proc.poll() is None, main_proc.communicate()
        children = _children(main_proc.pid)  # the workers and the resource tracker
        workers = {int(p.name) for p in pids.iterdir()}
        assert workers <= set(children), (workers, children)
        for pid in workers:  # the thread variables were set before numpy was imported
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            assert b"OPENBLAS_NUM_THREADS=1" in environ and b"OMP_NUM_THREADS=1" in environ
        os.kill(main_proc.pid, signal.SIGKILL)
        main_proc.wait()
        _wait_for(lambda: not any(_alive(p) for p in children), 5, f"{children} to exit")
    finally:
        main_proc.kill()
        main_proc.wait()
        main_proc.stderr.close()


# ------------------------------------------------------------------------ 6: provenance


def test_rows_carry_the_code_version_and_versions_do_not_mix_silently(tmp_path, monkeypatch):
    from slung_env.evaluation import store
    from slung_env.evaluation.report import write_report

    run_study(_study(seeds=[0, 1]), tmp_path, backend="serial", progress=False)
    rows = list(RunDirectory(tmp_path).rows())
    here = store.code_version()
    assert set(here) == {"package", "commit", "dirty"} and here["package"]
    assert all(r["code_version"] == here for r in rows)
    other = {"package": "9.9.9", "commit": "0123456789abcdef", "dirty": False}
    monkeypatch.setattr(store, "code_version", lambda: other)
    bigger = _study(seeds=[0, 1, 2])
    for study in (_study(seeds=[0, 1]), bigger):  # the same study, or one with more seeds
        with pytest.raises(RunDirectoryError) as info:
            run_study(study, tmp_path, backend="serial", progress=False)
        message = str(info.value)
        assert "9.9.9, git 0123456789" in message and store.version_label(here) in message
        assert "--resume" in message
    summary = run_study(bigger, tmp_path, backend="serial", progress=False, existing="resume")
    assert (summary.already_done, summary.ran) == (2, 1)
    report = write_report(tmp_path).read_text()
    assert f"{store.version_label(here)}: 2 episodes" in report
    assert "9.9.9, git 0123456789 (clean): 1 episode" in report and "2 sessions" in report


def test_atomic_write_fsyncs_the_directory_after_the_rename(tmp_path, monkeypatch):
    import stat

    from slung_env.evaluation.store import atomic_write_text

    synced = []
    real = os.fsync
    monkeypatch.setattr(
        os, "fsync", lambda fd: (synced.append(stat.S_ISDIR(os.fstat(fd).st_mode)), real(fd))
    )
    atomic_write_text(tmp_path / "a.txt", "x")
    assert synced == [False, True]  # the file, then the directory holding its new name
