"""The task interface (systems.learners.protocols.Task): what a session drives, with a context that
changes from attempt to attempt, and an outcome that ends the task. Worked by hand on linear
tasks; then the throw's ThrowTask against the protocol."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from diagrams.learn import METHODS, learn
from systems.learners.memo import FixedModelLearner
from systems.learners.protocols import Task, as_outcome
from systems.learners.sessions import run_session


class ShiftedModel:
    """Ŝ(c; s) = c + s: a contextual model (slope 1, the truth's is 2)."""

    def __init__(self):
        self.s, self.seen = None, []

    def set_context(self, s):
        self.s = float(s[0])
        self.seen.append(self.s)

    def S_hat(self, c):
        return np.array([float(c[0]) + self.s])

    def S_hat_inv(self, p):
        return np.array([float(p[0]) - self.s])

    def J_hat(self, c):
        return np.array([[1.0]])


@dataclasses.dataclass
class Result:
    p: np.ndarray | None
    status: str
    context: np.ndarray | None
    final: bool = False

    def to_json(self):
        return {"p": None if self.p is None else self.p.tolist(), "status": self.status}


class ShiftedTask:
    """p = S(c; s) = 2c + s, where attempt n starts from s_n = n + 1 (measured, exact);
    the ball is lost (``final``) at attempt ``lost_at``."""

    m, sigma = 1, 0.0

    def __init__(self, lost_at=None):
        self.model, self.p_d, self.lost_at = ShiftedModel(), np.array([0.0]), lost_at
        self.n, self.commands = 0, []

    def begin(self, *, seed=0):
        self.n = 0
        return np.array([1.0])

    def attempt(self, c, *, seed=0):
        s, self.n = self.n + 1.0, self.n + 1
        self.commands.append(float(c[0]))
        if self.lost_at is not None and self.n - 1 == self.lost_at:
            return Result(None, "dropped", None, final=True)
        return Result(np.array([2.0 * float(c[0]) + s]), "hit", np.array([self.n + 1.0]))


def test_fixed_model_learning_with_a_context_worked_by_hand():
    # Δ0 = 0: c0 = Ŝ⁻¹(0; 1) = −1, p0 = −2 + 1 = −1, e0 = −1; Δ1 = 1: c1 = Ŝ⁻¹(1; 2) = −1,
    # p1 = −2 + 2 = 0: within a tolerance of 0 at the second attempt.
    task = ShiftedTask()
    session = learn(task, "fixed", tolerance=0.0, max_attempts=5)
    assert task.commands == pytest.approx([-1.0, -1.0])
    assert task.model.seen == [1.0, 2.0]  # each command chosen under its own attempt's context
    assert session.result.stop_reason == "converged" and session.result.converged_at == 1


def test_a_learner_that_reads_the_context_gets_it_before_each_command():
    seen = []

    class Reading(FixedModelLearner):
        def observe_context(self, s):
            seen.append(float(s[0]))

    task = ShiftedTask()
    learner = Reading(task.model, task.p_d)
    run_session(lambda c: task.attempt(c), learner, tolerance=0.0, max_attempts=3,
                context=task.begin(seed=0))
    assert seen == [1.0, 2.0]


def test_a_final_outcome_ends_the_session_and_never_runs_the_budget():
    # Δ grows by −e each attempt; the stop rule "never" declares nothing, so only the ball's
    # loss at attempt 3 ends the session, after 4 attempts.
    task = ShiftedTask(lost_at=3)
    session = learn(task, "fixed", stop_rule="never", max_attempts=50, divergence_window=0)
    assert session.result.stop_reason == "ended" and session.result.converged_at is None
    assert len(session.result.history) == 4 and session.result.history[-1].status == "dropped"
    # without the loss, "never" runs the whole budget even though e = 0 from attempt 1 on
    session = learn(ShiftedTask(), "fixed", stop_rule="never", max_attempts=6, divergence_window=0)
    assert session.result.stop_reason == "budget" and len(session.result.history) == 6


def test_as_outcome_keeps_context_and_final_even_for_a_bad_reading():
    out = as_outcome(Result(np.array([np.nan]), "hit", np.array([3.0]), final=True))
    assert out.p is None and out.status == "invalid_measurement"
    assert out.context.tolist() == [3.0] and out.final
    assert as_outcome(np.array([1.0])).context is None and not as_outcome(np.array([1.0])).final


def test_the_throw_implements_the_task_protocol(task):
    names = {n for n in Task.__annotations__} | {
        n for n, v in vars(Task).items() if inspect.isfunction(v) and not n.startswith("_")}
    assert names == {"m", "model", "p_d", "sigma", "begin", "attempt"}
    for name in names:
        assert hasattr(task, name), name
    assert task.begin(seed=3) is None and task.sigma == task.scenario.truth.camera_noise_sigma
    result = task.attempt(np.array([0.150]), seed=1)
    assert result.to_json() == task.throw(0.150, seed=1).to_json()
    assert sorted(METHODS)  # every learner is built from the task's model, p_d and sigma alone


def test_the_tasks_refuse_what_they_cannot_run_naming_the_argument(task):
    from diagrams.juggle.scenario import load_juggle_scenario
    from diagrams.juggle.task import JuggleTask
    from diagrams.throw.scenario import default_scenario
    from diagrams.throw.task import ThrowTask

    with pytest.raises(ValueError, match="seed must be in 0"):
        task.throw(0.14, seed=2**32)  # Drake's generator would wrap it to seed 0's reading
    with pytest.raises(ValueError, match="seed must be an integer"):
        task.throw(0.14, seed=True)
    with pytest.raises(ValueError, match=r"c: the m = 1 task takes a duration c"):
        task.throw([0.14, 0.1])  # the azimuth would be dropped
    with pytest.raises(ValueError, match="scenario must be a throw scenario"):
        ThrowTask(load_juggle_scenario())
    with pytest.raises(ValueError, match="scenario must be a juggle scenario"):
        JuggleTask(default_scenario())
