"""The Learner protocol (systems.learners.protocols.Learner): every learner of diagrams.learn.METHODS
and the throw's own (its registry spec's: "modular") satisfies it, by name and by behaviour; and
no module reaches into another's private names.

Drake-free: the tasks here are analytic."""

from __future__ import annotations

import ast
import math
import pathlib

import numpy as np
import pytest

from diagrams.learn import learner_names, make_learner
from systems.learners.model_adapters import LinearModel
from systems.learners.protocols import (
    AttemptObserver,
    CarriesTo,
    ContextObserver,
    Learner,
    MissEstimator,
    Outcome,
)
from systems.learners.sessions import run_session
from systems.models.ballistic_model import ThrowModel

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROJECT = ("systems", "diagrams", "analysis", "sdf")
THROW_LEARNERS = learner_names("throw")  # METHODS and the throw's own


class LinearTask:
    """A Task of the protocol: Ŝ(c) = −2c, p_d = −1 (so c_0 = Ŝ⁻¹(p_d) = 0.5), and the true
    S(c) = −2c + 0.1, read exactly: c* = 0.55 (σ = 1 cm is what the learners assume)."""

    m, sigma = 1, 0.01
    model = LinearModel([[-2.0]], [0.0])
    p_d = np.array([-1.0])

    @staticmethod
    def S(c):
        return np.array([-2.0 * float(c[0]) + 0.1])


class ThrowModelTask:
    """The modular learner needs the memo's ThrowModel (its modules are that model's halves):
    the model a 0.164 m link, the truth a 0.17 m one, read exactly."""

    task_name = "throw"  # the throw's learners, "modular" among them
    m, sigma = 1, 0.01
    model = ThrowModel(0.164, 5.75)
    truth = ThrowModel(0.17, 5.75)
    p_d = np.array([-0.9])

    def S(self, c):
        return self.truth.S_hat(c)


def task_for(method):
    return ThrowModelTask() if method == "modular" else LinearTask()


@pytest.mark.parametrize("method", sorted(THROW_LEARNERS))
def test_every_learner_of_methods_is_a_learner(method):
    task = task_for(method)
    learner = make_learner(task, method)
    assert isinstance(learner, Learner)
    assert isinstance(learner.name, str) and learner.name
    assert learner.model is task.model
    np.testing.assert_array_equal(learner.p_d, task.p_d)


@pytest.mark.parametrize("method", sorted(THROW_LEARNERS))
def test_every_learner_takes_a_first_command_an_observation_and_a_next_command(method):
    task = task_for(method)
    learner = make_learner(task, method)
    c_star = (0.55 if method != "modular"
              else float(task.truth.S_hat_inv(task.p_d)[0]))
    c0 = learner.first_command()
    # every learner starts where the model aims: Ŝ⁻¹(p_d) (0.5 on the linear task)
    assert c0.shape == (1,)
    np.testing.assert_allclose(c0, task.model.S_hat_inv(task.p_d), rtol=1e-12)
    assert isinstance(learner.last_rule, str) and isinstance(learner.last_clipped, bool)
    e0 = task.S(c0) - task.p_d
    if isinstance(learner, AttemptObserver):
        learner.observe_attempt(c0, Outcome(task.S(c0)))  # no release in it: nothing to read
    learner.observe(c0, e0)
    c1 = learner.next_command()
    assert c1.shape == (1,) and np.all(np.isfinite(c1))
    assert isinstance(learner.last_rule, str) and isinstance(learner.last_clipped, bool)
    assert learner.delta is None or np.asarray(learner.delta).shape == (1,)
    # one exact reading moves every learner toward c* (the model's slope is right in sign)
    assert abs(c1[0] - c_star) < abs(c0[0] - c_star)
    # asking again without a new observation changes nothing
    np.testing.assert_array_equal(learner.next_command(), c1)
    with pytest.raises(ValueError):
        learner.observe(c1, np.array([math.nan]))


def test_the_fixed_model_learner_on_the_linear_task_is_exact_in_one_step():
    # Hand-worked: Delta = −e_0 = −0.1, c_1 = Ŝ⁻¹(−1 − 0.1) = 0.55 = c*.
    learner = make_learner(LinearTask(), "fixed")
    c0 = learner.first_command()
    learner.observe(c0, LinearTask.S(c0) - LinearTask.p_d)
    assert learner.next_command()[0] == pytest.approx(0.55, abs=1e-15)
    np.testing.assert_allclose(learner.delta, [-0.1], atol=1e-15)


