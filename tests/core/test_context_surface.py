"""The 1989 learner (systems/learners/context_surface.py) on an analytic contextual task, apart from Drake."""

import dataclasses

import numpy as np
import pytest

from systems.learners.context_surface import ContextSurfaceLearner
from systems.learners.memo import FixedModelLearner
from systems.learners.sessions import run_session


class LinearContextModel:
    """Ŝ(c; s) = A c + B s."""

    def __init__(self, A, B):
        self.A, self.B, self.s = np.asarray(A, float), np.asarray(B, float), np.zeros(2)

    def set_context(self, s):
        self.s = np.asarray(s, float)

    def S_hat(self, c):
        return self.A @ np.asarray(c, float) + self.B @ self.s

    def S_hat_inv(self, p):
        return np.linalg.solve(self.A, np.asarray(p, float) - self.B @ self.s)

    def J_hat(self, c):
        return self.A


@dataclasses.dataclass
class Result:
    p: np.ndarray
    status: str = "hit"
    context: np.ndarray | None = None
    final: bool = False


def _session(learner, truth_K, truth_b, contexts, A, B):
    """The truth p = Ŝ(c; s) + K s + b: the model misses by a bias and by a context-dependent
    error; each attempt's outcome carries the next context."""
    k = [0]

    def S(c):
        s = contexts[k[0]]
        k[0] += 1
        p = A @ c + B @ s + truth_K @ s + truth_b
        return Result(p=p, context=contexts[k[0]])

    return run_session(S, learner, max_attempts=len(contexts) - 1, stop_rule="never", divergence_window=0,
                       stall_window=0, context=contexts[0])


def test_the_surface_learns_an_error_that_depends_on_the_context_and_fixed_model_learning_cannot():
    rng = np.random.default_rng(0)
    A, B = np.array([[2.0, 0.3], [-0.2, 1.5]]), np.array([[0.5, 0.0], [0.1, -0.4]])
    K, b = np.array([[0.3, -0.2], [0.1, 0.25]]), np.array([0.2, -0.1])
    contexts = list(rng.normal(size=(31, 2)))
    p_d = np.array([1.0, 0.5])
    surface = ContextSurfaceLearner(LinearContextModel(A, B), p_d, sigma=1e-3)
    fixed = FixedModelLearner(LinearContextModel(A, B), p_d)
    late_surface = [np.abs(r.e).max() for r in _session(surface, K, b, contexts, A, B).history[8:]]
    late_fixed = [np.abs(r.e).max() for r in _session(fixed, K, b, contexts, A, B).history[8:]]
    # With exact readings, once the affine surface in (s, c) is determined (6 + 1 coefficients a
    # component here), the corrected model is the truth: the error vanishes whatever the context.
    assert max(late_surface) < 1e-3
    # Fixed-model learning carries one correction from context to context: the K s part stays.
    assert np.median(late_fixed) > 0.1


def test_the_first_command_is_the_models_and_bad_options_are_refused():
    model = LinearContextModel(np.eye(2), np.zeros((2, 2)))
    learner = ContextSurfaceLearner(model, [1.0, 2.0])
    learner.observe_context([0.0, 0.0])
    np.testing.assert_allclose(learner.first_command(), [1.0, 2.0])
    with pytest.raises(ValueError):
        ContextSurfaceLearner(model, [1.0, 2.0], degree=3)
    with pytest.raises(ValueError):
        learner.observe([1.0, np.nan], [0.0, 0.0])
