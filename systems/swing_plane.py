"""The ball's state in the arm's swing plane (m = 2): the world turned back by the azimuth ψ.

The release detector works in the swing plane of the m = 1 arm (x toward the plate, z up, the
shoulder turning about −y). On the yawing arm that plane is turned by the joint's true ψ about
the vertical through the shoulder, so this system rotates the ball's position, angular
velocity and velocity by Rz(−ψ); the orientation quaternion is passed through as it is (the
detector does not read it).

.. pydrake_system::

    name: BallInSwingPlane
    input_ports:
    - ball_state
    - yaw_state
    output_ports:
    - ball_state_in_plane
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def unyaw(ball: np.ndarray, psi: float) -> np.ndarray:
    """A free body's state [q(4), p(3), ω(3), v(3)] with p, ω, v turned by Rz(−ψ)."""
    c, s = np.cos(psi), np.sin(psi)
    R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    out = np.array(ball, dtype=float)
    for k in (4, 7, 10):
        out[k:k + 3] = R @ out[k:k + 3]
    return out


class BallInSwingPlane(LeafSystem):
    def __init__(self):
        super().__init__()
        self.ball_state_port = self.DeclareVectorInputPort("ball_state", 13)
        self.yaw_state_port = self.DeclareVectorInputPort("yaw_state", 2)
        self.output_port = self.DeclareVectorOutputPort("ball_state_in_plane", 13, self._calc)

    def _calc(self, context, output: BasicVector):
        psi = self.yaw_state_port.Eval(context)[0]
        output.SetFromVector(unyaw(self.ball_state_port.Eval(context), psi))