def test_the_optional_parts_are_where_they_are_documented():
    have = {method: make_learner(task_for(method), method) for method in THROW_LEARNERS}
    assert {m for m, x in have.items() if isinstance(x, MissEstimator)} == {"kalman", "local"}
    assert {m for m, x in have.items() if isinstance(x, AttemptObserver)} == {"modular"}
    assert {m for m, x in have.items() if isinstance(x, CarriesTo)} == {
        "fixed", "fixed_gain", "stochastic", "local", "planned", "modular"}
    assert not any(isinstance(x, ContextObserver) for x in have.values())
    assert not isinstance(object(), Learner)


def test_a_session_gives_each_attempts_result_to_an_attempt_observer():
    # The modular learner reads a throw's release from the attempt's result, whatever the task:
    # run_session hands it the result (here a stand-in with the ThrowResult's two fields).
    task = ThrowModelTask()
    k = task.truth.speed_factor()

    class Result:
        status = "hit"

        def __init__(self, c):
            self.p = task.truth.S_hat(c)
            self.release_angle = math.radians(135.0)
            self.release_rate = -k / float(c[0])

    learner = make_learner(task, "modular")
    session = run_session(lambda c: Result(c), learner, tolerance=1e-4, max_attempts=3,
                          stop_rule="never", stall_window=0)
    assert len(learner.releases) == len(session.history) == 3
    for release, record in zip(learner.releases, session.history):
        assert release.c == record.c[0]
        assert release.swing == pytest.approx(k)  # s = −ω c: the quintic's peak factor


# ---------------------------------------------------------------------------------------
# No module reaches into another's private names
# ---------------------------------------------------------------------------------------
def _modules():
    for package in ("systems", "diagrams", "analysis"):
        for path in sorted((ROOT / package).rglob("*.py")):
            yield path, ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def test_no_module_imports_a_private_name_of_another_project_module():
    found = []
    for path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 \
                    and node.module.split(".")[0] in PROJECT:
                found += [f"{path.relative_to(ROOT)}:{node.lineno}: {node.module}.{a.name}"
                          for a in node.names if a.name.startswith("_")]
            if isinstance(node, ast.Import):
                found += [f"{path.relative_to(ROOT)}:{node.lineno}: {a.name}" for a in node.names
                          if a.name.split(".")[0] in PROJECT
                          and any(part.startswith("_") and part != "__init__"
                                  for part in a.name.split("."))]
    assert found == []


# namedtuple's public API is spelt with an underscore
NAMEDTUPLE_API = {"_asdict", "_replace", "_fields", "_make", "_field_defaults"}


def _outside_modules(tree):
    """Names bound by ``import X`` (or ``import X as Y``) to modules outside the project: what
    they expose privately (argparse's action classes) is not this project's business."""
    return {a.asname or a.name.split(".")[0] for node in ast.walk(tree)
            if isinstance(node, ast.Import) for a in node.names
            if a.name.split(".")[0] not in PROJECT}


def test_no_module_reaches_into_another_objects_private_attributes():
    # Private attributes of the project's objects are read on self or cls only (and `new`, the
    # copy of self that a carry_to makes; `other`, the same class's operand of __eq__; super(),
    # the class's own base): ModularModel once called its learner's private methods.
    found = []
    for path, tree in _modules():
        outside = _outside_modules(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                    and not node.attr.startswith("__") and node.attr not in NAMEDTUPLE_API:
                if isinstance(node.value, ast.Name) and node.value.id in (
                        "self", "cls", "new", "other", *outside):
                    continue
                if isinstance(node.value, ast.Call) and ast.unparse(node.value.func) == "super":
                    continue
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
    assert found == []


def test_the_private_name_checks_can_fail():
    # The checks see what they are for: the two patterns this project once had.
    tree = ast.parse("from systems.learners.vectors import _vec\nx = self._l._arm(1.0)\n")
    imports = [a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names]
    attrs = [ast.unparse(n) for n in ast.walk(tree) if isinstance(n, ast.Attribute)
             and n.attr.startswith("_") and not (isinstance(n.value, ast.Name)
                                                and n.value.id in ("self", "cls", "new"))]
    assert imports == ["_vec"] and attrs == ["self._l._arm"]
