"""The arm's servo: PD feedback plus inertial feedforward (AI Memo 1006, Eq. 5)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import AffineSystem, Multiplexer


class PdFeedforwardController(Diagram):
    """T = Î·θ̈d − Kp·(θ − θd) − Kv·(θ̇ − θ̇d), sampled as a discrete servo (Eq. 5).

    Î is the *model's* estimate of the link's inertia (the feedforward torque T_ffd of
    Eq. 5); the true inertia lives in the plant. The torque is computed every ``period``
    seconds from the sampled inputs and held in between (a zero-order hold), as a real
    arm's servo does. Torque saturation and back-EMF are the motor's
    (``systems.throw.motor``), downstream.

    It is two of Drake's blocks, so nothing calls back into Python as the plant steps (and
    each block costs a plant step ≈ 0.5–1 µs, so they are as few as Eq. 5 allows):

    * ``inputs`` (Multiplexer): u = [θ, θ̇, θd, θ̇d, θ̈d];
    * ``eq5`` (a discrete AffineSystem of period ``period``): its state is the held torque,
      x[n+1] = B·u with B = [−Kp, −Kv, Kp, Kv, Î] (Eq. 5 written out; Eigen's sum, so the
      last bits may differ from the expression's), sampled at t = 0, period, 2·period, ...;
      the output is the state.

    .. pydrake_system::

        name: PdFeedforwardController
        input_ports:
        - arm_state
        - desired
        output_ports:
        - torque

    ``arm_state`` is [θ, θ̇]; ``desired`` is [θd, θ̇d, θ̈d] (``QuinticTrajectory``'s output);
    ``torque`` is [T] in N·m.
    """

    def __init__(self, *, kp: float, kv: float, inertia_hat: float, period: float = 1e-3):
        Diagram.__init__(self)
        self.kp, self.kv, self.inertia_hat = float(kp), float(kv), float(inertia_hat)
        self.period = period
        builder = DiagramBuilder()
        inputs = builder.AddNamedSystem("inputs", Multiplexer([2, 3]))
        B = np.array([[-self.kp, -self.kv, self.kp, self.kv, self.inertia_hat]])
        self._eq5 = builder.AddNamedSystem("eq5", AffineSystem(
            A=np.zeros((1, 1)), B=B, f0=np.zeros(1), C=np.eye(1), D=np.zeros((1, 5)),
            y0=np.zeros(1), time_period=period))
        builder.ExportInput(inputs.get_input_port(0), "arm_state")
        builder.ExportInput(inputs.get_input_port(1), "desired")
        builder.Connect(inputs.get_output_port(), self._eq5.get_input_port())
        builder.ExportOutput(self._eq5.get_output_port(), "torque")
        builder.BuildInto(self)
        self.arm_state_port = self.GetInputPort("arm_state")
        self.desired_port = self.GetInputPort("desired")
        self.torque_port = self.GetOutputPort("torque")

    def calc_torque(self, context) -> float:
        """Eq. 5 from the inputs as they are now (what the next sample holds); context is this
        diagram's own."""
        update = self._eq5.EvalUniquePeriodicDiscreteUpdate(
            self.GetSubsystemContext(self._eq5, context))
        return float(update.get_vector(0).GetAtIndex(0))
