"""Fixtures: test controllers registered as a real distribution (seen by spawned workers)."""

from __future__ import annotations

import importlib
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
ENTRY_POINTS = """[slung_env.controllers]
broken = tests.slung_env.evaluation.fake_controllers:Broken
slow = tests.slung_env.evaluation.fake_controllers:Slow
"""


@pytest.fixture
def test_controllers(tmp_path_factory, monkeypatch):
    """Registers `broken` and `slow` (fake_controllers.py) through an entry-point distribution
    on sys.path and PYTHONPATH, so this process, its spawned workers and CLI subprocesses all
    find them. Returns the environment for a subprocess."""
    root = tmp_path_factory.mktemp("dist")
    info = root / "slung_test_controllers-0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: slung-test-controllers\n"
                                   "Version: 0.0\n")  # fmt: skip
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.syspath_prepend(str(REPO))
    path = os.pathsep.join([str(REPO), str(root), os.environ.get("PYTHONPATH", "")])
    monkeypatch.setenv("PYTHONPATH", path.rstrip(os.pathsep))
    importlib.invalidate_caches()
    return dict(os.environ)
