"""The base's yaw servo (m = 2): PD on a commanded azimuth ψ, reached and held before the swing.

The second joint turns the whole arm about a vertical axis through the shoulder. Before the
swing the servo moves it from 0 to the commanded ψ along a quintic smoothstep over
``move_time`` seconds starting at ``t_start``, then holds it there:

    ψd(t) = ψ_cmd s(τ),  ψ̇d(t) = ψ_cmd s'(τ) / T,  τ = (t − t_start) / T ∈ [0, 1],
    s(τ) = 10τ³ − 15τ⁴ + 6τ⁵,
    T_yaw = −Kp (ψ_enc − ψd) − Kv (ψ̇_enc − ψ̇d),  ψ_enc = k (ψ − δ),  ψ̇_enc = k ψ̇.

δ is the yaw encoder's offset and k its scale (the truth's, unknown to the robot; 1 is a
true scale): the servo drives its *reading* to ψ_cmd, so the arm really stands at
δ + ψ_cmd / k. Like the shoulder's servo it is a
discrete servo with a zero-order hold, and its output is the held torque (a state output
port); the effort limit is the plant's.

.. pydrake_system::

    name: YawServo
    input_ports:
    - yaw_state
    output_ports:
    - torque

``yaw_state`` is the joint's true [ψ, ψ̇]; ``torque`` is [T_yaw] in N·m.
"""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

_KP, _KV, _OFFSET, _PSI, _T_START, _MOVE, _SCALE = range(7)


def smoothstep(tau: float) -> tuple[float, float]:
    """(s, ds/dτ) of the quintic 10τ³ − 15τ⁴ + 6τ⁵, clamped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


class YawServo(LeafSystem):
    def __init__(self, *, kp: float, kv: float, encoder_offset: float, move_time: float,
                 period: float = 1e-3, encoder_scale: float = 1.0):
        super().__init__()
        if not move_time > 0:
            raise ValueError(f"the yaw move needs a positive duration, got {move_time}")
        self.yaw_state_port = self.DeclareVectorInputPort("yaw_state", 2)
        self._torque = self.DeclareDiscreteState(1)
        self.torque_port = self.DeclareStateOutputPort("torque", self._torque)
        self._params = self.DeclareNumericParameter(
            BasicVector([kp, kv, encoder_offset, 0.0, 0.0, move_time, encoder_scale]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.period = period

    def set_command(self, context, psi: float, t_start: float) -> None:
        """The azimuth ψ_cmd [rad] the encoder is to read, the move starting at t_start [s]."""
        p = context.get_mutable_numeric_parameter(self._params)
        p.SetAtIndex(_PSI, float(psi))
        p.SetAtIndex(_T_START, float(t_start))

    def command(self, context) -> tuple[float, float]:
        """(ψ_cmd, t_start) set in context."""
        p = context.get_numeric_parameter(self._params).value()
        return float(p[_PSI]), float(p[_T_START])

    def desired(self, context, t: float) -> tuple[float, float]:
        """(ψd, ψ̇d) at time t."""
        p = context.get_numeric_parameter(self._params).value()
        T = p[_MOVE]
        s, ds = smoothstep((t - p[_T_START]) / T)
        return float(p[_PSI] * s), float(p[_PSI] * ds / T)

    def calc_torque(self, context) -> float:
        p = context.get_numeric_parameter(self._params).value()
        psi, psi_dot = self.yaw_state_port.Eval(context)
        psi_d, psi_dot_d = self.desired(context, context.get_time())
        if p[_SCALE] == 1.0:
            return -p[_KP] * (psi - p[_OFFSET] - psi_d) - p[_KV] * (psi_dot - psi_dot_d)
        k = p[_SCALE]
        return -p[_KP] * (k * (psi - p[_OFFSET]) - psi_d) - p[_KV] * (k * psi_dot - psi_dot_d)

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._torque).SetAtIndex(0, self.calc_torque(context))
