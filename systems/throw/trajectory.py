"""The throw's desired arm trajectory: a quintic from 225° to 45° over the duration c."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from systems.models.swing import END_ANGLE, START_ANGLE, quintic

__all__ = ["QuinticTrajectory", "quintic"]


class QuinticTrajectory(LeafSystem):
    """The fifth-order polynomial of AI Memo 1006, Sec. 2.

    θd(t) = θ0 + (θf − θ0)·h((t − t0)/c): it accelerates from rest at θ0 = 225°, passes
    135° at peak speed at mid-swing and comes to rest at θf = 45°. Before t0 it holds θ0 and
    after t0 + c it holds θf. The command c (duration, s) and start time t0 are numeric
    parameters, so each throw sets them in its own Context.

    .. pydrake_system::

        name: QuinticTrajectory
        output_ports:
        - desired_state
        - desired_acceleration

    ``desired_state`` is [θd, θ̇d] (rad, rad/s); ``desired_acceleration`` is [θ̈d] (rad/s²).
    """

    def __init__(self, *, start_angle: float = START_ANGLE, end_angle: float = END_ANGLE,
                 c: float = 0.138, t0: float = 0.0):
        super().__init__()
        self.desired_state_port = self.DeclareVectorOutputPort(
            "desired_state", 2, self._calc_state)
        self.desired_acceleration_port = self.DeclareVectorOutputPort(
            "desired_acceleration", 1, self._calc_acceleration)
        self._param = self.DeclareNumericParameter(BasicVector([c, t0]))
        self.start_angle = float(start_angle)
        self.end_angle = float(end_angle)

    def set_command(self, context, c: float, t0: float | None = None) -> None:
        """Sets the duration c (and optionally the start time t0) in this system's Context."""
        if not c > 0:
            raise ValueError(f"the throw's duration must be positive, got {c}")
        value = context.get_mutable_numeric_parameter(self._param)
        value.SetAtIndex(0, c)
        if t0 is not None:
            value.SetAtIndex(1, t0)

    def command(self, context) -> tuple[float, float]:
        c, t0 = context.get_numeric_parameter(self._param).value()
        return float(c), float(t0)

    def evaluate(self, t: float, c: float, t0: float) -> tuple[float, float, float]:
        """θd, θ̇d, θ̈d at time t."""
        h, dh, ddh = quintic((t - t0) / c)
        inside = t0 <= t <= t0 + c
        sweep = self.end_angle - self.start_angle
        return (self.start_angle + sweep * h,
                sweep * dh / c if inside else 0.0,
                sweep * ddh / c**2 if inside else 0.0)

    def _calc_state(self, context, output):
        q, v, _ = self.evaluate(context.get_time(), *self.command(context))
        output.SetFromVector([q, v])

    def _calc_acceleration(self, context, output):
        _, _, a = self.evaluate(context.get_time(), *self.command(context))
        output.SetFromVector([a])
