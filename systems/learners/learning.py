"""Task-level learners of AI Memo 1006 (Aboaf, Atkeson & Reinkensmeyer 1987), Sec. 2.

Pure numpy, reusable on any task with m commands and m performance variables.
Names follow the paper: command c, performance p, desired performance p_d,
performance error e = p - p_d (Eq. 18), fixed-model error correction Delta (Δ),
system Jacobian J = dS/dc and model Jacobian J_hat (Ĵ = dŜ/dc). c, p, e and Delta
are 1-D float arrays of length m (m = 1 for a scalar task such as ball throwing);
J and J_hat are m×m. SI units throughout.

* `FixedModelLearner` -- Eq. 8-9: Delta_{n+1} = Delta_n - e_n, c_{n+1} = Ŝ⁻¹(p_d + Delta_{n+1}).
* `RefinedModelLearner` -- Eq. 19-21: a secant (local linear) model from the last
  m+1 measured attempts, c_{n+1} = c_n - ΔC ΔE⁻¹ e_n, with optional safeguards.
* `run_session` -- throws until a stop rule fires, keeping a history.
* `StopRule` -- when a session declares success, from the camera's readings only:
  "first" (the first reading within tolerance: the memo's), "consecutive" (k readings in a
  row within tolerance) or "filtered" (a filtered estimate of the miss at the last command,
  widened by z times its standard deviation, within tolerance: the default,
  `DEFAULT_STOP_RULE`, at the noise σ the caller gives; σ = 0 makes it "first").

Honest stopping. The robot sees only the camera, so every stop rule here is a function of
the readings (and of the learner's own state, itself built from readings); none looks at
the true hit height. With camera noise σ the first reading within tolerance is often
luck: a throw whose true miss is t reads t + σν. The "filtered" rule estimates the miss at
the last command c_n from the last readings that lie near it, each moved to c_n along
the model slope, ê_n = mean_i (e_i + Ĵ(c_n)(c_n − c_i)) over k readings, with standard
deviation σ/√k, and stops when |ê_n| + z σ/√k ≤ tolerance (z = 1.645: a one-sided 95 %
bound); with ``use_learner`` a learner with its own estimate (``miss_estimate(c) -> (mean,
std)``, e.g. `systems.learners.filtering.KalmanLearner`) is asked instead. With σ = 0 it is the
"first" rule.
"not_converging" (``stall_window`` > 0): the error norm has not improved on the best
one before the last ``stall_window`` readings by the factor ``stall_factor`` and all of
them exceed ``stall_floor`` tolerances -- an oscillation bounded by S's curvature, or a
stall, which the "diverged" rule (monotone growth) never sees.

Learner API (the protocol `Learner`; its optional parts `AttemptObserver`, `ContextObserver`,
`MissEstimator`, `CarriesTo`): ``first_command()`` gives c_0; ``observe(c, e)`` feeds one measured
attempt (finite arrays only); ``next_command()`` proposes the next command (it may
be called repeatedly without changing state; it raises ValueError when the model
cannot reach the aim). After each proposal ``last_rule`` says which rule produced
it ("model", "fixed", "secant", "bracket", "fallback"), ``last_clipped`` whether
``max_step`` shortened it, and ``delta`` gives the fixed-model correction Delta
behind it (None when the command did not come from the fixed-model rule).
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any, Callable, Optional, Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = [
    "Task", "TaskModel", "Learner", "AttemptObserver", "ContextObserver", "MissEstimator",
    "CarriesTo", "as_vector", "check_finite", "condition_number",
    "DEFAULT_STOP_RULE", "DEFAULT_STALL_WINDOW", "LinearModel", "ScalarModel", "Outcome", "as_outcome",
    "FixedModelLearner", "RefinedModelLearner", "ThrowRecord", "SessionResult",
    "run_session", "StopRule", "STOP_RULES", "stop_rule_of", "declares_success",
    "first_declared", "fixed_model_eigenvalues", "error_ratios", "error_norm",
]


def as_vector(x: Any) -> np.ndarray:
    """A copy of x (a number, a sequence or an array) as a 1-D float array: how every learner
    and model here takes its c, p and e."""
    return np.array(x, dtype=float).reshape(-1)


def error_norm(e: np.ndarray) -> float:
    """The size of an error used for stopping: the max-abs (infinity) norm."""
    return float(np.max(np.abs(e)))


# ---------------------------------------------------------------------------
# The model Ŝ
# ---------------------------------------------------------------------------
class TaskModel(Protocol):
    """The learner's model Ŝ of the task (c and p are 1-D arrays of length m)."""

    def S_hat(self, c: np.ndarray) -> np.ndarray:
        """Forward model, p = Ŝ(c)."""
        ...

    def S_hat_inv(self, p: np.ndarray) -> np.ndarray:
        """Inverse model, c = Ŝ⁻¹(p); may raise ValueError if p is unreachable."""
        ...

    def J_hat(self, c: np.ndarray) -> np.ndarray:
        """m×m model Jacobian dp/dc at c."""
        ...


