"""What one hit of a juggle measured: ``JuggleResult`` (SI units, with its strict JSON form).

Free of the diagram: ``diagrams.juggle.task`` fills it, the program and the learners read it
(``p``, ``status``, ``context``, ``final``: the task interface of ``systems.learners.protocols``). A
juggle's log is a ``diagrams.logs.AttemptLog`` of these results' JSON, one line a hit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from diagrams.logs import finite_or_none
from systems.learners.vectors import as_list

# "hit": the paddle hit the ball and the camera saw its flight; "dropped": the ball left the
# paddle's reach (missed, or sent out of it); "out_of_range": a command beyond the paddle's
# joints, not simulated (the ball then falls: the juggle ends).
JUGGLE_STATUSES = ("hit", "dropped", "out_of_range")


def _json_list(x) -> list | None:
    """JSON's form of an array: its entries, each finite or None (None for None)."""
    return None if x is None else [finite_or_none(v) for v in as_list(x)]


@dataclasses.dataclass
class JuggleResult:
    """One hit: its command c = (v_p, α, β), the incoming ball, and what the camera measured."""

    command: np.ndarray  # c: the paddle's vertical velocity at impact [m/s], tilts α, β [rad]
    status: str  # one of JUGGLE_STATUSES
    seed: int
    p_d: np.ndarray  # (apex height above the impact plane, 0, 0) [m]
    incoming: np.ndarray | None  # s: the incoming ball at impact as the camera estimated it
    p: np.ndarray | None = None  # (apex, landing x, landing y) from the camera's fit [m]
    context: np.ndarray | None = None  # the next incoming ball, as the camera estimated it
    final: bool = False  # the ball has left: the juggle cannot go on
    t_planned: float | None = None  # the impact time the planner expected [s]
    t_hit: float | None = None  # the first frame after the bounce [s]
    apex_true: float | None = None  # the highest true frame above the impact plane [m]
    incoming_landing_true: np.ndarray | None = None  # where the incoming ball truly came down [m]
    hits: int = 0  # the bounces counted in this juggle so far
    frames: int = 0  # camera frames in the flight's fit
    message: str = ""

    @property
    def e(self) -> np.ndarray | None:
        """e = p − p_d."""
        return None if self.p is None else np.asarray(self.p) - np.asarray(self.p_d)

    def to_json(self) -> dict:
        return dict(c=_json_list(self.command), status=self.status, seed=self.seed,
                    p=_json_list(self.p), e=_json_list(self.e), p_d=_json_list(self.p_d),
                    incoming=_json_list(self.incoming), context=_json_list(self.context),
                    final=self.final, t_planned_s=finite_or_none(self.t_planned),
                    t_hit_s=finite_or_none(self.t_hit), apex_true_m=finite_or_none(self.apex_true),
                    incoming_landing_true_m=_json_list(self.incoming_landing_true),
                    hits=self.hits, frames=self.frames, message=self.message)
