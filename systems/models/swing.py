"""The memo's swing, which the trajectory source follows and the model Ŝ assumes.

The one home of the swing's numbers: the link turns from 225° to 45° (AI Memo 1006, Sec. 2)
along the rest-to-rest quintic h(s) = 10s³ − 15s⁴ + 6s⁵, whose speed peaks at mid-swing.
Pure Python: both `systems.throw.trajectory` (the robot) and `systems.models.ballistic_model` (the model)
read it.
"""

from __future__ import annotations

import math

START_ANGLE_DEG = 225.0  # the link at rest before the throw
END_ANGLE_DEG = 45.0  # the link at rest after it
START_ANGLE = math.radians(START_ANGLE_DEG)
END_ANGLE = math.radians(END_ANGLE_DEG)
# Peak of the normalised quintic's derivative, d/ds (10s³ − 15s⁴ + 6s⁵) at s = 1/2.
QUINTIC_PEAK_VELOCITY = 15.0 / 8.0


def quintic(s: float) -> tuple[float, float, float]:
    """Normalised rest-to-rest quintic h(s) = 10s³ − 15s⁴ + 6s⁵ and its first two derivatives."""
    s = min(max(s, 0.0), 1.0)
    h = s**3 * (10 - 15 * s + 6 * s**2)
    dh = 30 * s**2 * (1 - s) ** 2
    ddh = 60 * s * (1 - s) * (1 - 2 * s)
    return h, dh, ddh
