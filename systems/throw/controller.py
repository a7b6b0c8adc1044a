"""The arm's servo: PD feedback plus inertial feedforward (AI Memo 1006, Eq. 5)."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem


class PdFeedforwardController(LeafSystem):
    """T = Î·θ̈d − Kp·(θ − θd) − Kv·(θ̇ − θ̇d), sampled as a discrete servo.

    Î is the *model's* estimate of the link's inertia (the feedforward torque T_ffd of
    Eq. 5); the true inertia lives in the plant. The torque is computed every ``period``
    seconds from the sampled inputs and held in between (a zero-order hold), as a real
    arm's servo does. The output is the held torque itself (a state output port), so the
    plant reads it without calling back into Python every step. Torque saturation is the
    plant's: Drake clamps actuation to the joint's effort limit.

    .. pydrake_system::

        name: PdFeedforwardController
        input_ports:
        - arm_state
        - desired_state
        - desired_acceleration
        output_ports:
        - torque

    ``arm_state`` is [θ, θ̇]; ``desired_state`` is [θd, θ̇d]; ``desired_acceleration`` is
    [θ̈d]; ``torque`` is [T] in N·m.
    """

    def __init__(self, *, kp: float, kv: float, inertia_hat: float, period: float = 1e-3):
        super().__init__()
        self.arm_state_port = self.DeclareVectorInputPort("arm_state", 2)
        self.desired_state_port = self.DeclareVectorInputPort("desired_state", 2)
        self.desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", 1)
        self._torque = self.DeclareDiscreteState(1)
        self.torque_port = self.DeclareStateOutputPort("torque", self._torque)
        self._gains = self.DeclareNumericParameter(BasicVector([kp, kv, inertia_hat]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.period = period

    def calc_torque(self, context) -> float:
        """Eq. 5 from the inputs as they are now."""
        kp, kv, inertia_hat = context.get_numeric_parameter(self._gains).value()
        q, v = self.arm_state_port.Eval(context)
        qd, vd = self.desired_state_port.Eval(context)
        (ad,) = self.desired_acceleration_port.Eval(context)
        return inertia_hat * ad - kp * (q - qd) - kv * (v - vd)

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._torque).SetAtIndex(0, self.calc_torque(context))
