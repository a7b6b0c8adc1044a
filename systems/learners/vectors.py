"""The arrays every learner and model of systems/learners/ takes, and the checks on them.

c, p and e are 1-D float arrays of length m (``as_vector`` makes one from a number, a sequence
or an array); J and Ĵ are m×m. SI units throughout.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["as_vector", "check_finite", "condition_number", "error_norm"]


def as_vector(x: Any) -> np.ndarray:
    """A copy of x (a number, a sequence or an array) as a 1-D float array: how every learner
    and model here takes its c, p and e."""
    return np.array(x, dtype=float).reshape(-1)


def error_norm(e: np.ndarray) -> float:
    """The size of an error used for stopping: the max-abs (infinity) norm."""
    return float(np.max(np.abs(e)))


def check_finite(c: np.ndarray, e: np.ndarray) -> None:
    """ValueError unless the command c and the error e are all finite: what every learner's
    ``observe`` checks first (a failed attempt is never observed)."""
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(e))):
        raise ValueError(f"learners only take finite data, got c={c}, e={e}")


def condition_number(M: np.ndarray) -> float:
    """The 2-norm condition number of M (largest over smallest singular value); inf when M is
    singular or not finite. The learners' guard before they trust a fitted slope."""
    s = np.linalg.svd(M, compute_uv=False)
    if not np.all(np.isfinite(s)) or s[-1] == 0.0:
        return float("inf")
    return float(s[0] / s[-1])


def as_list(x) -> list[float] | None:
    """An array's entries as a flat list of Python floats (None for None): JSON's form of c, e, p."""
    return None if x is None else [float(v) for v in np.asarray(x, dtype=float).reshape(-1)]
