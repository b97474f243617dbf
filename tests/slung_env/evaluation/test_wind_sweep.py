"""The wind sweep that docs/evaluation.md quotes: the robustness study's `wind_sweep` block,
its way-point rows for VI-DDP, the damping law and the reference follower."""

from __future__ import annotations

import numpy as np
import pytest

from slung_env.evaluation.runner import run_study
from slung_env.evaluation.store import RunDirectory
from slung_env.evaluation.study import load_study, parse_study

# docs/evaluation.md, the way-point: RMS error [ft] at 0, 3, 5, 8 m/s, the mean over the
# three held-out seeds and two directions
QUOTED = {
    "vi-ddp": (0.86, 1.99, 4.17, 9.33),
    "damping": (3.52, 3.86, 5.02, 8.87),
    "reference": (11.32, 10.38, 9.16, 8.63),
}


@pytest.mark.slow
def test_the_wind_sweep_as_quoted(tmp_path):
    (block,) = [b for b in load_study("robustness").to_dict()["block"] if b["name"] == "wind_sweep"]
    subset = {**block, "controllers": list(QUOTED), "maneuvers": ["waypoint"]}
    study = parse_study({"name": "wind_sweep", "block": [subset]})
    run_study(study, tmp_path, backend="serial", progress=False)
    rows = list(RunDirectory(tmp_path).rows())
    assert len(rows) == 3 * 4 * 2 * 3 and not any(r["failure"] for r in rows)
    measured = {
        controller: [
            np.mean([r["rmse_xy_ft"] for r in rows
                     if r["controller"] == controller and r["wind_speed"] == speed])
            for speed in (0.0, 3.0, 5.0, 8.0)
        ]
        for controller in QUOTED
    }  # fmt: skip
    for controller, quoted in QUOTED.items():
        # seeded episodes: equal to the printed rounding (0.005 ft)
        assert [round(m, 2) for m in measured[controller]] == list(quoted), controller
    # the planner's error above calm air grows with the square of the wind, as the drag does
    # (measured 0.126, 0.132, 0.132 ft per (m/s)^2 at 3, 5, 8 m/s; 10% is twice their spread)
    vi = np.array(measured["vi-ddp"])
    per_square = (vi[1:] - vi[0]) / np.array([3.0, 5.0, 8.0]) ** 2
    assert per_square.max() / per_square.min() < 1.1
