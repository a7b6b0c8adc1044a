"""A task's own learners and session defaults: learn() and make_learner find a name in the shared
METHODS or in the task's registry spec (``TaskSpec.learners``), and take the spec's
``session_defaults`` under the shared ones. The stand-in tasks here are analytic; two sessions
run the real robots for an attempt or two."""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.juggle.task import JuggleTask
from diagrams.learn import (
    METHODS,
    SESSION_DEFAULTS,
    check_learner,
    learn,
    learner_names,
    make_learner,
    session_defaults,
)
from diagrams.registry import tasks
from systems.learners.context_surface import ContextSurfaceLearner
from systems.learners.model_adapters import LinearModel
from systems.learners.modular import ModularLearner


class Linear:
    """A task of one's own (no ``task_name``): Ŝ(c) = c, p_d = 0.3, the truth S(c) = c + 0.1, read
    exactly, so fixed-model learning is exact at its second attempt."""

    m, sigma = 1, 0.0
    model = LinearModel([[1.0]], [0.0])
    p_d = np.array([0.3])

    def begin(self, *, seed):
        return None

    def attempt(self, c, *, seed):
        return np.asarray(c, dtype=float) + 0.1


class LinearJuggle(Linear):
    """The same analytic task under the juggle's name: the juggle's learners and session defaults."""

    task_name = "juggle"


@pytest.fixture(scope="module")
def juggle_task() -> JuggleTask:
    return JuggleTask()


def test_methods_holds_only_the_shared_learners():
    for spec in tasks().values():
        assert not set(spec.learners) & set(METHODS), spec.name
    assert "modular" in tasks()["throw"].learners and "modular" not in METHODS
    assert {"surface", "none"} <= set(tasks()["juggle"].learners)
    assert learner_names("juggle") == [*METHODS, "surface", "none"]
    assert learner_names(Linear()) == list(METHODS)  # a task of one's own offers none


def test_a_task_builds_its_own_learners_and_refuses_another_tasks(juggle_task, task):
    surface = learn(juggle_task, "surface", max_attempts=2, seed=1)
    assert len(surface.attempts) == 2 and surface.result.method == ContextSurfaceLearner.name
    modular = learn(task, "modular", max_attempts=1, seed=1)
    assert len(modular.attempts) == 1 and modular.result.method == ModularLearner.name
    attempts = []
    with pytest.raises(ValueError, match=r"'modular'.*juggle task.*surface, none"):
        learn(juggle_task, "modular", max_attempts=2, attempts=attempts)
    assert attempts == []  # refused before any attempt
    with pytest.raises(ValueError, match=r"'surface'.*throw task.*modular"):
        make_learner(task, "surface")
    with pytest.raises(ValueError, match=r"'surface'.*the learners are fixed, refined"):
        make_learner(Linear(), "surface")


def test_learn_takes_the_tasks_session_defaults_then_the_shared_ones():
    assert session_defaults(Linear()) == SESSION_DEFAULTS
    assert session_defaults("juggle") == {"stop_rule": "never", "stall_window": 0,
                                          "divergence_window": 0}
    # A reading within tolerance stops the session of one's own task ("filtered" at σ = 0 is
    # "first"); the juggle's "never" runs its budget, and an explicit rule still wins.
    assert learn(Linear(), "fixed", max_attempts=5).result.stop_reason == "converged"
    assert learn(LinearJuggle(), "fixed", max_attempts=5).result.stop_reason == "budget"
    assert learn(LinearJuggle(), "fixed", max_attempts=5,
                 stop_rule="first").result.stop_reason == "converged"


def test_check_learner_asks_the_tasks_spec():
    check_learner("throw", "modular", 1)
    with pytest.raises(ValueError, match="modular learner learns the m = 1 task only"):
        check_learner("throw", "modular", 2)
    check_learner("throw", "refined", 2)
    with pytest.raises(ValueError, match="bracketing is an m = 1 safeguard"):
        check_learner("throw", "refined", 2, bracket=True)
    with pytest.raises(ValueError, match="'modular'.*juggle task"):
        check_learner("juggle", "modular", 3)
    check_learner("juggle", "surface", 3)
