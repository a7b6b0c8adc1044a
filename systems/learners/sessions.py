"""A learning session: a learner and a task's S(c), attempt by attempt, until a stop rule fires.

* `run_session` -- attempts until a stop rule fires, keeping a history of `AttemptRecord`s
  (a `SessionResult`).
* `StopRule` -- when a session declares success, from the camera's readings only:
  "first" (the first reading within tolerance: the memo's), "consecutive" (k readings in a
  row within tolerance), "filtered" (a filtered estimate of the miss at the last command,
  widened by z times its standard deviation, within tolerance: the default,
  `DEFAULT_STOP_RULE`, at the noise σ the caller gives; σ = 0 makes it "first") or "never"
  (a task that runs its whole budget). `first_declared` replays a recorded session under a rule.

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
"""

from __future__ import annotations

import dataclasses
import math
from numbers import Integral, Real
from typing import Any, Callable, Optional, Sequence

import numpy as np

from systems.learners.protocols import AttemptObserver, ContextObserver, Learner, Outcome, as_outcome
from systems.learners.vectors import as_list, as_vector, error_norm

__all__ = ["DEFAULT_STOP_RULE", "DEFAULT_STALL_WINDOW", "AttemptRecord", "SessionResult",
           "run_session", "check_session_options", "StopRule", "STOP_RULES", "stop_rule_of",
           "declares_success", "first_declared"]


