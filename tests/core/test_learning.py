"""Tests of the memo learners and sessions (systems.learners.memo, .sessions), worked by hand (no Drake)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from systems.learners.memo import (
    FixedModelLearner,
    RefinedModelLearner,
    error_ratios,
    fixed_model_eigenvalues,
)
from systems.learners.model_adapters import LinearModel, ScalarModel
from systems.learners.protocols import Outcome, as_outcome
from systems.learners.sessions import run_session


def linear_system(J, b):
    J, b = np.atleast_2d(np.asarray(J, float)), np.atleast_1d(np.asarray(b, float))
    return lambda c: J @ c + b


# Scalar linear task: S(c) = -3 c + 1, so c* = 1/3 for p_d = 0; the model has Ĵ = -10
# and a wrong offset, so c_0 = Ŝ⁻¹(0) = 0.05 and e_0 = 1 - 0.15 = 0.85.
S1 = linear_system([[-3.0]], [1.0])
M1 = LinearModel([[-10.0]], [0.5])
C1_STAR = 1.0 / 3.0

# 2-D linear task. Ĵ⁻¹J = [[0.6, -0.1], [-0.2, 0.7]], so I - Ĵ⁻¹J = [[0.4, 0.1], [0.2, 0.3]]:
# trace 0.7, det 0.1, eigenvalues 0.5 and 0.2.
J2 = np.array([[-1.2, 0.2], [0.8, -2.8]])
JH2 = np.diag([-2.0, -4.0])
S2 = linear_system(J2, [0.3, -0.2])
M2 = LinearModel(JH2, [0.0, 0.0])
C2_STAR = np.linalg.solve(J2, -np.array([0.3, -0.2]))


# Ballistic-shaped scalar task near the memo's numbers (p = A - B c², c in s, p in m):
# the system hits p_d = -0.9 m at c* = 0.156 s and 0.28 m high at 0.138 s; the model
# believes the throw that reaches p_d is 0.138 s and is ~3.4 times too steep.
B_S = 0.28 / (0.156**2 - 0.138**2)
A_S = -0.9 + B_S * 0.156**2
B_M = 181.0
A_M = -0.9 + B_M * 0.138**2
P_D_BALL = -0.9


def S_ball(c):
    return np.array([A_S - B_S * c[0] ** 2])


def _ball_inv(p):
    if p >= A_M:
        raise ValueError("too high for the model")
    return math.sqrt((A_M - p) / B_M)


M_BALL = ScalarModel(lambda c: A_M - B_M * c**2, _ball_inv, lambda c: -2 * B_M * c)


def cs(result):
    return np.array([r.c for r in result.history])


def es(result):
    return np.array([r.e for r in result.history])


# ---------------------------------------------------------------------------
def test_eigenvalues_by_hand():
    assert fixed_model_eigenvalues(-3.0, -10.0) == pytest.approx([0.7])
    assert fixed_model_eigenvalues(-25.0, -10.0) == pytest.approx([-1.5])
    assert fixed_model_eigenvalues(-1.70, -5.44) == pytest.approx([0.6875])  # memo: 0.69
    assert sorted(fixed_model_eigenvalues(J2, JH2).real) == pytest.approx([0.2, 0.5])


def test_fixed_model_scalar_ratio_is_one_minus_J_over_J_hat():
    res = run_session(S1, FixedModelLearner(M1, [0.0]), tolerance=1e-6, max_attempts=40)
    assert res.stop_reason == "converged"
    h = res.history
    assert h[0].c == pytest.approx([0.05]) and h[0].e == pytest.approx([0.85])
    assert h[0].delta == pytest.approx([0.0]) and h[0].rule == "model"
    # Eq. 8: Delta_1 = -e_0; Eq. 9: c_1 = Ŝ⁻¹(-0.85) = (−0.85 − 0.5)/−10 = 0.135.
    assert h[1].delta == pytest.approx([-0.85]) and h[1].c == pytest.approx([0.135])
    ratios = error_ratios([r.e for r in h])
    np.testing.assert_allclose(ratios, 0.7, rtol=1e-9)
    np.testing.assert_allclose(cs(res)[:, 0] - C1_STAR, 0.7 ** np.arange(len(h)) * (0.05 - C1_STAR),
                               rtol=1e-9)
    # First throw within 1e-6 of 0: 0.85 * 0.7^n <= 1e-6  ->  n = ceil(log(1e-6/0.85)/log(0.7)) = 39.
    assert res.converged_at == 39


def test_fixed_model_vector_follows_I_minus_Jhat_inv_J():
    res = run_session(S2, FixedModelLearner(M2, [0.0, 0.0]), tolerance=0.0, max_attempts=30)
    assert res.stop_reason == "budget" and res.converged_at is None and len(res.history) == 30
    dc = cs(res) - C2_STAR
    A = np.array([[0.4, 0.1], [0.2, 0.3]])
    for n in range(len(dc) - 1):
        np.testing.assert_allclose(dc[n + 1], A @ dc[n], atol=1e-12)
    norms = np.linalg.norm(es(res), axis=1)
    assert norms[25] / norms[24] == pytest.approx(0.5, rel=1e-6)  # spectral radius


@pytest.mark.parametrize("S, M, p_d, c_star, m", [(S1, M1, [0.0], [C1_STAR], 1),
                                                  (S2, M2, [0.0, 0.0], C2_STAR, 2)])
def test_refined_model_on_linear_system_hits_on_throw_m_plus_2(S, M, p_d, c_star, m):
    fixed = run_session(S, FixedModelLearner(M, p_d), tolerance=1e-9, max_attempts=m + 1)
    res = run_session(S, RefinedModelLearner(M, p_d), tolerance=1e-9, max_attempts=20)
    assert res.stop_reason == "converged"
    assert res.converged_at == m + 1  # m+2 throws in all
    assert [r.rule for r in res.history] == ["model"] + ["fixed"] * m + ["secant"]
    np.testing.assert_allclose(cs(res)[: m + 1], cs(fixed), rtol=0, atol=0)
    np.testing.assert_allclose(res.history[-1].c, c_star, atol=1e-12)


def test_scalar_refined_third_command_is_hand_secant():
    # c0 = 0.05, e0 = 0.85; c1 = 0.135, e1 = 1 - 0.405 = 0.595; slope (0.595-0.85)/0.085 = -3
    # c2 = 0.135 - 0.595/(-3) = 1/3.
    L = RefinedModelLearner(M1, [0.0])
    assert L.first_command() == pytest.approx([0.05])
    L.observe([0.05], [0.85])
    assert L.next_command() == pytest.approx([0.135]) and L.last_rule == "fixed"
    L.observe([0.135], [0.595])
    assert L.next_command() == pytest.approx([1 / 3]) and L.last_rule == "secant"


def test_nonlinear_ballistic_task_both_converge_refined_faster_and_superlinear():
    fixed = run_session(S_ball, FixedModelLearner(M_BALL, [P_D_BALL]), tolerance=0.02)
    refined = run_session(S_ball, RefinedModelLearner(M_BALL, [P_D_BALL]), tolerance=0.02)
    assert fixed.stop_reason == refined.stop_reason == "converged"
    # Memo-like numbers: c0 = 138 ms, e0 = 28 cm; c1 = sqrt((A_M + 0.9 + 0.28)/181) ≈ 143.5 ms.
    assert fixed.history[0].c == pytest.approx([0.138]) and fixed.history[0].e == pytest.approx([0.28])
    assert fixed.history[1].c == pytest.approx([0.1435], abs=1e-4)
    assert refined.converged_at < fixed.converged_at
    assert refined.converged_at <= 4 and 6 <= fixed.converged_at <= 10

    # Fixed model: ratios approach 1 - J/Ĵ at c* = 1 - B_S/B_M ≈ 0.708 (geometric).
    long_fixed = run_session(S_ball, FixedModelLearner(M_BALL, [P_D_BALL]), tolerance=1e-10,
                             max_attempts=80)
    r = error_ratios(long_fixed.errors)
    assert r[-1] == pytest.approx(1 - B_S / B_M, rel=1e-3)
    # Refined model: |e_{n+1}/e_n| falls toward 0 (superlinear).
    long_ref = run_session(S_ball, RefinedModelLearner(M_BALL, [P_D_BALL]), tolerance=1e-12,
                           max_attempts=20)
    assert long_ref.stop_reason == "converged"
    rr = np.abs(error_ratios(long_ref.errors))[1:]  # from the first secant step on
    assert len(rr) >= 3
    assert np.all(np.diff(rr) < 0) and rr[-1] < 0.01


def test_divergent_fixed_model_stops_with_diverged():
    # J = -25, Ĵ = -10: e_{n+1} = -1.5 e_n; |e| grows on throws 1, 2, 3 -> stop after throw 3.
    S = linear_system([[-25.0]], [1.0])
    res = run_session(S, FixedModelLearner(LinearModel([[-10.0]], [0.5]), [0.0]), max_attempts=20)
    assert res.stop_reason == "diverged" and res.converged_at is None
    assert len(res.history) == 4
    np.testing.assert_allclose(error_ratios(res.errors), -1.5, rtol=1e-9)


def test_noisy_system_fixed_model_gets_within_tolerance():
    for seed in range(20):
        rng = np.random.default_rng(seed)
        S = lambda c, rng=rng: S_ball(c) + rng.normal(0.0, 0.01)
        res = run_session(S, FixedModelLearner(M_BALL, [P_D_BALL]), tolerance=0.02, max_attempts=20)
        assert res.stop_reason == "converged", seed
        assert res.converged_at <= 15, seed


class Spy:
    """Wraps a learner and checks everything it is fed."""

    def __init__(self, learner):
        self.inner, self.seen = learner, []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def observe(self, c, e):
        assert c is not None and e is not None
        assert np.all(np.isfinite(c)) and np.all(np.isfinite(e))
        self.seen.append((np.array(c), np.array(e)))
        self.inner.observe(c, e)


def test_failed_attempt_is_recorded_retreat_and_recover():
    # S = -3 c + 3 (c* = 1), model Ĵ = -2 (λ = -0.5), c0 = 0.8; c1 = 0.8 + 0.6/2 = 1.1 fails.
    def S(c):
        if c[0] > 1.05:
            return Outcome(None, "missed_plate")
        return Outcome(np.array([-3.0 * c[0] + 3.0]), "hit")

    M = LinearModel([[-2.0]], [1.6])
    spy = Spy(FixedModelLearner(M, [0.0]))
    rows = []
    res = run_session(S, spy, tolerance=0.02, on_attempt=lambda r: rows.append(r.to_dict()))
    h = res.history
    assert h[0].c == pytest.approx([0.8]) and h[0].e == pytest.approx([0.6])
    assert h[1].c == pytest.approx([1.1]) and h[1].status == "missed_plate"
    assert h[1].p is None and h[1].e is None and h[1].error_norm is None
    assert h[2].rule == "retreat" and h[2].c == pytest.approx([0.95]) and h[2].delta is None
    # Re-synchronised fixed-model step from 0.95: e = 0.15, c = 0.95 + 0.15/-2·(-1) = 1.025.
    assert h[3].c == pytest.approx([1.025])
    assert res.stop_reason == "converged" and res.converged_at == 5  # |e_5| = 0.01875
    assert len(spy.seen) == len(h) - 1
    assert rows[1] == {"n": 1, "c": [pytest.approx(1.1)], "p": None, "e": None,
                       "delta": [pytest.approx(-0.6)], "status": "missed_plate", "rule": "fixed",
                       "error_norm": None, "clipped": False}
    json.dumps(res.to_dict())  # plain data


def test_failed_attempts_stop_reasons():
    never = lambda c: Outcome(None, "never_released")
    res = run_session(never, FixedModelLearner(M1, [0.0]))
    assert res.stop_reason == "failed_attempts" and len(res.history) == 1

    # A measurement, then only failures: stop after max_failures in a row; retreats halve.
    calls = []

    def S(c):
        calls.append(c[0])
        return np.array([-3 * c[0] + 1.0]) if len(calls) == 1 else Outcome(None, "arm_failure")

    res = run_session(S, FixedModelLearner(M1, [0.0]), max_failures=3)
    assert res.stop_reason == "failed_attempts" and len(res.history) == 4
    assert calls[2] - 0.05 == pytest.approx(0.5 * (calls[1] - 0.05))
    assert calls[3] - 0.05 == pytest.approx(0.25 * (calls[1] - 0.05))


def test_nan_measurement_never_reaches_learner():
    assert as_outcome(np.array([np.nan])).p is None
    assert as_outcome(np.array([np.nan])).status == "invalid_measurement"
    assert as_outcome(2.0).p == pytest.approx([2.0]) and as_outcome(2.0).status == "ok"
    calls = []

    def S(c):
        calls.append(1)
        return np.array([np.nan]) if len(calls) == 2 else S1(c)

    spy = Spy(RefinedModelLearner(M1, [0.0]))
    res = run_session(S, spy, tolerance=1e-9)
    assert res.history[1].status == "invalid_measurement" and res.stop_reason == "converged"


def test_max_step_clips_secant_step():
    # Unclipped, throw 2 jumps from 0.135 to 1/3 (step 0.1983); with max_step 0.05 it goes to 0.185.
    res = run_session(S1, RefinedModelLearner(M1, [0.0], max_step=0.05), tolerance=1e-9, max_attempts=3)
    h = res.history
    assert h[2].rule == "secant" and h[2].clipped and h[2].c == pytest.approx([0.185])
    assert not h[1].clipped

    # Vector: step is scaled, direction kept.
    free = RefinedModelLearner(M2, [0.0, 0.0])
    capped = RefinedModelLearner(M2, [0.0, 0.0], max_step=1e-3)
    c = free.first_command()
    capped.first_command()
    for _ in range(3):
        e = S2(c)
        free.observe(c, e)
        capped.observe(c, e)
        c_last = c
        c = free.next_command()
    assert free.last_rule == "secant"
    step_free, step_cap = c - c_last, capped.next_command() - c_last
    assert capped.last_clipped and np.linalg.norm(step_cap) == pytest.approx(1e-3)
    np.testing.assert_allclose(step_cap, step_free * 1e-3 / np.linalg.norm(step_free))


def test_bracketing_interpolates_inside_bracket():
    # Model too shallow (Ĵ = -1.5 vs J ≈ -16.5 near c*) -> fixed-model steps overshoot,
    # so throws 0 and 1 have errors of opposite sign.
    M = ScalarModel(lambda c: -1.5 * (c - 0.138) + P_D_BALL, lambda p: 0.138 - (p - P_D_BALL) / 1.5,
                    lambda c: -1.5)
    L = RefinedModelLearner(M, [P_D_BALL], bracket=True)
    res = run_session(S_ball, L, tolerance=1e-10, max_attempts=30)
    h = res.history
    assert res.stop_reason == "converged"
    assert h[0].e[0] > 0 > h[1].e[0]
    (c0, e0), (c1, e1) = (h[0].c[0], h[0].e[0]), (h[1].c[0], h[1].e[0])
    assert h[2].rule == "bracket"
    assert h[2].c[0] == pytest.approx(c1 - e1 * (c0 - c1) / (e0 - e1))  # false position
    lo, hi = c0, c1
    for r in h[2:]:
        assert r.rule == "bracket" and lo < r.c[0] < hi
        if r.e[0] > 0:
            lo = r.c[0]
        else:
            hi = r.c[0]
    # A measurement outside the bracket (e.g. a retreat) leaves it alone.
    L2 = RefinedModelLearner(M1, [0.0], bracket=True)
    L2.observe([0.2], [0.4])
    L2.observe([0.4], [-0.2])
    assert L2.bracket_interval == (0.2, 0.4)
    L2.observe([0.1], [0.7])
    assert L2.bracket_interval == (0.2, 0.4)
    L2.observe([0.3], [0.1])
    assert L2.bracket_interval == (0.3, 0.4)
    # Without bracketing the same case uses secant steps.
    plain = run_session(S_ball, RefinedModelLearner(M, [P_D_BALL]), tolerance=1e-10)
    assert plain.history[2].rule == "secant"
    with pytest.raises(ValueError):
        RefinedModelLearner(M2, [0.0, 0.0], bracket=True)


def test_illinois_halves_a_sticking_end():
    # A convex S, where plain false position keeps one end forever.
    S = lambda c: np.array([np.exp(c[0]) - 2.0])  # root ln 2
    M = LinearModel([[1.0]], [-1.5])  # c0 = 1.5 (e > 0)
    L = RefinedModelLearner(M, [0.0], bracket=True)
    res = run_session(S, L, tolerance=1e-12, max_attempts=15)
    assert res.stop_reason == "converged" and res.converged_at <= 12
    assert res.history[-1].c[0] == pytest.approx(math.log(2), abs=1e-11)


def test_singular_delta_E_falls_back_to_model_jacobian():
    L = RefinedModelLearner(M1, [0.0])
    L.first_command()
    L.observe([0.2], [0.4])
    L.observe([0.2], [0.4])  # identical commands: ΔC = ΔE = 0
    c = L.next_command()
    assert L.last_rule == "fallback" and L.fallbacks == 1
    assert c == pytest.approx([0.2 - 0.4 / -10.0])  # c_n - Ĵ⁻¹ e_n = 0.24
    L.observe([0.25], [0.4])  # ΔE = 0 but ΔC ≠ 0 (a flat S)
    assert L.next_command() == pytest.approx([0.29]) and L.last_rule == "fallback"

    # Noise: the same command twice with different errors (ΔC = 0, ΔE ≠ 0) would give
    # a zero secant step and stall; it falls back instead.
    L = RefinedModelLearner(M1, [0.0])
    L.observe([0.2], [0.4])
    L.observe([0.2], [0.3])
    assert L.next_command() == pytest.approx([0.23]) and L.last_rule == "fallback"

    # In a session: S saturates at 0.5 (c0 = 0.05 and c1 = Ŝ⁻¹(-0.5) = 0.1 both give
    # e = 0.5), so ΔE = 0 and the fallback goes to 0.1 - 0.5/-10 = 0.15.
    S = lambda c: np.array([min(-3.0 * c[0] + 1.0, 0.5)])
    res = run_session(S, RefinedModelLearner(M1, [0.0]), tolerance=1e-9, max_attempts=20)
    assert [r.e[0] for r in res.history[:2]] == [0.5, 0.5]
    assert res.history[2].rule == "fallback" and res.history[2].c == pytest.approx([0.15])
    assert res.stop_reason == "converged"

    # 2-D: rank-deficient ΔE.
    L2 = RefinedModelLearner(M2, [0.0, 0.0])
    for c, e in [([0, 0], [1, 1]), ([1, 0], [2, 2]), ([0, 1], [3, 3])]:
        L2.observe(c, e)
    L2.next_command()
    assert L2.last_rule == "fallback"


def test_unreachable_aim_stops_session():
    # The model cannot aim at or above A_M. First: p_d itself is out of reach.
    res = run_session(S_ball, FixedModelLearner(M_BALL, [A_M + 0.1]))
    assert res.stop_reason == "unreachable" and res.history == []

    # Then: a system that hits 0.5 m low makes the aim p_d + Delta_1 = A_M + 0.3 unreachable.
    low = lambda c: np.array([A_M - B_M * c[0] ** 2 - 0.5])
    res = run_session(low, FixedModelLearner(M_BALL, [A_M - 0.2]))
    assert res.stop_reason == "unreachable" and len(res.history) == 1
    assert res.history[0].e == pytest.approx([-0.5])
    assert "too high" in res.message


def test_error_ratios_handles_none_and_zero():
    r = error_ratios([1.0, np.array([0.5]), None, 0.2, 0.0, 0.1])
    assert r[0] == 0.5 and np.isnan(r[1]) and np.isnan(r[2]) and r[3] == 0.0 and np.isnan(r[4])


def test_fixed_model_learning_from_a_nonzero_delta_0():
    # A linear model p = −10 c + 2 and p_d = 0.5: Δ_0 = −0.1 aims at 0.4, so
    # c_0 = (2 − 0.4)/10 = 0.16 (instead of 0.15 for Δ_0 = 0); then Eq. 8 as usual.
    model = LinearModel(np.array([[-10.0]]), np.array([2.0]))
    learner = FixedModelLearner(model, [0.5], delta_0=[-0.1])
    np.testing.assert_allclose(learner.first_command(), [0.16])
    learner.observe([0.16], [0.05])
    np.testing.assert_allclose(learner.delta, [-0.15])
    np.testing.assert_allclose(learner.next_command(), [(2 - 0.35) / 10])
    with pytest.raises(ValueError):
        FixedModelLearner(model, [0.5], delta_0=[0.1, 0.2])
