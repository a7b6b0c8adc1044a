"""A miss of the plate is one-sided information (issue 10, part 1): analytic cases and the robot."""

import numpy as np
import pytest

from analysis.shared.throw_studies import SharedThrows
from diagrams.learn import learn
from diagrams.throw.task import ThrowTask
from systems.learners.memo import FixedModelLearner, RefinedModelLearner
from systems.learners.model_adapters import LinearModel
from systems.learners.protocols import Outcome, as_outcome
from systems.learners.sessions import run_session
from tests.helpers import scenario_from_yaml

P_D = np.array([-0.9])
BOTTOM, TOP = -4.0, 4.0  # the plate's span [m]


def plated(S):
    """S on a plate that spans [BOTTOM, TOP]: outside it a miss that says on which side."""
    def S_plate(c):
        p = S(c)
        if p[0] < BOTTOM:
            return Outcome(None, "missed_plate", np.array([BOTTOM]), np.array([-1.0]))
        if p[0] > TOP:
            return Outcome(None, "missed_plate", np.array([TOP]), np.array([1.0]))
        return Outcome(p, "hit")
    return S_plate


def truth(c):
    """p = −20(c − 0.14) − 0.9: the answer is c* = 0.14."""
    return np.array([-20.0 * (c[0] - 0.14) - 0.9])


def test_a_first_miss_below_steps_by_the_least_error_it_allows():
    # Ŝ = −12c + 3: c0 = 3.9/12 = 0.325, where the truth is −4.6 m, below the plate. The miss
    # says e ≤ −4 + 0.9 = −3.1, so the bound step aims 3.1 m higher: Ŝ(c1) = −0.9 + 3.1,
    # c1 = (3 − 2.2)/12 = 0.0667 (truth +1.47 m: a hit). Then refined-model learning's secant
    # on a linear task lands on c* = 0.14.
    model = LinearModel([[-12.0]], [3.0])
    result = run_session(plated(truth), RefinedModelLearner(model, P_D), tolerance=1e-9,
                         max_attempts=8)
    cs = [float(r.c[0]) for r in result.history]
    assert [r.rule for r in result.history][:2] == ["model", "bound"]
    assert cs[:2] == pytest.approx([0.325, 0.8 / 12])
    assert result.history[0].status == "missed_plate" and result.history[0].e is None
    assert result.converged and cs[-1] == pytest.approx(0.14)


def test_without_the_side_a_first_miss_still_ends_the_session():
    model = LinearModel([[-12.0]], [3.0])
    blind = lambda c: Outcome(None, "missed_plate") if truth(c)[0] < BOTTOM else truth(c)
    result = run_session(blind, FixedModelLearner(model, P_D), tolerance=0.02, max_attempts=8)
    assert result.stop_reason == "failed_attempts" and len(result.history) == 1


def test_repeated_bound_steps_do_not_count_as_failures():
    # Ŝ = −40c + 13 (c0 = 0.3475): each bound step moves Ŝ by 3.1 m, i.e. c by 0.0775, while the
    # truth moves 20·0.0775 = 1.55 m: the truth −5.05 m, then −3.5 m (a hit, on the plate).
    model = LinearModel([[-40.0]], [13.0])
    result = run_session(plated(truth), FixedModelLearner(model, P_D), tolerance=0.02,
                         max_attempts=12, max_failures=1)
    rules = [r.rule for r in result.history]
    assert rules[:3] == ["model", "bound", "fixed"]
    assert result.history[1].e is not None  # the second throw hit
    assert float(result.history[1].c[0]) == pytest.approx(0.3475 - 3.1 / 40)


