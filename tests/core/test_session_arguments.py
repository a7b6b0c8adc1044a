"""The library's session entry points, learn() (diagrams.learn) and run_session
(systems.learners.sessions), refuse a bad argument with a ValueError naming it before any
attempt, and a model that returns a non-finite command is the model's error: no attempt is
made with it. On a task worked by hand (no Drake)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from diagrams.learn import learn
from diagrams.seeds import MAX_SEED
from systems.learners.memo import FixedModelLearner, RefinedModelLearner
from systems.learners.model_adapters import LinearModel, ScalarModel
from systems.learners.sessions import StopRule, run_session


@dataclasses.dataclass
class Reading:
    p: np.ndarray
    status: str


class CountingTask:
    """S(c) = c − 0.1 read exactly, p_d = 0, Ŝ = ``model`` (default Ŝ(c) = c); counts the
    contexts begun and the attempts made."""

    m, sigma = 1, 0.0
    p_d = np.array([0.0])

    def __init__(self, model=None):
        self.model = LinearModel([[1.0]], [0.0]) if model is None else model
        self.begun, self.commands = 0, []

    def begin(self, *, seed):
        self.begun += 1
        return None

    def attempt(self, c, *, seed):
        self.commands.append(np.array(c, dtype=float))
        return Reading(np.array([float(c[0]) - 0.1]), "hit")


def counting_S():
    commands = []

    def S(c):
        commands.append(np.array(c, dtype=float))
        return np.array([float(c[0]) - 0.1])

    return S, commands


BAD = [  # (argument, value)
    ("max_attempts", 0), ("max_attempts", -3), ("max_attempts", True), ("max_attempts", 2.5),
    ("max_attempts", "3"), ("max_attempts", None),
    ("tolerance", math.inf), ("tolerance", math.nan), ("tolerance", -0.01),
    ("tolerance", "0.02"), ("tolerance", True), ("tolerance", None),
    ("stall_window", -1), ("stall_window", 1.5), ("stall_window", True),
    ("divergence_window", -1), ("divergence_window", 2.0), ("divergence_window", False),
    ("stop_rule", "bogus"), ("stop_rule", 42),
]


@pytest.mark.parametrize("name, value", BAD)
def test_learn_refuses_a_bad_argument_by_name_before_any_attempt(name, value):
    task = CountingTask()
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        learn(task, "fixed", **{name: value})
    assert task.begun == 0 and task.commands == []


@pytest.mark.parametrize("name, value", [bad for bad in BAD if bad != ("tolerance", -0.01)] + [
    ("sigma", -0.01), ("sigma", math.nan), ("max_failures", 0), ("retreat_fraction", 0.0),
    ("retreat_fraction", 1.5), ("stall_factor", math.inf), ("stall_floor", -1.0)])
def test_run_session_refuses_a_bad_argument_by_name_before_any_attempt(name, value):
    S, commands = counting_S()
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        run_session(S, FixedModelLearner(LinearModel([[1.0]], [0.0]), [0.0]), **{name: value})
    assert commands == []


@pytest.mark.parametrize("seed", [-1, MAX_SEED + 1, 1.5, True, "0", None, np.float64(2.0)])
def test_learn_refuses_a_bad_seed_by_name_before_any_attempt(seed):
    task = CountingTask()
    with pytest.raises(ValueError, match=r"^seed\b"):
        learn(task, "fixed", seed=seed)
    assert task.begun == 0 and task.commands == []


def test_a_session_whose_last_seed_is_out_of_range_is_refused():
    task = CountingTask()
    with pytest.raises(ValueError, match="seeds end at"):
        learn(task, "fixed", seed=MAX_SEED - 2, max_attempts=4)
    assert task.commands == []


def test_the_arguments_at_their_edges_are_taken():
    """A budget of 1, tolerance 0 (only an exact hit succeeds: one long session that records
    every attempt), windows of 0 (off), the largest seed that the budget allows, a StopRule."""
    task = CountingTask()
    session = learn(task, "fixed", max_attempts=1, tolerance=0.0, stall_window=0,
                    divergence_window=0, seed=MAX_SEED, stop_rule=StopRule("first"))
    assert session.result.stop_reason == "budget" and len(task.commands) == 1
    S, commands = counting_S()
    result = run_session(S, FixedModelLearner(LinearModel([[1.0]], [0.0]), [0.0]),
                         max_attempts=np.int64(2), tolerance=0.05, stall_window=np.int64(0))
    assert result.stop_reason == "converged" and len(commands) == 2
    # run_session takes a tolerance below 0 (no reading is within it: the whole budget)
    S, commands = counting_S()
    result = run_session(S, FixedModelLearner(LinearModel([[1.0]], [0.0]), [0.0]),
                         max_attempts=3, tolerance=-1.0, stop_rule="first", stall_window=0)
    assert result.stop_reason == "budget" and len(commands) == 3


def nan_after_first(bad):
    """Ŝ(c) = c, whose inverse breaks off |p| < 0.05, returning ``bad`` there (as a
    hand-written inverse with a square root of a negative number does): the first command
    Ŝ⁻¹(0) = 0 is finite, the fixed-model one after e_0 = −0.1 is Ŝ⁻¹(0.1) = ``bad``."""
    return ScalarModel(lambda c: c, lambda p: p if abs(p) < 0.05 else bad, lambda c: 1.0)


NON_FINITE = "model returned a non-finite command"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_first_command_that_is_not_finite_is_the_models_error(bad):
    model = ScalarModel(lambda c: c, lambda p: bad, lambda c: 1.0)
    S, commands = counting_S()
    with pytest.raises(ValueError, match=NON_FINITE):
        run_session(S, FixedModelLearner(model, [0.0]))
    assert commands == []
    task = CountingTask(model)
    with pytest.raises(ValueError, match=NON_FINITE):
        learn(task, "fixed")
    assert task.commands == []


@pytest.mark.parametrize("bad", [math.nan, math.inf])
@pytest.mark.parametrize("learner", [FixedModelLearner, RefinedModelLearner])
def test_a_later_command_that_is_not_finite_is_the_models_error(bad, learner):
    S, commands = counting_S()
    with pytest.raises(ValueError, match=NON_FINITE) as raised:
        run_session(S, learner(nan_after_first(bad), [0.0]))
    assert len(commands) == 1 and np.all(np.isfinite(commands[0]))
    assert "attempt 1" in str(raised.value) and "task" not in str(raised.value)
    task = CountingTask(nan_after_first(bad))
    with pytest.raises(ValueError, match=NON_FINITE):
        learn(task, learner(task.model, task.p_d))
    assert len(task.commands) == 1
