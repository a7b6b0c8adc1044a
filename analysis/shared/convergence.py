"""Convergence analysis of task-level learning on the simulated robot (AI Memo 1006, Eq. 10–15).

J is measured: finite differences and linear fits of S over simulated throws, read from
the noise-free hit height (``hit_height_true``) the same diagram records beside the camera's
reading. Ĵ is the model's analytic Jacobian. Fixed-model learning is predicted to shrink the
command error by the eigenvalues of I − Ĵ⁻¹J on each throw (Eq. 15).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from diagrams.logs import finite_or_none
from diagrams.throw.task import ThrowTask
from systems.learners.memo import error_ratios, fixed_model_eigenvalues

C_STAR_TOL = 1e-4  # [m]: the |S(c*) − p_d| that ends the search for c*
QUICK_C_STAR_TOL = 2e-2  # [m]: a quick run's (a smoke test): within the learners' ±2 cm


def true_heights(task: ThrowTask, commands) -> np.ndarray:
    """The noise-free hit heights S(c) for each command (NaN where the ball did not hit)."""
    out = []
    for c in commands:
        r = task.throw(float(c))
        out.append(np.nan if r.hit_height_true is None else r.hit_height_true)
    return np.array(out)


def linear_fit(c, p) -> tuple[float, float]:
    """Least-squares line p ≈ slope·c + intercept over the finite points."""
    c, p = np.asarray(c, float), np.asarray(p, float)
    ok = np.isfinite(p)
    if ok.sum() < 2:
        raise ValueError("a linear fit needs at least two hits")
    slope, intercept = np.polyfit(c[ok], p[ok], 1)
    return float(slope), float(intercept)


def estimate_J(task: ThrowTask, c: float, *, dc: float = 4e-3) -> float:
    """dp/dc at c by a central difference of the noise-free S [m/s].

    The step is wide (±4 ms) because the simulated S is rough at the centimetre level
    (contact release), which a narrow difference would amplify.
    """
    lo, hi = true_heights(task, [c - dc, c + dc])
    return float((hi - lo) / (2 * dc))


def zero_error_command(task: ThrowTask, *, c_lo: float, c_hi: float, tol: float = C_STAR_TOL,
                       max_throws: int = 12) -> float:
    """The command c* with S(c*) = p_d, by the secant/bisection method on the noise-free S."""
    p_d = task.scenario.target.height
    (f_lo, f_hi) = true_heights(task, [c_lo, c_hi]) - p_d
    if not (np.isfinite(f_lo) and np.isfinite(f_hi)) or f_lo * f_hi > 0:
        raise ValueError(f"S(c) − p_d does not change sign on [{c_lo*1e3:.1f}, {c_hi*1e3:.1f}] ms")
    for _ in range(max_throws):
        c = c_hi - f_hi * (c_hi - c_lo) / (f_hi - f_lo)
        if not (min(c_lo, c_hi) < c < max(c_lo, c_hi)):
            c = 0.5 * (c_lo + c_hi)
        (f,) = true_heights(task, [c]) - p_d
        if abs(f) < tol or not np.isfinite(f):
            return float(c)
        if f * f_lo < 0:
            c_hi, f_hi = c, f
        else:
            c_lo, f_lo = c, f
    return float(c)


@dataclasses.dataclass
class Convergence:
    """The local convergence prediction of fixed-model learning at the zero-error command."""

    c_star: float  # S(c*) = p_d [s]
    J: float  # measured dp/dc at c* [m/s]
    J_hat: float  # the model's dp/dc where it aims for c* (Eq. 13) [m/s]
    eigenvalue: float  # of I − Ĵ⁻¹J (Eq. 15)

    def to_json(self) -> dict:
        return dict(c_star_ms=finite_or_none(self.c_star * 1e3),
                    J_cm_per_ms=finite_or_none(self.J * 0.1),
                    J_hat_cm_per_ms=finite_or_none(self.J_hat * 0.1),
                    eigenvalue=finite_or_none(self.eigenvalue))


def predict(task: ThrowTask, *, c_lo: float = 0.130, c_hi: float = 0.175,
            tol: float = C_STAR_TOL) -> Convergence:
    """J and Ĵ at c*, and the eigenvalue of I − Ĵ⁻¹J that governs fixed-model learning.

    c* is searched until |S(c*) − p_d| < tol (``zero_error_command``); a quick run passes
    QUICK_C_STAR_TOL, about half the throws of the search."""
    c_star = zero_error_command(task, c_lo=c_lo, c_hi=c_hi, tol=tol)
    J = estimate_J(task, c_star)
    J_hat = float(task.model.J_hat(c_star)[0, 0])
    (lam,) = fixed_model_eigenvalues(J, J_hat)
    return Convergence(c_star=c_star, J=J, J_hat=J_hat, eigenvalue=float(np.real(lam)))


def observed_rate(errors, *, floor: float = 0.0) -> float:
    """The geometric-mean per-throw error ratio e_{n+1}/e_n, over errors above a floor.

    Throws whose error is within ``floor`` (e.g. the camera noise) say nothing about the rate
    and are left out, as is everything after the first of them.
    """
    e = []
    for x in errors:
        if x is None or not np.isfinite(x) or abs(x) <= floor:
            break
        e.append(float(x))
    ratios = error_ratios(e)
    ratios = ratios[np.isfinite(ratios)]
    if len(ratios) == 0:
        return float("nan")
    sign = np.sign(np.prod(ratios)) if len(ratios) % 2 else (1.0 if np.all(ratios > 0) else -1.0)
    return float(sign * np.exp(np.mean(np.log(np.abs(ratios)))))
