"""The 1989 juggler's learner (Aboaf, Drucker and Atkeson, ICRA 1989), free of Drake: a polynomial
surface of the model's errors over the incoming state and the command, fitted as the hits come
in, and used to correct the next command.

For a contextual task p = S(c; s) (every attempt starts from another measured state s), the
structural model Ŝ(c; s) misses by r = p − Ŝ(c; s). ``ContextSurfaceLearner`` ("surface")
fits r ≈ W φ(s, c), φ the monomials up to ``degree`` of z = (s − s₀, c − c₀) (s₀, c₀: the
first hit's), by ridge least squares over every hit so far (the ridge: a Gaussian prior of
standard deviation ``prior_std`` on each coefficient against readings of noise ``sigma``, so
one hit moves only the intercept, as a fixed-model step does). The next command solves the
corrected model Ŝ(c; s) + W φ(s, c) = p_d for the incoming s by the fixed-point iteration
c ← Ŝ⁻¹(p_d − W φ(s, c)) from the last command. Degree 1 (the default) is an affine surface in
the 9 numbers (s, c); degree 2 adds their products (55 coefficients per component of p).

The learner API is ``systems.learning``'s, with ``observe_context(s)`` (the session passes
each attempt's context before asking for its command).
"""

from __future__ import annotations

import itertools
from typing import Any, Optional

import numpy as np

ITERATIONS = 8


class ContextSurfaceLearner:
    """Ŝ(c; s) plus a polynomial surface W φ(s, c) of its errors (module docstring)."""

    name = "context surface (1989)"

    def __init__(self, model: Any, p_d: Any, *, degree: int = 1, sigma: float = 0.003,
                 prior_std: float = 1.0) -> None:
        if degree not in (1, 2):
            raise ValueError(f"degree must be 1 or 2, got {degree!r}")
        if not sigma > 0 or not prior_std > 0:
            raise ValueError("sigma and prior_std must be positive")
        self.model, self.p_d = model, np.asarray(p_d, dtype=float).reshape(-1)
        self.m = self.p_d.size
        self.degree, self.sigma, self.prior_std = degree, float(sigma), float(prior_std)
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

    def _propose(self, c_start: np.ndarray) -> np.ndarray:
        s = self._s
        c = c_start
        for _ in range(ITERATIONS if self._W is not None else 0):
            c = np.asarray(self.model.S_hat_inv(self.p_d - self._correction(s, c)), dtype=float)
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
        if self._W is not None:
            start = np.asarray(self.model.S_hat_inv(self.p_d - self._correction(self._s, start)), dtype=float)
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
        ridge = (self.sigma / self.prior_std) ** 2
        self._W = np.linalg.solve(Phi.T @ Phi + ridge * np.eye(Phi.shape[1]), Phi.T @ R).T
        self._last_c = c.copy()
        self._proposed = None
