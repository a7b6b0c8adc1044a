"""One test body over every registered task (as dm_control's domains_test): it builds from its
default scenario, satisfies the task interface, gives strict JSON, every learner it offers
builds and runs an attempt, and its program refuses a bad option with one line and exit 2.
The toy task of tests/toy_task (a folder of its own, registered by its package) runs through
the same body: a new task inherits the whole contract."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from diagrams import registry
from diagrams.learn import METHODS, learn
from diagrams.scenario_files import SCENARIO_DIR, ScenarioError
from systems.learners.protocols import Learner
from tests.helpers import EVERY_TASK

ROOT = pathlib.Path(__file__).resolve().parents[2]
TASKS = EVERY_TASK  # tests/helpers.py: diagrams' own and the toy


@pytest.fixture(scope="module")
def built():
    """Each task built once from its default scenario."""
    out = {}
    for name in TASKS:
        spec = registry.spec_of(name)
        out[name] = (spec, spec.make_task(spec.load_scenario()))
    return out


def test_the_registry_finds_diagrams_own_tasks_without_a_list():
    assert {"throw", "juggle"} <= set(registry.tasks())
    for spec in registry.tasks().values():
        assert registry.spec_of(spec.module) is spec  # a worker finds it again by its module


@pytest.mark.parametrize("name", TASKS)
def test_it_builds_from_its_default_scenario_and_satisfies_the_task_interface(built, name):
    spec, task = built[name]
    assert spec.is_scenario(task.scenario) and registry.family_of(task.scenario) is spec
    assert isinstance(task.m, int) and task.m >= 1
    assert np.asarray(task.p_d, dtype=float).shape == (task.m,)
    assert float(task.sigma) >= 0.0
    for method in ("S_hat", "S_hat_inv", "J_hat", "begin", "attempt") :
        assert callable(getattr(task.model if method.startswith(("S_", "J_")) else task, method))
    c0 = np.asarray(task.model.S_hat_inv(task.p_d), dtype=float)
    assert c0.shape == (task.m,)
    np.testing.assert_allclose(task.model.S_hat(c0), task.p_d, rtol=1e-6, atol=1e-9)
    assert np.asarray(task.model.J_hat(c0)).shape == (task.m, task.m)


@pytest.mark.parametrize("name", TASKS)
def test_one_attempt_gives_strict_json(built, name):
    spec, task = built[name]
    task.begin(seed=0)
    c0 = np.asarray(task.model.S_hat_inv(task.p_d), dtype=float)
    result = task.attempt(c0, seed=0)
    text = json.dumps(result.to_json(), allow_nan=False)
    assert json.loads(text) == result.to_json()
    assert isinstance(result.status, str) and result.status


@pytest.mark.parametrize("name", TASKS)
def test_every_learner_it_offers_builds_and_runs_one_attempt(built, name):
    spec, task = built[name]
    offered = list(METHODS) + [m for m in spec.learners if m not in METHODS]
    assert offered, name
    for method in offered:
        session = learn(task, method, max_attempts=1, seed=0, **dict(spec.session_defaults))
        assert len(session.attempts) == 1, (name, method)
        assert isinstance(session.result.history[0].c, np.ndarray) or session.result.history[0].c is not None


@pytest.mark.parametrize("name", TASKS)
def test_a_scenario_of_another_family_is_refused_in_one_line(name):
    spec = registry.spec_of(name)
    for other in (registry.spec_of(n) for n in TASKS if n != name):
        with pytest.raises(ScenarioError) as refused:
            registry.load_for(spec, other.default_scenario_path())
        assert "\n" not in str(refused.value) and f"not a {spec.name} scenario" in str(refused.value)


def test_every_scenario_file_loads_under_exactly_one_family():
    for path in sorted(SCENARIO_DIR.glob("*.yaml")):
        assert len(registry.families_loading(path)) == 1, (path.name, registry.families_loading(path))


@pytest.mark.parametrize("name", [n for n in TASKS if "." not in n])
def test_its_program_refuses_a_bad_option_with_one_line_and_exit_2(name):
    spec = registry.spec_of(name)
    run = subprocess.run([sys.executable, "-m", spec.program, "--no-such-option"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert len(run.stderr.splitlines()) == 1 and "error:" in run.stderr, run.stderr


def test_learners_satisfy_the_protocol_on_every_task(built):
    for name in TASKS:
        spec, task = built[name]
        for factory in spec.learners.values():
            assert isinstance(factory(task), Learner), (name, factory)
