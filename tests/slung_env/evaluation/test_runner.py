"""slung-eval run/report end to end: resumability, backends, memory, bad input."""

import json
import os
import re
import signal
import subprocess
import sys
import time
import tracemalloc
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

from slung_env.evaluation.cli import main
from slung_env.evaluation.metrics import TIMING_METRICS
from slung_env.evaluation.runner import run_study
from slung_env.evaluation.store import EPISODES, RunDirectory, RunDirectoryError
from slung_env.evaluation.study import parse_study
from slung_env.evaluation.trace import STATE_COLUMNS, STEP_COLUMNS, read_trace

TINY = [  # two controllers, one short maneuver, two seeds (the tiny study)
    "--controllers", "vi-ddp", "reference", "--maneuvers", "hover", "--seeds", "0", "1",
    "--duration", "12", "--observation-mode", "synthetic",
]  # fmt: skip
NOT_COMPARABLE = {*TIMING_METRICS, "worker", "setup_s", "error"}


def _table(directory: Path) -> dict[str, dict]:
    """The finished episodes by key, without the wall-clock figures."""
    rows = [json.loads(line) for line in (directory / EPISODES).read_text().splitlines()]
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)), "an episode was written twice"
    return {r["key"]: {k: v for k, v in r.items() if k not in NOT_COMPARABLE} for r in rows}


def _equal_tables(a: dict, b: dict) -> None:
    """The rows of two runs whose traces are bit for bit the same (checked first): equal, the
    metrics to a few ulp (numpy's SIMD pairwise sums depend on the arrays' alignment in
    memory, which differs between processes: CI saw 1 ulp in an RMS)."""
    assert a.keys() == b.keys()
    for key in a:
        for field, value in a[key].items():
            other = b[key][field]
            same = value == other or (value != value and other != other)  # NaN == NaN
            if not same and isinstance(value, float) and isinstance(other, float):
                same = abs(value - other) <= 4 * np.spacing(max(abs(value), abs(other)))
            assert same, f"{key} {field}: {value!r} != {other!r}"


def _equal_traces(a: Path, b: Path) -> None:
    """Every episode's trace in run directories a and b bit for bit: every column but the
    measured compute time (wall clock)."""
    keys = _table(a).keys()
    assert keys == _table(b).keys() and keys
    for key in keys:
        x = read_trace(a / "traces" / f"{key}.npz")
        y = read_trace(b / "traces" / f"{key}.npz")
        assert set(x) == set(y) == set(STATE_COLUMNS) | set(STEP_COLUMNS)
        for column in sorted(set(x) - {"compute_time"}):
            np.testing.assert_array_equal(x[column], y[column], err_msg=f"{key} {column}")


def _study(**block):
    base = {"controllers": ["reference"], "maneuvers": ["hover"], "seeds": [0],
            "observation_mode": ["true"]}  # fmt: skip
    return parse_study({"name": "t", "duration": 1.0, "block": [{**base, **block}]})


