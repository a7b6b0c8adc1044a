"""Learning sessions on the throwing robot: the learners of systems/learning.py driving S(c)."""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import numpy as np

from diagrams.task import ThrowResult, ThrowTask
from systems.learning import (FixedModelLearner, RefinedModelLearner, SessionResult, ThrowRecord,
                              run_session)

METHODS = {"fixed": FixedModelLearner, "refined": RefinedModelLearner}
TOLERANCE = 0.02  # the memo's success: within ±2 cm, half its 4 cm noise range [m]
MAX_SEED = 2**32 - 1  # the largest camera seed (Drake's RandomGenerator takes 32 bits)


@dataclasses.dataclass
class Session:
    """A learning session and the full ThrowResult of each of its throws."""

    method: str
    result: SessionResult
    throws: list[ThrowResult]

    @property
    def errors(self) -> list[Optional[float]]:
        return [t.error for t in self.throws]

    @property
    def throws_to_success(self) -> Optional[int]:
        """Throws made up to and including the first within tolerance (the memo counts so)."""
        n = self.result.converged_at
        return None if n is None else n + 1


def check_seeds(seed: int, max_throws: int) -> None:
    """ValueError unless the seeds seed … seed + max_throws − 1 are all valid camera seeds."""
    if not (0 <= seed and seed + max_throws - 1 <= MAX_SEED):
        raise ValueError(f"a session of {max_throws} throws from seed {seed} uses seeds up to "
                         f"{seed + max_throws - 1}; seeds end at {MAX_SEED}")


def learn(task: ThrowTask, method, *, max_throws: int = 12, tolerance: float = TOLERANCE,
          seed: int = 0,
          on_throw: Optional[Callable[[ThrowRecord, ThrowResult], None]] = None,
          throws: Optional[list] = None, **learner_options) -> Session:
    """Runs fixed- or refined-model learning on S(c); throw n uses camera seed `seed + n`.

    ``method`` is "fixed" or "refined" (the learner is built from the task's model with
    ``learner_options``), or a learner object of one's own. ``on_throw(record, result)`` is
    called as each throw lands. ``throws`` may be a list the caller owns, so the throws made
    so far survive a KeyboardInterrupt.
    """
    check_seeds(seed, max_throws)
    if isinstance(method, str):
        if method not in METHODS:
            raise ValueError(f"unknown learning method {method!r}; use one of {sorted(METHODS)}")
        p_d = np.array([task.scenario.target.height])
        learner = METHODS[method](task.model, p_d, **learner_options)
    else:
        learner, method = method, getattr(method, "name", type(method).__name__)
    throws = [] if throws is None else throws

    def S(c):
        result = task.throw(c, seed=seed + len(throws))
        throws.append(result)
        return result

    result = run_session(
        S, learner, tolerance=tolerance, max_throws=max_throws,
        on_throw=None if on_throw is None else (lambda record: on_throw(record, throws[-1])))
    return Session(method=method, result=result, throws=throws)
