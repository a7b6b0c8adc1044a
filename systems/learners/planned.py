"""A learner that plans its next command for what it will teach (issue 27), free of Drake.

`PlannedLearner` ("planned") keeps a Gaussian belief about how the task differs from its
model Ŝ near the commands it has tried, and picks each command by one stated rule.

The belief. The true error near the last measured command c̄ is

    e(c) = Ŝ(c) − p_d + a + B (c − c̄),

a: m-vector (what Ŝ misses at c̄), B: m×m (J − Ĵ, how wrong the model's slope is), so the
true slope there is Ĵ(c̄) + B. Row i of θ = (a, B) is Gaussian with its own covariance P_i.
The prior: a_i with mean 0 and standard deviation ``offset_std`` (1 m: anything), Ĵ + B with
the mean and standard deviation the model declares of J at c₀, ``J_belief(c₀)``
(`systems.learners.protocols.DeclaresJBelief`, from the model's own family of assumptions; a
model that declares nothing gets `j_belief`'s generic default, mean Ĵ and 1 × the row's
largest |Ĵ|: a slope wrong by about 100 %), independent. A reading (c, e) measures the correction
p − Ŝ(c) = a + B (c − c̄) with the camera's variance σ² (``sigma``; 0: exact, kept at
SIGMA_FLOOR for the algebra). After each reading the belief is moved to the new command
(c̄ ← c, a ← a + B (c − c̄): the same belief, in the new coordinates) and the offset's
variance grows by (``drift`` σ)² (what a linear correction misses of a curved task, and a
task that changes slowly, as the juggle's contexts do); the slope's does not.

The rule. After each reading the learner solves the belief's mean model for p_d (Newton from
c̄, on Ŝ(c) + a + B(c − c̄) with slope Ĵ(c) + B; where that slope is not trusted -- its
condition number above ``max_condition``, or an eigenvalue of Ĵ⁻¹(Ĵ + B) with a real part
below ``min_slope_fraction``, for m = 1 a sign other than Ĵ's or a magnitude below
``min_slope_fraction`` |Ĵ| -- the fixed-model step for the belief's miss, rule "fallback"):
c_N. Every command after the second is c_N: Newton steps on the posterior (rule "newton"),
small once the readings are near the root, so the "filtered" stop rule finds its readings
near the last command. The second command (after the first reading; ``plan``) is planned
for what it teaches: among c(t) = c̄ + t (c_N − c̄), t in PLAN_STEPS (−0.5 … 4 by 0.05; t = 1
is c_N), the one that minimises

    cost(t) = E[|e₂|²] + λ E[|e₁|²],    λ = ``plan_weight`` (0.003),

e₁ the true error of the second attempt, at c(t), and e₂ the true error of the third, made
at the posterior-mean root once the reading at c(t) is in (by the same rule and guard). The
expectation is over the belief (its draws of a slope the rule would not trust dropped: a task
it could not learn) and the reading's noise, by a fixed sample (PLAN_SAMPLES draws from a
generator seeded PLAN_SEED: deterministic); within it the task is taken as linear about c(t)
(Ŝ(c(t)) and Ĵ(c(t)) exact, the belief's correction exact). So the second attempt goes where
the belief says the third will land best: beyond its root where the slope is uncertain and
overshooting costs the third attempt little, short of it where undershooting costs less.
λ > 0 breaks the tie where the third attempt does not depend on t (σ = 0: one exact reading at
any c(t) ≠ c̄ pins the slope of a linear task): the second attempt then minimises E|e₁|², the
Bayes step under the slope's uncertainty, t* = E[r]/E[r²] for r = J/J_mean (J_mean the
belief's mean slope; 1/(1 + s²) for a relative spread s: shorter than the mean slope's step),
on the root when the model declares its J exactly (s = 0); and the third attempt is on the root
for any J (two exact readings pin a and B). Measured on the throw (σ = 1 cm, the paper
scenario; analysis.three_throws), the plan goes a little beyond the belief's root (t = 1.15
to 1.55 for first readings of +27 to +31 cm; the cost is flat there): the family's mean slope,
0.41 Ĵ, already puts the second throw near the root. The last rule is "planned" when t ≠ 1 was chosen.

``carry_to`` keeps the belief for a new Ŝ or p_d (its offset uncertain again, its slope
kept): the new learner's first command is the carried belief's root. An aim the model cannot
reach raises ValueError, as Ŝ⁻¹ does. The learner API is `systems.learners.protocols.Learner`'s.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from systems.learners.protocols import DeclaresJBelief, TaskModel
from systems.learners.vectors import as_vector, check_finite, condition_number

__all__ = ["PlannedLearner", "j_belief", "DEFAULT_RELATIVE_SPREAD", "PLAN_STEPS"]

DEFAULT_RELATIVE_SPREAD = 1.0  # a model that declares nothing: a slope wrong by about 100 %
SIGMA_FLOOR = 1e-6  # the reading's standard deviation when the camera is exact [units of p]
PLAN_STEPS = np.round(np.arange(-0.5, 4.0 + 1e-9, 0.05), 10)  # t of c̄ + t (c_N − c̄)
PLAN_SAMPLES = 1024  # draws of the belief and the reading's noise in the look-ahead
PLAN_SEED = 0  # the look-ahead's generator: the same draws every time
NEWTON_ITERATIONS = 30
NEWTON_TOLERANCE = 1e-12  # on the belief's residual [units of p]


def j_belief(model: TaskModel, c: Any) -> tuple[np.ndarray, np.ndarray]:
    """(mean, std), m×m each, of the true J about c: the model's own ``J_belief(c)`` where it
    declares one (`DeclaresJBelief`), else the generic default, mean Ĵ(c) and every entry of
    row i uncertain by DEFAULT_RELATIVE_SPREAD × max_j |Ĵ_ij(c)|. ValueError for a
    declaration that is not finite and m×m (its std ≥ 0)."""
    J = np.atleast_2d(np.asarray(model.J_hat(c), dtype=float))
    if isinstance(model, DeclaresJBelief):
        mean, std = (np.atleast_2d(np.asarray(x, dtype=float)) for x in model.J_belief(c))
        if (mean.shape != J.shape or std.shape != J.shape or not np.all(np.isfinite(mean))
                or not np.all(np.isfinite(std)) or np.any(std < 0)):
            raise ValueError(f"the model's J_belief must be finite {J.shape} arrays (std ≥ 0), "
                             f"got {mean}, {std}")
        return mean, std
    row = DEFAULT_RELATIVE_SPREAD * np.max(np.abs(J), axis=1, keepdims=True)
    return J, np.repeat(row, J.shape[1], axis=1)


def _sqrtm(P: np.ndarray) -> np.ndarray:
    """A square root L of each PSD matrix in P (… × k × k), L Lᵀ = P."""
    w, V = np.linalg.eigh(0.5 * (P + np.swapaxes(P, -1, -2)))
    return V * np.sqrt(np.clip(w, 0.0, None))[..., None, :]


class PlannedLearner:
    """A Gaussian belief on Ŝ's correction, each command chosen for the attempt after it
    (module docstring)."""

    name = "planned"

    def __init__(self, model: TaskModel, p_d: Any, *, sigma: float = 0.0,
                 offset_std: float = 1.0, drift: float = 0.5, plan_weight: float = 0.003,
                 plan: bool = True, min_slope_fraction: float = 0.1,
                 max_condition: float = 1e8, c_0: Any = None) -> None:
        self.model = model
        self.p_d = as_vector(p_d)
        self.m = self.p_d.size
        for name, value in (("sigma", sigma), ("drift", drift), ("plan_weight", plan_weight)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
        if not (np.isfinite(offset_std) and offset_std > 0):
            raise ValueError(f"offset_std must be positive, got {offset_std!r}")
        self.sigma, self.offset_std, self.drift = float(sigma), float(offset_std), float(drift)
        self.plan_weight, self.plan = float(plan_weight), bool(plan)
        self.min_slope_fraction, self.max_condition = float(min_slope_fraction), float(max_condition)
        self.c_0 = None if c_0 is None else as_vector(c_0)
        self.c_bar: Optional[np.ndarray] = None
        self.theta: Optional[np.ndarray] = None  # m × (1 + m): row i = [a_i, B_i1 … B_im]
        self.P: Optional[np.ndarray] = None  # m × (1 + m) × (1 + m), row i's covariance
        self.readings = 0
        self.fallbacks = 0
        self.last_plan: Optional[dict] = None  # the last look-ahead: t, cost(t)
        self._carried: Optional[tuple] = None
        self._cached: Optional[tuple[np.ndarray, str]] = None
        rng = np.random.default_rng(PLAN_SEED)
        self._z = rng.standard_normal((PLAN_SAMPLES, self.m, 1 + self.m))
        self._nu = rng.standard_normal((PLAN_SAMPLES, self.m))
        self.last_rule = "model"
        self.last_clipped = False
        self.delta = None

    # -- the belief ---------------------------------------------------------------------
    @property
    def _R(self) -> float:
        return max(self.sigma, SIGMA_FLOOR) ** 2

    def prior(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(θ, P) of the prior at c: a ~ N(0, offset_std²), B_ij ~ N(mean_ij − Ĵ_ij(c),
        std_ij²) with (mean, std) = `j_belief` (the model's declaration, or the default)."""
        mean, spread = j_belief(self.model, c)
        self._spread = spread
        theta = np.zeros((self.m, 1 + self.m))
        theta[:, 1:] = mean - np.atleast_2d(self.model.J_hat(c))
        P = np.zeros((self.m, 1 + self.m, 1 + self.m))
        for i in range(self.m):
            P[i] = np.diag([self.offset_std ** 2, *(spread[i] ** 2)])
        return theta, P

    @staticmethod
    def _moved(theta: np.ndarray, P: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The same belief about c̄ + x: a' = a + B x, B' = B (θ' = θ Tᵀ, P' = T P Tᵀ)."""
        T = np.eye(1 + x.size)
        T[0, 1:] = x
        return theta @ T.T, T @ P @ T.T

    def _at(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The belief about c̄ moved to c, its offset's variance grown by the drift."""
        theta, P = self._moved(self.theta, self.P, c - self.c_bar)
        P[:, 0, 0] += (self.drift * self.sigma) ** 2
        return theta, P

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        if self.theta is None:
            raise ValueError("call first_command() before observe()")
        theta, P = self._at(c) if self.readings else self._moved(self.theta, self.P, c - self.c_bar)
        r = e + self.p_d - as_vector(self.model.S_hat(c))  # what Ŝ missed at c: a' (x = 0)
        k = P[:, :, 0] / (P[:, 0, 0] + self._R)[:, None]  # Kalman gain of each row
        theta = theta + k * (r - theta[:, 0])[:, None]
        P = P - k[:, :, None] * P[:, None, 0, :]
        self.theta, self.P = theta, 0.5 * (P + np.swapaxes(P, -1, -2))
        self.c_bar = c.copy()
        self.readings += 1
        self._cached = None

    def predict(self, c: Any) -> np.ndarray:
        """The belief's mean error at c, Ŝ(c) − p_d + a + B (c − c̄)."""
        c = as_vector(c)
        return (as_vector(self.model.S_hat(c)) - self.p_d + self.theta[:, 0]
                + self.theta[:, 1:] @ (c - self.c_bar))

    # -- the learner API ----------------------------------------------------------------
    def first_command(self) -> np.ndarray:
        self.last_rule, self.last_clipped, self._cached, self.last_plan = "model", False, None, None
        if self._carried is not None:
            self.theta, self.P, self.c_bar, self.readings, self._spread = (
                x.copy() if hasattr(x, "copy") else x for x in self._carried)
            c, rule = self._root()
            self.last_rule = "carried" if rule == "newton" else rule
            return c
        c0 = as_vector(self.model.S_hat_inv(self.p_d)) if self.c_0 is None else self.c_0.copy()
        self.c_bar = c0.copy()
        self.theta, self.P = self.prior(c0)
        self.readings, self.fallbacks = 0, 0
        return c0

    def next_command(self) -> np.ndarray:
        if self.readings == 0:
            raise ValueError("the planned learner has no reading yet")
        if self._cached is None:
            self._cached = self._propose()
        c, self.last_rule = self._cached
        self.last_clipped = False
        return c.copy()

    def carry_to(self, model: TaskModel, p_d: Any) -> "PlannedLearner":
        """This learner for a related task (another Ŝ, another p_d), carrying its belief: the
        slope correction B and its covariance are kept, the offset a is uncertain again (its
        prior variance added back), and the first command is the carried belief's root."""
        if self.theta is None or self.readings == 0:
            raise ValueError("nothing to carry: the learner has observed nothing")
        new = PlannedLearner(model, p_d, sigma=self.sigma, offset_std=self.offset_std,
                             drift=self.drift, plan_weight=self.plan_weight, plan=self.plan,
                             min_slope_fraction=self.min_slope_fraction,
                             max_condition=self.max_condition)
        if new.p_d.shape != self.p_d.shape:
            raise ValueError(f"p_d must keep its shape {self.p_d.shape}")
        P = self.P.copy()
        P[:, 0, 0] += self.offset_std ** 2
        new._carried = (self.theta.copy(), P, self.c_bar.copy(), self.readings, self._spread)
        return new

    # -- the rule -----------------------------------------------------------------------
    def _trusted(self, J: np.ndarray, G: np.ndarray) -> bool:
        """Whether a slope G is one the rule trusts at a point whose Ĵ is J: its condition
        number at most ``max_condition`` and every eigenvalue of Ĵ⁻¹G with a real part of at
        least ``min_slope_fraction`` (so a step by Ĵ's rule still moves toward the root; for
        m = 1: G of Ĵ's sign and |G| ≥ min_slope_fraction |Ĵ|)."""
        return bool(self._trusted_many(J, G[None])[0])

    def _trusted_many(self, J: np.ndarray, G: np.ndarray) -> np.ndarray:
        """`_trusted` for a stack of slopes G (N × m × m)."""
        if condition_number(J) > self.max_condition:
            return np.zeros(G.shape[0], dtype=bool)
        with np.errstate(all="ignore"):
            ratio = np.linalg.solve(J[None], G)
            ok = np.all(np.isfinite(G), axis=(1, 2)) & np.all(np.isfinite(ratio), axis=(1, 2))
            ratio = np.where(ok[:, None, None], ratio, 0.0)
            eig = np.linalg.eigvals(ratio)
            cond = np.linalg.cond(np.where(ok[:, None, None], G, np.eye(self.m)))
        return (ok & np.all(eig.real >= self.min_slope_fraction, axis=1)
                & (cond <= self.max_condition))

    def _root(self) -> tuple[np.ndarray, str]:
        """c_N: the belief's mean model solved for p_d by Newton from c̄ ("newton"), or the
        fixed-model step for the belief's miss where its slope is not trusted ("fallback")."""
        B = self.theta[:, 1:]
        c = self.c_bar.copy()
        for _ in range(NEWTON_ITERATIONS):
            residual = self._residual(c)
            if float(np.max(np.abs(residual))) <= NEWTON_TOLERANCE:
                break
            J = np.atleast_2d(self.model.J_hat(c))
            if not self._trusted(J, J + B):
                self.fallbacks += 1
                J_bar = np.atleast_2d(self.model.J_hat(self.c_bar))
                c = self.c_bar - np.linalg.solve(J_bar, self._residual(self.c_bar))
                self._residual(c)
                return c, "fallback"
            c = c - np.linalg.solve(J + B, residual)
        self._residual(c)
        return c, "newton"

    def _residual(self, c: np.ndarray) -> np.ndarray:
        """The belief's mean error at a Newton iterate; ValueError where the model refuses c
        (Ŝ raises outside its commands) or c is not finite: the aim is out of reach."""
        if np.all(np.isfinite(c)):
            try:
                return self.predict(c)
            except ValueError as exc:
                reason = f": {exc}"
        else:
            reason = ""
        raise ValueError(f"the planned learner cannot reach p_d = {self.p_d} "
                         f"(Newton left the commands at {c}{reason})")

    def _propose(self) -> tuple[np.ndarray, str]:
        c_N, rule = self._root()
        if (not self.plan or self.readings != 1 or rule != "newton"
                or np.allclose(c_N, self.c_bar, rtol=0, atol=0)):
            self.last_plan = None
            return c_N, rule
        candidates, costs = [], []
        for t in PLAN_STEPS:
            c = self.c_bar + t * (c_N - self.c_bar)
            try:
                e_model = as_vector(self.model.S_hat(c)) - self.p_d
                J = np.atleast_2d(self.model.J_hat(c))
            except ValueError:  # a command the model refuses is no candidate
                continue
            if not np.all(np.isfinite(e_model)) or not np.all(np.isfinite(J)):
                continue
            candidates.append((float(t), c))
            costs.append(self.plan_cost(c, e_model, J))
        if not candidates:
            return c_N, rule
        best = int(np.argmin(costs))
        t, c = candidates[best]
        self.last_plan = dict(t=[x for x, _ in candidates], cost=[float(v) for v in costs],
                              chosen=t)
        return (c_N, "newton") if t == 1.0 else (c, "planned")

    def plan_cost(self, c: np.ndarray, e_model: np.ndarray, J: np.ndarray) -> float:
        """cost = E|e_{n+2}|² + λ E|e_{n+1}|² of the next attempt at c (module docstring):
        e_model = Ŝ(c) − p_d and J = Ĵ(c) given, the expectation over the fixed sample."""
        theta, P = self._at(c)  # the belief about c, a = the correction there
        samples = theta + np.einsum("ijk,nik->nij", _sqrtm(P), self._z)  # (N, m, 1 + m)
        a_true, B_true = samples[:, :, 0], samples[:, :, 1:]
        e_next = e_model + a_true  # the true error of the attempt at c
        reading = a_true + np.sqrt(self._R) * self._nu
        k = P[:, :, 0] / (P[:, 0, 0] + self._R)[:, None]  # (m, 1 + m)
        post = theta + k[None] * (reading - theta[:, 0])[:, :, None]  # posterior means
        a_post, B_post = post[:, :, 0], post[:, :, 1:]
        G = J[None] + B_post
        G = np.where(self._trusted_many(J, G)[:, None, None], G, J[None])  # the rule's guard
        step = -np.linalg.solve(G, (e_model + a_post)[:, :, None])[:, :, 0]  # to the root
        e_after = e_model + a_true + np.einsum("nij,nj->ni", J[None] + B_true, step)
        weight = self._plausible(J, B_true)
        return float(np.average(np.sum(e_after ** 2, axis=1), weights=weight)
                     + self.plan_weight * np.average(np.sum(e_next ** 2, axis=1), weights=weight))

    def _plausible(self, J: np.ndarray, B_true: np.ndarray) -> np.ndarray:
        """The draws the look-ahead keeps (1) and drops (0): a true slope Ĵ + B that the rule
        itself trusts (`_trusted`: for m = 1, of Ĵ's sign and at least ``min_slope_fraction``
        |Ĵ|); the Gaussian belief's tail beyond it is a task the rule could not learn. All
        draws if none is kept."""
        keep = self._trusted_many(J, J[None] + B_true)
        return keep.astype(float) if np.any(keep) else np.ones(B_true.shape[0])
