"""Filtering learners for a noisy camera (AI Memo 1006, Sec. 3), free of Drake.

The memo: "it may be useful to filter the measured performance errors or the calculated
command corrections at the cost of reducing the rate of convergence". Three learners with
the API of `systems.learners.protocols.Learner` (``first_command``, ``observe``, ``next_command``,
``last_rule``, ``last_clipped``, ``delta``):

* `GainLearner` ("fixed-gain") -- fixed-model learning with a gain g on the correction,
  Delta_{n+1} = Delta_n - g e_n, c_{n+1} = Ŝ⁻¹(p_d + Delta_{n+1}); g = 1 is Eq. 8-9.
* `StochasticLearner` ("stochastic") -- the same with a decreasing gain once near the
  target (stochastic approximation, Robbins-Monro): g_0 until the first reading within
  ``tolerance``; from that reading on, the k-th reading (k = 1, 2, ...) is applied with
  g_0 / k. With Ĵ = J and g_0 = 1 the command is then the running mean of the zero-error
  commands c_i - e_i/Ĵ the readings point to.
* `KalmanLearner` ("kalman") -- a Kalman filter on the zero-error command c*. Each reading
  gives a pseudo-measurement z_n = Ŝ⁻¹(Ŝ(c_n) - e_n) (the fixed-model step's aim) with
  variance R = Ĵ⁻¹ σ² Ĵ⁻ᵀ; the state c* is constant (plus optional process noise Q =
  process_std² I per throw). An innovation beyond ``gate`` (default 4) standard
  deviations (a chi-square gate; 4 rather than 3 so that chance restarts are rare, about
  6e-5 a throw) restarts the filter at z_n, so far from the target it takes fixed-model
  steps and it averages only once the readings agree within the noise; so does a drift,
  the normalised innovations w_i since the last restart adding up to |Σ w_i|/√k >
  ``drift_gate`` (default 2.5) with k ≥ 2: the pseudo-measurements are biased by
  (1 - J/Ĵ)(c_n - c*) when Ĵ ≠ J, so their innovations keep one sign while c_n creeps
  toward c*. The next command is
  the estimate ĉ*; ``miss_estimate(c)`` gives the predicted true miss Ĵ(c - ĉ*) and its
  standard deviation sqrt(diag(Ĵ P Ĵᵀ)), which the "filtered" stop rule uses.

Steady-state RMS true miss of the constant-gain learner (derivation). Take a locally linear
S, p = p_d + J(c - c*), read with camera noise: e_n = J(c_n - c*) + ν_n, ν_n i.i.d., zero
mean, variance σ²; the model slope is Ĵ (scalar, m = 1), so near c* the update is
c_{n+1} = c_n - (g/Ĵ) e_n. The true miss t_n = J(c_n - c*) then obeys

    t_{n+1} = t_n - g (J/Ĵ)(t_n + ν_n) = λ t_n - g (J/Ĵ) ν_n,    λ = 1 - g J/Ĵ,

an AR(1) process. For |λ| < 1 it is stationary with E t = 0 and Var t = λ² Var t +
g² (J/Ĵ)² σ² (ν_n is independent of t_n, which depends on ν_0 … ν_{n-1} only), so

    RMS t = σ g |J/Ĵ| / sqrt(1 - λ²) = σ sqrt(a / (2 - a)),    a = g J/Ĵ = 1 - λ.

a = 1 (g = 1, Ĵ = J: the memo's learner with a perfect model) gives σ: the next throw
inherits the whole noise of the last reading. RMS ≤ σ/2 needs a ≤ 0.4. The transient
decays as λⁿ, so a smaller gain costs convergence speed: the memo's trade-off. For the
vector case the same holds with t_{n+1} = (I - g J Ĵ⁻¹) t_n - g J Ĵ⁻¹ ν_n (a discrete
Lyapunov equation); `steady_state_rms` is the scalar formula.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from systems.learners.memo import FixedModelLearner
from systems.learners.protocols import TaskModel
from systems.learners.vectors import as_vector, check_finite

__all__ = ["GainLearner", "StochasticLearner", "KalmanLearner", "steady_state_rms",
           "gain_eigenvalue"]


def gain_eigenvalue(gain: float, J: float, J_hat: float) -> float:
    """λ = 1 - g J/Ĵ of the constant-gain learner on a locally linear S."""
    return 1.0 - gain * J / J_hat


def steady_state_rms(sigma: float, gain: float, J: float, J_hat: float) -> float:
    """σ g |J/Ĵ| / sqrt(1 - λ²): the stationary RMS true miss (inf if |λ| ≥ 1)."""
    lam = gain_eigenvalue(gain, J, J_hat)
    if abs(lam) >= 1.0:
        return math.inf
    return sigma * abs(gain * J / J_hat) / math.sqrt(1.0 - lam * lam)


class GainLearner(FixedModelLearner):
    """Fixed-model learning with a gain g on the correction: Delta <- Delta - g e."""

    name = "fixed-gain"

    def __init__(self, model: TaskModel, p_d: Any, *, gain: float = 0.5,
                 delta_0: Any = None) -> None:
        super().__init__(model, p_d, delta_0=delta_0)
        if not gain > 0:
            raise ValueError("gain must be positive")
        self.gain = float(gain)
        self.last_gain = self.gain

    def _gain_for(self, e: np.ndarray) -> float:
        return self.gain

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        if self._proposed is None or not np.array_equal(c, self._proposed):
            self._delta = as_vector(self.model.S_hat(c)) - self.p_d
        self.last_gain = self._gain_for(e)
        self._delta = self._delta - self.last_gain * e
        self._proposed = None


class StochasticLearner(GainLearner):
    """Gain g_0 until the first reading within ``tolerance``; then g_0/k for its k-th reading."""

    name = "stochastic"

    def __init__(self, model: TaskModel, p_d: Any, *, tolerance: float = 0.02,
                 gain: float = 1.0, delta_0: Any = None) -> None:
        super().__init__(model, p_d, gain=gain, delta_0=delta_0)
        self.tolerance = float(tolerance)
        self.k = 0  # readings since (and including) the first within tolerance

    def first_command(self) -> np.ndarray:
        self.k = 0
        return super().first_command()

    def _gain_for(self, e: np.ndarray) -> float:
        if self.k == 0 and float(np.max(np.abs(e))) <= self.tolerance:
            self.k = 1
        elif self.k > 0:
            self.k += 1
        return self.gain / max(self.k, 1)


class KalmanLearner:
    """A Kalman estimate of the zero-error command c* and its covariance P (module docstring)."""

    name = "kalman"

    def __init__(self, model: TaskModel, p_d: Any, *, sigma: float, process_std: float = 0.0,
                 gate: Optional[float] = 4.0, drift_gate: Optional[float] = 2.5) -> None:
        self.model = model
        self.p_d = as_vector(p_d)
        self.m = self.p_d.size
        if sigma < 0 or process_std < 0:
            raise ValueError("sigma and process_std must be non-negative")
        self.sigma, self.process_std, self.gate = float(sigma), float(process_std), gate
        self.drift_gate = drift_gate
        self._drift: list[np.ndarray] = []  # normalised innovations since the last restart
        self.x: Optional[np.ndarray] = None  # the estimate of c*
        self.P: Optional[np.ndarray] = None  # its covariance (None: nothing measured yet)
        self.restarts = 0
        self.last_rule = "model"
        self.last_clipped = False
        self.delta = None

    def first_command(self) -> np.ndarray:
        self.x, self.P, self.restarts, self._drift = None, None, 0, []
        self.last_rule = "model"
        return as_vector(self.model.S_hat_inv(self.p_d))

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        z = as_vector(self.model.S_hat_inv(as_vector(self.model.S_hat(c)) - e))
        H = np.linalg.inv(np.atleast_2d(self.model.J_hat(c)))
        R = self.sigma ** 2 * (H @ H.T)
        if self.P is None:
            self.x, self.P, self._drift = z, R, []
            return
        P = self.P + self.process_std ** 2 * np.eye(self.m)
        v, Sv = z - self.x, P + R
        if not np.any(Sv):  # no noise at all: the reading is the truth
            self.x, self.P = z, R
            return
        w = np.linalg.solve(np.linalg.cholesky(Sv), v)  # the innovation in standard deviations
        self._drift.append(w)
        drift = np.abs(np.sum(self._drift, axis=0)) / math.sqrt(len(self._drift))
        if ((self.gate is not None and float(w @ w) > self.gate ** 2 * self.m)
                or (self.drift_gate is not None and len(self._drift) >= 2
                    and float(np.max(drift)) > self.drift_gate)):
            # The readings disagree beyond the noise, or keep pointing the same way (the
            # pseudo-measurements' bias (1 - J/Ĵ)(c - c*) when Ĵ ≠ J): start again here.
            self.x, self.P, self._drift = z, R, []
            self.restarts += 1
            return
        K = P @ np.linalg.inv(Sv)
        self.x = self.x + K @ v
        self.P = (np.eye(self.m) - K) @ P

    def next_command(self) -> np.ndarray:
        if self.x is None:
            raise ValueError("the Kalman learner has no measurement yet")
        self.last_rule = "kalman"
        return self.x.copy()

    def miss_estimate(self, c: Any) -> tuple[np.ndarray, np.ndarray]:
        """The predicted true miss at c, Ĵ(c - ĉ*), and its standard deviation."""
        c = as_vector(c)
        J = np.atleast_2d(self.model.J_hat(c))
        if self.x is None:
            return np.full(self.m, np.inf), np.full(self.m, np.inf)
        cov = J @ self.P @ J.T
        return J @ (c - self.x), np.sqrt(np.maximum(np.diag(cov), 0.0))