class Task(Protocol):
    """What a learning session drives: a robot doing one task, attempt by attempt.

    The learners, ``diagrams.learn.learn``, the batch API and the programs see only this;
    which robot, diagram or simulation path stands behind it is the task's business.
    ``model`` is the Ŝ the robot believes in; it may be *contextual* (it then has
    ``set_context(s)`` and means Ŝ(c; s)), for a task whose every attempt starts from a
    different measured state (juggling: the incoming ball). ``sigma`` is the measurement
    noise the stop rules and the filtering learners assume, in p's units.
    """

    m: int
    model: TaskModel
    p_d: np.ndarray
    sigma: float

    def begin(self, *, seed: int) -> Optional[np.ndarray]:
        """Starts a session; returns the first attempt's context, or None if it has none."""
        ...

    def attempt(self, c: np.ndarray, *, seed: int) -> Any:
        """One attempt with command c: a result with ``p`` (None if nothing was measured) and
        ``status``, optionally ``p_limit``, ``context`` (the next attempt's) and ``final``
        (the task cannot go on), and ``to_json()``."""
        ...


@runtime_checkable
class Learner(Protocol):
    """What every learner provides, and all that `run_session` and ``diagrams.learn.learn``
    ask of one (the learners of this module, `systems.learners.filtering`, `systems.learners.local_model` and
    `systems.learners.modular` satisfy it; ``isinstance(x, Learner)`` checks that the names exist).

    ``name`` is how sessions and logs name it; ``model`` the Ŝ it starts from (the session's
    "bound" step after a first miss and the "filtered" stop rule use its Ŝ, Ŝ⁻¹ and Ĵ);
    ``p_d`` the desired performance (length m). After each proposal ``last_rule`` names the
    rule that made it ("model", "fixed", "secant", "bracket", "fallback", "kalman", ...),
    ``last_clipped`` says whether a step limit shortened it, and ``delta`` is the fixed-model
    correction Delta behind it (None when the command did not come from that rule).

    The optional parts are protocols of their own, each a single method a learner may have:
    `AttemptObserver` (``observe_attempt``), `ContextObserver` (``observe_context``),
    `MissEstimator` (``miss_estimate``) and `CarriesTo` (``carry_to``).
    """

    name: str
    model: TaskModel
    p_d: np.ndarray
    last_rule: str
    last_clipped: bool
    delta: Optional[np.ndarray]

    def first_command(self) -> np.ndarray:
        """c_0, the session's first command; restarts the learner's proposals."""
        ...

    def observe(self, c: Any, e: Any) -> None:
        """One measured attempt: command c and its error e = p − p_d (finite arrays only;
        ValueError otherwise)."""
        ...

    def next_command(self) -> np.ndarray:
        """The next command from what was observed; calling it again without a new
        observation gives the same command. ValueError when the model cannot reach the aim."""
        ...


@runtime_checkable
class AttemptObserver(Protocol):
    """A learner that reads more of an attempt than its error: `run_session` gives it each
    attempt's full result (what S returned), measured or not, right after the attempt and
    before the session judges it. The learner picks what it knows how to read (the modular
    learner: a throw's release as the arm's encoders saw it) and ignores the rest, so the
    session never knows the task's field names."""

    def observe_attempt(self, c: np.ndarray, result: Any) -> None:
        ...


