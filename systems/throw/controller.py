"""The arm's servo: PD feedback plus inertial feedforward (AI Memo 1006, Eq. 5)."""

from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, Demultiplexer, Gain, ZeroOrderHold


class PdFeedforwardController(Diagram):
    """T = Î·θ̈d − Kp·(θ − θd) − Kv·(θ̇ − θ̇d), sampled as a discrete servo (Eq. 5).

    Î is the *model's* estimate of the link's inertia (the feedforward torque T_ffd of
    Eq. 5); the true inertia lives in the plant. The torque is computed every ``period``
    seconds from the sampled inputs and held in between (a zero-order hold), as a real
    arm's servo does. Torque saturation and back-EMF are the motor's
    (``systems.throw.motor``), downstream.

    It is a Diagram of Drake's blocks, so nothing calls back into Python as the plant steps:

    * ``desired_negated`` (Gain −1) and ``tracking_error`` (Adder): e = [θ − θd, θ̇ − θ̇d];
    * ``error_split`` (Demultiplexer) into e_θ and e_θ̇;
    * ``position_gain`` (Gain −Kp): −Kp·(θ − θd); ``velocity_gain`` (Gain −Kv): −Kv·(θ̇ − θ̇d);
    * ``feedforward`` (Gain Î): Î·θ̈d;
    * ``eq5`` (Adder, in that order): Î·θ̈d − Kp·(θ − θd) − Kv·(θ̇ − θ̇d), the same
      floating-point operations in the same order as the expression written out;
    * ``servo_hold`` (ZeroOrderHold of ``period``): its state is the held torque, sampled at
      t = 0, period, 2·period, ..., and is the output.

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
        Diagram.__init__(self)
        self.kp, self.kv, self.inertia_hat = float(kp), float(kv), float(inertia_hat)
        self.period = period
        builder = DiagramBuilder()
        negated = builder.AddNamedSystem("desired_negated", Gain(-1.0, 2))
        error = builder.AddNamedSystem("tracking_error", Adder(2, 2))
        split = builder.AddNamedSystem("error_split", Demultiplexer([1, 1]))
        position = builder.AddNamedSystem("position_gain", Gain(-self.kp, 1))
        velocity = builder.AddNamedSystem("velocity_gain", Gain(-self.kv, 1))
        feedforward = builder.AddNamedSystem("feedforward", Gain(self.inertia_hat, 1))
        self._eq5 = builder.AddNamedSystem("eq5", Adder(3, 1))
        hold = builder.AddNamedSystem("servo_hold", ZeroOrderHold(period, 1))
        builder.ExportInput(error.get_input_port(0), "arm_state")
        builder.ExportInput(negated.get_input_port(), "desired_state")
        builder.ExportInput(feedforward.get_input_port(), "desired_acceleration")
        builder.Connect(negated.get_output_port(), error.get_input_port(1))
        builder.Connect(error.get_output_port(), split.get_input_port())
        builder.Connect(split.get_output_port(0), position.get_input_port())
        builder.Connect(split.get_output_port(1), velocity.get_input_port())
        builder.Connect(feedforward.get_output_port(), self._eq5.get_input_port(0))
        builder.Connect(position.get_output_port(), self._eq5.get_input_port(1))
        builder.Connect(velocity.get_output_port(), self._eq5.get_input_port(2))
        builder.Connect(self._eq5.get_output_port(), hold.get_input_port())
        builder.ExportOutput(hold.get_output_port(), "torque")
        builder.BuildInto(self)
        self.arm_state_port = self.GetInputPort("arm_state")
        self.desired_state_port = self.GetInputPort("desired_state")
        self.desired_acceleration_port = self.GetInputPort("desired_acceleration")
        self.torque_port = self.GetOutputPort("torque")

    def calc_torque(self, context) -> float:
        """Eq. 5 from the inputs as they are now (what the next sample holds); context is this
        diagram's own."""
        return float(self._eq5.get_output_port().Eval(
            self.GetSubsystemContext(self._eq5, context))[0])
