"""The learners' held-out comparison that docs/learners.md and the README quote: the tables are
the committed summary's, the targets hold in it, and the shipped policy reproduces its row."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.compare import MANEUVERS, arm_study, markdown_tables

ROOT = Path(__file__).resolve().parents[2]
SUMMARY = ROOT / "docs" / "learners" / "summary.json"


def _summary() -> dict:
    return json.loads(SUMMARY.read_text())


def test_the_quoted_tables_are_the_committed_summary():
    tables = markdown_tables(_summary())
    assert tables.strip() in (ROOT / "docs" / "learners.md").read_text()
    nominal = tables.split("\n\n**")[0]  # the first block: nominal conditions
    assert nominal.strip() in (ROOT / "README.md").read_text()


def test_the_distilled_planner_meets_the_learner_targets_on_held_out_seeds():
    # the targets: cost <= the damping law's and <= 2x VI-DDP's on every maneuver, nominal
    # conditions (means; the distilled row is the mean over its training seeds)
    summary = _summary()
    nominal = summary["results"]["nominal"]
    assert summary["seeds"] == list(range(1000, 1010))
    for maneuver in MANEUVERS:
        cell = nominal[maneuver]
        distilled = cell["distilled"]
        assert distilled["training_seeds"] >= 5 and distilled["failed"] == 0
        assert distilled["cost"][0] <= cell["damping"]["cost"][0], maneuver
        assert distilled["cost"][0] <= 2.0 * cell["vi-ddp"]["cost"][0], maneuver


@pytest.mark.slow
def test_the_shipped_distilled_policy_reproduces_its_held_out_row(tmp_path):
    from slung_env.evaluation.runner import run_study
    from slung_env.evaluation.store import RunDirectory

    study = arm_study("check", ["distilled"], {}, ["nominal"])
    run_study(study, tmp_path, existing="resume", progress=False)
    rows = list(RunDirectory(tmp_path).rows())
    nominal = _summary()["results"]["nominal"]
    for maneuver in MANEUVERS:
        cost = np.mean([r["cost"] for r in rows if r["maneuver"] == maneuver])
        # the shipped policy is training seed 0, the first of the summary's arms; the episodes
        # are deterministic, but the summary was measured before the load filter gained its
        # wind states (issue 14), which in calm air move a cost by a few tenths of a percent
        # (measured: the hover 2,911.4 against 2,905.6, 0.2 %); 1 % holds that drift and no more
        expected = nominal[maneuver]["distilled"]["per_training_seed"][0]
        assert cost == pytest.approx(expected, rel=1e-2), maneuver
