"""The task interface of the learning layer: what a session drives and what drives it.

Names follow AI Memo 1006 (Aboaf, Atkeson & Reinkensmeyer 1987): command c, performance p,
desired performance p_d, error e = p − p_d (Eq. 18), model Ŝ with Jacobian Ĵ = dŜ/dc.

* `Task`: a robot doing one task, attempt by attempt (``begin``, ``attempt``), with its model
  `TaskModel` Ŝ, p_d and the measurement noise σ; a model may also declare how far its Ĵ may
  be wrong (`DeclaresJBelief`, optional);
* `Learner`: what every learner provides (``first_command``, ``observe``, ``next_command``,
  ``last_rule``, ``last_clipped``, ``delta``), and its optional parts `AttemptObserver`,
  `ContextObserver`, `MissEstimator`, `CarriesTo`;
* `Outcome` and `as_outcome`: what an attempt returned, normalised for a session.

Learner API: ``first_command()`` gives c_0; ``observe(c, e)`` feeds one measured attempt
(finite arrays only); ``next_command()`` proposes the next command (it may be called
repeatedly without changing state; it raises ValueError when the model cannot reach the aim).
After each proposal ``last_rule`` says which rule produced it ("model", "fixed", "secant",
"bracket", "fallback", ...), ``last_clipped`` whether a step limit shortened it, and ``delta``
gives the fixed-model correction Delta behind it (None when the command did not come from the
fixed-model rule).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Optional, Protocol, runtime_checkable

import numpy as np

from systems.learners.vectors import as_vector

__all__ = ["Task", "TaskModel", "DeclaresJBelief", "Learner", "AttemptObserver",
           "ContextObserver", "MissEstimator", "CarriesTo", "Outcome", "as_outcome"]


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


@runtime_checkable
class DeclaresJBelief(Protocol):
    """The optional part of a `TaskModel`: what it believes of the true Jacobian J, beyond Ĵ.

    ``J_belief(c)`` is ``(mean, std)``, two m×m arrays: the mean and the standard deviation,
    entry by entry, of the true J(c) over the model's own family of what it assumes and
    cannot know (for the throw: where the ball leaves the link and how closely the arm tracks
    its quintic; the juggle: its restitution and how closely the paddle follows its command),
    in Ĵ's units -- never from the task's truth. A zero std says the model is sure of that
    entry (the throw's m = 2 model: the duration does not move the hit sideways). A model
    that declares nothing gets the planned learner's generic default
    (`systems.learners.planned.j_belief`: mean Ĵ, every entry of row i uncertain by
    ``DEFAULT_RELATIVE_SPREAD`` = 1 times the row's largest |Ĵ_ij|).
    """

    def J_belief(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
