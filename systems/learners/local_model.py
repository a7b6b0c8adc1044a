"""A local model on top of the structural model (AI Memo 1006, Sec. 3), free of Drake.

The memo's refined-model learning keeps only the last m + 1 attempts; its Discussion asks for
a learner that refines the structural model Ŝ with *all* of them. `LocalModelLearner`
("local") keeps Ŝ and learns an affine correction of it, in one of two bases:

    basis "command" (default)  p ≈ Ŝ(c) + a + B (c − c̄),
    basis "model"              p ≈ Ŝ(c) + a + B (Ŝ(c) − Ŝ(c̄)),

(a: m-vector, B: m×m, c̄ the first measured command; the first command is Ŝ⁻¹(p_d), or
``c_0``). The "model" basis corrects Ŝ's output by an
affine map, so Ŝ's structure carries the nonlinearity: for the throw, whose Ŝ is A − K c²
(gravity-only ballistics, release speed ∝ 1/c), a wrong link length or speed is a wrong K,
which this basis represents exactly, while the "command" basis is a chord of a curve and is
only right near c̄. On the simulated robot the structure is not exact (its release angle
falls with c: 130° at 138 ms, 122° at 250 ms), and the "command" basis did better: 8
sessions at σ = 1 cm, median throws to a true miss within 2 cm 5 against 6.5, RMS true miss
over throws 6–20 0.64 cm against 1.29 cm (ρ = 0.9); on the 0.40 m model both took 4. Both
are fitted by recursive least squares with exponential
forgetting, in its Kalman form: the parameters θ = (a, B) have a Gaussian prior (mean 0,
standard deviations ``offset_std`` for a and ``slope_std`` · |Ĵ(c̄)| for B: a slope wrong by
about 100 %), every reading r_n = p_n − Ŝ(c_n) = e_n + p_d − Ŝ(c_n) is a linear measurement of
θ with the camera's variance σ², and before each reading the covariance P is divided by the
forgetting factor ρ, so a reading k throws old weighs ρᵏ (memory about 1/(1 − ρ) throws). The
prior makes the first step a fixed-model step: one reading cannot tell a from B, and the
prior puts it on a, so c₁ = Ŝ⁻¹(Ŝ(c₀) − e₀) exactly when the slope's prior is small (it is
close to that for the default). With two or more readings B is identified and the steps
become secant-like (Newton on Ŝ + a + B(c − c̄)), but every reading still counts, so with
camera noise the correction is an average, not the last two readings' difference.

The next command solves the corrected model = p_d: in the "model" basis in closed form,
c = Ŝ⁻¹((I + B)⁻¹(p_d − a + B Ŝ(c̄))); in the "command" basis by Newton's method from the
last command, with the slope Ĵ(c) + B. Where the corrected slope ((I + B)Ĵ or Ĵ + B) is not
trusted (its condition number, or for m = 1 a sign other than Ĵ's, or a magnitude below
``min_slope_fraction`` · |Ĵ|) the step is the fixed-model step for the corrected model's
miss, c_n − Ĵ(c_n)⁻¹(Ŝ(c_n) + correction − p_d) (rule "fallback"). An aim Ŝ cannot reach
raises ValueError, as Ŝ⁻¹ does. ``miss_estimate(c)`` gives the predicted true miss at c and
its standard deviation from P, which the "filtered" stop rule can use (``use_learner``).

The learner API is `systems.learners.protocols.Learner`'s (``first_command``, ``observe``, ``next_command``,
``last_rule``, ``last_clipped``, ``delta``); ``correction`` gives (a, B, c̄).
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from systems.learners.protocols import TaskModel
from systems.learners.vectors import as_vector, check_finite, condition_number

__all__ = ["LocalModelLearner", "BASES"]

BASES = ("model", "command")

NEWTON_ITERATIONS = 30
NEWTON_TOLERANCE = 1e-12  # on the corrected model's residual [units of p]
SIGMA_FLOOR = 1e-6  # the reading's standard deviation when the camera is exact [units of p]


class LocalModelLearner:
    """Ŝ plus an affine correction a + B(c − c̄) fitted by RLS with forgetting (module docstring)."""

    name = "local-model"

    def __init__(self, model: TaskModel, p_d: Any, *, sigma: float = 0.0,
                 basis: str = "command", forgetting: float = 0.9, offset_std: float = 1.0,
                 slope_std: float = 1.0,
                 min_slope_fraction: float = 0.1, max_step: Optional[float] = None,
                 max_condition: float = 1e8, c_0: Any = None) -> None:
        self.model = model
        self.p_d = as_vector(p_d)
        self.m = self.p_d.size
        if not 0 < forgetting <= 1:
            raise ValueError("the forgetting factor ρ must be in (0, 1]")
        if sigma < 0 or not offset_std > 0 or not slope_std > 0:
            raise ValueError("sigma must be non-negative, offset_std and slope_std positive")
        if max_step is not None and not max_step > 0:
            raise ValueError("max_step must be positive")
        if basis not in BASES:
            raise ValueError(f"unknown basis {basis!r}; use one of {list(BASES)}")
        self.basis = basis
        self.c_0 = None if c_0 is None else as_vector(c_0)  # the first command (None: Ŝ⁻¹(p_d))
        self.sigma = float(sigma)
        self.forgetting = float(forgetting)
        self.offset_std, self.slope_std = float(offset_std), float(slope_std)
        self.min_slope_fraction = float(min_slope_fraction)
        self.max_step, self.max_condition = max_step, float(max_condition)
        self.c_bar: Optional[np.ndarray] = None
        self.theta: Optional[np.ndarray] = None  # m × (1 + m): row i = [a_i, B_i1 … B_im]
        self.P: Optional[np.ndarray] = None  # (1 + m) × (1 + m), shared by the m rows
        self.readings = 0
        self.fallbacks = 0
        self._last_c: Optional[np.ndarray] = None
        self._cached: Optional[tuple[np.ndarray, str, bool]] = None
        self._carried: Optional[tuple] = None  # (θ, P, c̄, readings, last c) from `carry_to`
        self.last_rule = "model"
        self.last_clipped = False
        self.delta = None

    # -- the correction ---------------------------------------------------------------
    @property
    def correction(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, B, c̄) of p ≈ Ŝ(c) + a + B(c − c̄) (zeros before the first command)."""
        if self.theta is None:
            z = np.zeros(self.m)
            return z, np.zeros((self.m, self.m)), z
        return self.theta[:, 0].copy(), self.theta[:, 1:].copy(), self.c_bar.copy()

    def _x(self, c: np.ndarray) -> np.ndarray:
        """The basis' coordinate of c: Ŝ(c) − Ŝ(c̄) or c − c̄."""
        if self.basis == "model":
            return as_vector(self.model.S_hat(c)) - self._S_bar
        return c - self.c_bar

    def _phi(self, c: np.ndarray) -> np.ndarray:
        return np.concatenate([[1.0], self._x(c)])

    def predict(self, c: Any) -> np.ndarray:
        """The corrected model's performance at c, Ŝ(c) + a + B x(c)."""
        c = as_vector(c)
        if self.theta is None:
            return as_vector(self.model.S_hat(c))
        return as_vector(self.model.S_hat(c)) + self.theta @ self._phi(c)

    def miss_estimate(self, c: Any) -> tuple[np.ndarray, np.ndarray]:
        """The predicted true miss at c and its standard deviation (from P)."""
        c = as_vector(c)
        if self.readings == 0:
            return np.full(self.m, np.inf), np.full(self.m, np.inf)
        phi = self._phi(c)
        std = math.sqrt(max(float(phi @ self.P @ phi), 0.0)) * max(self.sigma, SIGMA_FLOOR)
        return self.predict(c) - self.p_d, np.full(self.m, std)

    # -- the learner API ----------------------------------------------------------------
    def carry_to(self, model: TaskModel, p_d: Any) -> "LocalModelLearner":
        """This learner for a related task (another Ŝ, another p_d), carrying its correction:
        the new learner keeps θ = (a, B), its covariance and c̄ (the correction is a function
        of c, p − Ŝ(c), so it carries exactly to another p_d on the same Ŝ), and its first
        command solves the corrected model Ŝ'(c) + a + B x(c) = p_d' from the last command.
        The task has changed, so the offset a is uncertain again: its prior variance is added
        back to P (the slope's knowledge is kept), and the first reading at the new target
        moves a almost wholly, a fixed-model step with the learned slope."""
        if self.theta is None:
            raise ValueError("nothing to carry: the learner has made no command")
        new = LocalModelLearner(model, p_d, sigma=self.sigma, basis=self.basis,
                                forgetting=self.forgetting, offset_std=self.offset_std,
                                slope_std=self.slope_std,
                                min_slope_fraction=self.min_slope_fraction,
                                max_step=self.max_step, max_condition=self.max_condition)
        if new.p_d.shape != self.p_d.shape:
            raise ValueError(f"p_d must keep its shape {self.p_d.shape}")
        P = self.P.copy()
        P[0, 0] += (self.offset_std / max(self.sigma, SIGMA_FLOOR)) ** 2
        new._carried = (self.theta.copy(), P, self.c_bar.copy(), self.readings,
                        self._last_c.copy())
        return new

    def first_command(self) -> np.ndarray:
        if self._carried is not None and self._carried[3] > 0:
            theta, P, c_bar, readings, last_c = self._carried
            self.theta, self.P, self.c_bar, self.readings = theta.copy(), P.copy(), c_bar.copy(), readings
            self._S_bar = as_vector(self.model.S_hat(self.c_bar))
            self._last_c, self._cached = last_c.copy(), None
            c, rule, clipped = self._propose()
            self.last_rule, self.last_clipped = rule, clipped
            return c
        c0 = as_vector(self.model.S_hat_inv(self.p_d)) if self.c_0 is None else self.c_0.copy()
        J0 = np.atleast_2d(self.model.J_hat(c0))
        self.c_bar = c0.copy()
        self._S_bar = as_vector(self.model.S_hat(c0))
        self.theta = np.zeros((self.m, 1 + self.m))
        # The prior, in units of the reading's variance (the rows share P: P·σ² is θ's
        # covariance). B is a fraction of Ŝ's change ("model") or a slope like Ĵ ("command").
        s = max(self.sigma, SIGMA_FLOOR)
        slope = self.slope_std * (1.0 if self.basis == "model" else float(np.max(np.abs(J0))))
        self.P = np.diag([self.offset_std ** 2, *([slope ** 2] * self.m)]) / s ** 2
        self.readings, self.fallbacks = 0, 0
        self._last_c, self._cached = c0.copy(), None
        self.last_rule, self.last_clipped = "model", False
        return c0

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        if self.theta is None:
            raise ValueError("call first_command() before observe()")
        if self.readings == 0:  # c̄ is the first measured command (the first may have missed)
            self.c_bar, self._S_bar = c.copy(), as_vector(self.model.S_hat(c))
        r = e + self.p_d - as_vector(self.model.S_hat(c))  # what Ŝ missed
        phi = self._phi(c)
        P = self.P / self.forgetting
        k = P @ phi / (1.0 + float(phi @ P @ phi))  # unit reading variance (P is scaled by σ²)
        self.theta = self.theta + np.outer(r - self.theta @ phi, k)
        self.P = P - np.outer(k, phi @ P)
        self.P = 0.5 * (self.P + self.P.T)
        self.readings += 1
        self._last_c, self._cached = c.copy(), None

    def next_command(self) -> np.ndarray:
        if self.readings == 0:
            raise ValueError("the local-model learner has no reading yet")
        if self._cached is None:
            self._cached = self._propose()
        c, self.last_rule, self.last_clipped = self._cached
        return c.copy()

    def _slope(self, c: np.ndarray) -> tuple[np.ndarray, bool]:
        """The corrected model's Jacobian, (I + B)Ĵ(c) or Ĵ(c) + B, and whether it is trusted."""
        J = np.atleast_2d(self.model.J_hat(c))
        B = self.theta[:, 1:]
        G = (np.eye(self.m) + B) @ J if self.basis == "model" else J + B
        if condition_number(G) > self.max_condition:
            return J, False
        if self.m == 1:
            j, g = float(J[0, 0]), float(G[0, 0])
            if np.sign(g) != np.sign(j) or abs(g) < self.min_slope_fraction * abs(j):
                return J, False
        return G, True

    def _fallback(self, c_n: np.ndarray) -> np.ndarray:
        self.fallbacks += 1
        G = np.atleast_2d(self.model.J_hat(c_n))
        return c_n - np.linalg.solve(G, self.predict(c_n) - self.p_d)

    def _propose(self) -> tuple[np.ndarray, str, bool]:
        c_n = self._last_c.copy()
        c, rule = c_n.copy(), "local"
        if self.basis == "model":
            G, trusted = self._slope(c_n)
            if trusted:
                a, B = self.theta[:, 0], self.theta[:, 1:]
                aim = np.linalg.solve(np.eye(self.m) + B, self.p_d - a + B @ self._S_bar)
                c = as_vector(self.model.S_hat_inv(aim))
            else:
                c, rule = self._fallback(c_n), "fallback"
            return self._clip(c_n, c, rule)
        for _ in range(NEWTON_ITERATIONS):
            residual = self._newton_residual(c)
            if float(np.max(np.abs(residual))) <= NEWTON_TOLERANCE:
                break
            G, trusted = self._slope(c)
            if not trusted:
                # Ĵ alone from the last command: the fixed-model step for the corrected miss.
                c, rule = self._fallback(c_n), "fallback"
                break
            c = c - np.linalg.solve(G, residual)
            self._newton_residual(c)  # a step out of the model's commands ends here
        return self._clip(c_n, c, rule)

    def _newton_residual(self, c: np.ndarray) -> np.ndarray:
        """The corrected model's miss at a Newton iterate c. Which commands exist is the
        model's to say (Ŝ raises ValueError outside them: the throw's duration must be
        positive, its azimuth within ±60°; a tilt or an azimuth may be negative); an iterate
        it refuses, or one not finite, means the corrected model cannot reach p_d."""
        if np.all(np.isfinite(c)):
            try:
                return self.predict(c) - self.p_d
            except ValueError as exc:
                reason = f": {exc}"
        else:
            reason = ""
        raise ValueError(f"the local model cannot reach p_d = {self.p_d} "
                         f"(Newton left the commands at {c}{reason})")

    def _clip(self, c_n: np.ndarray, c: np.ndarray, rule: str) -> tuple[np.ndarray, str, bool]:
        if not np.all(np.isfinite(c)):
            raise ValueError("the local model's command is not finite")
        clipped = False
        step = c - c_n
        length = float(np.linalg.norm(step))
        if self.max_step is not None and length > self.max_step:
            c, clipped = c_n + step * (self.max_step / length), True
        return c, rule, clipped
