"""The 1989 juggler's learner (Aboaf, Drucker and Atkeson, ICRA 1989), free of Drake: a polynomial
surface of the model's errors over the incoming state and the command, fitted as the hits come
in, and used to correct the next command.

For a contextual task p = S(c; s) (every attempt starts from another measured state s), the
structural model Ŝ(c; s) misses by r = p − Ŝ(c; s). ``ContextSurfaceLearner`` ("surface")
fits r ≈ W φ(s, c), φ the monomials up to ``degree`` of z = (s − s₀, c − c₀) (s₀, c₀: the
first hit's), by ridge least squares over every hit so far (the ridge: a Gaussian prior of
standard deviation ``intercept_std`` on the intercepts and ``slope_std`` on every other
coefficient, against readings of noise ``sigma``; while the hits are fewer than the
coefficients, the prior keeps the surface near a constant, so the first steps are close to
fixed-model steps). The next command solves the corrected model Ŝ(c; s) + W φ(s, c) = p_d for
the incoming s by the fixed-point iteration c ← Ŝ⁻¹(p_d − W φ(s, c)) from the last command;
where that fails (an aim Ŝ cannot reach, or no convergence) the command corrects by the
surface's value at the last command alone, and then by the mean residual (rule "fallback").
Degree 1 (the default) is an affine surface in the 9 numbers (s, c); degree 2 adds their
products (55 coefficients per component of p).

The learner API is ``systems.learners.protocols.Learner``'s, with ``observe_context(s)`` (the session passes
each attempt's context before asking for its command).
"""

from __future__ import annotations

import itertools
from typing import Any, Optional

import numpy as np

ITERATIONS = 30


class ContextSurfaceLearner:
    """Ŝ(c; s) plus a polynomial surface W φ(s, c) of its errors (module docstring)."""

    name = "context surface (1989)"

    def __init__(self, model: Any, p_d: Any, *, degree: int = 1, sigma: float = 0.003,
                 intercept_std: float = 0.3, slope_std: float = 0.05) -> None:
        if degree not in (1, 2):
            raise ValueError(f"degree must be 1 or 2, got {degree!r}")
        if not (sigma > 0 and intercept_std > 0 and slope_std > 0):
            raise ValueError("sigma, intercept_std and slope_std must be positive")
        self.intercept_std, self.slope_std = float(intercept_std), float(slope_std)
        self.model, self.p_d = model, np.asarray(p_d, dtype=float).reshape(-1)
        self.m = self.p_d.size
        self.degree, self.sigma = degree, float(sigma)
        self._s: Optional[np.ndarray] = None
        self._origin: Optional[np.ndarray] = None
        self._rows: list[np.ndarray] = []
        self._residuals: list[np.ndarray] = []
        self._W: Optional[np.ndarray] = None
        self._proposed: Optional[tuple[np.ndarray, Optional[np.ndarray]]] = None
        self._last_c: Optional[np.ndarray] = None
        self.last_rule, self.last_clipped, self.delta = "model", False, None

    def observe_context(self, s: Any) -> None:
        self._s = np.asarray(s, dtype=float).reshape(-1).copy()

    def features(self, s: np.ndarray, c: np.ndarray) -> np.ndarray:
        """φ(s, c): 1, z, and (degree 2) the products z_i z_j, i ≤ j."""
        z = np.concatenate([s, c]) - self._origin
        out = [np.ones(1), z]
        if self.degree == 2:
            pairs = itertools.combinations_with_replacement(range(z.size), 2)
            out.append(np.array([z[i] * z[j] for i, j in pairs]))
        return np.concatenate(out)

    def _correction(self, s: np.ndarray, c: np.ndarray) -> np.ndarray:
        if self._W is None:
            return np.zeros(self.m)
        return self._W @ self.features(s, c)

    def _solve(self, c: np.ndarray) -> np.ndarray:
        s = self._s
        for _ in range(ITERATIONS):
            c_next = np.asarray(self.model.S_hat_inv(self.p_d - self._correction(s, c)), dtype=float)
            done = np.max(np.abs(c_next - c)) < 1e-6
            c = c_next
            if done:
                return c
        raise ValueError("the corrected model's fixed point did not converge")

    def _propose(self, c_start: np.ndarray) -> np.ndarray:
        s = self._s
        c = c_start
        if self._W is not None:
            try:
                c = self._solve(c_start)
            except ValueError:
                self.last_rule = "fallback"
                try:
                    c = np.asarray(self.model.S_hat_inv(self.p_d - self._correction(s, c_start)), dtype=float)
                except ValueError:
                    mean = np.mean(self._residuals, axis=0)
                    c = np.asarray(self.model.S_hat_inv(self.p_d - mean), dtype=float)
        self.delta = -self._correction(s, c)
        self._proposed = (c.copy(), None if s is None else s.copy())
        return c.copy()

    def first_command(self) -> np.ndarray:
        self.last_rule = "model"
        c = np.asarray(self.model.S_hat_inv(self.p_d), dtype=float)
        self.delta = np.zeros(self.m)
        self._proposed = (c.copy(), None if self._s is None else self._s.copy())
        return c

    def next_command(self) -> np.ndarray:
        self.last_rule = "surface"
        start = self._last_c
        if start is None:
            start = np.asarray(self.model.S_hat_inv(self.p_d), dtype=float)
        return self._propose(start)

    def observe(self, c: Any, e: Any) -> None:
        c, e = np.asarray(c, dtype=float).reshape(-1), np.asarray(e, dtype=float).reshape(-1)
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(e))):
            raise ValueError(f"learners only take finite data, got c={c}, e={e}")
        s = self._s
        proposed = self._proposed
        if proposed is not None and np.array_equal(proposed[0], c) and proposed[1] is not None:
            s = proposed[1]
        if s is None:
            raise ValueError("the context surface needs each attempt's context (observe_context)")
        if hasattr(self.model, "set_context"):
            self.model.set_context(s)
        residual = e + self.p_d - np.asarray(self.model.S_hat(c), dtype=float)
        if self._s is not None and hasattr(self.model, "set_context"):
            self.model.set_context(self._s)
        if self._origin is None:
            self._origin = np.concatenate([s, c])
        self._rows.append(self.features(s, c))
        self._residuals.append(residual)
        Phi, R = np.array(self._rows), np.array(self._residuals)
        prior = np.full(Phi.shape[1], self.slope_std)
        prior[0] = self.intercept_std
        ridge = np.diag((self.sigma / prior) ** 2)
        self._W = np.linalg.solve(Phi.T @ Phi + ridge, Phi.T @ R).T
        self._last_c = c.copy()
        self._proposed = None
