"""The task-level learners of AI Memo 1006 (Aboaf, Atkeson & Reinkensmeyer 1987), Sec. 2.

Pure numpy, reusable on any task with m commands and m performance variables (the
`systems.learners.protocols.Learner` protocol). Names follow the paper: command c,
performance p, desired performance p_d, error e = p - p_d (Eq. 18), fixed-model error
correction Delta (Δ), system Jacobian J = dS/dc and model Jacobian J_hat (Ĵ = dŜ/dc).

* `FixedModelLearner` -- Eq. 8-9: Delta_{n+1} = Delta_n - e_n, c_{n+1} = Ŝ⁻¹(p_d + Delta_{n+1}).
* `RefinedModelLearner` -- Eq. 19-21: a secant (local linear) model from the last
  m+1 measured attempts, c_{n+1} = c_n - ΔC ΔE⁻¹ e_n, with optional safeguards.
* `fixed_model_eigenvalues` -- Eq. 15, when fixed-model learning converges locally; and
  `error_ratios`, the measured e_{n+1}/e_n to compare with them.
"""

from __future__ import annotations

import copy
from typing import Any, Optional, Sequence

import numpy as np

from systems.learners.protocols import TaskModel
from systems.learners.vectors import as_vector, check_finite, condition_number

__all__ = ["FixedModelLearner", "RefinedModelLearner", "fixed_model_eigenvalues", "error_ratios"]


class FixedModelLearner:
    """Fixed-model learning, Eq. 8-9.

    Delta_0 = 0, c_0 = Ŝ⁻¹(p_d); after each measured attempt Delta_{n+1} = Delta_n - e_n
    and c_{n+1} = Ŝ⁻¹(p_d + Delta_{n+1}). p_d + Delta is the "aim". ``delta_0`` starts the
    learner from another aim (e.g. Ŝ(c) − p_d to begin at a chosen command c).

    If `observe` is given a command other than the one this learner last proposed (e.g.
    a session's retreat after a failed attempt), Delta is first re-synchronised to the
    aim that command corresponds to, Delta = Ŝ(c) - p_d, so the update stays
    c_{n+1} = Ŝ⁻¹(Ŝ(c_n) - e_n). For the learner's own commands nothing changes.
    """

    name = "fixed-model"

    def __init__(self, model: TaskModel, p_d: Any, *, delta_0: Any = None) -> None:
        self.model = model
        self.p_d = as_vector(p_d)
        self.m = self.p_d.size
        # The memo defines Delta_0 = 0; a non-zero Delta_0 starts from another aim.
        self.delta_0 = np.zeros(self.m) if delta_0 is None else as_vector(delta_0)
        if self.delta_0.shape != self.p_d.shape:
            raise ValueError(f"delta_0 must have the shape of p_d, {self.p_d.shape}")
        self._delta = self.delta_0.copy()
        self._proposed: Optional[np.ndarray] = None
        self.last_rule = "model"
        self.last_clipped = False

    @property
    def delta(self) -> np.ndarray:
        """The correction Delta behind the last proposed command (a copy)."""
        return self._delta.copy()

    def first_command(self) -> np.ndarray:
        self._delta = self.delta_0.copy()
        self._proposed = as_vector(self.model.S_hat_inv(self.p_d + self._delta))
        self.last_rule = "model"
        return self._proposed.copy()

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        if self._proposed is None or not np.array_equal(c, self._proposed):
            self._delta = as_vector(self.model.S_hat(c)) - self.p_d
        self._delta = self._delta - e  # Eq. 8
        self._proposed = None

    def next_command(self) -> np.ndarray:
        if self._proposed is None:
            self._proposed = as_vector(self.model.S_hat_inv(self.p_d + self._delta))  # Eq. 9
        self.last_rule = "fixed"
        return self._proposed.copy()

    def carry_to(self, model: TaskModel, p_d: Any) -> "FixedModelLearner":
        """This learner for a related task (another Ŝ, another p_d), carrying what it learned:
        the correction Delta behind its next command becomes the new learner's Delta_0, so
        its first command is Ŝ'⁻¹(p_d' + Delta). A copy: subclasses keep their options."""
        new = copy.copy(self)
        new.model, new.p_d = model, as_vector(p_d)
        if new.p_d.shape != self.p_d.shape:
            raise ValueError(f"p_d must keep its shape {self.p_d.shape}")
        new.delta_0, new._delta, new._proposed = self.delta, self.delta, None
        return new


