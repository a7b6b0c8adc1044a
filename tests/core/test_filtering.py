"""Honest stopping (systems/learners/sessions.py) and the filtering learners (systems/learners/filtering.py),
on analytic S only: no Drake."""

import math

import numpy as np
import pytest

from systems.learners.filtering import (
    GainLearner,
    KalmanLearner,
    StochasticLearner,
    gain_eigenvalue,
    steady_state_rms,
)
from systems.learners.memo import FixedModelLearner
from systems.learners.model_adapters import LinearModel
from systems.learners.protocols import Outcome
from systems.learners.sessions import (
    AttemptRecord,
    StopRule,
    declares_success,
    first_declared,
    run_session,
    stop_rule_of,
)

C_STAR = 0.3  # the zero-error command of the analytic linear S [s]


def linear_S(J, sigma, seed, true=None):
    """p = J (c − c*) read with Gaussian noise σ; the true misses go to `true`."""
    rng = np.random.default_rng(seed)

    def S(c):
        t = J * (float(c[0]) - C_STAR)
        if true is not None:
            true.append(t)
        return np.array([t + sigma * rng.standard_normal()])
    return S


def model(J_hat=1.0):
    """A linear Ŝ of slope Ĵ whose inverse starts 5 cm / J away from c*."""
    return LinearModel([[J_hat]], [-J_hat * (C_STAR - 0.05)])


# ---------------------------------------------------------------------------------------
# The steady-state RMS true miss of the constant-gain learner
# ---------------------------------------------------------------------------------------
def test_formula_by_hand():
    assert gain_eigenvalue(0.5, 1.0, 1.0) == 0.5
    assert steady_state_rms(0.01, 1.0, 1.0, 1.0) == pytest.approx(0.01)  # a = 1: σ
    # a = g J/Ĵ: σ sqrt(a / (2 − a))
    assert steady_state_rms(0.01, 0.4, 1.0, 1.0) == pytest.approx(0.01 * math.sqrt(0.4 / 1.6))
    assert steady_state_rms(0.01, 0.5, 3.0, 1.0) == pytest.approx(0.01 * math.sqrt(3))  # a = 1.5
    assert steady_state_rms(0.01, 1.0, 2.5, 1.0) == math.inf  # λ = −1.5: no steady state


@pytest.mark.parametrize("gain", [1.0, 0.5, 0.2])
@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.5])  # J/Ĵ
def test_rms_formula_against_monte_carlo(gain, ratio):
    sigma, n, burn = 0.01, 8000, 200
    true = []
    S = linear_S(ratio * 1.0, sigma, seed=int(100 * gain + 10 * ratio), true=true)
    res = run_session(S, GainLearner(model(1.0), [0.0], gain=gain), tolerance=0.0,
                      max_attempts=n, divergence_window=0, stall_window=0)
    assert res.stop_reason == "budget" and len(true) == n
    mc = math.sqrt(np.mean(np.square(true[burn:])))
    theory = steady_state_rms(sigma, gain, ratio, 1.0)
    assert abs(mc / theory - 1) < 0.10, (gain, ratio, mc, theory)


def test_gain_one_is_fixed_model():
    a = run_session(linear_S(0.8, 0.01, 1), FixedModelLearner(model(), [0.0]), tolerance=0.0,
                    max_attempts=15, divergence_window=0)
    b = run_session(linear_S(0.8, 0.01, 1), GainLearner(model(), [0.0], gain=1.0),
                    tolerance=0.0, max_attempts=15, divergence_window=0)
    assert [r.c[0] for r in a.history] == pytest.approx([r.c[0] for r in b.history], abs=1e-15)


def test_stochastic_gain_decreases_after_the_first_reading_within_tolerance():
    L = StochasticLearner(model(), [0.0], tolerance=0.02, gain=1.0)
    L.first_command()
    gains = []
    for e in (0.05, 0.03, 0.01, 0.04, -0.01, 0.0):
        L.observe(L.next_command(), [e])
        gains.append(L.last_gain)
    assert gains == pytest.approx([1, 1, 1, 1 / 2, 1 / 3, 1 / 4])


def test_stochastic_and_kalman_average_the_noise_away():
    sigma, n = 0.01, 3000
    for learner in (StochasticLearner(model(), [0.0], tolerance=0.02),
                    KalmanLearner(model(), [0.0], sigma=sigma)):
        true = []
        run_session(linear_S(1.0, sigma, 7, true), learner, tolerance=0.0, max_attempts=n,
                    divergence_window=0, stall_window=0)
        # 0.1σ for the 1/k gain; the Kalman filter's drift gate, tested at every throw,
        # restarts it now and then by chance (about 0.11σ here): 0.2σ, against σ for g = 1.
        assert math.sqrt(np.mean(np.square(true[500:]))) < 0.2 * sigma, learner.name


