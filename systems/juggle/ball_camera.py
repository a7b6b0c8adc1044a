"""The juggler's camera: the ball's position at a video rate, with seeded noise."""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import LeafSystem

from systems.body_state import require_fields

# One frame: its time and the ball centre's measured position in the world [s, m].
CameraFrame = namedview("CameraFrame", ["t", "x", "y", "z"])


class BallCamera(LeafSystem):
    """Reads the ball's position every ``period`` seconds (1/60 s: a video rate), with noise.

    Each frame is the ball centre's true position plus σ·n, where n is three unit Gaussian
    samples on the ``camera_noise`` input (a seeded RandomSource in the diagram). The frame is
    the system's discrete state, held until the next one (a state output port: the plant never
    calls back into Python for it); log it with a VectorLogSink at the same period.
    Before its first frame the state's time is NaN.

    .. pydrake_system::

        name: BallCamera
        input_ports:
        - ball_state
        - camera_noise
        output_ports:
        - frame

    ``ball_state`` is the ball's state as the plant gives it, read through ``state_view``
    (``systems.body_state.body_state_view``: the position ``x``, ``y``, ``z`` in the world);
    ``camera_noise`` is [n_x, n_y, n_z]; ``frame`` is ``CameraFrame`` [t, x, y, z].
    """

    def __init__(self, *, sigma: float, state_view, period: float = 1 / 60):
        super().__init__()
        require_fields(state_view, ("x", "y", "z"), "BallCamera")
        self._view = state_view
        self.ball_state_port = self.DeclareVectorInputPort("ball_state", len(state_view.get_fields()))
        self.camera_noise_port = self.DeclareVectorInputPort("camera_noise", 3)
        self._frame = self.DeclareDiscreteState(np.full(4, np.nan))
        self.frame_port = self.DeclareStateOutputPort("frame", self._frame)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.sigma, self.period = sigma, period

    def _update(self, context, discrete_state):
        ball = self._view(self.ball_state_port.Eval(context))
        position = np.array([ball.x, ball.y, ball.z])
        noise = self.camera_noise_port.Eval(context)
        frame = np.concatenate([[context.get_time()], position + self.sigma * noise])
        discrete_state.get_mutable_vector(self._frame).SetFromVector(frame)
