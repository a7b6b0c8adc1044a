"""What the tests share: a headless matplotlib, one task per session, inline scenarios."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")  # before any test imports matplotlib

import pytest  # noqa: E402

from diagrams.scenario import load_scenario  # noqa: E402
from diagrams.task import ThrowTask  # noqa: E402


def scenario_from_yaml(text: str):
    """A scenario from inline YAML text; what it leaves out is the default (paper.yaml)."""
    return load_scenario(data=text)


@pytest.fixture(scope="session")
def task() -> ThrowTask:
    """The default robot, built once for the whole test session."""
    return ThrowTask()


@pytest.fixture(scope="session")
def first_throw(task):
    """The inverse model's first command c₀, camera seed 3."""
    return task.throw(task.c0, seed=3)