class RefinedModelLearner:
    """Refined-model (secant) learning, Eq. 19-21.

    Until m+1 attempts have been measured it takes fixed-model steps (Eq. 8-9, so the
    first m+1 commands equal `FixedModelLearner`'s). Then, with the last m+1 measured
    attempts (c_i, e_i) and the newest one (c_n, e_n),
    ΔC = [c_i - c_n], ΔE = [e_i - e_n] (m×m) and c_{n+1} = c_n - ΔC ΔE⁻¹ e_n.

    Safeguards (keyword-only; all but the singularity guard off by default):

    * ``max_step``: secant and fallback steps with ‖c_{n+1} - c_n‖₂ > max_step are
      scaled down to length max_step (command units); ``last_clipped`` reports it.
    * ``bracket`` (m = 1 only): once errors of both signs have been seen, the tightest
      pair (c_a, e_a > 0), (c_b, e_b < 0) (closest in c) becomes a bracket and
      commands are false-position interpolations c = c_b - e_b (c_a - c_b)/(e_a - e_b)
      inside it. A new measurement inside the bracket replaces the end with the same
      error sign; if the same end survives twice in a row its stored error is halved
      (the Illinois modification, which stops one end from sticking). Measurements
      outside the bracket (e.g. retreats) do not change it. Not clipped.
    * ``max_condition`` (default 1e8): if ΔE or ΔC is singular or its condition
      number exceeds this, the secant model is not trusted and a fixed-model
      Jacobian step c_{n+1} = c_n - Ĵ(c_n)⁻¹ e_n is taken instead (rule "fallback",
      counted in ``fallbacks``). ΔC is checked too because with a noisy S a repeated
      command gives ΔC singular but ΔE not, and the secant step would then stall.
    """

    name = "refined-model"

    def __init__(self, model: TaskModel, p_d: Any, *, max_step: Optional[float] = None,
                 bracket: bool = False, max_condition: float = 1e8) -> None:
        self.model = model
        self.p_d = as_vector(p_d)
        self.m = self.p_d.size
        if bracket and self.m != 1:
            raise ValueError("bracket=True is only defined for scalar tasks (m = 1)")
        if max_step is not None and not max_step > 0:
            raise ValueError("max_step must be positive")
        self.max_step = max_step
        self.bracket = bracket
        self.max_condition = max_condition
        self._fixed = FixedModelLearner(model, p_d)
        self._cs: list[np.ndarray] = []
        self._es: list[np.ndarray] = []
        self._bracket: Optional[dict[str, list[float]]] = None  # {"pos": [c, e], "neg": [c, e]}
        self._kept: Optional[str] = None
        self.fallbacks = 0
        self.last_rule = "model"
        self.last_clipped = False
        self._cached: Optional[tuple[np.ndarray, str, bool]] = None

    @property
    def delta(self) -> Optional[np.ndarray]:
        return self._fixed.delta if self.last_rule in ("model", "fixed") else None

    @property
    def bracket_interval(self) -> Optional[tuple[float, float]]:
        """(c of the e > 0 end, c of the e < 0 end) once bracketed, else None."""
        if self._bracket is None:
            return None
        return self._bracket["pos"][0], self._bracket["neg"][0]

    def first_command(self) -> np.ndarray:
        self.last_rule, self.last_clipped = "model", False
        return self._fixed.first_command()

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        self._fixed.observe(c, e)
        self._cs.append(c)
        self._es.append(e)
        self._cached = None
        if self.bracket:
            self._update_bracket(float(c[0]), float(e[0]))

    def _update_bracket(self, c: float, e: float) -> None:
        if self._bracket is None:
            pos = [(ci[0], ei[0]) for ci, ei in zip(self._cs, self._es) if ei[0] > 0]
            neg = [(ci[0], ei[0]) for ci, ei in zip(self._cs, self._es) if ei[0] < 0]
            if pos and neg:
                a, b = min(((a, b) for a in pos for b in neg), key=lambda ab: abs(ab[0][0] - ab[1][0]))
                self._bracket = {"pos": list(a), "neg": list(b)}
                self._kept = None
            return
        lo, hi = sorted((self._bracket["pos"][0], self._bracket["neg"][0]))
        if e == 0.0 or not lo < c < hi:
            return
        side = "pos" if e > 0 else "neg"
        kept = "neg" if side == "pos" else "pos"
        self._bracket[side] = [c, e]
        if self._kept == kept:
            self._bracket[kept][1] *= 0.5  # Illinois
        self._kept = kept

    def next_command(self) -> np.ndarray:
        if self._cached is None:
            self._cached = self._propose()
        c, self.last_rule, self.last_clipped = self._cached
        return c.copy()

    def _propose(self) -> tuple[np.ndarray, str, bool]:
        if len(self._cs) < self.m + 1:
            return self._fixed.next_command(), "fixed", False
        c_n, e_n = self._cs[-1], self._es[-1]
        if self._bracket is not None:
            (ca, ea), (cb, eb) = self._bracket["pos"], self._bracket["neg"]
            return np.array([cb - eb * (ca - cb) / (ea - eb)]), "bracket", False
        dC = np.column_stack([ci - c_n for ci in self._cs[-self.m - 1:-1]])  # Eq. 19
        dE = np.column_stack([ei - e_n for ei in self._es[-self.m - 1:-1]])  # Eq. 20
        if max(condition_number(dE), condition_number(dC)) > self.max_condition:
            self.fallbacks += 1
            step = -np.linalg.solve(np.atleast_2d(self.model.J_hat(c_n)), e_n)
            rule = "fallback"
        else:
            step = -dC @ np.linalg.solve(dE, e_n)  # Eq. 21
            rule = "secant"
        clipped = False
        length = float(np.linalg.norm(step))
        if self.max_step is not None and length > self.max_step:
            step = step * (self.max_step / length)
            clipped = True
        return c_n + step, rule, clipped


def fixed_model_eigenvalues(J: Any, J_hat: Any) -> np.ndarray:
    """Eigenvalues of I - Ĵ⁻¹J (Eq. 15): fixed-model learning converges locally iff all |λ| < 1."""
    J, J_hat = np.atleast_2d(np.asarray(J, dtype=float)), np.atleast_2d(np.asarray(J_hat, dtype=float))
    return np.linalg.eigvals(np.eye(J.shape[0]) - np.linalg.solve(J_hat, J))


def error_ratios(errors: Sequence[Any]) -> np.ndarray:
    """Per-throw ratios e_{n+1}/e_n of a scalar task's errors (NaN where undefined).

    Entries may be floats, length-1 arrays or None (failed attempt); a ratio with a
    None or zero denominator is NaN. Returns an array of length len(errors) - 1.
    """
    vals = [np.nan if x is None else float(as_vector(x)[0]) for x in errors]
    out = np.full(max(len(vals) - 1, 0), np.nan)
    for i, (a, b) in enumerate(zip(vals, vals[1:])):
        if np.isfinite(a) and np.isfinite(b) and a != 0.0:
            out[i] = b / a
    return out
