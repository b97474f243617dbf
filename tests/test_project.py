"""The project's own promises: the README's commands are what CI runs and what is installed."""

from __future__ import annotations

import re
import shutil
import tomllib
from importlib.metadata import entry_points
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.+?)\n```", quick)


def test_readme_quick_start_has_exactly_two_commands():
    commands = readme_commands()
    assert len(commands) == 2
    assert commands[0].startswith("pip install torch==2.13.0")


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert ci[-1] == readme_commands()[1]
    assert "torch==2.13.0" in (ROOT / ".ci" / "run").read_text()


def test_console_scripts_are_installed():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    for name in scripts:
        assert shutil.which(name), f"console script {name} is declared but not installed"


def test_benchmark_entry_point_resolves():
    (bench,) = [ep for ep in entry_points(group="slung_env.benchmarks") if ep.name == "integrators"]
    assert callable(bench.load())
