"""`help(SlungLoadEnv)` is the env's spec: its sections, and every argument and info key the
env has, documented (a new argument or key without a line here fails)."""

from __future__ import annotations

import inspect
import re

import numpy as np

from slung_env.env import SlungLoadEnv

SECTIONS = ("## Action Space", "## Observation Space", "## Rewards", "## Starting State",
            "## Episode End", "## Arguments", "## info", "## Version History")  # fmt: skip


def table_names(section: str) -> set[str]:
    """The first column of the Markdown table in `section` of the class docstring."""
    doc = inspect.getdoc(SlungLoadEnv)
    text = doc.split(section, 1)[1].split("\n## ", 1)[0]
    return {
        name.strip()
        for row in re.findall(r"^\| ([^|]*) \|", text, flags=re.M)
        for name in row.split(",")
        if name.strip() and name.strip() not in ("name", "key", "---")
    }


def test_the_class_docstring_has_every_section():
    doc = inspect.getdoc(SlungLoadEnv)
    positions = [doc.index(section) for section in SECTIONS]
    assert positions == sorted(positions)
    assert "-1e6" in doc  # the failure rule of the rewards


def test_every_argument_is_in_the_arguments_table():
    parameters = set(inspect.signature(SlungLoadEnv).parameters)
    assert table_names("## Arguments") == parameters


def test_every_info_key_and_observation_key_is_documented():
    env = SlungLoadEnv("hover", observation_mode="true", duration=1.0)
    obs, reset_info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(9) + np.concatenate([obs["vehicle_position"],
                                                            np.zeros(6)]))  # fmt: skip
    assert table_names("## info") == set(info)
    doc = inspect.getdoc(SlungLoadEnv).split("## info", 1)[1]
    assert all(f'"{key}"' in doc for key in reset_info), sorted(reset_info)
    assert table_names("## Observation Space") == set(obs)