@runtime_checkable
class ContextObserver(Protocol):
    """A learner that uses the context (see `Task`): `run_session` gives it the current
    context before each command is asked for."""

    def observe_context(self, s: np.ndarray) -> None:
        ...


@runtime_checkable
class MissEstimator(Protocol):
    """A learner with its own estimate of the true miss at a command, ``(mean, std)`` arrays
    of length m: the "filtered" stop rule with ``use_learner`` asks it."""

    def miss_estimate(self, c: Any) -> tuple[np.ndarray, np.ndarray]:
        ...


@runtime_checkable
class CarriesTo(Protocol):
    """A learner that carries what it learned to a related task (another Ŝ, another p_d): a new
    learner of the same kind (``analysis.transfer``)."""

    def carry_to(self, model: TaskModel, p_d: Any) -> Learner:
        ...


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


# ---------------------------------------------------------------------------
# What the system S returns
# ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Outcome:
    """One attempt: performance p (None if nothing was measured) and a status word.

    A failed attempt may still bound p (a ball seen passing above or below the plate):
    ``limit`` and ``sign`` (arrays of length m) say p_i ≥ limit_i where sign_i = +1 and
    p_i ≤ limit_i where sign_i = −1 (sign 0 or a NaN limit: nothing known).
    ``context`` is the measured state the next attempt starts from (None: the task has none),
    and ``final`` says the task cannot go on (the juggle's ball has left the paddle).
    """

    p: Optional[np.ndarray]
    status: str = "ok"
    limit: Optional[np.ndarray] = None
    sign: Optional[np.ndarray] = None
    context: Optional[np.ndarray] = None
    final: bool = False

    @property
    def bounded(self) -> bool:
        """Whether a failed attempt bounds p in some component."""
        return (self.p is None and self.limit is not None
                and bool(np.any((self.sign != 0) & np.isfinite(self.limit))))

    @property
    def measured(self) -> bool:
        return self.p is not None


def as_outcome(result: Any) -> Outcome:
    """Normalise what S returned: a plain array/number p, or an object with `p` and `status`
    (and optionally ``p_limit``, a (limit, sign) pair or None, for a failed attempt that
    bounds p; ``context`` and ``final``, see `Outcome`).

    A p that is None or not all finite becomes Outcome(None, status); a non-finite p
    from an "ok" result gets the status "invalid_measurement".
    """
    limit = sign = context = None
    final = False
    if isinstance(result, Outcome):
        return result
    if hasattr(result, "p") and hasattr(result, "status"):
        p, status = result.p, str(result.status)
        bound = getattr(result, "p_limit", None)
        if bound is not None:
            limit, sign = as_vector(bound[0]), as_vector(bound[1])
        context = getattr(result, "context", None)
        context = None if context is None else as_vector(context)
        final = bool(getattr(result, "final", False))
    else:
        p, status = result, "ok"
    if p is None:
        return Outcome(None, status, limit, sign, context, final)
    p = as_vector(p)
    if p.size == 0 or not np.all(np.isfinite(p)):
        return Outcome(None, "invalid_measurement" if status in ("ok", "hit") else status,
                       context=context, final=final)
    return Outcome(p, status, context=context, final=final)


# ---------------------------------------------------------------------------
# Learners
# ---------------------------------------------------------------------------
def check_finite(c: np.ndarray, e: np.ndarray) -> None:
    """ValueError unless the command c and the error e are all finite: what every learner's
    ``observe`` checks first (a failed attempt is never observed)."""
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(e))):
        raise ValueError(f"learners only take finite data, got c={c}, e={e}")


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


def condition_number(M: np.ndarray) -> float:
    """The 2-norm condition number of M (largest over smallest singular value); inf when M is
    singular or not finite. The learners' guard before they trust a fitted slope."""
    s = np.linalg.svd(M, compute_uv=False)
    if not np.all(np.isfinite(s)) or s[-1] == 0.0:
        return float("inf")
    return float(s[0] / s[-1])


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


# ---------------------------------------------------------------------------
# A learning session
# ---------------------------------------------------------------------------
def _plain(x: Optional[np.ndarray]) -> Optional[list[float]]:
    return None if x is None else [float(v) for v in np.asarray(x).reshape(-1)]


