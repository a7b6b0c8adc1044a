"""Every registered task as a Gymnasium environment: a contextual bandit, one attempt an episode.

``AttemptEnv(task, scenario)`` wraps the task interface (``systems.learners.protocols.Task``) of a
task the registry knows (``diagrams.registry.spec_of``: a name or a module path). ``reset`` begins
the task (``task.begin(seed=s)``) and observes its context, or p_d for a task without one;
``step(c)`` is one attempt, ``task.attempt(c, seed=s)``, scored −‖p − p_d‖ from the reading p
(what the robot measured, never the truth), and ends the episode. A juggle episode is one hit
from a fresh drop: ``reset`` begins a new juggle; with ``continue_session=True`` an episode is
the session's next attempt instead (the juggle's next hit, its context the ball the last hit
sent up), so that an agent trains on the contexts a session meets.

Seeds: ``reset(seed=...)`` seeds ``self.np_random`` (Gymnasium's contract), and the episode's
camera seed s is drawn from it, an int in 0 … ``MAX_SEED``; ``options={"attempt_seed": s}``
gives s itself, so that an episode repeats a session's attempt 0 from seed s
(``diagrams.learn.learn``: ``begin(seed=s)``, then ``attempt(c, seed=s)``).

An attempt that measured nothing (p None: a missed plate, a dropped ball, a refused command)
scores ``miss_reward`` (default ``MISS_REWARD``). The IDs ``TaskLevel/<Name>-v0`` (one a task:
``TaskLevel/Throw-v0``, ``TaskLevel/Juggle-v0``) and ``TaskLevel/Attempt-v0`` (``task=`` any
task's name or module) are registered when this module is imported, so
``gymnasium.make("diagrams.gym_env:TaskLevel/Throw-v0")`` finds them. docs/gym.md says more.
"""

from __future__ import annotations

import math
import pathlib
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from diagrams.registry import TaskSpec, load_for, spec_of, tasks
from diagrams.seeds import MAX_SEED, check_seed
from systems.learners.protocols import as_outcome

NAMESPACE = "TaskLevel"
GENERIC_ID = f"{NAMESPACE}/Attempt-v0"
# A miss's reward, in p's units (m for the throw, the juggle and the toy): below what any reading
# of the throw (on the plate) or the juggle gives.
MISS_REWARD = -10.0
ENTRY_POINT = "diagrams.gym_env:AttemptEnv"


def env_id(spec: TaskSpec) -> str:
    """The Gymnasium ID of a task: ``TaskLevel/Throw-v0`` for the task named "throw"."""
    return f"{NAMESPACE}/{spec.name.capitalize()}-v0"


def _spec(task) -> TaskSpec:
    if isinstance(task, TaskSpec):
        return task
    if not isinstance(task, str):
        raise ValueError(f"task must be a task's name or module path, got {task!r}")
    return spec_of(task)


def _scenario(spec: TaskSpec, scenario):
    """The task's scenario: its default (None), a file (a Path), YAML text (a str) or a scenario
    of its family."""
    if scenario is None:
        return load_for(spec)
    if isinstance(scenario, pathlib.Path):
        return load_for(spec, scenario)
    if isinstance(scenario, str):
        return load_for(spec, data=scenario)
    if not spec.is_scenario(scenario):
        raise ValueError(f"scenario: a {type(scenario).__name__} is not a {spec.name} scenario")
    return scenario


def _box(low, high, m: int, what: str) -> spaces.Box:
    low, high = (np.asarray(b, dtype=np.float64).reshape(-1) for b in (low, high))
    if low.shape != high.shape or (m is not None and low.shape != (m,)):
        raise ValueError(f"{what}: bounds of shapes {low.shape}, {high.shape}, expected ({m},)")
    return spaces.Box(low=low, high=high, dtype=np.float64)


