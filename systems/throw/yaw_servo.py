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

It is three of Drake's blocks (nothing calls Python as the plant steps):

* ``move`` (TrajectorySource): [ψd, ψ̇d] of ``move_path``, 0 before t_start and ψ_cmd after;
* ``inputs`` (Multiplexer): u = [ψ, ψ̇, ψd, ψ̇d];
* ``pd`` (a discrete AffineSystem of period ``period``): its state is the held torque,
  x[n+1] = B·u + f0 with B = [−Kp k, −Kv k, Kp, Kv] and f0 = Kp k δ (T_yaw written out), and
  the output is the state.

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
from pydrake.systems.primitives import AffineSystem, Multiplexer, TrajectorySource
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
        inputs = builder.AddNamedSystem("inputs", Multiplexer([2, 2]))
        B = np.array([[-self.kp * k, -self.kv * k, self.kp, self.kv]])
        self._pd = builder.AddNamedSystem("pd", AffineSystem(
            A=np.zeros((1, 1)), B=B, f0=np.array([self.kp * k * offset]), C=np.eye(1),
            D=np.zeros((1, 4)), y0=np.zeros(1), time_period=period))
        builder.ExportInput(inputs.get_input_port(0), "yaw_state")
        builder.Connect(self._move.get_output_port(), inputs.get_input_port(1))
        builder.Connect(inputs.get_output_port(), self._pd.get_input_port())
        builder.ExportOutput(self._pd.get_output_port(), "torque")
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
        update = self._pd.EvalUniquePeriodicDiscreteUpdate(
            self.GetSubsystemContext(self._pd, context))
        return float(update.get_vector(0).GetAtIndex(0))