@dataclasses.dataclass(frozen=True)
class ThrowRecord:
    """One attempt. n is 0-based; p, e, error_norm are None for a failed attempt."""

    n: int
    c: np.ndarray
    p: Optional[np.ndarray]
    e: Optional[np.ndarray]
    delta: Optional[np.ndarray]  # fixed-model Delta behind c, else None
    status: str
    rule: str  # "model", "fixed", "secant", "bracket", "fallback", "retreat", "bound", ...
    error_norm: Optional[float]  # max |e_i|
    clipped: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n, "c": _plain(self.c), "p": _plain(self.p), "e": _plain(self.e),
                "delta": _plain(self.delta), "status": self.status, "rule": self.rule,
                "error_norm": None if self.error_norm is None else float(self.error_norm),
                "clipped": bool(self.clipped)}


@dataclasses.dataclass
class SessionResult:
    method: str
    tolerance: float
    p_d: np.ndarray
    converged_at: Optional[int]  # n of the throw at which the stop rule declared success
    # "converged", "budget", "diverged", "not_converging", "failed_attempts", "unreachable"
    stop_reason: str
    history: list[ThrowRecord]
    message: str = ""

    @property
    def converged(self) -> bool:
        return self.converged_at is not None

    @property
    def errors(self) -> list[Optional[np.ndarray]]:
        return [r.e for r in self.history]

    def to_dict(self) -> dict[str, Any]:
        return {"method": self.method, "tolerance": float(self.tolerance),
                "p_d": _plain(self.p_d), "converged_at": self.converged_at,
                "stop_reason": self.stop_reason, "message": self.message,
                "history": [r.to_dict() for r in self.history]}


STOP_RULES = ("first", "consecutive", "filtered", "never")
# The library's defaults (run_session's, and diagrams.learn.learn's, which gives "filtered" the
# task's noise σ). "filtered" declares success only when the readings near the last command
# put the miss within tolerance by 1.645 σ/√k; at σ = 0 it is "first". Measured on the default
# scenario (σ = 1 cm, 20 seeds, 12 throws): of the declared successes of fixed, refined and
# local learning, "first" made 7, 2 and 1 in 20 false (a true miss beyond ±2 cm), "filtered"
# 1, 0 and 1; see README ("Bad input"). A stall window of 3 stops the 0.40 m model's
# oscillating fixed-model session (±7 cm) at its 8th throw, as the program does.
DEFAULT_STOP_RULE = "filtered"
DEFAULT_STALL_WINDOW = 3


