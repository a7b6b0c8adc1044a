"""The throw's desired arm trajectory: a quintic from 225° to 45° over the duration c."""

from __future__ import annotations

from pydrake.polynomial import Polynomial
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from systems.models.swing import END_ANGLE, START_ANGLE, quintic

__all__ = ["QuinticTrajectory", "quintic", "quintic_path"]


def quintic_path(*, start_angle: float, end_angle: float, c: float,
                 t0: float) -> PiecewisePolynomial:
    """θd(t) as a PiecewisePolynomial: θ0 until t0, the quintic over [t0, t0 + c], θf after.

    The swing is θd = θ0 + (θf − θ0)·h((t − t0)/c), h(s) = 10s³ − 15s⁴ + 6s⁵: in τ = t − t0
    exactly the polynomial θ0 + Δ·(10τ³/c³ − 15τ⁴/c⁴ + 6τ⁵/c⁵), Δ = θf − θ0, so one segment
    holds it (and its derivatives) exactly. The holds before and after are constant segments
    (their derivatives exactly zero); beyond its breaks a PiecewisePolynomial holds its end
    values, so θd is θ0 at any earlier time and θf at any later one.
    """
    if not c > 0:
        raise ValueError(f"the throw's duration must be positive, got {c}")
    sweep = end_angle - start_angle
    swing = Polynomial([start_angle, 0.0, 0.0, 10 * sweep / c**3, -15 * sweep / c**4,
                        6 * sweep / c**5])
    return PiecewisePolynomial([Polynomial([start_angle]), swing, Polynomial([end_angle])],
                               [t0 - 1.0, t0, t0 + c, t0 + c + 1.0])


class QuinticTrajectory(Diagram):
    """The fifth-order polynomial of AI Memo 1006, Sec. 2, as Drake's ``TrajectorySource``.

    θd(t) = θ0 + (θf − θ0)·h((t − t0)/c): it accelerates from rest at θ0 = 225°, passes
    135° at peak speed at mid-swing and comes to rest at θf = 45°. Before t0 it holds θ0 and
    after t0 + c it holds θf. Inside: one ``TrajectorySource`` (named ``quintic``) of
    ``quintic_path`` with its first two derivatives. It is Drake's (C++): nothing calls Python
    as the plant steps, and one block is the least a plant step pays for (each Drake block
    costs ≈ 0.5–1 µs a plant step, a Python LeafSystem ≈ 2.5 µs: docs/numerics.md).

    The command c (duration, s) and the start time t0 live in the source's trajectory, not in
    a Context: ``set_command(c, t0)`` replaces the trajectory for the next throw (as the
    juggle's ``set_plan`` does), so a diagram runs one throw at a time.

    .. pydrake_system::

        name: QuinticTrajectory
        output_ports:
        - desired

    ``desired`` is [θd, θ̇d, θ̈d] (rad, rad/s, rad/s²).
    """

    def __init__(self, *, start_angle: float = START_ANGLE, end_angle: float = END_ANGLE,
                 c: float = 0.138, t0: float = 0.0):
        Diagram.__init__(self)
        self.start_angle = float(start_angle)
        self.end_angle = float(end_angle)
        self._command = (float(c), float(t0))
        self._trajectory = self._path(*self._command)
        builder = DiagramBuilder()
        self._source = builder.AddNamedSystem("quintic", TrajectorySource(
            self._trajectory, output_derivative_order=2))
        builder.ExportOutput(self._source.get_output_port(), "desired")
        builder.BuildInto(self)
        self.desired_port = self.GetOutputPort("desired")

    def _path(self, c: float, t0: float) -> PiecewisePolynomial:
        return quintic_path(start_angle=self.start_angle, end_angle=self.end_angle, c=c, t0=t0)

    def set_command(self, c: float, t0: float | None = None, *, context=None) -> None:
        """Makes the swing of duration c (and, if given, start time t0) the trajectory. With a
        Context (any of this diagram's, or its root's) its time-dependent values are
        invalidated, so that an output computed there before is computed again."""
        if not c > 0:
            raise ValueError(f"the throw's duration must be positive, got {c}")
        command = (float(c), self._command[1] if t0 is None else float(t0))
        trajectory = self._path(*command)
        self._source.UpdateTrajectory(trajectory)
        self._command, self._trajectory = command, trajectory
        if context is not None:
            context.SetTime(context.get_time())  # the outputs are computed anew

    def command(self) -> tuple[float, float]:
        """(c, t0) of the trajectory the source holds."""
        return self._command

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """θd, θ̇d, θ̈d at time t, from the source's trajectory."""
        return tuple(float(self._trajectory.EvalDerivative(t, k)[0, 0]) for k in range(3))
