"""VI-DDP against Euler-DDP at dt in {0.05, 0.1, 0.2, 0.3} (the paper's Secs. 2.3, 3).

Measured (slung-dt-study), VI / Euler:
  prediction error over 12 s [m]: 0.001 / 0.44, 0.006 / 0.90, 0.023 / 1.87, 0.052 / 2.86
  closed-loop eq. 67 cost:        1977 / 1999,  1975 / 2038,  1973 / 2175,  1974 / 2383
  swing 25-35 s after the kick:   0.04-0.07 ft (VI), 0.002-0.02 ft (Euler: it damps harder,
  paying in control effort and tracking, which is why its cost is higher)
Finding: the VI's prediction stays within centimetres while Euler's errs by metres, and the
VI-DDP's closed-loop cost does not depend on dt while Euler-DDP's grows by 19% at 0.3 s. With
the true state and a new plan every 0.1 s both damp the kick; feedback hides much of Euler's
model error at these steps.
"""

from __future__ import annotations

import numpy as np
import pytest

from planners.dt_study import PAPER_TIME_STEPS, main, run_study


@pytest.fixture(scope="module")
def study():
    rows = run_study(progress=False)
    return {(r.discretization, r.dt): r for r in rows}


def test_vi_predicts_far_better_than_euler_at_every_step(study):
    for dt in PAPER_TIME_STEPS:
        vi, euler = study["vi", dt], study["euler", dt]
        assert vi.prediction_error < 0.1
        assert euler.prediction_error > 0.3
        assert euler.prediction_error > 20 * vi.prediction_error
    errors = [study["euler", dt].prediction_error for dt in PAPER_TIME_STEPS]
    assert np.all(np.diff(errors) > 0)  # Euler's error grows with dt


def test_vi_closed_loop_cost_does_not_depend_on_dt_and_euler_does(study):
    vi = np.array([study["vi", dt].closed_loop_cost for dt in PAPER_TIME_STEPS])
    euler = np.array([study["euler", dt].closed_loop_cost for dt in PAPER_TIME_STEPS])
    assert np.ptp(vi) < 0.01 * vi.mean()
    assert euler[-1] > 1.1 * euler[0]
    assert np.all(euler > vi)


def test_both_damp_the_kick_in_closed_loop(study):
    for row in study.values():
        assert row.late_swing_ft < 0.5
        assert 11.0 < row.peak_excursion_ft < 14.0
        assert row.knots == round(12.0 / row.dt)


def test_cli_writes_table_figure_and_json(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--dt", "0.3"]) == 0
    assert (tmp_path / "dt_study.png").read_bytes()[:4] == b"\x89PNG"
    assert '"discretization": "vi"' in (tmp_path / "dt_study.json").read_text()
    assert "| vi | 0.3 | 40 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path), "--dt", "0.0005"])
