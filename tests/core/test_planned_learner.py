"""The planned learner (systems/learners/planned.py) on analytic tasks whose answers are known,
the models' declarations of how far their Ĵ may be wrong (``J_belief``), and learn() with it
on the throw and the juggle for a few attempts."""

import numpy as np
import pytest

from systems.learners import planned
from systems.learners.model_adapters import LinearModel
from systems.learners.planned import PlannedLearner, j_belief
from systems.learners.protocols import CarriesTo, DeclaresJBelief, Learner
from systems.learners.sessions import run_session
from systems.models import ballistic_model
from systems.models.ballistic_model import ThrowModel
from systems.models.ballistic_model_2d import ThrowModel2D
from systems.models.juggle_model import JuggleModel

P_D = [-0.9]


class DeclaredModel(LinearModel):
    """Ŝ(c) = Ĵ c + b, declaring its belief of J: (mean, std)."""

    def __init__(self, J, b, mean, std):
        super().__init__(J, b)
        self.mean, self.std = np.atleast_2d(mean), np.atleast_2d(std)

    def J_belief(self, c):
        return self.mean.copy(), self.std.copy()


def linear_truth(J, b):
    """The true task p = J c + b, read exactly."""
    return lambda c: np.array([J * c[0] + b])


def second_command(model, e0, **options):
    learner = PlannedLearner(model, P_D, **options)
    c0 = learner.first_command()
    learner.observe(c0, [e0])
    return learner, c0, learner.next_command()


def test_a_known_slope_and_exact_readings_land_on_the_root_at_the_second_attempt():
    """Ŝ = −10c + 0.5, so c₀ = Ŝ⁻¹(−0.9) = 0.14; the truth p = −10c + 0.4 reads e₀ = −0.1, and
    its root is c* = 0.13. The model declares J = Ĵ exactly (std 0), σ = 0: the third attempt's
    error does not depend on the second command (one exact reading pins a), so the rule takes
    the command that minimises E|e₁|² = e₀²(1 − t)²: t = 1, c₁ = c₀ − e₀/Ĵ = 0.13, the root."""
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[0.0]])
    result = run_session(linear_truth(-10.0, 0.4), PlannedLearner(model, P_D),
                         tolerance=1e-9, max_attempts=4)
    cs = [float(r.c[0]) for r in result.history]
    assert cs == pytest.approx([0.14, 0.13], abs=1e-12)
    assert result.converged_at == 1
    assert result.history[1].rule == "newton"


@pytest.mark.parametrize("s, t", [(0.25, 0.95), (0.5, 0.8)])
def test_the_second_command_is_the_rules_hand_worked_step(s, t):
    """The stated rule, by hand. Ŝ = −10c + 0.5, e₀ = −0.1 at c₀ = 0.14, exact readings, a
    declared slope J ~ N(Ĵ, (s|Ĵ|)²). With σ = 0 the third attempt is exact for every t ≠ 0 (two
    exact readings of a linear task pin a and B), so cost(t) = λ E|e₁|², e₁ = e₀ + J t Δ with
    Δ = −e₀/Ĵ: E[e₁²] = e₀² E[(1 − t r)²], r = J/Ĵ ~ N(1, s²), least at t* = E[r]/E[r²] =
    1/(1 + s²): 0.941 for s = 0.25 (the grid's 0.95), 0.8 for s = 0.5 (the draws of r below
    0.1, 3.6 %, dropped, move t* by less than the grid's 0.05). So c₁ = 0.14 − 0.01 t*."""
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[10.0 * s]])
    learner, c0, c1 = second_command(model, -0.1)
    assert learner.last_plan["chosen"] == t
    assert float(c1[0]) == pytest.approx(0.14 - 0.01 * t, abs=1e-12)
    assert learner.last_rule == "planned"