@dataclasses.dataclass(frozen=True)
class AttemptRecord:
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
        return {"n": self.n, "c": as_list(self.c), "p": as_list(self.p), "e": as_list(self.e),
                "delta": as_list(self.delta), "status": self.status, "rule": self.rule,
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
    history: list[AttemptRecord]
    message: str = ""

    @property
    def converged(self) -> bool:
        return self.converged_at is not None

    @property
    def errors(self) -> list[Optional[np.ndarray]]:
        return [r.e for r in self.history]

    def to_dict(self) -> dict[str, Any]:
        return {"method": self.method, "tolerance": float(self.tolerance),
                "p_d": as_list(self.p_d), "converged_at": self.converged_at,
                "stop_reason": self.stop_reason, "message": self.message,
                "history": [r.to_dict() for r in self.history]}


STOP_RULES = ("first", "consecutive", "filtered", "never")
# The library's defaults (run_session's, and diagrams.learn.learn's, which gives "filtered" the
# task's noise σ). "filtered" declares success only when the readings near the last command
# put the miss within tolerance by 1.645 σ/√k; at σ = 0 it is "first". Measured on the default
# scenario (σ = 1 cm, 20 seeds, 12 throws): of the declared successes of fixed, refined and
# local learning, "first" made 7, 2 and 1 in 20 false (a true miss beyond ±2 cm), "filtered"
# 1, 0 and 1; over 200 sessions each (analysis.stop_rule_rate, seeds from 100000) "filtered"
# declared falsely 5.2 %, 0 % and 3.0 % of its declarations (z = 1.645: one-sided 5 % a
# declaration; the first crossing of the bound can exceed it). A stall window of 3 stops the 0.40 m model's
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
    or None (`DEFAULT_STOP_RULE` with ``defaults``); ValueError naming ``stop_rule`` for
    anything else."""
    if rule is None:
        return StopRule(DEFAULT_STOP_RULE, **defaults)
    if isinstance(rule, StopRule):
        return rule
    if isinstance(rule, str) and rule in STOP_RULES:
        return StopRule(rule, **defaults)
    raise ValueError(f"stop_rule must be a StopRule or one of {list(STOP_RULES)}, got {rule!r}")


def _integer(name: str, value: Any, low: int) -> None:
    """ValueError naming the argument unless value is an integer ≥ low (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < low:
        kind = "a positive integer" if low == 1 else f"an integer ≥ {low}"
        raise ValueError(f"{name} must be {kind}, got {value!r}")


def _number(name: str, value: Any, *, low: float, above: bool = False,
            high: Optional[float] = None) -> None:
    """ValueError naming the argument unless value is a finite real number ≥ low (> low with
    ``above``) and ≤ high (not a bool)."""
    ok = (not isinstance(value, bool) and isinstance(value, Real) and math.isfinite(value)
          and (value > low if above else value >= low) and (high is None or value <= high))
    if not ok:
        bounds = f"{'>' if above else '≥'} {low:g}" + ("" if high is None else f" and ≤ {high:g}")
        raise ValueError(f"{name} must be a finite number {bounds}, got {value!r}")


def check_session_options(*, max_attempts: Any, tolerance: Any, stall_window: Any = 0,
                          divergence_window: Any = 0, stop_rule: Any = None,
                          below_zero: bool = False) -> None:
    """ValueError naming the first bad one of a session's arguments (as diagrams.learn.learn
    takes them): ``max_attempts`` a positive integer, ``tolerance`` a finite number ≥ 0 (0:
    only an exact reading succeeds, so a session records its whole budget; with
    ``below_zero``, as run_session takes it, any finite number: below 0 no reading is within
    it), ``stall_window`` and ``divergence_window`` integers ≥ 0 (0: the rule is off),
    ``stop_rule`` a StopRule, one of STOP_RULES or None. Bools are not numbers here."""
    _integer("max_attempts", max_attempts, 1)
    _number("tolerance", tolerance, low=-math.inf if below_zero else 0.0)
    _integer("stall_window", stall_window, 0)
    _integer("divergence_window", divergence_window, 0)
    if not (stop_rule is None or isinstance(stop_rule, StopRule)
            or (isinstance(stop_rule, str) and stop_rule in STOP_RULES)):
        stop_rule_of(stop_rule)  # its ValueError names stop_rule


def declares_success(rule: StopRule, history: Sequence[AttemptRecord], tolerance: float,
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


def first_declared(rule: Any, history: Sequence[AttemptRecord], tolerance: float,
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
                max_attempts: int = 20, on_attempt: Optional[Callable[[AttemptRecord], None]] = None,
                divergence_window: int = 3, max_failures: int = 3,
                retreat_fraction: float = 0.5, stop_rule: Any = DEFAULT_STOP_RULE,
                sigma: float = 0.0, stall_window: int = DEFAULT_STALL_WINDOW,
                stall_factor: float = 0.8, stall_floor: float = 2.0,
                context: Any = None) -> SessionResult:
    """Throw c_0, c_1, ... with S until the stop rule declares success or another rule fires.

    S(c) gets a 1-D command array and returns p or an object with `p` and `status`
    (see `as_outcome`). `on_attempt(record)` is called right after each attempt.
    A bad argument is a ValueError naming it, before any attempt (`check_session_options`,
    ``tolerance`` any finite number: below 0 no reading is within it; also ``max_failures``
    a positive integer, ``retreat_fraction`` in (0, 1], ``sigma`` and ``stall_floor`` finite
    ≥ 0, ``stall_factor`` finite > 0). A command that is not finite (the model's Ŝ⁻¹ gave
    NaN or inf) is the model's error: a ValueError saying so, and no attempt is made with it.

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
      "budget"          max_attempts attempts were made.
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
    check_session_options(max_attempts=max_attempts, tolerance=tolerance,
                          stall_window=stall_window, divergence_window=divergence_window,
                          stop_rule=stop_rule, below_zero=True)
    _integer("max_failures", max_failures, 1)
    _number("retreat_fraction", retreat_fraction, low=0.0, above=True, high=1.0)
    _number("sigma", sigma, low=0.0)
    _number("stall_factor", stall_factor, low=0.0, above=True)
    _number("stall_floor", stall_floor, low=0.0)
    p_d = as_vector(learner.p_d)
    rule_ = stop_rule_of(stop_rule, sigma=sigma)
    history: list[AttemptRecord] = []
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

    for n in range(max_attempts):
        if not np.all(np.isfinite(c)):  # never an attempt with it: the task is not to blame
            raise ValueError(
                f"the {learner.name} learner's model returned a non-finite command for attempt "
                f"{n} (rule {rule!r}): c = {as_list(c)}")
        result = S(c.copy())
        if observe_attempt is not None:  # e.g. the encoders' view of the release, hit or miss
            observe_attempt(c.copy(), result)
        out = as_outcome(result)
        e = None if out.p is None else out.p - p_d
        norm = None if e is None else error_norm(e)
        record = AttemptRecord(n, c, out.p, e, None if delta is None else as_vector(delta),
                             out.status, rule, norm, clipped)
        history.append(record)
        if on_attempt is not None:
            on_attempt(record)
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
                if c_next is not None and n < max_attempts - 1:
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
        if n == max_attempts - 1:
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
