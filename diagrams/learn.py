"""Learning sessions: the learners of systems/ driving a task's S(c).

The task is anything that implements ``systems.learners.protocols.Task`` (``ThrowTask`` is the throw's):
the session sees its model Ŝ, p_d, the noise σ it assumes, and its attempts' outcomes."""

from __future__ import annotations

import dataclasses
from numbers import Integral
from typing import Callable, Optional

import numpy as np

from diagrams.registry import TaskSpec, spec_for, spec_of
from diagrams.seeds import MAX_SEED, check_seed
from systems.learners.filtering import GainLearner, KalmanLearner, StochasticLearner
from systems.learners.local_model import LocalModelLearner
from systems.learners.memo import FixedModelLearner, RefinedModelLearner
from systems.learners.planned import PlannedLearner
from systems.learners.protocols import Learner, Task
from systems.learners.sessions import (
    DEFAULT_STALL_WINDOW,
    DEFAULT_STOP_RULE,
    AttemptRecord,
    SessionResult,
    check_session_options,
    run_session,
    stop_rule_of,
)

# The shared learners, for any task; a task offers learners of its own beyond these (its
# registry spec's ``learners``: the throw's "modular", the juggle's "surface" and "none").
METHODS = {"fixed": FixedModelLearner, "refined": RefinedModelLearner,
           "fixed_gain": GainLearner, "stochastic": StochasticLearner, "kalman": KalmanLearner,
           "local": LocalModelLearner, "planned": PlannedLearner}
TOLERANCE = 0.02  # the memo's success: within ±2 cm, half its 4 cm noise range [m]
DEFAULT_ATTEMPTS = 12  # a session's budget, learn()'s and the program's
# learn()'s other defaults, shared with the program (diagrams.throw reads them): the stall
# window DEFAULT_STALL_WINDOW (3) and the stop rule DEFAULT_STOP_RULE ("filtered" at the task's
# σ), both systems.learners.sessions'. The memo's figures and table ask for its "first" rule by name.
MEMO_STOP_RULE = "first"  # the memo's rule: the first reading within tolerance
# learn()'s session defaults, under a task's own (its spec's ``session_defaults``).
SESSION_DEFAULTS = {"stop_rule": DEFAULT_STOP_RULE, "stall_window": DEFAULT_STALL_WINDOW,
                    "divergence_window": 3}


@dataclasses.dataclass
class Session:
    """A learning session and the task's full result of each of its attempts (ThrowResults
    for the throw)."""

    method: str
    result: SessionResult
    attempts: list

    @property
    def errors(self) -> list[Optional[float]]:
        return [t.error for t in self.attempts]

    @property
    def attempts_to_success(self) -> Optional[int]:
        """Attempts made up to and including the first within tolerance (the memo counts so)."""
        n = self.result.converged_at
        return None if n is None else n + 1


def check_seeds(seed: int, max_attempts: int) -> None:
    """ValueError unless the seeds seed … seed + max_attempts − 1 are all valid camera seeds
    (a seed that is not an integer: ``diagrams.seeds.check_seed``'s ValueError)."""
    if isinstance(seed, bool) or not isinstance(seed, Integral):
        check_seed(seed, "seed")  # raises, naming the argument
    if not (0 <= seed and seed + max_attempts - 1 <= MAX_SEED):
        raise ValueError(f"a session of {max_attempts} attempts from seed {seed} uses seeds up to "
                         f"{seed + max_attempts - 1}; seeds end at {MAX_SEED}")


def task_spec(task) -> Optional[TaskSpec]:
    """The registry's spec of a task object (its class's ``task_name``), a spec as it is, a task
    name, or None for a task object of one's own without a ``task_name``."""
    if isinstance(task, TaskSpec):
        return task
    if isinstance(task, str):
        return spec_of(task)
    return None if getattr(task, "task_name", None) is None else spec_for(task)