def test_tiny_study_end_to_end_through_the_cli(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", *TINY, "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    assert "ran 4, 0 failed" in capsys.readouterr().out
    table = _table(out)
    assert len(table) == 4 and {r["controller"] for r in table.values()} == {"vi-ddp", "reference"}
    for key, row in table.items():
        assert row["completed"] and row["failure"] == "" and row["steps"] == 120
        trace = read_trace(out / "traces" / f"{key}.npz")
        assert set(trace) == set(STATE_COLUMNS) | set(STEP_COLUMNS)
        assert trace["time"].shape == (121,) and trace["command"].shape == (120, 9)
        assert np.all(np.isfinite(trace["load_position"]))
    # the study, the versions and the seeds are in the run directory
    study = json.loads((out / "study.json").read_text())
    assert study["block"][0]["seeds"] == [0, 1]
    assert {e["seed"] for e in json.loads((out / "plan.json").read_text())} == {0, 1}
    assert json.loads((out / "versions.json").read_text())[0]["packages"]["numpy"]
    # the report renders with every figure it names present and not empty
    report = (out / "report" / "report.md").read_text()
    figures = re.findall(r"\]\((figures/[^)]+\.png)\)", report)
    assert len(figures) >= 5
    for name in figures:
        assert (out / "report" / name).stat().st_size > 10_000, name
    assert (out / "report" / "report.html").stat().st_size > 1000
    assert "| hover | vi-ddp | 2 |" in report and "The paper's numbers" in report
    # the same study again resumes with nothing to do
    assert main(["run", *TINY, "--out", str(out), "--no-progress", "--no-report"]) == 0
    assert "resumed; 4 episodes, 4 were done, ran 0" in capsys.readouterr().out


def test_serial_and_process_backends_give_the_same_results(tmp_path):
    study = _study(controllers=["vi-ddp", "reference"], seeds=[0, 1, 2],
                   observation_mode=["synthetic"])  # fmt: skip
    study = parse_study({**study.to_dict(), "duration": 3.0})
    run_study(study, tmp_path / "serial", backend="serial", progress=False)
    run_study(study, tmp_path / "process", backend="process", workers=2, progress=False)
    _equal_traces(tmp_path / "serial", tmp_path / "process")
    _equal_tables(_table(tmp_path / "serial"), _table(tmp_path / "process"))


def test_ray_backend_gives_the_same_results(tmp_path):
    pytest.importorskip("ray")
    study = parse_study({**_study(controllers=["vi-ddp", "reference"], seeds=[0, 1],
                                  observation_mode=["synthetic"]).to_dict(),
                         "duration": 2.0})  # fmt: skip
    run_study(study, tmp_path / "serial", backend="serial", progress=False)
    run_study(study, tmp_path / "ray", backend="ray", workers=2, progress=False)
    _equal_traces(tmp_path / "serial", tmp_path / "ray")
    _equal_tables(_table(tmp_path / "serial"), _table(tmp_path / "ray"))


def _run_until_rows(args: list[str], episodes: Path, rows: int) -> subprocess.Popen:
    """Start `slung-eval args` in a subprocess; return once `episodes` holds `rows` rows."""
    cmd = [sys.executable, "-m", "slung_env.evaluation.cli", *args]
    # Ctrl-C as a terminal gives it: a shell without job control starts background jobs (a CI
    # script run with `&`) with SIGINT ignored, which children inherit, and Python then
    # installs no KeyboardInterrupt handler; restore the default before the exec
    default_sigint = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if episodes.is_file() and episodes.read_bytes().count(b"\n") >= rows:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before it could be stopped: {proc.stderr.read()}"
    return proc


def test_a_killed_run_resumes_without_loss_or_duplicates(tmp_path):
    args = ["run", "--controllers", "reference", "vi-ddp", "--maneuvers", "hover", "--seeds",
            "0-3", "--duration", "6", "--observation-mode", "synthetic", "--backend", "serial",
            "--no-report", "--no-progress"]  # fmt: skip
    killed = tmp_path / "killed"
    proc = _run_until_rows([*args, "--out", str(killed)], killed / EPISODES, 3)
    episodes = killed / EPISODES
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    proc.stderr.close()
    done_before = episodes.read_bytes().count(b"\n")
    assert 3 <= done_before < 8
    assert main([*args, "--out", str(killed)]) == 0
    main([*args, "--out", str(tmp_path / "whole")])
    table = _table(killed)
    assert len(table) == 8
    _equal_tables(table, _table(tmp_path / "whole"))
    assert not list((killed / "traces").glob("*.tmp"))


def test_ctrl_c_stops_the_worker_pool_and_keeps_what_finished(tmp_path):
    args = ["run", "--controllers", "reference", "vi-ddp", "--maneuvers", "hover", "--seeds",
            "0-3", "--duration", "6", "--observation-mode", "synthetic", "--workers", "2",
            "--no-report", "--no-progress", "--out", str(tmp_path)]  # fmt: skip
    episodes = tmp_path / EPISODES
    proc = _run_until_rows(args, episodes, 1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "rerun the same command to resume" in err, err
    done = episodes.read_bytes().count(b"\n")
    assert 1 <= done < 8
    assert main(args) == 0
    assert len(_table(tmp_path)) == 8


def test_a_torn_last_row_is_cut_off_and_the_episode_rerun(tmp_path):
    study = _study(seeds=[0, 1])
    run_study(study, tmp_path, backend="serial", progress=False)
    episodes = tmp_path / EPISODES
    lines = episodes.read_bytes().splitlines(keepends=True)
    episodes.write_bytes(lines[0] + lines[1][: len(lines[1]) // 2])  # killed mid-write
    summary = run_study(study, tmp_path, backend="serial", progress=False)
    assert (summary.already_done, summary.ran) == (1, 1)
    assert len(_table(tmp_path)) == 2


def test_memory_does_not_grow_with_the_number_of_episodes(tmp_path):
    run_study(_study(seeds=[0]), tmp_path / "warm", backend="serial", progress=False)
    peaks = []
    for n in (5, 50):
        tracemalloc.start()
        run_study(_study(seeds=list(range(n))), tmp_path / f"n{n}", backend="serial",
                  progress=False)  # fmt: skip
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert len(_table(tmp_path / f"n{n}")) == n
    # 10x the episodes: the same peak up to per-episode bookkeeping (the plan, the keys):
    # 0.26 kB per episode measured here, 2.1 kB on a CI run, where cyclic garbage not yet
    # collected adds to the peak. A trace held per episode (21 columns of 11 samples: 4.3 kB
    # of data, 6.6 kB with the arrays' headers) would exceed 3 kB per episode twice over.
    assert peaks[1] < peaks[0] + 45 * 3000, peaks


def test_a_failing_controller_is_a_failed_episode_not_a_crashed_study(tmp_path, monkeypatch):
    from slung_env import controllers
    from slung_env.evaluation import study as study_module

    registered = controllers.available_controllers()
    broken = EntryPoint("broken", "tests.slung_env.evaluation.fake_controllers:Broken",
                        controllers.ENTRY_POINT_GROUP)  # fmt: skip
    fake = lambda: {**registered, "broken": broken}  # noqa: E731
    monkeypatch.setattr(controllers, "available_controllers", fake)
    monkeypatch.setattr(study_module, "available_controllers", fake)
    study = _study(controllers=["broken", "reference"], seeds=[0])
    study = parse_study({**study.to_dict(), "duration": 2.0})
    summary = run_study(study, tmp_path, backend="serial", progress=False)
    assert summary.failed == 1
    rows = {r["controller"]: r for r in RunDirectory(tmp_path).rows()}
    assert "non-finite" in rows["broken"]["failure"] or "not finite" in rows["broken"]["failure"]
    assert rows["broken"]["steps"] == 5 and not rows["broken"]["completed"]
    assert rows["reference"]["failure"] == "" and rows["reference"]["completed"]


# ------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--controllers", "vi-dpp", "--maneuvers", "hover"], "unknown 'vi-dpp'; registered:"),
        (["--controllers", "reference", "--maneuvers", "hovr"], "unknown 'hovr'; known: hover"),
        (["--controllers", "reference", "--maneuvers", "hover", "--observation-mode", "camra"],
         "observation_mode: unknown value 'camra'; allowed: camera, synthetic, true"),
        (["--controllers", "reference", "--maneuvers", "hover", "--wind-speed", "-3"],
         "wind_speed: must lie in [0.0, 30.0]"),
        (["--controllers", "reference", "--maneuvers", "hover", "--latency", "slow"],
         "latency: expected 'off', 'measured' or seconds"),
        (["--controllers", "reference", "--maneuvers", "hover", "--navigation-errors", "maybe"],
         "navigation_errors: expected true/false"),
        (["--controllers", "reference", "--maneuvers", "hover", "--randomization", "wild"],
         "randomization: unknown value 'wild'; allowed: off, mass_length"),
        (["--maneuvers", "hover"], "--controllers: needed"),
        (["--study", "paper", "--seeds", "3"], "--seeds: give either --study or the matrix"),
        (["--study", "nonexistent.toml"], "neither a file nor a built-in study"),
    ],
)  # fmt: skip
def test_bad_flags_name_the_field_and_what_is_allowed(tmp_path, capsys, flags, message):
    with pytest.raises(SystemExit) as exit_info:
        main(["run", *flags, "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_a_study_file_with_a_typo_names_the_key(tmp_path, capsys):
    path = tmp_path / "study.toml"
    path.write_text('name = "s"\n[[block]]\ncontrolers = ["reference"]\nmaneuvers = ["hover"]\n')
    with pytest.raises(SystemExit):
        main(["run", "--study", str(path), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert "study.toml: block 1" in err and "unknown key 'controlers'" in err
    assert "did you mean 'controllers'?" in err
    path.write_text('name = "s"\nduratoin = 3\n[[block]]\ncontrollers = ["reference"]\n')
    with pytest.raises(SystemExit):
        main(["run", "--study", str(path), "--out", str(tmp_path / "x")])
    assert "unknown key 'duratoin' (did you mean 'duration'?)" in capsys.readouterr().err


def test_a_yaml_study_file(tmp_path):
    pytest.importorskip("yaml")
    from slung_env.evaluation.study import load_study

    path = tmp_path / "s.yaml"
    path.write_text("name: y\nblock:\n  - controllers: [reference]\n    maneuvers: [circle]\n")
    study = load_study(path)
    assert study.name == "y" and study.blocks[0].maneuvers == ("circle",)


def test_another_studys_directory_is_refused_unless_resume_or_overwrite(tmp_path):
    run_study(_study(seeds=[0, 1]), tmp_path, backend="serial", progress=False)
    bigger = _study(seeds=[0, 1, 2])
    with pytest.raises(RunDirectoryError, match=r"another study .*differs in: block 1 \(seeds\)"):
        run_study(bigger, tmp_path, backend="serial", progress=False)
    summary = run_study(bigger, tmp_path, backend="serial", existing="resume", progress=False)
    assert (summary.already_done, summary.ran) == (2, 1)
    summary = run_study(bigger, tmp_path, backend="serial", existing="overwrite", progress=False)
    assert (summary.already_done, summary.ran) == (0, 3)
    assert len(_table(tmp_path)) == 3


def test_a_directory_that_is_not_a_run_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(RunDirectoryError, match="not a slung-eval run directory"):
        run_study(_study(), tmp_path, backend="serial", progress=False, existing="overwrite")
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_the_dt_axis_collapses_for_controllers_without_a_dt():
    study = _study(controllers=["vi-ddp", "reference"], planner_dt=[0.1, 0.2])
    specs = study.episodes()
    assert sorted((s.controller, s.planner_dt) for s in specs) == [
        ("reference", "default"), ("vi-ddp", 0.1), ("vi-ddp", 0.2)]  # fmt: skip


def test_builtin_studies_parse():
    from slung_env.evaluation.study import BUILTIN_STUDIES, load_study

    for name in BUILTIN_STUDIES:
        assert load_study(name).episodes()
    paper = load_study("paper")
    assert {"vi-ddp", "euler-ddp", "ppo", "reference"} <= set(paper.blocks[0].controllers)
    assert set(paper.blocks[0].maneuvers) == {"hover", "waypoint", "circle"}


def test_report_of_a_missing_directory_says_so(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["report", str(tmp_path / "nothing")])
    assert "not a slung-eval run directory" in capsys.readouterr().err


def test_every_condition_reaches_the_episode_and_the_report(tmp_path):
    study = _study(controllers=["vi-ddp", "reference"], wind_speed=[0.0, 8.0],
                   latency=["off", 0.1], planner_dt=[0.1, 0.2])  # fmt: skip
    study = parse_study({**study.to_dict(), "duration": 12.0})  # the 5 ft/s kick at 10 s
    summary = run_study(study, tmp_path, backend="serial", progress=False)
    assert summary.planned == 8 + 4  # the reference follower has no dt: its axis collapses
    rows = list(RunDirectory(tmp_path).rows())

    def rmse(**where):
        (row,) = [r for r in rows if all(r[k] == v for k, v in where.items())]
        return row["rmse_xy_m"]

    calm = {"wind_speed": 0.0, "latency": "off"}
    assert rmse(controller="reference", **calm) != rmse(controller="reference", wind_speed=8.0,
                                                         latency="off")  # fmt: skip
    for dt in (0.1, 0.2):
        vi = {"controller": "vi-ddp", "planner_dt": dt}
        assert rmse(**vi, **calm) != rmse(**vi, wind_speed=0.0, latency=0.1)
    assert rmse(controller="vi-ddp", planner_dt=0.1, **calm) != rmse(
        controller="vi-ddp", planner_dt=0.2, **calm
    )
    from slung_env.evaluation.report import write_report

    report = write_report(tmp_path).read_text()
    assert "| maneuver | wind_speed | planner_dt | latency | controller |" in report
    assert "| hover | 0 | default | off | reference | 1 |" in report
    assert "VI vs Euler: the dt study" in report
    csv_lines = (tmp_path / "report" / "episodes.csv").read_text().splitlines()
    assert len(csv_lines) == 13 and csv_lines[0].startswith("key,controller,maneuver,seed")


def test_the_randomization_condition_draws_the_load_and_line_per_episode(tmp_path):
    from slung_env.evaluation.runner import make_env
    from slung_env.evaluation.study import RANDOMIZATIONS

    study = _study(controllers=["reference"], seeds=[0, 1], randomization=["off", "mass_length"])
    study = parse_study({**study.to_dict(), "duration": 12.0})
    specs = study.episodes()
    assert sorted({s.randomization for s in specs}) == ["mass_length", "off"]
    randomized = next(s for s in specs if s.randomization == "mass_length")
    assert make_env(randomized).randomization == RANDOMIZATIONS["mass_length"]
    run_study(study, tmp_path, backend="serial", progress=False)
    rows = list(RunDirectory(tmp_path).rows())
    costs = {(r["seed"], r["randomization"]): r["cost"] for r in rows}
    # nominal: the follower ignores the observation, both seeds fly one world; randomized:
    # each seed draws its own mass and length
    assert costs[(0, "off")] == costs[(1, "off")]
    assert len({costs[(0, "mass_length")], costs[(1, "mass_length")], costs[(0, "off")]}) == 3


def test_the_evaluation_package_imports_neither_planners_nor_agents():
    """docs/design.md#layers: controllers and benchmarks come through entry points only."""
    import pkgutil

    import slung_env.evaluation as evaluation

    names = [m.name for m in pkgutil.walk_packages(evaluation.__path__, "slung_env.evaluation.")]
    assert {"slung_env.evaluation.cli", "slung_env.evaluation.figures.episodes"} <= set(names)
    modules = ", ".join(names)
    code = (
        f"import sys, {modules}\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('planners', 'agents'))\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_the_wind_direction_reaches_the_world_and_the_wind_sweep_the_report(tmp_path):
    from slung_env.evaluation.report import write_report
    from slung_env.evaluation.runner import make_env
    from slung_env.evaluation.study import EpisodeSpec

    study = _study(wind_speed=[0.0, 8.0], wind_direction=[0.0, 90.0], turbulence=["light"])
    study = parse_study({**study.to_dict(), "duration": 6.0})
    specs = study.episodes()
    assert len(specs) == 4  # in calm air the direction still makes an episode: its own gusts
    towards_east = next(s for s in specs if s.wind_direction == 90.0 and s.wind_speed == 8.0)
    env = make_env(towards_east)
    assert env.world_params.wind.direction == pytest.approx(np.pi / 2)  # degrees to radians
    # an episode at the default direction keeps the key it had before the condition existed
    old = {k: v for k, v in towards_east.to_dict().items() if k != "wind_direction"}
    assert EpisodeSpec.from_dict({**old, "wind_direction": 0.0}).key == EpisodeSpec(**old).key
    run_study(study, tmp_path, backend="serial", progress=False)
    rows = {(r["wind_speed"], r["wind_direction"]): r for r in RunDirectory(tmp_path).rows()}
    north, east = rows[8.0, 0.0], rows[8.0, 90.0]
    assert north["rmse_xy_m"] != east["rmse_xy_m"]
    report = write_report(tmp_path).read_text()
    assert "The wind sweep" in report and "wind_sweep.png" in report
    assert "| reference | hover | 8 | 90 |" in report
    assert (tmp_path / "report" / "figures" / "block1_wind_sweep.png").is_file()
