"""The README's main job: `slung-eval` with no arguments, and the claims it reports."""

import json

import numpy as np
import pytest

from planners.acados_ocp import acados_available
from slung_env.evaluation.cli import main

# acados-nmpc joins the comparison (9 episodes) and the dt study (8) with the acados extra
EPISODES = 72 + (17 if acados_available() else 0)


@pytest.mark.slow
def test_the_paper_study_through_slung_eval(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["--no-progress"]) == 0  # `slung-eval`: the paper study into results/
    assert f"{EPISODES} episodes, 0 were done, ran {EPISODES}, 0 failed" in capsys.readouterr().out
    rows = [json.loads(line) for line in open("results/episodes.jsonl")]
    assert len(rows) == EPISODES and all(r["completed"] for r in rows)

    def metric(name, **where):
        values = [r[name] for r in rows if all(r[k] == v for k, v in where.items())]
        assert values, where
        return float(np.mean(values))

    camera = {"observation_mode": "camera", "planner_dt": "default"}
    # the README's table, as printed (the seeded episodes are deterministic): hover RMS error
    # and the swing 25-35 s after the second kick, way-point and circle RMS error [ft], eq. 67
    # cost on the three maneuvers
    readme = {
        "vi-ddp": (2.07, 0.42, 0.44, 0.39, 2785, 672, 514),
        "euler-ddp": (2.10, 0.48, 0.45, 0.44, 2926, 666, 522),
        "distilled": (2.08, 0.59, 0.56, 0.47, 2987, 679, 541),
        "ppo": (2.34, 1.04, 2.82, 2.42, 3175, 2422, 3218),
        "damping": (2.31, 0.71, 3.37, 2.47, 2984, 3084, 3340),
        "reference": (6.81, 12.6, 11.5, 7.55, 21595, 33359, 27493),
    }

    def printed(x):
        return round(x) if x >= 100 else round(x, 1) if x >= 10 else round(x, 2)

    for c, quoted in readme.items():
        of = {"controller": c, **camera}
        measured = (
            metric("rmse_xy_ft", maneuver="hover", **of),
            metric("kick2_late_ft", maneuver="hover", **of),
            *(metric("rmse_xy_ft", maneuver=m, **of) for m in ("waypoint", "circle")),
            *(metric("cost", maneuver=m, **of) for m in ("hover", "waypoint", "circle")),
        )
        assert tuple(printed(x) for x in measured) == quoted, (c, measured)
    # Sec. 7.1: the unoptimized follower keeps about a 12 ft swing 30 s after the 10 ft/s kick
    assert 10.0 < metric("kick2_late_ft", controller="reference", maneuver="hover") < 15.0
    # Sec. 7.2, Fig. 12: VI-DDP's steady-state error under 2.5 ft with navigation errors
    assert metric("steady_max_ft", controller="vi-ddp", maneuver="hover", **camera) < 2.5
    # Sec. 7.3, Fig. 18: negligible with error-free navigation
    assert metric("steady_max_ft", controller="vi-ddp", observation_mode="true",
                  maneuver="hover") < 0.1  # fmt: skip
    for maneuver in ("hover", "waypoint", "circle"):
        costs = {c: metric("cost", controller=c, maneuver=maneuver, **camera) for c in
                 ("vi-ddp", "euler-ddp", "distilled", "ppo", "damping", "reference")}  # fmt: skip
        assert costs["vi-ddp"] < costs["ppo"] < costs["reference"], (maneuver, costs)
        # with the drag model Euler-DDP flies the way-point 0.9 % cheaper (measured 666.2
        # against 672.3; the dt study shows the same at 0.1 s), not the hover or the circle
        if maneuver != "waypoint":
            assert costs["vi-ddp"] < costs["euler-ddp"], (maneuver, costs)
        # the distilled planner flies like VI-DDP in the camera pipeline it never trained in
        # (0.999-1.005 of its cost before VI-DDP's wind model; it imitates the still-air
        # planner without the command lead, which together took 1.0-6.3 % off VI-DDP's cost:
        # measured 1.072 / 1.009 / 1.053 now; 8 % holds that and the 3 seeds' spread)
        assert costs["distilled"] < 1.08 * costs["vi-ddp"], (maneuver, costs)
    # where planning ahead pays, damping stays >= 4.5x VI-DDP; PPO, its residual, is between
    # (measured: way-point 2,427 against the law's 3,091, circle 3,218 against 3,339)
    for maneuver in ("waypoint", "circle"):
        law = metric("cost", controller="damping", maneuver=maneuver, **camera)
        assert law > 4.5 * metric("cost", controller="vi-ddp", maneuver=maneuver, **camera)
        assert metric("cost", controller="ppo", maneuver=maneuver, **camera) < law
    # the plans respect the flight controller's limits: the env cut no VI-DDP command
    assert all(r["saturated_steps"] == 0 for r in rows if r["controller"] == "vi-ddp")
    # the dt study: Euler-DDP's tracking degrades with the knot spacing, VI-DDP's hardly
    dts = (0.05, 0.1, 0.2, 0.3)
    dt = {(c, m): [metric("rmse_xy_ft", controller=c, planner_dt=d, maneuver=m) for d in dts]
          for c in ("vi-ddp", "euler-ddp") for m in ("waypoint", "waypoint_fast")}  # fmt: skip
    # (measured with the planners' drag model and command lead: VI 0.269 / 0.269 / 0.270 /
    # 0.276 ft, Euler 0.203 / 0.157 / 0.194 / 0.345 ft: Euler's first-order model happens to
    # fly better at the small spacings, and loses 2.2x of its best by 0.3 s, where the VI
    # stays; fast: VI 0.717 / 0.699 / 0.710 / 0.757 ft, Euler 0.593 / 0.539 / 0.626 / 0.851
    # ft, 1.58x; VI-DDP's speed is then planned to 95 % of the limit, which binds)
    # docs/evaluation.md's table, as printed (the seeded episodes are deterministic)
    printed = {
        ("vi-ddp", "waypoint"): [0.269, 0.269, 0.270, 0.276],
        ("euler-ddp", "waypoint"): [0.203, 0.157, 0.194, 0.345],
        ("vi-ddp", "waypoint_fast"): [0.717, 0.699, 0.710, 0.757],
        ("euler-ddp", "waypoint_fast"): [0.593, 0.539, 0.626, 0.851],
    }
    for key, figures in printed.items():
        assert [round(x, 3) for x in dt[key]] == figures, key
    for m, loss in (("waypoint", 1.5), ("waypoint_fast", 1.4)):
        vi, euler = dt["vi-ddp", m], dt["euler-ddp", m]
        assert vi[-1] < 1.2 * vi[0] and euler[-1] > loss * min(euler), (m, vi, euler)
        assert vi[-1] < euler[-1], (m, vi, euler)
    if acados_available():
        # README and docs/guidance.md: acados' RTI flies VI-DDP's plans, cost 2,786 / 672 / 514
        # (the seeded episodes are deterministic: to the printed rounding), within 0.1% of
        # VI-DDP's on every maneuver (measured 0.03% at most)
        quoted = {"hover": 2786, "waypoint": 672, "circle": 514}
        for maneuver, cost in quoted.items():
            vi = metric("cost", controller="vi-ddp", maneuver=maneuver, **camera)
            nmpc = metric("cost", controller="acados-nmpc", maneuver=maneuver, **camera)
            assert round(nmpc) == cost and nmpc == pytest.approx(vi, rel=1e-3), maneuver
        # the dt study row: RK4 keeps its accuracy as dt grows, as the VI does
        for m, quoted in (("waypoint", [0.269, 0.268, 0.268, 0.272]),
                          ("waypoint_fast", [0.717, 0.698, 0.709, 0.749])):  # fmt: skip
            rk4 = [metric("rmse_xy_ft", controller="acados-nmpc", planner_dt=d, maneuver=m)
                   for d in dts]  # fmt: skip
            assert [round(r, 3) for r in rk4] == quoted, m
            assert rk4[-1] < dt["euler-ddp", m][-1]
    report = open("results/report/report.md").read()
    assert "VI vs Euler: the dt study" in report and "learning_curve_ppo.png" in report
    # run again: the study is done, nothing reruns
    assert main(["--no-progress", "--no-report"]) == 0
    assert f"resumed; {EPISODES} episodes, {EPISODES} were done, ran 0" in capsys.readouterr().out
