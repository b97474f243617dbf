"""The wind sweep that docs/evaluation.md quotes: the robustness study's `wind_sweep` block,
its way-point rows for VI-DDP (with its wind model and in still air), the damping law and the
reference follower."""

from __future__ import annotations

import numpy as np
import pytest

from slung_env.evaluation.runner import run_study
from slung_env.evaluation.store import RunDirectory
from slung_env.evaluation.study import load_study, parse_study

# docs/evaluation.md, the way-point: RMS error [ft] at 0, 3, 5, 8 m/s, the mean over the
# three held-out seeds and two directions
QUOTED = {
    "vi-ddp": (0.69, 0.98, 1.42, 2.23),
    "vi-ddp, still air": (0.88, 1.97, 4.08, 9.06),
    "damping": (3.52, 3.86, 4.99, 8.67),
    "reference": (11.32, 10.30, 8.94, 8.10),
}


def label(row) -> str:
    return row["controller"] + ("" if row.get("planner_wind", True) else ", still air")


@pytest.mark.slow
def test_the_wind_sweep_as_quoted(tmp_path):
    (block,) = [b for b in load_study("robustness").to_dict()["block"] if b["name"] == "wind_sweep"]
    subset = {**block, "controllers": ["vi-ddp", "damping", "reference"], "maneuvers": ["waypoint"]}
    study = parse_study({"name": "wind_sweep", "block": [subset]})
    run_study(study, tmp_path, backend="serial", progress=False)
    rows = list(RunDirectory(tmp_path).rows())
    # 4 speeds x 2 directions x 3 seeds for each of the 4 rows (VI-DDP twice)
    assert len(rows) == 4 * 4 * 2 * 3 and not any(r["failure"] for r in rows)
    measured = {
        controller: [
            np.mean([r["rmse_xy_ft"] for r in rows
                     if label(r) == controller and r["wind_speed"] == speed])
            for speed in (0.0, 3.0, 5.0, 8.0)
        ]
        for controller in QUOTED
    }  # fmt: skip
    for controller, quoted in QUOTED.items():
        # seeded episodes: equal to the printed rounding (0.005 ft)
        assert [round(m, 2) for m in measured[controller]] == list(quoted), controller
    # in still air the planner's error above calm air grows with the square of the wind, as
    # the drag does (measured 0.122, 0.128, 0.128 ft per (m/s)^2 at 3, 5, 8 m/s; 10% is
    # twice their spread); its wind model takes 73-81 % of that excess away (measured 0.19-0.27)
    vi = np.array(measured["vi-ddp, still air"])
    per_square = (vi[1:] - vi[0]) / np.array([3.0, 5.0, 8.0]) ** 2
    assert per_square.max() / per_square.min() < 1.1
    with_model = np.array(measured["vi-ddp"])
    assert np.all((with_model[1:] - with_model[0]) < 0.3 * (vi[1:] - vi[0]))
