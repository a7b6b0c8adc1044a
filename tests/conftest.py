"""What the tests share: a headless matplotlib, one task per session, inline scenarios, and
how the suite splits over pytest-xdist's workers (``make test``: ``-n 2 --dist loadgroup``).

Under xdist every test file is one unit of work (an ``xdist_group`` named after the file):
its module-scoped fixtures (a study's quick run, a sweep of throws) then run once, on one
worker, instead of once on each worker that gets a few of its tests. Files that read one
session-scoped run share a group (``SHARED``). The heaviest files go first (``HEAVY``, from
``--durations``), so that the last unit to start is a short one.
"""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")  # before any test imports matplotlib

import pytest  # noqa: E402

from diagrams.scenario import load_scenario  # noqa: E402
from diagrams.task import ThrowTask  # noqa: E402

# Files that read one session-scoped fixture: one worker runs them all, and the fixture once.
SHARED: dict[str, str] = {}
# The files that take longest, heaviest first (seconds of a -n 2 run, measured with
# --durations=0); the rest follow in their collection order.
HEAVY = [
    "test_aim_2d.py",
]


def pytest_collection_modifyitems(session, config, items):
    """Under xdist: one group per file (or per SHARED name), the HEAVY files first."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    rank = {name: i for i, name in enumerate(HEAVY)}
    groups = {}
    for item in items:
        name = item.path.name
        group = SHARED.get(name, name)
        groups.setdefault(group, len(groups))
        item.add_marker(pytest.mark.xdist_group(group))

    def order(item):
        group = SHARED.get(item.path.name, item.path.name)
        return (rank.get(group, len(HEAVY)), groups[group])

    items.sort(key=order)  # stable: a file's tests keep their order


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