def test_with_a_known_slope_the_look_ahead_is_the_offsets_variance():
    """A declared exact slope (std 0) and σ = 1 cm: after the reading at c(t) the posterior
    offset's error has variance v σ² / (v + σ²), v the offset's variance at c(t) (σ² after the
    first reading, plus the drift (0.5 σ)²: v = 1.25 σ²), whatever t, and the next attempt's
    E e₁² = (Ŝ(c(t)) − p_d + â)² + v. So cost(t) = σ² (1.25/2.25) + λ ((1 − t)² e₀² + 1.25 σ²),
    up to the fixed sample's error; at t = 1: 0.5556 σ² + 0.00375 σ²."""
    sigma = 0.01
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[0.0]])
    learner, c0, c1 = second_command(model, -0.1, sigma=sigma)
    assert learner.last_plan["chosen"] == 1.0 and float(c1[0]) == pytest.approx(0.13, abs=1e-6)
    costs = dict(zip(learner.last_plan["t"], learner.last_plan["cost"]))
    lam = learner.plan_weight
    for t in (0.5, 1.0, 2.0):
        expected = sigma**2 * 1.25 / 2.25 + lam * ((1 - t) ** 2 * 0.1**2 + 1.25 * sigma**2)
        assert costs[t] == pytest.approx(expected, rel=0.1)


def test_a_prior_that_excludes_the_true_slope_still_converges():
    """The model declares J = Ĵ ± 5 % (std 0.5), the truth's J is 0.3 Ĵ, 14 spreads away:
    exact readings move the belief anyway (the prior is a prior), and the third attempt, made
    with the a and B two readings pin, is on the root of p = −3c + 0.4, c* = 1.3/3."""
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[0.5]])
    truth = linear_truth(-3.0, 0.4)
    result = run_session(truth, PlannedLearner(model, P_D), tolerance=1e-6, max_attempts=6)
    c_star = (0.4 + 0.9) / 3.0
    assert result.converged
    assert float(result.history[-1].c[0]) == pytest.approx(c_star, abs=1e-6)
    assert result.converged_at <= 3


def test_a_prior_that_excludes_the_true_slope_converges_with_noisy_readings():
    """The same, read with σ = 1 cm noise: within ±2 cm by the sixth attempt, each seed."""
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[0.5]])
    for seed in range(5):
        rng = np.random.default_rng(seed)

        def S(c, rng=rng):
            return np.array([-3.0 * c[0] + 0.4 + 0.01 * rng.standard_normal()])

        result = run_session(S, PlannedLearner(model, P_D, sigma=0.01), tolerance=0.0,
                             max_attempts=6, stall_window=0, divergence_window=0)
        c_last = float(result.history[-1].c[0])
        assert abs(-3.0 * c_last + 0.4 + 0.9) <= 0.02, seed


def test_the_plan_is_deterministic_and_next_command_repeats():
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[5.0]])
    a, _, ca = second_command(model, -0.1, sigma=0.01)
    b, _, cb = second_command(model, -0.1, sigma=0.01)
    assert np.array_equal(ca, cb) and a.last_plan == b.last_plan
    assert np.array_equal(a.next_command(), ca)


def test_a_model_that_declares_nothing_gets_the_generic_default():
    model = LinearModel([[-10.0, 2.0], [0.0, 4.0]], [0.0, 0.0])
    assert not isinstance(model, DeclaresJBelief)
    mean, std = j_belief(model, np.zeros(2))
    np.testing.assert_array_equal(mean, model.J)
    np.testing.assert_array_equal(std, [[10.0, 10.0], [4.0, 4.0]])  # 1 × the row's largest |Ĵ|
    assert planned.DEFAULT_RELATIVE_SPREAD == 1.0


def test_a_bad_declaration_is_refused():
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[-1.0]])
    with pytest.raises(ValueError, match="J_belief"):
        PlannedLearner(model, P_D).first_command()