def task_learners(task) -> dict[str, Callable]:
    """The learners a task offers beyond METHODS (``factory(task, **options) -> Learner``), by
    name: its spec's ``learners`` (none for a task of one's own); ``task`` as in ``task_spec``."""
    spec = task_spec(task)
    return {} if spec is None else dict(spec.learners)


def learner_names(task) -> list[str]:
    """Every learner name ``make_learner`` takes for the task: METHODS, then the task's own."""
    return list(METHODS) + [name for name in task_learners(task) if name not in METHODS]


def session_defaults(task) -> dict:
    """learn()'s stop_rule, stall_window and divergence_window for the task: its spec's
    ``session_defaults`` over the shared ones (DEFAULT_STOP_RULE, DEFAULT_STALL_WINDOW, 3)."""
    spec = task_spec(task)
    own = {} if spec is None else dict(spec.session_defaults)
    unknown = set(own) - set(SESSION_DEFAULTS)
    if unknown:
        raise ValueError(f"the {spec.name} task's session_defaults name {sorted(unknown)}; "
                         f"learn() takes {sorted(SESSION_DEFAULTS)}")
    return {**SESSION_DEFAULTS, **own}


def make_learner(task: Task, method: str, *, tolerance: float = TOLERANCE,
                 **options) -> Learner:
    """The learner ``method`` on the task's model and p_d, with ``options``: a name of METHODS
    (the stochastic learner's ``tolerance``, where its gain starts to fall, defaults to the given
    one, the Kalman, local and planned learners' ``sigma`` to the task's measurement noise) or of the
    task's own learners (``task_learners``: its factory gets the task and ``options``).
    ValueError naming the method and the task's learners for any other name."""
    if method in METHODS:
        if method == "stochastic":
            options.setdefault("tolerance", tolerance)
        if method in ("kalman", "local", "planned"):
            options.setdefault("sigma", task.sigma)
        return METHODS[method](task.model, np.asarray(task.p_d, dtype=float), **options)
    own = task_learners(task)
    if method in own:
        return own[method](task, **options)
    spec = task_spec(task)
    whose = "" if spec is None else f" of the {spec.name} task"
    raise ValueError(f"unknown learning method {method!r}; the learners{whose} are "
                     f"{', '.join(learner_names(task))}")


def check_learner(task, method: str, m: int, *, bracket: bool = False, source: str = "") -> None:
    """ValueError unless ``method`` is a learner the task offers (``learner_names``) that learns
    a task of m commands (its spec's ``learner_commands``; the shared learners learn any m) and,
    with ``bracket``, m = 1 (the refined learner's bracketing is an m = 1 safeguard). From the
    names alone: nothing is built. ``task`` as in ``task_spec``; ``source``, what sets m (e.g.
    "target.commands: 2"), ends the messages about m."""
    names = learner_names(task)
    if method not in names:
        spec = task_spec(task)
        whose = "" if spec is None else f" of the {spec.name} task"
        raise ValueError(f"unknown learning method {method!r}; the learners{whose} are "
                         f"{', '.join(names)}")
    spec = task_spec(task)
    where = f" ({source})" if source else ""
    commands = None if spec is None else spec.learner_commands.get(method)
    if commands is not None and m not in commands:
        only = " or ".join(f"m = {k}" for k in commands)
        raise ValueError(f"the {method} learner learns the {only} task only, and this task has "
                         f"m = {m}{where}")
    if m != 1 and bracket:
        raise ValueError(f"bracketing is an m = 1 safeguard, and this task has m = {m}{where}")