def test_a_later_proposal_beyond_a_miss_is_moved_inside():
    # Ŝ = −5c (slope a quarter of the truth's, λ = 1 − 20/5 = −3: fixed-model learning
    # diverges). From c0 = 0.18 (e = −0.8) it steps to c1 = 0.02 (e = +2.4), then to 0.5
    # (truth −8.1 m: a miss below, so c* < 0.5); the retreat is 0.26 (e = −2.4), the next step
    # −0.22 (truth +6.3 m: a miss above, so c* > −0.22). From then on every proposal beyond
    # either miss is replaced by the midpoint between the last measured command and the miss.
    model = LinearModel([[-5.0]], [0.0])
    result = run_session(plated(truth), FixedModelLearner(model, P_D), tolerance=0.02,
                         max_attempts=20, stall_window=0)
    misses = [float(r.c[0]) for r in result.history if r.status == "missed_plate"]
    assert misses == pytest.approx([0.5, -0.22])
    later = [float(r.c[0]) for r in result.history[5:]]
    assert later and all(-0.22 < c < 0.5 for c in later)
    assert [r.rule for r in result.history][5:8] == ["retreat", "bound", "bound"]
    # a safety net, not a cure: the divergent learner is held between the misses
    assert result.stop_reason == "budget"
    # ... which the default stall window (3) ends as not converging
    stalled = run_session(plated(truth), FixedModelLearner(model, P_D), tolerance=0.02,
                          max_attempts=20)
    assert stalled.stop_reason == "not_converging" and len(stalled.history) < 20


def test_as_outcome_reads_a_p_limit():
    class Miss:
        p, status, p_limit = None, "missed_plate", (np.array([TOP]), np.array([1.0]))
    out = as_outcome(Miss())
    assert out.bounded and out.limit[0] == TOP and out.sign[0] == 1.0
    assert not as_outcome(Outcome(None, "missed_plate", np.array([np.nan]), np.array([1.0]))).bounded


def test_the_robot_reports_the_side_of_a_miss(task):
    # 250 ms is too slow: the ball passes below the plate (or lands in front of it).
    result = task.throw(0.250)
    assert result.status == "missed_plate" and result.miss_side == "below"
    limit, sign = result.p_limit
    assert sign[0] == -1.0 and limit[0] == pytest.approx(-4.0)  # the plate is 8 m tall at z = 0
    assert task.plate_span == pytest.approx((-4.0, 4.0))
    hit = task.throw(0.138)
    assert hit.miss_side is None and hit.p_limit is None


def test_the_encoders_give_the_release_rate(task, first_throw):
    # θ̇ at release from the logged [θ, θ̇]: the link swings toward smaller angles, and the
    # ball leaves faster than the seat's 0.164 m · |θ̇| (it rolls out of the hole).
    rate = first_throw.release_rate
    assert rate < 0
    assert 0.164 * abs(rate) < first_throw.release_speed < 0.30 * abs(rate)


@pytest.fixture(scope="module")
def task_040():
    """The robot with the 0.40 m model (the real link is 0.164 m), its throws remembered by
    (c, seed) (a throw is a deterministic function of both): the fixed-model sessions below
    all start from c0 on seed 0, so the 3-, 8- and 12-throw sessions simulate 12 throws."""
    return SharedThrows(ThrowTask(scenario_from_yaml("name: model-0.40\nmodel:\n  link_length: 0.40\n")))


def test_the_040_m_model_steps_from_its_misses_to_the_plate(task_040):
    # The 0.40 m model's c0 ≈ 335 ms is far too slow: the ball passes below the plate. The
    # session no longer ends there: two bound steps later it hits (it used to stop as
    # "failed_attempts" after one throw).
    task = task_040
    session = learn(task, "fixed", max_attempts=3)
    assert [r.status for r in session.result.history] == ["missed_plate", "missed_plate", "hit"]
    assert [r.rule for r in session.result.history] == ["model", "bound", "bound"]
    cs = [t.command for t in session.attempts]
    assert cs[0] > cs[1] > cs[2]  # each miss below says: throw faster


def test_the_040_m_models_oscillation_stops_itself_within_8_throws(task_040):
    # After the misses, fixed-model learning oscillates at about ±4-7 cm (1 − J/Ĵ < −1, held
    # by S's curvature): the error never grows three throws in a row, so "diverged" never
    # fires; the stall rule (window 3, the program's default) stops it at its 8th throw.
    session = learn(task_040, "fixed", max_attempts=12, stall_window=3)
    assert session.result.stop_reason == "not_converging"
    assert len(session.attempts) == 8
    norms = [r.error_norm for r in session.result.history if r.error_norm is not None]
    assert min(norms[-3:]) > 0.8 * min(norms[:-3]) and min(norms[-3:]) > 0.04
    without = learn(task_040, "fixed", max_attempts=12, stall_window=0)
    assert without.result.stop_reason == "budget"
