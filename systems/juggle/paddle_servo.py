"""The paddle's joint servo: PD + feedforward along the stroke planned for each hit."""

from __future__ import annotations

import numpy as np
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, AffineSystem, MatrixGain, Saturation, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

GRAVITY = 9.81
JOINTS = ("stroke", "tilt_x", "tilt_y")


def make_paddle_servo(*, kp, kv, feedforward, limits, encoder_offset, gravity: float = GRAVITY):
    """A Diagram of Drake blocks that drives the paddle's three joints along a planned stroke.

    For each joint i (stroke, tilt_x, tilt_y): u_i = sat(M̂_i·(q̈d_i + g_i) + Kp_i·(qd_i − q̂_i)
    + Kv_i·(q̇d_i − q̇_i), ±limit_i), where q̂ is what the encoders read, q − δ (δ: each joint's
    encoder offset, so a tilt stands δ away from its command), M̂ the model's feedforward mass or
    inertia, and g = (gravity, 0, 0) the stroke's weight per unit mass. The desired [qd, q̇d, q̈d]
    come from a ``TrajectorySource`` (named ``plan``) of the stroke planned for each hit; a new
    plan replaces it with ``set_plan(servo, trajectory)``. All of it is continuous and in C++
    (``PidController`` with no integral term, ``AffineSystem``, ``Saturation``): nothing calls
    back into Python as the plant integrates.

    Input port: ``paddle_state`` [q (3), v (3)] in the order of ``JOINTS``. Output port:
    ``actuation`` [force, torque, torque]. ``kp``, ``kv``, ``feedforward``, ``limits`` and
    ``encoder_offset`` are 3-vectors.
    """
    kp, kv, ff, limits, offset = (np.asarray(x, dtype=float).reshape(3)
                                  for x in (kp, kv, feedforward, limits, encoder_offset))
    builder = DiagramBuilder()
    plan = builder.AddNamedSystem("plan", TrajectorySource(
        PiecewisePolynomial(np.zeros(3)), output_derivative_order=2))
    desired = builder.AddNamedSystem("desired_state", MatrixGain(np.eye(6, 9)))
    builder.Connect(plan.get_output_port(), desired.get_input_port())
    # The encoders: q̂ = q − δ (the rates are read true).
    encoder = builder.AddNamedSystem("encoders", AffineSystem(
        D=np.eye(6), y0=-np.concatenate([offset, np.zeros(3)])))
    pd = builder.AddNamedSystem("pd", PidController(kp=kp, ki=np.zeros(3), kd=kv))
    builder.Connect(encoder.get_output_port(), pd.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), pd.get_input_port_desired_state())
    D = np.zeros((3, 9))
    D[:, 6:] = np.diag(ff)
    feed = builder.AddNamedSystem("feedforward", AffineSystem(
        D=D, y0=np.array([ff[0] * gravity, 0.0, 0.0])))
    builder.Connect(plan.get_output_port(), feed.get_input_port())
    total = builder.AddNamedSystem("sum", Adder(2, 3))
    builder.Connect(pd.get_output_port_control(), total.get_input_port(0))
    builder.Connect(feed.get_output_port(), total.get_input_port(1))
    limit = builder.AddNamedSystem("limits", Saturation(-limits, limits))
    builder.Connect(total.get_output_port(), limit.get_input_port())
    builder.ExportInput(encoder.get_input_port(), "paddle_state")
    builder.ExportOutput(limit.get_output_port(), "actuation")
    diagram = builder.Build()
    diagram.set_name("paddle_servo")
    return diagram


def set_plan(servo, trajectory) -> None:
    """Makes ``trajectory`` (a 3-row PiecewisePolynomial of [stroke, tilt_x, tilt_y]) the plan."""
    servo.GetSubsystemByName("plan").UpdateTrajectory(trajectory)