def learn(task: Task, method, *, max_attempts: int = DEFAULT_ATTEMPTS, tolerance: float = TOLERANCE,
          seed: int = 0,
          on_attempt: Optional[Callable[[AttemptRecord, object], None]] = None,
          attempts: Optional[list] = None, stop_rule=None,
          stall_window: Optional[int] = None,
          divergence_window: Optional[int] = None, **learner_options) -> Session:
    """Runs a learner on the task's S(c): ``task.begin(seed=seed)`` gives the first context,
    and attempt n is ``task.attempt(c, seed=seed + n)`` (for the throw, the camera's seed).

    ``method`` is a learner's name (``make_learner``: one of METHODS -- "fixed", "refined", the
    filtering learners of systems/learners/filtering.py "fixed_gain", "stochastic" (its
    ``tolerance`` defaults to the session's) and "kalman" (its ``sigma`` defaults to the task's
    measurement noise), "local", systems/learners/local_model.py's Ŝ plus an RLS-fitted
    correction (its ``sigma`` too), and "planned", systems/learners/planned.py's Bayesian
    belief, its second command planned for the attempt after it (its ``sigma`` too) -- or one
    of the task's own learners, ``task_learners(task)``, such as the throw's "modular"), built
    from the task with ``learner_options``, or a learner object of one's own (a
    ``systems.learners.protocols.Learner``).
    ``stop_rule``, ``stall_window`` and ``divergence_window`` not given are the task's
    (``session_defaults``: its spec's, e.g. the juggle's run their whole budget), else the
    shared ones, honest at the task's noise: ``stop_rule`` (a systems.learners.sessions.StopRule
    or one of STOP_RULES; a kind named gets the task's σ) is "filtered", which declares
    success only when the readings near the last command put the miss within tolerance by
    1.645 σ/√k (at σ = 0 it is "first"; the memo's figures ask for MEMO_STOP_RULE, "first");
    ``stall_window`` (the "not_converging" rule, 0: off) is 3, so a session that oscillates
    stops within 8 throws; ``divergence_window`` (the "diverged" rule, 0: off) is 3. All go
    to run_session, which gives a learner with ``observe_attempt(c, result)`` each attempt's
    full result (the modular learner reads a throw's release from it), misses included.
    ``on_attempt(record, result)`` is called as each attempt lands. ``attempts`` may be a
    list the caller owns, so the attempts made so far survive a KeyboardInterrupt.
    A bad argument is a ValueError naming it, before the task is begun
    (``systems.learners.sessions.check_session_options``: ``max_attempts`` a positive integer,
    ``tolerance`` finite ≥ 0, the windows integers ≥ 0, a known stop rule; ``seed`` by
    ``diagrams.seeds.check_seed``, the session's last seed by ``check_seeds``). A learner
    whose model returns a non-finite command stops the session with a ValueError saying so
    (run_session), before that attempt.
    """
    defaults = session_defaults(task)
    stop_rule = defaults["stop_rule"] if stop_rule is None else stop_rule
    stall_window = defaults["stall_window"] if stall_window is None else stall_window
    divergence_window = (defaults["divergence_window"] if divergence_window is None
                         else divergence_window)
    check_session_options(max_attempts=max_attempts, tolerance=tolerance,
                          stall_window=stall_window, divergence_window=divergence_window,
                          stop_rule=stop_rule)
    check_seed(seed, "seed")
    check_seeds(seed, max_attempts)
    if isinstance(method, str):
        learner = make_learner(task, method, tolerance=tolerance, **learner_options)
    else:
        learner, method = method, getattr(method, "name", type(method).__name__)
    attempts = [] if attempts is None else attempts

    def S(c):
        result = task.attempt(c, seed=seed + len(attempts))
        attempts.append(result)
        return result

    rule = stop_rule_of(stop_rule, sigma=task.sigma)
    context = task.begin(seed=seed)
    result = run_session(
        S, learner, tolerance=tolerance, max_attempts=max_attempts, stop_rule=rule, context=context,
        stall_window=stall_window, divergence_window=divergence_window,
        on_attempt=None if on_attempt is None else (lambda record: on_attempt(record, attempts[-1])))
    return Session(method=method, result=result, attempts=attempts)
