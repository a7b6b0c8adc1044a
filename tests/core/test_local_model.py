"""The local model on Ŝ (systems/learners/local_model.py), on analytic tasks whose answers are known."""

import numpy as np
import pytest

from systems.learners.local_model import LocalModelLearner
from systems.learners.memo import FixedModelLearner
from systems.learners.model_adapters import LinearModel
from systems.learners.sessions import run_session
from systems.models.ballistic_model import ThrowModel

P_D = [-0.9]


def linear_S(c):
    """The true task p = −3c − 0.3: its answer for p_d = −0.9 is c* = 0.2."""
    return np.array([-3.0 * c[0] - 0.3])


@pytest.mark.parametrize("basis", ["model", "command"])
def test_linear_task_is_solved_on_the_third_throw(basis):
    # Ŝ = −10c + 0.5, so c0 = 0.14 and e0 = −0.72 + 0.9 = 0.18. One reading puts all of the
    # residual on a (φ = [1, 0] at c̄): c1 = Ŝ⁻¹(Ŝ(c0) − e0) = (0.5 + 0.9 + 0.18)/10 = 0.158,
    # the fixed-model step. Two readings determine a and B of an exact affine correction
    # (both bases are affine in c when Ŝ is), so c2 = c* = 0.2.
    learner = LocalModelLearner(LinearModel([[-10.0]], [0.5]), P_D, basis=basis)
    result = run_session(linear_S, learner, tolerance=1e-9, max_attempts=8)
    cs = [float(r.c[0]) for r in result.history]
    assert cs == pytest.approx([0.14, 0.158, 0.2], abs=1e-9)
    assert result.converged_at == 2
    a, B, c_bar = learner.correction
    # p − Ŝ = 7c − 0.8 = a + B x: "command" x = c − 0.14, so a = 0.18, B = 7;
    # "model" x = Ŝ(c) − Ŝ(0.14) = −10(c − 0.14), so B = −0.7.
    assert c_bar == pytest.approx([0.14])
    assert a == pytest.approx([0.18], abs=1e-6)
    assert B[0, 0] == pytest.approx(7.0 if basis == "command" else -0.7, rel=1e-5)


def test_first_step_is_the_fixed_model_step():
    model = ThrowModel(link_length=0.164, plate_x=5.75)
    truth = ThrowModel(link_length=0.12, plate_x=5.75)
    S = truth.S_hat
    fixed = run_session(S, FixedModelLearner(model, P_D), tolerance=0.0, max_attempts=2,
                        divergence_window=0)
    local = run_session(S, LocalModelLearner(model, P_D), tolerance=0.0, max_attempts=2,
                        divergence_window=0)
    assert float(local.history[1].c[0]) == pytest.approx(float(fixed.history[1].c[0]), rel=1e-9)


def test_a_wrong_link_length_is_exact_in_the_model_basis():
    # Ŝ and S are both of the form A − K c² (gravity-only ballistics, speed ∝ 1/c), with
    # another A and K (the link length and the release angle, 135° against 130°, move the
    # release point, the angle and the speed), so p = α + β Ŝ(c) exactly: affine in Ŝ.
    model = ThrowModel(link_length=0.40, plate_x=5.75)
    truth = ThrowModel(link_length=0.164, plate_x=5.75, release_angle_deg=130.0)
    c_star = float(truth.S_hat_inv(np.array(P_D))[0])
    learner = LocalModelLearner(model, P_D, basis="model", c_0=[0.138])
    result = run_session(truth.S_hat, learner, tolerance=1e-9, max_attempts=6)
    assert result.converged_at == 2
    assert float(result.history[-1].c[0]) == pytest.approx(c_star, abs=1e-9)
    # The fixed-model learner from the same command diverges: 1 − J/Ĵ < −1 there.
    J_ratio = (truth.J_hat([c_star]) / model.J_hat([c_star]))[0, 0]
    assert 1 - J_ratio < -1
    fixed = run_session(truth.S_hat, FixedModelLearner(
        model, P_D, delta_0=model.S_hat([0.138]) - np.array(P_D)), tolerance=0.02, max_attempts=6)
    assert not fixed.converged


