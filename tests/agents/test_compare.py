"""slung-compare-learners: the spreads over seeds, the conditions, one small real run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from agents.compare import CONDITIONS, _condition, arm_study, compare, summarize


def _row(controller, maneuver, cost, condition="nominal", failure=""):
    row = {"controller": controller, "maneuver": maneuver, "failure": failure,
           **{k: v[0] for k, v in CONDITIONS[condition].items()}}  # fmt: skip
    if not failure:
        row |= {"cost": cost, "rmse_xy_ft": cost / 100}
    return row


def test_learners_spread_over_training_seeds_baselines_over_held_out_seeds():
    base = [_row("damping", "hover", c) for c in (10.0, 12.0, 14.0, 20.0)]
    base.append(_row("damping", "hover", 0.0, failure="ground"))
    base.append(_row("damping", "hover", 99.0, condition="wind 5 m/s"))
    seeds = {f"distilled-{i}": [_row("distilled", "hover", c + i) for c in (1.0, 3.0)]
             for i in range(3)}  # fmt: skip
    out = summarize({"baselines": base, **seeds}, {"distilled": list(seeds)})
    damping = out["nominal"]["hover"]["damping"]
    values = np.array([10.0, 12.0, 14.0, 20.0])
    half = stats.t.ppf(0.975, 3) * values.std(ddof=1) / 2.0
    assert damping["cost"] == pytest.approx([values.mean(), half], rel=1e-12)
    assert damping["n"] == 5 and damping["failed"] == 1
    assert out["wind 5 m/s"]["hover"]["damping"]["cost"] == [99.0, 0.0]
    learned = out["nominal"]["hover"]["distilled"]
    means = np.array([2.0, 3.0, 4.0])  # each training seed's mean over its held-out seeds
    half = stats.t.ppf(0.975, 2) * means.std(ddof=1) / np.sqrt(3)
    assert learned["cost"] == pytest.approx([3.0, half], rel=1e-12)
    assert learned["training_seeds"] == 3 and learned["n"] == 6


def test_every_condition_is_named_back_from_its_row():
    for name in CONDITIONS:
        assert _condition(_row("x", "hover", 1.0, condition=name)) == name
    assert _condition({"wind_speed": 3.0}) == "?"


def test_an_arm_is_a_block_per_condition_of_held_out_seeds():
    study = arm_study("a", ["damping"], {}, list(CONDITIONS), seeds=(1000, 1001))
    assert [b.name for b in study.blocks] == list(CONDITIONS)
    episodes = study.episodes()
    assert len(episodes) == 3 * 3 * 2  # conditions x maneuvers x seeds
    assert {e.randomization for e in episodes} == {"off", "mass_length"}
    assert all(e.observation_mode == "synthetic" and e.navigation_errors for e in episodes)


def test_a_small_comparison_runs_resumes_and_writes_its_summary_and_figure(tmp_path):
    kwargs = dict(
        conditions=("nominal", "mass, length"),
        seeds=(1000,),
        baselines=("damping", "reference"),
        workers=1,
        duration=3.0,
        progress=False,
    )
    first = compare(tmp_path, {}, **kwargs)
    assert (tmp_path / "comparison.png").is_file()
    assert json.loads((tmp_path / "summary.json").read_text()) == first
    cell = first["results"]["mass, length"]["circle"]
    assert set(cell) == {"damping", "reference"} and cell["damping"]["failed"] == 0
    assert compare(tmp_path, {}, **kwargs) == first  # resumed: nothing runs again


def test_two_policies_with_one_directory_name_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match=r"learner: two distilled policy directories named 'p'"):
        compare(tmp_path / "out", {"distilled": [tmp_path / "a" / "p", tmp_path / "b" / "p"]},
                progress=False)  # fmt: skip
    assert not (tmp_path / "out" / "baselines").exists()


def test_learning_curves_are_drawn_from_dagger_records_and_ppo_evaluations(tmp_path):
    from pathlib import Path

    import agents
    from agents.compare import plot_learning_curves

    shipped = Path(agents.__file__).parent / "policies" / "distilled"
    run = tmp_path / "ppo"
    run.mkdir()
    costs = {"hover": 3000.0, "waypoint": 2500.0, "circle": 3300.0}
    evaluations = [{"timesteps": t, "cost": costs} for t in (0, 1000, 2000)]
    (run / "evaluations.json").write_text(json.dumps(evaluations))
    summary = {"results": {"nominal": {"hover": {"vi-ddp": {"cost": [2911.0, 62.0]}}}}}
    path = plot_learning_curves([shipped], [run], summary, tmp_path / "curves.png")
    assert path.is_file() and path.stat().st_size > 10_000
