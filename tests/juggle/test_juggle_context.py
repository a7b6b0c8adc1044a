"""analysis/juggle_context.py: the secant window taken apart on a hand-worked case, and the
study on the juggle (quick), its contexts lined up with its commands."""

import json

import numpy as np
import pytest

from analysis import juggle_context


class ContextLine:
    """Ŝ(c; s) = 2c + 3s (m = 1, a scalar context)."""

    def set_context(self, s):
        self.s = float(np.asarray(s).reshape(-1)[0])

    def S_hat(self, c):
        return np.array([2.0 * float(c[0]) + 3.0 * self.s])

    def J_hat(self, c):
        return np.array([[2.0]])


def test_the_secant_window_taken_apart_by_hand():
    # The truth S = 2.5c + 3s + 0.1 (its slope 2.5, Ĵ's 2). Attempts c = 0.1 at s = 1.0, then
    # c = 0.3 at s = 0.8: ΔC = −0.2, ΔE = 2.5(−0.2) + 3(0.2) = 0.1, so the secant's slope is
    # −0.5 (the wrong sign); the context's part is Ŝ(0.1; 1.0) − Ŝ(0.1; 0.8) = 0.6, the
    # command's Ŝ(0.1; 0.8) − Ŝ(0.3; 0.8) = −0.4, and without the context the slope is 2.5.
    cs = [np.array([0.1]), np.array([0.3])]
    ss = [np.array([1.0]), np.array([0.8])]
    es = [np.array([2.5 * c[0] + 3.0 * s[0] + 0.1 - 1.0]) for c, s in zip(cs, ss)]
    parts = juggle_context.secant_parts(ContextLine(), cs, es, ss)
    np.testing.assert_allclose(parts["J_secant"], [[-0.5]])
    np.testing.assert_allclose(parts["J_without_context"], [[2.5]])
    assert parts["norm_context"] == pytest.approx(0.6) and parts["norm_command"] == pytest.approx(0.4)
    assert parts["secant_error"] == pytest.approx(1.25)
    assert parts["without_context_error"] == pytest.approx(0.25)
    assert parts["cond_dC"] == 1.0


def test_the_study_runs_and_its_contexts_are_the_commands_own(tmp_path):
    assert juggle_context.main(["--out", str(tmp_path), "--quick"]) == 0
    data = json.loads((tmp_path / "juggle_context.json").read_text())
    assert (tmp_path / "juggle_context.png").stat().st_size > 0
    # The Kalman filter's first measurement is its estimate: its command for hit 1 is the
    # zero-error command of hit 0, Ŝ⁻¹(Ŝ(c_0) − e_0; s_0), recomputed here in s_0.
    k = data["kalman"]
    np.testing.assert_allclose(k["hits"][1]["c"], k["zero_error_command"][0], atol=1e-12)
    # The refined learner's first three commands after the model's are fixed-model steps, then secants.
    assert [h["rule"] for h in data["refined"]["hits"][:5]] == ["model", "fixed", "fixed", "fixed", "secant"]
    assert data["refined"]["steps"][0]["after_hit"] == 3
