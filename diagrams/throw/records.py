"""What a simulated throw leaves, whichever path ran it: the ``RunRecord``, the arm's logs
(``ArmLogs``, read from a throw diagram's Context by ``arm_logs``) and the fast path's
hand-off (``Handoff``: what the flight needs from the swing, as plain numbers).

Scoring (``diagrams.throw.task``) reads only the record, never which path made it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from diagrams.throw.diagram import ThrowDiagram


@dataclasses.dataclass
class ArmLogs:
    """The arm's logged swing: measured (t, θ, θ̇) and desired (t_d, θd, θ̇d)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    t_desired: np.ndarray
    q_desired: np.ndarray
    v_desired: np.ndarray

    def pairs(self):
        """((t, θ, θ̇), (t, θd, θ̇d)), as ``ThrowTask.arm_logs`` gives them."""
        return (self.t, self.q, self.v), (self.t_desired, self.q_desired, self.v_desired)


@dataclasses.dataclass(frozen=True)
class Handoff:
    """What the flight needs from the swing, as plain numbers: the fast path's hand-off."""

    time: float  # [s]
    ball_q: np.ndarray  # the ball's free-body positions [quaternion wxyz, p_WB] (7)
    ball_v: np.ndarray  # its velocities [ω_WB, v_WB] (6)
    monitor_state: np.ndarray  # the plate monitor's state (ImpactState: its last camera frame)
    noise_draws: np.ndarray  # the camera noise's unit draws: [height] or [height, lateral]
    drag_force: np.ndarray | None  # the drag's held force in the world [N] (3); None: no drag


@dataclasses.dataclass
class RunRecord:
    """One simulated throw, whichever path ran it.

    ``failure`` is set (and the readings are None) when the simulator gave up on the arm
    (``diagrams.throw.paths.ARM_FAILURE_MESSAGES``); ``message`` is then its first line, else
    the simulator's termination message ("" when the throw ran to its end time)."""

    context: object  # the throw diagram's Context at its end (its loggers)
    message: str = ""
    failure: bool = False
    impact: dict | None = None  # PlateImpactMonitor.read
    release: dict | None = None  # ReleaseDetector.read
    arm: ArmLogs | None = None
    final_angle: float = math.nan  # the shoulder's θ at the end of the throw diagram [rad]
    ball_path: np.ndarray | None = None  # 3×N, the ball's centre [m] (with a Meshcat only)
    handoff: Handoff | None = None  # the fast path's, when the ball was handed to the flight


def arm_logs(parts: ThrowDiagram, context) -> ArmLogs:
    """The arm's and the desired trajectory's VectorLogSinks in a throw diagram's Context."""
    arm = parts.arm_log.FindLog(context)
    desired = parts.desired_log.FindLog(context)
    return ArmLogs(arm.sample_times(), arm.data()[0], arm.data()[1],
                   desired.sample_times(), desired.data()[0], desired.data()[1])
