"""The base's yaw servo (m = 2): PD on a commanded azimuth ψ, reached and held before the swing.

The second joint turns the whole arm about a vertical axis through the shoulder. Before the
swing the servo moves it from 0 to the commanded ψ along a quintic smoothstep over
``move_time`` seconds starting at ``t_start``, then holds it there:

    ψd(t) = ψ_cmd s(τ),  ψ̇d(t) = ψ_cmd s'(τ) / T,  τ = (t − t_start) / T ∈ [0, 1],
    s(τ) = 10τ³ − 15τ⁴ + 6τ⁵,
    T_yaw = −Kp (ψ_enc − ψd) − Kv (ψ̇_enc − ψ̇d),  ψ_enc = k (ψ − δ),  ψ̇_enc = k ψ̇.

δ is the yaw encoder's offset and k its scale (the truth's, unknown to the robot; 1 is a
true scale): the servo drives its *reading* to ψ_cmd, so the arm really stands at
δ + ψ_cmd / k. Like the shoulder's servo it is a discrete servo with a zero-order hold,
and its output is the held torque; the effort limit is the plant's.

It is a Diagram of Drake's blocks (nothing calls Python as the plant steps):

* ``move`` (TrajectorySource): [ψd, ψ̇d] of ``move_path``, 0 before t_start and ψ_cmd after;
* ``encoder`` (AffineSystem): [ψ_enc, ψ̇_enc] = [k ψ − k δ, k ψ̇] (for k = 1, ψ − δ exactly);
* ``desired_negated`` (Gain −1) and ``tracking_error`` (Adder): [ψ_enc − ψd, ψ̇_enc − ψ̇d];
* ``error_split`` (Demultiplexer), ``position_gain`` (Gain −Kp), ``velocity_gain``
  (Gain −Kv) and ``pd`` (Adder): T_yaw;
* ``servo_hold`` (ZeroOrderHold of ``period``): the held torque, the output.

.. pydrake_system::

    name: YawServo
    input_ports:
    - yaw_state
    output_ports:
    - torque

``yaw_state`` is the joint's true [ψ, ψ̇]; ``torque`` is [T_yaw] in N·m.
"""

from __future__ import annotations

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    AffineSystem,
    Demultiplexer,
    Gain,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial


def smoothstep(tau: float) -> tuple[float, float]:
    """(s, ds/dτ) of the quintic 10τ³ − 15τ⁴ + 6τ⁵, clamped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


def move_path(*, psi: float, t_start: float, move_time: float) -> PiecewisePolynomial:
    """ψd(t) = ψ s((t − t_start)/T) as a PiecewisePolynomial: 0 until t_start, then in
    τ = t − t_start exactly ψ·(10τ³/T³ − 15τ⁴/T⁴ + 6τ⁵/T⁵) over [t_start, t_start + T], then
    ψ (constant segments at both ends, so the rate there is exactly zero)."""
    T = move_time
    move = Polynomial([0.0, 0.0, 0.0, 10 * psi / T**3, -15 * psi / T**4, 6 * psi / T**5])
    return PiecewisePolynomial([Polynomial([0.0]), move, Polynomial([psi])],
                               [t_start - 1.0, t_start, t_start + T, t_start + T + 1.0])


class YawServo(Diagram):
    def __init__(self, *, kp: float, kv: float, encoder_offset: float, move_time: float,
                 period: float = 1e-3, encoder_scale: float = 1.0):
        Diagram.__init__(self)
        if not move_time > 0:
            raise ValueError(f"the yaw move needs a positive duration, got {move_time}")
        self.kp, self.kv = float(kp), float(kv)
        self.encoder_offset, self.encoder_scale = float(encoder_offset), float(encoder_scale)
        self.move_time, self.period = float(move_time), period
        self._command = (0.0, 0.0)
        self._trajectory = self._path(*self._command)
        k, offset = self.encoder_scale, self.encoder_offset
        builder = DiagramBuilder()
        self._move = builder.AddNamedSystem("move", TrajectorySource(
            self._trajectory, output_derivative_order=1))
        encoder = builder.AddNamedSystem("encoder", AffineSystem(
            D=k * np.eye(2), y0=np.array([-offset if k == 1.0 else -k * offset, 0.0])))
        negated = builder.AddNamedSystem("desired_negated", Gain(-1.0, 2))
        error = builder.AddNamedSystem("tracking_error", Adder(2, 2))
        split = builder.AddNamedSystem("error_split", Demultiplexer([1, 1]))
        position = builder.AddNamedSystem("position_gain", Gain(-self.kp, 1))
        velocity = builder.AddNamedSystem("velocity_gain", Gain(-self.kv, 1))
        self._pd = builder.AddNamedSystem("pd", Adder(2, 1))
        hold = builder.AddNamedSystem("servo_hold", ZeroOrderHold(period, 1))
        builder.ExportInput(encoder.get_input_port(), "yaw_state")
        builder.Connect(self._move.get_output_port(), negated.get_input_port())
        builder.Connect(encoder.get_output_port(), error.get_input_port(0))
        builder.Connect(negated.get_output_port(), error.get_input_port(1))
        builder.Connect(error.get_output_port(), split.get_input_port())
        builder.Connect(split.get_output_port(0), position.get_input_port())
        builder.Connect(split.get_output_port(1), velocity.get_input_port())
        builder.Connect(position.get_output_port(), self._pd.get_input_port(0))
        builder.Connect(velocity.get_output_port(), self._pd.get_input_port(1))
        builder.Connect(self._pd.get_output_port(), hold.get_input_port())
        builder.ExportOutput(hold.get_output_port(), "torque")
        builder.BuildInto(self)
        self.yaw_state_port = self.GetInputPort("yaw_state")
        self.torque_port = self.GetOutputPort("torque")

    def _path(self, psi: float, t_start: float) -> PiecewisePolynomial:
        return move_path(psi=psi, t_start=t_start, move_time=self.move_time)

    def set_command(self, psi: float, t_start: float, *, context=None) -> None:
        """The azimuth ψ_cmd [rad] the encoder is to read, the move starting at t_start [s].
        With a Context (this diagram's or its root's) its time-dependent values are
        invalidated, so that an output computed there before is computed again."""
        command = (float(psi), float(t_start))
        trajectory = self._path(*command)
        self._move.UpdateTrajectory(trajectory)
        self._command, self._trajectory = command, trajectory
        if context is not None:
            context.SetTime(context.get_time())

    def command(self) -> tuple[float, float]:
        """(ψ_cmd, t_start) of the move the servo holds."""
        return self._command

    def desired(self, t: float) -> tuple[float, float]:
        """(ψd, ψ̇d) at time t."""
        return tuple(float(self._trajectory.EvalDerivative(t, k)[0, 0]) for k in range(2))

    def calc_torque(self, context) -> float:
        """T_yaw from the input as it is now (what the next sample holds); context is this
        diagram's own."""
        return float(self._pd.get_output_port().Eval(
            self.GetSubsystemContext(self._pd, context))[0])
