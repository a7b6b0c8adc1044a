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
import pathlib

os.environ.setdefault("MPLBACKEND", "Agg")  # before any test imports matplotlib

import pytest  # noqa: E402

from diagrams.throw.task import ThrowTask  # noqa: E402
from tests.helpers import PAPER_TABLE_README, run_with_a_terminal_for_stderr, scenario_from_yaml  # noqa: E402

# Files that read one session-scoped fixture: one worker runs them all, and the fixture once.
SHARED = {"test_paper_table.py": "paper_table", "test_progress.py": "paper_table"}
# The units that take longest, heaviest first (seconds of tests' own time in a -n 2 run,
# --durations=0, 2026-12-22, 1160 tests in 546 s on a host where one throw's program used
# 3.1 s of CPU: 106 to 10 s each); the rest follow in their collection order. test_aim_2d's
# seed study reads no module fixture: a unit of its own.
HEAVY = [
    "test_fast_path.py", "test_aim_2d.py", "test_batch.py", "test_task_2d.py", "test_figures.py",
    "test_modular.py", "test_noise_filtering.py", "paper_table", "test_throw.py", "test_replay.py",
    "test_benchmark.py", "test_paths.py", "test_yaw_arm.py", "test_stop_rule_rate.py",
    # issue 25's, placed by their -n 0 times on a loaded host (70, 45 and 40 s), not yet ranked
    "test_peers_throw.py", "test_peers_juggle.py", "test_peers.py",
    "test_continuous_flight.py",  # ≈ 100 s -n 0 on a loaded host
    "test_layout.py", "aim_2d_seed_study", "test_miss_bound.py", "test_transfer.py",
    "test_outputs.py", "test_learning_cli.py", "test_gym_env.py", "test_numerics.py",
    "test_timestep.py", "test_convergence.py", "test_task_contract.py",
]
# Single tests that are a unit of their own (their file's module fixtures unused).
OWN_UNIT = {"tests/throw/test_aim_2d.py::test_the_seed_study": "aim_2d_seed_study"}


def pytest_collection_modifyitems(session, config, items):
    """Under xdist: one group per file (or per SHARED or OWN_UNIT name), the HEAVY first."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    rank = {name: i for i, name in enumerate(HEAVY)}
    groups = {}
    def unit(item):
        return OWN_UNIT.get(item.nodeid) or SHARED.get(item.path.name, item.path.name)

    for item in items:
        group = unit(item)
        groups.setdefault(group, len(groups))
        item.add_marker(pytest.mark.xdist_group(group))

    def order(item):
        group = unit(item)
        return (rank.get(group, len(HEAVY)), groups[group])

    items.sort(key=order)  # stable: a file's tests keep their order


@pytest.fixture(scope="session")
def task() -> ThrowTask:
    """The default robot, built once for the whole test session."""
    return ThrowTask()


@pytest.fixture(scope="session")
def m2_task() -> ThrowTask:
    """The default m = 2 robot (the fast path, target 0.3 m to the side), built once."""
    return ThrowTask(scenario_from_yaml("target: {commands: 2, lateral: 0.3}"))


@pytest.fixture(scope="session")
def first_throw(task):
    """The inverse model's first command c₀, camera seed 3."""
    return task.throw(task.c0, seed=3)


ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def paper_table_run(tmp_path_factory):
    """One quick run of ``python -m analysis.paper_table --json`` with its stderr on a terminal,
    writing a markdown file, a README block and a throw log: tests/throw/test_paper_table.py checks
    what it wrote, tests/core/test_progress.py that its JSON stayed clean beside the progress bar."""
    tmp = tmp_path_factory.mktemp("paper_table")
    markdown, readme, log = tmp / "out" / "table.md", tmp / "README.md", tmp / "throws.jsonl"
    readme.write_text(PAPER_TABLE_README)
    code, out, terminal = run_with_a_terminal_for_stderr(
        "-m", "analysis.paper_table", "--quick", "--json", "--markdown", str(markdown),
        "--readme", str(readme), "--log", str(log), cwd=tmp)
    return dict(code=code, out=out, terminal=terminal, markdown=markdown, readme=readme, log=log)


@pytest.fixture
def no_robot(monkeypatch):
    """Fails the test if a ThrowTask is built or thrown, or the program opens a Meshcat."""
    import diagrams.throw.program

    def refuse(*args, **kwargs):
        raise AssertionError("the robot was built, thrown or shown before the refusal")
    monkeypatch.setattr(ThrowTask, "__init__", refuse)
    monkeypatch.setattr(ThrowTask, "simulate", refuse)
    monkeypatch.setattr(diagrams.throw.program, "Meshcat", refuse)