def test_kalman_noise_free_is_fixed_model_and_its_variance_falls_as_1_over_k():
    a = run_session(linear_S(0.7, 0.0, 0), FixedModelLearner(model(), [0.0]), tolerance=0.0,
                    max_attempts=10, divergence_window=0)
    b = run_session(linear_S(0.7, 0.0, 0), KalmanLearner(model(), [0.0], sigma=0.0),
                    tolerance=0.0, max_attempts=10, divergence_window=0)
    assert [r.c[0] for r in a.history] == pytest.approx([r.c[0] for r in b.history], abs=1e-15)
    # Ĵ = J = 2, σ = 1 cm, readings in agreement: after k readings P = (σ/Ĵ)² / k.
    K = KalmanLearner(LinearModel([[2.0]], [0.0]), [0.0], sigma=0.01)
    K.first_command()
    for k, e in enumerate((0.004, -0.003, 0.002, 0.0), start=1):
        K.observe(K.next_command() if k > 1 else [0.0], [e])
        assert K.P[0, 0] == pytest.approx((0.01 / 2) ** 2 / k)
    mean, std = K.miss_estimate(K.x)
    assert mean[0] == pytest.approx(0.0) and std[0] == pytest.approx(0.01 / 2)


# ---------------------------------------------------------------------------------------
# Stop rules, by hand on scripted readings
# ---------------------------------------------------------------------------------------
class Still:
    """A learner that always throws c = 0 with a model of slope 1 (readings need no moving)."""

    name = "still"
    p_d = np.array([0.0])
    model = LinearModel([[1.0]], [0.0])
    last_rule, last_clipped, delta = "model", False, None

    def first_command(self):
        return np.array([0.0])

    def observe(self, c, e):
        pass

    def next_command(self):
        return np.array([0.0])


def scripted(readings):
    it = iter(readings)
    return lambda c: Outcome(None, "missed") if (p := next(it)) is None else np.array([p])


READINGS = [0.05, 0.015, 0.03, -0.005, 0.01, 0.0]


@pytest.mark.parametrize("rule, n", [
    ("first", 1),  # 1.5 cm
    (StopRule("consecutive", count=2), 4),  # −0.5 cm, 1 cm
    (StopRule("consecutive", count=3), 5),
    # mean of the last 3 + 1.645 · 1 cm/√3 (0.95 cm): n = 3: 1.33 + 0.95, n = 4: 1.17 + 0.95,
    # n = 5: 0.17 + 0.95 cm ≤ 2 cm.
    (StopRule("filtered", sigma=0.01, window=3), 5),
])
def test_stop_rules_by_hand(rule, n):
    res = run_session(scripted(READINGS), Still(), tolerance=0.02, max_attempts=6, stop_rule=rule)
    assert res.stop_reason == "converged" and res.converged_at == n
    assert first_declared(rule, res.history, 0.02, Still) == n


def test_filtered_without_noise_is_first_and_a_miss_breaks_a_run():
    res = run_session(scripted(READINGS), Still(), tolerance=0.02, max_attempts=6,
                      stop_rule=StopRule("filtered", sigma=0.0))
    assert res.converged_at == 1
    res = run_session(scripted([0.05, 0.01, None, 0.01, 0.015]), Still(), tolerance=0.02,
                      max_attempts=5, stop_rule="consecutive")
    assert res.converged_at == 4
    assert stop_rule_of("filtered", sigma=0.01) == StopRule("filtered", sigma=0.01)
    with pytest.raises(ValueError):
        StopRule("best")


def test_filtered_moves_readings_along_the_model_slope():
    """Readings at other commands count after moving them by Ĵ (c_n − c_i); far ones not."""
    def rec(n, c, e):
        return AttemptRecord(n, np.array([c]), np.array([e]), np.array([e]), None, "ok", "fixed",
                           abs(e))
    L = FixedModelLearner(LinearModel([[2.0]], [0.0]), [0.0])
    rule = StopRule("filtered", sigma=0.01, window=6)
    # moved to c_n = 0.1: 0.03 + 2 (0.1 − 0.095) = 0.04, far: 0.5 + 2 (0.1 − 0.3) = 0.1 > tol
    far, near, last = rec(0, 0.3, 0.5), rec(1, 0.095, 0.03), rec(2, 0.1, -0.04)
    # mean(0.04, −0.04) = 0, + 1.645 · 0.01/√2 = 1.16 cm ≤ 2 cm; the far reading ends the
    # look-back
    assert declares_success(rule, [far, near, last], 0.02, L)
    assert not declares_success(rule, [far, last], 0.02, L)  # one reading: 4 cm + 1.6 cm


