"""The obstacles study that the README quotes: the built-in `obstacles` study, every figure of
its table (the seeded camera episodes are deterministic: to the printed rounding)."""

import json

import pytest

from slung_env.evaluation.cli import main

# README: collisions of 3 episodes, and the smallest clearance [m] over the seeds (min, max)
QUOTED = {
    ("waypoint_ridge", "vi-ddp"): (0, 1.09, 1.34),
    ("waypoint_ridge", "euler-ddp"): (0, 1.07, 1.30),
    ("waypoint_ridge", "acados-nmpc"): (0, 1.09, 1.32),
    ("waypoint_ridge", "distilled"): (3, -0.20, -0.01),
    ("waypoint_ridge", "ppo"): (3, -0.31, -0.08),
    ("waypoint_ridge", "damping"): (3, -0.25, -0.19),
    ("waypoint_ridge", "reference"): (3, -0.28, -0.28),
    ("slalom", "vi-ddp"): (0, 1.28, 1.35),
    ("slalom", "euler-ddp"): (0, 1.27, 1.36),
    ("slalom", "acados-nmpc"): (0, 1.30, 1.35),
    ("slalom", "distilled"): (3, -0.21, -0.13),
    ("slalom", "ppo"): (3, -0.22, -0.02),
    ("slalom", "damping"): (3, -0.29, -0.12),
    ("slalom", "reference"): (3, -0.12, -0.12),
}
# README: the planners keep the flight controller's limits, so it cuts none of their commands
PLANNERS = ("vi-ddp", "euler-ddp", "acados-nmpc")


@pytest.mark.slow
def test_the_obstacles_study_as_the_readme_quotes_it(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "--study", "obstacles", "--out", str(out), "--no-report", "--no-progress"]
    assert main([*args, "--workers", "2"]) == 0  # collisions are results, not failures
    assert "24 of the study's episodes were ended by the environment" in capsys.readouterr().out
    rows = [json.loads(line) for line in open(out / "episodes.jsonl")]
    assert len(rows) == 42
    for (maneuver, controller), (collisions, low, high) in QUOTED.items():
        group = [r for r in rows if r["maneuver"] == maneuver and r["controller"] == controller]
        clearance = [r["min_clearance_m"] for r in group]
        assert len(group) == 3 and sum(r["collisions"] for r in group) == collisions
        assert (round(min(clearance), 2), round(max(clearance), 2)) == (low, high), clearance
        if controller in PLANNERS:
            assert [r["saturated_steps"] for r in group] == [0, 0, 0], (maneuver, controller)
            assert not any(r["failure"] for r in group)
    # README: VI-DDP's load RMS error over the seeds [ft]; docs/guidance.md: its slalom cost by
    # seed, 17-21 % below the paper's command's (the next test)
    vi = {m: sorted((r for r in rows if r["maneuver"] == m and r["controller"] == "vi-ddp"),
                    key=lambda r: r["seed"]) for m in ("waypoint_ridge", "slalom")}  # fmt: skip
    rms = {m: [r["rmse_xy_ft"] for r in group] for m, group in vi.items()}
    assert (round(min(rms["waypoint_ridge"]), 2), round(max(rms["waypoint_ridge"]), 2)) == (
        0.38,
        0.67,
    )
    assert (round(min(rms["slalom"]), 1), round(max(rms["slalom"]), 1)) == (9.5, 10.0)
    assert [round(r["cost"], -2) for r in vi["slalom"]] == [32100, 35700, 30700]


@pytest.mark.slow
def test_without_the_command_lead_the_flight_controller_cuts_the_slalom(tmp_path):
    # docs/guidance.md's table: VI-DDP with the paper's command (command_lead = 0) on the
    # held-out slalom; the vehicle flies above the speed limit where the commanded acceleration
    # reverses between poles, and the flight controller cuts the command (deterministic
    # episodes: to the printed rounding)
    study = tmp_path / "lead.toml"
    study.write_text(
        'name = "lead"\n[controller_options.vi-ddp]\ncommand_lead = 0.0\n'
        '[[block]]\nname = "slalom"\ncontrollers = ["vi-ddp"]\nmaneuvers = ["slalom"]\n'
        'seeds = [1000, 1001, 1002]\nobservation_mode = ["camera"]\nnavigation_errors = [true]\n'
    )
    out = tmp_path / "run"
    args = ["run", "--study", str(study), "--out", str(out), "--no-report", "--no-progress"]
    assert main([*args, "--workers", "2"]) == 0
    rows = sorted((json.loads(line) for line in open(out / "episodes.jsonl")),
                  key=lambda r: r["seed"])  # fmt: skip
    assert [r["saturated_steps"] for r in rows] == [0, 5, 0]
    assert [round(r["min_clearance_m"], 2) for r in rows] == [1.36, 1.31, 1.32]
    assert [round(r["rmse_xy_ft"], 1) for r in rows] == [10.4, 10.9, 10.0]
    assert [round(r["cost"], -2) for r in rows] == [39900, 45100, 37200]
