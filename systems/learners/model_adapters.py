"""Models Ŝ of one's own in the vector form of `systems.learners.protocols.TaskModel`:
a linear one (tests and linear analysis) and an adapter of three scalar functions (m = 1)."""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from systems.learners.vectors import as_vector

__all__ = ["LinearModel", "ScalarModel"]


@dataclasses.dataclass
class LinearModel:
    """Ŝ(c) = J_hat c + b_hat (useful for tests and linear analysis)."""

    J: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        self.J = np.atleast_2d(np.asarray(self.J, dtype=float))
        self.b = as_vector(self.b)

    def S_hat(self, c: np.ndarray) -> np.ndarray:
        return self.J @ as_vector(c) + self.b

    def S_hat_inv(self, p: np.ndarray) -> np.ndarray:
        return np.linalg.solve(self.J, as_vector(p) - self.b)

    def J_hat(self, c: np.ndarray) -> np.ndarray:
        return self.J.copy()


@dataclasses.dataclass(frozen=True)
class ScalarModel:
    """Adapts three scalar functions (Ŝ, Ŝ⁻¹, dŜ/dc) to the vector `TaskModel` (m = 1)."""

    f: Callable[[float], float]
    f_inv: Callable[[float], float]
    df: Callable[[float], float]

    def S_hat(self, c: np.ndarray) -> np.ndarray:
        return np.array([float(self.f(float(as_vector(c)[0])))])

    def S_hat_inv(self, p: np.ndarray) -> np.ndarray:
        return np.array([float(self.f_inv(float(as_vector(p)[0])))])

    def J_hat(self, c: np.ndarray) -> np.ndarray:
        return np.array([[float(self.df(float(as_vector(c)[0])))]])