def test_the_throw_models_belief_is_its_own_family(monkeypatch):
    """By hand: with the release angle fixed at the model's 135° the family is the tracking
    exponents κ = 0, ¼, ½, ¾, 1 times Ĵ (J' = κ Ĵ): mean ½ Ĵ, std √(1/8) |Ĵ| = 0.3536 |Ĵ|."""
    model = ThrowModel(link_length=0.164, plate_x=5.75)
    c = model.S_hat_inv(np.array(P_D))
    J = float(model.J_hat(c)[0, 0])
    monkeypatch.setattr(ballistic_model, "SPREAD_RELEASE_ANGLES_DEG", (135.0,))
    mean, std = model.J_belief(c)
    assert float(mean[0, 0]) == pytest.approx(0.5 * J, rel=1e-12)
    assert float(std[0, 0]) == pytest.approx(np.sqrt(1 / 8) * abs(J), rel=1e-12)


def test_the_throw_models_declare_a_belief_and_the_juggles_too():
    model = ThrowModel(link_length=0.164, plate_x=5.75)
    c = model.S_hat_inv(np.array(P_D))
    mean, std = model.J_belief(c)
    ratio = float(mean[0, 0] / model.J_hat(c)[0, 0])
    assert 0.3 < ratio < 0.5 and float(std[0, 0]) > 0  # 0.41 and 0.30 |Ĵ| on the paper model
    m2 = ThrowModel2D(model)
    c2 = m2.S_hat_inv(np.array([-0.9, 0.3]))
    mean2, std2 = m2.J_belief(c2)
    assert mean2[1, 0] == 0.0 and std2[1, 0] == 0.0  # the duration does not move the hit sideways
    assert mean2[0, 0] / m2.J_hat(c2)[0, 0] == pytest.approx(ratio, rel=0.05)
    juggle = JuggleModel(restitution=0.8)
    cj = juggle.S_hat_inv(np.array([0.5, 0.0, 0.0]))
    mean3, std3 = juggle.J_belief(cj)
    assert mean3.shape == std3.shape == (3, 3) and np.all(std3 >= 0)
    for m in (model, m2, juggle):
        assert isinstance(m, DeclaresJBelief)


def test_it_is_a_learner_that_carries():
    model = DeclaredModel([[-10.0]], [0.5], [[-10.0]], [[5.0]])
    learner, c0, c1 = second_command(model, -0.1)
    assert isinstance(learner, Learner) and isinstance(learner, CarriesTo)
    learner.observe(c1, [-10.0 * c1[0] + 0.4 + 0.9])
    other = LinearModel([[-10.0]], [0.3])
    carried = learner.carry_to(other, P_D)
    c = carried.first_command()
    # the carried belief's root on the new Ŝ: −10c + 0.3 + a + B(c − c̄) = −0.9
    a, B = learner.theta[0, 0], learner.theta[0, 1]
    c_bar = float(learner.c_bar[0])
    assert float(c[0]) == pytest.approx((0.3 + 0.9 + a - B * c_bar) / (10.0 - B), abs=1e-9)
    assert carried.last_rule == "carried"


def test_learn_planned_on_the_throw_and_the_juggle_for_a_few_attempts():
    from diagrams.juggle.task import JuggleTask
    from diagrams.learn import METHODS, learn
    from diagrams.throw.task import ThrowTask

    assert METHODS["planned"] is PlannedLearner
    throw = learn(ThrowTask(), "planned", max_attempts=3, seed=0)
    assert [r.rule for r in throw.result.history][:2] in (["model", "planned"], ["model", "newton"])
    assert len(throw.attempts) == 3 and all(t.status == "hit" for t in throw.attempts)
    assert abs(throw.attempts[-1].error) < abs(throw.attempts[0].error)
    juggle = learn(JuggleTask(), "planned", max_attempts=5, seed=0)
    assert len(juggle.attempts) == 5 and all(r.status == "hit" for r in juggle.attempts)