@dataclasses.dataclass(frozen=True)
class StopRule:
    """When a session declares success, from readings only (see the module docstring).

    kind "never": no success is ever declared (a task such as juggling runs its budget, and
    the count of attempts is the result). "first": the newest reading within tolerance.
    "consecutive": the last ``count`` measured readings all within tolerance (a failed
    attempt in between breaks the run).
    "filtered": |ê_n| + z·std ≤ tolerance, ê_n and std from the last (up to ``window``)
    readings whose commands are near c_n (|Ĵ(c_n)(c_n − c_i)| ≤ tolerance), moved to c_n
    along Ĵ, with std = sigma/√k -- or, with ``use_learner``, from the learner's own
    ``miss_estimate(c_n)`` if it has one (the Kalman learner's; it trusts Ĵ, so it is
    overconfident when Ĵ ≠ J); ``sigma`` is the camera noise the robot assumes [m] (0: the last reading
    only, i.e. the "first" rule).
    """

    kind: str = "first"
    count: int = 2
    sigma: float = 0.0
    z: float = 1.645
    window: int = 6
    use_learner: bool = False

    def __post_init__(self) -> None:
        if self.kind not in STOP_RULES:
            raise ValueError(f"unknown stop rule {self.kind!r}; use one of {list(STOP_RULES)}")
        if self.count < 1 or self.window < 1 or self.sigma < 0 or self.z < 0:
            raise ValueError(f"bad stop rule parameters {self}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def stop_rule_of(rule: Any, **defaults: Any) -> StopRule:
    """A StopRule from a StopRule (kept as it is), a kind name (with ``defaults``, e.g. sigma)
    or None (`DEFAULT_STOP_RULE` with ``defaults``)."""
    if rule is None:
        return StopRule(DEFAULT_STOP_RULE, **defaults)
    if isinstance(rule, StopRule):
        return rule
    if isinstance(rule, str):
        return StopRule(rule, **defaults)
    raise TypeError(f"a stop rule is a StopRule or one of {list(STOP_RULES)}, not {rule!r}")


def declares_success(rule: StopRule, history: Sequence[ThrowRecord], tolerance: float,
                     learner: Any = None) -> bool:
    """Whether ``rule`` declares success right after the last throw of ``history``.

    Uses only readings (the records' c and e) and, for "filtered", the learner's
    ``miss_estimate`` if it has one (after it has observed the last throw) or its model's
    slope Ĵ. A last throw that was not measured never declares success.
    """
    if rule.kind == "never" or not history or history[-1].e is None:
        return False
    last = history[-1]
    if rule.kind == "first" or (rule.kind == "filtered" and rule.sigma == 0 and not rule.use_learner):
        return last.error_norm <= tolerance  # σ = 0: a reading is exact, "filtered" is "first"
    if rule.kind == "consecutive":
        tail = history[-rule.count:]
        return (len(tail) == rule.count
                and all(r.e is not None and r.error_norm <= tolerance for r in tail))
    # "filtered"
    estimate = getattr(learner, "miss_estimate", None) if rule.use_learner else None
    if estimate is not None:
        mean, std = estimate(last.c)
        mean, std = as_vector(mean), as_vector(std)
    else:
        c_n = as_vector(last.c)
        model = getattr(learner, "model", None)
        J = None if model is None else np.atleast_2d(model.J_hat(c_n))
        moved = []
        for r in reversed(history):
            if len(moved) == (rule.window if rule.sigma > 0 else 1):  # σ = 0: a reading is exact
                break
            if r.e is None:
                continue
            shift = np.zeros_like(r.e) if J is None else J @ (c_n - as_vector(r.c))
            if error_norm(shift) > tolerance:
                break  # readings from far away say little about the miss at c_n
            moved.append(r.e + shift)
        mean = np.mean(moved, axis=0)
        std = np.full(mean.shape, rule.sigma / np.sqrt(len(moved)))
    return bool(np.all(np.abs(mean) + rule.z * std <= tolerance))


def first_declared(rule: Any, history: Sequence[ThrowRecord], tolerance: float,
                   make_learner: Optional[Callable[[], Any]] = None) -> Optional[int]:
    """n of the first throw of a recorded session at which ``rule`` would have declared
    success (None if at none): the session replayed, so one long session (a tiny
    tolerance) answers for every stop rule. ``make_learner()`` builds a fresh learner of
    the session (needed by "filtered"), which observes the measured throws in order."""
    rule = stop_rule_of(rule)
    learner = None if make_learner is None else make_learner()
    if learner is not None:
        learner.first_command()
    for i, r in enumerate(history):
        if learner is not None and r.e is not None:
            learner.observe(r.c, r.e)
        if declares_success(rule, history[:i + 1], tolerance, learner):
            return r.n
    return None


def _not_converging(norms: Sequence[float], window: int, factor: float, floor: float) -> bool:
    """The last `window` error norms did not improve on the best before them by `factor`,
    and all exceed `floor`."""
    if window <= 0 or len(norms) < window + 1:
        return False
    best_before, tail = min(norms[:-window]), norms[-window:]
    return min(tail) > factor * best_before and min(tail) > floor


def _diverging(norms: Sequence[float], k: int) -> bool:
    """|e| grew on each of the last k measured throws and now exceeds the first |e|."""
    if k <= 0 or len(norms) < k + 1:
        return False
    tail = norms[-k - 1:]
    return all(b > a for a, b in zip(tail, tail[1:])) and norms[-1] > norms[0]


def run_session(S: Callable[[np.ndarray], Any], learner: Learner, *, tolerance: float = 0.02,
                max_throws: int = 20, on_throw: Optional[Callable[[ThrowRecord], None]] = None,
                divergence_window: int = 3, max_failures: int = 3,
                retreat_fraction: float = 0.5, stop_rule: Any = DEFAULT_STOP_RULE,
                sigma: float = 0.0, stall_window: int = DEFAULT_STALL_WINDOW,
                stall_factor: float = 0.8, stall_floor: float = 2.0,
                context: Any = None) -> SessionResult:
    """Throw c_0, c_1, ... with S until the stop rule declares success or another rule fires.

    S(c) gets a 1-D command array and returns p or an object with `p` and `status`
    (see `as_outcome`). `on_throw(record)` is called right after each throw.

    Stop rules, checked after each throw in this order:
      "converged"       `stop_rule` declares success (a `StopRule` or its kind; default
                        "filtered" at the readings' noise ``sigma`` [units of p], which is
                        "first", max-abs error <= tolerance, at the default σ = 0: readings
                        taken as exact; tolerance default 0.02 m: half the memo's 4 cm noise
                        range). A kind given by name gets ``sigma``; a StopRule keeps its own;
      "diverged"        the error norm grew on each of the last `divergence_window`
                        measured throws and exceeds the first error (0 disables);
      "not_converging"  (`stall_window` > 0, default 3; 0: off) none of the last
                        `stall_window` error norms is below `stall_factor` times the best
                        before them, and all exceed `stall_floor` · tolerance;
      "failed_attempts" an attempt gave no measurement and no earlier one did, or
                        `max_failures` attempts in a row failed;
      "unreachable"     the learner's model raised ValueError (aim out of reach);
      "ended"           the attempt's outcome was ``final``: the task cannot go on;
      "budget"          max_throws throws were made.
    A learner with ``observe_attempt(c, result)`` (`AttemptObserver`) gets each attempt's full
    result, whatever S returned, measured or not, before the session judges it.
    ``context`` is the first attempt's context (see `Task`). Before the learner is asked for a
    command, the current context goes to ``learner.model.set_context(s)`` and to
    ``learner.observe_context(s)``, where they exist; an outcome's context becomes the current
    one. Learners and models that have neither never see it.
    After a failed attempt the next command is a retreat from it toward the last
    measured command, c_good + retreat_fraction (c_failed - c_good) (halfway by default;
    repeated failures keep halving). Failed attempts are recorded but never observed
    by the learner.

    A failed attempt that bounds p (`Outcome.limit`, e.g. a ball seen passing below the
    plate) is information. Its error is at least e_lim = limit − p_d in the sign given, so
    when nothing has been measured yet the next command is the model's step for that
    least error, c = Ŝ⁻¹(Ŝ(c) − e_lim) (rule "bound", with the learner's ``model``), instead
    of ending the session; such steps do not count toward ``max_failures`` (each moves p by
    at least the distance to the plate's edge). For m = 1 the miss also bounds the command:
    the model's slope Ĵ there says on which side of c the answer lies, and a later proposal
    on the wrong side is replaced by the midpoint between the last measured command and
    the bound (rule "bound").
    """
    p_d = as_vector(learner.p_d)
    rule_ = stop_rule_of(stop_rule, sigma=sigma)
    history: list[ThrowRecord] = []
    norms: list[float] = []

    def done(reason: str, converged_at: Optional[int] = None, message: str = "") -> SessionResult:
        return SessionResult(learner.name, tolerance, p_d, converged_at, reason, history, message)

    model = getattr(learner, "model", None)
    set_context = getattr(model, "set_context", None)
    observe_context = learner.observe_context if isinstance(learner, ContextObserver) else None
    observe_attempt = learner.observe_attempt if isinstance(learner, AttemptObserver) else None

    def give_context(s: Any) -> None:
        """The context of the attempt about to be chosen, to the model and the learner."""
        if s is None:
            return
        s = as_vector(s)
        if set_context is not None:
            set_context(s)
        if observe_context is not None:
            observe_context(s)

    def observed(n: int, c: np.ndarray, e: np.ndarray) -> Optional[SessionResult]:
        """The learner observes a measured attempt; the session's end if the model cannot go on
        ("unreachable") or the stop rule declares success, else None."""
        try:
            learner.observe(c, e)
        except ValueError as exc:
            return done("unreachable", message=str(exc))
        if declares_success(rule_, history, tolerance, learner):
            return done("converged", converged_at=n)
        return None

    def propose(ask: Callable[[], Any]):
        """The learner's command under the current context, with the rule behind it."""
        give_context(context)
        return as_vector(ask()), learner.last_rule, learner.last_clipped, learner.delta

    try:
        c, rule, clipped, delta = propose(learner.first_command)
    except ValueError as exc:
        return done("unreachable", message=str(exc))
    c_good: Optional[np.ndarray] = None
    failures = 0
    bounds: list[tuple[float, float]] = []  # m = 1: (c_miss, d), the answer is where d (c - c_miss) > 0

    def bound_step(c_miss: np.ndarray, out: Outcome) -> Optional[np.ndarray]:
        """Ŝ⁻¹(Ŝ(c) − e_lim): the model's step for the least error the miss allows."""
        if model is None:
            return None
        known = (out.sign != 0) & np.isfinite(out.limit)
        e_lim = np.where(known, np.where(known, out.limit, 0.0) - p_d, 0.0)
        return as_vector(model.S_hat_inv(as_vector(model.S_hat(c_miss)) - e_lim))

    def respect_bounds(c_next: np.ndarray) -> Optional[np.ndarray]:
        """c_next, or a replacement if it lies on the wrong side of a miss (m = 1)."""
        for c_miss, d in bounds:
            if d * (float(c_next[0]) - c_miss) <= 1e-9 * max(1.0, abs(c_miss)):  # not beyond it
                if c_good is None:
                    return None
                return np.array([c_good[0] + 0.5 * (c_miss - c_good[0])])
        return c_next

    for n in range(max_throws):
        result = S(c.copy())
        if observe_attempt is not None:  # e.g. the encoders' view of the release, hit or miss
            observe_attempt(c.copy(), result)
        out = as_outcome(result)
        e = None if out.p is None else out.p - p_d
        norm = None if e is None else error_norm(e)
        record = ThrowRecord(n, c, out.p, e, None if delta is None else as_vector(delta),
                             out.status, rule, norm, clipped)
        history.append(record)
        if on_throw is not None:
            on_throw(record)
        if out.context is not None:
            context = out.context
        if out.final:
            ended = None if e is None else observed(n, c, e)
            return ended or done("ended", message=f"the task ended at attempt {n} ({out.status})")
        if e is None and out.bounded and model is not None:
            if p_d.size == 1 and out.sign[0] != 0:
                slope = float(np.atleast_2d(model.J_hat(c))[0, 0])
                if slope != 0.0:  # p must move by −sign: c by −sign/slope
                    bounds.append((float(c[0]), -float(out.sign[0]) * np.sign(slope)))
            if c_good is None:
                give_context(context)
                try:
                    c_next = bound_step(c, out)
                except ValueError as exc:
                    return done("unreachable", message=str(exc))
                if c_next is not None and n < max_throws - 1:
                    c, rule, clipped, delta = c_next, "bound", False, None
                    continue
        if e is None:
            failures += 1
            if c_good is None:
                return done("failed_attempts", message="no attempt has produced a measurement")
            if failures >= max_failures:
                return done("failed_attempts", message=f"{failures} failed attempts in a row")
            c = c_good + retreat_fraction * (c - c_good)
            rule, clipped, delta = "retreat", False, None
            continue
        failures = 0
        c_good = c
        norms.append(norm)
        if (ended := observed(n, c, e)) is not None:
            return ended
        if _diverging(norms, divergence_window):
            return done("diverged", message=f"|e| grew for {divergence_window} throws in a row")
        if _not_converging(norms, stall_window, stall_factor, stall_floor * tolerance):
            return done("not_converging",
                        message=f"|e| did not improve by {stall_factor:g}x in {stall_window} "
                                "throws")
        if n == max_throws - 1:
            break
        try:
            c, rule, clipped, delta = propose(learner.next_command)
        except ValueError as exc:
            return done("unreachable", message=str(exc))
        if bounds:
            kept = respect_bounds(c)
            if kept is not None and not np.array_equal(kept, c):
                c, rule, clipped, delta = kept, "bound", False, None
    return done("budget")


# ---------------------------------------------------------------------------
# Analysis helpers
# ---------------------------------------------------------------------------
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
