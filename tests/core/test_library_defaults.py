"""Honest library defaults (issue 18): learn() and run_session() with their defaults stop a
session that does not converge within 8 throws, and declare success only when the readings
support it at the task's noise; the program's defaults are the library's."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from diagrams.learn import DEFAULT_ATTEMPTS, MEMO_STOP_RULE, SESSION_DEFAULTS, learn
from systems.learners.memo import FixedModelLearner
from systems.learners.model_adapters import LinearModel
from systems.learners.sessions import DEFAULT_STALL_WINDOW, DEFAULT_STOP_RULE, run_session
from tests.helpers import scenario_from_yaml

TOLERANCE = 0.02
# The camera's noise on attempts 0, 1, 2, ... [m], given (σ = 1 cm: the first is a 2.5σ draw).
NOISE = [0.025, 0.010, -0.005, 0.004, -0.008, 0.002]


@dataclasses.dataclass
class Reading:
    p: np.ndarray
    status: str
    true_p: float


class NoisyLinearTask:
    """A Task (systems.learners.protocols.Task) worked by hand. Ŝ(c) = c, p_d = 0, the truth
    S(c) = c − 0.1 (so c* = 0.1), read with the noise NOISE[seed]; σ = 1 cm.

    Fixed-model learning: c_0 = 0, and c_{n+1} = c_n − e_n, so the true miss is
    t_n = −ν_{n−1} and the reading e_n = ν_n − ν_{n−1}:
      n = 0: c 0,     t −0.100, e −0.075
      n = 1: c 0.075, t −0.025, e −0.015   "first" declares success: a false one (2.5 cm)
      n = 2: c 0.090, t −0.010, e −0.015
    "filtered" (σ = 1 cm, z = 1.645): at n = 1 the reading at c_0 is 7.5 cm away along Ĵ,
    too far to use, so k = 1 and |−0.015| + 1.645·0.01 = 0.0315 > 0.02: no. At n = 2 the
    reading at c_1 moved to c_2 is −0.015 + (0.090 − 0.075) = 0, so k = 2, the mean −0.0075
    and 0.0075 + 1.645·0.01/√2 = 0.0191 ≤ 0.02: success, and a true one (1 cm)."""

    m, sigma = 1, 0.01
    model = LinearModel([[1.0]], [0.0])
    p_d = np.array([0.0])

    def begin(self, *, seed):
        return None

    def attempt(self, c, *, seed):
        true_p = float(c[0]) - 0.1
        return Reading(np.array([true_p + NOISE[seed]]), "hit", true_p)


def test_the_first_rule_declares_a_false_success_where_the_default_does_not():
    task = NoisyLinearTask()
    first = learn(task, "fixed", stop_rule=MEMO_STOP_RULE)
    assert first.result.converged_at == 1
    assert first.attempts[1].true_p == pytest.approx(-0.025, abs=1e-12)  # outside ±2 cm: false
    default = learn(task, "fixed")
    assert default.result.stop_reason == "converged" and default.result.converged_at == 2
    assert default.attempts[2].true_p == pytest.approx(-0.010, abs=1e-12)  # within: true
    assert [float(r.c[0]) for r in default.result.history] == pytest.approx([0.0, 0.075, 0.09])


def test_run_session_takes_the_noise_it_assumes_and_at_zero_noise_is_the_first_rule():
    task = NoisyLinearTask()

    def S():
        n = iter(range(len(NOISE)))
        return lambda c: task.attempt(c, seed=next(n))

    learner = FixedModelLearner(task.model, task.p_d)
    assert run_session(S(), learner, sigma=0.01).converged_at == 2  # the default rule at σ
    assert run_session(S(), learner).converged_at == 1  # σ = 0 says the readings are exact
    assert run_session(S(), learner, stop_rule="first", sigma=0.01).converged_at == 1


def test_the_defaults_are_one_source_for_the_library_and_the_program():
    from diagrams.throw.program import _parse_args

    defaults = inspect.signature(learn).parameters
    # learn()'s stop rule and stall window not given are the task's, else the shared ones
    assert defaults["stop_rule"].default is None and defaults["stall_window"].default is None
    assert SESSION_DEFAULTS["stop_rule"] == DEFAULT_STOP_RULE == "filtered"
    assert SESSION_DEFAULTS["stall_window"] == DEFAULT_STALL_WINDOW == 3
    assert defaults["max_attempts"].default == DEFAULT_ATTEMPTS
    assert inspect.signature(run_session).parameters["stall_window"].default == DEFAULT_STALL_WINDOW
    args = _parse_args(["--learn", "fixed"])
    assert (args.stall_window, args.throws) == (DEFAULT_STALL_WINDOW, DEFAULT_ATTEMPTS)


@pytest.fixture(scope="module")
def task_040():
    """The robot with the 0.40 m model (the real link is 0.164 m); tests/throw/test_miss_bound.py."""
    from diagrams.throw.task import ThrowTask

    return ThrowTask(scenario_from_yaml("name: model-0.40\nmodel:\n  link_length: 0.40\n"))


def test_learn_with_its_defaults_stops_an_oscillating_session_within_8_throws(task_040):
    # Fixed-model learning on the 0.40 m model oscillates at ±4–7 cm after its two misses
    # (tests/throw/test_miss_bound.py); the defaults' stall window of 3 ends it at its 8th throw.
    session = learn(task_040, "fixed")
    assert session.result.stop_reason == "not_converging"
    assert len(session.attempts) <= 8
    assert session.result.converged_at is None