class AttemptEnv(gymnasium.Env):
    """One task as a contextual bandit: an episode is ``reset`` (the context) and one ``step``
    (an attempt).

    ``task``: a task's name (``"throw"``) or module path (``"tests.toy_task"``), or its
    ``TaskSpec``; ``scenario``: None (the task's default), a scenario of its family, YAML text
    (what it leaves out is the default) or a file's ``pathlib.Path``; ``miss_reward``: the
    finite reward of an attempt that measured nothing; ``fresh_task``: each episode after the
    first builds the task anew (``make_task``), so that an episode is a function of its seed and
    action alone, as a session's attempt 0 on a new task is (False: one task for all episodes,
    faster, and the same episodes for a task whose ``begin`` starts it anew, as the juggle's
    does: it gives its simulator a new integrator);
    ``continue_session``: each ``reset`` without a seed continues the session the last episode
    was in, as ``diagrams.learn.learn`` numbers it (attempt n of the session begun from seed s is
    ``attempt(c, seed=s + n)``, observing the context the last attempt's outcome gave), until an
    attempt after which the task cannot go on (its outcome ``final``, or no context where the
    task has one) or ``session_length`` attempts (None: no limit); then, and at any ``reset`` given
    a seed or an ``attempt_seed``, it begins a new session (False, the default: every episode
    begins one, a session's attempt 0).

    ``action_space``: a float64 Box of the task's commands in its own units, from its spec's
    ``command_bounds`` (±inf if it states none); a command outside is still run as an attempt
    (the task's "out_of_range" outcome, scored ``miss_reward``). ``observation_space``: a float64
    Box, the spec's ``context_bounds`` for a task with a context, else the one point p_d.
    ``step``'s info: ``status``, ``reading`` (p, or None), ``error`` (p − p_d, or None),
    ``truth`` (the result's JSON fields whose name has "true": for evaluation only),
    ``result`` (the whole ``to_json()``), ``attempt_seed``, ``session_seed`` (the seed the
    episode's session began from) and ``attempt`` (n in it); ``reset``'s info: the last three.
    """

    metadata = {"render_modes": []}

    def __init__(self, task, scenario=None, *, miss_reward: float = MISS_REWARD,
                 fresh_task: bool = True, continue_session: bool = False,
                 session_length: Optional[int] = None):
        super().__init__()
        if isinstance(miss_reward, bool) or not isinstance(miss_reward, (int, float)) \
                or not math.isfinite(miss_reward):
            raise ValueError(f"miss_reward must be a finite number, got {miss_reward!r}")
        self.task_spec = _spec(task)
        self.scenario = _scenario(self.task_spec, scenario)
        self.task = self.task_spec.make_task(self.scenario)
        self.miss_reward = float(miss_reward)
        if not isinstance(fresh_task, bool):
            raise ValueError(f"fresh_task must be True or False, got {fresh_task!r}")
        self.fresh_task = fresh_task
        if not isinstance(continue_session, bool):
            raise ValueError(f"continue_session must be True or False, got {continue_session!r}")
        if session_length is not None and (isinstance(session_length, bool) or not isinstance(
                session_length, int) or session_length < 1):
            raise ValueError(f"session_length must be a positive integer or None, "
                             f"got {session_length!r}")
        self.continue_session, self.session_length = continue_session, session_length
        self._begun = False
        # The live session (continue_session): its first seed, its attempts so far, and the
        # context its last attempt gave (None: no session to continue).
        self._session_seed: Optional[int] = None
        self._session_attempts = 0
        self._next_context: Optional[np.ndarray] = None
        self.p_d = np.asarray(self.task.p_d, dtype=np.float64).reshape(-1)
        m = int(self.task.m)
        if self.task_spec.command_bounds is None:
            self.action_space = spaces.Box(-np.inf, np.inf, shape=(m,), dtype=np.float64)
        else:
            self.action_space = _box(*self.task_spec.command_bounds(self.scenario), m,
                                     f"{self.task_spec.name}'s command_bounds")
        self.has_context = self.task_spec.context_bounds is not None
        if self.has_context:
            self.observation_space = _box(*self.task_spec.context_bounds(self.scenario), None,
                                          f"{self.task_spec.name}'s context_bounds")
        else:
            self.observation_space = spaces.Box(low=self.p_d.copy(), high=self.p_d.copy(),
                                                dtype=np.float64)
        self._observation: Optional[np.ndarray] = None
        self._seed: Optional[int] = None

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        unknown = sorted(set(options) - {"attempt_seed"})
        if unknown:
            raise ValueError(f"options: unknown {', '.join(map(repr, unknown))}; "
                             f"the only option is 'attempt_seed'")
        if "attempt_seed" in options:
            s = check_seed(options["attempt_seed"], "options['attempt_seed']")
        elif self._continues(seed):
            n = self._session_attempts
            s = check_seed(self._session_seed + n, "the session's next attempt seed")
            self._observation = self._next_context.copy()
            self._seed = s
            return self._observation.copy(), {"attempt_seed": s, "session_seed": self._session_seed,
                                              "attempt": n}
        else:
            s = int(self.np_random.integers(0, MAX_SEED, endpoint=True))
        if self.fresh_task and self._begun:
            self.task = self.task_spec.make_task(self.scenario)
        self._begun = True
        context = self.task.begin(seed=s)
        if (context is None) == self.has_context:
            raise RuntimeError(f"the {self.task_spec.name} task's begin gave "
                               f"{'no' if context is None else 'a'} context, its spec's "
                               f"context_bounds say {'it gives one' if self.has_context else 'none'}")
        observation = self.p_d if context is None else context
        self._observation = np.asarray(observation, dtype=np.float64).reshape(-1).copy()
        self._seed = s
        self._session_seed, self._session_attempts, self._next_context = s, 0, None
        return self._observation.copy(), {"attempt_seed": s, "session_seed": s, "attempt": 0}

    def _continues(self, seed) -> bool:
        """Whether this reset continues the live session (continue_session, no seed given, a
        session whose last attempt let it go on, within session_length)."""
        return (self.continue_session and seed is None and self._next_context is not None
                and (self.session_length is None or self._session_attempts < self.session_length)
                and self._session_seed + self._session_attempts <= MAX_SEED)

    def step(self, action):
        if self._seed is None:
            raise RuntimeError("step() before reset(): an episode is reset() and one attempt")
        s, self._seed = self._seed, None
        c = np.asarray(action, dtype=np.float64).reshape(-1)
        result = self.task.attempt(c, seed=s)
        outcome = as_outcome(result)
        if outcome.measured:
            error = outcome.p - self.p_d
            reward = -float(np.linalg.norm(error))
        else:
            error, reward = None, self.miss_reward
        record = result.to_json()
        self._session_attempts += 1
        self._next_context = None
        if not outcome.final:
            if outcome.context is not None:
                self._next_context = np.asarray(outcome.context, dtype=np.float64).reshape(-1).copy()
            elif not self.has_context:
                self._next_context = self.p_d.copy()
        info: dict[str, Any] = {
            "status": outcome.status,
            "reading": None if outcome.p is None else outcome.p.copy(),
            "error": error,
            "truth": {k: v for k, v in record.items() if "true" in k},
            "result": record,
            "attempt_seed": s,
            "session_seed": self._session_seed,
            "attempt": self._session_attempts - 1,
        }
        return self._observation.copy(), reward, True, False, info


def register_envs() -> list[str]:
    """Registers ``TaskLevel/Attempt-v0`` and ``TaskLevel/<Name>-v0`` for every task of
    ``diagrams.registry.tasks()`` not yet registered with Gymnasium; returns the IDs it added."""
    added = []
    if GENERIC_ID not in gymnasium.registry:
        gymnasium.register(id=GENERIC_ID, entry_point=ENTRY_POINT)
        added.append(GENERIC_ID)
    for spec in tasks().values():
        name = env_id(spec)
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point=ENTRY_POINT, kwargs={"task": spec.module})
            added.append(name)
    return added


register_envs()