def test_noise_is_averaged_with_no_forgetting():
    # A linear task read with noise σ: with ρ = 1 and a known slope (the "model" basis on an
    # exact Ŝ), a is the running mean of the residuals, so the command's error shrinks as
    # σ/√n. Over 400 sessions the RMS true miss of the last of 20 throws is about σ/√20.
    sigma, rng = 0.01, np.random.default_rng(7)
    model = LinearModel([[-3.0]], [-0.3 + 0.05])  # offset wrong by 5 cm, slope right
    misses = []
    for _ in range(400):
        learner = LocalModelLearner(model, P_D, sigma=sigma, forgetting=1.0, slope_std=1e-6)
        result = run_session(lambda c: linear_S(c) + sigma * rng.standard_normal(), learner,
                             tolerance=0.0, max_attempts=20, divergence_window=0, stall_window=0)
        misses.append(float(linear_S(result.history[-1].c)[0] - P_D[0]))
    rms = float(np.sqrt(np.mean(np.square(misses))))
    # the 20th throw's command comes from 19 readings: σ/√19 = 0.229 cm; the sampling
    # error of an RMS over 400 draws is about 3.5 %.
    assert rms == pytest.approx(sigma / np.sqrt(19), rel=0.12)


def test_miss_estimate_shrinks_with_readings():
    sigma = 0.01
    learner = LocalModelLearner(LinearModel([[-3.0]], [-0.3]), P_D, sigma=sigma,
                                forgetting=1.0, slope_std=1e-6)
    c = learner.first_command()
    stds = []
    for _ in range(4):
        learner.observe(c, np.array([0.0]))
        c = learner.next_command()
        stds.append(float(learner.miss_estimate(c)[1][0]))
    # the offset's variance after n readings ≈ σ²/n (the prior's 1 m² is negligible)
    assert stds == pytest.approx([sigma / np.sqrt(n) for n in (1, 2, 3, 4)], rel=1e-3)


def test_unreachable_aim_raises():
    model = ThrowModel(link_length=0.40, plate_x=5.75)
    truth = ThrowModel(link_length=0.164, plate_x=5.75)
    learner = LocalModelLearner(model, P_D)  # c0 ≈ 335 ms: the truth lands 28 m low
    result = run_session(truth.S_hat, learner, tolerance=0.02, max_attempts=4)
    assert result.stop_reason == "unreachable"


@pytest.mark.parametrize("options", [dict(forgetting=0.0), dict(forgetting=1.5),
                                     dict(sigma=-1.0), dict(slope_std=0.0),
                                     dict(basis="quadratic"), dict(max_step=0.0)])
def test_bad_options_are_refused(options):
    with pytest.raises(ValueError):
        LocalModelLearner(LinearModel([[-3.0]], [0.0]), P_D, **options)


def test_max_step_clips():
    learner = LocalModelLearner(LinearModel([[-10.0]], [0.5]), P_D, max_step=0.005)
    result = run_session(linear_S, learner, tolerance=1e-9, max_attempts=3)
    steps = np.diff([float(r.c[0]) for r in result.history])
    assert steps == pytest.approx([0.005, 0.005])
    assert [r.clipped for r in result.history] == [False, True, True]


@pytest.mark.parametrize("side", [+1.0, -1.0])
def test_the_m2_throw_is_learned_to_either_side(side):
    # m = 2, c = (duration, ψ): ψ < 0 aims toward −y, as valid a command as ψ > 0 (the model
    # takes |ψ| ≤ 60°). The truth's link is 10 % short, its release at 130°, and a cross-wind
    # carries the ball 5 cm toward +y; aimed 0.3 m to either side, the ψ the answer needs has
    # the side's sign, and the local model reaches it as it does on the +y side (Newton used
    # to refuse every command with a component ≤ 0, a duration's rule, so ψ < 0 was
    # "unreachable" on its first step).
    from sdf import make_arm
    from systems.models.ballistic_model_2d import ThrowModel2D

    model = ThrowModel2D(ThrowModel(link_length=make_arm.LINK_LENGTH, plate_x=5.75))
    truth = ThrowModel2D(ThrowModel(link_length=0.9 * make_arm.LINK_LENGTH, plate_x=5.75,
                                    release_angle_deg=130.0))

    def S(c):
        return truth.S_hat(c) + np.array([0.0, 0.05])

    p_d = [-0.9, 0.3 * side]
    result = run_session(S, LocalModelLearner(model, p_d), tolerance=1e-6, max_attempts=10)
    assert result.stop_reason == "converged"
    c = result.history[-1].c
    assert np.sign(c[1]) == side
    np.testing.assert_allclose(S(c), p_d, atol=1e-6)