def test_filtered_can_ask_the_kalman_learner():
    K = KalmanLearner(LinearModel([[1.0]], [0.0]), [0.0], sigma=0.01)
    K.first_command()
    history = []
    for n, e in enumerate((0.012, 0.004, -0.006, 0.002)):
        c = K.next_command() if n else np.array([0.0])
        K.observe(c, [e])
        history.append(AttemptRecord(n, c, np.array([e]), np.array([e]), None, "ok", "kalman",
                                   abs(e)))
    mean, std = K.miss_estimate(history[-1].c)
    own = StopRule("filtered", sigma=0.01, use_learner=True)
    assert std[0] == pytest.approx(0.01 / 2)  # four readings in agreement
    assert declares_success(own, history, 0.02, K) == bool(abs(mean[0]) + 1.645 * std[0] <= 0.02)
    assert declares_success(own, history, abs(mean[0]) + 1.645 * std[0] + 1e-9, K)
    assert not declares_success(own, history, abs(mean[0]) + 1.645 * std[0] - 1e-9, K)


def test_kalman_restarts_on_a_drift():
    """Ĵ = 3 J: the pseudo-measurements lag; the drift gate restarts the filter, so the
    true miss keeps falling like the fixed-model learner's instead of stalling."""
    rms = {}
    for gate in (None, 2.5):
        true = []
        L = KalmanLearner(model(3.0), [0.0], sigma=0.01, drift_gate=gate)
        run_session(linear_S(1.0, 0.01, 5, true), L, tolerance=0.0, max_attempts=60,
                    divergence_window=0, stall_window=0)
        rms[gate] = math.sqrt(np.mean(np.square(true[30:])))
        if gate:
            assert L.restarts > 0
    assert rms[2.5] < 0.7 * rms[None]


def test_replay_agrees_with_the_session():
    for rule in ("first", "consecutive", StopRule("filtered", sigma=0.01),
                 StopRule("filtered", sigma=0.01, use_learner=True)):
        for seed in range(5):
            make = lambda: KalmanLearner(model(), [0.0], sigma=0.01)  # noqa: E731
            live = run_session(linear_S(1.0, 0.01, seed), make(), tolerance=0.02,
                               max_attempts=20, stop_rule=rule)
            long = run_session(linear_S(1.0, 0.01, seed), make(), tolerance=0.0,
                               max_attempts=20, divergence_window=0)
            assert first_declared(rule, long.history, 0.02, make) == live.converged_at


# ---------------------------------------------------------------------------------------
# Not converging
# ---------------------------------------------------------------------------------------
def oscillating_S(c):
    """p = A tanh(k (c − c*)): J = A k = 3 at c*, so with Ĵ = 1, 1 − J/Ĵ = −2 < −1, and
    the fixed-model iteration settles into a ±26 cm two-cycle bounded by the curvature."""
    return np.array([0.3 * math.tanh(10.0 * (float(c[0]) - 0.1))])


def test_an_oscillation_stops_as_not_converging_within_8_throws():
    M = LinearModel([[1.0]], [0.0])
    old = run_session(oscillating_S, FixedModelLearner(M, [0.0]), max_attempts=20, stall_window=0)
    assert old.stop_reason == "budget"  # the divergence rule never sees a bounded oscillation
    res = run_session(oscillating_S, FixedModelLearner(M, [0.0]), max_attempts=20, stall_window=4)
    assert res.stop_reason == "not_converging" and len(res.history) <= 8
    assert "did not improve" in res.message
    # run_session's defaults (a stall window of 3) stop it within 8 throws too
    default = run_session(oscillating_S, FixedModelLearner(M, [0.0]), max_attempts=20)
    assert default.stop_reason == "not_converging" and len(default.history) <= 8


def test_not_converging_leaves_a_converging_session_alone():
    M = LinearModel([[1.0]], [0.0])
    S = lambda c: np.array([0.6 * (float(c[0]) - 0.1)])  # noqa: E731  λ = 0.4
    res = run_session(S, FixedModelLearner(M, [0.0]), tolerance=1e-6, max_attempts=30,
                      stall_window=4)
    assert res.stop_reason == "converged"
    # A noisy learner near the target (errors of a few σ, below stall_floor tolerances)
    res = run_session(linear_S(1.0, 0.01, 3), FixedModelLearner(model(), [0.0]),
                      tolerance=0.02, max_attempts=30, stall_window=4, divergence_window=0,
                      stop_rule=StopRule("consecutive", count=30))
    assert res.stop_reason == "budget"
